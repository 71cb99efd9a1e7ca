//! Colours, ramps and text sizes shared by every figure.
//!
//! Each chamber and vessel keeps one colour in every figure, by its role: the left heart and
//! the systemic side are reds (oxygenated blood), the right heart and the pulmonary side are blues
//! (deoxygenated), as in the paper's circuit drawing.

use crate::fonts::FAMILY;
use plotters::style::{FontStyle, RGBColor, TextStyle};

pub(crate) const LV: RGBColor = RGBColor(200, 30, 45);
pub(crate) const LA: RGBColor = RGBColor(240, 130, 40);
pub(crate) const AO: RGBColor = RGBColor(120, 20, 70);
pub(crate) const RV: RGBColor = RGBColor(30, 90, 190);
pub(crate) const RA: RGBColor = RGBColor(40, 170, 200);
pub(crate) const PA: RGBColor = RGBColor(100, 60, 170);

pub(crate) const GRID: RGBColor = RGBColor(225, 225, 225);
pub(crate) const AXIS: RGBColor = RGBColor(60, 60, 60);
pub(crate) const TEXT: RGBColor = RGBColor(25, 25, 25);

/// A categorical palette (Tableau 10 order) for parameters and anything without a fixed colour.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The fixed colour of a role (`left_ventricle`, ...), if it has one.
pub(crate) fn role_color(role: Option<&str>) -> Option<RGBColor> {
    match role? {
        "left_ventricle" => Some(LV),
        "left_atrium" => Some(LA),
        "systemic_artery" => Some(AO),
        "right_ventricle" => Some(RV),
        "right_atrium" => Some(RA),
        "pulmonary_artery" => Some(PA),
        _ => None,
    }
}

/// The colour of a compartment: its role's, or a palette entry by its position.
pub(crate) fn compartment(role: Option<&str>, index: usize) -> RGBColor {
    role_color(role).unwrap_or(PALETTE[(index + 4) % PALETTE.len()])
}

pub(crate) fn mix(a: RGBColor, b: RGBColor, t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let f = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * t).round() as u8;
    RGBColor(f(a.0, b.0), f(a.1, b.1), f(a.2, b.2))
}

pub(crate) const WHITE: RGBColor = RGBColor(255, 255, 255);
pub(crate) const BLACK: RGBColor = RGBColor(0, 0, 0);

/// A light-to-dark ramp in one hue, for the points of a sweep (t = 0 first point, 1 last).
pub(crate) fn hue_ramp(base: RGBColor, t: f64) -> RGBColor {
    if t < 0.5 {
        mix(mix(base, WHITE, 0.62), base, t * 2.0)
    } else {
        mix(base, mix(base, BLACK, 0.55), (t - 0.5) * 2.0)
    }
}

fn piecewise(stops: &[(f64, RGBColor)], t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    for w in stops.windows(2) {
        let (t0, c0) = w[0];
        let (t1, c1) = w[1];
        if t <= t1 {
            return mix(c0, c1, if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 });
        }
    }
    stops[stops.len() - 1].1
}

/// Diverging blue-white-red (ColorBrewer RdBu, reversed) for t in [-1, 1], white at 0.
pub(crate) fn diverging(t: f64) -> RGBColor {
    piecewise(
        &[
            (0.0, RGBColor(5, 48, 97)),
            (0.15, RGBColor(33, 102, 172)),
            (0.3, RGBColor(103, 169, 207)),
            (0.42, RGBColor(209, 229, 240)),
            (0.5, RGBColor(250, 250, 250)),
            (0.58, RGBColor(253, 219, 199)),
            (0.7, RGBColor(239, 138, 98)),
            (0.85, RGBColor(178, 24, 43)),
            (1.0, RGBColor(103, 0, 31)),
        ],
        (t + 1.0) / 2.0,
    )
}

/// Sequential white-to-dark-blue (ColorBrewer Blues) for t in [0, 1].
pub(crate) fn sequential(t: f64) -> RGBColor {
    piecewise(
        &[
            (0.0, RGBColor(247, 251, 255)),
            (0.25, RGBColor(198, 219, 239)),
            (0.5, RGBColor(107, 174, 214)),
            (0.75, RGBColor(33, 113, 181)),
            (1.0, RGBColor(8, 48, 107)),
        ],
        t,
    )
}

/// Viridis (perceptually uniform) for t in [0, 1].
pub(crate) fn viridis(t: f64) -> RGBColor {
    piecewise(
        &[
            (0.0, RGBColor(68, 1, 84)),
            (0.125, RGBColor(72, 36, 117)),
            (0.25, RGBColor(59, 82, 139)),
            (0.375, RGBColor(44, 114, 142)),
            (0.5, RGBColor(33, 145, 140)),
            (0.625, RGBColor(40, 174, 128)),
            (0.75, RGBColor(94, 201, 98)),
            (0.875, RGBColor(173, 220, 48)),
            (1.0, RGBColor(253, 231, 37)),
        ],
        t,
    )
}

/// Black or white, whichever reads better on `bg`.
pub(crate) fn ink_on(bg: RGBColor) -> RGBColor {
    let l = 0.299 * bg.0 as f64 + 0.587 * bg.1 as f64 + 0.114 * bg.2 as f64;
    if l < 140.0 {
        WHITE
    } else {
        TEXT
    }
}

pub(crate) fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FAMILY, size).into_font()).color(&TEXT)
}

pub(crate) fn bold(size: f64) -> TextStyle<'static> {
    TextStyle::from((FAMILY, size, FontStyle::Bold).into_font()).color(&TEXT)
}

use plotters::style::IntoFont;

/// Text sizes (pixels) used across figures.
pub(crate) const TITLE: f64 = 30.0;
pub(crate) const PANEL_TITLE: f64 = 24.0;
pub(crate) const AXIS_DESC: f64 = 21.0;
pub(crate) const TICK: f64 = 18.0;
pub(crate) const LEGEND: f64 = 18.0;
pub(crate) const CELL: f64 = 18.0;
