//! Against independent references: scipy's Sobol points, SALib's designs and SALib's analysis,
//! all produced by `fixtures/make_fixtures.py` (scipy 1.17, SALib 1.6).

// Index loops read best over parallel arrays of estimates and references.
#![allow(clippy::needless_range_loop)]

use circuitc_gsa::*;
use serde_json::Value;

fn fixture(name: &str) -> Value {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(f64s).collect()
}

#[test]
fn sobol_points_equal_scipy_unscrambled() {
    let fx = fixture("scipy_sobol.json");
    let mut checked = 0;
    for case in fx["cases"].as_array().unwrap() {
        let d = case["d"].as_u64().unwrap() as usize;
        let start = case["start"].as_u64().unwrap();
        let seq = SobolSeq::new(d, None).unwrap();
        let mut p = vec![0.0; d];
        for (i, want) in matrix(&case["points"]).iter().enumerate() {
            seq.point(start + i as u64, &mut p);
            for k in 0..d {
                assert!((p[k] - want[k]).abs() <= 1e-15, "d={d} index {} dim {k}: {} vs scipy {}", start + i as u64, p[k], want[k]);
            }
            checked += 1;
        }
    }
    assert!(checked > 600);
}

#[test]
fn first_sobol_point_is_origin() {
    let seq = SobolSeq::new(7, None).unwrap();
    let mut p = vec![1.0; 7];
    seq.point(0, &mut p);
    assert!(p.iter().all(|&v| v == 0.0));
}

#[test]
fn saltelli_design_equals_salib() {
    let fx = fixture("salib_designs.json");
    for case in fx["cases"].as_array().unwrap() {
        let d = case["dims"].as_u64().unwrap() as usize;
        let n = case["base"].as_u64().unwrap();
        let so = case["second_order"].as_bool().unwrap();
        let skip = case["skip"].as_u64().unwrap();
        let bounds: Vec<Bounds> = matrix(&case["bounds"]).iter().map(|b| Bounds::linear(b[0], b[1])).collect();
        let rows = matrix(&case["rows"]);
        let design = SaltelliDesign::new(n, d, so, skip, None);
        assert_eq!(design.rows(), rows.len() as u64, "D={d} N={n} so={so}");
        assert_eq!(design.rows(), n * if so { 2 * d as u64 + 2 } else { d as u64 + 2 });
        let mut out = vec![0.0; d];
        for (r, want) in rows.iter().enumerate() {
            design.row_mapped(r as u64, &bounds, &mut out);
            for k in 0..d {
                assert!(
                    (out[k] - want[k]).abs() <= 1e-15,
                    "D={d} N={n} so={so} skip={skip} row {r} col {k}: {} vs SALib {}",
                    out[k],
                    want[k]
                );
            }
        }
    }
}

#[test]
fn salib_analyze_point_estimates() {
    let fx = fixture("salib_analyze.json");
    for case in fx["cases"].as_array().unwrap() {
        let name = case["function"].as_str().unwrap();
        let d = case["dims"].as_u64().unwrap() as usize;
        let so = case["second_order"].as_bool().unwrap();
        let y = f64s(&case["outputs"]);
        let s = sobol_indices(&y, d, so, 100, 0.95, 7).unwrap();
        let close = |got: &[f64], want: &[f64], what: &str| {
            for (j, (g, w)) in got.iter().zip(want).enumerate() {
                assert!((g - w).abs() <= 1e-12, "{name} D={d} {what}[{j}]: {g} vs SALib {w}");
            }
        };
        close(&s.s1, &f64s(&case["S1"]), "S1");
        close(&s.st, &f64s(&case["ST"]), "ST");
        // Intervals use a different RNG than numpy's, so only their size is compared: with 100
        // resamples the spread of a bootstrap standard deviation is ~7 %, so a factor of 2 is loose.
        let loose = |got: &[f64], want: &[f64], what: &str| {
            for (j, (g, w)) in got.iter().zip(want).enumerate() {
                if *w > 1e-3 {
                    let ratio = g / w;
                    assert!((0.5..2.0).contains(&ratio), "{name} {what}[{j}]: {g} vs SALib {w}");
                }
            }
        };
        loose(&s.s1_conf, &f64s(&case["S1_conf"]), "S1_conf");
        loose(&s.st_conf, &f64s(&case["ST_conf"]), "ST_conf");
        if so {
            let s2 = s.s2.as_ref().unwrap();
            let s2c = s.s2_conf.as_ref().unwrap();
            let want = case["S2"].as_array().unwrap();
            let want_c = case["S2_conf"].as_array().unwrap();
            for j in 0..d {
                for k in 0..d {
                    match want[j][k].as_f64() {
                        None => assert!(s2[j][k].is_nan(), "S2[{j}][{k}] should be NaN"),
                        Some(w) => {
                            assert!((s2[j][k] - w).abs() <= 1e-12, "{name} S2[{j}][{k}]: {} vs {w}", s2[j][k]);
                            let wc = want_c[j][k].as_f64().unwrap();
                            let ratio = s2c[j][k] / wc;
                            assert!((0.5..2.0).contains(&ratio), "{name} S2_conf[{j}][{k}]: {} vs {wc}", s2c[j][k]);
                        }
                    }
                }
            }
        } else {
            assert!(s.s2.is_none() && s.s2_conf.is_none());
        }
    }
}

#[test]
fn z_value_equals_scipy_norm_ppf() {
    let fx = fixture("norm_ppf.json");
    for (c, z) in f64s(&fx["levels"]).iter().zip(f64s(&fx["z"])) {
        assert!((z_value(*c) - z).abs() <= 1e-12, "conf {c}: {} vs scipy {z}", z_value(*c));
    }
}
