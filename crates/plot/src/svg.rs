//! SVG output: plotters' SVG backend for every shape, with text drawn as glyph outlines of the
//! bundled font instead of `<text>` elements, so an SVG renders identically without the font
//! installed (and matches the PNG, which rasterises the same glyphs).
//!
//! The wrapper passes each text run to the SVG backend as a placeholder (keeping its place in
//! the drawing order) and, once the document is finished, swaps every placeholder element for
//! `<use>` references to glyph paths collected once in `<defs>`.

use crate::fonts;
use crate::layer::{Drawn, Layer, Layered};
use ab_glyph::{Font, ScaleFont};
use plotters::prelude::SVGBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendTextStyle, DrawingBackend, DrawingErrorKind, FontTransform};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Text runs and glyph definitions gathered while drawing.
#[derive(Default)]
pub(crate) struct TextSink {
    runs: Vec<String>,
    glyphs: BTreeMap<String, String>,
}

const MARK_OPEN: char = '\u{E000}';
const MARK_CLOSE: char = '\u{E001}';

/// The layer over plotters' SVG backend.
pub(crate) struct OutlineSvg<'a> {
    sink: &'a RefCell<TextSink>,
}

impl<'a> OutlineSvg<'a> {
    pub(crate) fn new(buf: &'a mut String, size: (u32, u32), sink: &'a RefCell<TextSink>) -> Layered<SVGBackend<'a>, OutlineSvg<'a>> {
        Layered::new(SVGBackend::with_string(buf, size), OutlineSvg { sink })
    }
}

fn num(v: f64) -> String {
    let r = (v * 100.0).round() / 100.0;
    let r = if r == 0.0 { 0.0 } else { r };
    let s = format!("{r:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn hex(c: BackendColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.rgb.0, c.rgb.1, c.rgb.2)
}

impl<'a, 'b> Layer<SVGBackend<'b>> for OutlineSvg<'a> {
    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        inner: &mut SVGBackend<'b>,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Drawn<SVGBackend<'b>> {
        let color = style.color();
        if color.alpha == 0.0 || text.is_empty() {
            return Ok(());
        }
        // Placement follows plotters' own pixel text path (plotters-backend `draw_text` with the
        // ab_glyph font): the anchor shifts by the layout box, the baseline sits size/2 below
        // the box top, and the whole run is then rotated about the anchor point.
        let ((min_x, min_y), (max_x, max_y)) = style.layout_box(text).map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = (max_x - min_x, max_y - min_y);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let size = style.size();
        let rotate = match style.transform() {
            FontTransform::None => 0,
            FontTransform::Rotate90 => 90,
            FontTransform::Rotate180 => 180,
            FontTransform::Rotate270 => 270,
        };
        let (tag, font) = fonts::face(style.style());
        let scaled = font.as_scaled(size as f32);
        let k = scaled.h_scale_factor() as f64;

        let mut sink = self.sink.borrow_mut();
        let mut uses = String::new();
        let mut pen = 0f32;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                pen += scaled.kern(p, id);
            }
            prev = Some(id);
            let key = format!("{tag}{}", id.0);
            let known = sink.glyphs.contains_key(&key);
            if known || {
                match fonts::glyph_path(&font, id) {
                    Some(d) => {
                        sink.glyphs.insert(key.clone(), d);
                        true
                    }
                    None => false,
                }
            } {
                let _ = write!(uses, "<use xlink:href=\"#{key}\" x=\"{}\"/>", num(pen as f64 / k));
            }
            pen += scaled.h_advance(id);
        }
        let mut run = String::new();
        let mut transform = format!("translate({} {})", pos.0, pos.1);
        if rotate != 0 {
            let _ = write!(transform, " rotate({rotate})");
        }
        let _ = write!(
            transform,
            " translate({} {}) scale({} {})",
            dx - min_x,
            num(dy as f64 - min_y as f64 + size / 2.0),
            num_k(k),
            num_k(-k)
        );
        let _ = write!(run, "<g transform=\"{transform}\" fill=\"{}\"", hex(color));
        if color.alpha < 1.0 {
            let _ = write!(run, " fill-opacity=\"{}\"", num(color.alpha));
        }
        let _ = writeln!(run, ">{uses}</g>");
        let index = sink.runs.len();
        sink.runs.push(run);
        drop(sink);
        let marker = format!("{MARK_OPEN}{index}{MARK_CLOSE}");
        inner.draw_text(&marker, style, pos)
    }
}

fn num_k(v: f64) -> String {
    format!("{v:.6}")
}

/// Replaces the placeholder `<text>` elements by outlined runs and adds the glyph definitions.
pub(crate) fn finish(svg: &str, sink: TextSink) -> String {
    let mut out = String::with_capacity(svg.len() * 2);
    let root_end = "xmlns=\"http://www.w3.org/2000/svg\">\n";
    let mut rest = svg;
    if let Some(at) = svg.find(root_end) {
        out.push_str(&svg[..at]);
        out.push_str("xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\">\n<defs>\n");
        for (id, d) in &sink.glyphs {
            let _ = writeln!(out, "<path id=\"{id}\" d=\"{d}\"/>");
        }
        out.push_str("</defs>\n");
        rest = &svg[at + root_end.len()..];
    }
    while let Some(start) = rest.find("<text") {
        let Some(open) = rest[start..].find(MARK_OPEN) else {
            break;
        };
        let open = start + open;
        let Some(close) = rest[open..].find(MARK_CLOSE) else {
            break;
        };
        let close = open + close;
        let Some(end) = rest[close..].find("</text>") else {
            break;
        };
        let mut end = close + end + "</text>".len();
        if rest[end..].starts_with('\n') {
            end += 1;
        }
        out.push_str(&rest[..start]);
        let index: Option<usize> = rest[open + MARK_OPEN.len_utf8()..close].parse().ok();
        if let Some(run) = index.and_then(|i| sink.runs.get(i)) {
            out.push_str(run);
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_become_outlined_runs_and_glyphs_are_defined() {
        let svg = format!(
            "<svg width=\"10\" height=\"10\" viewBox=\"0 0 10 10\" xmlns=\"http://www.w3.org/2000/svg\">\n\
             <rect x=\"0\"/>\n<text x=\"1\" y=\"2\">{MARK_OPEN}0{MARK_CLOSE}</text>\n<rect x=\"1\"/>\n</svg>\n"
        );
        let mut sink = TextSink::default();
        sink.runs.push("<g>RUN</g>\n".into());
        sink.glyphs.insert("r36".into(), "M0 0Z".into());
        let out = finish(&svg, sink);
        assert!(out.contains("xmlns:xlink=\"http://www.w3.org/1999/xlink\""));
        assert!(out.contains("<defs>\n<path id=\"r36\" d=\"M0 0Z\"/>\n</defs>"));
        assert!(out.contains("<rect x=\"0\"/>\n<g>RUN</g>\n<rect x=\"1\"/>"), "{out}");
        assert!(!out.contains("<text"));
    }
}
