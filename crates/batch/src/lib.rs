//! The batch engine behind circuitc's studies, and the studies themselves (search, local
//! sensitivity, Sobol), independent of the model: anything that implements [`Evaluator`]
//! can be run.
//!
//! # The engine
//!
//! A [`BatchPlan`] is a number of rows and a pure function from a row index to that row's
//! inputs. [`run_batch`] evaluates the rows on every core (rayon; one evaluator per worker
//! thread, reused across rows), in chunks of [`RunConfig::chunk_rows`] rows (4096 by default),
//! and writes each chunk as its own Parquet file as soon as it is done. Memory stays at a few
//! chunks whatever the row count.
//!
//! - **Failures**: an `Err` from [`Evaluator::evaluate`], a panic inside it (caught; the
//!   evaluator is replaced), or a wrong output count marks that row `failed` with its
//!   message; outputs are NaN; the batch goes on and the summary counts failures.
//! - **Resume**: chunk files are written to a temporary name and renamed, so a chunk on disk
//!   is always whole, even after `kill -9` or a failed write (a full disk). Running the same
//!   batch into its directory again computes only the missing chunks (a complete batch is just
//!   analysed again). Row inputs depend only on the row index, so the result is bit-identical
//!   to an uninterrupted run. A directory written by another study, fingerprint, row count,
//!   chunk size or shard is refused, never mixed.
//! - **Integrity**: the manifest records each chunk's SHA-256; a chunk whose bytes no longer
//!   match (or whose footer is wrong) is redone on resume, with a warning.
//! - **One writer**: a run or a merge holds an OS lock on `batch.lock` ([`DirLock`]); a second
//!   run into the same directory is refused while the first is alive. The lock dies with the
//!   process, so a lock file left by a killed run does not block the next one.
//! - **Shards**: [`RunConfig::shard`] `= Some((k, n))` computes the `k`-th of `n` contiguous
//!   ranges of chunks ([`shard_chunks`]); [`merge`] joins the shard directories into one
//!   whose files are byte-identical to a single run's.
//!
//! # Output directory
//!
//! ```text
//! out/
//!   manifest.json                 study, fingerprint, input/output names, rows, chunk size, shard,
//!                                 each chunk's SHA-256
//!   batch.lock                    locked by the run writing the directory (pid and host inside)
//!   chunks/chunk-0000000000.parquet   rows 0..4096
//!   chunks/chunk-0000000001.parquet   rows 4096..8192, ...
//!   sobol.json, sobol_indices.csv, sobol_convergence.csv, [sobol_s2.csv]    (Sobol study)
//!   search.json, search_top.csv, [search_refined.csv]                       (search study)
//!   local.json, local_sensitivity.csv, local_top.csv                        (local study)
//! ```
//!
//! Each chunk has the columns `row` (uint64), one float64 column per input, one float64
//! column per output (NaN for a failed row), `status` (`"ok"` or `"failed"`) and `message`
//! (empty unless failed), then one float64 column per diagnostic the evaluator records
//! ([`Evaluator::diagnostic_names`]; for circuits `cycles`, `steps` and `residual`, NaN where
//! unknown), in one row group. Loading all rows, in order:
//!
//! ```text
//! pandas: df = pd.read_parquet("out/chunks")                        # needs pyarrow
//! polars: df = pl.read_parquet("out/chunks/*.parquet")
//! numpy:  y = pd.read_parquet("out/chunks", columns=["LVEF"])["LVEF"].to_numpy()
//!         or, after export_npy(out, out/npy):  y = np.load("out/npy/LVEF.npy")
//! ```
//!
//! [`read_column`], [`read_status`], [`for_each_chunk`], [`export_csv`] and [`export_npy`]
//! read a directory from Rust without holding more than one column or one chunk.
//!
//! # On a cluster (SLURM job array)
//!
//! Every shard is a separate process with its own output directory; any scheduler that can
//! start N numbered jobs works. With SLURM:
//!
//! ```text
//! #!/bin/bash
//! #SBATCH --array=1-16
//! #SBATCH --cpus-per-task=2
//! #SBATCH --time=01:00:00
//! #SBATCH --requeue
//! N=16
//! circuitc run models/lung_resection.yaml --study sobol \
//!     --shard $SLURM_ARRAY_TASK_ID/$N --out sobol.shard-$SLURM_ARRAY_TASK_ID --resume
//! ```
//!
//! `--resume` lets a requeued or timed-out task continue where it stopped. When all tasks
//! are done (`sbatch --dependency=afterok:<jobid>`), merge and analyse:
//!
//! ```text
//! circuitc merge sobol.shard-* --out sobol
//! circuitc run models/lung_resection.yaml --study sobol --out sobol --resume   # nothing left to compute
//! ```
//!
//! From Rust the same is [`run_batch`] (or a study) with `cfg.shard = Some((k, n))`, then
//! [`merge`] and [`sobol_analyze`] / [`search_analyze`] / [`local_analyze`].
//!
//! # Studies
//!
//! [`sobol_study`], [`search_study`] and [`local_study`] build their plan, run it with
//! [`run_batch`], and once every row is in, analyse it (reading one column or one chunk at a
//! time) and write CSV and JSON summaries into the output directory. Only the design enters
//! the fingerprint, so changing the metrics, targets, bootstrap settings or `top_k` and
//! re-running with `resume` re-analyses without recomputing. The Sobol study's policy for
//! failed samples is in [`sobol`](crate::sobol#failed-samples).
//!
//! ```
//! use circuitc_batch::{run_batch, BatchPlan, Evaluator, RunConfig, read_column};
//! use std::sync::Arc;
//!
//! struct Square(Vec<String>);
//! impl Evaluator for Square {
//!     fn output_names(&self) -> &[String] { &self.0 }
//!     fn evaluate(&mut self, x: &[f64]) -> Result<Vec<f64>, String> { Ok(vec![x[0] * x[0]]) }
//! }
//!
//! let dir = std::env::temp_dir().join(format!("circuitc-batch-doc-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! let plan = BatchPlan {
//!     study: "squares".into(),
//!     fingerprint: circuitc_batch::fingerprint(&["squares v1"]),
//!     input_names: vec!["x".into()],
//!     rows: 10,
//!     warm_from: None,
//!     inputs: Arc::new(|r, x| x[0] = r as f64),
//! };
//! let mut cfg = RunConfig::new(&dir);
//! cfg.chunk_rows = 4;
//! let s = run_batch(&plan, &|| Box::new(Square(vec!["y".into()])), &cfg).unwrap();
//! assert!(s.complete && s.failed == 0);
//! assert_eq!(read_column(&dir, "y").unwrap()[3], 9.0);
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

