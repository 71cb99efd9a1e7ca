//! Evaluation: arithmetic, names, dimensions and evaluation errors.

mod common;
use circuitc_expr::{parse, Dim, ErrorKind, Quantity};
use common::*;

const EXACT: f64 = 1e-12;

#[test]
fn bare_numbers_have_no_dimension() {
    assert_eq!(eval("0.8"), Quantity::unitless(0.8));
    assert_eq!(eval("1e-6"), Quantity::unitless(1e-6));
    assert_eq!(eval("2.5E3"), Quantity::unitless(2500.0));
    assert_eq!(eval("-3.5"), Quantity::unitless(-3.5));
    assert_eq!(eval(".5"), Quantity::unitless(0.5));
    assert_eq!(eval("2*pi").dim, None);
    assert_rel(eval("2*pi").value, 2.0 * std::f64::consts::PI, EXACT);
}

#[test]
fn parameters_carry_their_dimension() {
    let vars = [("T", secs(0.8))];
    let q = eval_with("0.269*T", &vars).unwrap();
    assert_eq!(q.dim, Some(Dim::TIME));
    assert_rel(q.value, 0.2152, EXACT);
    let q = eval_with("60/T", &vars).unwrap();
    assert_eq!(q.dim, Some(Dim::RATE));
    assert_rel(q.value, 75.0, EXACT);
    let vars = [("HR", Quantity::unitless(75.0))];
    let q = eval_with("60/HR", &vars).unwrap();
    assert_eq!(q, Quantity::unitless(0.8));
}

#[test]
fn dotted_names_are_one_name() {
    let vars = [("RV.Emax", Quantity::with_dim(0.55, Dim::ELASTANCE)), ("RV.Emin", Quantity::with_dim(0.05, Dim::ELASTANCE))];
    let e = parse("(RV.Emax - RV.Emin)/2").unwrap();
    let names: Vec<String> = e.names().into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["RV.Emax", "RV.Emin"]);
    let q = e.eval(&mut env(&vars)).unwrap();
    assert_eq!(q.dim, Some(Dim::ELASTANCE));
    assert_rel(q.value, 0.25, EXACT);
}

#[test]
fn names_in_order_with_spans_excluding_pi_and_t() {
    let src = "10*sin(2*pi*t/T) + A*B.c - A";
    let e = parse(src).unwrap();
    let names = e.names();
    let got: Vec<(&str, &str)> = names.iter().map(|(n, s)| (n.as_str(), &src[s.clone()])).collect();
    assert_eq!(got, [("T", "T"), ("A", "A"), ("B.c", "B.c"), ("A", "A")]);
    assert!(e.uses_time());
    assert!(!parse("2*pi*T").unwrap().uses_time());
    // `t` inside a longer name is not the time variable.
    let e = parse("tau + t2 + x.t").unwrap();
    assert!(!e.uses_time());
    assert_eq!(e.names().len(), 3);
    assert_eq!(e.source(), "tau + t2 + x.t");
}

#[test]
fn bare_number_adopts_the_dimension_it_meets() {
    assert_eq!(eval("0.8 s + 1"), secs(1.8));
    assert_eq!(eval("1 + 0.8 s"), secs(1.8));
    assert_eq!(eval("2 * 3 s"), secs(6.0));
    let q = eval("10*sin(pi/2) + 5 ml/s");
    assert_eq!(q.dim, Some(Dim::FLOW));
    assert_rel(q.value, 15.0, EXACT);
    // Dimensionless by division stays dimensionless (Some), unlike a bare number.
    assert_eq!(eval("1 s / 2 s"), Quantity::with_dim(0.5, Dim::DIMENSIONLESS));
}

#[test]
fn dimension_mismatch_points_at_the_operation() {
    let src = "2 + 0.8 s + 1 ml";
    let e = assert_kind(src, &[], ErrorKind::DimensionMismatch);
    assert_eq!(e.span, 0..src.len());
    assert!(e.message.contains("time (s)"), "{}", e.message);
    assert!(e.message.contains("volume (ml)"), "{}", e.message);

    let src = "3 * (0.8 s - 1 mmHg)";
    let e = assert_kind(src, &[], ErrorKind::DimensionMismatch);
    assert_eq!(&src[e.span.clone()], "0.8 s - 1 mmHg");

    let e = assert_kind("T + 1 ml", &[("T", secs(1.0))], ErrorKind::DimensionMismatch);
    assert_eq!(e.span, 0..8);
    // Percent is dimensionless, not a bare number.
    assert_kind("50 % + 1 ml", &[], ErrorKind::DimensionMismatch);
    assert_kind("min(1 s, 1 ml)", &[], ErrorKind::DimensionMismatch);
}

