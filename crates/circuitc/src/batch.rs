//! The batch studies of a study file (`search:`, `local:`, `sobol:`): their settings read
//! from the spanned YAML with located errors, a circuit [`Evaluator`] for the batch engine,
//! and `circuitc run STUDY.yaml --study NAME` / `circuitc merge`.
//!
//! ```yaml
//! studies:
//!   sobol:
//!     sobol:
//!       samples: 524288          # base N: N (D + 2) runs
//!       parameters: {pulmonary.C: [0.667, 13.333], RV.Emax: [0.2, 2], RV.Emin: {lower: 0.01, upper: 0.16, scale: log}}
//!       metrics: [LVSP, LVEF]    # outputs kept and analysed (default: every metric)
//!   search:
//!     search: {samples: 65536, sampler: saltelli, parameters: {...}, targets: {LVSV: 73, LVEF: [50, 60]}, top: 10}
//!   local:
//!     local: {parameters: [pulmonary.C, RV.Emax], step: 1 %, metrics: [...], top: 10}
//! ```
//!
//! Settings (besides `parameters`, and `samples` for search and Sobol):
//!
//! - every kind: `metrics` (the outputs kept, default every metric of the model; a search
//!   adds its target metrics), `solver: {rtol, atol, steady_tol, max_cycles, output_step,
//!   cycles}` (overrides the circuit's `simulation:` for this study), `start: initial |
//!   baseline` (each sample starts from the circuit's initial state, the default, or from the
//!   baseline's periodic steady state);
//! - `sobol`: `second_order`, `scramble: SEED | false`, `skip`, `resamples`, `confidence`,
//!   `bootstrap_seed`, `convergence`;
//! - `search`: `sampler: sobol | saltelli | lhs | uniform` (`samples` is the point count, or
//!   the base count N of a Saltelli design: N (D + 2) rows), `scramble`, `skip`, `seed`,
//!   `second_order`, `targets: {metric: value | [lower, upper] | {value | range, weight}}`,
//!   `objective: relative | absolute`, `top`, `refine: {starts, max_evals, max_iters, xatol,
//!   fatol, initial_step, adaptive}` (Nelder-Mead from the best rows);
//! - `local`: `parameters` is a list of paths; `step` (default 1 %), `central`, `top`.
//!
//! `--samples N` replaces `samples`. A parameter is a global (`T`), an element parameter
//! (`RV.Emax`) or, for search and Sobol, an argument of one of the study's transforms
//! (`pulmonary.alpha`).
//!
//! Outputs go to `OUT/<study>/` (the batch crate's layout: `manifest.json`, `chunks/*.parquet`,
//! summary CSV and JSON). The summary JSON (`sobol.json`, `local.json`, `search.json`) is in
//! the results schema (crates/results) and names its kind; `circuitc plot OUT` draws the
//! heatmaps of every Sobol and local study it finds there, whatever the study is called.

use crate::Failure;
use circuitc_analysis::study::{Study, StudyFile, StudyKind};
use circuitc_analysis::{RunOptions, Simulator};
use circuitc_batch::{
    fingerprint, local_study, search_study, sobol_study, BatchError, BatchSummary, Bounds, Evaluator, Goal, LocalOptions, LocalResult,
    NelderMeadOptions, Objective, Refine, RunConfig, Sampler, Scale, SearchOptions, SearchResult, SobolOptions, SobolResult, StudyRun,
    Target,
};
use circuitc_compile::System;
use circuitc_model::netlist::Setting;
use circuitc_model::transform::RESECT_ARGS;
use circuitc_model::{Netlist, Value};
use circuitc_syntax::circuit::{check_unique_keys, expect_list, expect_map, expect_scalar};
use circuitc_syntax::{Diagnostic, Span, Spanned, Tree};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Command-line settings of a batch run.
#[derive(Clone, Debug, Default)]
pub struct BatchArgs {
    /// Base sample count override (`--samples N`).
    pub samples: Option<u64>,
    pub shard: Option<(u64, u64)>,
    pub resume: bool,
    /// Start over: delete a batch already in the output directory.
    pub overwrite: bool,
    /// Results root; the batch goes to `<out>/<study>`.
    pub out: Option<PathBuf>,
    pub threads: Option<usize>,
    pub chunk_rows: Option<u64>,
    pub json: bool,
    pub cycles: Option<u32>,
    /// Everything else on the command line that changes the model (`--set`, `--no-merge`).
    pub model_args: Vec<String>,
}

// ---------------------------------------------------------------------------------------
// Settings
// ---------------------------------------------------------------------------------------

/// Where a sampled value goes: a netlist parameter, or an argument of one of the study's
/// transforms (`pulmonary.alpha` of a `resect`).
#[derive(Clone, Debug)]
enum Slot {
    Setting(String),
    TransformArg { transform: usize, arg: String },
}

#[derive(Clone, Debug)]
struct Param {
    path: Spanned<String>,
    slot: Slot,
}

#[derive(Clone, Debug)]
struct Ranged {
    param: Param,
    bounds: Bounds,
}

/// A metric name as written, for located errors once the metric names are known.
type MetricRef = Spanned<String>;

/// Solver settings of a batch study that override the circuit's `simulation:` section.
#[derive(Clone, Debug, Default)]
struct SolverOverride {
    rtol: Option<f64>,
    atol: Option<f64>,
    steady_tol: Option<f64>,
    max_cycles: Option<u32>,
    output_step: Option<f64>,
    /// Where `output_step` was written, for the error when its grid is too fine.
    output_step_span: Option<Span>,
    cycles: Option<u32>,
    anderson: Option<u32>,
}

impl SolverOverride {
    fn apply(&self, s: &mut circuitc_model::SimulationSettings) {
        if let Some(v) = self.rtol {
            s.rtol = v;
        }
        if let Some(v) = self.atol {
            s.atol = v;
        }
        if let Some(v) = self.steady_tol {
            s.steady_tol = v;
        }
        if let Some(v) = self.max_cycles {
            s.max_cycles = v;
        }
        if let Some(v) = self.output_step {
            s.output_step = v;
        }
        if let Some(v) = self.cycles {
            s.cycles = Some(v);
        }
        if let Some(v) = self.anderson {
            s.anderson = v;
        }
    }
}

/// Settings every batch study has.
#[derive(Clone, Debug, Default)]
struct Common {
    solver: SolverOverride,
    /// Start each sample from the baseline's periodic steady state (`start: baseline`)
    /// instead of the circuit's initial state (`start: initial`, the default).
    warm_start: bool,
}

const SOLVER_KEYS: &[&str] = &["rtol", "atol", "steady_tol", "max_cycles", "output_step", "cycles", "anderson"];

