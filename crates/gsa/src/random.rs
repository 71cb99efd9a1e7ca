//! Seeded pseudo-random designs: Latin hypercube and plain uniform.
//!
//! Both draw from ChaCha8 seeded with `seed_from_u64(seed)`, which is specified by the
//! algorithm rather than by a library version's choice of "standard" generator, so a seed
//! gives the same design on every platform and release.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The largest `f64` below 1, so a jittered point never lands on the upper edge.
const BELOW_ONE: f64 = 1.0 - f64::EPSILON / 2.0;

/// `n` points in `[0, 1)^dims`, one per stratum `[k/n, (k+1)/n)` in every dimension,
/// placed uniformly at random within its stratum (McKay's LHS, "centered = false").
///
/// Draw order: for each dimension, a Fisher-Yates permutation of the strata, then `n`
/// jitters. Returned as `n` rows of `dims` values.
pub fn latin_hypercube(n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = vec![vec![0.0; dims]; n];
    let mut perm: Vec<u64> = Vec::with_capacity(n);
    for d in 0..dims {
        perm.clear();
        perm.extend(0..n as u64);
        for i in (1..n).rev() {
            // u64 ranges: rand samples them the same way on 32- and 64-bit targets.
            let j = rng.random_range(0..=i as u64) as usize;
            perm.swap(i, j);
        }
        for (row, &stratum) in out.iter_mut().zip(&perm) {
            let u: f64 = rng.random();
            // (k + u) / n can round up to (k + 1) / n, i.e. 1.0 for the last stratum.
            row[d] = ((stratum as f64 + u) / n as f64).min(BELOW_ONE);
        }
    }
    out
}

/// `n` independent uniform points in `[0, 1)^dims`, row by row.
pub fn uniform(n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| (0..dims).map(|_| rng.random::<f64>()).collect()).collect()
}

/// Whether `n` is a positive power of two. Sobol designs balance only at powers of two, so
/// callers warn otherwise, as scipy and SALib do.
pub fn is_power_of_two(n: u64) -> bool {
    n.is_power_of_two()
}
