//! Nelder-Mead simplex minimiser on a box, for polishing a search's best points.
//!
//! The simplex lives in unit coordinates `u = bounds.unmap(x)` in `[0, 1]^n`, so each
//! parameter's step is a fraction of its range (and of its decades on a log scale), and every
//! trial point is projected onto the box before the objective sees it. The method is
//! derivative-free and deterministic: same `x0`, bounds and options give the same evaluations.

use serde::{Deserialize, Serialize};

use crate::bounds::Bounds;

/// Stopping rules and coefficients.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NelderMeadOptions {
    /// Stop after this many objective evaluations.
    pub max_evals: usize,
    /// Stop after this many iterations.
    pub max_iters: usize,
    /// Converged when every vertex is within `xatol` of the best, in unit coordinates...
    pub xatol: f64,
    /// ...and every vertex's value is within `fatol` of the best (as scipy's `xatol`/`fatol`).
    pub fatol: f64,
    /// Edge of the initial simplex as a fraction of each parameter's (unit) range.
    pub initial_step: f64,
    /// Gao & Han's dimension-dependent coefficients, better above ~5 parameters
    /// (scipy's `adaptive=True`); otherwise the standard 1, 2, 1/2, 1/2.
    pub adaptive: bool,
}

impl Default for NelderMeadOptions {
    fn default() -> Self {
        NelderMeadOptions { max_evals: 2000, max_iters: 2000, xatol: 1e-8, fatol: 1e-12, initial_step: 0.05, adaptive: false }
    }
}

/// The best point found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NelderMeadResult {
    /// Best point, in the parameters' own units (inside the bounds).
    pub x: Vec<f64>,
    /// Objective at `x` (`+inf` if every evaluation failed).
    pub f: f64,
    /// Objective evaluations made.
    pub evals: usize,
    /// Simplex iterations made.
    pub iters: usize,
    /// Whether the tolerances were met (rather than a limit reached).
    pub converged: bool,
}

