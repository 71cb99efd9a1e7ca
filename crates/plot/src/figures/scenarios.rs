//! Scenario studies (labelled points, e.g. lobectomies): grouped bars of percent change.

use super::change::metric_kind;
use super::*;

pub(crate) struct Scenarios {
    pub study: Study,
    pub baseline: BTreeMap<String, f64>,
    pub model: ModelInfo,
}

impl Figure for Scenarios {
    fn name(&self) -> String {
        format!("scenarios_{}", crate::file_stem(&self.study.name))
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = titled(root, &format!("{}: change from baseline by scenario", self.study.name), style::TITLE)?;
        let changes: Vec<(String, BTreeMap<String, f64>)> = (0..self.study.points.len())
            .filter(|&k| self.study.points[k].ok())
            .map(|k| {
                let label = match &self.study.points[k].label {
                    Some(l) => l.replace('_', " "),
                    None => format!("point {k}"),
                };
                (label, change_of(&self.study, &self.baseline, k))
            })
            .collect();
        let mut metrics: Vec<String> = changes.iter().flat_map(|(_, c)| c.keys().cloned()).collect();
        sort_metrics(&mut metrics);
        metrics.retain(|m| metric_kind(m).is_some() && shown_in_change(&self.model, m));
        if metrics.is_empty() || changes.is_empty() {
            return Ok(());
        }
        let legend: Vec<LegendEntry> = changes
            .iter()
            .enumerate()
            .map(|(i, (l, _))| LegendEntry {
                label: l.clone(),
                swatches: vec![Swatch {
                    color: style::PALETTE[i % style::PALETTE.len()],
                    dashed: false,
                    marker: Marker::Square,
                    line: false,
                }],
            })
            .collect();
        let lh = legend_height(&area, &legend);
        let (top, body) = area.split_vertically(lh);
        draw_legend(&top, &legend)?;
        let mut lo: f64 = 0.0;
        let mut hi: f64 = 0.0;
        for (_, c) in &changes {
            for m in &metrics {
                if let Some(v) = c.get(m) {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
            }
        }
        let (y0, y1) = panel::padded((lo, hi), 0.08);
        let n = metrics.len();
        let mut chart = ChartBuilder::on(&body)
            .margin(10)
            .margin_right(28)
            .x_label_area_size(66)
            .y_label_area_size(96)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), y0..y1)?;
        let names = metrics.clone();
        let xfmt = move |v: &f64| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                names[i as usize].clone()
            } else {
                String::new()
            }
        };
        let yd = panel::decimals(y1 - y0, 7);
        let yfmt = move |v: &f64| fixed(*v, yd);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(style::GRID.stroke_width(1))
            .light_line_style(TRANSPARENT)
            .axis_style(style::AXIS.stroke_width(2))
            .x_labels(n)
            .y_labels(7)
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .label_style(font(style::TICK))
            .axis_desc_style(font(style::AXIS_DESC))
            .y_desc("change from baseline (%)")
            .draw()?;
        let g = changes.len() as f64;
        let bw = 0.8 / g;
        for (i, (_, c)) in changes.iter().enumerate() {
            let color = style::PALETTE[i % style::PALETTE.len()];
            chart.draw_series(metrics.iter().enumerate().filter_map(|(j, m)| {
                let v = *c.get(m)?;
                let x = j as f64 - 0.4 + i as f64 * bw;
                Some(Rectangle::new([(x, 0.0), (x + bw * 0.92, v)], color.filled()))
            }))?;
        }
        chart.draw_series(std::iter::once(PathElement::new(vec![(-0.5, 0.0), (n as f64 - 0.5, 0.0)], BLACK.mix(0.7).stroke_width(2))))?;
        Ok(())
    }
}
