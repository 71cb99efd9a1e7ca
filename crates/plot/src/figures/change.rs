//! Percent change against baseline along each sweep (volumes, pressures).

use super::*;

#[derive(Clone, Copy, PartialEq)]
pub(crate) enum ChangeKind {
    Volumes,
    Pressures,
}

pub(super) fn metric_kind(m: &str) -> Option<(ChangeKind, usize)> {
    let pressure_kinds = ["SP", "DP"];
    if m.starts_with('m') && m.ends_with('P') && m.len() > 2 {
        return Some((ChangeKind::Pressures, 2));
    }
    for (i, k) in ["EDV", "ESV", "SV", "EF"].iter().enumerate() {
        if m.ends_with(k) && m.len() > k.len() {
            return Some((ChangeKind::Volumes, i));
        }
    }
    for (i, k) in pressure_kinds.iter().enumerate() {
        if m.ends_with(k) && m.len() > k.len() {
            return Some((ChangeKind::Pressures, i));
        }
    }
    None
}

/// Percent change of each metric at each point: the study's `change_pct`, or computed from
/// its metrics and the baseline when absent.
pub(crate) fn change_of(study: &Study, baseline: &BTreeMap<String, f64>, k: usize) -> BTreeMap<String, f64> {
    let p = &study.points[k];
    let mut out = p.change_pct.clone();
    for (m, v) in &p.metrics {
        if !out.contains_key(m) {
            if let Some(b) = baseline.get(m).filter(|b| **b != 0.0) {
                out.insert(m.clone(), 100.0 * (v - b) / b);
            }
        }
    }
    out
}

pub(crate) struct Change {
    pub kind: ChangeKind,
    pub sweeps: Vec<Study>,
    pub baseline: BTreeMap<String, f64>,
    pub model: ModelInfo,
}

impl Change {
    pub fn metrics(&self) -> Vec<String> {
        let mut ms: Vec<String> = Vec::new();
        for s in &self.sweeps {
            for k in 0..s.points.len() {
                for m in change_of(s, &self.baseline, k).keys() {
                    if shown_in_change(&self.model, m) && metric_kind(m).map(|x| x.0) == Some(self.kind) {
                        ms.push(m.clone());
                    }
                }
            }
        }
        sort_metrics(&mut ms);
        ms
    }
}

/// The first metric of a compartment keeps its colour; the others are lighter, and each kind
/// of metric also has its own marker.
pub(super) fn shade(base: RGBColor, k: usize) -> RGBColor {
    match k {
        0 => base,
        1 => style::mix(base, style::WHITE, 0.3),
        2 => style::mix(base, style::WHITE, 0.5),
        _ => style::mix(base, style::WHITE, 0.65),
    }
}

impl Figure for Change {
    fn name(&self) -> String {
        match self.kind {
            ChangeKind::Volumes => "change_volumes",
            ChangeKind::Pressures => "change_pressures",
        }
        .into()
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let what = match self.kind {
            ChangeKind::Volumes => "volumes and ejection fractions",
            ChangeKind::Pressures => "pressures",
        };
        let area = titled(root, &format!("Change from baseline along each sweep: {what}"), style::TITLE)?;
        let metrics = self.metrics();
        let mut charts = Vec::new();
        let mut yr: Option<(f64, f64)> = None;
        for s in &self.sweeps {
            let Some(param) = s.parameters.first() else { continue };
            let xs = s.sweep_values();
            let mut chart = LineChart::new(s.name.clone(), param.clone(), "change from baseline (%)");
            chart.zero_line = true;
            chart.x_pad = 0.03;
            let finite: Vec<f64> = xs.iter().flatten().copied().collect();
            if let (Some(a), Some(b)) = (finite.first(), finite.last()) {
                if b < a {
                    chart.x_scale = XScale::Reversed;
                }
            }
            let changes: Vec<BTreeMap<String, f64>> = (0..s.points.len()).map(|k| change_of(s, &self.baseline, k)).collect();
            for m in &metrics {
                let Some((_, kind)) = metric_kind(m) else { continue };
                let base = style::role_color(self.model.metric_role(m)).unwrap_or(style::PALETTE[7]);
                let pts: Vec<(f64, f64)> = xs
                    .iter()
                    .zip(&changes)
                    .zip(&s.points)
                    // A failed point leaves a gap in the line rather than being bridged.
                    .map(|((x, c), p)| match p.ok() {
                        true => (x.unwrap_or(f64::NAN), c.get(m).copied().unwrap_or(f64::NAN)),
                        false => (f64::NAN, f64::NAN),
                    })
                    .collect();
                let mut ser = Series::line(m.clone(), shade(base, kind), pts);
                ser.marker = MARKERS[kind % MARKERS.len()];
                ser.width = 3;
                chart.series.push(ser);
            }
            if let (_, Some((a, b))) = chart.data_range() {
                yr = Some(match yr {
                    None => (a.min(0.0), b.max(0.0)),
                    Some((c, d)) => (c.min(a), d.max(b)),
                });
            }
            charts.push(chart);
        }
        if charts.is_empty() {
            return Ok(());
        }
        // One legend for the figure; same y axis in every column.
        let legend: Vec<LegendEntry> = charts[0]
            .series
            .iter()
            .map(|s| LegendEntry {
                label: s.label.clone(),
                swatches: vec![Swatch { color: s.color, dashed: false, marker: s.marker, line: true }],
            })
            .collect();
        let lh = legend_height(&area, &legend);
        let (top, body) = area.split_vertically(lh);
        draw_legend(&top, &legend)?;
        let cells = body.split_evenly((1, charts.len()));
        for (cell, mut chart) in cells.iter().zip(charts) {
            chart.legend = Some(Vec::new());
            chart.y_range = yr.map(|r| panel::padded(r, 0.06));
            line_chart(cell, &chart)?;
        }
        Ok(())
    }
}
