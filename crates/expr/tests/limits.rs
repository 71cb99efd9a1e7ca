//! Limits against hostile input: errors, never a stack overflow or a hang.

use circuitc_expr::{parse, unit_factor, Dim, ErrorKind, Quantity, MAX_NESTING, MAX_SOURCE_LEN};

fn too_complex(src: &str) {
    match parse(src) {
        Ok(_) => panic!("a {}-byte input should be rejected", src.len()),
        Err(e) => assert_eq!(e.kind, ErrorKind::TooComplex, "{}", e.message),
    }
}

#[test]
fn deep_parentheses_are_rejected_before_parsing() {
    let deep = format!("{}1{}", "(".repeat(100_000), ")".repeat(100_000));
    // Longer than the size limit too; check the nesting limit on its own as well.
    too_complex(&deep);
    let n = MAX_NESTING + 1;
    let src = format!("{}1{}", "(".repeat(n), ")".repeat(n));
    let e = parse(&src).unwrap_err();
    assert_eq!(e.kind, ErrorKind::TooComplex);
    assert_eq!(e.span, MAX_NESTING..MAX_NESTING + 1, "points at the first parenthesis too many");
    let src = format!("{}1", "(".repeat(5000));
    too_complex(&src);
    assert_eq!(unit_factor(&format!("{}s{}", "(".repeat(n), ")".repeat(n))).unwrap_err().kind, ErrorKind::TooComplex);
}

#[test]
fn nesting_at_the_limit_works() {
    let n = MAX_NESTING;
    let src = format!("{}1{}", "(".repeat(n), ")".repeat(n));
    assert_eq!(parse(&src).unwrap().eval(&mut |_| None).unwrap().value, 1.0);
    // The worst shape per level: sum, product, minus and power around each parenthesis.
    let src = format!("{}1{}", "1 + 2*-2^(".repeat(n), ")".repeat(n));
    let e = parse(&src).unwrap();
    // 2^(...) overflows somewhere up the chain; an error either way, not a crash.
    let _ = e.eval(&mut |_| None);
    let (f, _) = e.compile_time_fn(&mut |_| None).unwrap();
    let _ = f.eval(0.0);
    let _ = e.to_string();
    let src = format!("{}t/1 s{}", "sin(".repeat(n), ")".repeat(n));
    let (f, _) = parse(&src).unwrap().compile_time_fn(&mut |_| None).unwrap();
    assert!(f.eval(0.5).is_finite());
}

#[test]
fn long_input_is_rejected() {
    let src = "1+".repeat(MAX_SOURCE_LEN / 2) + "1";
    assert!(src.len() > MAX_SOURCE_LEN);
    too_complex(&src);
}

#[test]
fn long_flat_chains_are_fine() {
    // Just under the size limit: a long sum does not nest.
    let n = (MAX_SOURCE_LEN - 1) / 2;
    let src = "1+".repeat(n) + "1";
    assert_eq!(parse(&src).unwrap().eval(&mut |_| None).unwrap().value, (n + 1) as f64);
    let src = "t/T*".repeat(MAX_SOURCE_LEN / 4 - 1) + "1";
    let (f, dim) = parse(&src)
        .unwrap()
        .compile_time_fn(&mut |n| (n == "T").then_some(Quantity::with_dim(1.0, Dim::TIME)))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(dim, Some(Dim::DIMENSIONLESS));
    assert_eq!(f.eval(1.0), 1.0);
    // A run of minus signs is a repetition too.
    let src = "-".repeat(MAX_SOURCE_LEN - 1) + "1";
    assert_eq!(parse(&src).unwrap().eval(&mut |_| None).unwrap().value, -1.0);
}

#[test]
fn long_power_chains_are_rejected_not_overflowed() {
    // `^` is right-associative, so a chain of them nests.
    let src = "1^".repeat(4000) + "1";
    too_complex(&src);
    let src = "1^-".repeat(2000) + "1";
    too_complex(&src);
    // A moderate chain is fine.
    let src = "1^".repeat(100) + "1";
    assert_eq!(parse(&src).unwrap().eval(&mut |_| None).unwrap().value, 1.0);
}

#[test]
fn hostile_inputs_run_on_a_small_stack() {
    // The worst accepted inputs again, on a thread with a deliberately small stack (256 KiB,
    // an eighth of the default): the recursive passes grow their stack when it runs low.
    let handle = std::thread::Builder::new()
        .stack_size(1 << 18)
        .spawn(|| {
            let n = MAX_NESTING;
            let srcs = [
                format!("{}1{}", "(".repeat(n), ")".repeat(n)),
                format!("{}1{}", "1 + 2*-2^(".repeat(n), ")".repeat(n)),
                "1^".repeat(300) + "1",
                "-".repeat(9000) + "1",
                "1*".repeat(4000) + "1",
            ];
            for s in &srcs {
                if let Ok(e) = parse(s) {
                    let _ = e.eval(&mut |_| None);
                    let _ = e.compile_time_fn(&mut |_| None).map(|(f, _)| f.eval(1.0));
                    let _ = e.to_string();
                }
            }
        })
        .unwrap();
    handle.join().unwrap();
}