#![warn(missing_docs)]

mod designs;
mod engine;
mod error;
pub mod local;
mod merge;
mod plan;
#[cfg(test)]
mod reliability_tests;
mod report;
pub mod search;
pub mod sobol;
mod store;
mod study;

pub use designs::{uniform_row, Sampler};
pub use engine::{evaluate_rows, run_batch, run_batch_with, BatchSummary};
pub use error::BatchError;
pub use local::{local_analyze, local_plan, local_study, LocalEntry, LocalOptions, LocalResult, LocalStudy};
pub use merge::merge;
pub use plan::{fingerprint, parse_shard, BatchPlan, Evaluator, EvaluatorFactory, RowInputs, RunConfig, WarmFrom, DEFAULT_CHUNK_ROWS};
pub use report::Named;
pub use search::{
    search_analyze, search_plan, search_study, CustomObjective, Goal, Objective, RankedRow, Refine, RefinedPoint, SearchOptions,
    SearchResult, SearchStudy, Target,
};
pub use sobol::{
    sobol_adaptive, sobol_analyze, sobol_plan, sobol_study, Adaptive, AdaptiveStage, ConvergenceStep, ParamIndices, SobolOptions,
    SobolResult, SobolStudy, ADAPTIVE_START,
};
pub use store::{
    chunk_path, export_csv, export_npy, for_each_chunk, read_column, read_manifest, read_status, shard_chunks, ChunkTable, DirLock,
    FailedRow, Manifest, Shard, StatusReport, CHUNK_DIR, FORMAT, LOCK, MANIFEST,
};
pub use study::{run_study, BatchStudy, StudyRun};

/// Re-exported so callers need not depend on `circuitc-gsa` for the common types.
pub use circuitc_gsa::{Bounds, NelderMeadOptions, Scale};
