//! The search study (the paper's "exhaustive search"): sample the parameter box, score every
//! row against targets, keep the best k, optionally polish them with Nelder-Mead.

use std::fmt;
use std::path::Path;
use std::sync::Arc;

use circuitc_gsa::{nelder_mead, Bounds, NelderMeadOptions};
use rayon::prelude::*;

use crate::designs::{check_params, sampler_rows, Sampler};
use crate::engine::{evaluate_guarded, new_evaluator};
use crate::error::{invalid, BatchError};
use crate::plan::{fingerprint, BatchPlan, Evaluator, EvaluatorFactory, RunConfig};
use crate::report::{strings, write_csv, write_results, Cell, Named};
use crate::store::{failed_count, for_each_chunk, read_manifest};
use crate::study::{check_whole, run_study, BatchStudy, StudyRun};
use circuitc_results::BatchResult;

pub use circuitc_results::{Goal, RankedRow, RefinedPoint, SearchResult, Target};

/// Row outputs (in the evaluator's output order) -> objective; lower is better.
pub type CustomObjective = Arc<dyn Fn(&[f64]) -> f64 + Send + Sync>;

/// How rows are scored (lower is better).
#[derive(Clone, Default)]
pub enum Objective {
    /// `sum_i w_i ((y_i - t_i) / t_i)^2`, the published objective; a range target
    /// contributes zero inside its range and the relative distance to the violated bound
    /// outside it.
    #[default]
    SumSquaredRelative,
    /// `sum_i w_i (y_i - t_i)^2`, with ranges as above.
    SumSquaredAbsolute,
    /// A user-chosen function of all of a row's outputs (in the evaluator's output order);
    /// the targets are then only documentation.
    Custom(CustomObjective),
}

impl fmt::Debug for Objective {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Objective::SumSquaredRelative => "SumSquaredRelative",
            Objective::SumSquaredAbsolute => "SumSquaredAbsolute",
            Objective::Custom(_) => "Custom",
        })
    }
}

/// Local refinement of the best rows with Nelder-Mead, calling the evaluator directly.
#[derive(Clone, Debug, PartialEq)]
pub struct Refine {
    /// Refine from the best `starts` rows.
    pub starts: usize,
    /// Nelder-Mead's tolerances and evaluation limits.
    pub options: NelderMeadOptions,
}

/// Settings of a search. Only `sampler` and `samples` enter the batch fingerprint: targets,
/// objective, `top_k` and refinement can change and a `--resume` re-ranks without rerunning.
#[derive(Clone, Debug)]
pub struct SearchOptions {
    /// How the points are drawn in the parameter box.
    pub sampler: Sampler,
    /// Points to evaluate (for `Sampler::Saltelli`, the base count N).
    pub samples: u64,
    /// What the metrics should be; each row is scored against these.
    pub targets: Vec<Target>,
    /// How a row's errors against the targets combine into its objective.
    pub objective: Objective,
    /// How many of the best rows the result lists.
    pub top_k: usize,
    /// Polish the best rows with Nelder-Mead (`None`: no polish).
    pub refine: Option<Refine>,
}

/// The search design over `params` as a batch plan, and design warnings.
pub fn search_plan(
    study: &str,
    model_fingerprint: &str,
    params: &[(String, Bounds)],
    sampler: &Sampler,
    samples: u64,
) -> Result<(BatchPlan, Vec<String>), BatchError> {
    check_params(params)?;
    let (rows, inputs, warm_from, warnings) = sampler_rows(sampler, samples, params)?;
    let mut settings = serde_json::json!({
        "params": params.iter().map(|(n, b)| serde_json::json!({"name": n, "bounds": b})).collect::<Vec<_>>(),
        "sampler": sampler,
        "samples": samples,
    });
    if warm_from.is_some() {
        // Warm-started rows move within the solver's tolerance: a cold batch is another one.
        settings["warm_starts"] = "saltelli-anchor".into();
    }
    Ok((
        BatchPlan {
            study: study.into(),
            fingerprint: fingerprint(&["circuitc-batch search 1", model_fingerprint, &settings.to_string()]),
            input_names: params.iter().map(|(n, _)| n.clone()).collect(),
            rows,
            warm_from,
            inputs,
        },
        warnings,
    ))
}

/// Scores rows; built once per analysis from the targets and the output names.
struct Scorer {
    objective: Objective,
    targets: Vec<(usize, Target)>,
}

impl Scorer {
    fn new(opts: &SearchOptions, outputs: &[String]) -> Result<Scorer, BatchError> {
        if opts.top_k == 0 {
            return Err(invalid("top_k must be at least 1"));
        }
        if opts.targets.is_empty() && !matches!(opts.objective, Objective::Custom(_)) {
            return Err(invalid("a search needs at least one target"));
        }
        let mut targets = Vec::new();
        for t in &opts.targets {
            let i = outputs.iter().position(|o| *o == t.metric).ok_or_else(|| {
                invalid(format!("unknown metric `{}` in the targets; the model's outputs are: {}", t.metric, outputs.join(", ")))
            })?;
            if !(t.weight.is_finite() && t.weight >= 0.0) {
                return Err(invalid(format!("target `{}`: the weight must be a finite number >= 0 (got {})", t.metric, t.weight)));
            }
            match t.goal {
                Goal::Value(v) if !v.is_finite() => return Err(invalid(format!("target `{}` is not finite", t.metric))),
                Goal::Range(lo, hi) if !(lo.is_finite() && hi.is_finite() && lo <= hi) => {
                    return Err(invalid(format!("target `{}`: the range [{lo}, {hi}] needs finite ends with lower <= upper", t.metric)))
                }
                _ => {}
            }
            targets.push((i, t.clone()));
        }
        Ok(Scorer { objective: opts.objective.clone(), targets })
    }

