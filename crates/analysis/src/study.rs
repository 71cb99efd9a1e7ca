//! Study files: a circuit (by path or embedded) plus named studies run on it: 1-D sweeps,
//! grids, named scenarios and the attribution of observed changes to the two resection
//! mechanisms. Every point is a full simulation; points run in parallel on all cores.
//!
//! A `.cir` file with `study` statements is a study file too ([`StudyFile::from_cir`]): each
//! statement is one entry of `studies:`, read by the same code.
//!
//! ```yaml
//! circuit: heart_lung.yaml
//! studies:
//!   afterload:
//!     transforms: [{resect: pulmonary, segments: 20}]
//!     sweep: {pulmonary.alpha: {from: 0, to: 0.5, step: 0.05}}
//!   contractility:
//!     sweep: {RV.Emax: {from: 100 %, to: 50 %, step: -1 %, relative: true}}
//! ```

use crate::attribution::{self, AttributionSpec};
use crate::metrics::Metrics;
use crate::simulate::{Outcome, RunOptions, Simulator, Waveforms};
use circuitc_compile::System;
use circuitc_model::number::number;
use circuitc_model::transform::{Transform, RESECT_ARGS};
use circuitc_model::{Netlist, Value};
use circuitc_results::{Named, StudyEntry, StudyKind as ResultsKind, StudyResults};
use circuitc_syntax::circuit::{check_unique_keys, expect_list, expect_map, expect_scalar};
use circuitc_syntax::{circuit_from_tree, CirFile, Diagnostic, Diagnostics, SourceFile, Span, Spanned, Tree};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use circuitc_syntax::circuit::STUDY_KEYS;
const STUDY_FIELDS: &[&str] =
    &["description", "transforms", "sweep", "grid", "scenarios", "attribution", "search", "local", "sobol", "fit"];

pub use circuitc_results::PointValue;

/// One point of a points study: the settings of one simulation.
#[derive(Clone, Debug)]
pub struct Point {
    /// The scenario's name (scenarios only; sweep and grid points are named by their values).
    pub label: Option<String>,
    /// Parameter path, its value at this point, and where the value (or its range) was written.
    pub values: Vec<(String, PointValue, Span)>,
}

/// What a study runs.
#[derive(Clone, Debug)]
pub enum StudyKind {
    /// Points to simulate (sweep, grid, scenarios).
    Points(Vec<Point>),
    /// Attribution of observed changes to mechanisms, read off a grid study of the same file.
    Attribution(AttributionSpec),
    /// A batch study (search, local, sobol), run by the batch engine ([`crate::batch::run`]):
    /// its settings as written (for fingerprints) and as read.
    Batch {
        /// The settings mapping as written.
        settings: Spanned<Tree>,
        /// The settings as read.
        batch: Box<crate::batch::Batch>,
    },
}

/// One entry of a study file's `studies:`.
#[derive(Clone, Debug)]
pub struct Study {
    /// The study's key in `studies:`, with its place in the file.
    pub name: Spanned<String>,
    /// What the study is (`sweep`, `grid`, ...), as its results record it.
    pub results_kind: ResultsKind,
    /// The `description:` text, carried into the results.
    pub description: Option<String>,
    /// The parameter paths the study varies, in the order written (sweep, grid and scenarios).
    pub parameters: Vec<String>,
    /// The transforms every point runs with: the circuit's and file's, then the study's own.
    pub transforms: Vec<Transform>,
    /// What the study runs.
    pub kind: StudyKind,
    /// Points per line of a sweep or grid: consecutive points that differ only in the last
    /// parameter (the grid's fastest axis), which start from each other's orbits
    /// ([`warm_anchor`]). 1 for the other studies.
    pub line: usize,
}

/// A read study file: the circuit every study starts from, and the studies.
pub struct StudyFile {
    /// The study file's text, for located errors.
    pub file: Arc<SourceFile>,
    /// The circuit file named by `circuit:`; `None` when the circuit is embedded.
    pub circuit_path: Option<PathBuf>,
    /// The circuit with the file's top-level `transforms` and `set` overrides applied.
    pub netlist: Netlist,
    /// The studies, in the order written.
    pub studies: Vec<Study>,
}

