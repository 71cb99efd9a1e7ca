//! Periodic steady state against closed forms: plain cycle-by-cycle iteration and Anderson
//! acceleration reach the same orbit, and the acceleration keeps a linear invariant.

use circuitc_solve::{run_periodic, Cvode, OdeSystem, PeriodicOptions, SolverOptions};
use std::f64::consts::PI;

/// y1' = -l1 y1 + sin(w t), y2' = -l2 y2 + y1, w = 2 pi (period 1). A slow mode (l1 = 0.05:
/// the cycle map contracts by e^-0.05 = 0.95 per cycle) makes plain iteration crawl.
struct Forced {
    l1: f64,
    l2: f64,
}

const W: f64 = 2.0 * PI;

impl OdeSystem for Forced {
    fn len(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ()> {
        dy[0] = -self.l1 * y[0] + (W * t).sin();
        dy[1] = -self.l2 * y[1] + y[0];
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
        jac[0] = -self.l1;
        jac[1] = 1.0;
        jac[3] = -self.l2;
        Ok(())
    }
}

/// The periodic solution at t = 0 (mod 1): y = Im(e^{iwt} H) with H the transfer function.
fn forced_orbit_at_zero(l1: f64, l2: f64) -> [f64; 2] {
    // 1/(l + i w) = (l - i w)/(l^2 + w^2); Im of H e^{0} = Im(H).
    let h1 = (l1 / (l1 * l1 + W * W), -W / (l1 * l1 + W * W));
    let d2 = l2 * l2 + W * W;
    let h2 = ((h1.0 * l2 + h1.1 * W) / d2, (h1.1 * l2 - h1.0 * W) / d2);
    [h1.1, h2.1]
}

fn options(anderson: usize, tol: f64) -> PeriodicOptions {
    PeriodicOptions {
        t0: 0.0,
        period: 1.0,
        fixed_cycles: None,
        max_cycles: 2000,
        tol,
        output_step: 0.01,
        sample_all: false,
        compare: Vec::new(),
        anderson,
    }
}

fn solve(anderson: usize) -> (u32, Vec<f64>) {
    let sys = Forced { l1: 0.05, l2: 0.2 };
    let tight = SolverOptions { rtol: 1e-10, atol: 1e-12, ..SolverOptions::default() };
    let mut cv = Cvode::new(sys, 0.0, &[0.0, 0.0], &tight).expect("cvode");
    let run = run_periodic(&mut cv, &options(anderson, 1e-10), &mut |_, _, _| {}).expect("run");
    assert!(run.converged, "anderson {anderson}: not converged after {} cycles", run.cycles);
    // The state after the sampled final cycle is again a cycle boundary.
    (run.cycles, cv.state().to_vec())
}

#[test]
fn plain_and_accelerated_iteration_reach_the_closed_form_orbit() {
    let want = forced_orbit_at_zero(0.05, 0.2);
    let (plain_cycles, plain) = solve(0);
    let (fast_cycles, fast) = solve(5);
    for (name, got) in [("plain", &plain), ("anderson", &fast)] {
        for i in 0..2 {
            assert!((got[i] - want[i]).abs() < 1e-7, "{name} y{i} = {} vs closed form {}", got[i], want[i]);
        }
    }
    // Plain iteration needs ln(1e-10)/ln(0.95) ~ 450 cycles; the linear map's two modes
    // are cancelled after a few accelerated cycles.
    assert!(plain_cycles > 300, "plain took {plain_cycles} cycles");
    assert!(fast_cycles < 20, "anderson took {fast_cycles} cycles");
    eprintln!("plain {plain_cycles} cycles, anderson {fast_cycles}");
}

/// A closed three-compartment loop: volumes exchange through conductances and a periodic
/// pump moves volume from 0 to 1; the total is conserved by every trajectory.
struct Loop;

impl OdeSystem for Loop {
    fn len(&self) -> usize {
        3
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ()> {
        // Slow exchange between 1 and 2 (0.03), fast 0 <-> 1 and 2 -> 0.
        let q01 = 2.0 * (y[0] - y[1]) + 5.0 * (1.0 + (W * t).sin()) * y[0] / (1.0 + y[0]);
        let q12 = 0.03 * (y[1] - y[2]);
        let q20 = 1.0 * (y[2] - y[0]);
        dy[0] = q20 - q01;
        dy[1] = q01 - q12;
        dy[2] = q12 - q20;
        Ok(())
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
        let p = 5.0 * (1.0 + (W * t).sin()) / ((1.0 + y[0]) * (1.0 + y[0]));
        // d q / d y for each flow
        let d01 = [2.0 + p, -2.0, 0.0];
        let d12 = [0.0, 0.03, -0.03];
        let d20 = [-1.0, 0.0, 1.0];
        for j in 0..3 {
            jac[j * 3] = d20[j] - d01[j];
            jac[1 + j * 3] = d01[j] - d12[j];
            jac[2 + j * 3] = d12[j] - d20[j];
        }
        Ok(())
    }
}

#[test]
fn acceleration_keeps_a_conserved_total_and_finds_the_same_orbit() {
    let y0 = [3.0, 1.0, 0.5];
    let total = y0.iter().sum::<f64>();
    let tight = SolverOptions { rtol: 1e-10, atol: 1e-12, ..SolverOptions::default() };
    let mut results = Vec::new();
    for anderson in [0, 5] {
        let mut cv = Cvode::new(Loop, 0.0, &y0, &tight).expect("cvode");
        let mut worst: f64 = 0.0;
        let run = run_periodic(&mut cv, &options(anderson, 1e-10), &mut |_, _, y| {
            worst = worst.max((y.iter().sum::<f64>() - total).abs());
        })
        .expect("run");
        assert!(run.converged);
        assert!(worst < 1e-8, "anderson {anderson}: total drifted by {worst:e}");
        results.push((run.cycles, cv.state().to_vec()));
    }
    let (plain, fast) = (&results[0], &results[1]);
    for i in 0..3 {
        assert!((plain.1[i] - fast.1[i]).abs() < 1e-7, "y{i}: plain {} vs anderson {}", plain.1[i], fast.1[i]);
    }
    assert!(fast.0 * 3 < plain.0, "anderson {} cycles vs plain {}", fast.0, plain.0);
    eprintln!("plain {} cycles, anderson {}", plain.0, fast.0);
}

#[test]
fn sampling_every_cycle_takes_each_grid_time_once() {
    // 4 cycles of 100 steps sampled whole: t = 0, 0.01, ..., 4 (401 points), each cycle
    // boundary once (it used to be sampled as the end of one cycle and the start of the next).
    for fixed in [Some(4), None] {
        let sys = Forced { l1: 0.05, l2: 0.2 };
        let mut cv = Cvode::new(sys, 0.0, &[0.0, 0.0], &SolverOptions::default()).expect("cvode");
        let opts = PeriodicOptions { fixed_cycles: fixed, max_cycles: 4, sample_all: true, ..options(0, 1e-30) };
        let mut times = Vec::new();
        let run = run_periodic(&mut cv, &opts, &mut |_, t, _| times.push(t)).expect("run");
        assert_eq!(run.cycles, 4);
        assert_eq!(times.len(), 401, "{fixed:?}");
        for (k, w) in times.windows(2).enumerate() {
            assert!(w[1] > w[0], "{fixed:?}: sample {} at t = {} repeats or goes back from {}", k + 1, w[1], w[0]);
        }
        assert!((times[400] - 4.0).abs() < 1e-12 && (run.final_cycle_start - 3.0).abs() < 1e-12);
    }
}