fn common(f: &Entries) -> Result<Common, Diagnostic> {
    let mut c = Common::default();
    if let Some(t) = get(f, "solver") {
        let sf = fields(
            t,
            "`solver`",
            "`{rtol: .., atol: .., steady_tol: .., max_cycles: .., output_step: .., cycles: .., anderson: ..}`",
            SOLVER_KEYS,
        )?;
        let positive = |key: &str| -> Result<Option<f64>, Diagnostic> {
            match get(sf, key) {
                None => Ok(None),
                Some(v) => {
                    let x = number(v, &format!("`{key}`"))?;
                    if x <= 0.0 {
                        return Err(Diagnostic::at(&v.span, format!("`{key}` must be positive, not {x}")).label("expected a number > 0"));
                    }
                    Ok(Some(x))
                }
            }
        };
        c.solver.rtol = positive("rtol")?;
        c.solver.atol = positive("atol")?;
        c.solver.steady_tol = positive("steady_tol")?;
        c.solver.output_step = positive("output_step")?;
        c.solver.output_step_span = get(sf, "output_step").map(|v| v.span.clone());
        c.solver.max_cycles =
            get(sf, "max_cycles").map(|v| count(v, "`max_cycles`", 1)).transpose()?.map(|n| n.min(u32::MAX as u64) as u32);
        c.solver.cycles = get(sf, "cycles").map(|v| count(v, "`cycles`", 1)).transpose()?.map(|n| n.min(u32::MAX as u64) as u32);
        c.solver.anderson = get(sf, "anderson").map(|v| count(v, "`anderson`", 0)).transpose()?.map(|n| n.min(20) as u32);
    }
    if let Some(t) = get(f, "start") {
        c.warm_start = match expect_scalar(t, "`start`")?.value.as_str() {
            "initial" => false,
            "baseline" => true,
            other => {
                return Err(Diagnostic::at(&t.span, format!("unknown start `{other}`"))
                    .label("expected `initial` (the circuit's initial state) or `baseline` (the baseline's periodic steady state)"))
            }
        };
    }
    Ok(c)
}

enum Settings {
    Sobol {
        samples: Spanned<u64>,
        params: Vec<Ranged>,
        metrics: Option<Vec<MetricRef>>,
        opts: SobolOptions,
    },
    Search {
        samples: Spanned<u64>,
        params: Vec<Ranged>,
        metrics: Option<Vec<MetricRef>>,
        targets: Vec<(MetricRef, Target)>,
        opts: SearchOptions,
    },
    Local {
        params: Vec<Param>,
        metrics: Option<Vec<MetricRef>>,
        opts: LocalOptions,
    },
}

impl Settings {
    /// How many simulations the study runs (a Saltelli design: N (D + 2), N (2D + 2) with
    /// second order; a local study: 1 + D, 1 + 2D central).
    fn rows(&self) -> u64 {
        let saltelli = |n: u64, d: usize, second_order: bool| n * if second_order { 2 * d as u64 + 2 } else { d as u64 + 2 };
        match self {
            Settings::Sobol { params, opts, .. } => saltelli(opts.base_samples, params.len(), opts.second_order),
            Settings::Search { params, opts, .. } => match opts.sampler {
                Sampler::Saltelli { second_order, .. } => saltelli(opts.samples, params.len(), second_order),
                _ => opts.samples,
            },
            Settings::Local { params, opts, .. } => {
                let d = params.len() as u64;
                if opts.central {
                    1 + 2 * d
                } else {
                    1 + d
                }
            }
        }
    }
}

const SOBOL_KEYS: &[&str] = &[
    "samples",
    "parameters",
    "metrics",
    "second_order",
    "scramble",
    "skip",
    "resamples",
    "confidence",
    "bootstrap_seed",
    "convergence",
    "solver",
    "start",
];
const SEARCH_KEYS: &[&str] = &[
    "samples",
    "sampler",
    "second_order",
    "scramble",
    "skip",
    "seed",
    "parameters",
    "metrics",
    "targets",
    "objective",
    "top",
    "refine",
    "solver",
    "start",
];
const LOCAL_KEYS: &[&str] = &["parameters", "step", "central", "metrics", "top", "solver", "start"];
const REFINE_KEYS: &[&str] = &["starts", "max_evals", "max_iters", "xatol", "fatol", "initial_step", "adaptive"];

/// A mapping's entries as the YAML tree holds them.
type Entries = [(Spanned<String>, Spanned<Tree>)];

fn fields<'a>(tree: &'a Spanned<Tree>, what: &str, expected: &str, allowed: &[&str]) -> Result<&'a Entries, Diagnostic> {
    let entries = expect_map(tree, what, expected)?;
    check_unique_keys(entries, &format!("{what} setting"))?;
    for (k, _) in entries {
        if !allowed.contains(&k.value.as_str()) {
            return Err(Diagnostic::at(&k.span, format!("unknown {what} setting `{}`", k.value))
                .label(format!("expected one of: {}", allowed.join(", ")))
                .suggest(&k.value, allowed.iter().copied()));
        }
    }
    Ok(entries)
}

fn get<'a>(entries: &'a Entries, key: &str) -> Option<&'a Spanned<Tree>> {
    entries.iter().find(|(k, _)| k.value == key).map(|(_, v)| v)
}

/// A number: plain, or an expression with units (`1 %`, `0.8 mmHg/ml`), in internal units.
fn number(tree: &Spanned<Tree>, what: &str) -> Result<f64, Diagnostic> {
    let text = expect_scalar(tree, what)?;
    let q = circuitc_expr::parse(&text.value)
        .and_then(|e| e.eval(&mut |_| None))
        .map_err(|e| circuitc_model::netlist::expr_diagnostic(&text.span, &e))?;
    if !q.value.is_finite() {
        return Err(Diagnostic::at(&text.span, format!("{what} is not a finite number")).label("expected a number"));
    }
    Ok(q.value)
}

/// A whole number >= `min`.
fn count(tree: &Spanned<Tree>, what: &str, min: u64) -> Result<u64, Diagnostic> {
    let text = expect_scalar(tree, what)?;
    let v = number(tree, what)?;
    if v.fract() != 0.0 || v < 0.0 || v > 2f64.powi(53) {
        return Err(Diagnostic::at(&text.span, format!("{what} must be a whole number, not `{}`", text.value))
            .label("expected a count such as 1024"));
    }
    let n = v as u64;
    if n < min {
        let msg = if n == 0 { format!("{what} is zero") } else { format!("{what} must be at least {min}") };
        return Err(Diagnostic::at(&text.span, msg).label(format!("expected at least {min}")));
    }
    Ok(n)
}

/// A number strictly between 0 and 1 (`0.95`, `1 %`); `noun` names it in the error.
fn fraction(tree: &Spanned<Tree>, what: &str, noun: &str, expected: &str) -> Result<f64, Diagnostic> {
    let x = number(tree, what)?;
    if !(x > 0.0 && x < 1.0) {
        return Err(Diagnostic::at(&tree.span, format!("{noun} must be between 0 and 1, not {x}")).label(expected));
    }
    Ok(x)
}

fn boolean(tree: &Spanned<Tree>, what: &str) -> Result<bool, Diagnostic> {
    let text = expect_scalar(tree, what)?;
    match text.value.as_str() {
        "true" | "yes" | "on" => Ok(true),
        "false" | "no" | "off" => Ok(false),
        other => Err(Diagnostic::at(&text.span, format!("{what} is `{other}`, not true or false")).label("expected true or false")),
    }
}

/// `scramble: SEED` or `scramble: false` (the plain sequence, SALib's `scramble=False`).
fn scramble(tree: &Spanned<Tree>) -> Result<Option<u64>, Diagnostic> {
    let text = expect_scalar(tree, "`scramble`")?;
    match text.value.as_str() {
        "false" | "no" | "off" | "none" => Ok(None),
        "true" | "yes" | "on" => Ok(Some(0)),
        _ => count(tree, "`scramble`", 0).map(Some),
    }
}