/// Whether a parsed YAML document is a study file (has `studies:`).
pub fn is_study(tree: &Spanned<Tree>) -> bool {
    matches!(&tree.value, Tree::Map(m) if m.iter().any(|(k, _)| k.value == "studies"))
}

impl StudyFile {
    /// The file with study `name` alone (and the grid an attribution of it reads).
    pub fn only(&self, name: &str) -> StudyFile {
        let grid = self.studies.iter().find(|s| s.name.value == name).and_then(|s| match &s.kind {
            StudyKind::Attribution(a) => Some(a.grid.value.clone()),
            _ => None,
        });
        StudyFile {
            file: self.file.clone(),
            circuit_path: self.circuit_path.clone(),
            netlist: self.netlist.clone(),
            studies: self.studies.iter().filter(|s| s.name.value == name || Some(&s.name.value) == grid.as_ref()).cloned().collect(),
        }
    }

    /// Read a study file. `load_circuit` reads a circuit file named by `circuit:` (relative
    /// paths are relative to the study file).
    pub fn from_tree(
        file: &Arc<SourceFile>,
        tree: &Spanned<Tree>,
        load_circuit: &dyn Fn(&Path, &Span) -> Result<Netlist, Diagnostics>,
    ) -> Result<StudyFile, Diagnostics> {
        let top = expect_map(tree, "the study file", "a mapping with `circuit` and `studies`")?;
        let circuit_entry = top.iter().find(|(k, _)| k.value == "circuit");
        let (mut netlist, circuit_path) = match circuit_entry {
            Some((_, v)) => {
                let rel = expect_scalar(v, "`circuit`")?;
                let base = Path::new(&file.name).parent().unwrap_or(Path::new("."));
                // `library:NAME` is a model of the library, which the loader finds.
                let library = rel.value.starts_with("library:");
                let path = if library { PathBuf::from(&rel.value) } else { base.join(&rel.value) };
                if !library && !path.exists() {
                    return Err(Diagnostic::at(&rel.span, format!("circuit file `{}` does not exist", path.display()))
                        .label("expected a path to a circuit file, relative to this study file")
                        .into());
                }
                (load_circuit(&path, &rel.span)?, Some(path))
            }
            None => {
                let ast = circuit_from_tree(file, tree, STUDY_KEYS)?;
                if ast.elements.is_empty() {
                    return Err(Diagnostic::at(&tree.span, "the study names no circuit")
                        .label("expected `circuit: FILE` or an embedded circuit (`nodes`, `elements`, ...)")
                        .into());
                }
                (Netlist::from_ast(&ast)?, None)
            }
        };
        if circuit_entry.is_some() {
            // Transforms at the top of a study file apply to every study.
            for (k, v) in top {
                if k.value == "transforms" {
                    for t in expect_list(v, "`transforms`")? {
                        netlist.transforms.push(Transform::from_tree(t)?);
                    }
                }
            }
        }
        if let Some((_, sets)) = top.iter().find(|(k, _)| k.value == "set") {
            for (path, value) in expect_map(sets, "`set`", "parameter paths mapped to values")? {
                let text = expect_scalar(value, "a value")?;
                let expr = circuitc_expr::parse(&text.value).map_err(|e| circuitc_model::netlist::expr_diagnostic(&text.span, &e))?;
                netlist.set(&path.value, Value::Expr(expr), &path.span)?;
                if let Some(s) = netlist.setting_mut(&path.value) {
                    s.span = text.span.clone();
                }
            }
        }
        let Some((_, studies_tree)) = top.iter().find(|(k, _)| k.value == "studies") else {
            return Err(Diagnostic::at(&tree.span, "no `studies`").into());
        };
        Self::with_studies(file, circuit_path, netlist, studies_tree)
    }

    /// Read a `.cir` study file: its circuit, and its `study` statements as the `studies:`
    /// mapping a YAML study file has (the same reader reads both).
    pub fn from_cir(file: &Arc<SourceFile>, cir: &CirFile) -> Result<StudyFile, Diagnostics> {
        let Some(studies) = cir.studies_tree() else {
            return Err(Diagnostic::at(&Span::new(file, 0, 0), "no `study` statements").label("expected a study file").into());
        };
        if cir.circuit.elements.is_empty() {
            return Err(Diagnostic::at(&cir.studies[0].0.span, "the study names no circuit")
                .label("expected the circuit in this file, or `include \"circuit.cir\"`")
                .into());
        }
        Self::with_studies(file, None, Netlist::from_ast(&cir.circuit)?, &studies)
    }

