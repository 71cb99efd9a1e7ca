//! Sobol indices of functions whose indices are known in closed form, and the error paths.

// Index loops read best over parallel arrays of estimates and references.
#![allow(clippy::needless_range_loop)]

use circuitc_gsa::*;
use std::f64::consts::PI;

fn evaluate(design: &SaltelliDesign, bounds: &[Bounds], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let mut x = vec![0.0; design.dims];
    (0..design.rows())
        .map(|r| {
            design.row_mapped(r, bounds, &mut x);
            f(&x)
        })
        .collect()
}

const A: f64 = 7.0;
const B: f64 = 0.1;

fn ishigami(x: &[f64]) -> f64 {
    x[0].sin() + A * x[1].sin().powi(2) + B * x[2].powi(4) * x[0].sin()
}

/// Ishigami & Homma (1990) variances for x_i ~ U(-pi, pi).
struct IshigamiExact {
    s1: [f64; 3],
    st: [f64; 3],
    s13: f64,
}

fn ishigami_exact() -> IshigamiExact {
    let v1 = 0.5 * (1.0 + B * PI.powi(4) / 5.0).powi(2);
    let v2 = A * A / 8.0;
    let v13 = B * B * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = v1 + v2 + v13;
    IshigamiExact { s1: [v1 / v, v2 / v, 0.0], st: [(v1 + v13) / v, v2 / v, v13 / v], s13: v13 / v }
}

/// The analytic value must lie inside the bootstrap interval; the floor keeps a tiny interval
/// (an index near 0 has almost no spread) from failing on quadrature error alone.
fn within(what: &str, est: f64, conf: f64, exact: f64, floor: f64) {
    let tol = conf.max(floor);
    assert!((est - exact).abs() <= tol, "{what}: estimate {est} +- {conf} vs analytic {exact}");
}

#[test]
fn published_ishigami_values() {
    // The commonly quoted values, to make sure the formulas above are the right ones.
    let e = ishigami_exact();
    let want_s1 = [0.3139, 0.4424, 0.0];
    let want_st = [0.5576, 0.4424, 0.2437];
    for i in 0..3 {
        assert!((e.s1[i] - want_s1[i]).abs() < 1e-4);
        assert!((e.st[i] - want_st[i]).abs() < 1e-4);
    }
}

#[test]
fn ishigami_first_and_total_order() {
    let e = ishigami_exact();
    let bounds = [Bounds::linear(-PI, PI); 3];
    let design = SaltelliDesign::new(1 << 14, 3, false, 0, None);
    let y = evaluate(&design, &bounds, ishigami);
    let s = sobol_indices(&y, 3, false, 100, 0.95, 1).unwrap();
    for i in 0..3 {
        within(&format!("S1[{i}]"), s.s1[i], s.s1_conf[i], e.s1[i], 0.005);
        within(&format!("ST[{i}]"), s.st[i], s.st_conf[i], e.st[i], 0.005);
        assert!(s.s1_conf[i] > 0.0 && s.s1_conf[i] < 0.05 && s.st_conf[i] < 0.05);
    }
}

#[test]
fn ishigami_second_order_scrambled() {
    let e = ishigami_exact();
    let bounds = [Bounds::linear(-PI, PI); 3];
    let design = SaltelliDesign::new(1 << 13, 3, true, 0, Some(2024));
    let y = evaluate(&design, &bounds, ishigami);
    let s = sobol_indices(&y, 3, true, 100, 0.95, 3).unwrap();
    for i in 0..3 {
        within(&format!("S1[{i}]"), s.s1[i], s.s1_conf[i], e.s1[i], 0.01);
        within(&format!("ST[{i}]"), s.st[i], s.st_conf[i], e.st[i], 0.01);
    }
    let (s2, c2) = (s.s2.unwrap(), s.s2_conf.unwrap());
    within("S2[0][1]", s2[0][1], c2[0][1], 0.0, 0.01);
    within("S2[0][2]", s2[0][2], c2[0][2], e.s13, 0.01);
    within("S2[1][2]", s2[1][2], c2[1][2], 0.0, 0.01);
    assert!(s2[0][0].is_nan() && s2[2][0].is_nan());
}

#[test]
fn g_function_first_and_total_order() {
    let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0];
    // Saltelli & Sobol (1995): V_i = 1 / (3 (1 + a_i)^2), V = prod(1 + V_i) - 1,
    // S_i = V_i / V, ST_i = V_i prod_{j != i}(1 + V_j) / V.
    let vi: Vec<f64> = a.iter().map(|ai| 1.0 / (3.0 * (1.0 + ai) * (1.0 + ai))).collect();
    let prod: f64 = vi.iter().map(|v| 1.0 + v).product();
    let v = prod - 1.0;
    let bounds = [Bounds::linear(0.0, 1.0); 8];
    let design = SaltelliDesign::new(1 << 13, 8, false, 0, None);
    let y = evaluate(&design, &bounds, |x| x.iter().zip(&a).map(|(xi, ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai)).product());
    let s = sobol_indices(&y, 8, false, 100, 0.95, 11).unwrap();
    for i in 0..8 {
        let s1 = vi[i] / v;
        let st = vi[i] * (prod / (1.0 + vi[i])) / v;
        within(&format!("S1[{i}]"), s.s1[i], s.s1_conf[i], s1, 0.005);
        within(&format!("ST[{i}]"), s.st[i], s.st_conf[i], st, 0.005);
    }
}

