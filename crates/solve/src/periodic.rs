//! Periodic steady state: integrate cycle by cycle until the state at the cycle boundary
//! stops changing, reading each cycle on a fine grid from CVODE's dense output; the cycle
//! that converged is the one reported.
//!
//! The cycle map x -> P(x) (state at the end of a cycle started at x) converges slowly when
//! a circuit has a slow mode, such as blood redistributing between a large compliance and the
//! chambers: plain iteration shrinks the error by a fixed factor per cycle, close to 1 for a
//! slow mode. Anderson acceleration combines the last few cycles to cancel those modes, like a
//! secant method on P(x) - x, and reaches the same orbit in far fewer cycles (on the seed and
//! the paper's designs: bench/README.md; on a linear map of known contraction:
//! tests/periodic.rs). Only the compared (slow) states are extrapolated; the valves' fast
//! states are taken from the end of the cycle, which they are slaved to.

use crate::{Cvode, OdeSystem, SolveError};
use nalgebra::{DMatrix, DVector};

/// How to run a system to periodic steady state (or for a fixed number of cycles).
#[derive(Clone, Debug)]
pub struct PeriodicOptions {
    /// Start time of the first cycle, s.
    pub t0: f64,
    /// Cycle length T, s.
    pub period: f64,
    /// Run exactly this many cycles and read the last one (the paper's protocol).
    pub fixed_cycles: Option<u32>,
    /// Most cycles to integrate before giving up; the run then ends unconverged.
    pub max_cycles: u32,
    /// Converged when max_i |y_i(kT) - y_i((k-1)T)| / (|y_i(kT)| + 1) < tol.
    pub tol: f64,
    /// Grid step of the sampled cycle.
    pub output_step: f64,
    /// Sample every cycle, not only the final one (to show the approach to steady state).
    pub sample_all: bool,
    /// States compared at cycle boundaries (all if empty). Circuits pass their slow states
    /// (volumes, pressures): fast valve states are slaved to them, and at a boundary that
    /// falls mid-closure they change so fast that timing noise would mask convergence.
    pub compare: Vec<usize>,
    /// Anderson acceleration of the cycle map over the compared states, with this many past
    /// cycles (0: plain cycle after cycle). Ignored for fixed cycle counts and `sample_all`.
    pub anderson: usize,
}

/// How a periodic run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicRun {
    /// Cycles integrated, the sampled final one included.
    pub cycles: u32,
    /// Whether the last boundary-to-boundary change fell below `tol` (for a fixed cycle count,
    /// whether the count happened to reach steady state).
    pub converged: bool,
    /// Start time of the final (sampled) cycle.
    pub final_cycle_start: f64,
    /// Last boundary-to-boundary change (the convergence measure).
    pub residual: f64,
}

/// A CVODE failure during a periodic run, with the cycle it happened in.
#[derive(Clone, Debug)]
pub struct PeriodicError {
    /// 1-based cycle during which CVODE failed.
    pub cycle: u32,
    /// CVODE's error.
    pub error: SolveError,
}

impl std::fmt::Display for PeriodicError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "in cycle {}: {}", self.cycle, self.error)
    }
}

impl std::error::Error for PeriodicError {}

/// Relative change between two states, with a floor of 1 so states near zero (a closed
/// valve's opening) are judged absolutely.
pub fn cycle_change(a: &[f64], b: &[f64], compare: &[usize]) -> f64 {
    let change = |i: usize| (a[i] - b[i]).abs() / (b[i].abs() + 1.0);
    if compare.is_empty() {
        (0..a.len()).map(change).fold(0.0, f64::max)
    } else {
        compare.iter().map(|&i| change(i)).fold(0.0, f64::max)
    }
}

/// Most internal steps `sample_range` takes before giving up, like CVODE's mxstep.
pub const MAX_STEPS_PER_RANGE: u64 = 500_000;