    /// The studies of a study file on its (transformed, overridden) circuit.
    fn with_studies(
        file: &Arc<SourceFile>,
        circuit_path: Option<PathBuf>,
        netlist: Netlist,
        studies_tree: &Spanned<Tree>,
    ) -> Result<StudyFile, Diagnostics> {
        let entries = expect_map(studies_tree, "`studies`", "study names mapped to their definitions")?;
        check_unique_keys(entries, "study")?;
        let mut studies = Vec::new();
        for (name, body) in entries {
            studies.push(study_from_tree(&netlist, name, body)?);
        }
        // Check every point now, so a typo fails before hours of computing.
        for s in &studies {
            if let StudyKind::Points(points) = &s.kind {
                for p in points {
                    apply_point(&netlist, &s.transforms, p)?;
                }
            }
            if let StudyKind::Attribution(a) = &s.kind {
                if !studies
                    .iter()
                    .any(|o| o.name.value == a.grid.value && matches!(o.kind, StudyKind::Points(_)) && o.parameters.len() == 2)
                {
                    return Err(Diagnostic::at(&a.grid.span, format!("`{}` is not a two-parameter grid study of this file", a.grid.value))
                        .label("expected the name of a `grid:` study over two parameters")
                        .into());
                }
            }
        }
        Ok(StudyFile { file: file.clone(), circuit_path, netlist, studies })
    }
}

fn study_from_tree(netlist: &Netlist, name: &Spanned<String>, body: &Spanned<Tree>) -> Result<Study, Diagnostic> {
    let fields = expect_map(body, &format!("study `{}`", name.value), "a mapping with `sweep`, `grid`, `scenarios`, ...")?;
    check_unique_keys(fields, "study field")?;
    let mut transforms = netlist.transforms.clone();
    let mut description = None;
    let mut kind = None;
    let mut results_kind = ResultsKind::Sweep;
    let mut line = 1;
    let mut batch_tree: Option<(String, Spanned<Tree>)> = None;
    let mut parameters = Vec::new();
    for (key, value) in fields {
        match key.value.as_str() {
            "description" => description = Some(expect_scalar(value, "`description`")?.value),
            "transforms" => {
                for t in expect_list(value, "`transforms`")? {
                    transforms.push(Transform::from_tree(t)?);
                }
            }
            "sweep" | "grid" => {
                let axes =
                    expect_map(value, &format!("`{}`", key.value), "parameter paths mapped to `{from, to, step}` or `{values: [...]}`")?;
                if key.value == "sweep" && axes.len() != 1 {
                    return Err(Diagnostic::at(&value.span, "a sweep varies exactly one parameter")
                        .label("expected one `path: {from, to, step}`; use `grid:` for several"));
                }
                if axes.is_empty() {
                    return Err(
                        Diagnostic::at(&value.span, "a grid needs at least one parameter").label("expected `path: {from, to, step}`")
                    );
                }
                let mut lists = Vec::new();
                for (path, range) in axes {
                    let base = base_value(netlist, &transforms, path)?;
                    lists.push((path.value.clone(), range_values(range, base)?));
                    parameters.push(path.value.clone());
                }
                // Cartesian product, first axis slowest.
                let mut points = vec![Point { label: None, values: Vec::new() }];
                for (path, values) in &lists {
                    points = points
                        .into_iter()
                        .flat_map(|p| {
                            values.iter().map(move |(v, span)| {
                                let mut q = p.clone();
                                q.values.push((path.clone(), v.clone(), span.clone()));
                                q
                            })
                        })
                        .collect();
                }
                kind = Some(StudyKind::Points(points));
                line = lists.last().map_or(1, |(_, values)| values.len().max(1));
                results_kind = if key.value == "sweep" { ResultsKind::Sweep } else { ResultsKind::Grid };
            }
            "scenarios" => {
                let cases = expect_map(value, "`scenarios`", "scenario names mapped to `{path: value, ...}`")?;
                check_unique_keys(cases, "scenario")?;
                let mut points = Vec::new();
                for (label, settings) in cases {
                    let mut values = Vec::new();
                    for (path, v) in expect_map(settings, "a scenario", "parameter paths mapped to values")? {
                        if !parameters.contains(&path.value) {
                            parameters.push(path.value.clone());
                        }
                        values.push((path.value.clone(), scalar_value(v, base_value(netlist, &transforms, path)?, false)?, v.span.clone()));
                    }
                    points.push(Point { label: Some(label.value.clone()), values });
                }
                kind = Some(StudyKind::Points(points));
                results_kind = ResultsKind::Scenarios;
            }
            "attribution" => {
                kind = Some(StudyKind::Attribution(attribution::spec_from_tree(value)?));
                results_kind = ResultsKind::Attribution;
            }
            "search" | "local" | "sobol" | "fit" => {
                // Read once the loop has every transform of the study (they may come later).
                batch_tree = Some((key.value.clone(), value.clone()));
                results_kind = match key.value.as_str() {
                    "search" => ResultsKind::Search,
                    "local" => ResultsKind::Local,
                    "fit" => ResultsKind::Fit,
                    _ => ResultsKind::Sobol,
                };
            }
            other => {
                return Err(Diagnostic::at(&key.span, format!("unknown study field `{other}`"))
                    .label(format!("expected one of: {}", STUDY_FIELDS.join(", ")))
                    .suggest(other, STUDY_FIELDS.iter().copied()));
            }
        }
    }
    if let Some((k, settings)) = batch_tree {
        let batch = crate::batch::parse(netlist, &transforms, &k, &settings)?;
        kind = Some(StudyKind::Batch { settings, batch: Box::new(batch) });
    }
    let Some(kind) = kind else {
        return Err(Diagnostic::at(&name.span, format!("study `{}` says nothing to run", name.value))
            .label("expected `sweep`, `grid`, `scenarios`, `attribution`, `search`, `local`, `sobol` or `fit`"));
    };
    Ok(Study { name: name.clone(), results_kind, description, parameters, transforms, kind, line })
}

