//! A fit's correlation heatmap.

use super::*;

pub(crate) struct FitCorrelation {
    pub fit: Fit,
}

impl Figure for FitCorrelation {
    fn name(&self) -> String {
        format!("fit_correlation_{}", crate::file_stem(&self.fit.study))
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let f = &self.fit;
        // Parameters the data does not determine are marked, in declared order.
        let label = |p: &String| if f.not_identifiable.contains(p) { format!("{p} †") } else { p.clone() };
        let names: Vec<String> = f.parameters.iter().map(label).collect();
        let cells = f
            .correlation
            .iter()
            .map(|row| row.iter().map(|&v| v.is_finite().then(|| (style::diverging(v), fixed(v, 2)))).collect())
            .collect();
        let hm = Heatmap {
            title: format!("Fit `{}`: correlations of the parameter estimates", f.study),
            rows: names.clone(),
            cols: names,
            cells,
            x_desc: "parameter".into(),
            y_desc: "parameter".into(),
            colorbar: Some(Colorbar { lo: -1.0, hi: 1.0, label: "correlation".into(), color: Box::new(style::diverging) }),
        };
        panel::heatmap(root, &hm)
    }
}