fn metric_list(tree: &Spanned<Tree>) -> Result<Vec<MetricRef>, Diagnostic> {
    let list = expect_list(tree, "`metrics`")?;
    if list.is_empty() {
        return Err(Diagnostic::at(&tree.span, "the list of metrics is empty").label("expected metric names, e.g. `[LVEF, RVEF]`"));
    }
    let mut out: Vec<MetricRef> = Vec::new();
    for m in list {
        let name = expect_scalar(m, "a metric")?;
        if let Some(first) = out.iter().find(|o| o.value == name.value) {
            return Err(Diagnostic::at(&name.span, format!("metric `{}` appears twice", name.value))
                .label("listed again here")
                .related(&first.span, "first listed here"));
        }
        out.push(name);
    }
    Ok(out)
}

/// Checks a parameter path against the netlist and the study's transforms.
fn param(netlist: &Netlist, study: &Study, path: &Spanned<String>, allow_transform_args: bool) -> Result<Param, Diagnostic> {
    if let Some((element, arg)) = path.value.split_once('.') {
        if RESECT_ARGS.contains(&arg) {
            if let Some(i) = study.transforms.iter().position(|t| t.element() == element) {
                if !allow_transform_args {
                    return Err(Diagnostic::at(&path.span, format!("`{}` is a transform argument", path.value))
                        .label("a local sensitivity needs a parameter with a baseline value (`RV.Emax`)"));
                }
                return Ok(Param { path: path.clone(), slot: Slot::TransformArg { transform: i, arg: arg.to_string() } });
            }
        }
    }
    if netlist.setting(&path.value).is_none() {
        let mut candidates = netlist.parameter_paths();
        if allow_transform_args {
            for t in &study.transforms {
                candidates.extend(RESECT_ARGS.iter().map(|a| format!("{}.{a}", t.element())));
            }
        }
        return Err(Diagnostic::at(&path.span, format!("unknown parameter `{}`", path.value))
            .label("expected a global parameter (`T`), an element parameter (`RV.Emax`) or a transform argument (`pulmonary.alpha`)")
            .suggest(&path.value, candidates.iter().map(String::as_str)));
    }
    Ok(Param { path: path.clone(), slot: Slot::Setting(path.value.clone()) })
}

/// `parameters: {path: [lower, upper], path: {lower: .., upper: .., scale: log}, path: [lower, upper, log]}`.
fn ranged_params(netlist: &Netlist, study: &Study, tree: &Spanned<Tree>) -> Result<Vec<Ranged>, Diagnostic> {
    let entries = expect_map(tree, "`parameters`", "parameter paths mapped to `[lower, upper]`")?;
    check_unique_keys(entries, "parameter")?;
    if entries.is_empty() {
        return Err(Diagnostic::at(&tree.span, "the study has no parameters").label("expected `path: [lower, upper]`, ..."));
    }
    let mut out = Vec::new();
    for (path, range) in entries {
        let p = param(netlist, study, path, true)?;
        let (lo, hi, scale) = match &range.value {
            Tree::List(items) if items.len() == 2 || items.len() == 3 => (&items[0], &items[1], items.get(2)),
            Tree::Map(_) => {
                let f = fields(range, "range", "`{lower: .., upper: .., scale: linear | log}`", &["lower", "upper", "scale"])?;
                let (Some(lo), Some(hi)) = (get(f, "lower"), get(f, "upper")) else {
                    return Err(Diagnostic::at(&range.span, format!("the range of `{}` needs `lower` and `upper`", path.value))
                        .label("expected `{lower: .., upper: ..}`"));
                };
                (lo, hi, get(f, "scale"))
            }
            _ => {
                return Err(Diagnostic::at(&range.span, format!("the range of `{}` is not `[lower, upper]`", path.value))
                    .label("expected `[lower, upper]`, `[lower, upper, log]` or `{lower: .., upper: .., scale: log}`"))
            }
        };
        let scale = match scale {
            None => Scale::Linear,
            Some(s) => match expect_scalar(s, "the scale")?.value.as_str() {
                "linear" | "lin" => Scale::Linear,
                "log" => Scale::Log,
                other => {
                    return Err(Diagnostic::at(&s.span, format!("unknown scale `{other}`")).label("expected `linear` or `log`"));
                }
            },
        };
        let (a, b) = (number(lo, "the lower bound")?, number(hi, "the upper bound")?);
        if a >= b {
            return Err(Diagnostic::at(&range.span, format!("the range of `{}` is empty: lower {a} >= upper {b}", path.value))
                .label("expected lower < upper"));
        }
        if scale == Scale::Log && a <= 0.0 {
            return Err(Diagnostic::at(
                &lo.span,
                format!("a log-scale range needs positive bounds; the lower bound of `{}` is {a}", path.value),
            )
            .label("expected a lower bound > 0 on a log scale"));
        }
        out.push(Ranged { param: p, bounds: Bounds { lower: a, upper: b, scale } });
    }
    Ok(out)
}

fn target(name: &Spanned<String>, v: &Spanned<Tree>) -> Result<Target, Diagnostic> {
    let goal = |t: &Spanned<Tree>| -> Result<Goal, Diagnostic> {
        match &t.value {
            Tree::List(items) if items.len() == 2 => {
                let (lo, hi) = (number(&items[0], "the target's lower end")?, number(&items[1], "the target's upper end")?);
                if lo > hi {
                    return Err(Diagnostic::at(&t.span, format!("the target range of `{}` is empty: {lo} > {hi}", name.value))
                        .label("expected `[lower, upper]` with lower <= upper"));
                }
                Ok(Goal::Range(lo, hi))
            }
            Tree::Scalar(_) => Ok(Goal::Value(number(t, "the target")?)),
            _ => Err(Diagnostic::at(&t.span, format!("the target of `{}` is not a value or a range", name.value))
                .label("expected a number or `[lower, upper]`")),
        }
    };
    match &v.value {
        Tree::Map(_) => {
            let f = fields(v, "target", "`{value: .., weight: ..}` or `{range: [a, b], weight: ..}`", &["value", "range", "weight"])?;
            let g = match (get(f, "value"), get(f, "range")) {
                (Some(x), None) | (None, Some(x)) => goal(x)?,
                _ => {
                    return Err(Diagnostic::at(&v.span, format!("the target of `{}` needs `value` or `range` (one of them)", name.value))
                        .label("expected `{value: 73}` or `{range: [50, 60]}`"))
                }
            };
            let weight = match get(f, "weight") {
                Some(w) => {
                    let x = number(w, "the weight")?;
                    if x < 0.0 {
                        return Err(Diagnostic::at(&w.span, "a weight must be >= 0").label("expected a weight >= 0"));
                    }
                    x
                }
                None => 1.0,
            };
            Ok(Target { metric: name.value.clone(), goal: g, weight })
        }
        _ => Ok(Target { metric: name.value.clone(), goal: goal(v)?, weight: 1.0 }),
    }
}