/// The point a sweep or grid point starts from, by its index `i` in a study whose lines hold
/// `line` points: each line in threes, the middle point from the baseline's orbit (`None`)
/// and the two beside it from the middle one's, one step away, which takes fewer cycles
/// than the baseline's when the sweep goes far from it. One level deep, so the points of
/// each pass still run in parallel and a point's result depends only on the study.
pub fn warm_anchor(line: usize, i: usize) -> Option<usize> {
    let j = i % line;
    match j % 3 {
        0 if j + 1 < line => Some(i + 1),
        2 => Some(i - 1),
        _ => None,
    }
}

/// The current value of a path, for relative ranges (`RV.Emax: {from: 100 %, ...}`);
/// `None` for transform arguments, which have no value before a study sets one.
fn base_value(netlist: &Netlist, transforms: &[Transform], path: &Spanned<String>) -> Result<Option<f64>, Diagnostic> {
    if let Some((element, arg)) = path.value.split_once('.') {
        if RESECT_ARGS.contains(&arg) && transforms.iter().any(|t| t.element() == element) {
            return Ok(None);
        }
    }
    if netlist.setting(&path.value).is_none() {
        let mut candidates = netlist.parameter_paths();
        for t in transforms {
            candidates.extend(RESECT_ARGS.iter().map(|a| format!("{}.{a}", t.element())));
        }
        return Err(Diagnostic::at(&path.span, format!("unknown parameter `{}`", path.value))
            .label("expected a global parameter (`T`), an element parameter (`RV.Emax`) or a transform argument (`pulmonary.alpha`)")
            .suggest(&path.value, candidates.iter().map(String::as_str)));
    }
    let resolved = netlist.resolve()?;
    if let Some((_, v)) = resolved.globals.iter().find(|(n, _)| *n == path.value) {
        return Ok(Some(*v));
    }
    let (element, param) = path.value.split_once('.').unwrap_or(("", ""));
    let el = netlist.element(element).expect("setting exists");
    let i = el.kind.param_index(param).expect("setting exists");
    let r = resolved.elements.iter().find(|e| e.name == element || e.origin.as_deref() == Some(element));
    Ok(r.map(|r| r.values[i]))
}

