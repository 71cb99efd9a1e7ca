//! Simulations and the studies built on them: metrics of the final cycle, periodic steady
//! state, and (in later modules) sweeps, searches and sensitivity analyses.

#![warn(missing_docs)]

pub mod attribution;
pub mod batch;
pub mod fit;
pub mod metrics;
pub mod simulate;
pub mod study;

pub use metrics::Metrics;
pub use simulate::{Outcome, RunFailure, RunMode, RunOptions, SetupError, Simulator, Waveforms};
