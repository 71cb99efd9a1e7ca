//! Drawing one figure to PNG bytes and to an SVG document, deterministically.

use crate::bitmap::SmoothBitmap;
use crate::svg::{self, OutlineSvg, TextSink};
use crate::PlotError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::cell::RefCell;

pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Stable file stem under `figures/` (`waveforms` -> `waveforms.png`, `waveforms.svg`).
    fn name(&self) -> String;
    /// Size in pixels (the PNG's size and the SVG's width/height): [`crate::figure_size`].
    fn size(&self) -> (u32, u32) {
        crate::figure_size(&self.name()).unwrap_or((1600, 1000))
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

fn draw_error(figure: &str, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw { figure: figure.to_string(), message: e.to_string() }
}

/// RGB pixels of a figure (white background).
pub(crate) fn pixels<F: Figure>(fig: &F) -> Result<Vec<u8>, PlotError> {
    crate::fonts::register();
    let (w, h) = fig.size();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = SmoothBitmap::new(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_error(&fig.name(), e))?;
        fig.draw(&root).map_err(|e| draw_error(&fig.name(), e))?;
        root.present().map_err(|e| draw_error(&fig.name(), e))?;
    }
    Ok(buf)
}

/// PNG bytes: 8-bit RGB, fixed compression and filter, no timestamps, so output is stable.
pub(crate) fn png<F: Figure>(fig: &F) -> Result<Vec<u8>, PlotError> {
    let (w, h) = fig.size();
    let buf = pixels(fig)?;
    encode_png(&buf, w, h).map_err(|e| draw_error(&fig.name(), e))
}

pub(crate) fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Default);
        enc.set_filter(png::FilterType::Paeth);
        enc.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

/// The SVG document, text outlined with the bundled font.
pub(crate) fn svg<F: Figure>(fig: &F) -> Result<String, PlotError> {
    crate::fonts::register();
    let size = fig.size();
    let sink = RefCell::new(TextSink::default());
    let mut doc = String::new();
    {
        let root = OutlineSvg::new(&mut doc, size, &sink).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_error(&fig.name(), e))?;
        fig.draw(&root).map_err(|e| draw_error(&fig.name(), e))?;
        root.present().map_err(|e| draw_error(&fig.name(), e))?;
    }
    Ok(svg::finish(&doc, sink.into_inner()))
}