    /// `None` when the row cannot be scored (a target metric is not finite).
    fn score(&self, outputs: &[f64]) -> Option<f64> {
        let v = match &self.objective {
            Objective::Custom(f) => f(outputs),
            o => {
                let rel = matches!(o, Objective::SumSquaredRelative);
                let mut s = 0.0;
                for (i, t) in &self.targets {
                    let y = outputs[*i];
                    if !y.is_finite() {
                        return None;
                    }
                    let e = t.error(y, rel);
                    s += t.weight * e * e;
                }
                s
            }
        };
        (!v.is_nan()).then_some(v)
    }
}

/// The search over `params`, as a [`BatchStudy`].
#[derive(Clone, Copy, Debug)]
pub struct SearchStudy<'a> {
    /// Parameter names and their search bounds.
    pub params: &'a [(String, Bounds)],
    /// The study's settings.
    pub opts: &'a SearchOptions,
}

impl BatchStudy for SearchStudy<'_> {
    type Result = SearchResult;
    fn plan(&self, study: &str, model_fingerprint: &str) -> Result<(BatchPlan, Vec<String>), BatchError> {
        search_plan(study, model_fingerprint, self.params, &self.opts.sampler, self.opts.samples)
    }
    fn check(&self, outputs: &[String]) -> Result<(), BatchError> {
        Scorer::new(self.opts, outputs).map(|_| ())
    }
    fn analyze(&self, dir: &Path, make_evaluator: EvaluatorFactory<'_>, cfg: &RunConfig) -> Result<SearchResult, BatchError> {
        search_analyze(dir, self.params, self.opts, Some(make_evaluator), cfg.threads)
    }
}

/// Runs (or resumes) the search into `cfg.out_dir`; once complete, ranks the rows and
/// refines ([`search_analyze`]), writing `search.json`, `search_top.csv` (and
/// `search_refined.csv`).
pub fn search_study(
    study: &str,
    model_fingerprint: &str,
    params: &[(String, Bounds)],
    opts: &SearchOptions,
    make_evaluator: EvaluatorFactory<'_>,
    cfg: &RunConfig,
) -> Result<StudyRun<SearchResult>, BatchError> {
    run_study(&SearchStudy { params, opts }, study, model_fingerprint, make_evaluator, cfg)
}

