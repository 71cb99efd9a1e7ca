//! Running a plan: chunks evaluated in parallel, each written to disk as soon as it is done.
//!
//! Chunks are processed one after another; the rows of a chunk are spread over the worker
//! threads by rayon (work stealing keeps both cores busy to the last row), and a finished
//! chunk goes to a writer thread that encodes and writes it while the next chunk is
//! computed. At most three chunks are in memory (being computed, queued, being written),
//! whatever the row count.

use std::cell::{Cell, RefCell};
use std::collections::{BTreeMap, BTreeSet};
use std::io::IsTerminal;
use std::panic::{self, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::mpsc::sync_channel;
use std::sync::{Mutex, Once};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{invalid, BatchError};
use crate::plan::{check_names, check_shard, BatchPlan, Evaluator, EvaluatorFactory, RunConfig, WarmFrom};
use crate::store::{self, chunk_path, read_manifest, shard_chunks, ChunkData, DirLock, Manifest, Shard, CHUNK_DIR, FORMAT};

/// What a call to [`run_batch`] (or [`crate::merge`]) did and what the directory now holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BatchSummary {
    /// The plan's study name.
    pub study: String,
    /// The plan's fingerprint, as the manifest records it.
    pub fingerprint: String,
    /// The batch directory.
    pub out_dir: PathBuf,
    /// Input column names, in order.
    pub input_names: Vec<String>,
    /// Output column names, in order.
    pub output_names: Vec<String>,
    /// Rows of the whole plan.
    pub rows: u64,
    /// The shard this directory holds; `None` for a whole batch.
    pub shard: Option<Shard>,
    /// Chunks this directory is responsible for.
    pub chunks: u64,
    /// Chunks found finished at the start (resume) and not recomputed.
    pub chunks_skipped: u64,
    /// Chunks computed and written by this call.
    pub chunks_run: u64,
    /// Rows computed by this call.
    pub rows_run: u64,
    /// Failed rows among all finished chunks of the directory.
    pub failed: u64,
    /// Every chunk of the directory is finished.
    pub complete: bool,
    /// Wall-clock time of this call, s.
    pub elapsed_s: f64,
    /// Things worth telling the user (a damaged chunk that was redone, ...).
    pub warnings: Vec<String>,
}

/// Runs `plan` into `cfg.out_dir`: every missing chunk of the directory's range (all chunks,
/// or shard `k/n`'s) is computed and written. See the crate docs for the directory layout.
///
/// Errors before any work for bad input (`rows == 0`, a shard out of range, a zero chunk
/// size, clashing column names). A directory that already holds this same batch is continued
/// (only its missing or damaged chunks are computed; a complete one computes nothing), one
/// that holds a batch with another study, fingerprint, row count, chunk size, shard or column
/// set is refused, and so is a directory another run is writing (see [`DirLock`]). A failed
/// row does not stop the batch; a failed write stops it with the manifest and the chunks
/// written before intact, ready to resume.
pub fn run_batch(plan: &BatchPlan, make_evaluator: EvaluatorFactory<'_>, cfg: &RunConfig) -> Result<BatchSummary, BatchError> {
    run_batch_with(plan, make_evaluator, cfg, None)
}

