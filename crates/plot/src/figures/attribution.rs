//! The attribution grid: objective, best fit and confidence region per cohort.

use super::*;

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
