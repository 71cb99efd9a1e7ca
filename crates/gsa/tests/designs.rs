//! Properties of the designs that hold by construction: stratification, nets, determinism.

use circuitc_gsa::*;

/// Count how many of `xs` fall into each of `k` equal strata of [0, 1).
fn strata(xs: impl Iterator<Item = f64>, k: usize) -> Vec<usize> {
    let mut c = vec![0; k];
    for x in xs {
        assert!((0.0..1.0).contains(&x), "{x} outside [0, 1)");
        c[((x * k as f64) as usize).min(k - 1)] += 1;
    }
    c
}

#[test]
fn latin_hypercube_one_point_per_stratum() {
    for (n, d, seed) in [(1, 3, 0), (7, 2, 1), (100, 5, 2), (1000, 3, 99)] {
        let pts = latin_hypercube(n, d, seed);
        assert_eq!(pts.len(), n);
        for j in 0..d {
            assert!(pts.iter().all(|p| p.len() == d));
            assert_eq!(strata(pts.iter().map(|p| p[j]), n), vec![1; n], "n={n} dim {j}");
        }
    }
    assert_eq!(latin_hypercube(50, 4, 7), latin_hypercube(50, 4, 7));
    assert_ne!(latin_hypercube(50, 4, 7), latin_hypercube(50, 4, 8));
    assert!(latin_hypercube(0, 4, 7).is_empty());
}

#[test]
fn uniform_is_seeded_and_in_range() {
    let a = uniform(4000, 3, 5);
    assert_eq!(a, uniform(4000, 3, 5));
    assert_ne!(a, uniform(4000, 3, 6));
    for j in 0..3 {
        let c = strata(a.iter().map(|p| p[j]), 4);
        // 1000 expected per quarter; 5 sigma is ~ +-137.
        assert!(c.iter().all(|&k| (860..1140).contains(&k)), "{c:?}");
    }
}

#[test]
fn power_of_two() {
    assert!(is_power_of_two(1) && is_power_of_two(2) && is_power_of_two(1 << 40));
    assert!(!is_power_of_two(0) && !is_power_of_two(3) && !is_power_of_two(1000));
}

#[test]
fn scrambled_sobol_is_still_a_net() {
    // LMS + shift keeps the (t, m, s)-net property: 2^m points have one point per dyadic
    // interval of length 2^-m in each coordinate, and dims 0-1 (t = 0) one per 2^-4 x 2^-4 box.
    let m = 8;
    let n = 1u64 << m;
    let seq = SobolSeq::new(10, Some(31)).unwrap();
    let pts: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut p = vec![0.0; 10];
            seq.point(i, &mut p);
            p
        })
        .collect();
    for j in 0..10 {
        assert_eq!(strata(pts.iter().map(|p| p[j]), n as usize), vec![1; n as usize], "dim {j}");
    }
    let mut boxes = vec![0; 256];
    for p in &pts {
        boxes[(p[0] * 16.0) as usize * 16 + (p[1] * 16.0) as usize] += 1;
    }
    assert!(boxes.iter().all(|&c| c == 1));
    // Scrambling moves the origin and depends on the seed, deterministically.
    assert!(pts[0].iter().all(|&v| v != 0.0));
    let again = SobolSeq::new(10, Some(31)).unwrap();
    let other = SobolSeq::new(10, Some(32)).unwrap();
    let (mut a, mut b) = (vec![0.0; 10], vec![0.0; 10]);
    again.point(5, &mut a);
    other.point(5, &mut b);
    assert_eq!(a, pts[5]);
    assert_ne!(a, b);
}

#[test]
fn sobol_sequence_limits() {
    assert!(SobolSeq::new(0, None).is_err());
    assert!(SobolSeq::new(MAX_DIMS + 1, None).is_err());
    // High dimensions load the larger direction tables; points stay in the unit cube.
    let s = SobolSeq::new(1500, None).unwrap();
    let mut p = vec![0.0; 1500];
    s.point(12345, &mut p);
    assert!(p.iter().all(|v| (0.0..1.0).contains(v)));
    // Unscrambled point 1 is (1/2, ..., 1/2) in every dimension.
    s.point(1, &mut p);
    assert!(p.iter().all(|&v| v == 0.5));
}

