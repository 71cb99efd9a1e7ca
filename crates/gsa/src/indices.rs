//! Sobol sensitivity indices from a Saltelli design's outputs, as `SALib.analyze.sobol.analyze`.
//!
//! The point estimates follow SALib 1.6 step by step, so they agree with it to rounding:
//! the outputs are first standardised over all rows (`(Y - mean) / std`, which matters because
//! the Saltelli 2010 first-order estimator is not shift-invariant); the variance is the
//! population variance of `concat(f_A, f_B)`;
//! `S1_i = mean(f_B (f_ABi - f_A)) / Var` (Saltelli 2010),
//! `ST_i = 0.5 mean((f_A - f_ABi)^2) / Var` (Jansen),
//! `S2_ij = mean(f_BAi f_ABj - f_A f_B) / Var - S1_i - S1_j` (Saltelli 2002);
//! an index is 0 when `concat(f_A, f_B)` is constant (peak-to-peak <= machine epsilon) or its
//! variance is <= machine epsilon, exactly where SALib returns 0.
//!
//! Confidence half-widths are `z((1 + conf_level) / 2)` times the sample standard deviation
//! (ddof = 1) of the estimator over bootstrap resamples of the base samples. The resampling
//! indices come from ChaCha8 (seed, stream = resample number), not numpy's generator, so the
//! intervals match SALib's statistically, not digit for digit. Resamples are independent
//! streams, so the result does not depend on how many threads rayon uses.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};

use crate::saltelli::rows_per_base;

/// SALib's default number of bootstrap resamples.
pub const DEFAULT_NUM_RESAMPLES: usize = 100;
/// SALib's default confidence level.
pub const DEFAULT_CONF_LEVEL: f64 = 0.95;
/// Divisors of N for the convergence table: indices at N/8, N/4, N/2 and N.
pub const CONVERGENCE_FRACTIONS: [u64; 4] = [8, 4, 2, 1];

/// First-order, total and (optionally) second-order indices with confidence half-widths.
///
/// `s2[i][j]` is filled for `i < j` only; the diagonal and lower triangle are NaN, as in
/// SALib. In JSON those NaNs are written as `null` (and read back as NaN).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolIndices {
    /// First-order index of each parameter (Saltelli 2010).
    pub s1: Vec<f64>,
    /// Confidence half-width of each `s1`.
    pub s1_conf: Vec<f64>,
    /// Total index of each parameter (Jansen).
    pub st: Vec<f64>,
    /// Confidence half-width of each `st`.
    pub st_conf: Vec<f64>,
    /// Second-order indices `s2[i][j]` for `i < j`, when the design has the BA rows.
    #[serde(default, with = "nan_matrix")]
    pub s2: Option<Vec<Vec<f64>>>,
    /// Confidence half-widths of `s2`.
    #[serde(default, with = "nan_matrix")]
    pub s2_conf: Option<Vec<Vec<f64>>>,
}

/// One row of the convergence table: the indices from the first `base_samples` base samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceRow {
    /// How many base samples these indices use.
    pub base_samples: u64,
    /// The indices from those samples.
    pub indices: SobolIndices,
}

/// The two-sided normal quantile `z` with `P(|Z| <= z) = conf_level` (1.96 for 0.95),
/// SALib's `norm.ppf(0.5 + conf_level / 2)`.
pub fn z_value(conf_level: f64) -> f64 {
    Normal::standard().inverse_cdf(0.5 + conf_level / 2.0)
}