/// Sample the solution on the grid t_a, t_a + dt, ..., t_b while integrating from t_a
/// (the current time) to t_b. `sample` gets the system, the time and the state.
pub fn sample_range<S: OdeSystem>(
    cv: &mut Cvode<S>,
    t_b: f64,
    dt: f64,
    sample: &mut dyn FnMut(&mut S, f64, &[f64]),
) -> Result<(), SolveError> {
    sample_grid(cv, t_b, dt, true, sample)
}

/// `sample_range`, leaving out t_a when `include_start` is false: a range that continues the
/// previous one starts where that one's last sample was taken.
fn sample_grid<S: OdeSystem>(
    cv: &mut Cvode<S>,
    t_b: f64,
    dt: f64,
    include_start: bool,
    sample: &mut dyn FnMut(&mut S, f64, &[f64]),
) -> Result<(), SolveError> {
    let t_a = cv.t();
    let points = (((t_b - t_a) / dt).round() as u64).max(1);
    let grid = |k: u64| {
        if k == points {
            t_b
        } else {
            t_a + (t_b - t_a) * k as f64 / points as f64
        }
    };
    let mut y = cv.state().to_vec();
    if include_start {
        sample(cv.system_mut(), t_a, &y);
    }
    let mut k = 1;
    // One-step mode has no step limit of its own: a solution that creeps towards a
    // singularity would otherwise take ever smaller steps forever.
    let mut steps = 0u64;
    while k <= points {
        let t = cv.step(t_b)?;
        steps += 1;
        if steps > MAX_STEPS_PER_RANGE {
            return Err(SolveError {
                t,
                code: -1,
                flag_name: "CV_TOO_MUCH_WORK".to_string(),
                message: format!(
                    "more than {MAX_STEPS_PER_RANGE} internal steps without reaching t = {t_b} (last step {:.3e} s)",
                    cv.last_step()
                ),
            });
        }
        while k <= points && grid(k) <= t {
            if k == points && t >= t_b {
                y.copy_from_slice(cv.state());
            } else {
                cv.interpolate(grid(k), &mut y)?;
            }
            sample(cv.system_mut(), grid(k), &y);
            k += 1;
        }
    }
    Ok(())
}

/// Run to periodic steady state (or a fixed cycle count) from the solver's current state,
/// sampling the final cycle.
///
/// A run to steady state samples every cycle into a buffer and reports the cycle that
/// converged (its end matches its start within `tol`), so no extra cycle is integrated just to
/// be read; a fixed count samples only its last cycle; `sample_all` hands every cycle to
/// `sample` as it goes.
pub fn run_periodic<S: OdeSystem>(
    cv: &mut Cvode<S>,
    opts: &PeriodicOptions,
    sample: &mut dyn FnMut(&mut S, f64, &[f64]),
) -> Result<PeriodicRun, PeriodicError> {
    let mut previous = cv.state().to_vec();
    let n = previous.len();
    let target = opts.fixed_cycles.unwrap_or(opts.max_cycles).max(1);
    let accelerate = opts.anderson > 0 && opts.fixed_cycles.is_none() && !opts.sample_all;
    let buffered = opts.fixed_cycles.is_none() && !opts.sample_all;
    let slow: Vec<usize> = if opts.compare.is_empty() { (0..n).collect() } else { opts.compare.clone() };
    let mut anderson = Anderson::new(opts.anderson);
    let mut g = vec![0.0; slow.len()];
    let mut start = vec![0.0; slow.len()];
    // The current cycle's samples, row by row: t, then the state.
    let mut rows: Vec<f64> = Vec::new();
    let mut cycle = 0u32;
    let (mut residual, mut converged, mut final_start);
    loop {
        let t_end = opts.t0 + opts.period * f64::from(cycle + 1);
        let last = cycle + 1 == target;
        final_start = cv.t();
        let integrated = if opts.sample_all {
            // Each cycle's first point is the previous cycle's last (sampling every cycle
            // never extrapolates, so the state there is the same).
            sample_grid(cv, t_end, opts.output_step, cycle == 0, sample)
        } else if buffered {
            rows.clear();
            sample_grid(cv, t_end, opts.output_step, true, &mut |_, t, y| {
                rows.push(t);
                rows.extend_from_slice(y);
            })
        } else if last {
            sample_grid(cv, t_end, opts.output_step, true, sample)
        } else {
            cv.advance_to(t_end)
        };
        integrated.map_err(|error| PeriodicError { cycle: cycle + 1, error })?;
        cycle += 1;
        residual = cycle_change(cv.state(), &previous, &opts.compare);
        converged = residual < opts.tol;
        if last || (converged && opts.fixed_cycles.is_none()) {
            break;
        }
        if accelerate && cycle >= 2 {
            for (k, &i) in slow.iter().enumerate() {
                g[k] = cv.state()[i];
                start[k] = previous[i];
            }
            if let Some(next) = anderson.update(&start, &g) {
                let mut y = cv.state().to_vec();
                for (k, &i) in slow.iter().enumerate() {
                    y[i] = next[k];
                }
                let t = cv.t();
                cv.reinit(t, &y).map_err(|error| PeriodicError { cycle: cycle + 1, error })?;
            }
        }
        previous.copy_from_slice(cv.state());
    }
    if buffered {
        for row in rows.chunks_exact(n + 1) {
            sample(cv.system_mut(), row[0], &row[1..]);
        }
    }
    Ok(PeriodicRun { cycles: cycle, converged, final_cycle_start: final_start, residual })
}