fn parse_settings(netlist: &Netlist, study: &Study, kind: &str, tree: &Spanned<Tree>) -> Result<(Settings, Common), Diagnostic> {
    let what = format!("`{kind}`");
    let allowed = match kind {
        "sobol" => SOBOL_KEYS,
        "search" => SEARCH_KEYS,
        _ => LOCAL_KEYS,
    };
    let c = common(fields(tree, &what, "a mapping of settings", allowed)?)?;
    parse_kind(netlist, study, kind, tree).map(|s| (s, c))
}

fn parse_kind(netlist: &Netlist, study: &Study, kind: &str, tree: &Spanned<Tree>) -> Result<Settings, Diagnostic> {
    let what = format!("`{kind}`");
    match kind {
        "sobol" => {
            let f = fields(tree, &what, "`{samples: N, parameters: {path: [lower, upper]}, metrics: [...]}`", SOBOL_KEYS)?;
            let samples = required(f, tree, "samples", kind)?;
            let samples = Spanned::new(count(samples, "the base sample count `samples`", 1)?, samples.span.clone());
            let params = ranged_params(netlist, study, required(f, tree, "parameters", kind)?)?;
            let mut opts = SobolOptions { base_samples: samples.value, ..SobolOptions::default() };
            if let Some(v) = get(f, "second_order") {
                opts.second_order = boolean(v, "`second_order`")?;
            }
            if let Some(v) = get(f, "scramble") {
                opts.scramble = scramble(v)?;
            }
            if let Some(v) = get(f, "skip") {
                opts.skip = count(v, "`skip`", 0)?;
            }
            if let Some(v) = get(f, "resamples") {
                opts.num_resamples = count(v, "`resamples`", 2)? as usize;
            }
            if let Some(v) = get(f, "confidence") {
                opts.conf_level = fraction(v, "`confidence`", "the confidence level", "expected e.g. 0.95 or 95 %")?;
            }
            if let Some(v) = get(f, "bootstrap_seed") {
                opts.bootstrap_seed = count(v, "`bootstrap_seed`", 0)?;
            }
            if let Some(v) = get(f, "convergence") {
                opts.convergence = boolean(v, "`convergence`")?;
            }
            let metrics = get(f, "metrics").map(metric_list).transpose()?;
            Ok(Settings::Sobol { samples, params, metrics, opts })
        }
        "search" => {
            let f = fields(tree, &what, "`{samples: N, parameters: {path: [lower, upper]}, targets: {metric: value}}`", SEARCH_KEYS)?;
            let samples_tree = required(f, tree, "samples", kind)?;
            let samples = Spanned::new(count(samples_tree, "the sample count `samples`", 1)?, samples_tree.span.clone());
            let params = ranged_params(netlist, study, required(f, tree, "parameters", kind)?)?;
            let second_order = get(f, "second_order").map(|v| boolean(v, "`second_order`")).transpose()?.unwrap_or(false);
            let scr = get(f, "scramble").map(scramble).transpose()?.unwrap_or(Some(0));
            let skip = get(f, "skip").map(|v| count(v, "`skip`", 0)).transpose()?.unwrap_or(0);
            let seed = get(f, "seed").map(|v| count(v, "`seed`", 0)).transpose()?.unwrap_or(0);
            let sampler = match get(f, "sampler") {
                None => Sampler::Sobol { scramble: scr, skip },
                Some(s) => match expect_scalar(s, "`sampler`")?.value.as_str() {
                    "sobol" => Sampler::Sobol { scramble: scr, skip },
                    "saltelli" => Sampler::Saltelli { second_order, scramble: scr, skip },
                    "lhs" | "latin_hypercube" => Sampler::Lhs { seed },
                    "uniform" | "random" => Sampler::Uniform { seed },
                    other => {
                        return Err(Diagnostic::at(&s.span, format!("unknown sampler `{other}`"))
                            .label("expected sobol (N points), saltelli (the N (D + 2) rows of a Sobol study's design), lhs or uniform")
                            .suggest(other, ["sobol", "saltelli", "lhs", "uniform"]))
                    }
                },
            };
            let targets_tree = required(f, tree, "targets", kind)?;
            let entries = expect_map(targets_tree, "`targets`", "metric names mapped to a value or `[lower, upper]`")?;
            check_unique_keys(entries, "target")?;
            if entries.is_empty() {
                return Err(Diagnostic::at(&targets_tree.span, "a search needs at least one target").label("expected `{LVEF: 60, ...}`"));
            }
            let targets = entries.iter().map(|(k, v)| Ok((k.clone(), target(k, v)?))).collect::<Result<Vec<_>, Diagnostic>>()?;
            let objective = match get(f, "objective") {
                None => Objective::SumSquaredRelative,
                Some(o) => match expect_scalar(o, "`objective`")?.value.as_str() {
                    "relative" | "sum_squared_relative" => Objective::SumSquaredRelative,
                    "absolute" | "sum_squared_absolute" => Objective::SumSquaredAbsolute,
                    other => {
                        return Err(Diagnostic::at(&o.span, format!("unknown objective `{other}`"))
                            .label("expected `relative` (sum of squared relative errors, the published one) or `absolute`"))
                    }
                },
            };
            let top_k = get(f, "top").map(|v| count(v, "`top`", 1)).transpose()?.unwrap_or(10) as usize;
            let refine = match get(f, "refine") {
                None => None,
                Some(r) => {
                    let rf = fields(r, "`refine`", "`{starts: k, max_evals: ..}`", REFINE_KEYS)?;
                    let mut o = NelderMeadOptions::default();
                    let starts = get(rf, "starts").map(|v| count(v, "`starts`", 1)).transpose()?.unwrap_or(1) as usize;
                    if let Some(v) = get(rf, "max_evals") {
                        o.max_evals = count(v, "`max_evals`", 1)? as usize;
                    }
                    if let Some(v) = get(rf, "max_iters") {
                        o.max_iters = count(v, "`max_iters`", 1)? as usize;
                    }
                    if let Some(v) = get(rf, "xatol") {
                        o.xatol = number(v, "`xatol`")?;
                    }
                    if let Some(v) = get(rf, "fatol") {
                        o.fatol = number(v, "`fatol`")?;
                    }
                    if let Some(v) = get(rf, "initial_step") {
                        o.initial_step = number(v, "`initial_step`")?;
                    }
                    if let Some(v) = get(rf, "adaptive") {
                        o.adaptive = boolean(v, "`adaptive`")?;
                    }
                    Some(Refine { starts, options: o })
                }
            };
            let metrics = get(f, "metrics").map(metric_list).transpose()?;
            let opts = SearchOptions {
                sampler,
                samples: samples.value,
                targets: targets.iter().map(|(_, t)| t.clone()).collect(),
                objective,
                top_k,
                refine,
            };
            Ok(Settings::Search { samples, params, metrics, targets, opts })
        }
        "local" => {
            let f = fields(tree, &what, "`{parameters: [path, ...], step: 1 %, metrics: [...]}`", LOCAL_KEYS)?;
            let list_tree = required(f, tree, "parameters", kind)?;
            let list = expect_list(list_tree, "`parameters`")?;
            if list.is_empty() {
                return Err(Diagnostic::at(&list_tree.span, "the study has no parameters").label("expected `[RV.Emax, pulmonary.C, ...]`"));
            }
            let mut params: Vec<Param> = Vec::new();
            for p in list {
                let path = expect_scalar(p, "a parameter")?;
                if let Some(first) = params.iter().find(|q| q.path.value == path.value) {
                    return Err(Diagnostic::at(&path.span, format!("parameter `{}` appears twice", path.value))
                        .label("listed again here")
                        .related(&first.path.span, "first listed here"));
                }
                params.push(param(netlist, study, &path, false)?);
            }
            let mut opts = LocalOptions::default();
            if let Some(v) = get(f, "step") {
                opts.rel_step = fraction(v, "`step`", "the relative step", "expected a relative step such as `1 %` or 0.01")?;
            }
            if let Some(v) = get(f, "central") {
                opts.central = boolean(v, "`central`")?;
            }
            if let Some(v) = get(f, "top") {
                opts.top_k = count(v, "`top`", 1)? as usize;
            }
            let metrics = get(f, "metrics").map(metric_list).transpose()?;
            Ok(Settings::Local { params, metrics, opts })
        }
        other => Err(Diagnostic::at(&tree.span, format!("unknown batch study kind `{other}`"))),
    }
}

