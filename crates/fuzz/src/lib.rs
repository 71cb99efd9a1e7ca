//! What the fuzz targets check, as plain functions so that the same checks also run on stable
//! Rust as ordinary tests (`cargo test -p circuitc-fuzz`, part of `cargo test --workspace`).
//! The cargo-fuzz targets in the repository's `fuzz/` directory call these functions.
//!
//! Every target: the input never makes the code panic, overflow the stack or hang, and an error
//! renders. Beyond that, what is read must write back and read again as the same thing, so the
//! writers and the formatter are fuzzed along with the readers.

use circuitc_syntax::dsl::parse_document;
use circuitc_syntax::write::format_document;
use circuitc_syntax::{circuit_eq, parse_circuit_cir_with, parse_circuit_yaml, to_cir, to_yaml, CircuitAst, SourceFile};
use std::path::Path;

/// Includes never reach the disk while fuzzing.
fn no_files(_: &Path) -> std::io::Result<String> {
    Err(std::io::Error::new(std::io::ErrorKind::NotFound, "includes are not followed while fuzzing"))
}

/// A circuit written as `.cir` and read back is the same circuit.
fn check_cir_roundtrip(ast: &CircuitAst) {
    if ast.is_empty() {
        return; // an empty file is refused, so an empty circuit has no `.cir` form
    }
    let text = to_cir(ast);
    if !circuitc_syntax::write::cir_fits(&text) {
        return; // a name or value longer than a `.cir` line may be (`write_checked` says so)
    }
    match parse_circuit_cir_with(&SourceFile::new("again.cir", text.clone()), &mut no_files) {
        Ok(again) => assert!(circuit_eq(ast, &again), "changed by .cir:\n{text}"),
        Err(d) => panic!("the .cir writer wrote what its reader refuses:\n{}\n{text}", d.render()),
    }
}

/// A circuit written as YAML and read back is the same circuit.
fn check_yaml_roundtrip(ast: &CircuitAst) {
    let text = to_yaml(ast);
    match parse_circuit_yaml(&SourceFile::new("again.yaml", text.clone())) {
        Ok(again) => assert!(circuit_eq(ast, &again), "changed by YAML:\n{text}"),
        Err(d) => panic!("the YAML writer wrote what its reader refuses:\n{}\n{text}", d.render()),
    }
}

/// The YAML front end (`parse_circuit_yaml`).
pub fn yaml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return; // files are read as UTF-8; anything else fails before parsing
    };
    match parse_circuit_yaml(&SourceFile::new("fuzz.yaml", text)) {
        Ok(ast) => {
            check_yaml_roundtrip(&ast);
            check_cir_roundtrip(&ast);
        }
        Err(d) => {
            let _ = d.render();
        }
    }
}

/// The text front end (`.cir`), its writer and its formatter.
pub fn dsl(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let file = SourceFile::new("fuzz.cir", text);
    match parse_circuit_cir_with(&file, &mut no_files) {
        Ok(ast) => {
            check_cir_roundtrip(&ast);
            check_yaml_roundtrip(&ast);
        }
        Err(d) => {
            let _ = d.render();
        }
    }
    if let Ok(doc) = parse_document(&file) {
        let out = format_document(&doc);
        if !circuitc_syntax::write::cir_fits(&out) {
            return; // escapes made a long quoted string longer than a line may be
        }
        match parse_document(&SourceFile::new("fuzz.cir", out.clone())) {
            Ok(again) => assert_eq!(doc.statements, again.statements, "fmt changed:\n{out}"),
            Err(d) => panic!("fmt wrote what the reader refuses:\n{}\n{out}", d.render()),
        }
    }
}

/// The expression and unit parser, its printer and its evaluator.
pub fn expr(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = circuitc_expr::unit_factor(text);
    let Ok(e) = circuitc_expr::parse(text) else {
        return;
    };
    // The canonical print parses back and prints the same.
    let printed = e.to_string();
    let again = circuitc_expr::parse(&printed).unwrap_or_else(|err| panic!("printed `{printed}` does not parse: {err}"));
    assert_eq!(again.to_string(), printed);
    let _ = e.names();
    let _ = e.uses_time();
    let mut any = |name: &str| match name {
        "t" => None,
        "T" => Some(circuitc_expr::Quantity::with_dim(0.8, circuitc_expr::Dim::TIME)),
        _ => Some(circuitc_expr::Quantity::unitless(1.5)),
    };
    let _ = e.eval(&mut any);
    if let Ok((f, _)) = e.compile_time_fn(&mut any) {
        for t in [0.0, 0.1, 0.8, -1.0, 1e9] {
            let _ = f.eval(t);
        }
    }
}
