//! The sweep overlay: ventricular pressures, volumes and PV loops at points along each sweep.

use super::pv_loops::{centroid, loop_points};
use super::*;

pub(crate) struct SweepCurves {
    pub study: String,
    pub parameter: String,
    /// (value, final-cycle waveforms) for the points shown, in sweep order.
    pub points: Vec<(f64, Table)>,
}

pub(crate) struct SweepOverlay {
    pub sweeps: Vec<SweepCurves>,
    pub model: ModelInfo,
}

/// Indices of the sweep points to overlay: all of them when there are at most `n`, else an
/// evenly spaced subset that includes the first and the last point: 4 to 8 points when the
/// sweep's length allows equal steps (10 points -> every 3rd, 46 -> every 9th, 50 -> every 7th),
/// otherwise `n` points rounded to the nearest index.
pub(crate) fn spread(len: usize, n: usize) -> Vec<usize> {
    if len <= n {
        return (0..len).collect();
    }
    let steps = len - 1;
    let even = (3..=7).rev().find(|d| steps.is_multiple_of(*d));
    if let Some(d) = even {
        return (0..=d).map(|i| i * steps / d).collect();
    }
    let mut v: Vec<usize> = (0..n).map(|i| ((i as f64) * steps as f64 / (n - 1) as f64).round() as usize).collect();
    v.dedup();
    v
}

/// The sweep's parameter, shortened for legends (`pulmonary.alpha` -> `alpha`).
fn short_param(p: &str) -> &str {
    p.rsplit('.').next().unwrap_or(p)
}

impl SweepOverlay {
    fn ventricles(&self) -> Vec<&Chamber> {
        let mut v: Vec<&Chamber> = ["left_ventricle", "right_ventricle"].iter().filter_map(|r| self.model.chamber_with_role(r)).collect();
        if v.is_empty() {
            v = self.model.chambers.iter().take(2).collect();
        }
        v
    }

    /// One sweep's charts of one ventricle: pressure, volume and PV loop, a line per point
    /// (light to dark along the sweep), an arrow between the first and last loops' centroids.
    fn ventricle_charts(&self, sw: &SweepCurves, ch: &Chamber) -> [LineChart; 3] {
        let n = sw.points.len();
        let base = color_of(&self.model, &ch.name);
        let mut p = LineChart::new(format!("{} pressure", ch.name), "time in cycle (s)", "pressure (mmHg)");
        let mut v = LineChart::new(format!("{} volume", ch.name), "time in cycle (s)", "volume (ml)");
        let mut pv = LineChart::new(format!("{} PV loop", ch.name), "volume (ml)", "pressure (mmHg)");
        for c in [&mut p, &mut v, &mut pv] {
            c.legend = Some(Vec::new());
        }
        pv.x_pad = 0.04;
        let mut centroids = Vec::new();
        for (k, (_, table)) in sw.points.iter().enumerate() {
            let tcol = n.saturating_sub(1).max(1);
            let color = style::hue_ramp(base, k as f64 / tcol as f64);
            let t = table.time().unwrap_or(&[]);
            let t0 = t.first().copied().unwrap_or(0.0);
            if let Some(col) = ch.pressure.as_deref().and_then(|c| table.get(c)) {
                p.series.push(Series::line("", color, decimate(column_points(t, col, t0), 1500)));
            }
            if let Some(col) = ch.volume.as_deref().and_then(|c| table.get(c)) {
                v.series.push(Series::line("", color, decimate(column_points(t, col, t0), 1500)));
            }
            if let Some(pts) = loop_points(table, ch) {
                centroids.push(centroid(&pts));
                pv.series.push(Series::line("", color, pts));
            }
        }
        if let (Some(Some(a)), Some(Some(b))) = (centroids.first(), centroids.last()) {
            if centroids.len() > 1 {
                pv.arrows.push((*a, *b, style::TEXT));
            }
        }
        [p, v, pv]
    }

