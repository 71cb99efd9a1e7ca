//! The figures, each built from what a results directory holds.

use crate::data::{Chamber, Cohort, Index, Local, ModelInfo, Sobol, Study, Table};
use crate::panel::{
    self, colorbar, draw_legend, fixed, legend_height, line_chart, short, titled, Colorbar, Heatmap, LegendEntry, LineChart, Marker,
    Series, Swatch, XScale, MARKERS,
};
use crate::render::{DrawResult, Figure};
use crate::style::{self, font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;

/// Metric order in tables and figures: ventricles, arteries, CO, atria; others follow alphabetically.
pub(crate) const METRIC_ORDER: [&str; 31] = [
    "LVEDV", "LVESV", "LVSV", "LVEF", "LVSP", "LVDP", "RVEDV", "RVESV", "RVSV", "RVEF", "RVSP", "RVDP", "PASP", "PADP", "mPAP", "AOSP",
    "AODP", "mAOP", "CO", "LAEDV", "LAESV", "LASV", "LAEF", "LASP", "LADP", "RAEDV", "RAESV", "RASV", "RAEF", "RASP", "RADP",
];

pub(crate) fn metric_rank(m: &str) -> (usize, String) {
    (METRIC_ORDER.iter().position(|x| *x == m).unwrap_or(METRIC_ORDER.len()), m.to_string())
}

pub(crate) fn sort_metrics(v: &mut Vec<String>) {
    v.sort_by_key(|m| metric_rank(m));
    v.dedup();
}

/// Unit of a metric by its name.
pub(crate) fn metric_unit(m: &str) -> &'static str {
    if ["Qmean_", "Qmax_", "Qmin_"].iter().any(|q| m.starts_with(q)) {
        "ml/s"
    } else if m.ends_with("EF") {
        "%"
    } else if m == "CO" {
        "l/min"
    } else if m.ends_with("DV") || m.ends_with("SV") {
        "ml"
    } else if m.ends_with("SP") || m.ends_with("DP") || (m.starts_with('m') && m.ends_with('P')) {
        "mmHg"
    } else {
        ""
    }
}

/// Which side of the circulation a chamber or vessel is on by its role (0 left/systemic,
/// 1 right/pulmonary, 2 neither or no role).
fn side(model: &ModelInfo, name: &str) -> usize {
    match model.role(name) {
        Some("left_ventricle" | "left_atrium" | "systemic_artery") => 0,
        Some("right_ventricle" | "right_atrium" | "pulmonary_artery") => 1,
        _ => 2,
    }
}

/// The roles whose metrics the paper's percent-change figures show: ventricles and great
/// arteries, not the atria.
fn shown_in_change(model: &ModelInfo, metric: &str) -> bool {
    matches!(model.metric_role(metric), Some("left_ventricle" | "right_ventricle" | "systemic_artery" | "pulmonary_artery"))
}

const SIDE_NAMES: [&str; 3] = ["Left heart and aorta", "Right heart and pulmonary artery", "Other"];

/// At most about `2 * buckets` points that keep a long series' envelope (min and max per bucket).
pub(crate) fn decimate(points: Vec<(f64, f64)>, buckets: usize) -> Vec<(f64, f64)> {
    if points.len() <= 2 * buckets || buckets == 0 {
        return points;
    }
    let per = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in points.chunks(per) {
        let mut lo = chunk[0];
        let mut hi = chunk[0];
        for &p in chunk {
            if p.1 < lo.1 || !lo.1.is_finite() {
                lo = p;
            }
            if p.1 > hi.1 || !hi.1.is_finite() {
                hi = p;
            }
        }
        if lo.0 <= hi.0 {
            out.push(lo);
            if hi != lo {
                out.push(hi);
            }
        } else {
            out.push(hi);
            out.push(lo);
        }
    }
    out
}

fn column_points(t: &[f64], y: &[f64], t0: f64) -> Vec<(f64, f64)> {
    t.iter().zip(y).map(|(&t, &y)| (t - t0, y)).collect()
}

fn color_of(model: &ModelInfo, name: &str) -> RGBColor {
    let i = model
        .chambers
        .iter()
        .map(|c| c.name.as_str())
        .chain(model.vessels.iter().map(|v| v.0.as_str()))
        .position(|n| n == name)
        .unwrap_or(0);
    style::compartment(model.role(name), i)
}

