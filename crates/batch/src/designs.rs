//! Sample designs as random-access row functions for a [`BatchPlan`](crate::BatchPlan).

use std::sync::Arc;

use circuitc_gsa::{latin_hypercube, Bounds, SaltelliDesign, SobolSeq};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{invalid, BatchError};
use crate::plan::{check_names, RowInputs, WarmFrom};

/// How a search draws its points in the parameter box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Sampler {
    /// `samples` consecutive points of the Sobol sequence (from index `skip`), optionally
    /// scrambled with the seed.
    Sobol {
        /// Scramble the sequence with this seed (`None`: the plain sequence).
        #[serde(default)]
        scramble: Option<u64>,
        /// Sequence points skipped first.
        #[serde(default)]
        skip: u64,
    },
    /// Every row of a Saltelli design with `samples` base samples (`N (D + 2)` rows, or
    /// `N (2D + 2)` with second order): the paper's search evaluated the Sobol study's rows.
    Saltelli {
        /// Include the `BA` rows of a second-order design.
        #[serde(default)]
        second_order: bool,
        /// Scramble the base sequence with this seed (`None`: the plain sequence).
        #[serde(default)]
        scramble: Option<u64>,
        /// Base-sequence points skipped first.
        #[serde(default)]
        skip: u64,
    },
    /// Latin hypercube of `samples` points. The one design that is held in memory
    /// (`samples x D` doubles: 40 MB for half a million points of 10 parameters), because
    /// its strata permutations are global.
    Lhs {
        /// Seed of the strata permutations and the points within them.
        seed: u64,
    },
    /// Independent uniform points, identical to `circuitc_gsa::uniform(samples, D, seed)`,
    /// computed row by row.
    Uniform {
        /// Seed of the random stream.
        seed: u64,
    },
}

/// Checks parameter names and bounds; the messages name the parameter.
pub(crate) fn check_params(params: &[(String, Bounds)]) -> Result<(), BatchError> {
    if params.is_empty() {
        return Err(invalid("the study has no parameters"));
    }
    let names: Vec<String> = params.iter().map(|(n, _)| n.clone()).collect();
    check_names("parameter", &names)?;
    for (n, b) in params {
        b.validate().map_err(|e| invalid(format!("parameter `{n}`: {e}")))?;
    }
    Ok(())
}

/// A warning when a Sobol-based sample count is not a power of two (as SALib and scipy warn):
/// the sequence's balance properties hold only at powers of two.
pub(crate) fn power_of_two_warning(n: u64, what: &str) -> Option<String> {
    (!n.is_power_of_two()).then(|| {
        format!(
            "{what} {n} is not a power of two; Sobol sequences are balanced only at powers of two \
             (the convergence properties of the Sobol' sequence are lost); consider {}",
            n.next_power_of_two()
        )
    })
}

/// Rows and the row function of a design over `params`, plus warnings.
pub(crate) fn sampler_rows(
    sampler: &Sampler,
    samples: u64,
    params: &[(String, Bounds)],
) -> Result<(u64, RowInputs, Option<WarmFrom>, Vec<String>), BatchError> {
    if samples == 0 {
        return Err(invalid("the sample count is zero; give at least one sample"));
    }
    let bounds: Arc<Vec<Bounds>> = Arc::new(params.iter().map(|(_, b)| *b).collect());
    let d = bounds.len();
    let mut warnings = Vec::new();
    let mut warm_from: Option<WarmFrom> = None;
    let out: (u64, RowInputs) = match *sampler {
        Sampler::Sobol { scramble, skip } => {
            warnings.extend(power_of_two_warning(samples, "the sample count"));
            if skip.checked_add(samples).is_none_or(|e| e > circuitc_gsa::MAX_POINTS) {
                return Err(invalid("skip + samples exceeds the Sobol sequence's 2^53 points"));
            }
            let seq = SobolSeq::new(d, scramble).map_err(invalid)?;
            let f = move |r: u64, x: &mut [f64]| {
                seq.point(skip + r, x);
                for (v, b) in x.iter_mut().zip(bounds.iter()) {
                    *v = b.map(*v);
                }
            };
            (samples, Arc::new(f))
        }
        Sampler::Saltelli { second_order, scramble, skip } => {
            warnings.extend(power_of_two_warning(samples, "the base sample count"));
            let design = SaltelliDesign::try_new(samples, d, second_order, skip, scramble).map_err(invalid)?;
            let rows = design.rows();
            // AB_i rows start from their A row's orbit, one parameter away (BA_i from B's).
            let anchors = design.clone();
            warm_from = Some(Arc::new(move |r| anchors.warm_anchor(r)));
            let f = move |r: u64, x: &mut [f64]| design.row_mapped(r, &bounds, x);
            (rows, Arc::new(f))
        }
        Sampler::Lhs { seed } => {
            let n = usize::try_from(samples).map_err(|_| invalid("too many samples for a Latin hypercube"))?;
            let pts = latin_hypercube(n, d, seed);
            let flat: Vec<f64> = pts.into_iter().flat_map(|row| row.into_iter().zip(bounds.iter()).map(|(u, b)| b.map(u))).collect();
            let flat = Arc::new(flat);
            let f = move |r: u64, x: &mut [f64]| {
                let i = r as usize * d;
                x.copy_from_slice(&flat[i..i + d]);
            };
            (samples, Arc::new(f))
        }
        Sampler::Uniform { seed } => {
            let f = move |r: u64, x: &mut [f64]| {
                uniform_row(seed, d, r, x);
                for (v, b) in x.iter_mut().zip(bounds.iter()) {
                    *v = b.map(*v);
                }
            };
            (samples, Arc::new(f))
        }
    };
    Ok((out.0, out.1, warm_from, warnings))
}

/// Row `r` of `circuitc_gsa::uniform(n, dims, seed)` without generating rows `0..r`: that
/// design draws one `u64` (two 32-bit ChaCha words) per value, row after row, so row `r`
/// starts at word `2 r dims` of the stream.
pub fn uniform_row(seed: u64, dims: usize, r: u64, out: &mut [f64]) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_word_pos(2 * r as u128 * dims as u128);
    for v in out.iter_mut() {
        *v = rng.random::<f64>();
    }
}
