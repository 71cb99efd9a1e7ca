//! The Sobol indices against the number of base samples.

use super::*;

pub(crate) struct SobolConvergence {
    pub sobol: Sobol,
}

impl Figure for SobolConvergence {
    fn name(&self) -> String {
        format!("sobol_convergence{}", self.sobol.suffix)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = titled(root, "Convergence of the Sobol indices with the number of base samples", style::TITLE)?;
        let mut metrics: Vec<String> = self.sobol.convergence.iter().flat_map(|(_, t)| t.keys().cloned()).collect();
        sort_metrics(&mut metrics);
        let mut params: Vec<String> = self.sobol.convergence.iter().flat_map(|(_, t)| t.values().flat_map(|r| r.keys().cloned())).collect();
        params.sort();
        params.dedup();
        let pcolor = |i: usize| style::PALETTE[i % style::PALETTE.len()];
        let mut legend: Vec<LegendEntry> = params
            .iter()
            .enumerate()
            .map(|(i, p)| LegendEntry {
                label: p.clone(),
                swatches: vec![Swatch { color: pcolor(i), dashed: false, marker: Marker::None, line: true }],
            })
            .collect();
        legend.push(LegendEntry {
            label: "S1 (solid, ●)".into(),
            swatches: vec![Swatch { color: style::AXIS, dashed: false, marker: Marker::Circle, line: true }],
        });
        legend.push(LegendEntry {
            label: "ST (dashed, ▲)".into(),
            swatches: vec![Swatch { color: style::AXIS, dashed: true, marker: Marker::Triangle, line: true }],
        });
        let lh = legend_height(&area, &legend);
        let (top, body) = area.split_vertically(lh);
        draw_legend(&top, &legend)?;
        let (r, c) = grid_dims(metrics.len(), 4);
        let cells = body.split_evenly((r, c));
        for (k, m) in metrics.iter().enumerate() {
            let mut chart = LineChart::new(m.clone(), "base samples N", "index");
            chart.x_scale = XScale::Log2;
            chart.x_pad = 0.04;
            chart.legend = Some(Vec::new());
            for (i, p) in params.iter().enumerate() {
                for order in [Order::First, Order::Total] {
                    let mut pts = Vec::new();
                    let mut errs = Vec::new();
                    for (n, t) in &self.sobol.convergence {
                        if let Some(ix) = t.get(m).and_then(|r| r.get(p)) {
                            let (v, conf) = match order {
                                Order::First => (ix.s1, ix.s1_conf),
                                Order::Total => (ix.st, ix.st_conf),
                            };
                            pts.push((*n, v));
                            if conf.is_finite() && v.is_finite() {
                                errs.push((*n, v - conf, v + conf));
                            }
                        }
                    }
                    let mut s = Series::line(p.clone(), pcolor(i), pts);
                    s.errors = errs;
                    s.width = 2;
                    s.dashed = order == Order::Total;
                    s.marker = if order == Order::First { Marker::Circle } else { Marker::Triangle };
                    chart.series.push(s);
                }
            }
            line_chart(&cells[k], &chart)?;
        }
        Ok(())
    }
}
