//! Reading the corpus's `.expected` files and matching diagnostics against them; shared by
//! the syntax-level runner (crates/syntax/tests/corpus.rs) and the model-level one
//! (tests/corpus/model.rs).
//!
//! An expected file `NAME.EXT.expected` holds `at: LINE:COL` (or `at: FILE:LINE:COL`, FILE a
//! suffix of the name of the file the error points into) and any number of `contains: TEXT`
//! lines, text the rendered diagnostic must hold; `#` starts a comment line.
#![allow(dead_code)]

use circuitc_syntax::Diagnostic;
use std::path::{Path, PathBuf};

pub struct Expected {
    pub at: (Option<String>, usize, usize),
    pub contains: Vec<String>,
}

pub fn parse_expected(path: &Path) -> Expected {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e} (every corpus file needs one)", path.display()));
    let mut at = None;
    let mut contains = Vec::new();
    for line in text.lines() {
        let line = line.trim_end();
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        if let Some(rest) = line.strip_prefix("at: ") {
            let parts: Vec<&str> = rest.rsplitn(3, ':').collect();
            let num = |s: &str| s.parse::<usize>().unwrap_or_else(|_| panic!("{}: bad `at:` line {line:?}", path.display()));
            at = Some(match parts.as_slice() {
                [col, line, file] => (Some(file.to_string()), num(line), num(col)),
                [col, line] => (None, num(line), num(col)),
                _ => panic!("{}: bad `at:` line {line:?}", path.display()),
            });
        } else if let Some(rest) = line.strip_prefix("contains: ") {
            contains.push(rest.to_string());
        } else {
            panic!("{}: unknown line {line:?}", path.display());
        }
    }
    Expected { at: at.unwrap_or_else(|| panic!("{}: no `at:` line", path.display())), contains }
}

/// Why `d` does not match `e`, or `None` when it does.
pub fn mismatch(d: &Diagnostic, e: &Expected) -> Option<String> {
    let rendered = d.render();
    let Some(span) = &d.span else {
        return Some(format!("the error has no location:\n{rendered}"));
    };
    let (line, col) = span.line_col();
    let (file, want_line, want_col) = &e.at;
    if (line, col) != (*want_line, *want_col) {
        return Some(format!("points at {line}:{col}, expected {want_line}:{want_col}:\n{rendered}"));
    }
    if let Some(f) = file {
        if !span.file.name.replace('\\', "/").ends_with(f.as_str()) {
            return Some(format!("points into {}, expected {f}:\n{rendered}", span.file.name));
        }
    }
    for c in &e.contains {
        if !rendered.contains(c.as_str()) {
            return Some(format!("the message lacks {c:?}:\n{rendered}"));
        }
    }
    None
}

pub fn corpus_files(dir: &Path, model: bool) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("tests/corpus exists")
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            let ext = p.extension().and_then(|x| x.to_str()).unwrap_or("");
            p.is_file() && matches!(ext, "cir" | "yaml" | "yml") && name.contains(".model.") == model
        })
        .collect();
    files.sort();
    files
}

/// `missing_eq.cir` -> `missing_eq.cir.expected`.
pub fn expected_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().expect("a file").to_os_string();
    name.push(".expected");
    path.with_file_name(name)
}
