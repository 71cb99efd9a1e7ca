//! Parsing: precedence, whitespace, units after numbers, and syntax error messages.

mod common;
use circuitc_expr::{parse, ErrorKind, ExprError};
use common::*;

fn syntax_err(src: &str) -> ExprError {
    match parse(src) {
        Ok(e) => panic!("`{src}` should not parse, got {e}"),
        Err(e) => e,
    }
}

#[test]
fn precedence_and_associativity() {
    assert_eq!(eval("2^3^2").value, 512.0);
    assert_eq!(eval("(2^3)^2").value, 64.0);
    assert_eq!(eval("-2^2").value, -4.0);
    assert_eq!(eval("(-2)^2").value, 4.0);
    assert_eq!(eval("2^-1").value, 0.5);
    assert_eq!(eval("2^-1^2").value, 0.5); // 2^(-(1^2))
    assert_eq!(eval("1 + 2 * 3").value, 7.0);
    assert_eq!(eval("(1 + 2) * 3").value, 9.0);
    assert_eq!(eval("8 / 4 / 2").value, 1.0);
    assert_eq!(eval("8 - 4 - 2").value, 2.0);
    assert_eq!(eval("2 * 3 ^ 2").value, 18.0);
    assert_eq!(eval("-3 * -2").value, 6.0);
    assert_eq!(eval("1 - -1").value, 2.0);
    assert_eq!(eval("--2").value, 2.0);
    assert_eq!(eval("2 * -3^2").value, -18.0);
    assert_eq!(eval("-(1 + 2) * 2").value, -6.0);
}

#[test]
fn whitespace_is_free() {
    for src in ["1+2*3", " 1 + 2 * 3 ", "\t1+\n2 *3\r\n", "1+ ( 2*3 )"] {
        assert_eq!(eval(src).value, 7.0, "{src:?}");
    }
    assert_eq!(eval(" min ( 1 , 2 ) ").value, 1.0);
    assert_eq!(eval("0.8 mmHg / ml").value, 0.8);
}

#[test]
fn units_bind_to_their_number() {
    // 100 ml / (2 s): the unit belongs to the 2.
    let q = eval("100 ml / 2 s");
    assert_eq!(q.value, 50.0);
    // The unit ends where a non-unit follows an operator.
    let vars = [("T", secs(2.0))];
    let q = eval_with("0.8 mmHg/ml * T", &vars).unwrap();
    assert_eq!(q.value, 1.6);
    assert_eq!(q.dim, Some(circuitc_expr::Dim::new(1, -4, -1)));
    let q = eval_with("1 ml/s/T", &vars).unwrap();
    assert_eq!(q.value, 0.5);
    // `min` the function is not `min` the unit.
    assert_eq!(eval("60/min(2, 3)").value, 30.0);
    assert_eq!(eval("2 min").value, 120.0);
}

#[test]
fn spec_example_expressions_parse() {
    let vars = [
        ("T", secs(0.8)),
        ("Emax", circuitc_expr::Quantity::unitless(2.0)),
        ("Emin", circuitc_expr::Quantity::unitless(0.06)),
        ("HR", circuitc_expr::Quantity::unitless(75.0)),
        ("t", secs(0.1)),
    ];
    for src in [
        "0.8",
        "0.269*T",
        "0.8 mmHg/ml",
        "103.4 dyn*s/cm^5",
        "0.00061 ml/(dyn/cm^2)",
        "5 cm^2",
        "1.06 g/cm^3",
        "800 ms",
        "60/HR",
        "1e-6",
        "-3.5",
        "2*pi*t/T",
        "10*sin(2*pi*t/T) + 5 ml/s",
        "(Emax - Emin)/2",
        "50 %",
    ] {
        eval_with(src, &vars).unwrap_or_else(|e| panic!("{src}: {e}"));
    }
}

#[test]
fn error_trailing_operator() {
    let e = syntax_err("0.8 *");
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert_eq!(e.span, 5..5);
    assert_eq!(e.expected.as_deref(), Some("a number, a name or `(`"));
    assert_eq!(e.message, "expected a number, a name or `(`, found end of input");
}

