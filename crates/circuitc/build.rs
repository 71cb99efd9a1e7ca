//! Finds the end-to-end test files under the repository's `tests/` directory, so that a new
//! file runs without being registered anywhere: `tests/e2e.rs` includes the module list written
//! here. A file is a test file when it has a `#[test]` (or a `proptest!` block); other files
//! (`common.rs`, `corpus/expect.rs`) are helpers that test files declare as modules themselves.
//! `tests/NAME.rs` becomes module `NAME`, `tests/DIR/NAME.rs` module `DIR_NAME`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap()).join("../../tests");
    // A directory here is scanned recursively: a new, changed or deleted file reruns this script.
    println!("cargo:rerun-if-changed={}", root.display());
    let mut files = Vec::new();
    collect(&root, &mut files);
    files.sort();
    let mut out = String::new();
    let mut names = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        if !is_test_file(&text) {
            continue;
        }
        let rel = f.strip_prefix(&root).unwrap();
        let name: Vec<String> = rel.with_extension("").iter().map(|c| c.to_string_lossy().replace(['-', '.'], "_")).collect();
        let name = name.join("_");
        if names.contains(&name) {
            panic!("two test files under tests/ map to the module `{name}`; rename one");
        }
        writeln!(out, "#[path = {:?}]\nmod {name};", f.canonicalize().unwrap().display().to_string()).unwrap();
        names.push(name);
    }
    let dest = PathBuf::from(std::env::var_os("OUT_DIR").unwrap()).join("e2e_tests.rs");
    std::fs::write(dest, out).unwrap();
}

fn collect(dir: &Path, files: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            collect(&p, files);
        } else if p.extension().is_some_and(|x| x == "rs") {
            files.push(p);
        }
    }
}

fn is_test_file(text: &str) -> bool {
    text.lines().map(str::trim_start).any(|l| l.starts_with("#[test]") || l.starts_with("proptest!"))
}