/// Sobol indices from `outputs`, one per row of a [`crate::SaltelliDesign`] over `dims`
/// parameters, in the design's row order.
///
/// Errors: a length that is not a positive multiple of the rows per base sample, fewer than
/// two resamples, `conf_level` outside (0, 1), or non-finite outputs (the message says how many).
pub fn sobol_indices(
    outputs: &[f64],
    dims: usize,
    second_order: bool,
    num_resamples: usize,
    conf_level: f64,
    seed: u64,
) -> Result<SobolIndices, String> {
    let n = check_inputs(outputs, dims, second_order, num_resamples, conf_level)?;
    let step = rows_per_base(dims, second_order);
    let d = dims;
    let pairs = if second_order { d * (d - 1) / 2 } else { 0 };

    let len = outputs.len() as f64;
    let mean = outputs.iter().sum::<f64>() / len;
    let std = (outputs.iter().map(|y| (y - mean) * (y - mean)).sum::<f64>() / len).sqrt();
    if std == 0.0 {
        // Constant output: SALib divides by zero here and every index and interval comes out 0.
        return Ok(assemble(d, second_order, vec![0.0; d], vec![0.0; d], vec![0.0; pairs], vec![0.0; d], vec![0.0; d], vec![0.0; pairs]));
    }
    let y: Vec<f64> = outputs.iter().map(|v| (v - mean) / std).collect();
    let layout = Layout { step, d, second_order, n };

    let point = layout.sums(&y, None);
    let est = point.estimates(&layout, point.max - point.min <= f64::EPSILON);

    let resamples: Vec<Sums> = (0..num_resamples)
        .into_par_iter()
        .map(|b| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(b as u64);
            let idx: Vec<usize> = (0..n).map(|_| rng.random_range(0..n as u64) as usize).collect();
            layout.sums(&y, Some(&idx))
        })
        .collect();
    // SALib takes peak-to-peak over all resamples together, for both checks below.
    let lo = resamples.iter().map(|s| s.min).fold(f64::INFINITY, f64::min);
    let hi = resamples.iter().map(|s| s.max).fold(f64::NEG_INFINITY, f64::max);
    let ptp = hi - lo;
    let boot: Vec<Estimates> = resamples.iter().map(|s| s.estimates(&layout, ptp <= f64::EPSILON)).collect();
    let z = z_value(conf_level);
    let conf = |f: &dyn Fn(&Estimates) -> f64, check_ptp: bool| -> f64 {
        if check_ptp && ptp == 0.0 {
            0.0
        } else {
            z * sample_std(boot.iter().map(f))
        }
    };
    let s1_conf = (0..d).map(|j| conf(&|e| e.s1[j], true)).collect();
    let st_conf = (0..d).map(|j| conf(&|e| e.st[j], true)).collect();
    let s2_conf = (0..pairs).map(|p| conf(&|e| e.s2[p], false)).collect();
    Ok(assemble(d, second_order, est.s1, est.st, est.s2, s1_conf, st_conf, s2_conf))
}

/// Indices from growing prefixes of the design: for each `f` in `fractions`, the first
/// `N / f` base samples (N/8, N/4, N/2, N with [`CONVERGENCE_FRACTIONS`]). A prefix of base
/// samples is a prefix of the rows, and each row is analysed exactly as [`sobol_indices`]
/// would analyse that prefix alone (standardised over the prefix, same seed).
pub fn sobol_convergence(
    outputs: &[f64],
    dims: usize,
    second_order: bool,
    fractions: &[u64],
    num_resamples: usize,
    conf_level: f64,
    seed: u64,
) -> Result<Vec<ConvergenceRow>, String> {
    let n = check_inputs(outputs, dims, second_order, num_resamples, conf_level)? as u64;
    let step = rows_per_base(dims, second_order) as u64;
    fractions
        .iter()
        .map(|&f| {
            if f == 0 {
                return Err("a convergence fraction must be a positive divisor of N".to_string());
            }
            let k = n / f;
            if k == 0 {
                return Err(format!("N/{f} is zero base samples for N = {n}"));
            }
            let rows = (k * step) as usize;
            let indices = sobol_indices(&outputs[..rows], dims, second_order, num_resamples, conf_level, seed)?;
            Ok(ConvergenceRow { base_samples: k, indices })
        })
        .collect()
}

/// Validates the arguments; returns N, the number of base samples.
fn check_inputs(outputs: &[f64], dims: usize, second_order: bool, num_resamples: usize, conf_level: f64) -> Result<usize, String> {
    if dims == 0 {
        return Err("Sobol indices need at least one parameter".into());
    }
    let step = rows_per_base(dims, second_order);
    if outputs.is_empty() || !outputs.len().is_multiple_of(step) {
        return Err(format!(
            "{} outputs is not a positive multiple of {step} rows per base sample ({dims} parameters, second order {}); \
             check that second_order matches the design",
            outputs.len(),
            if second_order { "on" } else { "off" }
        ));
    }
    if !(conf_level > 0.0 && conf_level < 1.0) {
        return Err(format!("confidence level must be between 0 and 1 (got {conf_level})"));
    }
    if num_resamples < 2 {
        return Err(format!("bootstrap intervals need at least 2 resamples (got {num_resamples})"));
    }
    let bad = outputs.iter().filter(|v| !v.is_finite()).count();
    if bad > 0 {
        let first = outputs.iter().position(|v| !v.is_finite()).unwrap_or(0);
        return Err(format!(
            "{bad} of {} model outputs are not finite (NaN or infinite; first at row {first}); \
             Sobol indices need every run of the design",
            outputs.len()
        ));
    }
    Ok(outputs.len() / step)
}

struct Layout {
    step: usize,
    d: usize,
    second_order: bool,
    n: usize,
}