#[test]
fn saltelli_rows_structure() {
    let d = 4;
    let design = SaltelliDesign::new(8, d, true, 16, None);
    assert_eq!(design.rows(), 8 * 10);
    let seq = SobolSeq::new(2 * d, None).unwrap();
    let mut base = vec![0.0; 2 * d];
    let mut row = vec![0.0; d];
    for r in 0..design.rows() {
        let (i, kind) = design.row_kind(r);
        seq.point(16 + i, &mut base);
        design.row_unit(r, &mut row);
        let (a, b) = (&base[..d], &base[d..]);
        for j in 0..d {
            let want = match kind {
                RowKind::A => a[j],
                RowKind::B => b[j],
                RowKind::AB(k) => {
                    if j == k {
                        b[j]
                    } else {
                        a[j]
                    }
                }
                RowKind::BA(k) => {
                    if j == k {
                        a[j]
                    } else {
                        b[j]
                    }
                }
            };
            assert_eq!(row[j], want, "row {r} ({kind:?}) col {j}");
        }
    }
    assert_eq!(design.row_kind(0), (0, RowKind::A));
    assert_eq!(design.row_kind(1), (0, RowKind::AB(0)));
    assert_eq!(design.row_kind(5), (0, RowKind::BA(0)));
    assert_eq!(design.row_kind(9), (0, RowKind::B));
    assert_eq!(design.row_kind(10), (1, RowKind::A));
    let first = SaltelliDesign::new(8, d, false, 0, None);
    assert_eq!(first.rows(), 8 * 6);
    assert_eq!(first.row_kind(5), (0, RowKind::B));
    assert!(SaltelliDesign::try_new(0, 3, false, 0, None).is_err());
    assert!(SaltelliDesign::try_new(8, 0, false, 0, None).is_err());
    assert!(SaltelliDesign::try_new(8, MAX_DIMS, false, 0, None).is_err());
    assert!(SaltelliDesign::try_new(8, 3, false, MAX_POINTS, None).is_err());
}

#[test]
fn bounds_validate_and_map() {
    assert!(Bounds::linear(0.0, 1.0).validate().is_ok());
    assert!(Bounds::linear(-1.0, 1.0).validate().is_ok());
    assert!(Bounds::linear(1.0, 1.0).validate().unwrap_err().contains("less than"));
    assert!(Bounds::linear(2.0, 1.0).validate().is_err());
    assert!(Bounds::linear(f64::NAN, 1.0).validate().unwrap_err().contains("finite"));
    assert!(Bounds::linear(0.0, f64::INFINITY).validate().is_err());
    assert!(Bounds::log(0.0, 1.0).validate().unwrap_err().contains("positive"));
    assert!(Bounds::log(-1.0, 1.0).validate().is_err());
    assert!(Bounds::log(0.01, 100.0).validate().is_ok());

    let lin = Bounds::linear(2.0, 6.0);
    assert_eq!(lin.map(0.0), 2.0);
    assert_eq!(lin.map(0.25), 3.0);
    assert_eq!(lin.unmap(5.0), 0.75);
    let log = Bounds::log(0.01, 100.0);
    assert!((log.map(0.0) - 0.01).abs() < 1e-17);
    assert!((log.map(1.0) - 100.0).abs() < 1e-12);
    // Uniform in ln x: the midpoint is the geometric mean, each quarter one decade.
    assert!((log.map(0.5) - 1.0).abs() < 1e-14);
    assert!((log.map(0.75) - 10.0).abs() < 1e-13);
    assert!((log.unmap(0.1) - 0.25).abs() < 1e-15);
    for u in [0.0, 1e-9, 0.3, 0.999999] {
        let x = log.map(u);
        assert!((0.01..=100.0).contains(&x));
        assert!((log.unmap(x) - u).abs() < 1e-12);
    }
    // serde spelling used in study files.
    let b: Bounds = serde_json::from_str(r#"{"lower": 1, "upper": 10, "scale": "log"}"#).unwrap();
    assert_eq!(b, Bounds::log(1.0, 10.0));
    let b: Bounds = serde_json::from_str(r#"{"lower": 1, "upper": 10}"#).unwrap();
    assert_eq!(b.scale, Scale::Linear);
}

#[test]
fn saltelli_warm_anchor_differs_in_one_column() {
    // AB_i starts from its A row, BA_i from its B row: each pair differs only in column i.
    for second_order in [false, true] {
        let d = SaltelliDesign::new(16, 4, second_order, 0, Some(7));
        let (mut x, mut a) = (vec![0.0; 4], vec![0.0; 4]);
        let mut distinct = 0;
        for r in 0..d.rows() {
            match (d.row_kind(r).1, d.warm_anchor(r)) {
                (RowKind::A | RowKind::B, None) => {}
                (RowKind::AB(i) | RowKind::BA(i), Some(anchor)) => {
                    assert_eq!(d.warm_anchor(anchor), None, "an anchor starts cold");
                    d.row_unit(r, &mut x);
                    d.row_unit(anchor, &mut a);
                    // Column i may coincide by chance (rarely, once scrambled).
                    let differ: Vec<usize> = (0..4).filter(|&j| x[j] != a[j]).collect();
                    assert!(differ.is_empty() || differ == [i], "row {r} against its anchor {anchor}: {differ:?}");
                    distinct += usize::from(differ == [i]);
                }
                (kind, anchor) => panic!("row {r} ({kind:?}) has anchor {anchor:?}"),
            }
        }
        let warm_rows = d.rows() - 2 * d.base_samples;
        assert!(distinct as u64 * 4 >= warm_rows * 3, "{distinct} of {warm_rows} warm rows differ from their anchor");
    }
}