#[test]
fn additive_linear_model_exact_indices() {
    // y = sum c_i x_i with x_i ~ U(0,1): S1_i = ST_i = c_i^2 / sum c^2, S2 = 0.
    let c = [1.0, 2.0, 3.0];
    let total: f64 = c.iter().map(|v| v * v).sum();
    let design = SaltelliDesign::new(1 << 12, 3, true, 0, None);
    let y = evaluate(&design, &[Bounds::linear(0.0, 1.0); 3], |x| x.iter().zip(&c).map(|(a, b)| a * b).sum());
    let s = sobol_indices(&y, 3, true, 50, 0.95, 5).unwrap();
    for i in 0..3 {
        within("S1", s.s1[i], s.s1_conf[i], c[i] * c[i] / total, 0.002);
        within("ST", s.st[i], s.st_conf[i], c[i] * c[i] / total, 0.002);
    }
    let s2 = s.s2.unwrap();
    for (j, k) in [(0, 1), (0, 2), (1, 2)] {
        assert!(s2[j][k].abs() < 0.01, "S2[{j}][{k}] = {}", s2[j][k]);
    }
}

#[test]
fn convergence_table_uses_prefixes() {
    let bounds = [Bounds::linear(-PI, PI); 3];
    let design = SaltelliDesign::new(1 << 12, 3, false, 0, None);
    let y = evaluate(&design, &bounds, ishigami);
    let table = sobol_convergence(&y, 3, false, &CONVERGENCE_FRACTIONS, 50, 0.95, 9).unwrap();
    let bases: Vec<u64> = table.iter().map(|r| r.base_samples).collect();
    assert_eq!(bases, vec![512, 1024, 2048, 4096]);
    // The N/4 row is the analysis of the design with N/4 base samples, which is a prefix.
    let small = SaltelliDesign::new(1024, 3, false, 0, None);
    let ys = evaluate(&small, &bounds, ishigami);
    assert_eq!(table[1].indices, sobol_indices(&ys, 3, false, 50, 0.95, 9).unwrap());
    // Error shrinks with N for the dominant index.
    let e = ishigami_exact();
    let err = |r: &ConvergenceRow| (r.indices.st[0] - e.st[0]).abs();
    assert!(err(&table[3]) < err(&table[0]) + 1e-3);
    assert!(sobol_convergence(&y, 3, false, &[0], 50, 0.95, 9).is_err());
    assert!(sobol_convergence(&y, 3, false, &[8192], 50, 0.95, 9).is_err());
}

#[test]
fn deterministic_and_thread_independent() {
    let design = SaltelliDesign::new(256, 3, true, 0, None);
    let y = evaluate(&design, &[Bounds::linear(-PI, PI); 3], ishigami);
    let a = sobol_indices(&y, 3, true, 100, 0.95, 42).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let b = pool.install(|| sobol_indices(&y, 3, true, 100, 0.95, 42).unwrap());
    // Compared as JSON because the NaN padding of S2 is never == itself.
    assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
    let c = sobol_indices(&y, 3, true, 100, 0.95, 43).unwrap();
    assert_eq!(a.s1, c.s1);
    assert_ne!(a.s1_conf, c.s1_conf);
}

#[test]
fn json_round_trip_keeps_nan_padding() {
    let design = SaltelliDesign::new(64, 3, true, 0, None);
    let y = evaluate(&design, &[Bounds::linear(-PI, PI); 3], ishigami);
    let s = sobol_indices(&y, 3, true, 20, 0.95, 1).unwrap();
    let text = serde_json::to_string(&s).unwrap();
    assert!(text.contains("null"));
    let back: SobolIndices = serde_json::from_str(&text).unwrap();
    assert_eq!(back.s1, s.s1);
    let (m0, m1) = (s.s2.unwrap(), back.s2.unwrap());
    for j in 0..3 {
        for k in 0..3 {
            assert!(m0[j][k] == m1[j][k] || (m0[j][k].is_nan() && m1[j][k].is_nan()));
        }
    }
}

#[test]
fn constant_output_gives_zero_indices() {
    let y = vec![3.5; 16 * 5];
    let s = sobol_indices(&y, 3, false, 10, 0.95, 0).unwrap();
    assert!(s.s1.iter().chain(&s.st).chain(&s.s1_conf).chain(&s.st_conf).all(|&v| v == 0.0));
}

#[test]
fn bad_inputs_are_errors() {
    // 7 base samples x (3 + 2) rows: not a multiple of the 8 rows a second-order design has.
    let mut y: Vec<f64> = (0..35).map(|i| (i as f64).sin()).collect();
    y[3] = f64::NAN;
    y[17] = f64::INFINITY;
    let e = sobol_indices(&y, 3, false, 10, 0.95, 0).unwrap_err();
    assert!(e.contains("2 of 35"), "{e}");
    assert!(sobol_convergence(&y, 3, false, &[1], 10, 0.95, 0).unwrap_err().contains("2 of 35"));
    y[3] = 0.0;
    y[17] = 0.0;
    assert!(sobol_indices(&y, 3, true, 10, 0.95, 0).unwrap_err().contains("multiple"));
    assert!(sobol_indices(&y, 3, false, 10, 0.95, 0).is_ok());
    assert!(sobol_indices(&y[..34], 3, false, 10, 0.95, 0).is_err());
    assert!(sobol_indices(&[], 3, false, 10, 0.95, 0).is_err());
    assert!(sobol_indices(&y, 3, false, 10, 1.0, 0).is_err());
    assert!(sobol_indices(&y, 3, false, 1, 0.95, 0).is_err());
    assert!(sobol_indices(&y, 0, false, 10, 0.95, 0).is_err());
}