#[test]
fn function_arguments_must_be_dimensionless() {
    let e = assert_kind("sin(1 s)", &[], ErrorKind::DimensionMismatch);
    assert_eq!(e.span, 4..7);
    assert!(e.message.contains("sin"));
    for f in ["cos", "tan", "exp", "log"] {
        assert_kind(&format!("{f}(2 ml)"), &[], ErrorKind::DimensionMismatch);
    }
    let vars = [("T", secs(0.8)), ("t", secs(0.2))];
    // t/T is dimensionless, so this is fine.
    let q = eval_with("sin(2*pi*t/T)", &vars).unwrap();
    assert_rel(q.value, 1.0, EXACT);
    assert_eq!(q.dim, None);
    assert_eq!(eval("sin(50 %)").dim, None);
    // Exponents too.
    let e = assert_kind("2^(1 s)", &[], ErrorKind::DimensionMismatch);
    assert_eq!(e.span, 2..7);
}

#[test]
fn powers_scale_unit_exponents() {
    assert_eq!(eval("(2 cm)^2"), Quantity::with_dim(4.0, Dim::AREA));
    assert_eq!(eval("(2 cm)^3"), Quantity::with_dim(8.0, Dim::VOLUME));
    assert_eq!(eval("(4 cm^2)^0.5"), Quantity::with_dim(2.0, Dim::LENGTH));
    assert_eq!(eval("pow(2 cm, 2)"), Quantity::with_dim(4.0, Dim::AREA));
    assert_eq!(eval("sqrt(9 cm^2)"), Quantity::with_dim(3.0, Dim::LENGTH));
    assert_eq!(eval("(2 s)^-1"), Quantity::with_dim(0.5, Dim::RATE));
    assert_eq!(eval("(1 s / 2 s)^0.5").dim, Some(Dim::DIMENSIONLESS));
    let e = assert_kind("(2 cm)^0.5", &[], ErrorKind::DimensionMismatch);
    assert_eq!(e.span, 0..10);
    assert_kind("sqrt(2 cm)", &[], ErrorKind::DimensionMismatch);
}

#[test]
fn functions() {
    assert_rel(eval("exp(1)").value, std::f64::consts::E, EXACT);
    assert_rel(eval("log(exp(2))").value, 2.0, EXACT);
    assert_rel(eval("cos(pi)").value, -1.0, EXACT);
    assert_rel(eval("tan(pi/4)").value, 1.0, EXACT);
    assert_eq!(eval("sqrt(16)").value, 4.0);
    assert_eq!(eval("abs(-3 s)"), secs(3.0));
    assert_eq!(eval("min(2 s, 3)"), secs(2.0));
    assert_eq!(eval("max(2, 3 s)"), secs(3.0));
    assert_eq!(eval("pow(2, 10)").value, 1024.0);
    assert_eq!(eval("sin (0)").value, 0.0);
}

#[test]
fn unknown_name_points_at_it() {
    let src = "2 * Emax + 1";
    let e = assert_kind(src, &[], ErrorKind::UnknownName);
    assert_eq!(e.span, 4..8);
    assert!(e.message.contains("`Emax`"));
    // A constant evaluation of a time-dependent expression fails on `t`.
    let e = assert_kind("sin(2*pi*t)", &[], ErrorKind::UnknownName);
    assert_eq!(e.span, 9..10);
    let e = assert_kind("foo(1)", &[], ErrorKind::UnknownName);
    assert_eq!(e.span, 0..3);
}

#[test]
fn division_by_zero_points_at_the_divisor() {
    let src = "1/(T-T)";
    let e = assert_kind(src, &[("T", secs(0.8))], ErrorKind::DivisionByZero);
    assert_eq!(&src[e.span.clone()], "(T-T)");
    let e = assert_kind("3 + 2/0", &[], ErrorKind::DivisionByZero);
    assert_eq!(e.span, 6..7);
    // Not exact zero: a tiny divisor is fine until the result overflows.
    assert_rel(eval("1/1e-300").value, 1e300, 1e-15);
}

#[test]
fn non_finite_results() {
    let e = assert_kind("log(0)", &[], ErrorKind::NonFinite);
    assert_eq!(e.span, 0..6);
    let e = assert_kind("1 + sqrt(-1)", &[], ErrorKind::NonFinite);
    assert_eq!(e.span, 4..12);
    assert_kind("1e300*1e300", &[], ErrorKind::NonFinite);
    assert_kind("10^400", &[], ErrorKind::NonFinite);
    assert_kind("1e400", &[], ErrorKind::NonFinite);
    assert_kind("exp(1000)", &[], ErrorKind::NonFinite);
    let e = assert_kind("2*X", &[("X", Quantity::unitless(f64::NAN))], ErrorKind::NonFinite);
    assert_eq!(e.span, 2..3);
}

#[test]
fn quantity_display_parses_back() {
    for src in ["0.8 s", "5 ml/s", "2/s", "3 /(mmHg*s)", "1.5 mmHg*s/ml", "-2 ml", "7"] {
        let q = eval(src);
        let printed = q.to_string();
        assert_eq!(eval(&printed), q, "{src} -> {printed}");
    }
    assert_eq!(eval("0.5/s").to_string(), "0.5/s");
    assert_eq!(secs(0.8).to_string(), "0.8 s");
}