/// As [`run_batch`], reusing `first` (an evaluator the caller already made, for example to
/// learn the output names) as one of the workers' evaluators.
pub fn run_batch_with(
    plan: &BatchPlan,
    make_evaluator: EvaluatorFactory<'_>,
    cfg: &RunConfig,
    first: Option<Box<dyn Evaluator>>,
) -> Result<BatchSummary, BatchError> {
    let t0 = Instant::now();
    check_config(plan, cfg)?;
    let first = match first {
        Some(e) => e,
        None => new_evaluator(make_evaluator)?,
    };
    let mut manifest = new_manifest(plan, cfg, first.output_names(), first.diagnostic_names())?;
    let dir = &cfg.out_dir;
    let mut warnings = Vec::new();
    // Held until this function returns: no other run writes the directory meanwhile.
    let (_lock, lock_warning) = DirLock::acquire(dir)?;
    warnings.extend(lock_warning);
    // A batch begun before diagnostics were recorded is continued without them: its chunks
    // all keep one set of columns.
    if store::manifest_exists(dir) {
        if let Ok(old) = read_manifest(dir) {
            manifest.diagnostic_names = old.diagnostic_names;
        }
    }
    manifest.checksums = prepare_dir(dir, &manifest, cfg.resume)?;
    let Done { mut pending, failed: failed_before } = finished_chunks(dir, &mut manifest, &mut warnings)?;
    let chunks_here = manifest.end_chunk - manifest.first_chunk;
    let chunks_skipped = chunks_here - pending.len() as u64;
    if let Some(limit) = cfg.row_limit {
        pending.retain(|&c| manifest.chunk_rows_range(c).0 < limit);
    }
    if let Some(max) = cfg.max_chunks {
        pending.truncate(max.min(pending.len() as u64) as usize);
    }
    let ran = compute_and_write(plan, &manifest, &pending, cfg, first, make_evaluator, failed_before)?;
    Ok(BatchSummary {
        study: manifest.study.clone(),
        fingerprint: manifest.fingerprint.clone(),
        out_dir: dir.clone(),
        input_names: manifest.input_names.clone(),
        output_names: manifest.output_names.clone(),
        rows: manifest.rows,
        shard: manifest.shard,
        chunks: chunks_here,
        chunks_skipped,
        chunks_run: ran.chunks,
        rows_run: ran.rows,
        failed: failed_before + ran.failed,
        complete: chunks_skipped + ran.chunks == chunks_here,
        elapsed_s: t0.elapsed().as_secs_f64(),
        warnings,
    })
}

/// The plan and the configuration make sense (before anything is created on disk).
fn check_config(plan: &BatchPlan, cfg: &RunConfig) -> Result<(), BatchError> {
    plan.validate()?;
    if cfg.chunk_rows == 0 {
        return Err(invalid("chunk_rows must be at least 1"));
    }
    if let Some(s) = cfg.shard {
        check_shard(s)?;
    }
    if cfg.threads == Some(0) {
        return Err(invalid("threads must be at least 1"));
    }
    Ok(())
}

/// The manifest of this run: the plan, the evaluator's outputs (checked to be distinct from
/// each other and from the inputs), the chunking and this shard's chunks; no checksums yet.
fn new_manifest(plan: &BatchPlan, cfg: &RunConfig, output_names: &[String], diagnostic_names: &[String]) -> Result<Manifest, BatchError> {
    check_names("output", output_names)?;
    for o in output_names {
        if plan.input_names.contains(o) {
            return Err(invalid(format!("`{o}` is both an input and an output name; columns must be unique")));
        }
    }
    check_names("diagnostic", diagnostic_names)?;
    for o in diagnostic_names {
        if plan.input_names.contains(o) || output_names.contains(o) || o == "status" || o == "message" || o == "row" {
            return Err(invalid(format!("`{o}` is both a diagnostic and another column's name; columns must be unique")));
        }
    }
    let chunks = plan.rows.div_ceil(cfg.chunk_rows);
    let (first_chunk, end_chunk) = shard_chunks(chunks, cfg.shard);
    Ok(Manifest {
        format: FORMAT.into(),
        version: env!("CARGO_PKG_VERSION").into(),
        study: plan.study.clone(),
        fingerprint: plan.fingerprint.clone(),
        input_names: plan.input_names.clone(),
        output_names: output_names.to_vec(),
        rows: plan.rows,
        chunk_rows: cfg.chunk_rows,
        chunks,
        shard: cfg.shard.map(|(k, n)| Shard { k, n }),
        first_chunk,
        end_chunk,
        checksums: Default::default(),
        diagnostic_names: diagnostic_names.to_vec(),
    })
}

/// What a directory already holds of this shard's chunks.
struct Done {
    /// The chunks still to compute, in order.
    pending: Vec<u64>,
    /// Failed rows in the finished chunks.
    failed: u64,
}