fn required<'a>(f: &'a Entries, tree: &Spanned<Tree>, key: &str, kind: &str) -> Result<&'a Spanned<Tree>, Diagnostic> {
    get(f, key).ok_or_else(|| {
        Diagnostic::at(&tree.span, format!("the {kind} study needs `{key}`")).label(match key {
            "samples" => "expected `samples: N` (the base sample count)".to_string(),
            "parameters" => "expected `parameters: {path: [lower, upper], ...}`".to_string(),
            "targets" => "expected `targets: {metric: value or [lower, upper], ...}`".to_string(),
            _ => format!("expected `{key}: ...`"),
        })
    })
}

fn check_metrics(names: &[MetricRef], known: &[String], what: &str) -> Result<(), Diagnostic> {
    for m in names {
        if !known.contains(&m.value) {
            return Err(Diagnostic::at(&m.span, format!("unknown {what} `{}`", m.value))
                .label(format!("expected one of the model's metrics: {}", known.join(", ")))
                .suggest(&m.value, known.iter().map(String::as_str)));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// The evaluator
// ---------------------------------------------------------------------------------------

/// What every worker's evaluator shares: the study's base netlist and how to run it.
pub struct CircuitModel {
    base: Netlist,
    params: Vec<Param>,
    outputs: Vec<String>,
    /// With `start: baseline`, the baseline's periodic steady state, where every sample
    /// starts ([`Simulator::run`] rescales it to the sample's own blood volume in a closed
    /// loop, and ignores it for a fixed cycle count). Off by default: on the paper's Sobol
    /// design it saves no cycles (bench/README.md), and a cold start is what the paper's
    /// runs do.
    warm: Option<Vec<f64>>,
    opts: RunOptions,
    solver: SolverOverride,
}

/// One worker's evaluator: one [`Simulator`] (one CVODE instance) reused for every sample.
///
/// Each sample is simulated from the same start (the circuit's initial state, or the
/// baseline's steady state) after a full CVODE re-initialisation, so its result depends on
/// its inputs only, not on what this worker ran before.
pub struct CircuitEvaluator {
    model: Arc<CircuitModel>,
    sim: Option<Simulator>,
}

impl CircuitEvaluator {
    pub fn new(model: Arc<CircuitModel>) -> Self {
        CircuitEvaluator { model, sim: None }
    }
}

impl Evaluator for CircuitEvaluator {
    fn output_names(&self) -> &[String] {
        &self.model.outputs
    }

    fn evaluate(&mut self, x: &[f64]) -> Result<Vec<f64>, String> {
        let m = &*self.model;
        let mut netlist = m.base.clone();
        for (p, &v) in m.params.iter().zip(x) {
            match &p.slot {
                Slot::Setting(path) => {
                    let s = netlist.setting_mut(path).ok_or_else(|| format!("unknown parameter `{path}`"))?;
                    *s = Setting { value: Value::Number(v), span: p.path.span.clone() };
                }
                Slot::TransformArg { transform, arg } => {
                    netlist.transforms[*transform]
                        .set_arg(arg, &Tree::Scalar(format!("{v:?}")), &p.path.span)
                        .map_err(|d| format!("{} = {v}: {}", p.path.value, d.message))?;
                }
            }
        }
        let mut resolved = netlist.resolve().map_err(|d| d.message.clone())?;
        m.solver.apply(&mut resolved.simulation);
        // A sample's own period can make the study's grid too fine.
        if let Some((message, _)) = resolved.simulation.grid_too_fine() {
            return Err(message);
        }
        let system =
            System::compile(&netlist, &resolved).map_err(|d| d.0.iter().map(|d| d.message.as_str()).collect::<Vec<_>>().join("; "))?;
        match &mut self.sim {
            Some(sim) => sim.replace(system, &resolved).map_err(|e| e.to_string())?,
            None => self.sim = Some(Simulator::new(system, &resolved).map_err(|e| e.to_string())?),
        }
        let sim = self.sim.as_mut().expect("just set");
        let n = sim.system().len();
        let y0 = m.warm.as_deref().filter(|w| w.len() == n);
        let out = sim.run(&m.opts, y0).map_err(|e| e.to_string())?;
        if out.unconverged() {
            return Err(format!("no periodic steady state after {} cycles (change {:.1e})", out.cycles, out.residual));
        }
        // A row's status is ok or failed: an unphysical orbit's metrics (a negative chamber
        // volume) describe no heart and must not enter an index or a fit.
        if !out.warnings.is_empty() {
            return Err(format!("unphysical: {}", out.warnings.join("; ")));
        }
        m.outputs.iter().map(|name| out.metrics.get(name).ok_or_else(|| format!("the run has no metric `{name}`"))).collect()
    }
}

// ---------------------------------------------------------------------------------------
// Running
// ---------------------------------------------------------------------------------------

/// Whether a study is run by the batch engine.
pub fn is_batch(s: &Study) -> bool {
    matches!(s.kind, StudyKind::Batch { .. })
}

fn batch_failure(e: BatchError) -> Failure {
    if e.exit_code() == 2 {
        Failure::Input(Diagnostic::new(e.to_string()).into())
    } else {
        Failure::Run(e.to_string())
    }
}

/// A hash of everything that decides a sample's metrics: the circuit's text, the parts of
/// the study file that change the model (everything but the `studies` section, and this
/// study's own transforms), the command-line overrides, solver settings and the program's
/// version. The batch crate adds the design (parameters, bounds, sample count, seeds).
fn model_fingerprint(sf: &StudyFile, study: &Study, args: &BatchArgs, settings: &str, warm_start: bool) -> String {
    let mut parts: Vec<String> = vec!["circuitc batch model 1".into(), env!("CARGO_PKG_VERSION").into()];
    if let Some(p) = &sf.circuit_path {
        parts.push(std::fs::read_to_string(p).unwrap_or_else(|e| format!("unreadable circuit {}: {e}", p.display())));
    }
    if circuitc_syntax::Format::of(&sf.file.name) == circuitc_syntax::Format::Cir {
        // A `.cir` study file: its circuit in canonical text (included files spliced in, no
        // comments: detached from the file, the writer finds none) and this study's own
        // non-batch fields, so that editing another study changes nothing. (Not the netlist's
        // Debug text: element kinds hold function pointers, which differ from run to run.)
        match circuitc_syntax::parse_cir_file(&sf.file) {
            Ok(cir) => {
                let mut circuit = cir.circuit.clone();
                circuit.file = circuitc_syntax::SourceFile::new("", "");
                parts.push(circuitc_syntax::to_cir(&circuit));
                for (name, body) in &cir.studies {
                    if let (true, Tree::Map(fs)) = (name.value == study.name.value, &body.value) {
                        for (fk, fv) in fs {
                            if !["description", "search", "local", "sobol"].contains(&fk.value.as_str()) {
                                parts.push(format!("study.{}={}", fk.value, fv.span.text()));
                            }
                        }
                    }
                }
            }
            Err(d) => parts.push(format!("unreadable study file: {}", d.message)),
        }
    } else if let Ok(tree) = circuitc_syntax::parse_yaml(&sf.file) {
        if let Tree::Map(top) = &tree.value {
            for (k, v) in top {
                if k.value == "studies" {
                    if let Tree::Map(studies) = &v.value {
                        for (name, body) in studies {
                            if name.value != study.name.value {
                                continue;
                            }
                            if let Tree::Map(fs) = &body.value {
                                for (fk, fv) in fs {
                                    if !["description", "search", "local", "sobol"].contains(&fk.value.as_str()) {
                                        parts.push(format!("study.{}={}", fk.value, fv.span.text()));
                                    }
                                }
                            }
                        }
                    }
                } else {
                    parts.push(format!("{}={}", k.value, v.span.text()));
                }
            }
        }
    }
    parts.push(format!("simulation={settings}"));
    parts.push(format!("cycles={:?} warm_start={warm_start} merge_parallel={}", args.cycles, sf.netlist.merge_parallel));
    parts.extend(args.model_args.iter().cloned());
    fingerprint(&parts)
}

fn fmt_sim_settings(s: &circuitc_model::SimulationSettings) -> String {
    format!(
        "period={:?} cycles={:?} max_cycles={} steady_tol={:?} anderson={} rtol={:?} atol={:?} output_step={:?} duration={:?}",
        s.period, s.cycles, s.max_cycles, s.steady_tol, s.anderson, s.rtol, s.atol, s.output_step, s.duration
    )
}

/// Runs one batch study of a study file.
pub fn run(sf: &StudyFile, study: &Study, args: &BatchArgs) -> Result<(), Failure> {
    let StudyKind::Batch { kind, settings } = &study.kind else {
        return Err(Failure::Run(format!("`{}` is not a batch study", study.name.value)));
    };
    let name = &study.name.value;
    let (mut settings, common) = parse_settings(&sf.netlist, study, kind, settings)?;
    if let Some(n) = args.samples {
        match &mut settings {
            Settings::Sobol { samples, opts, .. } => {
                samples.value = n;
                opts.base_samples = n;
            }
            Settings::Search { samples, opts, .. } => {
                samples.value = n;
                opts.samples = n;
            }
            Settings::Local { .. } => {
                return Err(Failure::Input(
                    Diagnostic::at(&study.name.span, format!("`--samples` does not apply to `{name}`: a local study has no sample count"))
                        .label("a local study runs 1 + D simulations (1 + 2D with `central: true`)")
                        .into(),
                ))
            }
        }
        if n == 0 {
            return Err(Failure::Input(Diagnostic::new("`--samples 0`: the sample count is zero; give at least one").into()));
        }
    }

    // The study's base model: the file's netlist with the study's transforms.
    let mut base = sf.netlist.clone();
    base.transforms = study.transforms.clone();
    let mut resolved = base.resolve()?;
    common.solver.apply(&mut resolved.simulation);
    if let Some((message, label)) = resolved.simulation.grid_too_fine() {
        let d = match &common.solver.output_step_span {
            Some(span) => Diagnostic::at(span, message),
            None => Diagnostic::new(message),
        };
        return Err(d.label(label).into());
    }
    let opts = RunOptions { cycles: args.cycles, waveforms: false, whole_run: false };
    let system = System::compile(&base, &resolved)?;
    let mut sim = Simulator::new(system, &resolved).map_err(|r| Failure::Run(format!("baseline: {r}")))?;
    let baseline = sim.run(&opts, None).map_err(|e| Failure::Run(format!("baseline: {e}")))?;
    if baseline.unconverged() {
        return Err(Failure::Run(format!(
            "baseline: no periodic steady state after {} cycles (change {:.1e}); raise `simulation: max_cycles` or use --cycles",
            baseline.cycles, baseline.residual
        )));
    }
    let known: Vec<String> = baseline.metrics.names().map(str::to_string).collect();
    let chosen = |metrics: &Option<Vec<MetricRef>>, extra: &[&MetricRef]| -> Result<Vec<String>, Failure> {
        let mut out: Vec<String> = match metrics {
            Some(m) => {
                check_metrics(m, &known, "metric")?;
                m.iter().map(|m| m.value.clone()).collect()
            }
            None => known.clone(),
        };
        for e in extra {
            check_metrics(std::slice::from_ref(*e), &known, "metric in the targets")?;
            if !out.contains(&e.value) {
                out.push(e.value.clone());
            }
        }
        Ok(out)
    };
    let (outputs, params): (Vec<String>, Vec<Param>) = match &settings {
        Settings::Sobol { metrics, params, .. } => (chosen(metrics, &[])?, params.iter().map(|r| r.param.clone()).collect()),
        Settings::Search { metrics, params, targets, .. } => {
            let t: Vec<&MetricRef> = targets.iter().map(|(m, _)| m).collect();
            (chosen(metrics, &t)?, params.iter().map(|r| r.param.clone()).collect())
        }
        Settings::Local { metrics, params, .. } => (chosen(metrics, &[])?, params.clone()),
    };
    let fixed = args.cycles.is_some() || resolved.simulation.cycles.is_some();
    let warm = if common.warm_start && !fixed { Some(baseline.final_state.clone()) } else { None };
    let model = Arc::new(CircuitModel { base: base.clone(), params, outputs, warm, opts, solver: common.solver.clone() });
    let make = {
        let model = model.clone();
        move || -> Box<dyn Evaluator> { Box::new(CircuitEvaluator::new(model.clone())) }
    };
    let model_fp = model_fingerprint(sf, study, args, &fmt_sim_settings(&resolved.simulation), common.warm_start);

    let root = match &args.out {
        Some(d) => d.clone(),
        None => {
            eprintln!("results go to out/{name} (choose another place with --out DIR)");
            PathBuf::from("out")
        }
    };
    let dir = root.join(name);
    if args.overwrite {
        clear_batch_dir(&dir).map_err(|e| Failure::Run(format!("cannot clear {}: {e}", dir.display())))?;
    }
    let mut cfg = RunConfig::new(&dir);
    cfg.resume = args.resume;
    cfg.shard = args.shard;
    cfg.threads = args.threads;
    if let Some(c) = args.chunk_rows {
        cfg.chunk_rows = c;
    }
    let rows_note = |rows: u64| {
        let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
        let shard = args.shard.map_or(String::new(), |(k, n)| format!(", shard {k}/{n} of them"));
        eprintln!("{name}: {rows} simulations{shard} on {threads} thread(s) into {}", dir.display());
    };
    let started = std::time::Instant::now();
    let rows = settings.rows();
    let bounds = |params: &[Ranged]| -> Vec<(String, Bounds)> { params.iter().map(|r| (r.param.path.value.clone(), r.bounds)).collect() };
    match settings {
        Settings::Sobol { params, opts, .. } => {
            let ps = bounds(&params);
            rows_note(rows);
            let run = sobol_study(name, &model_fp, &ps, &opts, &make, &cfg).map_err(batch_failure)?;
            report_warnings(&run);
            if run.result.is_some() {
                draw(&root, args);
            }
            print_sobol(name, &run, &ps, args.json, started.elapsed());
        }
        Settings::Search { params, opts, .. } => {
            let ps = bounds(&params);
            rows_note(rows);
            let run = search_study(name, &model_fp, &ps, &opts, &make, &cfg).map_err(batch_failure)?;
            report_warnings(&run);
            print_search(name, &run, args.json, started.elapsed());
        }
        Settings::Local { params, opts, .. } => {
            let mut ps = Vec::new();
            for p in &params {
                let v = base_value(&base, &p.path.value).ok_or_else(|| {
                    Failure::Input(
                        Diagnostic::at(&p.path.span, format!("`{}` has no numeric baseline value", p.path.value))
                            .label("a local sensitivity needs a parameter with a value")
                            .into(),
                    )
                })?;
                if v == 0.0 {
                    return Err(Failure::Input(
                        Diagnostic::at(
                            &p.path.span,
                            format!("`{}` is zero at baseline; a relative step of zero changes nothing", p.path.value),
                        )
                        .label("expected a parameter with a nonzero baseline value")
                        .into(),
                    ));
                }
                ps.push((p.path.value.clone(), v));
            }
            rows_note(rows);
            let run = local_study(name, &model_fp, &ps, &opts, &make, &cfg).map_err(batch_failure)?;
            report_warnings(&run);
            if run.result.is_some() {
                draw(&root, args);
            }
            print_local(name, &run, args.json, started.elapsed());
        }
    }
    Ok(())
}

/// The value of a parameter path in the base netlist, before transforms (a local step
/// changes the netlist's setting, which a transform such as `resect` then scales).
fn base_value(netlist: &Netlist, path: &str) -> Option<f64> {
    let mut plain = netlist.clone();
    plain.transforms.clear();
    let resolved = plain.resolve().ok()?;
    if let Some((_, v)) = resolved.globals.iter().find(|(n, _)| n == path) {
        return Some(*v);
    }
    let (element, param) = path.split_once('.')?;
    let i = netlist.element(element)?.kind.param_index(param)?;
    resolved.elements.iter().find(|e| e.name == element).map(|r| r.values[i])
}

/// Deletes a batch (manifest, chunks, summaries) from `dir` for `--overwrite`; anything
/// else in the directory is left alone, and a directory without a manifest is not touched.
fn clear_batch_dir(dir: &Path) -> std::io::Result<()> {
    if !dir.join(circuitc_batch::MANIFEST).exists() {
        return Ok(());
    }
    let _ = std::fs::remove_dir_all(dir.join(circuitc_batch::CHUNK_DIR));
    for f in [
        "sobol.json",
        "sobol_indices.csv",
        "sobol_convergence.csv",
        "sobol_s2.csv",
        "search.json",
        "search_top.csv",
        "search_refined.csv",
        "local.json",
        "local_sensitivity.csv",
        "local_top.csv",
        // Written for the figures before the results schema (sobol.json and local.json now).
        "indices.json",
        "sensitivity.json",
    ] {
        let _ = std::fs::remove_file(dir.join(f));
    }
    std::fs::remove_file(dir.join(circuitc_batch::MANIFEST))
}

fn report_warnings<R>(run: &StudyRun<R>) {
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    let s = &run.summary;
    if s.failed > 0 {
        eprintln!(
            "{} of {} sample(s) failed; their status and message are in {}/chunks (columns `status`, `message`)",
            s.failed,
            s.rows,
            s.out_dir.display()
        );
    }
}

/// Draws the figures of `root` (the heatmaps of its Sobol and local studies); a drawing
/// failure is a warning, the batch results stand.
fn draw(root: &Path, args: &BatchArgs) {
    match circuitc_plot::plot_dir(root) {
        Ok(f) if !args.json => eprintln!("{} figure files in {}", f.files.len(), root.join("figures").display()),
        Ok(_) => {}
        Err(e) => eprintln!("warning: no figures drawn: {e}"),
    }
}

fn summary_line(name: &str, s: &BatchSummary, elapsed: std::time::Duration) -> String {
    let rate =
        if s.elapsed_s > 0.0 && s.rows_run > 0 { format!(", {:.0} simulations/s", s.rows_run as f64 / s.elapsed_s) } else { String::new() };
    let shard = s.shard.map_or(String::new(), |sh| format!(" (shard {}/{})", sh.k, sh.n));
    format!(
        "{name}{shard}: {} rows, {} run now, {} chunk(s) already done, {} failed, {:.2} s{rate}; results in {}",
        s.rows,
        s.rows_run,
        s.chunks_skipped,
        s.failed,
        elapsed.as_secs_f64(),
        s.out_dir.display()
    )
}

fn print_incomplete(name: &str, s: &BatchSummary, json: bool) {
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({"study": name, "complete": false, "summary": s})).unwrap_or_default()
        );
    } else if s.shard.is_some() {
        println!("shard done; merge the shard directories with `circuitc merge OUT/{name} SHARD_DIR/{name}...`, then analyse with `circuitc run STUDY.yaml --study {name} --out OUT --resume`");
    } else {
        println!("the batch is not complete; continue it with --resume");
    }
}

