//! The Sobol study: a Saltelli design run as a batch, then S1 / ST (/ S2) per metric with
//! bootstrap intervals and a convergence table.
//!
//! # Failed samples
//!
//! The estimators combine the rows of one base sample (`A`, `AB_i`, `BA_i` with second order, `B`), so a
//! missing row spoils its whole group. Policy: **for each metric, a base-sample group is
//! excluded when any of its rows failed or gave a non-finite value of that metric**; the
//! indices are computed from the remaining groups (and the bootstrap resamples those). The
//! result reports `groups_excluded` per metric. The estimators stay consistent if failures
//! are unrelated to the outputs; if failures cluster in a region of the parameter space the
//! indices describe the model restricted to where it runs, which is worth saying in a paper
//! when `groups_excluded` is not small.

use std::path::Path;

use circuitc_gsa::{sobol_indices, Bounds, SaltelliDesign, SobolIndices, CONVERGENCE_FRACTIONS};
use serde::{Deserialize, Serialize};

use crate::designs::{check_params, power_of_two_warning};
use crate::engine::{new_evaluator, run_batch_with};
use crate::error::{invalid, BatchError};
use crate::plan::{fingerprint, BatchPlan, EvaluatorFactory, RunConfig};
use crate::report::{strings, write_csv, write_results, Cell, Named};
use crate::store::{read_column, read_manifest};
use crate::study::{check_whole, run_study, select_metrics, BatchStudy, StudyRun};
use circuitc_results::BatchResult;

/// Settings of a Sobol study. Only the design fields (`base_samples`, `second_order`,
/// `scramble`, `skip`) enter the batch fingerprint: the analysis settings can be changed and
/// the study re-run with `--resume` without recomputing a single sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SobolOptions {
    /// N: the design has `N (D + 2)` rows, or `N (2D + 2)` with second order. A power of two.
    pub base_samples: u64,
    /// Include the `BA` rows for second-order indices S2 (`N (2D + 2)` rows instead of
    /// `N (D + 2)`).
    pub second_order: bool,
    /// Scramble the Sobol base sequence with this seed (`None`: the plain sequence, as
    /// SALib's `scramble=False`).
    pub scramble: Option<u64>,
    /// Base-sequence points skipped first (SALib's `skip_values`).
    pub skip: u64,
    /// Metrics to analyse; `None` analyses every output.
    pub metrics: Option<Vec<String>>,
    /// Bootstrap resamples behind each confidence half-width.
    pub num_resamples: usize,
    /// Confidence level of the half-widths, in (0, 1).
    pub conf_level: f64,
    /// Seed of the bootstrap resampling.
    pub bootstrap_seed: u64,
    /// Also compute the convergence table (indices at N/8, N/4, N/2, N).
    pub convergence: bool,
}

impl Default for SobolOptions {
    fn default() -> Self {
        SobolOptions {
            base_samples: 1024,
            second_order: false,
            scramble: Some(0),
            skip: 0,
            metrics: None,
            num_resamples: circuitc_gsa::DEFAULT_NUM_RESAMPLES,
            conf_level: circuitc_gsa::DEFAULT_CONF_LEVEL,
            bootstrap_seed: 0,
            convergence: true,
        }
    }
}

pub use circuitc_results::{Adaptive, AdaptiveStage, ConvergenceStep, ParamIndices, SobolResult};

/// The Saltelli design over `params` as a batch plan, and design warnings (a base count
/// that is not a power of two, as SALib warns).
pub fn sobol_plan(
    study: &str,
    model_fingerprint: &str,
    params: &[(String, Bounds)],
    opts: &SobolOptions,
) -> Result<(BatchPlan, Vec<String>), BatchError> {
    check_params(params)?;
    if opts.base_samples == 0 {
        return Err(invalid("the base sample count is zero; a Sobol study needs at least one (a power of two)"));
    }
    let d = params.len();
    let design = SaltelliDesign::try_new(opts.base_samples, d, opts.second_order, opts.skip, opts.scramble).map_err(invalid)?;
    let warnings: Vec<String> = power_of_two_warning(opts.base_samples, "the base sample count").into_iter().collect();
    let bounds: Vec<Bounds> = params.iter().map(|(_, b)| *b).collect();
    let settings = serde_json::json!({
        "params": params.iter().map(|(n, b)| serde_json::json!({"name": n, "bounds": b})).collect::<Vec<_>>(),
        "base_samples": opts.base_samples,
        "second_order": opts.second_order,
        "scramble": opts.scramble,
        "skip": opts.skip,
        // AB_i rows start from their A row's orbit (BA_i from B's): results move within the
        // solver's tolerance, so a batch started cold is a different batch.
        "warm_starts": "saltelli-anchor",
    });
    let rows = design.rows();
    let anchors = design.clone();
    Ok((
        BatchPlan {
            study: study.to_string(),
            fingerprint: fingerprint(&["circuitc-batch sobol 1", model_fingerprint, &settings.to_string()]),
            input_names: params.iter().map(|(n, _)| n.clone()).collect(),
            rows,
            inputs: std::sync::Arc::new(move |r, x| design.row_mapped(r, &bounds, x)),
            warm_from: Some(std::sync::Arc::new(move |r| anchors.warm_anchor(r))),
        },
        warnings,
    ))
}

