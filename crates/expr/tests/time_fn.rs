//! Compiled functions of time against closed forms.

mod common;
use circuitc_expr::{parse, Dim, ErrorKind, Quantity, TimeFn};
use common::*;
use std::f64::consts::PI;

fn compile(src: &str, vars: &[(&str, Quantity)]) -> (TimeFn, Option<Dim>) {
    parse(src).unwrap().compile_time_fn(&mut env(vars)).unwrap_or_else(|e| panic!("{src}: {e}"))
}

const TS: [f64; 7] = [0.0, 0.05, 0.13, 0.2, 0.4, 0.61, 0.8];

#[test]
fn sine_matches_closed_form() {
    let (f, dim) = compile("10*sin(2*pi*t/T)", &[("T", secs(0.8))]);
    assert_eq!(dim, None);
    for t in TS {
        assert_rel_abs(f.eval(t), 10.0 * (2.0 * PI * t / 0.8).sin());
    }
    let (f, dim) = compile("10*sin(2*pi*t/T) + 5 ml/s", &[("T", secs(0.8))]);
    assert_eq!(dim, Some(Dim::FLOW));
    for t in TS {
        assert_rel_abs(f.eval(t), 10.0 * (2.0 * PI * t / 0.8).sin() + 5.0);
    }
}

fn assert_rel_abs(a: f64, b: f64) {
    assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} != {b}");
}

#[test]
fn compiled_matches_evaluation_with_t_looked_up() {
    let vars = [("T", secs(0.8)), ("Tmax", secs(0.3)), ("P0", Quantity::with_dim(10.0, Dim::PRESSURE))];
    for src in [
        "P0 * (1 - cos(pi*t/Tmax))/2",
        "P0 * exp(-t/T) + 2 mmHg",
        "max(0, sin(2*pi*t/T))^2",
        "min(t, Tmax) / T",
        "(t/T)^1.9 / (1 + (t/T)^1.9)",
        "pow(t + 1 s, 2) - t*t",
        "abs(t - 0.4 s) + sqrt((t + 1 s)^2)",
        "-(t/T)^2 + 3*t/T - 1/(t/T + 1)",
        "3 - t - 2 + t/2/4",
        "tan(t/T) * log(1 + t/T)",
        "2",
        "60/T",
    ] {
        let (f, dim) = compile(src, &vars);
        let e = parse(src).unwrap();
        for t in TS {
            let mut all: Vec<(&str, Quantity)> = vars.to_vec();
            all.push(("t", secs(t)));
            let q = e.eval(&mut env(&all)).unwrap();
            assert_eq!(q.dim, dim, "{src}");
            assert_rel_abs(f.eval(t), q.value);
        }
    }
}

#[test]
fn double_hill_activation() {
    // The double-Hill shape used by elastance chambers, with its closed form.
    let vars = [("T", secs(0.8)), ("tau1", secs(0.269 * 0.8)), ("tau2", secs(0.452 * 0.8))];
    let src = "((t/tau1)^1.32 / (1 + (t/tau1)^1.32)) * (1 / (1 + (t/tau2)^21.9))";
    let (f, dim) = compile(src, &vars);
    assert_eq!(dim, Some(Dim::DIMENSIONLESS));
    for t in TS {
        let g1 = (t / (0.269 * 0.8)).powf(1.32);
        let g2 = (t / (0.452 * 0.8)).powf(21.9);
        assert_rel_abs(f.eval(t), g1 / (1.0 + g1) * (1.0 / (1.0 + g2)));
    }
}

#[test]
fn constants_fold() {
    let (f, dim) = compile("0.269*T", &[("T", secs(0.8))]);
    assert_eq!(dim, Some(Dim::TIME));
    assert_eq!(f.as_constant(), Some(0.269 * 0.8));
    assert_eq!(TimeFn::constant(3.5).eval(123.0), 3.5);
    assert_eq!(TimeFn::constant(3.5).as_constant(), Some(3.5));
    let (f, _) = compile("2*pi*t", &[]);
    assert_eq!(f.as_constant(), None);
}

#[test]
fn t_is_not_looked_up_and_has_dimension_time() {
    let mut asked = Vec::new();
    let e = parse("t + T").unwrap();
    let (f, dim) = e
        .compile_time_fn(&mut |n| {
            asked.push(n.to_string());
            (n == "T").then_some(secs(1.0))
        })
        .unwrap();
    assert_eq!(asked, ["T"]);
    assert_eq!(dim, Some(Dim::TIME));
    assert_eq!(f.eval(2.0), 3.0);
    let e = parse("t + 1 ml").unwrap();
    let err = e.compile_time_fn(&mut |_| None).unwrap_err();
    assert_eq!(err.kind, ErrorKind::DimensionMismatch);
}

#[test]
fn compile_errors() {
    let e = parse("t/(T-T)").unwrap();
    let err = e.compile_time_fn(&mut env(&[("T", secs(1.0))])).unwrap_err();
    assert_eq!(err.kind, ErrorKind::DivisionByZero);
    assert_eq!(err.span, 2..7);
    let e = parse("X*t").unwrap();
    assert_eq!(e.compile_time_fn(&mut |_| None).unwrap_err().kind, ErrorKind::UnknownName);
    // A dimensionful base needs a constant exponent.
    let e = parse("(2 cm)^(t/1 s)").unwrap();
    assert_eq!(e.compile_time_fn(&mut |_| None).unwrap_err().kind, ErrorKind::DimensionMismatch);
    let e = parse("sin(t)").unwrap();
    assert_eq!(e.compile_time_fn(&mut |_| None).unwrap_err().kind, ErrorKind::DimensionMismatch);
    // A singularity at some t is the caller's to notice.
    let (f, _) = compile("1/(t - 1 s)", &[]);
    assert!(f.eval(1.0).is_infinite());
}

#[test]
fn time_fn_is_send_sync_clone() {
    fn check<T: Send + Sync + Clone + std::fmt::Debug>() {}
    check::<TimeFn>();
    check::<circuitc_expr::Expr>();
}
