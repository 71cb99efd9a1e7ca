//! The bundled DejaVu Sans fonts (Bitstream Vera licence, `assets/LICENSE-DejaVu.txt`).
//!
//! Figures never look up system fonts: the PNG backend rasterises these bytes through plotters'
//! `ab_glyph` font support, and the SVG backend ([`crate::svg`]) writes the same glyphs as paths,
//! so a figure looks the same on every machine and in every viewer.

use ab_glyph::{Font, FontRef, OutlineCurve};
use plotters::style::FontStyle;
use std::sync::Once;

pub(crate) static REGULAR: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
pub(crate) static BOLD: &[u8] = include_bytes!("../assets/DejaVuSans-Bold.ttf");

/// The family name every text style in this crate uses; it is also plotters' default family.
pub(crate) const FAMILY: &str = "sans-serif";

static REGISTER: Once = Once::new();

/// Registers the bundled fonts with plotters (once per process).
pub(crate) fn register() {
    REGISTER.call_once(|| {
        // The bytes are compiled in and known to parse; a failure here is a build defect.
        for (style, bytes) in [(FontStyle::Normal, REGULAR), (FontStyle::Bold, BOLD)] {
            if plotters::style::register_font(FAMILY, style, bytes).is_err() {
                panic!("bundled font does not parse");
            }
        }
    });
}

/// The face for a plotters font style: bold for `Bold`, regular for everything else.
pub(crate) fn face(style: FontStyle) -> (char, FontRef<'static>) {
    let (tag, bytes) = match style {
        FontStyle::Bold => ('b', BOLD),
        _ => ('r', REGULAR),
    };
    (tag, FontRef::try_from_slice(bytes).expect("bundled font parses"))
}

/// A glyph's outline as SVG path data in font units (y up), or `None` for blank glyphs.
pub(crate) fn glyph_path(font: &FontRef<'_>, id: ab_glyph::GlyphId) -> Option<String> {
    let outline = font.outline(id)?;
    let mut d = String::new();
    let mut last: Option<ab_glyph::Point> = None;
    let fmt = |v: f32| {
        let r = (v * 10.0).round() / 10.0;
        if r == r.trunc() {
            format!("{}", r as i64)
        } else {
            format!("{r:.1}")
        }
    };
    for curve in &outline.curves {
        let (start, end) = match curve {
            OutlineCurve::Line(a, b) => (*a, *b),
            OutlineCurve::Quad(a, _, c) => (*a, *c),
            OutlineCurve::Cubic(a, _, _, d) => (*a, *d),
        };
        if last != Some(start) {
            if last.is_some() {
                d.push('Z');
            }
            d.push_str(&format!("M{} {}", fmt(start.x), fmt(start.y)));
        }
        match curve {
            OutlineCurve::Line(_, b) => d.push_str(&format!("L{} {}", fmt(b.x), fmt(b.y))),
            OutlineCurve::Quad(_, b, c) => d.push_str(&format!("Q{} {} {} {}", fmt(b.x), fmt(b.y), fmt(c.x), fmt(c.y))),
            OutlineCurve::Cubic(_, b, c, e) => {
                d.push_str(&format!("C{} {} {} {} {} {}", fmt(b.x), fmt(b.y), fmt(c.x), fmt(c.y), fmt(e.x), fmt(e.y)))
            }
        }
        last = Some(end);
    }
    if d.is_empty() {
        return None;
    }
    d.push('Z');
    Some(d)
}