/// Ranks a complete (or merged) search directory, streaming one chunk at a time, and runs
/// the refinement if asked (which needs `make_evaluator`). Writes the summary files into `dir`.
pub fn search_analyze(
    dir: &Path,
    params: &[(String, Bounds)],
    opts: &SearchOptions,
    make_evaluator: Option<EvaluatorFactory<'_>>,
    threads: Option<usize>,
) -> Result<SearchResult, BatchError> {
    check_params(params)?;
    let m = read_manifest(dir)?;
    let names: Vec<String> = params.iter().map(|(n, _)| n.clone()).collect();
    let rows = design_rows(&opts.sampler, opts.samples, params)?;
    check_whole(&m, &names, rows)?;
    let scorer = Scorer::new(opts, &m.output_names)?;
    let keep = opts.top_k.max(opts.refine.as_ref().map_or(0, |r| r.starts));

    // The best `keep` rows so far, sorted by (objective, row): ties go to the lower row, so
    // the ranking does not depend on anything but the data.
    let mut best: Vec<(f64, u64, Vec<f64>, Vec<f64>)> = Vec::with_capacity(keep + 1);
    let mut scored = 0u64;
    let mut out_buf = vec![0.0; m.output_names.len()];
    for_each_chunk(dir, |t| {
        for i in 0..t.rows {
            if !t.ok[i] {
                continue;
            }
            for (o, col) in out_buf.iter_mut().zip(&t.outputs) {
                *o = col[i];
            }
            let Some(obj) = scorer.score(&out_buf) else {
                continue;
            };
            scored += 1;
            let row = t.first_row + i as u64;
            let key = (obj, row);
            if best.len() == keep && !less(key, (best[keep - 1].0, best[keep - 1].1)) {
                continue;
            }
            let pos = best.partition_point(|b| less((b.0, b.1), key));
            let inputs = t.inputs.iter().map(|c| c[i]).collect();
            best.insert(pos, (obj, row, inputs, out_buf.clone()));
            best.truncate(keep);
        }
        Ok(())
    })?;

    let named = |names: &[String], v: &[f64]| -> Named<f64> { names.iter().cloned().zip(v.iter().copied()).collect() };
    let ranked: Vec<RankedRow> = best
        .iter()
        .enumerate()
        .map(|(i, (obj, row, x, y))| RankedRow {
            rank: i + 1,
            row: *row,
            objective: *obj,
            inputs: named(&names, x),
            outputs: named(&m.output_names, y),
        })
        .collect();

    let mut refined = Vec::new();
    if let Some(refine) = &opts.refine {
        let make = make_evaluator.ok_or_else(|| invalid("refinement needs the model: pass an evaluator factory to search_analyze"))?;
        let bounds: Vec<Bounds> = params.iter().map(|(_, b)| *b).collect();
        let starts: Vec<&RankedRow> = ranked.iter().take(refine.starts).collect();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| BatchError::Run(format!("cannot start worker threads: {e}")))?;
        let results: Vec<Result<RefinedPoint, BatchError>> = pool.install(|| {
            starts
                .par_iter()
                .map(|s| {
                    let mut ev = new_evaluator(make)?;
                    let x0: Vec<f64> = s.inputs.iter().map(|(_, v)| *v).collect();
                    let mut f = |x: &[f64]| match eval_safe(&mut ev, make, x) {
                        Some(y) => scorer.score(&y).unwrap_or(f64::NAN),
                        None => f64::NAN,
                    };
                    let r = nelder_mead(&mut f, &x0, &bounds, refine.options.clone());
                    let y = eval_safe(&mut ev, make, &r.x).unwrap_or_else(|| vec![f64::NAN; m.output_names.len()]);
                    Ok(RefinedPoint {
                        start_rank: s.rank,
                        start_row: s.row,
                        start_objective: s.objective,
                        objective: r.f,
                        inputs: named(&names, &r.x),
                        outputs: named(&m.output_names, &y),
                        evals: r.evals,
                        converged: r.converged,
                    })
                })
                .collect()
        });
        refined = results.into_iter().collect::<Result<_, _>>()?;
    }

    let mut top = ranked;
    top.truncate(opts.top_k);
    let result = SearchResult { rows: m.rows, failed: failed_count(dir)?, scored, targets: opts.targets.clone(), top, refined };
    write_search_files(dir, &result, &names, &m.output_names)?;
    Ok(result)
}

fn less(a: (f64, u64), b: (f64, u64)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

/// The row count of a design without building it (an LHS would be generated in full).
fn design_rows(sampler: &Sampler, samples: u64, params: &[(String, Bounds)]) -> Result<u64, BatchError> {
    let d = params.len() as u64;
    if samples == 0 {
        return Err(invalid("the sample count is zero; give at least one sample"));
    }
    Ok(match sampler {
        Sampler::Saltelli { second_order, .. } => samples * if *second_order { 2 * d + 2 } else { d + 2 },
        _ => samples,
    })
}

/// One evaluation outside the batch engine: an error or a panic is `None` (and a panicked
/// evaluator is replaced).
fn eval_safe(ev: &mut Box<dyn Evaluator>, make: EvaluatorFactory<'_>, x: &[f64]) -> Option<Vec<f64>> {
    let k = ev.output_names().len();
    match evaluate_guarded(ev.as_mut(), x, k) {
        (Ok(y), _) => Some(y),
        (Err(_), false) => None,
        (Err(_), true) => {
            if let Ok(fresh) = new_evaluator(make) {
                *ev = fresh;
            }
            None
        }
    }
}

fn write_search_files(dir: &Path, r: &SearchResult, inputs: &[String], outputs: &[String]) -> Result<(), BatchError> {
    write_results(dir, BatchResult::Search(r.clone()))?;
    let mut head = strings(&["rank", "row", "objective"]);
    head.extend(inputs.iter().cloned());
    head.extend(outputs.iter().cloned());
    let rows: Vec<Vec<Cell>> = r
        .top
        .iter()
        .map(|t| {
            let mut v = vec![Cell::U(t.rank as u64), Cell::U(t.row), Cell::F(t.objective)];
            v.extend(t.inputs.iter().map(|(_, x)| Cell::F(*x)));
            v.extend(t.outputs.iter().map(|(_, y)| Cell::F(*y)));
            v
        })
        .collect();
    write_csv(dir, "search_top.csv", &head, &rows)?;
    if !r.refined.is_empty() {
        let mut head = strings(&["start_rank", "start_row", "start_objective", "objective", "evals", "converged"]);
        head.extend(inputs.iter().cloned());
        head.extend(outputs.iter().cloned());
        let rows: Vec<Vec<Cell>> = r
            .refined
            .iter()
            .map(|p| {
                let mut v = vec![
                    Cell::U(p.start_rank as u64),
                    Cell::U(p.start_row),
                    Cell::F(p.start_objective),
                    Cell::F(p.objective),
                    Cell::U(p.evals as u64),
                    Cell::S(p.converged.to_string()),
                ];
                v.extend(p.inputs.iter().map(|(_, x)| Cell::F(*x)));
                v.extend(p.outputs.iter().map(|(_, y)| Cell::F(*y)));
                v
            })
            .collect();
        write_csv(dir, "search_refined.csv", &head, &rows)?;
    }
    Ok(())
}