fn grid_dims(n: usize, max_cols: usize) -> (usize, usize) {
    let cols = n.clamp(1, max_cols);
    (n.div_ceil(cols).max(1), cols)
}

// ---------------------------------------------------------------------------------------------
// Waveforms

pub(crate) struct Waveforms {
    pub table: Table,
    pub model: ModelInfo,
    pub whole_run: bool,
}

impl Waveforms {
    fn panels(&self) -> Vec<Vec<LineChart>> {
        let t = self.table.time().unwrap_or(&[]);
        let t0 = if self.whole_run { 0.0 } else { t.first().copied().unwrap_or(0.0) };
        let x_desc = if self.whole_run { "time (s)" } else { "time in cycle (s)" };
        let buckets = if self.whole_run { 1500 } else { 2500 };
        let width = if self.whole_run { 2 } else { 3 };
        let mut pressure: [Vec<Series>; 3] = Default::default();
        let mut volume: [Vec<Series>; 3] = Default::default();
        for c in &self.model.chambers {
            let s = side(&self.model, &c.name);
            let color = color_of(&self.model, &c.name);
            if let Some(p) = c.pressure.as_deref().and_then(|p| self.table.get(p)) {
                let mut ser = Series::line(c.name.clone(), color, decimate(column_points(t, p, t0), buckets));
                ser.width = width;
                pressure[s].push(ser);
            }
            if let Some(v) = c.volume.as_deref().and_then(|v| self.table.get(v)) {
                let mut ser = Series::line(c.name.clone(), color, decimate(column_points(t, v, t0), buckets));
                ser.width = width;
                volume[s].push(ser);
            }
        }
        for (name, col) in &self.model.vessels {
            if let Some(p) = self.table.get(col) {
                let mut ser = Series::line(name.clone(), color_of(&self.model, name), decimate(column_points(t, p, t0), buckets));
                ser.width = width;
                ser.dashed = false;
                pressure[side(&self.model, name)].push(ser);
            }
        }
        let sides: Vec<usize> = (0..3).filter(|&s| !pressure[s].is_empty() || !volume[s].is_empty()).collect();
        let any_volume = sides.iter().any(|&s| !volume[s].is_empty());
        let any_pressure = sides.iter().any(|&s| !pressure[s].is_empty());
        let mut rows = Vec::new();
        if any_pressure {
            rows.push(
                sides
                    .iter()
                    .map(|&s| {
                        let mut c = LineChart::new(format!("{}: pressure", SIDE_NAMES[s]), x_desc, "pressure (mmHg)");
                        c.series = pressure[s].clone();
                        c
                    })
                    .collect(),
            );
        }
        if any_volume {
            rows.push(
                sides
                    .iter()
                    .map(|&s| {
                        let title = match s {
                            0 => "Left heart: volume",
                            1 => "Right heart: volume",
                            _ => "Other: volume",
                        };
                        let mut c = LineChart::new(title, x_desc, "volume (ml)");
                        c.series = volume[s].clone();
                        c
                    })
                    .collect(),
            );
        }
        rows
    }
}

