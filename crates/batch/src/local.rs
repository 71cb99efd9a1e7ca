//! The local sensitivity study: `sigma = (dy/y) / (dx/x)` for every metric and parameter,
//! one parameter perturbed at a time by a relative step.
//!
//! Rows: 0 is the baseline; forward differences add row `1 + j` with parameter `j` at
//! `x_j (1 + h)`; central differences add rows `1 + 2j` (`x_j (1 + h)`) and `2 + 2j`
//! (`x_j (1 - h)`).

use std::path::Path;

use circuitc_gsa::{local_sensitivity_central, local_sensitivity_forward};
use serde::{Deserialize, Serialize};

use crate::error::{invalid, BatchError};
use crate::plan::{check_names, fingerprint, BatchPlan, EvaluatorFactory, RunConfig};
use crate::report::{strings, write_csv, write_results, Cell, Named};
use crate::store::{failed_count, for_each_chunk, read_manifest};
use crate::study::{check_whole, run_study, select_metrics, BatchStudy, StudyRun};
use circuitc_results::BatchResult;

/// Settings of a local study. `rel_step` and `central` make the design and enter the batch
/// fingerprint; `metrics` and `top_k` only shape the analysis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LocalOptions {
    /// Relative step h (the paper: +1 %).
    pub rel_step: f64,
    /// Central differences (error O(h^2)) instead of one-sided forward ones (O(h)).
    pub central: bool,
    /// Metrics to report; `None` reports every output.
    pub metrics: Option<Vec<String>>,
    /// How many (metric, parameter) pairs the top list keeps, by |sigma|.
    pub top_k: usize,
}

impl Default for LocalOptions {
    fn default() -> Self {
        LocalOptions { rel_step: 0.01, central: false, metrics: None, top_k: 10 }
    }
}

pub use circuitc_results::{LocalEntry, LocalResult};

fn check_local(params: &[(String, f64)], opts: &LocalOptions) -> Result<(), BatchError> {
    if params.is_empty() {
        return Err(invalid("the study has no parameters"));
    }
    let names: Vec<String> = params.iter().map(|(n, _)| n.clone()).collect();
    check_names("parameter", &names)?;
    if !(opts.rel_step > 0.0 && opts.rel_step < 1.0) {
        return Err(invalid(format!("the relative step must be between 0 and 1 (got {}; 0.01 is +1 %)", opts.rel_step)));
    }
    for (n, x) in params {
        if !x.is_finite() || *x == 0.0 {
            return Err(invalid(format!("parameter `{n}` has baseline {x}; a relative step needs a finite, nonzero value")));
        }
    }
    Ok(())
}

/// The local design over `params` (name, baseline value) as a batch plan: the baseline row,
/// then each parameter stepped up (and, with central differences, down) by `rel_step`.
pub fn local_plan(study: &str, model_fingerprint: &str, params: &[(String, f64)], opts: &LocalOptions) -> Result<BatchPlan, BatchError> {
    check_local(params, opts)?;
    let base: Vec<f64> = params.iter().map(|(_, x)| *x).collect();
    let (h, central) = (opts.rel_step, opts.central);
    let d = base.len() as u64;
    let settings = serde_json::json!({
        "params": params,
        "rel_step": h,
        "central": central,
    });
    Ok(BatchPlan {
        study: study.into(),
        fingerprint: fingerprint(&["circuitc-batch local 1", model_fingerprint, &settings.to_string()]),
        input_names: params.iter().map(|(n, _)| n.clone()).collect(),
        rows: if central { 1 + 2 * d } else { 1 + d },
        warm_from: None,
        inputs: std::sync::Arc::new(move |r, x| {
            x.copy_from_slice(&base);
            if r == 0 {
                return;
            }
            let (j, up) = if central { (((r - 1) / 2) as usize, (r - 1) % 2 == 0) } else { ((r - 1) as usize, true) };
            x[j] = base[j] * if up { 1.0 + h } else { 1.0 - h };
        }),
    })
}

/// The local study over `params` (name, baseline value), as a [`BatchStudy`].
#[derive(Clone, Copy, Debug)]
pub struct LocalStudy<'a> {
    /// Parameter names and baseline values, internal units.
    pub params: &'a [(String, f64)],
    /// The study's settings.
    pub opts: &'a LocalOptions,
}

impl BatchStudy for LocalStudy<'_> {
    type Result = LocalResult;
    fn plan(&self, study: &str, model_fingerprint: &str) -> Result<(BatchPlan, Vec<String>), BatchError> {
        Ok((local_plan(study, model_fingerprint, self.params, self.opts)?, Vec::new()))
    }
    fn check(&self, outputs: &[String]) -> Result<(), BatchError> {
        select_metrics(self.opts.metrics.as_deref(), outputs).map(|_| ())
    }
    fn analyze(&self, dir: &Path, _: EvaluatorFactory<'_>, _: &RunConfig) -> Result<LocalResult, BatchError> {
        local_analyze(dir, self.params, self.opts)
    }
}

