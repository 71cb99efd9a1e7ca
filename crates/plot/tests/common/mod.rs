//! Helpers shared by the plot tests: fixture copies, PNG decoding, blankness checks.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}

/// A fresh scratch copy of fixture `name` for test `test` (figures are written into it).
pub fn scratch(name: &str, test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("circuitc-plot-tests").join(format!("{test}-{}", std::process::id())).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(&fixture(name), &dir);
    dir
}

/// An empty scratch directory.
pub fn empty(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("circuitc-plot-tests").join(format!("{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub struct Image {
    pub width: u32,
    pub height: u32,
    /// RGB or RGBA bytes, `channels` per pixel.
    pub data: Vec<u8>,
    pub channels: usize,
}

pub fn decode_png(bytes: &[u8]) -> Image {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().expect("PNG header");
    let mut data = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut data).expect("PNG data");
    data.truncate(info.buffer_size());
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        other => panic!("unexpected colour type {other:?}"),
    };
    Image { width: info.width, height: info.height, data, channels }
}

impl Image {
    fn pixels(&self) -> impl Iterator<Item = [u8; 3]> + '_ {
        self.data.chunks(self.channels).map(|p| match p.len() {
            1 | 2 => [p[0], p[0], p[0]],
            _ => [p[0], p[1], p[2]],
        })
    }

    pub fn distinct_colours(&self) -> usize {
        let mut seen = vec![0u64; (1 << 24) / 64];
        let mut n = 0;
        for p in self.pixels() {
            let i = (p[0] as usize) << 16 | (p[1] as usize) << 8 | p[2] as usize;
            if seen[i / 64] & (1 << (i % 64)) == 0 {
                seen[i / 64] |= 1 << (i % 64);
                n += 1;
            }
        }
        n
    }

    /// Share of pixels that differ from the background (the top-left pixel's colour).
    pub fn ink_fraction(&self) -> f64 {
        let bg = self.pixels().next().unwrap();
        let n = (self.width * self.height) as f64;
        self.pixels().filter(|p| *p != bg).count() as f64 / n
    }

    /// Share of strongly coloured (saturated) pixels: the data, not the black text and grey grid.
    pub fn colour_fraction(&self) -> f64 {
        let n = (self.width * self.height) as f64;
        self.pixels()
            .filter(|p| {
                let mx = *p.iter().max().unwrap() as i32;
                let mn = *p.iter().min().unwrap() as i32;
                mx - mn > 60
            })
            .count() as f64
            / n
    }
}

/// Asserts a PNG figure file has its stated size and is not blank.
pub fn check_png(path: &Path, size: (u32, u32)) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let img = decode_png(&bytes);
    assert_eq!((img.width, img.height), size, "{}: size", path.display());
    let colours = img.distinct_colours();
    assert!(colours >= 64, "{}: only {colours} distinct colours", path.display());
    let ink = img.ink_fraction();
    assert!(ink > 0.02, "{}: only {:.2} % of pixels drawn", path.display(), ink * 100.0);
    let colour = img.colour_fraction();
    assert!(colour > 0.003, "{}: only {:.2} % coloured pixels", path.display(), colour * 100.0);
}

/// Asserts an SVG figure is well-formed, has its stated size, draws shapes and has no `<text>`
/// (all text is outlined with the bundled font).
pub fn check_svg(path: &Path, size: (u32, u32)) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(root.attribute("width"), Some(size.0.to_string().as_str()));
    assert_eq!(root.attribute("height"), Some(size.1.to_string().as_str()));
    let count = |name: &str| doc.descendants().filter(|n| n.tag_name().name() == name).count();
    assert_eq!(count("text"), 0, "{}: text must be outlined", path.display());
    assert!(count("use") > 20, "{}: too little text", path.display());
    let shapes = count("polyline") + count("rect") + count("polygon") + count("path") + count("circle");
    assert!(shapes > 20, "{}: only {shapes} shapes", path.display());
    // Every glyph reference resolves to a definition in the file.
    let ids: std::collections::BTreeSet<&str> = doc.descendants().filter_map(|n| n.attribute("id")).collect();
    for u in doc.descendants().filter(|n| n.tag_name().name() == "use") {
        let href = u.attribute(("http://www.w3.org/1999/xlink", "href")).expect("xlink:href");
        assert!(ids.contains(&href[1..]), "{}: dangling {href}", path.display());
    }
}