fn check_analysis_opts(opts: &SobolOptions) -> Result<(), BatchError> {
    if opts.num_resamples < 2 {
        return Err(invalid(format!("bootstrap intervals need at least 2 resamples (got {})", opts.num_resamples)));
    }
    if !(opts.conf_level > 0.0 && opts.conf_level < 1.0) {
        return Err(invalid(format!("the confidence level must be between 0 and 1 (got {})", opts.conf_level)));
    }
    Ok(())
}

/// The Sobol study over `params`, as a [`BatchStudy`].
#[derive(Clone, Copy, Debug)]
pub struct SobolStudy<'a> {
    /// Parameter names and their sampling bounds.
    pub params: &'a [(String, Bounds)],
    /// The study's settings.
    pub opts: &'a SobolOptions,
}

impl BatchStudy for SobolStudy<'_> {
    type Result = SobolResult;
    fn plan(&self, study: &str, model_fingerprint: &str) -> Result<(BatchPlan, Vec<String>), BatchError> {
        sobol_plan(study, model_fingerprint, self.params, self.opts)
    }
    fn check(&self, outputs: &[String]) -> Result<(), BatchError> {
        check_analysis_opts(self.opts)?;
        select_metrics(self.opts.metrics.as_deref(), outputs).map(|_| ())
    }
    fn analyze(&self, dir: &Path, _: EvaluatorFactory<'_>, _: &RunConfig) -> Result<SobolResult, BatchError> {
        sobol_analyze(dir, self.params, self.opts)
    }
}

/// Runs (or resumes) the Sobol study into `cfg.out_dir` and, once the whole batch is there,
/// analyses it ([`sobol_analyze`]), writing `sobol.json`, `sobol_indices.csv`,
/// `sobol_convergence.csv` (and `sobol_s2.csv` with second order) next to the chunks.
pub fn sobol_study(
    study: &str,
    model_fingerprint: &str,
    params: &[(String, Bounds)],
    opts: &SobolOptions,
    make_evaluator: EvaluatorFactory<'_>,
    cfg: &RunConfig,
) -> Result<StudyRun<SobolResult>, BatchError> {
    run_study(&SobolStudy { params, opts }, study, model_fingerprint, make_evaluator, cfg)
}

/// Analyses a complete (or merged) Sobol batch directory: one metric column in memory at a
/// time. Writes the summary files into `dir` and returns the result.
pub fn sobol_analyze(dir: &Path, params: &[(String, Bounds)], opts: &SobolOptions) -> Result<SobolResult, BatchError> {
    check_params(params)?;
    check_analysis_opts(opts)?;
    let m = read_manifest(dir)?;
    let step = rows_per_base(params.len(), opts);
    let names: Vec<String> = params.iter().map(|(n, _)| n.clone()).collect();
    check_whole(&m, &names, opts.base_samples * step)?;
    let failed = crate::store::failed_count(dir)?;
    let result = analyze_base(&m.output_names, params, opts, opts.base_samples, failed, |metric| read_column(dir, metric))?;
    write_sobol_files(dir, &result)?;
    Ok(result)
}

fn rows_per_base(d: usize, opts: &SobolOptions) -> u64 {
    if opts.second_order {
        2 * d as u64 + 2
    } else {
        d as u64 + 2
    }
}