/// Runs (or resumes) the local study and, when complete, analyses it ([`local_analyze`]),
/// writing `local.json`, `local_sensitivity.csv` and `local_top.csv`.
pub fn local_study(
    study: &str,
    model_fingerprint: &str,
    params: &[(String, f64)],
    opts: &LocalOptions,
    make_evaluator: EvaluatorFactory<'_>,
    cfg: &RunConfig,
) -> Result<StudyRun<LocalResult>, BatchError> {
    run_study(&LocalStudy { params, opts }, study, model_fingerprint, make_evaluator, cfg)
}

/// Analyses a complete local batch directory: writes `local.json`, `local_sensitivity.csv`
/// and `local_top.csv` into `dir` and returns the result.
pub fn local_analyze(dir: &Path, params: &[(String, f64)], opts: &LocalOptions) -> Result<LocalResult, BatchError> {
    check_local(params, opts)?;
    let m = read_manifest(dir)?;
    let d = params.len();
    let names: Vec<String> = params.iter().map(|(n, _)| n.clone()).collect();
    let rows = if opts.central { 1 + 2 * d } else { 1 + d } as u64;
    check_whole(&m, &names, rows)?;
    let metrics = select_metrics(opts.metrics.as_deref(), &m.output_names)?;
    let idx: Vec<usize> = metrics.iter().map(|x| m.output_names.iter().position(|o| o == x).unwrap()).collect();
    // The table is tiny (1 + 2D rows): read it whole. y[row][metric].
    let mut y: Vec<Vec<f64>> = Vec::with_capacity(rows as usize);
    for_each_chunk(dir, |t| {
        for i in 0..t.rows {
            y.push(idx.iter().map(|&k| t.outputs[k][i]).collect());
        }
        Ok(())
    })?;
    // Rows of parameter j's upward (and downward) step.
    let steps = |j: usize| -> (usize, Option<usize>) {
        if opts.central {
            (1 + 2 * j, Some(2 + 2 * j))
        } else {
            (1 + j, None)
        }
    };
    let mut table = Vec::new();
    let mut sigma = Vec::new();
    for (mi, metric) in metrics.iter().enumerate() {
        let y0 = y[0][mi];
        let mut row = Vec::new();
        for (j, p) in names.iter().enumerate() {
            let (ip, im) = steps(j);
            let yp = y[ip][mi];
            let ym = im.map(|i| y[i][mi]);
            let s = match ym {
                Some(ym) => local_sensitivity_central(y0, ym, yp, opts.rel_step),
                None => local_sensitivity_forward(y0, yp, opts.rel_step),
            };
            // NaN in, NaN out; an infinite result is as undefined as a NaN one.
            let s = if s.is_finite() { s } else { f64::NAN };
            row.push((p.clone(), s));
            table.push(LocalEntry { metric: metric.clone(), parameter: p.clone(), sigma: s, y0, y_plus: yp, y_minus: ym });
        }
        sigma.push((metric.clone(), Named(row)));
    }
    let mut top: Vec<LocalEntry> = table.iter().filter(|e| !e.sigma.is_nan()).cloned().collect();
    // Stable sort: equal |sigma| keep the table's order.
    top.sort_by(|a, b| b.sigma.abs().total_cmp(&a.sigma.abs()));
    top.truncate(opts.top_k);
    let result = LocalResult {
        rel_step: opts.rel_step,
        central: opts.central,
        baseline: params.iter().cloned().collect(),
        sigma: Named(sigma),
        table,
        top,
        failed: failed_count(dir)?,
    };
    write_local_files(dir, &result)?;
    Ok(result)
}

fn write_local_files(dir: &Path, r: &LocalResult) -> Result<(), BatchError> {
    write_results(dir, BatchResult::Local(r.clone()))?;
    let head = strings(&["metric", "parameter", "sigma", "y0", "y_plus", "y_minus"]);
    let rows = |v: &[LocalEntry]| -> Vec<Vec<Cell>> {
        v.iter()
            .map(|e| {
                vec![
                    Cell::S(e.metric.clone()),
                    Cell::S(e.parameter.clone()),
                    Cell::F(e.sigma),
                    Cell::F(e.y0),
                    Cell::F(e.y_plus),
                    e.y_minus.map_or(Cell::S(String::new()), Cell::F),
                ]
            })
            .collect()
    };
    write_csv(dir, "local_sensitivity.csv", &head, &rows(&r.table))?;
    write_csv(dir, "local_top.csv", &head, &rows(&r.top))?;
    Ok(())
}
