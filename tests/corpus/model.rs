//! The model-level part of the broken-file corpus: files named `*.model.cir` / `*.model.yaml`
//! in tests/corpus/ hold mistakes that only the element registry and the compiler can find
//! (an unknown kind, parameter or state, a wrong unit, an undeclared node), each with its
//! `.expected` diagnostic. The test shows that these diagnostics point into `.cir` files as
//! well as into YAML; `*.model.cir` study files (with `study` statements) go through the study
//! reader. Also: the `.cir` seed circuit compiles to the same system as the YAML one.
//!
//! Runs from the circuitc crate (it needs circuitc-model and circuitc-compile).

#[path = "expect.rs"]
mod expect;

use circuitc_model::Netlist;
use circuitc_syntax::{parse_circuit_file, read_source, Diagnostic};
use expect::{corpus_files, expected_path, mismatch, parse_expected};
use std::path::{Path, PathBuf};

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus")
}

/// Every diagnostic the file gets, from reading through compiling (a `.cir` study file
/// through the study reader).
fn diagnostics(path: &Path) -> Vec<Diagnostic> {
    if let Some(result) = read_source(path).ok().and_then(|f| {
        let cir = circuitc_syntax::parse_cir_file(&f).ok().filter(|c| !c.studies.is_empty())?;
        Some(circuitc_analysis::study::StudyFile::from_cir(&f, &cir))
    }) {
        return match result {
            Ok(_) => Vec::new(),
            Err(ds) => ds.0,
        };
    }
    let ast = match read_source(path).and_then(|f| parse_circuit_file(&f)) {
        Ok(ast) => ast,
        Err(d) => return vec![d],
    };
    let netlist = match Netlist::from_ast(&ast) {
        Ok(n) => n,
        Err(ds) => return ds.0,
    };
    match circuitc_compile::compile_netlist(&netlist) {
        Ok(_) => Vec::new(),
        Err(ds) => ds.0,
    }
}

#[test]
fn model_level_mistakes_point_into_the_file() {
    let files = corpus_files(&corpus_dir(), true);
    assert!(files.len() >= 8, "the model corpus is missing");
    let mut failures = Vec::new();
    for path in &files {
        let expected = parse_expected(&expected_path(path));
        let ds = diagnostics(path);
        if ds.is_empty() {
            failures.push(format!("{}: compiled without error", path.display()));
        } else if ds.iter().all(|d| mismatch(d, &expected).is_some()) {
            let why: Vec<String> = ds.iter().filter_map(|d| mismatch(d, &expected)).collect();
            failures.push(format!("{}: {}", path.display(), why.join("\n")));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n\n"));
}

fn load(rel: &str) -> Netlist {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel);
    let file = read_source(&path).unwrap_or_else(|d| panic!("{d}"));
    let ast = parse_circuit_file(&file).unwrap_or_else(|d| panic!("{d}"));
    Netlist::from_ast(&ast).unwrap_or_else(|d| panic!("{d}"))
}

#[test]
fn heart_lung_cir_compiles_to_the_yaml_system() {
    let yaml = load("models/heart_lung.yaml");
    let text = load("models/heart_lung.cir");
    let (ry, sy) = circuitc_compile::compile_netlist(&yaml).unwrap_or_else(|d| panic!("{d}"));
    let (rt, st) = circuitc_compile::compile_netlist(&text).unwrap_or_else(|d| panic!("{d}"));
    // Same numbers in, same primitives out; the solver is deterministic, so the metrics agree.
    assert_eq!(format!("{:?}", ry.primitives), format!("{:?}", rt.primitives));
    assert_eq!(ry.globals, rt.globals);
    assert_eq!(ry.simulation, rt.simulation);
    assert_eq!(ry.pressure_metrics, rt.pressure_metrics);
    assert_eq!(ry.cardiac_output, rt.cardiac_output);
    assert_eq!(format!("{sy:?}"), format!("{st:?}"));
}