    /// Every sweep's charts: `[sweep][row][ventricle]`, rows pressure, volume, PV loop.
    fn charts(&self, vent: &[&Chamber]) -> Vec<Vec<Vec<LineChart>>> {
        self.sweeps
            .iter()
            .map(|sw| {
                let mut rows = vec![Vec::new(), Vec::new(), Vec::new()];
                for ch in vent {
                    for (row, chart) in rows.iter_mut().zip(self.ventricle_charts(sw, ch)) {
                        row.push(chart);
                    }
                }
                rows
            })
            .collect()
    }

    /// A sweep's legend: one entry per point, a swatch per ventricle in its shade.
    fn legend(&self, sw: &SweepCurves, vent: &[&Chamber]) -> Vec<LegendEntry> {
        let n = sw.points.len().saturating_sub(1).max(1);
        sw.points
            .iter()
            .enumerate()
            .map(|(k, (val, _))| LegendEntry {
                label: format!("{} = {}", short_param(&sw.parameter), short(*val)),
                swatches: vent
                    .iter()
                    .map(|ch| Swatch {
                        color: style::hue_ramp(color_of(&self.model, &ch.name), k as f64 / n as f64),
                        dashed: false,
                        marker: Marker::None,
                        line: true,
                    })
                    .collect(),
            })
            .collect()
    }
}

/// Same axes for a row and ventricle across sweeps, so the mechanisms compare at a glance.
fn share_axes(charts: &mut [Vec<Vec<LineChart>>], ventricles: usize) {
    for row in 0..3 {
        for vi in 0..ventricles {
            let mut xr: Option<(f64, f64)> = None;
            let mut yr: Option<(f64, f64)> = None;
            for s in charts.iter() {
                let (x, y) = s[row][vi].data_range();
                for (acc, r) in [(&mut xr, x), (&mut yr, y)] {
                    if let Some((a, b)) = r {
                        *acc = Some(match *acc {
                            None => (a, b),
                            Some((c, d)) => (c.min(a), d.max(b)),
                        });
                    }
                }
            }
            for s in charts.iter_mut() {
                let c = &mut s[row][vi];
                c.x_range = xr;
                c.y_range = yr.map(|r| panel::padded(r, 0.06));
            }
        }
    }
}

/// A sweep group's title: the study and the swept parameter's range.
fn sweep_title(sw: &SweepCurves) -> String {
    let range = match (sw.points.first(), sw.points.last()) {
        (Some(a), Some(b)) => format!(": {} {} → {}", sw.parameter, short(a.0), short(b.0)),
        _ => String::new(),
    };
    format!("{}{range}", sw.study)
}

/// A thin rule between the `n` sweep groups.
fn draw_rules<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, n: usize) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    for k in 1..n {
        let x = (w as usize * k / n) as i32;
        area.draw(&PathElement::new(vec![(x, 10), (x, h as i32 - 10)], style::AXIS.mix(0.4).stroke_width(2)))?;
    }
    Ok(())
}

impl Figure for SweepOverlay {
    fn name(&self) -> String {
        "sweep_overlay".into()
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = titled(root, "Sweeps: ventricular pressure, volume and PV loops (light → dark along the sweep)", style::TITLE)?;
        let vent = self.ventricles();
        if vent.is_empty() || self.sweeps.is_empty() {
            return Ok(());
        }
        let mut charts = self.charts(&vent);
        share_axes(&mut charts, vent.len());
        let groups = area.split_evenly((1, self.sweeps.len()));
        let mut heads = Vec::new();
        for (g, sw) in groups.iter().zip(&self.sweeps) {
            let inner = titled(&g.margin(0, 0, 8, 8), &sweep_title(sw), style::PANEL_TITLE + 2.0)?;
            heads.push((inner, self.legend(sw, &vent)));
        }
        // The same legend height in every group keeps the panel rows aligned across sweeps.
        let lh = heads.iter().map(|(inner, legend)| legend_height(inner, legend)).max().unwrap_or(0);
        for ((inner, legend), rows) in heads.iter().zip(&charts) {
            let (top, body) = inner.split_vertically(lh);
            draw_legend(&top, legend)?;
            let cells = body.split_evenly((3, vent.len()));
            for (i, chart) in rows.iter().flatten().enumerate() {
                line_chart(&cells[i], chart)?;
            }
        }
        draw_rules(&area, self.sweeps.len())
    }
}
