//! The local sensitivity heatmap.

use super::*;

pub(crate) struct LocalHeatmap {
    pub local: Local,
}

impl Figure for LocalHeatmap {
    fn name(&self) -> String {
        format!("local_sensitivity{}", self.local.suffix)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (rows, cols) = rows_cols(&self.local.sigma);
        let lim = self.local.sigma.values().flat_map(|r| r.values()).fold(0.0f64, |a, v| a.max(v.abs()));
        let lim = if lim > 0.0 { lim } else { 1.0 };
        let cells = rows
            .iter()
            .map(|r| {
                cols.iter()
                    .map(|c| {
                        let v = *self.local.sigma.get(r)?.get(c)?;
                        Some((style::diverging(v / lim), fixed(v, 2)))
                    })
                    .collect()
            })
            .collect();
        let hm = Heatmap {
            title: "Local sensitivity: % change of each output for a 1 % parameter change".into(),
            rows,
            cols,
            cells,
            x_desc: "parameter".into(),
            y_desc: "output".into(),
            colorbar: Some(Colorbar {
                lo: -lim,
                hi: lim,
                label: "σ (% per %)".into(),
                color: Box::new(move |v| style::diverging(v / lim)),
            }),
        };
        panel::heatmap(root, &hm)
    }
}
