//! Model-agnostic sampling designs and sensitivity estimators for circuitc's studies.
//!
//! Nothing here knows about circuits: a study turns parameters into [`Bounds`], asks a design
//! for unit-cube rows, maps them, runs the model, and hands the outputs back to an estimator.
//!
//! - [`SobolSeq`]: the unscrambled Sobol sequence (Joe-Kuo 6.21201 directions), equal to
//!   `scipy.stats.qmc.Sobol(d, scramble=False)`, with random access by index so shards can
//!   start anywhere; optional seeded LMS + digital-shift scrambling.
//! - [`SaltelliDesign`]: the A / AB_i / (BA_i) / B design exactly as
//!   `SALib.sample.sobol.sample(..., scramble=False, skip_values=...)` lays it out, one row
//!   at a time, so millions of rows never sit in memory.
//! - [`latin_hypercube`], [`uniform`]: seeded pseudo-random designs.
//! - [`sobol_indices`], [`sobol_convergence`]: S1 (Saltelli 2010), ST (Jansen), S2, with
//!   bootstrap intervals, matching `SALib.analyze.sobol.analyze`'s point estimates.
//! - [`local_sensitivity_forward`], [`local_sensitivity_central`]: `sigma = (dy/y)/(dx/x)`.
//! - [`nelder_mead`]: a deterministic box-constrained simplex minimiser for local refinement.
//!
//! Everything is deterministic given its seeds; the tests compare against scipy/SALib
//! fixtures (`tests/fixtures/make_fixtures.py`) and analytic results.
//!
//! ```
//! use circuitc_gsa::{sobol_indices, Bounds, SaltelliDesign};
//!
//! // y = x0 + 2 x1 on [0, 1]^2: S1 = ST = [0.2, 0.8].
//! let bounds = [Bounds::linear(0.0, 1.0), Bounds::linear(0.0, 1.0)];
//! let design = SaltelliDesign::new(1024, 2, false, 0, None);
//! let mut x = [0.0; 2];
//! let y: Vec<f64> = (0..design.rows())
//!     .map(|r| {
//!         design.row_mapped(r, &bounds, &mut x);
//!         x[0] + 2.0 * x[1]
//!     })
//!     .collect();
//! let s = sobol_indices(&y, 2, false, 100, 0.95, 0).unwrap();
//! assert!((s.st[1] - 0.8).abs() < 0.01);
//! ```

#![warn(missing_docs)]

mod bounds;
mod indices;
mod local;
mod nelder_mead;
mod random;
mod saltelli;
mod sobol_seq;

pub use bounds::{Bounds, Scale};
pub use indices::{
    sobol_convergence, sobol_indices, z_value, ConvergenceRow, SobolIndices, CONVERGENCE_FRACTIONS, DEFAULT_CONF_LEVEL,
    DEFAULT_NUM_RESAMPLES,
};
pub use local::{local_sensitivity_central, local_sensitivity_forward};
pub use nelder_mead::{nelder_mead, NelderMeadOptions, NelderMeadResult};
pub use random::{is_power_of_two, latin_hypercube, uniform};
pub use saltelli::{RowKind, SaltelliDesign};
pub use sobol_seq::{SobolSeq, MAX_DIMS, MAX_POINTS};
