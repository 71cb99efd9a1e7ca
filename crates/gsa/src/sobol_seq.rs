//! The Sobol low-discrepancy sequence with random access by index.
//!
//! Direction numbers come from the `sobol` crate, which embeds Joe and Kuo's
//! `new-joe-kuo-6.21201` table (the same table scipy ships) and applies the standard
//! Bratley-Fox recurrence. That crate only offers a sequential iterator, so the points are
//! built here from its direction numbers in the Antonov-Saleev Gray-code order:
//! point `i` is the XOR of the direction numbers selected by the bits of `gray(i) = i ^ (i >> 1)`.
//! This is exactly the order scipy's recursive generator visits, so for any index the point
//! equals `scipy.stats.qmc.Sobol(d, scramble=False)` after `fast_forward(i)`, and a shard can
//! start anywhere without generating what comes before.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sobol::params::JoeKuoD6;
use sobol::Sobol;

/// Bits per coordinate: an `f64` holds 53 bits exactly, and the `sobol` crate's `f64`
/// resolution is the same. scipy uses 30 bits, which gives identical values for the 2^30
/// points scipy can produce (the top bits of a direction number do not depend on the width).
const BITS: usize = 53;
/// Direction numbers are left-aligned in a `u64`; these are the bits in use.
const USED_MASK: u64 = !((1u64 << (64 - BITS)) - 1);
const TWO_POW_MINUS_64: f64 = 1.0 / 18_446_744_073_709_551_616.0;

/// Largest dimension the embedded Joe-Kuo table supports.
pub const MAX_DIMS: usize = 21201;
/// Number of distinct points at 53-bit resolution; indices must be below this.
pub const MAX_POINTS: u64 = 1u64 << BITS;

/// A Sobol sequence of fixed dimension, unscrambled or scrambled.
///
/// Unscrambled points are identical to `scipy.stats.qmc.Sobol(dims, scramble=False)`
/// (point 0 is all zeros). Scrambling is Matoušek's linear matrix scramble plus a digital
/// shift ("LMS + shift", the scheme scipy's `scramble=True` uses), drawn from a ChaCha8
/// generator seeded with the given seed; it is deterministic but not bit-identical to scipy.
#[derive(Clone, Debug)]
pub struct SobolSeq {
    dims: usize,
    scramble: Option<u64>,
    /// `dims * BITS` direction numbers, dimension-major, left-aligned in a `u64`.
    dirs: Vec<u64>,
    /// Digital shift per dimension (zero when unscrambled).
    shift: Vec<u64>,
}

impl SobolSeq {
    /// A `dims`-dimensional sequence; `scramble = Some(seed)` applies LMS + digital shift.
    pub fn new(dims: usize, scramble: Option<u64>) -> Result<Self, String> {
        if dims == 0 {
            return Err("a Sobol sequence needs at least one dimension".into());
        }
        if dims > MAX_DIMS {
            return Err(format!("a Sobol sequence supports at most {MAX_DIMS} dimensions (Joe-Kuo 6.21201), got {dims}"));
        }
        // The three embedded tables are prefixes of the same 21201-dimension file; load the
        // smallest that covers `dims` because the large one takes a while to decompress.
        let params = if dims <= 100 {
            JoeKuoD6::minimal()
        } else if dims <= 1000 {
            JoeKuoD6::standard()
        } else {
            JoeKuoD6::extended()
        };
        let per_dim = Sobol::<f64>::init_direction_vals::<u32>(dims, BITS, &params);
        let mut dirs = Vec::with_capacity(dims * BITS);
        for d in &per_dim {
            debug_assert_eq!(d.len(), BITS);
            dirs.extend_from_slice(d);
        }
        let mut shift = vec![0u64; dims];
        if let Some(seed) = scramble {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for d in 0..dims {
                // Lower-triangular (in digit order, most significant digit first) binary matrix
                // with unit diagonal: output digit t depends on input digits 0..=t, so each
                // elementary interval maps onto one of the same size and the net property survives.
                let mut rows = [0u64; BITS];
                for (t, row) in rows.iter_mut().enumerate() {
                    let diag = 1u64 << (63 - t);
                    // Digits more significant than t live in bits above `diag`.
                    let above = if t == 0 { 0 } else { !((diag << 1) - 1) };
                    *row = (rng.random::<u64>() & above) | diag;
                }
                for v in &mut dirs[d * BITS..(d + 1) * BITS] {
                    let mut y = 0u64;
                    for (t, row) in rows.iter().enumerate() {
                        y |= (((row & *v).count_ones() & 1) as u64) << (63 - t);
                    }
                    *v = y;
                }
                shift[d] = rng.random::<u64>() & USED_MASK;
            }
        }
        Ok(SobolSeq { dims, scramble, dirs, shift })
    }

    /// The dimension of each point.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// The scramble seed, if scrambled.
    pub fn scramble(&self) -> Option<u64> {
        self.scramble
    }

    /// Coordinate `dim` of point `index`, in `[0, 1)`.
    ///
    /// # Panics
    /// If `dim >= dims` or `index >= MAX_POINTS`.
    #[inline]
    pub fn coord(&self, index: u64, dim: usize) -> f64 {
        assert!(index < MAX_POINTS, "Sobol index {index} is beyond 2^{BITS}");
        let v = &self.dirs[dim * BITS..(dim + 1) * BITS];
        let mut x = self.shift[dim];
        let mut g = index ^ (index >> 1);
        while g != 0 {
            x ^= v[g.trailing_zeros() as usize];
            g &= g - 1;
        }
        // x has at most 53 significant bits, so the conversion is exact.
        x as f64 * TWO_POW_MINUS_64
    }

    /// Point `index` (0-based; point 0 is the origin when unscrambled) into `out`.
    ///
    /// # Panics
    /// If `out.len() != dims` or `index >= MAX_POINTS`.
    pub fn point(&self, index: u64, out: &mut [f64]) {
        assert_eq!(out.len(), self.dims, "output slice length must equal the dimension");
        for (d, o) in out.iter_mut().enumerate() {
            *o = self.coord(index, d);
        }
    }
}