/// Prints a batch study's summary line and, for an incomplete study or with `--json`, all
/// there is to print; otherwise returns the result for the study kind's own table.
fn print_head<'r, R: serde::Serialize>(name: &str, run: &'r StudyRun<R>, json: bool, elapsed: std::time::Duration) -> Option<&'r R> {
    eprintln!("{}", summary_line(name, &run.summary, elapsed));
    let Some(r) = &run.result else {
        print_incomplete(name, &run.summary, json);
        return None;
    };
    if json {
        println!("{}", serde_json::to_string_pretty(r).unwrap_or_default());
        return None;
    }
    Some(r)
}

fn print_sobol(name: &str, run: &StudyRun<SobolResult>, params: &[(String, Bounds)], json: bool, elapsed: std::time::Duration) {
    let Some(r) = print_head(name, run, json, elapsed) else { return };
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "{name}: Sobol indices, N = {} base samples, {} runs, {} failed; S1 (ST), {:.0} % intervals in sobol_indices.csv",
        r.base_samples,
        r.rows,
        r.failed,
        100.0 * r.conf_level
    );
    let w = params.iter().map(|(p, _)| p.len()).max().unwrap_or(8).max(13);
    let _ = writeln!(o, "  {:<8}{}", "", params.iter().map(|(p, _)| format!("  {p:>w$}")).collect::<String>());
    for (metric, ix) in r.indices.iter() {
        let cells: String = ix
            .iter()
            .map(|(_, v)| {
                let s = format!("{:.3} ({:.3})", v.s1, v.st);
                format!("  {s:>w$}")
            })
            .collect();
        let _ = writeln!(o, "  {metric:<8}{cells}");
    }
}

