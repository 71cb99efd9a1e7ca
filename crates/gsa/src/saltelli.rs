//! Saltelli's cross-sampled design, laid out exactly as SALib builds it.

use crate::bounds::Bounds;
use crate::sobol_seq::{SobolSeq, MAX_DIMS, MAX_POINTS};

/// Which matrix a design row comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowKind {
    /// Matrix A (first `D` columns of the base sequence).
    A,
    /// A with column `i` taken from B.
    AB(usize),
    /// B with column `i` taken from A (second order only).
    BA(usize),
    /// Matrix B (last `D` columns of the base sequence).
    B,
}

/// The design of `SALib.sample.sobol.sample(problem, N, calc_second_order, scramble=False,
/// skip_values=skip)` (without groups): a Sobol base sequence of dimension `2D` starting at
/// index `skip`; for each base sample `i` the rows are `A, AB_1..AB_D, [BA_1..BA_D], B`.
///
/// Rows are computed on demand from their index, so a design of millions of rows needs no
/// memory beyond the direction numbers, and any shard of rows can be produced independently.
#[derive(Clone, Debug)]
pub struct SaltelliDesign {
    /// N, the number of base samples.
    pub base_samples: u64,
    /// D, the number of parameters.
    pub dims: usize,
    /// Whether the BA rows for second-order indices are included.
    pub second_order: bool,
    /// Base-sequence points skipped before the first (SALib's `skip_values`).
    pub skip: u64,
    seq: SobolSeq,
}

impl SaltelliDesign {
    /// See [`SaltelliDesign::try_new`].
    ///
    /// # Panics
    /// On the errors `try_new` reports; callers holding user input should use `try_new`.
    pub fn new(base: u64, dims: usize, second_order: bool, skip: u64, scramble: Option<u64>) -> Self {
        match Self::try_new(base, dims, second_order, skip, scramble) {
            Ok(d) => d,
            Err(e) => panic!("invalid Saltelli design: {e}"),
        }
    }

    /// A design with `base` base samples over `dims` parameters. `scramble = Some(seed)`
    /// scrambles the base sequence (see [`SobolSeq`]).
    pub fn try_new(base: u64, dims: usize, second_order: bool, skip: u64, scramble: Option<u64>) -> Result<Self, String> {
        if base == 0 {
            return Err("the base sample count must be at least 1".into());
        }
        if dims == 0 {
            return Err("a Saltelli design needs at least one parameter".into());
        }
        if 2 * dims > MAX_DIMS {
            return Err(format!(
                "a Saltelli design over {dims} parameters needs a {}-dimensional Sobol sequence; at most {MAX_DIMS} are available",
                2 * dims
            ));
        }
        if skip.checked_add(base).is_none_or(|end| end > MAX_POINTS) {
            return Err(format!("skip + base samples must not exceed 2^53 (got {skip} + {base})"));
        }
        let per = if second_order { 2 * dims as u64 + 2 } else { dims as u64 + 2 };
        if base.checked_mul(per).is_none() {
            return Err(format!("{base} base samples x {per} rows overflows the row count"));
        }
        let seq = SobolSeq::new(2 * dims, scramble)?;
        Ok(SaltelliDesign { base_samples: base, dims, second_order, skip, seq })
    }

    /// Rows per base sample: `D + 2`, or `2D + 2` with second order.
    pub fn rows_per_base(&self) -> u64 {
        rows_per_base(self.dims, self.second_order) as u64
    }

    /// Total rows: `N (D + 2)`, or `N (2D + 2)` with second order.
    pub fn rows(&self) -> u64 {
        self.base_samples * self.rows_per_base()
    }

    /// The base sample a row belongs to (0-based, before `skip`) and which matrix it is from.
    pub fn row_kind(&self, r: u64) -> (u64, RowKind) {
        let per = self.rows_per_base();
        let (i, k) = (r / per, (r % per) as usize);
        let d = self.dims;
        let kind = if k == 0 {
            RowKind::A
        } else if k <= d {
            RowKind::AB(k - 1)
        } else if self.second_order && k <= 2 * d {
            RowKind::BA(k - 1 - d)
        } else {
            RowKind::B
        };
        (i, kind)
    }

    /// The row of the same base sample that row `r` differs from in one parameter, for a
    /// warm start: AB_i -> its A row, BA_i -> its B row; `None` for the A and B rows.
    pub fn warm_anchor(&self, r: u64) -> Option<u64> {
        let per = self.rows_per_base();
        let first = r - r % per;
        match self.row_kind(r).1 {
            RowKind::A | RowKind::B => None,
            RowKind::AB(_) => Some(first),
            RowKind::BA(_) => Some(first + per - 1),
        }
    }

    /// Row `r` in the unit cube `[0, 1)^D`.
    ///
    /// # Panics
    /// If `r >= rows()` or `out.len() != dims`.
    pub fn row_unit(&self, r: u64, out: &mut [f64]) {
        assert!(r < self.rows(), "row {r} is outside the design's {} rows", self.rows());
        assert_eq!(out.len(), self.dims, "output slice length must equal the parameter count");
        let (i, kind) = self.row_kind(r);
        let idx = self.skip + i;
        let d = self.dims;
        for (j, o) in out.iter_mut().enumerate() {
            // Base-sequence column: j is A's column j, j + D is B's column j.
            let col = match kind {
                RowKind::A => j,
                RowKind::B => j + d,
                RowKind::AB(k) => {
                    if j == k {
                        j + d
                    } else {
                        j
                    }
                }
                RowKind::BA(k) => {
                    if j == k {
                        j
                    } else {
                        j + d
                    }
                }
            };
            *o = self.seq.coord(idx, col);
        }
    }

    /// Row `r` mapped onto the parameters' bounds.
    ///
    /// # Panics
    /// As [`SaltelliDesign::row_unit`], or if `bounds.len() != dims`.
    pub fn row_mapped(&self, r: u64, bounds: &[Bounds], out: &mut [f64]) {
        assert_eq!(bounds.len(), self.dims, "one bound per parameter");
        self.row_unit(r, out);
        for (o, b) in out.iter_mut().zip(bounds) {
            *o = b.map(*o);
        }
    }
}

pub(crate) fn rows_per_base(dims: usize, second_order: bool) -> usize {
    if second_order {
        2 * dims + 2
    } else {
        dims + 2
    }
}