/// The indices (and the convergence table) of the first `n` base samples, reading each
/// metric's column of those rows with `column`.
fn analyze_base(
    outputs: &[String],
    params: &[(String, Bounds)],
    opts: &SobolOptions,
    n: u64,
    failed: u64,
    column: impl Fn(&str) -> Result<Vec<f64>, BatchError>,
) -> Result<SobolResult, BatchError> {
    let step = rows_per_base(params.len(), opts);
    let names: Vec<String> = params.iter().map(|(n, _)| n.clone()).collect();
    let metrics = select_metrics(opts.metrics.as_deref(), outputs)?;
    let mut indices = Vec::new();
    let mut convergence = Vec::new();
    let mut excluded = Vec::new();
    for metric in &metrics {
        let y = column(metric)?;
        let (full, used) = indices_from_groups(&y, n, step as usize, &names, opts)?;
        excluded.push((metric.clone(), n - used));
        indices.push((metric.clone(), full));
        if opts.convergence {
            let mut steps = Vec::new();
            for f in CONVERGENCE_FRACTIONS {
                let k = n / f;
                if k == 0 {
                    continue;
                }
                let prefix = &y[..(k * step) as usize];
                let (ix, used) = indices_from_groups(prefix, k, step as usize, &names, opts)?;
                steps.push(ConvergenceStep { base_samples: k, groups_used: used, indices: ix });
            }
            convergence.push((metric.clone(), steps));
        }
    }
    Ok(SobolResult {
        indices: Named(indices),
        convergence: Named(convergence),
        failed,
        groups_excluded: Named(excluded),
        base_samples: n,
        second_order: opts.second_order,
        rows: n * step,
        num_resamples: opts.num_resamples,
        conf_level: opts.conf_level,
        adaptive: None,
    })
}

/// Where an adaptive study starts: few enough rows to be quick, enough groups for the
/// bootstrap to mean something.
pub const ADAPTIVE_START: u64 = 64;

/// The Sobol study grown until its intervals are narrow: N = 64, 128, ... base samples along
/// the one design of `opts.base_samples` (each stage's rows are the first rows of the next,
/// so nothing is recomputed), analysed after each stage, stopping once every S1 and ST
/// interval half-width of the analysed metrics is at most `target` or N reaches
/// `opts.base_samples`. The directory is the full study's: a later run without
/// `--until-ci` continues it to the full N.
pub fn sobol_adaptive(
    study: &str,
    model_fingerprint: &str,
    params: &[(String, Bounds)],
    opts: &SobolOptions,
    target: f64,
    make_evaluator: EvaluatorFactory<'_>,
    cfg: &RunConfig,
) -> Result<StudyRun<SobolResult>, BatchError> {
    if !(target > 0.0 && target.is_finite()) {
        return Err(invalid(format!("the interval target must be a positive number (got {target})")));
    }
    if cfg.shard.is_some() {
        return Err(invalid("an adaptive study decides its size as it goes, so it cannot be sharded; run it whole"));
    }
    let study_def = SobolStudy { params, opts };
    let (plan, mut warnings) = study_def.plan(study, model_fingerprint)?;
    let mut first = Some(new_evaluator(make_evaluator)?);
    study_def.check(first.as_ref().expect("just made").output_names())?;
    let step = rows_per_base(params.len(), opts);
    let mut n = ADAPTIVE_START.min(opts.base_samples);
    let mut stages = Vec::new();
    loop {
        let mut stage_cfg = cfg.clone();
        stage_cfg.row_limit = Some(n * step);
        let summary = run_batch_with(&plan, make_evaluator, &stage_cfg, first.take())?;
        warnings.extend(summary.warnings.iter().cloned());
        let dir = &cfg.out_dir;
        let have = crate::store::read_column_prefix(dir, "row", n * step).map(|r| r.len() as u64).unwrap_or(0);
        if have < n * step {
            // Stopped early (max_chunks): the rows of this stage are not all there yet.
            return Ok(StudyRun { summary, result: None, warnings });
        }
        let failed = crate::store::failed_in_prefix(dir, n * step)?;
        let mut result =
            analyze_base(&summary.output_names, params, opts, n, failed, |metric| crate::store::read_column_prefix(dir, metric, n * step))?;
        let stage = widest(&result, n, n * step);
        let reached = stage.max_s1_conf <= target && stage.max_st_conf <= target;
        let widest_now = stage.max_s1_conf.max(stage.max_st_conf);
        stages.push(stage);
        if reached || n >= opts.base_samples {
            result.adaptive = Some(Adaptive { target, reached, stages });
            write_sobol_files(dir, &result)?;
            if !reached {
                warnings.push(format!(
                    "the intervals did not narrow to {target} within the study's {} base samples (widest {widest_now:.3}); raise `samples`",
                    opts.base_samples
                ));
            }
            return Ok(StudyRun { summary, result: Some(result), warnings });
        }
        n = (2 * n).min(opts.base_samples);
    }
}

/// The widest S1 and ST half-widths of a stage, over every analysed metric and parameter; an
/// undefined interval (no usable group) counts as infinitely wide.
fn widest(r: &SobolResult, n: u64, rows: u64) -> AdaptiveStage {
    let (mut s1, mut st, mut at) = (0.0f64, 0.0f64, String::new());
    let wide = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
    for (metric, ix) in r.indices.iter() {
        for (p, v) in ix.iter() {
            let (a, b) = (wide(v.s1_conf), wide(v.st_conf));
            if a.max(b) > s1.max(st) {
                at = format!("{metric} / {p}");
            }
            s1 = s1.max(a);
            st = st.max(b);
        }
    }
    AdaptiveStage { base_samples: n, rows, max_s1_conf: s1, max_st_conf: st, widest: at }
}