/// Which chunks are finished? A chunk file exists only if it was completely written (atomic
/// rename); its checksum and footer are still checked, and a damaged one is redone (with a
/// warning). Checksums of chunks from before checksums were recorded are added.
fn finished_chunks(dir: &std::path::Path, manifest: &mut Manifest, warnings: &mut Vec<String>) -> Result<Done, BatchError> {
    let mut pending = Vec::new();
    let mut failed = 0u64;
    let mut recorded = false;
    for c in manifest.first_chunk..manifest.end_chunk {
        let path = chunk_path(dir, c);
        if !path.exists() {
            manifest.checksums.remove(&c);
            pending.push(c);
            continue;
        }
        match store::verify_chunk(dir, manifest, c) {
            Ok(f) => {
                failed += f;
                if !manifest.checksums.contains_key(&c) {
                    // A directory from before checksums: record what the footer check accepted.
                    manifest.checksums.insert(c, store::file_sha256(&path)?);
                    recorded = true;
                }
            }
            Err(e) => {
                warnings.push(format!("redoing chunk {c}: {e}"));
                std::fs::remove_file(&path).map_err(|e| BatchError::io(&path, e))?;
                manifest.checksums.remove(&c);
                pending.push(c);
            }
        }
    }
    if recorded {
        store::write_manifest(dir, manifest)?;
    }
    Ok(Done { pending, failed })
}

/// What [`compute_and_write`] did.
struct Ran {
    chunks: u64,
    rows: u64,
    failed: u64,
}

/// Computes the `pending` chunks on the worker pool, one chunk at a time, while a writer
/// thread writes the previous one (its checksum into the manifest). `failed_before` counts
/// the finished chunks' failures, for the progress bar.
fn compute_and_write(
    plan: &BatchPlan,
    manifest: &Manifest,
    pending: &[u64],
    cfg: &RunConfig,
    first: Box<dyn Evaluator>,
    make_evaluator: EvaluatorFactory<'_>,
    failed_before: u64,
) -> Result<Ran, BatchError> {
    let dir = &cfg.out_dir;
    let threads = cfg.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("circuitc-batch-{i}"))
        .build()
        .map_err(|e| BatchError::Run(format!("cannot start worker threads: {e}")))?;
    let (row_start, row_end) = manifest.row_range();
    let rows_todo: u64 = pending
        .iter()
        .map(|&c| {
            let (a, b) = manifest.chunk_rows_range(c);
            b - a
        })
        .sum();
    let bar = progress_bar(cfg.progress, row_end - row_start, rows_todo);

    install_panic_hook();
    let evaluators = Mutex::new(vec![first]);
    let mut ran = Ran { chunks: 0, rows: 0, failed: 0 };
    let result: Result<(), BatchError> = std::thread::scope(|s| {
        let (tx, rx) = sync_channel::<(u64, ChunkData)>(1);
        // The writer keeps its own copy of the manifest, whose checksums grow chunk by chunk.
        let mut written = manifest.clone();
        let writer = s.spawn(move || -> Result<u64, BatchError> {
            let mut failed = 0;
            for (c, data) in rx {
                store::write_chunk(dir, &mut written, c, &data)?;
                failed += data.failed();
            }
            Ok(failed)
        });
        let mut compute_err = None;
        for &c in pending {
            let data = panic::catch_unwind(AssertUnwindSafe(|| {
                pool.install(|| compute_chunk(plan, manifest, c, &evaluators, make_evaluator, &bar))
            }));
            let data = match data {
                Ok(d) => d,
                Err(p) => {
                    compute_err = Some(BatchError::Run(format!("the batch stopped: making an evaluator panicked: {}", panic_text(&*p))));
                    break;
                }
            };
            if let Some(b) = &bar {
                let f = data.failed();
                if f > 0 {
                    b.set_message(format!("{} failed", failed_before + f));
                }
            }
            ran.rows += data.n as u64;
            if tx.send((c, data)).is_err() {
                break; // the writer stopped on an error; it is reported below
            }
            ran.chunks += 1;
        }
        drop(tx);
        match writer.join() {
            Ok(Ok(f)) => ran.failed += f,
            Ok(Err(e)) => return Err(e),
            Err(p) => return Err(BatchError::Run(format!("the chunk writer panicked: {}", panic_text(&*p)))),
        }
        compute_err.map_or(Ok(()), Err)
    });
    if let Some(b) = &bar {
        b.finish();
    }
    result?;
    Ok(ran)
}