fn scalar_value(v: &Spanned<Tree>, base: Option<f64>, relative: bool) -> Result<PointValue, Diagnostic> {
    let text = expect_scalar(v, "a value")?;
    match number(&text) {
        Ok(x) if relative => match base {
            Some(b) => Ok(PointValue::Number(x * b)),
            None => Err(Diagnostic::at(&v.span, "`relative: true` needs a parameter with a value")
                .label("expected absolute values for a transform argument")),
        },
        Ok(x) => Ok(PointValue::Number(x)),
        Err(e) if text.value.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') => {
            let _ = e;
            Ok(PointValue::Name(text.value.clone()))
        }
        Err(e) => Err(e),
    }
}

/// `{from, to, step}`, `{from, to, steps}` or `{values: [...]}`, with `relative: true`
/// meaning the numbers are factors on the parameter's current value.
fn range_values(range: &Spanned<Tree>, base: Option<f64>) -> Result<Vec<(PointValue, Span)>, Diagnostic> {
    let fields = expect_map(range, "a range", "`{from: .., to: .., step: ..}` or `{values: [...]}`")?;
    check_unique_keys(fields, "range field")?;
    let get = |k: &str| fields.iter().find(|(key, _)| key.value == k).map(|(_, v)| v);
    for (k, _) in fields {
        if !["from", "to", "step", "steps", "values", "relative"].contains(&k.value.as_str()) {
            return Err(Diagnostic::at(&k.span, format!("unknown range field `{}`", k.value))
                .label("expected from, to, step, steps, values or relative"));
        }
    }
    let relative = match get("relative") {
        Some(v) => expect_scalar(v, "`relative`")?.value == "true",
        None => false,
    };
    if let Some(values) = get("values") {
        let list = expect_list(values, "`values`")?;
        if list.is_empty() {
            return Err(Diagnostic::at(&values.span, "the range is empty").label("expected at least one value"));
        }
        return list.iter().map(|v| Ok((scalar_value(v, base, relative)?, v.span.clone()))).collect();
    }
    let (Some(from), Some(to)) = (get("from"), get("to")) else {
        return Err(Diagnostic::at(&range.span, "a range needs `from` and `to`")
            .label("expected `{from: .., to: .., step: ..}` or `{values: [...]}`"));
    };
    let (a, b) = (number(&expect_scalar(from, "`from`")?)?, number(&expect_scalar(to, "`to`")?)?);
    let n = match (get("step"), get("steps")) {
        (Some(s), None) => {
            let st = expect_scalar(s, "`step`")?;
            let h = number(&st)?;
            let count = (b - a) / h;
            if h == 0.0 || !count.is_finite() || count < -1e-9 {
                return Err(Diagnostic::at(&st.span, format!("a step of {h} never gets from {a} to {b}"))
                    .label("expected a non-zero step with the sign of `to - from`: the range is empty"));
            }
            (count + 1e-9).floor() as usize + 1
        }
        (None, Some(s)) => {
            let st = expect_scalar(s, "`steps`")?;
            let n = number(&st)?;
            if n < 1.0 || n.fract() != 0.0 || n > 1e6 {
                return Err(Diagnostic::at(&st.span, "`steps` must be a whole number of points").label("expected a count such as 11"));
            }
            n as usize
        }
        _ => {
            return Err(
                Diagnostic::at(&range.span, "a range needs `step` or `steps` (not both)").label("expected `step: 0.05` or `steps: 11`")
            )
        }
    };
    if n > 1_000_000 {
        return Err(Diagnostic::at(&range.span, "more than a million points in one range").label("expected a coarser step"));
    }
    let scale = if relative {
        base.ok_or_else(|| {
            Diagnostic::at(&range.span, "`relative: true` needs a parameter with a value")
                .label("expected absolute values for a transform argument")
        })?
    } else {
        1.0
    };
    Ok((0..n)
        .map(|i| (PointValue::Number(scale * if n == 1 { a } else { a + (b - a) * i as f64 / (n - 1) as f64 }), range.span.clone()))
        .collect())
}