/// Anderson acceleration (type II, Walker & Ni 2011) of a fixed-point map x -> g(x): the next
/// iterate is g(x_k) minus the combination of past changes of g that best cancels the current
/// residual f_k = g(x_k) - x_k. The combination's weights sum to one, so a linear invariant
/// every g(x) shares (the blood volume of a closed loop) is kept.
struct Anderson {
    depth: usize,
    /// Past residuals and map values, newest last.
    f: Vec<Vec<f64>>,
    g: Vec<Vec<f64>>,
    /// Residual norm of the last update (a growing residual restarts the history).
    last_norm: f64,
}

impl Anderson {
    fn new(depth: usize) -> Anderson {
        Anderson { depth, f: Vec::new(), g: Vec::new(), last_norm: f64::INFINITY }
    }

    /// Record x_k and g(x_k); return the accelerated next iterate, or None to take g(x_k).
    fn update(&mut self, x: &[f64], gx: &[f64]) -> Option<Vec<f64>> {
        // Rows weighted like `cycle_change` (relative, with a floor of 1), with the current
        // weights applied to the whole history: differences of residuals weighted
        // differently would not be differences of one map.
        let w: Vec<f64> = gx.iter().map(|v| 1.0 / (v.abs() + 1.0)).collect();
        let f: Vec<f64> = gx.iter().zip(x).map(|(g, x)| g - x).collect();
        let norm = f.iter().zip(&w).map(|(v, w)| (v * w) * (v * w)).sum::<f64>().sqrt();
        if !norm.is_finite() || norm > self.last_norm {
            self.f.clear();
            self.g.clear();
        }
        self.last_norm = norm;
        self.f.push(f);
        self.g.push(gx.to_vec());
        if self.f.len() > self.depth + 1 {
            self.f.remove(0);
            self.g.remove(0);
        }
        let m = self.f.len() - 1;
        if m == 0 {
            return None;
        }
        // gamma = argmin |f_k - dF gamma| with columns dF_j = f_{j+1} - f_j, by SVD so that a
        // nearly dependent column (a mode already cancelled) is dropped rather than amplified.
        let n = x.len();
        let df = DMatrix::from_fn(n, m, |i, j| (self.f[j + 1][i] - self.f[j][i]) * w[i]);
        let fk = DVector::from_fn(n, |i, _| self.f[m][i] * w[i]);
        let svd = df.svd(true, true);
        let cutoff = 1e-10 * svd.singular_values.max();
        let gamma = svd.solve(&fk, cutoff).ok()?;
        let mut next = self.g[m].clone();
        for (j, gj) in gamma.iter().enumerate() {
            for (i, v) in next.iter_mut().enumerate() {
                *v -= gj * (self.g[j + 1][i] - self.g[j][i]);
            }
        }
        next.iter().all(|v| v.is_finite()).then_some(next)
    }
}
