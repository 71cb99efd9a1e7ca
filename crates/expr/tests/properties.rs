//! Property tests: the parser never panics, and printing and re-parsing preserves values.

use circuitc_expr::{parse, ErrorKind, Expr, Quantity};
use proptest::prelude::*;

/// Values for every name the generators use. Bare numbers, so the reference evaluator below need
/// not track dimensions.
const VARS: &[(&str, f64)] = &[("a", 0.5), ("b1", -2.0), ("x_y", 3.0), ("RV.Emax", 1e-3), ("t", 0.25)];

fn lookup(name: &str) -> Option<Quantity> {
    VARS.iter().find(|(n, _)| *n == name).map(|(_, v)| Quantity::unitless(*v))
}

/// Any name at all resolves, so that random input gets as far as evaluation.
fn lookup_any(name: &str) -> Option<Quantity> {
    Some(lookup(name).unwrap_or(Quantity::unitless(1.5)))
}

/// A generated expression tree with its own, independent printer and evaluator.
#[derive(Clone, Debug)]
enum G {
    Num(f64),
    Var(&'static str),
    Pi,
    Neg(Box<G>),
    Bin(char, Box<G>, Box<G>),
    F1(&'static str, Box<G>),
    F2(&'static str, Box<G>, Box<G>),
}

fn gen_tree() -> impl Strategy<Value = G> {
    let leaf = prop_oneof![
        (0u32..2000).prop_map(|x| G::Num(f64::from(x) / 8.0)),
        prop::sample::select(vec![1e-3, 2.5e10, 1e-7, 0.0, 1.0, 2.0]).prop_map(G::Num),
        prop::sample::select(VARS.iter().map(|(n, _)| *n).collect::<Vec<_>>()).prop_map(G::Var),
        Just(G::Pi),
    ];
    leaf.prop_recursive(6, 48, 3, |inner| {
        prop_oneof![
            inner.clone().prop_map(|x| G::Neg(Box::new(x))),
            (prop::sample::select(vec!['+', '-', '*', '/', '^']), inner.clone(), inner.clone()).prop_map(|(op, a, b)| G::Bin(
                op,
                Box::new(a),
                Box::new(b)
            )),
            (prop::sample::select(vec!["sin", "cos", "tan", "exp", "log", "sqrt", "abs"]), inner.clone())
                .prop_map(|(f, x)| G::F1(f, Box::new(x))),
            (prop::sample::select(vec!["min", "max", "pow"]), inner.clone(), inner).prop_map(|(f, a, b)| G::F2(
                f,
                Box::new(a),
                Box::new(b)
            )),
        ]
    })
}

/// Fully parenthesised, with the given spacing, so that this printer does not depend on the
/// precedence rules under test.
fn print(g: &G, sp: &str) -> String {
    match g {
        G::Num(x) => format!("{x:e}"),
        G::Var(n) => n.to_string(),
        G::Pi => "pi".to_string(),
        G::Neg(x) => format!("-({})", print(x, sp)),
        G::Bin(op, a, b) => format!("({}){sp}{op}{sp}({})", print(a, sp), print(b, sp)),
        G::F1(f, x) => format!("{f}({})", print(x, sp)),
        G::F2(f, a, b) => format!("{f}({},{sp}{})", print(a, sp), print(b, sp)),
    }
}

/// What an evaluation should give: a value, or the kind of error.
#[derive(Debug, PartialEq)]
enum Outcome {
    Value(f64),
    Error(ErrorKind),
}

fn pow(x: f64, y: f64) -> f64 {
    // The documented rule: small integer exponents use powi.
    if y.fract() == 0.0 && y.abs() <= 16.0 {
        x.powi(y as i32)
    } else {
        x.powf(y)
    }
}

/// Reference evaluation: left operand, right operand, then the operation; exact zero divisors
/// and non-finite results are errors.
fn reference(g: &G) -> Result<f64, ErrorKind> {
    let fin = |v: f64| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(ErrorKind::NonFinite)
        }
    };
    match g {
        G::Num(x) => Ok(*x),
        G::Var(n) => Ok(lookup(n).unwrap().value),
        G::Pi => Ok(std::f64::consts::PI),
        G::Neg(x) => Ok(-reference(x)?),
        G::Bin(op, a, b) => {
            let a = reference(a)?;
            let b = reference(b)?;
            match op {
                '+' => fin(a + b),
                '-' => fin(a - b),
                '*' => fin(a * b),
                '/' if b == 0.0 => Err(ErrorKind::DivisionByZero),
                '/' => fin(a / b),
                _ => fin(pow(a, b)),
            }
        }
        G::F1(f, x) => {
            let x = reference(x)?;
            fin(match *f {
                "sin" => x.sin(),
                "cos" => x.cos(),
                "tan" => x.tan(),
                "exp" => x.exp(),
                "log" => x.ln(),
                "sqrt" => x.sqrt(),
                _ => x.abs(),
            })
        }
        G::F2(f, a, b) => {
            let a = reference(a)?;
            let b = reference(b)?;
            match *f {
                "min" => Ok(a.min(b)),
                "max" => Ok(a.max(b)),
                _ => fin(pow(a, b)),
            }
        }
    }
}

fn outcome(e: &Expr, lookup: fn(&str) -> Option<Quantity>) -> Outcome {
    match e.eval(&mut |n| lookup(n)) {
        Ok(q) => Outcome::Value(q.value),
        Err(err) => Outcome::Error(err.kind),
    }
}

fn check_error_span(src: &str, span: &std::ops::Range<usize>) {
    assert!(span.start <= span.end && span.end <= src.len(), "{span:?} in {src:?}");
    assert!(src.is_char_boundary(span.start) && src.is_char_boundary(span.end));
}

/// Whatever parses prints canonically, re-parses, prints the same again, and evaluates the same.
fn check_round_trip(src: &str, e: &Expr) {
    let printed = e.to_string();
    let again = parse(&printed).unwrap_or_else(|err| panic!("{src:?} printed as {printed:?}: {err}"));
    assert_eq!(again.to_string(), printed, "printing is idempotent for {src:?}");
    assert_eq!(outcome(&again, lookup_any), outcome(e, lookup_any), "{src:?} vs {printed:?}");
}

/// Tokens of the language, for random input that is more often nearly valid.
const TOKENS: &[&str] = &[
    "1",
    "0.5",
    "2e3",
    "1e-6",
    ".5",
    "7.",
    "a",
    "T",
    "RV.Emax",
    "t",
    "pi",
    "s",
    "ms",
    "mmHg",
    "ml",
    "cm",
    "%",
    "min",
    "+",
    "-",
    "*",
    "/",
    "^",
    "(",
    ")",
    ",",
    "sin(",
    "max(",
    " ",
    "  ",
    "dyn*s/cm^5",
    "^-2",
    "$",
    "é",
    "\n",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn parse_never_panics_on_arbitrary_text(src in any::<String>()) {
        match parse(&src) {
            Ok(e) => check_round_trip(&src, &e),
            Err(err) => check_error_span(&src, &err.span),
        }
    }

    #[test]
    fn parse_never_panics_on_token_soup(tokens in prop::collection::vec(prop::sample::select(TOKENS), 0..24)) {
        let src: String = tokens.concat();
        match parse(&src) {
            Ok(e) => {
                check_round_trip(&src, &e);
                let _ = e.compile_time_fn(&mut |n| lookup_any(n)).map(|(f, _)| f.eval(0.3));
                let _ = e.names();
                let _ = e.uses_time();
            }
            Err(err) => {
                check_error_span(&src, &err.span);
                prop_assert!(!err.message.is_empty());
            }
        }
    }

    #[test]
    fn printed_trees_reparse_to_the_same_value(g in gen_tree(), spaced in any::<bool>()) {
        let src = print(&g, if spaced { " " } else { "" });
        let e = parse(&src).unwrap_or_else(|err| panic!("{src}: {err}"));
        let expected = match reference(&g) {
            Ok(v) => Outcome::Value(v),
            Err(kind) => Outcome::Error(kind),
        };
        prop_assert_eq!(outcome(&e, lookup), expected, "{}", src);
        // The canonical printing, with only the parentheses precedence requires, means the same.
        let canonical = e.to_string();
        let back = parse(&canonical).unwrap();
        prop_assert_eq!(outcome(&back, lookup), outcome(&e, lookup), "{} vs {}", src, canonical);
        // Without `t` a compiled function is a constant folded in the same order.
        if !e.uses_time() {
            if let (Ok((f, _)), Outcome::Value(v)) = (e.compile_time_fn(&mut |n| lookup(n)), outcome(&e, lookup)) {
                prop_assert_eq!(f.as_constant(), Some(v));
            }
        }
    }
}