/// The netlist of one study point: the base, the point's values, the study's transforms.
pub fn apply_point(base: &Netlist, transforms: &[Transform], point: &Point) -> Result<Netlist, Diagnostic> {
    let mut netlist = base.clone();
    netlist.transforms = transforms.to_vec();
    for (path, value, span) in &point.values {
        let transform_arg = path.split_once('.').filter(|(_, arg)| RESECT_ARGS.contains(arg));
        if let Some((element, arg)) = transform_arg {
            if let Some(t) = netlist.transforms.iter_mut().find(|t| t.element() == element) {
                let tree = match value {
                    PointValue::Number(x) => Tree::Scalar(format!("{x:?}")),
                    PointValue::Name(s) => Tree::Scalar(s.clone()),
                };
                t.set_arg(arg, &tree, span)?;
                continue;
            }
        }
        match value {
            PointValue::Number(x) => netlist.set(path, Value::Number(*x), span)?,
            PointValue::Name(s) => {
                return Err(Diagnostic::at(span, format!("`{path}` needs a number, not `{s}`")).label("expected a number"))
            }
        }
    }
    // Surface value errors (negative resistance, bad resection) as input errors now.
    netlist.resolve()?;
    Ok(netlist)
}

/// One simulated point; [`PointResult::to_results`] is its entry in `results.json`.
#[derive(Clone, Debug)]
pub struct PointResult {
    /// Parameter path -> its value at this point.
    pub values: Named<PointValue>,
    /// The scenario's name (scenarios only).
    pub label: Option<String>,
    /// The point's metrics (of its final cycle; a transient: of the run); empty when it failed.
    pub metrics: Metrics,
    /// 100 (metric - baseline) / baseline, per metric, in %.
    pub change_pct: Metrics,
    /// `ok`, `warning` (an unphysical orbit; the reason is in `message`) or `failed`.
    pub status: String,
    /// Why the point failed or is suspect.
    pub message: Option<String>,
    /// The final cycle's waveforms, kept when the study varies one parameter and the point is
    /// not a scenario (for figures).
    pub waveforms: Option<Waveforms>,
    /// Cycles the point was integrated for (`None` when it failed).
    pub cycles: Option<u32>,
}

impl PointResult {
    /// The point as `results.json` records it (without waveforms).
    pub fn to_results(&self) -> circuitc_results::PointResult {
        circuitc_results::PointResult {
            values: self.values.clone(),
            label: self.label.clone(),
            metrics: Named(self.metrics.0.clone()),
            change_pct: Named(self.change_pct.0.clone()),
            status: self.status.clone(),
            message: self.message.clone(),
            cycles: self.cycles,
        }
    }
}

/// One points study's (or attribution's) results; [`StudyResult::to_results`] is its entry
/// in `results.json`.
#[derive(Clone, Debug)]
pub struct StudyResult {
    /// What the study is, as the results record it.
    pub kind: ResultsKind,
    /// The parameter paths the study varies (an attribution: its grid's two).
    pub parameters: Vec<String>,
    /// The study's `description:`.
    pub description: Option<String>,
    /// Every point, in the study's order; empty for an attribution.
    pub points: Vec<PointResult>,
    /// How many points failed.
    pub failed: usize,
    /// The attribution's result; `None` for points studies.
    pub attribution: Option<circuitc_results::Attribution>,
}

impl StudyResult {
    /// The study's entry in `results.json`.
    pub fn to_results(&self) -> StudyEntry {
        StudyEntry {
            kind: self.kind,
            parameters: self.parameters.clone(),
            description: self.description.clone(),
            points: self.points.iter().map(PointResult::to_results).collect(),
            failed: self.failed,
            attribution: self.attribution.clone(),
        }
    }
}

/// The unchanged circuit's run, which every point's change is measured against.
#[derive(Clone, Debug, Serialize)]
pub struct Baseline {
    /// The baseline's metrics (of its final cycle; a transient: of the run).
    pub metrics: Metrics,
    /// Cycles integrated for the baseline.
    pub cycles: u32,
    /// `None` for a transient (`simulation: duration`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    /// What makes the baseline suspect though it ran (a negative chamber volume).
    pub warnings: Vec<String>,
}

impl Baseline {
    /// The baseline as `results.json` records it.
    pub fn to_results(&self) -> circuitc_results::Baseline {
        circuitc_results::Baseline {
            metrics: Named(self.metrics.0.clone()),
            cycles: self.cycles,
            converged: self.converged,
            warnings: self.warnings.clone(),
        }
    }
}