fn print_search(name: &str, run: &StudyRun<SearchResult>, json: bool, elapsed: std::time::Duration) {
    let Some(r) = print_head(name, run, json, elapsed) else { return };
    let mut o = std::io::stdout().lock();
    let _ =
        writeln!(o, "{name}: best {} of {} rows ({} scored, {} failed); all in search_top.csv", r.top.len(), r.rows, r.scored, r.failed);
    let Some(first) = r.top.first() else { return };
    let inputs: Vec<&str> = first.inputs.iter().map(|(n, _)| n).collect();
    let targets: Vec<&str> = r.targets.iter().map(|t| t.metric.as_str()).collect();
    let _ = writeln!(
        o,
        "  {:>4} {:>10}{}{}",
        "rank",
        "objective",
        inputs.iter().map(|n| format!(" {n:>13}")).collect::<String>(),
        targets.iter().map(|n| format!(" {n:>8}")).collect::<String>()
    );
    let _ = writeln!(
        o,
        "  {:>4} {:>10}{}{}",
        "",
        "target",
        inputs.iter().map(|_| format!(" {:>13}", "")).collect::<String>(),
        r.targets
            .iter()
            .map(|t| match t.goal {
                Goal::Value(v) => format!(" {v:>8.2}"),
                Goal::Range(a, b) => format!(" {:>8}", format!("{a}-{b}")),
            })
            .collect::<String>()
    );
    for row in &r.top {
        let _ = writeln!(
            o,
            "  {:>4} {:>10.3e}{}{}",
            row.rank,
            row.objective,
            row.inputs.iter().map(|(_, v)| format!(" {v:>13.5}")).collect::<String>(),
            targets.iter().map(|t| format!(" {:>8.2}", row.outputs.get(t).copied().unwrap_or(f64::NAN))).collect::<String>()
        );
    }
    for p in &r.refined {
        let _ = writeln!(
            o,
            "  refined from rank {}: objective {:.3e} -> {:.3e} in {} evaluations{}: {}",
            p.start_rank,
            p.start_objective,
            p.objective,
            p.evals,
            if p.converged { "" } else { " (not converged)" },
            p.inputs.iter().map(|(n, v)| format!("{n} = {v:.5}")).collect::<Vec<_>>().join(", ")
        );
    }
}