#[test]
fn error_unclosed_parenthesis() {
    let e = syntax_err("(1+2");
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert_eq!(e.span, 4..4);
    assert_eq!(e.expected.as_deref(), Some("an operator or `)`"));
}

#[test]
fn error_stray_character() {
    let e = syntax_err("3 $");
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert_eq!(e.span, 2..3);
    assert_eq!(e.expected.as_deref(), Some("an operator or the end of the expression"));
    assert!(e.message.ends_with("found `$`"), "{}", e.message);
    // A multi-byte character is spanned whole.
    let e = syntax_err("1 + é");
    assert_eq!(e.span, 4..6);
}

#[test]
fn error_unit_without_number() {
    let e = syntax_err("mmHg");
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert_eq!(e.span, 0..4);
    assert!(e.message.contains("expected a number before the unit `mmHg`"), "{}", e.message);
    let e = syntax_err("2*L");
    assert_eq!(e.span, 2..3);
    assert!(e.message.contains("before the unit `L`"));
    let e = syntax_err("T/s");
    assert_eq!(e.span, 2..3);
}

#[test]
fn error_unknown_unit_after_number() {
    let e = syntax_err("5 mmhg");
    assert_eq!(e.kind, ErrorKind::UnknownUnit);
    assert_eq!(e.span, 2..6);
    assert!(e.message.contains("`mmhg`"));
    assert!(e.message.contains("mmHg"), "lists the known units");
    // Juxtaposition is not multiplication.
    let e = syntax_err("2 T");
    assert_eq!(e.span, 2..3);
    assert!(e.message.contains("write `*`"));
}

#[test]
fn error_other_positions() {
    let e = syntax_err("");
    assert_eq!((e.span, e.kind), (0..0, ErrorKind::Syntax));
    let e = syntax_err("1 + ");
    assert_eq!(e.span, 4..4);
    let e = syntax_err(")");
    assert_eq!(e.span, 0..1);
    let e = syntax_err("1)");
    assert_eq!(e.span, 1..2);
    let e = syntax_err("min(1 2)");
    assert_eq!(e.span, 6..7);
    assert_eq!(e.expected.as_deref(), Some("an operator, `)` or `,`"));
    let e = syntax_err("2 ^ * 3");
    assert_eq!(e.span, 4..5);
    let e = syntax_err("sin(1, 2)");
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert!(e.message.contains("takes 1 argument"), "{}", e.message);
    let e = syntax_err("max(1)");
    assert!(e.message.contains("takes 2 arguments"), "{}", e.message);
}

#[test]
fn display_is_canonical_and_reparses() {
    for (src, canonical) in [
        ("(Emax-Emin) /2", "(Emax - Emin)/2"),
        ("2^3^2", "2^3^2"),
        ("(2^3)^2", "(2^3)^2"),
        ("-2^2", "-2^2"),
        ("(-2)^2", "(-2)^2"),
        ("a-(b-c)", "a - (b - c)"),
        ("a/(b*c)", "a/(b*c)"),
        ("(a*b)/c", "a*b/c"),
        ("((1))", "1"),
        ("103.4 dyn * s / cm^5", "103.4 dyn*s/cm^5"),
        ("(2 ms)^2", "(2 ms)^2"),
        ("10*sin(2*pi*t/T) + 5 ml/s", "10*sin(2*pi*t/T) + 5 ml/s"),
        ("1e-6", "1e-6"),
        ("0.5/s", "0.5 /s"),
        ("max( a ,b )", "max(a, b)"),
    ] {
        let e = parse(src).unwrap();
        assert_eq!(e.to_string(), canonical, "{src}");
        let again = parse(canonical).unwrap();
        assert_eq!(again.to_string(), canonical);
    }
}

#[test]
fn error_hints() {
    let e = syntax_err("1e");
    assert_eq!(e.span, 1..2);
    assert!(e.message.contains("exponent needs digits"), "{}", e.message);
    // A known unit in a place it cannot be is not called unknown.
    let e = syntax_err("5 ms(");
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert_eq!(e.span, 2..4);
    let e = syntax_err("T(1)");
    assert_eq!(e.kind, ErrorKind::UnknownName);
    assert!(e.message.contains("unknown function `T`"));
    let e = syntax_err("+1");
    assert_eq!(e.span, 0..1);
}