/// What [`run_studies`] returns; its JSON (`--json`) is `{"baseline": .., "studies": ..}`,
/// and [`StudyReport::to_results`] the `results.json` document.
#[derive(Clone, Debug, Serialize)]
pub struct StudyReport {
    /// The unchanged circuit's run.
    pub baseline: Baseline,
    /// Study name -> its `results.json` entry, for the points and attribution studies, in the
    /// file's order.
    pub studies: Named<StudyEntry>,
    /// The same studies' full results (with waveforms), for figures and tables.
    #[serde(skip)]
    pub results: Vec<(String, StudyResult)>,
    /// The baseline's run itself (its waveforms and final state).
    #[serde(skip)]
    pub baseline_outcome: Option<Outcome>,
}

impl StudyReport {
    /// `results.json`, with the circuit's summary for figures.
    pub fn to_results(&self, model: Option<circuitc_results::ModelSummary>) -> StudyResults {
        StudyResults {
            schema_version: circuitc_results::SCHEMA_VERSION,
            baseline: self.baseline.to_results(),
            studies: self.studies.clone(),
            model,
        }
    }
}

fn change_pct(m: &Metrics, base: &Metrics) -> Metrics {
    Metrics(m.0.iter().filter_map(|(k, v)| base.get(k).map(|b| (k.clone(), 100.0 * (v - b) / b))).collect())
}

/// Run one netlist, reusing the worker's simulator.
fn simulate(slot: &mut Option<Simulator>, netlist: &Netlist, opts: &RunOptions, warm: Option<&[f64]>) -> Result<Outcome, String> {
    let resolved = netlist.resolve().map_err(|d| d.to_string())?;
    let system = System::compile(netlist, &resolved).map_err(|d| d.to_string())?;
    let n = system.len();
    match slot {
        Some(sim) => sim.replace(system, &resolved).map_err(|e| e.to_string())?,
        None => *slot = Some(Simulator::new(system, &resolved).map_err(|e| e.to_string())?),
    }
    let sim = slot.as_mut().expect("just set");
    // Start from the baseline's steady state when the state vector has the same shape:
    // it is the same periodic orbit's neighbourhood, so fewer cycles are needed.
    let y0 = warm.filter(|w| w.len() == n);
    let out = sim.run(opts, y0).map_err(|e| e.to_string())?;
    if out.unconverged() {
        return Err(format!("no periodic steady state after {} cycles (change {:.1e})", out.cycles, out.residual));
    }
    Ok(out)
}

/// One point of a points study, started from `warm` (an orbit of the same circuit): its
/// result and, when it ran, its end state.
fn run_point(
    slot: &mut Option<Simulator>,
    sf: &StudyFile,
    si: usize,
    point: &Point,
    opts: &RunOptions,
    baseline: &Metrics,
    warm: Option<&[f64]>,
) -> (PointResult, Option<Vec<f64>>) {
    let study = &sf.studies[si];
    let one_d = study.parameters.len() == 1 && point.label.is_none();
    let netlist = apply_point(&sf.netlist, &study.transforms, point).map_err(|d| d.to_string());
    let outcome = netlist.and_then(|n| simulate(slot, &n, &RunOptions { waveforms: one_d, whole_run: false, ..opts.clone() }, warm));
    let values = point.values.iter().map(|(k, v, _)| (k.clone(), v.clone())).collect();
    match outcome {
        // An unphysical orbit keeps its metrics, marked, with the reason.
        Ok(o) => (
            PointResult {
                values,
                label: point.label.clone(),
                change_pct: change_pct(&o.metrics, baseline),
                metrics: o.metrics,
                status: if o.warnings.is_empty() { "ok" } else { "warning" }.into(),
                message: (!o.warnings.is_empty()).then(|| o.warnings.join("; ")),
                waveforms: o.waveforms,
                cycles: Some(o.cycles),
            },
            Some(o.final_state),
        ),
        Err(e) => (
            PointResult {
                values,
                label: point.label.clone(),
                metrics: Metrics::default(),
                change_pct: Metrics::default(),
                status: "failed".into(),
                message: Some(e),
                waveforms: None,
                cycles: None,
            },
            None,
        ),
    }
}