/// Creates the directory and its manifest, or checks an existing manifest against ours: the
/// same batch is continued (its recorded checksums are returned), another one is refused.
/// `resume` only words the refusal: whoever asks again for the same batch gets it continued.
fn prepare_dir(dir: &std::path::Path, m: &Manifest, resume: bool) -> Result<BTreeMap<u64, String>, BatchError> {
    std::fs::create_dir_all(dir.join(CHUNK_DIR)).map_err(|e| BatchError::io(&dir.join(CHUNK_DIR), e))?;
    if store::manifest_exists(dir) {
        let old = read_manifest(dir)?;
        let diffs = manifest_diffs(&old, m, true);
        if !diffs.is_empty() {
            let what = if resume { "cannot resume" } else { "refusing to write into" };
            return Err(BatchError::Mismatch(format!(
                "{what} {}: it already holds a different batch ({}); \
                 use a new output directory, or delete this one to start over",
                dir.display(),
                diffs.join("; ")
            )));
        }
        store::remove_stale_tmp(dir)?;
        Ok(old.checksums.into_iter().filter(|(c, _)| (m.first_chunk..m.end_chunk).contains(c)).collect())
    } else {
        let has_chunks = std::fs::read_dir(dir.join(CHUNK_DIR))
            .map_err(|e| BatchError::io(dir, e))?
            .flatten()
            .any(|e| e.file_name().to_string_lossy().ends_with(".parquet"));
        if has_chunks {
            return Err(BatchError::Mismatch(format!(
                "{} has chunk files but no {}; refusing to mix them with a new batch",
                dir.display(),
                store::MANIFEST
            )));
        }
        store::remove_stale_tmp(dir)?;
        store::write_manifest(dir, m)?;
        Ok(BTreeMap::new())
    }
}

/// Human-readable differences that make `old` and `new` different batches.
pub(crate) fn manifest_diffs(old: &Manifest, new: &Manifest, compare_shard: bool) -> Vec<String> {
    let mut d = Vec::new();
    if old.study != new.study {
        d.push(format!("study `{}`, not `{}`", old.study, new.study));
    }
    if old.fingerprint != new.fingerprint {
        d.push(format!(
            "fingerprint {}, not {} (the model, the study settings, the sample count or the seed changed)",
            short(&old.fingerprint),
            short(&new.fingerprint)
        ));
    }
    if old.rows != new.rows {
        d.push(format!("{} rows, not {}", old.rows, new.rows));
    }
    if old.chunk_rows != new.chunk_rows {
        d.push(format!("chunks of {} rows, not {} (pass the same chunk size)", old.chunk_rows, new.chunk_rows));
    }
    if compare_shard && old.shard != new.shard {
        let s = |s: &Option<Shard>| match s {
            Some(s) => format!("shard {}/{}", s.k, s.n),
            None => "the whole batch".to_string(),
        };
        d.push(format!("{}, not {}", s(&old.shard), s(&new.shard)));
    }
    if old.input_names != new.input_names {
        d.push(format!("inputs [{}], not [{}]", old.input_names.join(", "), new.input_names.join(", ")));
    }
    if old.output_names != new.output_names {
        d.push(format!("outputs [{}], not [{}]", old.output_names.join(", "), new.output_names.join(", ")));
    }
    if old.diagnostic_names != new.diagnostic_names {
        d.push(format!("diagnostics [{}], not [{}]", old.diagnostic_names.join(", "), new.diagnostic_names.join(", ")));
    }
    d
}