/// Indices from the groups of `y` (`n` groups of `step` rows) whose values are all finite;
/// also returns how many groups were used.
fn indices_from_groups(
    y: &[f64],
    n: u64,
    step: usize,
    names: &[String],
    opts: &SobolOptions,
) -> Result<(Named<ParamIndices>, u64), BatchError> {
    let d = names.len();
    let good = |g: &[f64]| g.iter().all(|v| v.is_finite());
    let all_good = y.chunks(step).all(good);
    let compact;
    let ys: &[f64] = if all_good {
        y
    } else {
        compact = y.chunks(step).filter(|g| good(g)).flatten().copied().collect::<Vec<f64>>();
        &compact
    };
    let used = (ys.len() / step) as u64;
    debug_assert!(used <= n);
    if used == 0 {
        let nan = f64::NAN;
        let ix = SobolIndices {
            s1: vec![nan; d],
            s1_conf: vec![nan; d],
            st: vec![nan; d],
            st_conf: vec![nan; d],
            s2: opts.second_order.then(|| vec![vec![nan; d]; d]),
            s2_conf: opts.second_order.then(|| vec![vec![nan; d]; d]),
        };
        return Ok((named_indices(&ix, names), 0));
    }
    let ix = sobol_indices(ys, d, opts.second_order, opts.num_resamples, opts.conf_level, opts.bootstrap_seed).map_err(BatchError::Run)?;
    Ok((named_indices(&ix, names), used))
}

fn named_indices(ix: &SobolIndices, names: &[String]) -> Named<ParamIndices> {
    let upper = |m: &Option<Vec<Vec<f64>>>, i: usize| -> Option<Named<f64>> {
        let m = m.as_ref()?;
        let row: Named<f64> = (i + 1..names.len()).map(|j| (names[j].clone(), m[i][j])).collect();
        (!row.is_empty()).then_some(row)
    };
    names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            (
                n.clone(),
                ParamIndices {
                    s1: ix.s1[i],
                    s1_conf: ix.s1_conf[i],
                    st: ix.st[i],
                    st_conf: ix.st_conf[i],
                    s2: upper(&ix.s2, i),
                    s2_conf: upper(&ix.s2_conf, i),
                },
            )
        })
        .collect()
}

fn write_sobol_files(dir: &Path, r: &SobolResult) -> Result<(), BatchError> {
    write_results(dir, BatchResult::Sobol(r.clone()))?;
    let head = strings(&["metric", "parameter", "S1", "S1_conf", "ST", "ST_conf"]);
    let mut rows = Vec::new();
    let mut s2_rows = Vec::new();
    for (metric, ix) in r.indices.iter() {
        for (p, v) in ix.iter() {
            rows.push(vec![
                Cell::S(metric.into()),
                Cell::S(p.into()),
                Cell::F(v.s1),
                Cell::F(v.s1_conf),
                Cell::F(v.st),
                Cell::F(v.st_conf),
            ]);
            if let (Some(s2), Some(c2)) = (&v.s2, &v.s2_conf) {
                for ((q, s), (_, c)) in s2.iter().zip(c2.iter()) {
                    s2_rows.push(vec![Cell::S(metric.into()), Cell::S(p.into()), Cell::S(q.into()), Cell::F(*s), Cell::F(*c)]);
                }
            }
        }
    }
    write_csv(dir, "sobol_indices.csv", &head, &rows)?;
    if r.second_order {
        let head = strings(&["metric", "parameter_i", "parameter_j", "S2", "S2_conf"]);
        write_csv(dir, "sobol_s2.csv", &head, &s2_rows)?;
    }
    if !r.convergence.is_empty() {
        let head = strings(&["metric", "base_samples", "groups_used", "parameter", "S1", "S1_conf", "ST", "ST_conf"]);
        let mut rows = Vec::new();
        for (metric, steps) in r.convergence.iter() {
            for s in steps {
                for (p, v) in s.indices.iter() {
                    rows.push(vec![
                        Cell::S(metric.into()),
                        Cell::U(s.base_samples),
                        Cell::U(s.groups_used),
                        Cell::S(p.into()),
                        Cell::F(v.s1),
                        Cell::F(v.s1_conf),
                        Cell::F(v.st),
                        Cell::F(v.st_conf),
                    ]);
                }
            }
        }
        write_csv(dir, "sobol_convergence.csv", &head, &rows)?;
    }
    Ok(())
}
