//! Failure handling (errors, panics) and thread use.

use circuitc_solve::{Cvode, OdeSystem, SolveError, SolverOptions};

/// y' = -y, with failure modes switched on from time `fail_after`.
#[derive(Clone)]
struct Faulty {
    mode: Mode,
    fail_after: f64,
}

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Ok,
    RhsErr,
    RhsNan,
    RhsPanic,
    JacPanic,
}

impl OdeSystem for Faulty {
    fn len(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), ()> {
        ydot[0] = -y[0];
        if t >= self.fail_after {
            match self.mode {
                Mode::RhsErr => return Err(()),
                Mode::RhsNan => ydot[0] = f64::NAN,
                Mode::RhsPanic => panic!("rhs exploded at t = {t}"),
                _ => {}
            }
        }
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
        if self.mode == Mode::JacPanic {
            panic!("jacobian exploded");
        }
        jac[0] = -1.0;
        Ok(())
    }
}

fn solver(mode: Mode, fail_after: f64) -> Cvode<Faulty> {
    Cvode::new(Faulty { mode, fail_after }, 0.0, &[1.0], &SolverOptions::default()).unwrap()
}

fn assert_reported(e: &SolveError) {
    assert!(e.code < 0, "{e:?}");
    assert!(e.flag_name.starts_with("CV"), "{e:?}");
    assert!(!e.message.is_empty(), "{e:?}");
    let shown = e.to_string();
    assert!(shown.starts_with("CVODE failed at t = ") && shown.contains(&e.flag_name), "{shown}");
}

#[test]
fn rhs_always_err_is_an_error() {
    let mut cv = solver(Mode::RhsErr, f64::NEG_INFINITY);
    let e = cv.advance_to(1.0).unwrap_err();
    assert_reported(&e);
    assert_eq!(e.flag_name, "CV_FIRST_RHSFUNC_ERR", "{e}");
}

#[test]
fn rhs_err_later_is_an_error_at_that_time() {
    let mut cv = solver(Mode::RhsErr, 1.0);
    let e = cv.advance_to(3.0).unwrap_err();
    assert_reported(&e);
    assert!(e.t > 0.5 && e.t <= 1.0, "{e}");
    assert_eq!(cv.t(), e.t);
}

#[test]
fn nan_derivative_is_recoverable_then_an_error() {
    let mut cv = solver(Mode::RhsNan, 1.0);
    let e = cv.advance_to(3.0).unwrap_err();
    assert_reported(&e);
    assert!(e.t <= 1.0, "{e}");
}

#[test]
fn rhs_panic_becomes_an_error() {
    let mut cv = solver(Mode::RhsPanic, 0.5);
    let e = cv.advance_to(2.0).unwrap_err();
    assert_reported(&e);
    assert!(e.message.contains("rhs exploded"), "{e}");
    // The instance stays usable: fix the system and start over.
    cv.system_mut().mode = Mode::Ok;
    cv.reinit(0.0, &[1.0]).unwrap();
    cv.advance_to(2.0).unwrap();
    assert!((cv.state()[0] - (-2.0f64).exp()).abs() < 1e-5);
}

#[test]
fn jacobian_panic_becomes_an_error() {
    let mut cv = solver(Mode::JacPanic, 0.0);
    let e = cv.advance_to(1.0).unwrap_err();
    assert_reported(&e);
    assert!(e.message.contains("jacobian exploded"), "{e}");
}

#[test]
fn too_much_work_reports_cvode_message() {
    let opts = SolverOptions { max_steps: 5, ..SolverOptions::default() };
    let mut cv = Cvode::new(Faulty { mode: Mode::Ok, fail_after: 0.0 }, 0.0, &[1.0], &opts).unwrap();
    let e = cv.advance_to(100.0).unwrap_err();
    assert_reported(&e);
    assert_eq!(e.flag_name, "CV_TOO_MUCH_WORK");
    assert!(e.message.contains("mxstep"), "{e}");
    // max_steps is per call: continuing makes progress.
    let t1 = cv.t();
    let _ = cv.advance_to(100.0);
    assert!(cv.t() > t1);
}

#[test]
fn bad_input_is_an_error() {
    let f = Faulty { mode: Mode::Ok, fail_after: 0.0 };
    let e = Cvode::new(f.clone(), 0.0, &[1.0, 2.0], &SolverOptions::default()).err().unwrap();
    assert_reported(&e);
    let bad = SolverOptions { rtol: -1.0, ..SolverOptions::default() };
    let e = Cvode::new(f.clone(), 0.0, &[1.0], &bad).err().unwrap();
    assert_reported(&e);
    let bad = SolverOptions { max_order: 9, ..SolverOptions::default() };
    let e = Cvode::new(f, 0.0, &[1.0], &bad).err().unwrap();
    assert_reported(&e);
    let mut cv = solver(Mode::Ok, 0.0);
    assert!(cv.reinit(0.0, &[]).is_err());
    cv.advance_to(1.0).unwrap();
    assert_reported(&cv.advance_to(0.5).unwrap_err()); // going backwards
}

const _: () = {
    const fn assert_send<T: Send>() {}
    assert_send::<Cvode<Faulty>>();
};

#[test]
fn instances_run_on_separate_threads() {
    let results: Vec<(f64, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = [0.5, 2.0]
            .into_iter()
            .map(|k| {
                // Built on this thread, moved to and used on another.
                let mut cv = Cvode::new(
                    Faulty { mode: Mode::Ok, fail_after: 0.0 },
                    0.0,
                    &[k],
                    &SolverOptions { rtol: 1e-9, atol: 1e-12, ..SolverOptions::default() },
                )
                .unwrap();
                s.spawn(move || {
                    let mut last = 0.0;
                    for i in 0..200 {
                        cv.reinit(0.0, &[k]).unwrap();
                        cv.advance_to(1.0 + i as f64 * 0.01).unwrap();
                        last = cv.state()[0];
                    }
                    (k, last)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (k, y) in results {
        let want = k * (-2.99f64).exp();
        assert!(((y - want) / want).abs() < 1e-6, "k = {k}: {y} vs {want}");
    }
}