impl Figure for Waveforms {
    fn name(&self) -> String {
        if self.whole_run { "waveforms_run" } else { "waveforms" }.into()
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let model = self.model.name.as_deref().map(|n| format!(" ({n})")).unwrap_or_default();
        let title = if self.whole_run {
            format!("Whole run from t = 0: approach to periodic steady state{model}")
        } else {
            format!("Final cycle at periodic steady state{model}")
        };
        let area = titled(root, &title, style::TITLE)?;
        let rows = self.panels();
        if rows.is_empty() {
            return Ok(());
        }
        let cells = area.split_evenly((rows.len(), rows[0].len()));
        for (i, chart) in rows.iter().flatten().enumerate() {
            line_chart(&cells[i], chart)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Pressure-volume loops

fn loop_points(table: &Table, c: &Chamber) -> Option<Vec<(f64, f64)>> {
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
fn centroid(p: &[(f64, f64)]) -> Option<(f64, f64)> {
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
fn corner(p: &[(f64, f64)], max_volume: bool, low_pressure: bool) -> Option<(f64, f64)> {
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
fn end_diastole(p: &[(f64, f64)]) -> Option<(f64, f64)> {
    corner(p, true, true)
}

/// End-systole: minimum volume, top of the isovolumic relaxation.
fn end_systole(p: &[(f64, f64)]) -> Option<(f64, f64)> {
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

// ---------------------------------------------------------------------------------------------
// Sweep overlay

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
        // Rows: pressure, volume, PV loop; one column per ventricle within each sweep.
        let mut charts: Vec<Vec<Vec<LineChart>>> = Vec::new(); // [sweep][row][ventricle]
        for sw in &self.sweeps {
            let n = sw.points.len();
            let mut rows = vec![Vec::new(), Vec::new(), Vec::new()];
            for ch in &vent {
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
                rows[0].push(p);
                rows[1].push(v);
                rows[2].push(pv);
            }
            charts.push(rows);
        }
        // Same axes for a row and ventricle across sweeps, so the mechanisms compare at a glance.
        for row in 0..3 {
            for vi in 0..vent.len() {
                let mut xr: Option<(f64, f64)> = None;
                let mut yr: Option<(f64, f64)> = None;
                for s in &charts {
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
        let groups = area.split_evenly((1, self.sweeps.len()));
        let mut heads = Vec::new();
        for (g, sw) in groups.iter().zip(&self.sweeps) {
            let inner = g.margin(0, 0, 8, 8);
            let lo = sw.points.first().map(|p| p.0);
            let hi = sw.points.last().map(|p| p.0);
            let range = match (lo, hi) {
                (Some(a), Some(b)) => format!(": {} {} → {}", sw.parameter, short(a), short(b)),
                _ => String::new(),
            };
            let inner = titled(&inner, &format!("{}{}", sw.study, range), style::PANEL_TITLE + 2.0)?;
            let n = sw.points.len().saturating_sub(1).max(1);
            let legend: Vec<LegendEntry> = sw
                .points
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
                .collect();
            heads.push((inner, legend));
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
        // A thin rule between the sweeps.
        let (w, h) = area.dim_in_pixel();
        for k in 1..self.sweeps.len() {
            let x = (w as usize * k / self.sweeps.len()) as i32;
            area.draw(&PathElement::new(vec![(x, 10), (x, h as i32 - 10)], style::AXIS.mix(0.4).stroke_width(2)))?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Percent change along sweeps

#[derive(Clone, Copy, PartialEq)]
pub(crate) enum ChangeKind {
    Volumes,
    Pressures,
}

fn metric_kind(m: &str) -> Option<(ChangeKind, usize)> {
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
fn shade(base: RGBColor, k: usize) -> RGBColor {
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

// ---------------------------------------------------------------------------------------------
// Scenario studies (labelled points, e.g. lobectomies): grouped bars of percent change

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

// ---------------------------------------------------------------------------------------------
// Heatmaps: local sensitivity, Sobol S1 / ST

fn rows_cols<T>(table: &BTreeMap<String, BTreeMap<String, T>>) -> (Vec<String>, Vec<String>) {
    let mut rows: Vec<String> = table.keys().cloned().collect();
    sort_metrics(&mut rows);
    let mut cols: Vec<String> = table.values().flat_map(|r| r.keys().cloned()).collect();
    cols.sort();
    cols.dedup();
    (rows, cols)
}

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

// ---------------------------------------------------------------------------------------------
// Attribution grid

pub(crate) struct Attribution {
    pub cohorts: Vec<Cohort>,
}

/// Cell edges around grid values: midpoints between neighbours, half a step beyond the ends.
fn edges(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    if n == 0 {
        return Vec::new();
    }
    if n == 1 {
        let d = if v[0] != 0.0 { v[0].abs() * 0.05 } else { 0.5 };
        return vec![v[0] - d, v[0] + d];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(v[0] - (v[1] - v[0]) / 2.0);
    for i in 0..n - 1 {
        e.push((v[i] + v[i + 1]) / 2.0);
    }
    e.push(v[n - 1] + (v[n - 1] - v[n - 2]) / 2.0);
    e
}

fn nearest(v: &[f64], x: f64) -> Option<usize> {
    v.iter().enumerate().filter(|(_, a)| a.is_finite()).min_by(|a, b| (a.1 - x).abs().total_cmp(&(b.1 - x).abs())).map(|(i, _)| i)
}

const REGION: RGBColor = RGBColor(255, 40, 140);

impl Attribution {
    fn panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, c: &Cohort) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = titled(area, &c.name, style::PANEL_TITLE)?;
        let (w, _) = area.dim_in_pixel();
        let (plot_area, bar_area) = area.split_horizontally(w.saturating_sub(150));
        let xe = edges(&c.x);
        let ye = edges(&c.y);
        if xe.len() < 2 || ye.len() < 2 {
            return Ok(());
        }
        let (x0, x1) = (xe[0].min(xe[xe.len() - 1]), xe[0].max(xe[xe.len() - 1]));
        let (y0, y1) = (ye[0].min(ye[ye.len() - 1]), ye[0].max(ye[ye.len() - 1]));
        let vals: Vec<f64> = c.objective.iter().flatten().copied().filter(|v| v.is_finite()).collect();
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let log = lo > 0.0 && hi / lo > 10.0;
        let tr = move |v: f64| if log { v.log10() } else { v };
        let (tlo, thi) = if vals.is_empty() { (0.0, 1.0) } else { (tr(lo), tr(hi)) };
        let (tlo, thi) = if thi > tlo { (tlo, thi) } else { panel::padded((tlo, thi), 0.0) };
        let cmap = move |t: f64| style::viridis((t - tlo) / (thi - tlo));

        let mut chart = ChartBuilder::on(&plot_area)
            .margin(10)
            .margin_right(16)
            .x_label_area_size(66)
            .y_label_area_size(96)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let xd = panel::decimals(x1 - x0, 6);
        let yd = panel::decimals(y1 - y0, 6);
        let xfmt = move |v: &f64| fixed(*v, xd);
        let yfmt = move |v: &f64| fixed(*v, yd);
        chart
            .configure_mesh()
            .disable_mesh()
            .axis_style(style::AXIS.stroke_width(2))
            .x_desc(c.x_name.clone())
            .y_desc(c.y_name.clone())
            .label_style(font(style::TICK))
            .axis_desc_style(font(style::AXIS_DESC))
            .x_labels(7)
            .y_labels(7)
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .draw()?;
        for (j, row) in c.objective.iter().enumerate().take(c.y.len()) {
            chart.draw_series(
                row.iter()
                    .enumerate()
                    .take(c.x.len())
                    .filter(|(_, v)| v.is_finite())
                    .map(|(i, v)| Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], cmap(tr(*v)).filled())),
            )?;
        }
        // The confidence region's outline: cell edges between a region cell and a non-region cell.
        let mut inside = vec![vec![false; c.x.len()]; c.y.len()];
        for &(x, y) in &c.region {
            if let (Some(i), Some(j)) = (nearest(&c.x, x), nearest(&c.y, y)) {
                inside[j][i] = true;
            }
        }
        let is_in = |i: isize, j: isize| {
            i >= 0 && j >= 0 && (j as usize) < inside.len() && (i as usize) < c.x.len() && inside[j as usize][i as usize]
        };
        let mut segs = Vec::new();
        for j in 0..c.y.len() {
            for i in 0..c.x.len() {
                if !inside[j][i] {
                    continue;
                }
                let (ii, jj) = (i as isize, j as isize);
                if !is_in(ii - 1, jj) {
                    segs.push([(xe[i], ye[j]), (xe[i], ye[j + 1])]);
                }
                if !is_in(ii + 1, jj) {
                    segs.push([(xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1])]);
                }
                if !is_in(ii, jj - 1) {
                    segs.push([(xe[i], ye[j]), (xe[i + 1], ye[j])]);
                }
                if !is_in(ii, jj + 1) {
                    segs.push([(xe[i], ye[j + 1]), (xe[i + 1], ye[j + 1])]);
                }
            }
        }
        chart.draw_series(segs.iter().map(|s| PathElement::new(s.to_vec(), REGION.stroke_width(4))))?;
        if let Some((bx, by, _)) = c.best {
            let plot = chart.plotting_area();
            let (px, py) = plot.map_coordinate(&(bx, by));
            let base = plot_area.get_base_pixel();
            let (px, py) = (px - base.0, py - base.1);
            panel::star(&plot_area, (px, py), 16, 2)?;
        }
        let (_, bh) = bar_area.dim_in_pixel();
        let cb =
            Colorbar { lo: tlo, hi: thi, label: if log { "log10 objective".into() } else { "objective".into() }, color: Box::new(cmap) };
        colorbar(&bar_area, &cb, (10, 14), (24, bh as i32 - 14 - 66 - 10))?;
        Ok(())
    }
}

impl Figure for Attribution {
    fn name(&self) -> String {
        "attribution".into()
    }
    fn size(&self) -> (u32, u32) {
        crate::attribution_size(self.cohorts.len())
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = titled(root, "Attribution: objective over the grid, best fit and confidence region", style::TITLE)?;
        let legend = vec![
            LegendEntry {
                label: "best fit".into(),
                swatches: vec![Swatch { color: style::TEXT, dashed: false, marker: Marker::Star, line: false }],
            },
            LegendEntry {
                label: "confidence region (outline)".into(),
                swatches: vec![Swatch { color: REGION, dashed: false, marker: Marker::None, line: true }],
            },
        ];
        let lh = legend_height(&area, &legend);
        let (top, body) = area.split_vertically(lh);
        draw_legend(&top, &legend)?;
        let (r, c) = grid_dims(self.cohorts.len(), crate::ATTRIBUTION_COLUMNS);
        let cells = body.split_evenly((r, c));
        for (cell, cohort) in cells.iter().zip(&self.cohorts) {
            self.panel(cell, cohort)?;
        }
        Ok(())
    }
}

/// A caption for each figure, used by the report.
pub(crate) fn caption(name: &str) -> String {
    match crate::figure_kind(name) {
        "waveforms" => "Chamber pressures and volumes, aortic (AO) and pulmonary artery (PA) pressure over the final cycle at periodic steady state.".into(),
        "waveforms_run" => "The same waveforms over the whole run from the initial state: the approach to periodic steady state.".into(),
        "pv_loops" => "Pressure–volume loops of the four chambers over the final cycle (● end-diastole, ■ end-systole).".into(),
        "sweep_overlay" => "LV and RV pressure, volume and PV loops at points along each sweep, light to dark in the direction of the sweep; the arrow joins the first and last loops' centroids.".into(),
        "change_volumes" => "Percent change against baseline of the ventricular volumes and ejection fractions along each sweep.".into(),
        "change_pressures" => "Percent change against baseline of the ventricular and arterial pressures along each sweep.".into(),
        "local_sensitivity" => "Local sensitivity σ = (Δy/y)/(Δx/x): percent change of each output for a 1 % change of each parameter.".into(),
        "sobol_s1" => "First-order Sobol indices S1 with their confidence intervals; compare along a row (one output).".into(),
        "sobol_st" => "Total Sobol indices ST with their confidence intervals; ST − S1 is the share of interactions.".into(),
        "sobol_convergence" => "Sobol indices against the number of base samples (log scale), with confidence intervals as bars.".into(),
        "attribution" => "Attribution study: the objective over the grid of the two mechanisms, the best fit (star) and the grid points inside the confidence region (outlined).".into(),
        n if n.starts_with("scenarios_") => "Percent change against baseline for each named scenario of the study.".into(),
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_keeps_equal_steps_and_both_ends() {
        assert_eq!(spread(5, 6), vec![0, 1, 2, 3, 4]);
        assert_eq!(spread(10, 6), vec![0, 3, 6, 9]);
        assert_eq!(spread(46, 6), vec![0, 9, 18, 27, 36, 45]);
        assert_eq!(spread(50, 6), vec![0, 7, 14, 21, 28, 35, 42, 49]);
        // 12 points: 11 steps has no divisor in 3..=7, so 6 points rounded.
        let v = spread(12, 6);
        assert_eq!((v.len(), v[0], v[5]), (6, 0, 11));
    }

    #[test]
    fn decimation_keeps_the_envelope() {
        let pts: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, ((i as f64) * 0.37).sin() * (i as f64))).collect();
        let hi = pts.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let lo = pts.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        let d = decimate(pts, 500);
        assert!(d.len() <= 1000);
        assert_eq!(d.iter().map(|p| p.1).fold(f64::MIN, f64::max), hi);
        assert_eq!(d.iter().map(|p| p.1).fold(f64::MAX, f64::min), lo);
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0), "x order kept");
    }

    #[test]
    fn metrics_sort_in_the_design_order_and_have_units() {
        let mut v: Vec<String> = ["mPAP", "RVEF", "LVEDV", "ZZ", "CO"].map(String::from).to_vec();
        sort_metrics(&mut v);
        assert_eq!(v, ["LVEDV", "RVEF", "mPAP", "CO", "ZZ"]);
        assert_eq!(metric_unit("LVEF"), "%");
        assert_eq!(metric_unit("RVESV"), "ml");
        assert_eq!(metric_unit("mPAP"), "mmHg");
        assert_eq!(metric_unit("CO"), "l/min");
        assert_eq!(metric_kind("LVSV").map(|k| k.1), Some(2));
        assert!(metric_kind("mPAP").map(|k| k.0) == Some(ChangeKind::Pressures));
    }
}