/// Minimise `f` over the box `bounds`, starting from `x0` (clamped into the box).
///
/// A NaN objective (a failed simulation) is treated as `+inf`, so the simplex moves away from it.
/// Projection onto the box can flatten the simplex against a face, where it may stall short of
/// the optimum; so after converging, the search restarts with a fresh simplex around the best
/// point, and stops once a restart no longer improves by more than `fatol` (or a limit is hit).
/// `max_evals` may be overrun by at most `n + 1` (one iteration's worth) evaluations.
///
/// # Panics
/// If `x0` is empty, `x0.len() != bounds.len()`, or a bound fails [`Bounds::validate`]
/// (callers validate user input first).
pub fn nelder_mead(f: &mut dyn FnMut(&[f64]) -> f64, x0: &[f64], bounds: &[Bounds], opts: NelderMeadOptions) -> NelderMeadResult {
    let n = x0.len();
    assert!(n > 0, "nelder_mead needs at least one parameter");
    assert_eq!(n, bounds.len(), "nelder_mead needs one bound per parameter");
    for b in bounds {
        if let Err(e) = b.validate() {
            panic!("nelder_mead: {e}");
        }
    }
    let mut u: Vec<f64> = x0.iter().zip(bounds).map(|(&x, b)| b.unmap(x)).collect();
    u.iter_mut().for_each(|v| *v = if v.is_nan() { 0.5 } else { v.clamp(0.0, 1.0) });
    let mut xbuf = vec![0.0; n];
    let mut eval = |u: &[f64]| -> f64 {
        for ((x, &ui), b) in xbuf.iter_mut().zip(u).zip(bounds) {
            *x = b.map(ui).clamp(b.lower, b.upper);
        }
        let v = f(&xbuf);
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    let mut total = Run { u, f: f64::INFINITY, evals: 0, iters: 0, converged: false };
    loop {
        let limits = NelderMeadOptions {
            max_evals: opts.max_evals.saturating_sub(total.evals),
            max_iters: opts.max_iters.saturating_sub(total.iters),
            ..opts.clone()
        };
        let run = simplex_search(&mut eval, &total.u, &limits);
        // The first run always earns a restart; later ones only while they keep improving.
        let improved = total.evals == 0 || run.f < total.f - opts.fatol;
        total.evals += run.evals;
        total.iters += run.iters;
        total.converged = run.converged;
        if run.f <= total.f {
            total.u = run.u;
            total.f = run.f;
        }
        if !run.converged || !improved || total.evals >= opts.max_evals || total.iters >= opts.max_iters {
            break;
        }
    }
    let x = total.u.iter().zip(bounds).map(|(&u, b)| b.map(u).clamp(b.lower, b.upper)).collect();
    NelderMeadResult { x, f: total.f, evals: total.evals, iters: total.iters, converged: total.converged }
}

struct Run {
    u: Vec<f64>,
    f: f64,
    evals: usize,
    iters: usize,
    converged: bool,
}

/// One Nelder-Mead run in unit coordinates from `u0`.
fn simplex_search(eval: &mut dyn FnMut(&[f64]) -> f64, u0: &[f64], opts: &NelderMeadOptions) -> Run {
    let n = u0.len();
    let (alpha, gamma, rho, sigma) = if opts.adaptive {
        let nf = n as f64;
        (1.0, 1.0 + 2.0 / nf, 0.75 - 1.0 / (2.0 * nf), 1.0 - 1.0 / nf)
    } else {
        (1.0, 2.0, 0.5, 0.5)
    };

    let mut evals = 0usize;
    let mut eval = |u: &[f64], evals: &mut usize| -> f64 {
        *evals += 1;
        eval(u)
    };
    let project = |u: &mut [f64]| u.iter_mut().for_each(|v| *v = v.clamp(0.0, 1.0));

    // Initial simplex: x0 plus a step along each axis, stepping inward where x0 sits near the top.
    let mut simplex: Vec<Vec<f64>> = vec![u0.to_vec()];
    for i in 0..n {
        let mut v = u0.to_vec();
        v[i] = if v[i] + opts.initial_step <= 1.0 { v[i] + opts.initial_step } else { v[i] - opts.initial_step };
        simplex.push(v);
    }
    let mut fvals: Vec<f64> = simplex.iter().map(|v| eval(v, &mut evals)).collect();

    let mut iters = 0usize;
    let mut converged = false;
    let mut centroid = vec![0.0; n];
    let trial = |c: &[f64], toward: &[f64], coef: f64| -> Vec<f64> {
        // c + coef (toward - c), projected onto the box.
        let mut v: Vec<f64> = c.iter().zip(toward).map(|(&ci, &ti)| ci + coef * (ti - ci)).collect();
        project(&mut v);
        v
    };
    loop {
        // Stable sort by value: ties keep their order, so runs are reproducible.
        let mut order: Vec<usize> = (0..=n).collect();
        order.sort_by(|&a, &b| fvals[a].total_cmp(&fvals[b]));
        simplex = order.iter().map(|&i| simplex[i].clone()).collect();
        fvals = order.iter().map(|&i| fvals[i]).collect();

        let xspread = simplex[1..].iter().flat_map(|v| v.iter().zip(&simplex[0]).map(|(a, b)| (a - b).abs())).fold(0.0, f64::max);
        let fspread = fvals[1..].iter().map(|v| (v - fvals[0]).abs()).fold(0.0, f64::max);
        if xspread <= opts.xatol && fspread <= opts.fatol {
            converged = true;
            break;
        }
        if evals >= opts.max_evals || iters >= opts.max_iters {
            break;
        }
        iters += 1;

        centroid.iter_mut().for_each(|c| *c = 0.0);
        for v in &simplex[..n] {
            for (c, x) in centroid.iter_mut().zip(v) {
                *c += x / n as f64;
            }
        }
        let worst = simplex[n].clone();
        // Reflection: c + alpha (c - worst) = c + (-alpha) (worst - c).
        let xr = trial(&centroid, &worst, -alpha);
        let fr = eval(&xr, &mut evals);
        if fr < fvals[0] {
            let xe = trial(&centroid, &xr, gamma);
            let fe = eval(&xe, &mut evals);
            if fe < fr {
                simplex[n] = xe;
                fvals[n] = fe;
            } else {
                simplex[n] = xr;
                fvals[n] = fr;
            }
            continue;
        }
        if fr < fvals[n - 1] {
            simplex[n] = xr;
            fvals[n] = fr;
            continue;
        }
        // Contraction: outside (towards the reflection) if it improved on the worst, else inside.
        let outside = fr < fvals[n];
        let xc = trial(&centroid, if outside { &xr } else { &worst }, rho);
        let fc = eval(&xc, &mut evals);
        if (outside && fc <= fr) || (!outside && fc < fvals[n]) {
            simplex[n] = xc;
            fvals[n] = fc;
            continue;
        }
        // Shrink towards the best vertex.
        let best = simplex[0].clone();
        for i in 1..=n {
            let v = trial(&best, &simplex[i], sigma);
            fvals[i] = eval(&v, &mut evals);
            simplex[i] = v;
        }
    }

    Run { u: simplex.swap_remove(0), f: fvals[0], evals, iters, converged }
}
