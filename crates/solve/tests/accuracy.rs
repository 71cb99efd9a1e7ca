//! Accuracy tests against closed-form solutions.

use circuitc_solve::{Cvode, OdeSystem, SolverOptions};

fn tight() -> SolverOptions {
    SolverOptions { rtol: 1e-9, atol: 1e-12, ..SolverOptions::default() }
}

fn rel_err(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

/// y' = -k y, y(0) = y0: y = y0 exp(-k t). Records the largest t at which f was evaluated.
struct Decay {
    k: f64,
    max_t: f64,
}

impl Decay {
    fn new(k: f64) -> Self {
        Decay { k, max_t: f64::NEG_INFINITY }
    }
}

impl OdeSystem for Decay {
    fn len(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), ()> {
        self.max_t = self.max_t.max(t);
        ydot[0] = -self.k * y[0];
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
        jac[0] = -self.k;
        Ok(())
    }
}

/// x' = v, v' = -w^2 x: x = cos(w t), v = -w sin(w t) for x(0) = 1, v(0) = 0.
struct Oscillator {
    w: f64,
}

impl OdeSystem for Oscillator {
    fn len(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), ()> {
        ydot[0] = y[1];
        ydot[1] = -self.w * self.w * y[0];
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
        // Column-major: jac[i + j*n] = d f_i / d y_j.
        jac[2] = 1.0; // d f0 / d y1
        jac[1] = -self.w * self.w; // d f1 / d y0
        Ok(())
    }
}

/// y' = A y with A = V diag(-1, -1000) V^-1, V = [[1, 1], [1, -1]], i.e.
/// A = [[-500.5, 499.5], [499.5, -500.5]]. For y(0) = (2, 0):
/// y(t) = (e^-t + e^-1000t, e^-t - e^-1000t).
struct StiffLinear;

const A: [[f64; 2]; 2] = [[-500.5, 499.5], [499.5, -500.5]];

impl OdeSystem for StiffLinear {
    fn len(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), ()> {
        for i in 0..2 {
            ydot[i] = A[i][0] * y[0] + A[i][1] * y[1];
        }
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
        for i in 0..2 {
            for j in 0..2 {
                jac[i + j * 2] = A[i][j];
            }
        }
        Ok(())
    }
}

fn stiff_exact(t: f64) -> [f64; 2] {
    let (slow, fast) = ((-t).exp(), (-1000.0 * t).exp());
    [slow + fast, slow - fast]
}

#[test]
fn exponential_decay_matches_closed_form() {
    let k = 0.7;
    let mut cv = Cvode::new(Decay::new(k), 0.0, &[3.0], &tight()).unwrap();
    for &t in &[0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0] {
        cv.advance_to(t).unwrap();
        assert_eq!(cv.t(), t, "advance_to must land exactly on tout");
        let want = 3.0 * (-k * t).exp();
        let e = rel_err(cv.state()[0], want);
        assert!(e < 1e-6, "t = {t}: got {}, want {want}, rel err {e:e}", cv.state()[0]);
    }
    let s = cv.stats();
    assert!(s.steps > 0 && s.rhs_evals > 0 && s.jac_evals > 0 && s.linear_setups > 0, "{s:?}");
}

#[test]
fn advance_to_never_evaluates_past_tout() {
    let mut cv = Cvode::new(Decay::new(1.0), 0.0, &[1.0], &SolverOptions::default()).unwrap();
    for &t in &[0.3, 1.0, 1.7, 4.0] {
        cv.advance_to(t).unwrap();
        assert_eq!(cv.t(), t);
        assert!(cv.system().max_t <= t, "f evaluated at {} > tout {t}", cv.system().max_t);
    }
    // tout == t() is a no-op.
    let before = cv.stats();
    cv.advance_to(4.0).unwrap();
    assert_eq!(cv.stats(), before);
}

#[test]
fn harmonic_oscillator_over_ten_periods() {
    let w = 2.0 * std::f64::consts::PI; // period 1 s
    let mut cv = Cvode::new(Oscillator { w }, 0.0, &[1.0, 0.0], &tight()).unwrap();
    let mut max_err: f64 = 0.0;
    for i in 1..=40 {
        let t = 0.25 * i as f64;
        cv.advance_to(t).unwrap();
        let (x, v) = (cv.state()[0], cv.state()[1]);
        // Errors relative to the amplitude (the closed form passes through zero).
        max_err = max_err.max((x - (w * t).cos()).abs());
        max_err = max_err.max((v + w * (w * t).sin()).abs() / w);
    }
    assert!(max_err < 1e-6, "max error over 10 periods {max_err:e}");
    let s = cv.stats();
    assert!(s.jac_evals > 0, "the analytic Jacobian must be used: {s:?}");
}

#[test]
fn stiff_linear_system_matches_matrix_exponential() {
    let mut cv = Cvode::new(StiffLinear, 0.0, &[2.0, 0.0], &tight()).unwrap();
    for &t in &[1e-4, 1e-3, 5e-3, 0.01, 0.1, 1.0, 5.0, 10.0] {
        cv.advance_to(t).unwrap();
        let want = stiff_exact(t);
        for (i, (&got, &want)) in cv.state().iter().zip(&want).enumerate() {
            // Relative error, with an absolute floor for the small late-time values.
            let e = (got - want).abs() / want.abs().max(1e-3);
            assert!(e < 1e-6, "t = {t}, y[{i}]: got {got}, want {want}, err {e:e}");
        }
    }
    // BDF should not be limited by the fast eigenvalue after the transient (an explicit method
    // would need ~ 10 s * 1000 / 2 = 5000 steps just for stability).
    let s = cv.stats();
    assert!(s.steps < 2000, "too many steps for a stiff problem: {s:?}");
}

#[test]
fn reinit_reuse_is_deterministic_and_stats_accumulate() {
    let times = [0.5, 1.0, 2.0, 4.0];
    let run = |cv: &mut Cvode<StiffLinear>| -> Vec<[f64; 2]> {
        times
            .iter()
            .map(|&t| {
                cv.advance_to(t).unwrap();
                [cv.state()[0], cv.state()[1]]
            })
            .collect()
    };
    let mut cv = Cvode::new(StiffLinear, 0.0, &[2.0, 0.0], &tight()).unwrap();
    let first = run(&mut cv);
    let s1 = cv.stats();
    cv.reinit(0.0, &[2.0, 0.0]).unwrap();
    assert_eq!(cv.t(), 0.0);
    assert_eq!(cv.state(), &[2.0, 0.0]);
    assert_eq!(cv.stats(), s1, "reinit alone must not change the totals");
    let second = run(&mut cv);
    assert_eq!(first, second, "identical problems must give bit-identical results");
    let s2 = cv.stats();
    let doubled = s1 + s1;
    assert_eq!(s2, doubled, "stats must accumulate across reinit");
}

#[test]
fn reinit_after_parameter_change() {
    let mut cv = Cvode::new(Decay::new(1.0), 0.0, &[1.0], &tight()).unwrap();
    cv.advance_to(2.0).unwrap();
    assert!(rel_err(cv.state()[0], (-2.0f64).exp()) < 1e-6);
    for &k in &[0.1, 3.0, 10.0] {
        cv.system_mut().k = k;
        cv.reinit(1.0, &[5.0]).unwrap();
        cv.advance_to(1.5).unwrap();
        let want = 5.0 * (-k * 0.5).exp();
        assert!(rel_err(cv.state()[0], want) < 1e-6, "k = {k}");
    }
}

#[test]
fn set_tolerances_changes_accuracy() {
    let loose = SolverOptions { rtol: 1e-3, atol: 1e-6, ..SolverOptions::default() };
    let mut cv = Cvode::new(Decay::new(1.0), 0.0, &[1.0], &loose).unwrap();
    cv.advance_to(5.0).unwrap();
    let loose_err = rel_err(cv.state()[0], (-5.0f64).exp());
    let loose_steps = cv.stats().steps;
    cv.set_tolerances(1e-10, 1e-14).unwrap();
    cv.reinit(0.0, &[1.0]).unwrap();
    cv.advance_to(5.0).unwrap();
    let tight_err = rel_err(cv.state()[0], (-5.0f64).exp());
    assert!(tight_err < 1e-7 && tight_err < loose_err, "{tight_err:e} vs {loose_err:e}");
    assert!(cv.stats().steps - loose_steps > loose_steps);
}

#[test]
fn step_and_interpolate_give_dense_output() {
    let w = 2.0 * std::f64::consts::PI;
    let mut cv = Cvode::new(Oscillator { w }, 0.0, &[1.0, 0.0], &tight()).unwrap();
    let tend = 2.0;
    let dt = 1e-3; // much finer than the internal steps
    let mut next = 0;
    let mut out = [0.0; 2];
    let mut steps = 0;
    let mut max_err: f64 = 0.0;
    while cv.t() < tend {
        let t_prev = cv.t();
        let t = cv.step(tend).unwrap();
        assert!(t > t_prev && t <= tend, "step went from {t_prev} to {t}");
        steps += 1;
        // Every grid point inside the step just taken.
        while next as f64 * dt <= t {
            let tg = next as f64 * dt;
            if tg >= t_prev {
                cv.interpolate(tg, &mut out).unwrap();
                max_err = max_err.max((out[0] - (w * tg).cos()).abs());
                max_err = max_err.max((out[1] + w * (w * tg).sin()).abs() / w);
            }
            next += 1;
        }
        // Interpolating at the step end reproduces the state.
        cv.interpolate(t, &mut out).unwrap();
        assert!((out[0] - cv.state()[0]).abs() < 1e-12 && (out[1] - cv.state()[1]).abs() < 1e-9);
    }
    assert_eq!(cv.t(), tend, "step must stop exactly at tstop");
    assert_eq!(next, 2001, "every grid point visited");
    assert!(steps > 10 && steps < 2000, "{steps} steps: grid should be finer than the steps");
    assert!(max_err < 1e-6, "dense output error {max_err:e}");
    // Further calls at tstop do not move.
    assert_eq!(cv.step(tend).unwrap(), tend);
    // Outside the last step: an error with CVODE's message, not a panic.
    let e = cv.interpolate(0.5, &mut out).unwrap_err();
    assert_eq!(e.flag_name, "CV_BAD_T");
    assert!(!e.message.is_empty(), "{e}");
}
