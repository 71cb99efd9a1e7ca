//! The results schema: every JSON file circuitc writes into a results directory, as serde
//! types shared by the writers (`circuitc run`, the points studies, the batch studies) and
//! the readers (figures, the report, `circuitc merge`).
//!
//! | File | Type | Written by |
//! |------|------|------------|
//! | `metrics.json` | [`RunResults`] | `circuitc run CIRCUIT --out DIR` |
//! | `results.json` | [`StudyResults`] | `circuitc run STUDY.yaml --out DIR` (sweeps, grids, scenarios, attribution) |
//! | `<study>/manifest.json` | [`Manifest`] | a batch study: what its `chunks/` hold (its version is `format`) |
//! | `<study>/sobol.json`, `<study>/local.json`, `<study>/search.json`, `<study>/fit.json` | [`BatchResults`] | a batch study (`--study NAME`) |
//!
//! Every file carries [`SCHEMA_VERSION`] as `schema_version`, and each study its kind
//! ([`StudyKind`], [`BatchResult`]'s `kind`): readers choose what to do with a study by its
//! kind, never by its name. [`read`] refuses a file without a version (written before the
//! schema), with a newer version, or of another layout, with a message that names the file
//! and says what to do. docs/design.md ("Results directory") describes the fields and units.

#![warn(missing_docs)]

mod batch;
mod fit;
mod manifest;
mod named;
pub mod nullable;
mod read;
mod run;
mod study;

pub use batch::{
    Adaptive, AdaptiveStage, BatchResult, BatchResults, ConvergenceStep, Goal, LocalEntry, LocalResult, ParamIndices, RankedRow,
    RefinedPoint, SearchResult, SobolResult, Target, BATCH_FILES,
};
pub use fit::{FitParameter, FitProfile, FitResidual, FitResult, FitStart};
pub use manifest::{Manifest, Shard, BATCH_FORMAT};
pub use named::Named;
pub use read::{read, ReadError, Redo};
pub use run::{ChamberColumns, ModelSummary, RunResults, SolverCounts};
pub use study::{
    Attribution, Axis, Baseline, BestFit, Cohort, CohortFit, FitEntry, PointResult, PointValue, StudyEntry, StudyKind, StudyResults,
};

/// The schema version this build writes and reads. Raised when a field changes meaning or
/// is removed; adding an optional field keeps it (readers ignore what they do not know).
pub const SCHEMA_VERSION: u32 = 1;

/// The key every results file holds its version under.
pub const VERSION_KEY: &str = "schema_version";