fn print_local(name: &str, run: &StudyRun<LocalResult>, json: bool, elapsed: std::time::Duration) {
    let Some(r) = print_head(name, run, json, elapsed) else { return };
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "{name}: local sensitivity sigma = (dy/y)/(dx/x), {} {} step of {} %; top {} by |sigma| (full table in local_sensitivity.csv)",
        if r.central { "central" } else { "forward" },
        if r.central { "+/-" } else { "+" },
        100.0 * r.rel_step,
        r.top.len()
    );
    for (i, e) in r.top.iter().enumerate() {
        let _ = writeln!(o, "  {:>3}. {:<8} {:<16} {:>+9.4}", i + 1, e.metric, e.parameter, e.sigma);
    }
}

/// `circuitc merge OUT SHARD_DIR...` joins shard directories into the batch directory OUT;
/// `circuitc merge --out ROOT SHARD_DIR...` into ROOT/<study>, where `circuitc run STUDY.yaml
/// --study <study> --out ROOT --resume` then analyses it. A shard argument may be the
/// batch directory itself or a results root holding exactly one batch (`--out` of the shard's run).
pub fn merge(out: Option<&Path>, root: Option<&Path>, shards: &[PathBuf]) -> Result<(), Failure> {
    let mut dirs = Vec::new();
    for s in shards {
        dirs.push(batch_dir(s)?);
    }
    let out = match (out, root) {
        (Some(o), None) => o.to_path_buf(),
        (None, Some(r)) => {
            let first = dirs.first().ok_or_else(|| Failure::Input(Diagnostic::new("merge needs at least one shard directory").into()))?;
            let m = circuitc_batch::read_manifest(first).map_err(batch_failure)?;
            r.join(&m.study)
        }
        _ => {
            return Err(Failure::Input(
                Diagnostic::new("merge needs an output: `circuitc merge OUT SHARD_DIR...` or `circuitc merge --out ROOT SHARD_DIR...`")
                    .into(),
            ))
        }
    };
    let summary = circuitc_batch::merge(&dirs, &out).map_err(batch_failure)?;
    eprintln!(
        "merged {} shard(s) of `{}` ({} rows, {} chunks, {} failed) into {}",
        dirs.len(),
        summary.study,
        summary.rows,
        summary.chunks,
        summary.failed,
        out.display()
    );
    let study = &summary.study;
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if out.file_name().is_some_and(|f| f.to_string_lossy() == *study) {
        eprintln!("analyse it with: circuitc run STUDY.yaml --study {study} --out {} --resume", parent.display());
    } else {
        eprintln!("to analyse it with `circuitc run STUDY.yaml --study {study} --out DIR --resume`, it must be DIR/{study}");
    }
    Ok(())
}

/// One line about a batch study for `circuitc check`, after checking its settings.
pub fn describe(sf: &StudyFile, study: &Study) -> Result<String, Failure> {
    let StudyKind::Batch { kind, settings } = &study.kind else {
        return Ok(String::new());
    };
    let (settings, _) = parse_settings(&sf.netlist, study, kind, settings)?;
    let names = |p: &[Ranged]| p.iter().map(|r| r.param.path.value.as_str()).collect::<Vec<_>>().join(", ");
    let rows = settings.rows();
    Ok(match &settings {
        Settings::Sobol { params, opts, .. } => {
            format!("sobol over {}: N = {} base samples, {rows} runs", names(params), opts.base_samples)
        }
        Settings::Search { params, opts, .. } => format!("search over {}: {rows} runs, {} targets", names(params), opts.targets.len()),
        Settings::Local { params, .. } => {
            format!("local sensitivity of {}: {rows} runs", params.iter().map(|p| p.path.value.as_str()).collect::<Vec<_>>().join(", "))
        }
    })
}

fn batch_dir(p: &Path) -> Result<PathBuf, Failure> {
    if p.join(circuitc_batch::MANIFEST).exists() {
        return Ok(p.to_path_buf());
    }
    let found: Vec<PathBuf> = std::fs::read_dir(p)
        .map_err(|e| Failure::Input(Diagnostic::new(format!("{}: {e}", p.display())).into()))?
        .flatten()
        .map(|e| e.path())
        .filter(|d| d.join(circuitc_batch::MANIFEST).exists())
        .collect();
    match found.as_slice() {
        [one] => Ok(one.clone()),
        [] => Err(Failure::Input(Diagnostic::new(format!("{} holds no batch (no {})", p.display(), circuitc_batch::MANIFEST)).into())),
        _ => Err(Failure::Input(
            Diagnostic::new(format!("{} holds several batches; name the study's directory ({}/<study>)", p.display(), p.display())).into(),
        )),
    }
}
