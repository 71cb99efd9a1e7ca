//! `table(...)`: parsing, printing, units, files relative to a base directory, and errors.

use circuitc_expr::{parse, Dim, ErrorKind, Quantity};

fn period(name: &str) -> Option<Quantity> {
    (name == "T").then(|| Quantity::with_dim(0.8, Dim::TIME))
}

#[test]
fn inline_table_with_units() {
    // 3 l/min = 50 ml/s at 100 ms; linear in between; periodic with T = 0.8 s.
    let e = parse("table([0, 100, 300] ms, [0, 3, 0] l/min, period = T)").unwrap();
    let (f, dim) = e.compile_time_fn(&mut period).unwrap();
    assert_eq!(dim, Some(Dim::FLOW));
    assert!((f.eval(0.1) - 50.0).abs() < 1e-12);
    assert!((f.eval(0.05) - 25.0).abs() < 1e-12);
    assert!((f.eval(0.2) - 25.0).abs() < 1e-12);
    assert_eq!(f.eval(0.5), 0.0);
    assert!((f.eval(0.1 + 3.0 * 0.8) - 50.0).abs() < 1e-9);
    // Entries may be expressions over parameters, and the table takes part in arithmetic.
    let e = parse("2*table([0, T/2], [1, 3], period = T) + 1").unwrap();
    // (a unit after the list would require plain numbers: `T/2` already is a time)
    let (f, _) = e.compile_time_fn(&mut period).unwrap();
    assert!((f.eval(0.2) - 5.0).abs() < 1e-12);
    assert_eq!(e.names().iter().filter(|(n, _)| n == "T").count(), 2);
}

#[test]
fn printing_round_trips() {
    for src in [
        "table([0, 0.1, 0.3] s, [0, 50, 0] ml/s, period = T, interp = spline)",
        "table(\"data/inflow.csv\", column = 3, period = 0.8 s)",
        "table([0, 1], [2, 3])",
    ] {
        let printed = parse(src).unwrap().to_string();
        assert_eq!(printed, src);
        assert_eq!(parse(&printed).unwrap().to_string(), printed);
    }
}

#[test]
fn csv_file_relative_to_a_base_directory() {
    let dir = std::env::temp_dir().join(format!("circuitc-expr-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("mri.csv"), "time [ms]; P [mmHg]; Q [ml/s]\n0; 80; 0\n200; 120; 400\n400; 90; 0\n").unwrap();
    let e = parse("table(\"mri.csv\", column = 3, period = T)").unwrap();
    let (f, dim) = e.compile_time_fn_in(&mut period, Some(&dir)).unwrap();
    assert_eq!(dim, Some(Dim::FLOW));
    assert!((f.eval(0.1) - 200.0).abs() < 1e-12);
    // Between the last point (0.4 s) and the next period's first (0.8 s): 0 to 0.
    assert_eq!(f.eval(0.6), 0.0);
    let (p, dim) = parse("table(\"mri.csv\", period = T)").unwrap().compile_time_fn_in(&mut period, Some(&dir)).unwrap();
    assert_eq!(dim, Some(Dim::PRESSURE));
    assert!((p.eval(0.3) - 105.0).abs() < 1e-12);
    // Relative to the working directory without a base directory: not found there.
    let err = e.compile_time_fn(&mut period).unwrap_err();
    assert!(err.message.contains("cannot read the table `mri.csv`"), "{}", err.message);
    let err = parse("table(\"mri.csv\", column = 4)").unwrap().compile_time_fn_in(&mut period, Some(&dir)).unwrap_err();
    assert!(err.message.contains("mri.csv:2:1: expected at least 4 columns"), "{}", err.message);
}

#[test]
fn misuse_is_reported_where_it_is() {
    let err = |src: &str| match parse(src) {
        Err(e) => e,
        Ok(e) => e.compile_time_fn(&mut period).unwrap_err(),
    };
    let e = err("sin([1, 2])");
    assert_eq!((e.span.clone(), e.message.contains("for `table(...)`")), (4..10, true), "{}", e.message);
    let e = err("table([0, 1], [1, 2], periode = T)");
    assert_eq!(e.span, 22..29);
    let e = err("table([0, 1], [1, 2] ml, [3, 4])");
    assert!(e.message.contains("too many arguments"), "{}", e.message);
    let e = err("table([0, 1], [1 mmHg, 2 ml])");
    assert!(e.message.contains("mix units"), "{}", e.message);
    let e = err("table([0, t], [1, 2])");
    assert!(e.message.contains("must not depend on `t`"), "{}", e.message);
    let e = err("table([0, 1], [1, 2], period = 2 ml)");
    assert_eq!(e.kind, ErrorKind::DimensionMismatch);
    let e = err("table([0, 1], [1, 2]");
    assert!(e.message.contains("expected"), "{}", e.message);
    // A constant parameter cannot be a table.
    let e = parse("table([0, 1], [1, 2])").unwrap().eval(&mut period).unwrap_err();
    assert!(e.message.contains("function of the time"), "{}", e.message);
}
