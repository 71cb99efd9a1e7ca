// Shared helpers; each test file includes this with `mod common;`.
#![allow(dead_code)]

use circuitc_expr::{parse, Dim, ErrorKind, ExprError, Quantity};

/// A lookup over a fixed table of names.
pub fn env<'a>(vars: &'a [(&'a str, Quantity)]) -> impl FnMut(&str) -> Option<Quantity> + 'a {
    move |name| vars.iter().find(|(n, _)| *n == name).map(|(_, q)| *q)
}

pub fn eval_with(src: &str, vars: &[(&str, Quantity)]) -> Result<Quantity, ExprError> {
    let e = parse(src)?;
    e.eval(&mut env(vars))
}

pub fn eval(src: &str) -> Quantity {
    eval_with(src, &[]).unwrap_or_else(|e| panic!("`{src}` failed: {e}"))
}

pub fn err(src: &str, vars: &[(&str, Quantity)]) -> ExprError {
    match eval_with(src, vars) {
        Ok(q) => panic!("`{src}` should fail but gave {q}"),
        Err(e) => e,
    }
}

pub fn assert_rel(actual: f64, expected: f64, tol: f64) {
    let scale = expected.abs().max(1e-300);
    assert!(((actual - expected) / scale).abs() <= tol, "{actual} != {expected} (relative tolerance {tol})");
}

pub fn assert_quantity(src: &str, value: f64, dim: Option<Dim>, tol: f64) {
    let q = eval(src);
    assert_eq!(q.dim, dim, "dimension of `{src}`");
    assert_rel(q.value, value, tol);
}

pub fn assert_kind(src: &str, vars: &[(&str, Quantity)], kind: ErrorKind) -> ExprError {
    let e = err(src, vars);
    assert_eq!(e.kind, kind, "`{src}`: {e}");
    e
}

pub fn secs(v: f64) -> Quantity {
    Quantity::with_dim(v, Dim::TIME)
}