fn short(f: &str) -> &str {
    &f[..f.len().min(12)]
}

fn progress_bar(enabled: bool, total: u64, todo: u64) -> Option<ProgressBar> {
    if !enabled || !std::io::stderr().is_terminal() || todo == 0 {
        return None;
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {human_pos}/{human_len} rows, {rate} rows/s, ETA {eta} {msg}")
            .expect("valid template")
            .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0}", s.per_sec());
            })
            .progress_chars("=> "),
    );
    bar.set_position(total - todo);
    bar.reset_eta();
    Some(bar)
}

pub(crate) fn new_evaluator(make: EvaluatorFactory<'_>) -> Result<Box<dyn Evaluator>, BatchError> {
    panic::catch_unwind(AssertUnwindSafe(make)).map_err(|p| BatchError::Run(format!("making an evaluator panicked: {}", panic_text(&*p))))
}

fn compute_chunk(
    plan: &BatchPlan,
    m: &Manifest,
    c: u64,
    evaluators: &Mutex<Vec<Box<dyn Evaluator>>>,
    make: EvaluatorFactory<'_>,
    bar: &Option<ProgressBar>,
) -> ChunkData {
    let (start, end) = m.chunk_rows_range(c);
    let n = (end - start) as usize;
    let k = m.output_names.len();
    let diagnostics = &m.diagnostic_names;
    let tick = || {
        if let Some(b) = bar {
            b.inc(1);
        }
    };
    let (inputs, results) = evaluate_range(plan, start, end, k, diagnostics, evaluators, make, &tick);
    let mut outputs = Vec::with_capacity(n * k);
    let mut errors = Vec::with_capacity(n);
    let mut diags = Vec::with_capacity(n * diagnostics.len());
    for (r, diag) in results {
        diags.extend_from_slice(&diag);
        match r {
            Ok(v) => {
                outputs.extend_from_slice(&v);
                errors.push(None);
            }
            Err(msg) => {
                outputs.extend(std::iter::repeat_n(f64::NAN, k));
                errors.push(Some(msg));
            }
        }
    }
    ChunkData { first_row: start, n, inputs, outputs, errors, diagnostics: diags }
}

/// Rows `start..end` of `plan` (their inputs, then per row the outputs or the failure message,
/// and the diagnostics named by `diagnostics`), with the plan's warm starts, on the current
/// rayon pool, borrowing evaluators from `evaluators`.
#[allow(clippy::too_many_arguments)]
fn evaluate_range(
    plan: &BatchPlan,
    start: u64,
    end: u64,
    k: usize,
    diagnostics: &[String],
    evaluators: &Mutex<Vec<Box<dyn Evaluator>>>,
    make: EvaluatorFactory<'_>,
    tick: &(dyn Fn() + Sync),
) -> (Vec<f64>, Vec<(Result<Vec<f64>, String>, Vec<f64>)>) {
    let n = (end - start) as usize;
    let d = plan.input_names.len();
    let mut inputs = vec![0.0; n * d];
    inputs.par_chunks_mut(d).enumerate().for_each(|(i, x)| (plan.inputs)(start + i as u64, x));
    let lease = || Lease { ev: evaluators.lock().unwrap_or_else(|e| e.into_inner()).pop(), pool: evaluators, make, diagnostics };
    let results = match &plan.warm_from {
        None => inputs
            .par_chunks(d)
            .map_init(lease, |lease, x| {
                let (r, diag) = lease.evaluate(x, None, k);
                tick();
                (r.map(|(out, _)| out), diag)
            })
            .collect(),
        Some(warm_from) => warm_chunk(plan, warm_from, start, &inputs, d, k, &lease, tick),
    };
    (inputs, results)
}

