//! Local sensitivity of analytic functions and Nelder-Mead on problems with known minima.

// Index loops read best over parallel arrays of estimates and references.
#![allow(clippy::needless_range_loop)]

use circuitc_gsa::*;

#[test]
fn power_law_sigma_is_its_exponent() {
    let x = 2.0;
    for p in [-1.5, -1.0, 0.5, 1.0, 2.0, 3.0] {
        let y = |h: f64| (x * (1.0 + h)).powf(p);
        let y0 = y(0.0);
        for h in [0.01, 0.001] {
            let fwd = local_sensitivity_forward(y0, y(h), h);
            let cen = local_sensitivity_central(y0, y(-h), y(h), h);
            // Leading error terms: p(p-1)h/2 forward, p(p-1)(p-2)h^2/6 central.
            let fwd_err = (p * (p - 1.0) * h / 2.0).abs();
            let cen_err = (p * (p - 1.0) * (p - 2.0) * h * h / 6.0).abs();
            assert!((fwd - p).abs() <= 1.1 * fwd_err + 1e-10, "p={p} h={h}: forward {fwd}");
            assert!((cen - p).abs() <= 1.1 * cen_err + 1e-10, "p={p} h={h}: central {cen}");
        }
    }
    // Error orders: halving h halves the forward error and quarters the central one.
    let p = 3.0;
    let y = |h: f64| (1.5 * (1.0 + h)).powf(p);
    let e = |h: f64| (local_sensitivity_forward(y(0.0), y(h), h) - p).abs();
    let c = |h: f64| (local_sensitivity_central(y(0.0), y(-h), y(h), h) - p).abs();
    assert!((e(0.02) / e(0.01) - 2.0).abs() < 0.05);
    assert!((c(0.02) / c(0.01) - 4.0).abs() < 0.05);
}

#[test]
fn local_sensitivity_of_a_product_and_undefined_cases() {
    // y = x1^2 / x2: sigma_1 = 2, sigma_2 = -1 (central differences exact to O(h^2)).
    let f = |a: f64, b: f64| a * a / b;
    let (a, b, h) = (3.0, 0.7, 1e-3);
    let y0 = f(a, b);
    assert!((local_sensitivity_central(y0, f(a * (1.0 - h), b), f(a * (1.0 + h), b), h) - 2.0).abs() < 1e-9);
    assert!((local_sensitivity_central(y0, f(a, b * (1.0 - h)), f(a, b * (1.0 + h)), h) + 1.0).abs() < 1e-5);
    assert!((local_sensitivity_forward(y0, f(a * 1.01, b), 0.01) - 2.01).abs() < 1e-12);
    assert!(local_sensitivity_forward(0.0, 1.0, 0.01).is_nan());
    assert!(local_sensitivity_central(0.0, 1.0, 2.0, 0.01).is_nan());
    assert!(local_sensitivity_forward(1.0, 1.0, 0.0).is_nan());
}

#[test]
fn nelder_mead_shifted_quadratic_with_log_parameter() {
    let c = [0.3, -2.0, 40.0];
    let bounds = [Bounds::linear(0.0, 1.0), Bounds::linear(-5.0, 5.0), Bounds::log(1.0, 1000.0)];
    let mut f = |x: &[f64]| (x[0] - c[0]).powi(2) / 0.01 + (x[1] - c[1]).powi(2) + (x[2] / c[2]).ln().powi(2);
    let r = nelder_mead(&mut f, &[0.9, 4.0, 2.0], &bounds, NelderMeadOptions::default());
    assert!(r.converged, "{r:?}");
    for i in 0..3 {
        assert!((r.x[i] - c[i]).abs() <= 1e-5 * c[i].abs().max(1.0), "{r:?}");
    }
    assert!(r.f < 1e-10);
}

#[test]
fn nelder_mead_rosenbrock_in_a_box() {
    let bounds = [Bounds::linear(-2.0, 2.0), Bounds::linear(-1.0, 3.0)];
    let mut f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
    let opts = NelderMeadOptions { max_evals: 5000, max_iters: 5000, ..Default::default() };
    let r = nelder_mead(&mut f, &[-1.2, 1.0], &bounds, opts.clone());
    assert!((r.x[0] - 1.0).abs() < 1e-4 && (r.x[1] - 1.0).abs() < 1e-4, "{r:?}");
    // Deterministic: the same run makes the same evaluations.
    let again = nelder_mead(&mut f, &[-1.2, 1.0], &bounds, opts);
    assert_eq!(r, again);
}

#[test]
fn nelder_mead_boundary_optimum_and_failures() {
    // Unconstrained minimum at (5, 0.5) lies outside x0 <= 2: the box optimum is (2, 0.5).
    // Samples with x1 > 0.9 "fail" (NaN) and must be avoided, not crash the search.
    let bounds = [Bounds::linear(0.0, 2.0), Bounds::linear(0.0, 1.0)];
    let mut calls = 0;
    let mut f = |x: &[f64]| {
        calls += 1;
        assert!(x[0] >= 0.0 && x[0] <= 2.0 && x[1] >= 0.0 && x[1] <= 1.0, "left the box: {x:?}");
        if x[1] > 0.9 {
            f64::NAN
        } else {
            (x[0] - 5.0).powi(2) + (x[1] - 0.5).powi(2)
        }
    };
    let r = nelder_mead(&mut f, &[0.5, 0.95], &bounds, NelderMeadOptions::default());
    assert!((r.x[0] - 2.0).abs() < 1e-6 && (r.x[1] - 0.5).abs() < 1e-4, "{r:?}");
    assert!((r.f - 9.0).abs() < 1e-6);
    assert_eq!(r.evals, calls);
    // Limits are respected.
    let mut g = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
    let r = nelder_mead(&mut g, &[0.7; 5], &[Bounds::linear(-1.0, 1.0); 5], NelderMeadOptions { max_evals: 30, ..Default::default() });
    assert!(!r.converged && r.evals <= 30 + 6);
    let r = nelder_mead(
        &mut g,
        &[0.7; 8],
        &[Bounds::linear(-1.0, 1.0); 8],
        NelderMeadOptions { adaptive: true, max_evals: 20000, max_iters: 20000, ..Default::default() },
    );
    assert!(r.converged && r.x.iter().all(|v| v.abs() < 1e-5), "{r:?}");
}
