//! PNG output: plotters' bitmap backend, with wide strokes drawn anti-aliased.
//!
//! plotters turns a wide polyline into one polygon, which leaves holes and hairline gaps where
//! a curve turns sharply (the corners of a PV loop, steep upstrokes). Here every pixel within
//! half the stroke width of any segment is covered, with a one-pixel soft edge, and each pixel
//! is blended once, so joints neither gap nor darken. Everything else is plotters' own drawing.

use crate::layer::{Drawn, Layer, Layered};
use plotters::prelude::BitMapBackend;
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, DrawingBackend};

/// The layer over plotters' bitmap backend; it holds nothing of its own.
pub(crate) struct SmoothBitmap;

impl SmoothBitmap {
    pub(crate) fn new(buf: &mut [u8], size: (u32, u32)) -> Layered<BitMapBackend<'_>, SmoothBitmap> {
        Layered::new(BitMapBackend::with_buffer(buf, size), SmoothBitmap)
    }
}

fn stroke<'a>(inner: &mut BitMapBackend<'a>, pts: &[(f64, f64)], width: f64, color: BackendColor) -> Drawn<BitMapBackend<'a>> {
    if pts.len() < 2 || color.alpha == 0.0 {
        return Ok(());
    }
    let (w, h) = inner.get_size();
    let r = width / 2.0;
    let pad = r + 1.5;
    let fold = |f: fn(f64, f64) -> f64, init: f64, sel: fn(&(f64, f64)) -> f64| pts.iter().map(sel).fold(init, f);
    let x0 = (fold(f64::min, f64::INFINITY, |p| p.0) - pad).floor().max(0.0) as i64;
    let y0 = (fold(f64::min, f64::INFINITY, |p| p.1) - pad).floor().max(0.0) as i64;
    let x1 = (fold(f64::max, f64::NEG_INFINITY, |p| p.0) + pad).ceil().min(w as f64 - 1.0) as i64;
    let y1 = (fold(f64::max, f64::NEG_INFINITY, |p| p.1) + pad).ceil().min(h as f64 - 1.0) as i64;
    if x1 < x0 || y1 < y0 {
        return Ok(());
    }
    let bw = (x1 - x0 + 1) as usize;
    let bh = (y1 - y0 + 1) as usize;
    let mut cov = vec![0f32; bw * bh];
    for seg in pts.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let sx0 = ((a.0.min(b.0) - pad).floor() as i64).max(x0);
        let sy0 = ((a.1.min(b.1) - pad).floor() as i64).max(y0);
        let sx1 = ((a.0.max(b.0) + pad).ceil() as i64).min(x1);
        let sy1 = ((a.1.max(b.1) + pad).ceil() as i64).min(y1);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        for y in sy0..=sy1 {
            for x in sx0..=sx1 {
                let (px, py) = (x as f64 - a.0, y as f64 - a.1);
                let t = if len2 > 0.0 { ((px * dx + py * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
                let (ex, ey) = (px - t * dx, py - t * dy);
                let d = (ex * ex + ey * ey).sqrt();
                let c = (r + 0.5 - d).clamp(0.0, 1.0) as f32;
                let i = (y - y0) as usize * bw + (x - x0) as usize;
                if c > cov[i] {
                    cov[i] = c;
                }
            }
        }
    }
    for (i, &c) in cov.iter().enumerate() {
        if c > 0.0 {
            let x = x0 + (i % bw) as i64;
            let y = y0 + (i / bw) as i64;
            inner.draw_pixel((x as i32, y as i32), BackendColor { alpha: color.alpha * c as f64, rgb: color.rgb })?;
        }
    }
    Ok(())
}

impl<'a> Layer<BitMapBackend<'a>> for SmoothBitmap {
    fn draw_line<S: BackendStyle>(
        &mut self,
        inner: &mut BitMapBackend<'a>,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Drawn<BitMapBackend<'a>> {
        let horizontal_or_vertical = from.0 == to.0 || from.1 == to.1;
        if style.stroke_width() < 2 || horizontal_or_vertical {
            return inner.draw_line(from, to, style);
        }
        let pts = [(from.0 as f64, from.1 as f64), (to.0 as f64, to.1 as f64)];
        stroke(inner, &pts, style.stroke_width() as f64, style.color())
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        inner: &mut BitMapBackend<'a>,
        path: I,
        style: &S,
    ) -> Drawn<BitMapBackend<'a>> {
        let pts: Vec<(f64, f64)> = path.into_iter().map(|(x, y)| (x as f64, y as f64)).collect();
        // Axis-parallel two-point paths (grid lines, ticks) stay crisp.
        let straight = pts.len() == 2 && (pts[0].0 == pts[1].0 || pts[0].1 == pts[1].1);
        if style.stroke_width() < 2 || straight {
            return inner.draw_path(pts.into_iter().map(|(x, y)| (x as i32, y as i32)), style);
        }
        stroke(inner, &pts, style.stroke_width() as f64, style.color())
    }
}