/// Every row of `plan` in memory, in row order, on the current rayon pool: what a batch
/// directory's chunks would hold for it (each row's outputs, or why it failed), computed the
/// same way (warm starts, evaluators reused across rows, a panicking row recorded as a
/// failure), with nothing written. For callers that want the numbers, not a directory (the
/// Python package's `Model.evaluate`).
pub fn evaluate_rows(plan: &BatchPlan, make: EvaluatorFactory<'_>) -> Result<Vec<Result<Vec<f64>, String>>, BatchError> {
    let first = new_evaluator(make)?;
    let k = first.output_names().len();
    let evaluators = Mutex::new(vec![first]);
    let (_, results) = evaluate_range(plan, 0, plan.rows, k, &[], &evaluators, make, &|| {});
    Ok(results.into_iter().map(|(r, _)| r).collect())
}

/// A chunk whose plan warm-starts rows: first the rows that start cold (and the anchors
/// outside the chunk that its rows start from, recomputed and not recorded), then the warm
/// rows from their anchors' end states. A row whose anchor failed starts cold. Either way a
/// row's result depends only on the plan, never on how rows fell into chunks or threads.
#[allow(clippy::too_many_arguments)]
fn warm_chunk<'a, 'f>(
    plan: &BatchPlan,
    warm_from: &WarmFrom,
    start: u64,
    inputs: &[f64],
    d: usize,
    k: usize,
    lease: &(dyn Fn() -> Lease<'a, 'f> + Sync),
    tick: &(dyn Fn() + Sync),
) -> Vec<(Result<Vec<f64>, String>, Vec<f64>)> {
    let n = (inputs.len() / d) as u64;
    // Only a row that starts cold can be started from (one level deep).
    let end = start + n;
    let anchor = |r: u64| warm_from(r).filter(|&a| a != r && warm_from(a).is_none());
    let anchors: Vec<Option<u64>> = (start..end).map(anchor).collect();
    let outside: BTreeSet<u64> = anchors.iter().flatten().copied().filter(|&a| a < start || a >= end).collect();
    let cold: Vec<u64> = outside.iter().copied().chain((start..end).filter(|&r| anchors[(r - start) as usize].is_none())).collect();
    let row_inputs = |r: u64| -> Vec<f64> {
        if (start..end).contains(&r) {
            let i = (r - start) as usize;
            inputs[i * d..(i + 1) * d].to_vec()
        } else {
            let mut x = vec![0.0; d];
            (plan.inputs)(r, &mut x);
            x
        }
    };
    type Evaluated = (Result<(Vec<f64>, Vec<f64>), String>, Vec<f64>);
    let first: BTreeMap<u64, Evaluated> = cold
        .par_iter()
        .map_init(lease, |lease, &r| {
            let res = lease.evaluate(&row_inputs(r), None, k);
            if (start..end).contains(&r) {
                tick();
            }
            (r, res)
        })
        .collect();
    let warm: BTreeMap<u64, (Result<Vec<f64>, String>, Vec<f64>)> = (start..end)
        .filter_map(|r| anchors[(r - start) as usize].map(|a| (r, a)))
        .collect::<Vec<_>>()
        .par_iter()
        .map_init(lease, |lease, &(r, a)| {
            let from = first.get(&a).and_then(|(res, _)| res.as_ref().ok()).map(|(_, state)| state.as_slice()).filter(|s| !s.is_empty());
            let (res, diag) = lease.evaluate(&row_inputs(r), from, k);
            tick();
            (r, (res.map(|(out, _)| out), diag))
        })
        .collect();
    (start..end)
        .map(|r| match warm.get(&r) {
            Some(res) => res.clone(),
            None => {
                let (res, diag) = first[&r].clone();
                (res.map(|(out, _)| out), diag)
            }
        })
        .collect()
}

/// An evaluator borrowed from the pool for one rayon job; returned when the job ends. The
/// pool therefore never holds more evaluators than there are threads.
struct Lease<'a, 'f> {
    ev: Option<Box<dyn Evaluator>>,
    pool: &'a Mutex<Vec<Box<dyn Evaluator>>>,
    make: EvaluatorFactory<'f>,
    /// The directory's diagnostic columns, in order.
    diagnostics: &'a [String],
}