/// Run every points study of a study file (batch studies are run by the caller).
pub fn run_studies(sf: &StudyFile, opts: &RunOptions, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<StudyReport, String> {
    let base_netlist = &sf.netlist;
    let mut slot = None;
    let baseline =
        simulate(&mut slot, base_netlist, &RunOptions { waveforms: true, ..opts.clone() }, None).map_err(|e| format!("baseline: {e}"))?;
    let warm = if opts.cycles.is_some() { None } else { Some(baseline.final_state.clone()) };
    let jobs: Vec<(usize, usize, &Point)> = sf
        .studies
        .iter()
        .enumerate()
        .filter_map(|(si, s)| if let StudyKind::Points(p) = &s.kind { Some((si, p)) } else { None })
        .flat_map(|(si, pts)| pts.iter().enumerate().map(move |(pi, p)| (si, pi, p)))
        .collect();
    let total = jobs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    // Warm starts (a run to steady state, not a fixed number of cycles): first the points
    // that start from the baseline's orbit, then those that start from a neighbour's.
    let anchor = |si: usize, pi: usize| warm.as_ref().and_then(|_| warm_anchor(sf.studies[si].line, pi));
    let needed: std::collections::BTreeSet<(usize, usize)> =
        jobs.iter().filter_map(|&(si, pi, _)| anchor(si, pi).map(|a| (si, a))).collect();
    let run_pass = |pass: &[&(usize, usize, &Point)],
                    states: &BTreeMap<(usize, usize), Vec<f64>>|
     -> Vec<(usize, usize, PointResult, Option<Vec<f64>>)> {
        pass.par_iter()
            .map_init(
                || None,
                |slot, &&(si, pi, point)| {
                    let from = anchor(si, pi).and_then(|a| states.get(&(si, a))).or(warm.as_ref());
                    let (r, end) = run_point(slot, sf, si, point, opts, &baseline.metrics, from.map(Vec::as_slice));
                    progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
                    (si, pi, r, end.filter(|_| needed.contains(&(si, pi))))
                },
            )
            .collect()
    };
    let (first, second): (Vec<_>, Vec<_>) = jobs.iter().partition(|&&(si, pi, _)| anchor(si, pi).is_none());
    let mut results = run_pass(&first, &BTreeMap::new());
    let states: BTreeMap<(usize, usize), Vec<f64>> =
        results.iter_mut().filter_map(|(si, pi, _, end)| end.take().map(|e| ((*si, *pi), e))).collect();
    results.extend(run_pass(&second, &states));
    results.sort_by_key(|&(si, pi, ..)| (si, pi));
    let mut by_study: Vec<Vec<PointResult>> = sf.studies.iter().map(|_| Vec::new()).collect();
    for (si, _, r, _) in results {
        by_study[si].push(r);
    }
    let mut out = Vec::new();
    for (si, s) in sf.studies.iter().enumerate() {
        let points = std::mem::take(&mut by_study[si]);
        match &s.kind {
            StudyKind::Points(_) => {
                let failed = points.iter().filter(|p| p.status == "failed").count();
                out.push((
                    s.name.value.clone(),
                    StudyResult {
                        kind: s.results_kind,
                        parameters: s.parameters.clone(),
                        description: s.description.clone(),
                        points,
                        failed,
                        attribution: None,
                    },
                ));
            }
            StudyKind::Attribution(spec) => {
                let grid = out.iter().find(|(n, _)| *n == spec.grid.value).map(|(_, r)| r);
                let value = grid.map(|g| attribution::attribute(spec, g));
                out.push((
                    s.name.value.clone(),
                    StudyResult {
                        kind: ResultsKind::Attribution,
                        parameters: grid.map(|g| g.parameters.clone()).unwrap_or_default(),
                        description: s.description.clone(),
                        points: Vec::new(),
                        failed: 0,
                        attribution: value,
                    },
                ));
            }
            StudyKind::Batch { .. } => {}
        }
    }
    let studies = out.iter().map(|(n, r)| (n.clone(), r.to_results())).collect();
    Ok(StudyReport {
        baseline: Baseline {
            metrics: baseline.metrics.clone(),
            cycles: baseline.cycles,
            converged: baseline.converged,
            warnings: baseline.warnings.clone(),
        },
        studies,
        results: out,
        baseline_outcome: Some(baseline),
    })
}
