//! Pressure-volume loops of the chambers.

use super::*;

pub(super) fn loop_points(table: &Table, c: &Chamber) -> Option<Vec<(f64, f64)>> {
    let v = table.get(c.volume.as_deref()?)?;
    let p = table.get(c.pressure.as_deref()?)?;
    let mut pts: Vec<(f64, f64)> = v.iter().copied().zip(p.iter().copied()).collect();
    if let Some(&first) = pts.first() {
        pts.push(first);
    }
    Some(decimate(pts, 2500))
}

pub(crate) struct PvLoops {
    pub table: Table,
    pub model: ModelInfo,
}

impl PvLoops {
    fn chambers(&self) -> Vec<(&Chamber, Vec<(f64, f64)>)> {
        self.model.chambers.iter().filter_map(|c| loop_points(&self.table, c).map(|p| (c, p))).collect()
    }
    pub fn is_empty(&self) -> bool {
        self.chambers().is_empty()
    }
}

/// Centroid of a closed loop's points (for the direction arrows).
pub(super) fn centroid(p: &[(f64, f64)]) -> Option<(f64, f64)> {
    let f: Vec<&(f64, f64)> = p.iter().filter(|q| q.0.is_finite() && q.1.is_finite()).collect();
    if f.is_empty() {
        return None;
    }
    let n = f.len() as f64;
    Some((f.iter().map(|q| q.0).sum::<f64>() / n, f.iter().map(|q| q.1).sum::<f64>() / n))
}

/// The corner of a loop at one volume extreme: among the points within 0.5 % of the volume
/// range of the extreme, the one with the lowest (`low_pressure`) or highest pressure. A PV loop's
/// isovolumic phases are vertical, so "maximum volume" alone would pick any point on them;
/// end-diastole is the foot of the isovolumic contraction and end-systole the top of the
/// isovolumic relaxation.
pub(super) fn corner(p: &[(f64, f64)], max_volume: bool, low_pressure: bool) -> Option<(f64, f64)> {
    let f: Vec<(f64, f64)> = p.iter().copied().filter(|q| q.0.is_finite() && q.1.is_finite()).collect();
    let lo = f.iter().map(|q| q.0).fold(f64::INFINITY, f64::min);
    let hi = f.iter().map(|q| q.0).fold(f64::NEG_INFINITY, f64::max);
    let tol = (hi - lo) * 0.005;
    let near = |v: f64| if max_volume { v >= hi - tol } else { v <= lo + tol };
    let by_p = |a: &(f64, f64), b: &(f64, f64)| a.1.total_cmp(&b.1);
    let it = f.iter().copied().filter(|q| near(q.0));
    if low_pressure {
        it.min_by(by_p)
    } else {
        it.max_by(by_p)
    }
}

/// End-diastole: maximum volume, foot of the isovolumic contraction.
pub(super) fn end_diastole(p: &[(f64, f64)]) -> Option<(f64, f64)> {
    corner(p, true, true)
}

/// End-systole: minimum volume, top of the isovolumic relaxation.
pub(super) fn end_systole(p: &[(f64, f64)]) -> Option<(f64, f64)> {
    corner(p, false, false)
}

impl Figure for PvLoops {
    fn name(&self) -> String {
        "pv_loops".into()
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let model = self.model.name.as_deref().map(|n| format!(" ({n})")).unwrap_or_default();
        let area = titled(root, &format!("Pressure–volume loops, final cycle{model}"), style::TITLE)?;
        let loops = self.chambers();
        let legend = vec![
            LegendEntry {
                label: "end-diastole (maximum volume)".into(),
                swatches: vec![Swatch { color: style::TEXT, dashed: false, marker: Marker::Circle, line: false }],
            },
            LegendEntry {
                label: "end-systole (minimum volume)".into(),
                swatches: vec![Swatch { color: style::TEXT, dashed: false, marker: Marker::Square, line: false }],
            },
        ];
        let lh = legend_height(&area, &legend);
        let (top, area) = area.split_vertically(lh);
        draw_legend(&top, &legend)?;
        let (r, c) = grid_dims(loops.len(), 2);
        let cells = area.split_evenly((r, c));
        for (i, (ch, pts)) in loops.iter().enumerate() {
            let color = color_of(&self.model, &ch.name);
            let mut chart = LineChart::new(ch.name.clone(), "volume (ml)", "pressure (mmHg)");
            chart.x_pad = 0.05;
            chart.series.push(Series::line("", color, pts.clone()));
            let mut ed = Series::line("end-diastole", style::TEXT, Vec::new());
            ed.marker = Marker::Circle;
            ed.width = 0;
            ed.points.extend(end_diastole(pts));
            let mut es = Series::line("end-systole", style::TEXT, Vec::new());
            es.marker = Marker::Square;
            es.width = 0;
            es.points.extend(end_systole(pts));
            chart.series.push(ed);
            chart.series.push(es);
            chart.legend = Some(Vec::new());
            line_chart(&cells[i], &chart)?;
        }
        Ok(())
    }
}