impl Lease<'_, '_> {
    /// One row, from `start` (see [`Evaluator::evaluate_warm`]): outputs and end state, and
    /// the row's diagnostics in the directory's order (NaN for those the evaluator lacks).
    fn evaluate(&mut self, x: &[f64], start: Option<&[f64]>, k: usize) -> (Result<(Vec<f64>, Vec<f64>), String>, Vec<f64>) {
        // A panicking factory propagates: without an evaluator nothing can run.
        let ev = self.ev.get_or_insert_with(|| (self.make)());
        let (r, panicked) = evaluate_guarded_from(ev.as_mut(), x, start, k);
        let mut diag = vec![f64::NAN; self.diagnostics.len()];
        if panicked {
            // Its state may be broken mid-update: replace it with a fresh one.
            if let Some(ev) = self.ev.take() {
                let _ = panic::catch_unwind(AssertUnwindSafe(move || drop(ev)));
            }
        } else if !diag.is_empty() {
            let (names, values) = (ev.diagnostic_names(), ev.last_diagnostics());
            for (d, name) in diag.iter_mut().zip(self.diagnostics) {
                if let Some(v) = names.iter().position(|n| n == name).and_then(|i| values.get(i)) {
                    *d = *v;
                }
            }
        }
        (r, diag)
    }
}

/// Calls `evaluate`, turning a panic into an error message (with the panic's location) and
/// a wrong output count into an error. The flag says whether it panicked.
pub(crate) fn evaluate_guarded(ev: &mut dyn Evaluator, x: &[f64], k: usize) -> (Result<Vec<f64>, String>, bool) {
    let (r, panicked) = evaluate_guarded_from(ev, x, None, k);
    (r.map(|(out, _)| out), panicked)
}

/// [`evaluate_guarded`] through [`Evaluator::evaluate_warm`] from `start` (whose default is
/// `evaluate`, so evaluators without a state to share behave as before).
fn evaluate_guarded_from(
    ev: &mut dyn Evaluator,
    x: &[f64],
    start: Option<&[f64]>,
    k: usize,
) -> (Result<(Vec<f64>, Vec<f64>), String>, bool) {
    install_panic_hook();
    IN_EVALUATE.with(|f| f.set(true));
    let r = panic::catch_unwind(AssertUnwindSafe(|| ev.evaluate_warm(x, start)));
    IN_EVALUATE.with(|f| f.set(false));
    match r {
        Ok(Ok((v, state))) if v.len() == k => (Ok((v, state)), false),
        Ok(Ok((v, _))) => (Err(format!("the evaluator returned {} outputs, expected {k}", v.len())), false),
        Ok(Err(msg)) if msg.is_empty() => (Err("evaluation failed (no message)".into()), false),
        Ok(Err(msg)) => (Err(msg), false),
        Err(payload) => {
            let msg = LAST_PANIC.with(|p| p.borrow_mut().take()).unwrap_or_else(|| panic_text(&*payload));
            (Err(format!("evaluator panicked: {msg}")), true)
        }
    }
}

impl Drop for Lease<'_, '_> {
    fn drop(&mut self) {
        if let Some(ev) = self.ev.take() {
            self.pool.lock().unwrap_or_else(|e| e.into_inner()).push(ev);
        }
    }
}

thread_local! {
    static IN_EVALUATE: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// A panic inside `evaluate` is an expected, recorded outcome (a failed sample), so it should
/// not print a backtrace banner per sample. This hook records its message and location for
/// the status column instead, and hands every other panic to the previous hook unchanged.
fn install_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let prev = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if IN_EVALUATE.with(|f| f.get()) {
                let msg = panic_text(info.payload());
                let text = match info.location() {
                    Some(l) => format!("{msg} (at {}:{})", l.file(), l.line()),
                    None => msg,
                };
                LAST_PANIC.with(|p| *p.borrow_mut() = Some(text));
            } else {
                prev(info);
            }
        }));
    });
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(a panic without a message)".into()
    }
}