/// Sums over one set of base samples (all of them, or one bootstrap resample).
struct Sums {
    min: f64,
    max: f64,
    var: f64,
    s1: Vec<f64>,
    st: Vec<f64>,
    /// Pairs `(j, k)`, `j < k`, in row-major order.
    s2: Vec<f64>,
}

struct Estimates {
    s1: Vec<f64>,
    st: Vec<f64>,
    s2: Vec<f64>,
}

impl Layout {
    fn sums(&self, y: &[f64], idx: Option<&[usize]>) -> Sums {
        let (n, step, d) = (self.n, self.step, self.d);
        let block = |i: usize| {
            let b = idx.map_or(i, |v| v[i]);
            &y[b * step..(b + 1) * step]
        };
        // Two passes for the variance, as numpy does, so a large mean cannot cancel it away.
        let (mut sum, mut min, mut max) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..n {
            let r = block(i);
            let (a, b) = (r[0], r[step - 1]);
            sum += a + b;
            min = min.min(a).min(b);
            max = max.max(a).max(b);
        }
        let m = sum / (2 * n) as f64;
        let pairs = if self.second_order { d * (d - 1) / 2 } else { 0 };
        let (mut ss, mut s1, mut st, mut s2) = (0.0, vec![0.0; d], vec![0.0; d], vec![0.0; pairs]);
        for i in 0..n {
            let r = block(i);
            let (a, b) = (r[0], r[step - 1]);
            ss += (a - m) * (a - m) + (b - m) * (b - m);
            for j in 0..d {
                let ab = r[1 + j];
                s1[j] += b * (ab - a);
                st[j] += (a - ab) * (a - ab);
            }
            if self.second_order {
                let ab_ba = a * b;
                let mut p = 0;
                for j in 0..d {
                    let ba = r[1 + d + j];
                    for k in j + 1..d {
                        s2[p] += ba * r[1 + k] - ab_ba;
                        p += 1;
                    }
                }
            }
        }
        Sums { min, max, var: ss / (2 * n) as f64, s1, st, s2 }
    }
}

impl Sums {
    fn estimates(&self, l: &Layout, constant: bool) -> Estimates {
        let n = l.n as f64;
        let ok = !constant && self.var > f64::EPSILON;
        let div = |s: f64| if ok { (s / n) / self.var } else { 0.0 };
        let s1: Vec<f64> = self.s1.iter().map(|&s| div(s)).collect();
        let st = self.st.iter().map(|&s| if ok { 0.5 * (s / n) / self.var } else { 0.0 }).collect();
        let mut s2 = Vec::with_capacity(self.s2.len());
        if l.second_order {
            let mut p = 0;
            for j in 0..l.d {
                for k in j + 1..l.d {
                    s2.push(if constant { 0.0 } else { div(self.s2[p]) - s1[j] - s1[k] });
                    p += 1;
                }
            }
        }
        Estimates { s1, st, s2 }
    }
}

fn sample_std(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = values.clone().count() as f64;
    let m = values.clone().sum::<f64>() / n;
    (values.map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0)).sqrt()
}

#[allow(clippy::too_many_arguments)]
fn assemble(
    d: usize,
    second_order: bool,
    s1: Vec<f64>,
    st: Vec<f64>,
    s2: Vec<f64>,
    s1_conf: Vec<f64>,
    st_conf: Vec<f64>,
    s2_conf: Vec<f64>,
) -> SobolIndices {
    let square = |flat: &[f64]| {
        let mut m = vec![vec![f64::NAN; d]; d];
        let mut p = 0;
        for (j, row) in m.iter_mut().enumerate() {
            for v in row.iter_mut().skip(j + 1) {
                *v = flat[p];
                p += 1;
            }
        }
        m
    };
    SobolIndices { s2: second_order.then(|| square(&s2)), s2_conf: second_order.then(|| square(&s2_conf)), s1, s1_conf, st, st_conf }
}

/// Serde for a NaN-padded matrix: NaN <-> `null`, because JSON has no NaN.
mod nan_matrix {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    type Matrix = Option<Vec<Vec<f64>>>;

    pub fn serialize<S: Serializer>(m: &Matrix, s: S) -> Result<S::Ok, S::Error> {
        let m: Option<Vec<Vec<Option<f64>>>> =
            m.as_ref().map(|m| m.iter().map(|r| r.iter().map(|v| (!v.is_nan()).then_some(*v)).collect()).collect());
        m.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Matrix, D::Error> {
        let m: Option<Vec<Vec<Option<f64>>>> = Option::deserialize(d)?;
        Ok(m.map(|m| m.into_iter().map(|r| r.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect()).collect()))
    }
}
