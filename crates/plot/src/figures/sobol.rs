//! The Sobol S1 / ST heatmaps.

use super::*;

#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Order {
    First,
    Total,
}

pub(crate) struct SobolHeatmap {
    pub indices: BTreeMap<String, BTreeMap<String, Index>>,
    pub order: Order,
    pub base_samples: Option<f64>,
    /// As [`crate::data::Sobol::suffix`].
    pub suffix: String,
}

pub(crate) fn pm(v: f64, conf: f64) -> String {
    if conf.is_finite() {
        format!("{} ± {}", fixed(v, 2), fixed(conf, 2))
    } else {
        fixed(v, 2)
    }
}

impl Figure for SobolHeatmap {
    fn name(&self) -> String {
        let kind = match self.order {
            Order::First => "sobol_s1",
            Order::Total => "sobol_st",
        };
        format!("{kind}{}", self.suffix)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (rows, cols) = rows_cols(&self.indices);
        let order = self.order;
        let cells = rows
            .iter()
            .map(|r| {
                cols.iter()
                    .map(|c| {
                        let ix = self.indices.get(r)?.get(c)?;
                        let (v, conf) = match order {
                            Order::First => (ix.s1, ix.s1_conf),
                            Order::Total => (ix.st, ix.st_conf),
                        };
                        if !v.is_finite() {
                            return None;
                        }
                        Some((style::sequential(v), pm(v, conf)))
                    })
                    .collect()
            })
            .collect();
        let (what, sym) = match order {
            Order::First => ("first-order", "S1"),
            Order::Total => ("total", "ST"),
        };
        let n = self.base_samples.map(|n| format!(", N = {}", short(n))).unwrap_or_default();
        let hm = Heatmap {
            title: format!("Sobol {what} indices {sym} ± confidence interval{n}"),
            rows,
            cols,
            cells,
            x_desc: "parameter".into(),
            y_desc: "output".into(),
            colorbar: Some(Colorbar { lo: 0.0, hi: 1.0, label: sym.into(), color: Box::new(style::sequential) }),
        };
        panel::heatmap(root, &hm)
    }
}
