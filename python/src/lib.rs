//! The native half of the `circuitc` Python package (`circuitc._native`): loading, one run,
//! many runs in parallel, studies. It calls the library crates exactly as the command line
//! does (circuitc-input to read a file, circuitc-analysis to simulate and run studies); the
//! Python half (python/circuitc/__init__.py) turns what it returns into dicts, NumPy arrays
//! and DataFrames.
//!
//! Every long call releases the GIL (`Python::allow_threads`): a notebook's other threads
//! keep running while circuits are integrated.

use circuitc_analysis::batch::{self as study_batch, BatchOutcome, CircuitEvaluator, CircuitModel, Failure, SolverOverride};
use circuitc_analysis::study::{run_studies, StudyFile, StudyKind};
use circuitc_analysis::{RunOptions, SetupError, Simulator};
use circuitc_batch::{BatchPlan, Evaluator, RunConfig, WarmFrom};
use circuitc_compile::System;
use circuitc_input::Input;
use circuitc_model::Netlist;
use circuitc_syntax::{Diagnostic, Diagnostics, SourceFile, Span, Spanned};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

pyo3::create_exception!(
    _native,
    CircuitError,
    PyException,
    "Bad input or a failed run: the message is the command line's (file:line:column, what was expected, a suggestion); `locations` lists (file, line, column) of every place it points at."
);

/// The command line's message for a failure, as a `CircuitError` with its locations.
fn py_error(py: Python<'_>, f: Failure) -> PyErr {
    let (message, locations) = match f {
        Failure::Input(d) => (d.to_string(), locations(&d)),
        Failure::Run(m) => (format!("error: {m}"), Vec::new()),
    };
    let err = CircuitError::new_err(message);
    let _ = err.value(py).setattr("locations", locations);
    err
}

fn input_error(py: Python<'_>, d: impl Into<Diagnostics>) -> PyErr {
    py_error(py, Failure::Input(d.into()))
}

fn locations(d: &Diagnostics) -> Vec<(String, usize, usize)> {
    d.0.iter()
        .filter_map(|d| d.span.as_ref())
        .map(|s| {
            let (line, col) = s.line_col();
            (s.file.name.clone(), line, col)
        })
        .collect()
}

fn setup_failure(e: SetupError) -> Failure {
    match e {
        SetupError::Input(d) => Failure::Input(d),
        SetupError::Run(r) => Failure::Run(r.to_string()),
    }
}

/// A loaded circuit (a study file's own circuit when a study file was loaded).
#[pyclass(module = "circuitc._native", frozen)]
struct Model {
    netlist: Netlist,
    /// Where the circuit came from (the path, or the name given to a text).
    source: String,
    /// The model's metric names, from a baseline run made the first time they are needed.
    metric_names: OnceLock<Vec<String>>,
}

/// What one run returns, before it is turned into Python objects (with the GIL).
struct RunOut {
    outcome: circuitc_analysis::Outcome,
    elapsed_s: f64,
    /// Which waveform columns are each chamber's volume and pressure, the roles, the period
    /// (metrics.json's `model`), as JSON.
    model: String,
}

impl Model {
    /// The netlist with `name=value` overrides, each as `--set` reads it.
    fn with_sets(&self, sets: &[String]) -> Result<Netlist, Failure> {
        let mut n = self.netlist.clone();
        for s in sets {
            n.set_from_arg(s)?;
        }
        Ok(n)
    }

    fn run_native(&self, sets: &[String], cycles: Option<u32>, waveforms: bool) -> Result<RunOut, Failure> {
        let netlist = self.with_sets(sets)?;
        let (mut sim, _) = Simulator::from_netlist(&netlist).map_err(setup_failure)?;
        let opts = RunOptions { cycles, waveforms, whole_run: false };
        let started = std::time::Instant::now();
        let outcome = sim.run(&opts, None).map_err(|e| Failure::Run(e.to_string()))?;
        let elapsed_s = started.elapsed().as_secs_f64();
        let model = serde_json::to_string(&sim.model_info(&netlist.name)).unwrap_or_default();
        Ok(RunOut { outcome, elapsed_s, model })
    }

    fn metric_names(&self) -> Result<&Vec<String>, Failure> {
        if let Some(m) = self.metric_names.get() {
            return Ok(m);
        }
        let out = self.run_native(&[], None, false)?;
        Ok(self.metric_names.get_or_init(|| out.outcome.metrics.names().map(str::to_string).collect()))
    }

    /// The metrics `evaluate` reports: those asked for (each one the model has), or all.
    fn outputs(&self, metrics: Option<Vec<String>>) -> Result<Vec<String>, Failure> {
        let known = self.metric_names()?;
        let Some(wanted) = metrics else { return Ok(known.clone()) };
        let file = SourceFile::new("<metrics>", wanted.join(", "));
        let mut at = 0;
        for m in &wanted {
            if !known.contains(m) {
                return Err(Diagnostic::at(&Span::new(&file, at, at + m.len()), format!("unknown metric `{m}`"))
                    .label(format!("expected one of the model's metrics: {}", known.join(", ")))
                    .suggest(m, known.iter().map(String::as_str))
                    .into());
            }
            at += m.len() + 2;
        }
        Ok(wanted)
    }
}

#[pymethods]
impl Model {
    /// The circuit's name.
    #[getter]
    fn name(&self) -> String {
        self.netlist.name.clone()
    }

    /// Where the circuit was read from.
    #[getter]
    fn source(&self) -> String {
        self.source.clone()
    }

    /// Every settable parameter as (path, value, unit): globals (`T`) and element parameters
    /// (`RV.Emax`), with the values as written (before the circuit's transforms).
    fn parameters(&self, py: Python<'_>) -> PyResult<Vec<(String, f64, String)>> {
        let mut plain = self.netlist.clone();
        plain.transforms.clear();
        let resolved = plain.resolve().map_err(|d| input_error(py, d))?;
        let globals = plain.global_values().map_err(|d| input_error(py, d))?;
        let mut out = Vec::new();
        for path in self.netlist.parameter_paths() {
            if let Some((_, v, unit)) = globals.iter().find(|(n, _, _)| *n == path) {
                out.push((path, *v, unit.clone()));
                continue;
            }
            let Some((element, param)) = path.split_once('.') else { continue };
            let Some(el) = self.netlist.element(element) else { continue };
            let Some(i) = el.kind.param_index(param) else { continue };
            let unit = el.kind.params[i].dim.to_string();
            let unit = if unit == "1" { String::new() } else { unit };
            let v = resolved.elements.iter().find(|e| e.name == element).map_or(f64::NAN, |e| e.values[i]);
            out.push((path, v, unit));
        }
        Ok(out)
    }

    /// The state vector: (name, initial value) per state, in the solver's order.
    fn states(&self, py: Python<'_>) -> PyResult<Vec<(String, f64)>> {
        let resolved = self.netlist.resolve().map_err(|d| input_error(py, d))?;
        let system = System::compile(&self.netlist, &resolved).map_err(|d| input_error(py, d))?;
        Ok(system.state_names.iter().cloned().zip(system.y0.iter().copied()).collect())
    }

    /// One run with `sets` (`"path=value"` each) and an optional fixed cycle count: a dict
    /// of the outcome, with the final cycle's waveforms as little-endian f64 bytes.
    #[pyo3(signature = (sets, cycles=None, waveforms=true))]
    fn run<'py>(&self, py: Python<'py>, sets: Vec<String>, cycles: Option<u32>, waveforms: bool) -> PyResult<Bound<'py, PyDict>> {
        let out = py.allow_threads(|| self.run_native(&sets, cycles, waveforms)).map_err(|f| py_error(py, f))?;
        let o = &out.outcome;
        let d = PyDict::new(py);
        d.set_item("metrics", o.metrics.0.clone())?;
        let units: Vec<(String, &str)> = o.metrics.names().map(|m| (m.to_string(), circuitc_analysis::metrics::unit_of(m))).collect();
        d.set_item("units", units)?;
        d.set_item("cycles", o.cycles)?;
        d.set_item("converged", o.converged)?;
        d.set_item("unconverged", o.unconverged())?;
        d.set_item("residual", o.residual)?;
        d.set_item("mode", serde_json::to_value(o.mode).ok().and_then(|v| v.as_str().map(str::to_string)))?;
        d.set_item("warnings", o.warnings.clone())?;
        let solver = PyDict::new(py);
        solver.set_item("steps", o.solver.steps)?;
        solver.set_item("rhs_evals", o.solver.rhs_evals)?;
        solver.set_item("jac_evals", o.solver.jac_evals)?;
        solver.set_item("elapsed_s", out.elapsed_s)?;
        d.set_item("solver", solver)?;
        d.set_item("model", &out.model)?;
        if let Some(w) = &o.waveforms {
            // The final cycle only, as the CLI's waveforms.csv.
            let rows: Vec<&Vec<f64>> = w.rows.iter().filter(|r| r[0] >= o.final_cycle_start - 1e-12).collect();
            let bytes: Vec<u8> = rows.iter().flat_map(|r| r.iter().flat_map(|v| v.to_le_bytes())).collect();
            d.set_item("columns", w.columns.clone())?;
            d.set_item("rows", rows.len())?;
            d.set_item("data", PyBytes::new(py, &bytes))?;
        }
        Ok(d)
    }

    /// Runs every row of `x` (n rows of `len(names)` little-endian f64 values) in parallel,
    /// with the GIL released: (n x m values as bytes, the m metric names, one message per
    /// row, None where the row succeeded). Each row is what the batch engine runs for one
    /// sample (`CircuitEvaluator`): a failed, unconverged or unphysical run is a message.
    /// `warm_from[i]` (one per row, or none at all) is the row whose end state row i starts
    /// from, -1 for a cold start; as in the batch engine, only cold rows can be started from,
    /// so every row's result depends on the rows' values alone, not on the thread count.
    #[pyo3(signature = (names, x, metrics=None, cycles=None, threads=None, sets=Vec::new(), warm_from=None))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        names: Vec<String>,
        x: &[u8],
        metrics: Option<Vec<String>>,
        cycles: Option<u32>,
        threads: Option<usize>,
        sets: Vec<String>,
        warm_from: Option<Vec<i64>>,
    ) -> PyResult<(Bound<'py, PyBytes>, Vec<String>, Vec<Option<String>>)> {
        let k = names.len();
        if k == 0 {
            return Err(input_error(py, Diagnostic::new("evaluate needs at least one parameter name")));
        }
        let values: Vec<f64> = x.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect();
        if x.len() % 8 != 0 || values.len() % k != 0 {
            return Err(input_error(
                py,
                Diagnostic::new(format!("X holds {} values, not a whole number of rows of {k}", values.len()))
                    .label("expected an (n, k) array with one column per name"),
            ));
        }
        let n = values.len() / k;
        let anchors = warm_anchors(warm_from, n).map_err(|d| input_error(py, d))?;
        // `sets` apply to every row (solver settings, fixed parameters), as a study's do.
        let base = self.with_sets(&sets).map_err(|f| py_error(py, f))?;
        let params = params(&base, &names).map_err(|d| input_error(py, d))?;
        let outputs = py.allow_threads(|| self.outputs(metrics)).map_err(|f| py_error(py, f))?;
        let m = outputs.len();
        let opts = RunOptions { cycles, waveforms: false, whole_run: false };
        let model = Arc::new(CircuitModel::new(base, params, outputs.clone(), opts, SolverOverride::default(), None));
        // The batch engine's rows, in memory: its warm starts, evaluator reuse and panic guard.
        let values = Arc::new(values);
        let warm_from: Option<WarmFrom> =
            anchors.iter().any(Option::is_some).then(|| Arc::new(move |r: u64| anchors[r as usize].map(|a| a as u64)) as WarmFrom);
        let plan = BatchPlan {
            study: "evaluate".into(),
            fingerprint: String::new(),
            input_names: names.clone(),
            rows: n as u64,
            inputs: Arc::new(move |r, x| x.copy_from_slice(&values[r as usize * k..(r as usize + 1) * k])),
            warm_from,
        };
        let make = || Box::new(CircuitEvaluator::new(model.clone())) as Box<dyn Evaluator>;
        let rows: Vec<Result<Vec<f64>, String>> = py
            .allow_threads(|| {
                let work = || circuitc_batch::evaluate_rows(&plan, &make).map_err(|e| e.to_string());
                match threads {
                    Some(t) => rayon::ThreadPoolBuilder::new()
                        .num_threads(t.max(1))
                        .build()
                        .map_err(|e| format!("cannot start {t} threads: {e}"))
                        .and_then(|p| p.install(work)),
                    None => work(),
                }
            })
            .map_err(|e| CircuitError::new_err(format!("error: {e}")))?;
        let mut out: Vec<u8> = Vec::with_capacity(rows.len() * m * 8);
        let mut messages = Vec::with_capacity(rows.len());
        for r in rows {
            match r {
                Ok(v) => {
                    out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
                    messages.push(None);
                }
                Err(e) => {
                    out.extend(std::iter::repeat_n(f64::NAN.to_le_bytes(), m).flatten());
                    messages.push(Some(e));
                }
            }
        }
        Ok((PyBytes::new(py, &out), outputs, messages))
    }
}

/// Checks `warm_from` (one entry per row: -1, or a row that itself starts cold) and turns
/// it into anchors; `None` runs every row cold.
fn warm_anchors(warm_from: Option<Vec<i64>>, n: usize) -> Result<Vec<Option<usize>>, Diagnostic> {
    let Some(w) = warm_from else { return Ok(vec![None; n]) };
    if w.len() != n {
        return Err(
            Diagnostic::new(format!("warm_from has {} entries for {n} rows", w.len())).label("expected one row index (or -1) per row of X")
        );
    }
    let anchor = |v: i64| (v >= 0).then_some(v as usize);
    for (i, &v) in w.iter().enumerate() {
        match anchor(v) {
            _ if v < -1 => return Err(Diagnostic::new(format!("warm_from[{i}] = {v}")).label("expected -1 (a cold start) or a row index")),
            Some(a) if a >= n => {
                return Err(
                    Diagnostic::new(format!("warm_from[{i}] = {a}, but X has {n} rows")).label("expected a row index below the row count")
                )
            }
            Some(a) if w[a] != -1 => {
                return Err(Diagnostic::new(format!("warm_from[{i}] = {a}, a row that itself starts warm (from row {})", w[a]))
                    .label("expected a row that starts cold (warm_from -1): starts are one level deep"))
            }
            _ => {}
        }
    }
    Ok(w.into_iter().enumerate().map(|(i, v)| anchor(v).filter(|&a| a != i)).collect())
}

/// `names` as batch parameters of `netlist`, each located in a one-line text of the names
/// (so an unknown one is underlined among them, with the known paths suggested).
fn params(netlist: &Netlist, names: &[String]) -> Result<Vec<study_batch::Param>, Diagnostic> {
    let text = names.join(", ");
    let file = SourceFile::new("<names>", text);
    let mut at = 0;
    let mut params = Vec::with_capacity(names.len());
    for name in names {
        let path = Spanned { value: name.clone(), span: Span::new(&file, at, at + name.len()) };
        if let Some(first) = params.iter().position(|p: &study_batch::Param| &p.path.value == name) {
            return Err(Diagnostic::at(&path.span, format!("parameter `{name}` appears twice"))
                .label("each column of X is one parameter")
                .related(&params[first].path.span, "first named here"));
        }
        params.push(study_batch::parameter(netlist, &netlist.transforms, &path)?);
        at += name.len() + 2;
    }
    Ok(params)
}

/// Loads a circuit or study file (`is_path`), or a circuit given as text named `name` (its
/// extension, `.cir` or not, says the language).
#[pyfunction]
#[pyo3(signature = (source, is_path, name=None))]
fn load(py: Python<'_>, source: &str, is_path: bool, name: Option<&str>) -> PyResult<Model> {
    let (input, from) = py
        .allow_threads(|| {
            if is_path {
                Input::load(Path::new(source), &[], false).map(|i| (i, source.to_string()))
            } else {
                let name = name.unwrap_or("<string>.yaml");
                Input::from_text(name, source, &[], false).map(|i| (i, name.to_string()))
            }
        })
        .map_err(|f| py_error(py, f))?;
    let netlist = match input {
        Input::Circuit(n) => n,
        Input::Study(s) => s.netlist,
    };
    Ok(Model { netlist, source: from, metric_names: OnceLock::new() })
}

/// Runs a study file's studies as `circuitc run FILE [--study NAME] [--samples N]` does:
/// ("points", the results.json document) for sweeps, grids, scenarios and attributions, or
/// (kind, the summary file's document as `--json` prints it) for a batch study, whose files go
/// to `out/<study>/`.
#[pyfunction]
#[pyo3(signature = (path, out, study=None, samples=None, cycles=None, threads=None))]
fn run_study(
    py: Python<'_>,
    path: &str,
    out: &str,
    study: Option<&str>,
    samples: Option<u64>,
    cycles: Option<u32>,
    threads: Option<usize>,
) -> PyResult<(String, String)> {
    py.allow_threads(|| study_native(Path::new(path), Path::new(out), study, samples, cycles, threads)).map_err(|f| py_error(py, f))
}

fn study_native(
    path: &Path,
    out: &Path,
    selected: Option<&str>,
    samples: Option<u64>,
    cycles: Option<u32>,
    threads: Option<usize>,
) -> Result<(String, String), Failure> {
    let sf = match Input::load(path, &[], false)? {
        Input::Study(s) => s,
        Input::Circuit(_) => {
            return Err(Diagnostic::new(format!("`{}` is a circuit file, not a study file", path.display()))
                .label("expected a file with `studies:` (or `.cir` `study` statements); run a circuit with `circuitc.load(path).run()`")
                .into())
        }
    };
    let Some(name) = selected else {
        if samples.is_some() {
            return Err(Diagnostic::new("`samples` applies to a batch study; select one with `study=NAME`").into());
        }
        return points(&sf, cycles);
    };
    let Some(study) = sf.studies.iter().find(|s| s.name.value == name) else {
        let names: Vec<&str> = sf.studies.iter().map(|s| s.name.value.as_str()).collect();
        return Err(Diagnostic::new(format!("`{name}` is not a study of {}", sf.file.name))
            .label(format!("expected one of: {}", names.join(", ")))
            .suggest(name, names.iter().copied())
            .into());
    };
    let StudyKind::Batch { batch, .. } = &study.kind else {
        if samples.is_some() {
            return Err(Diagnostic::at(&study.name.span, format!("`{name}` is not a batch study; `samples` does not apply")).into());
        }
        return points(&sf.only(name), cycles);
    };
    let mut batch = (**batch).clone();
    if let Some(n) = samples {
        batch.settings.set_samples(n, &study.name)?;
    }
    let mut cfg = RunConfig::new(PathBuf::from(out).join(name));
    cfg.threads = threads;
    let fingerprint = |sim: &str, warm: bool| study_batch::model_fingerprint(&sf, study, cycles, &[], sim, warm);
    let args = study_batch::RunArgs { cycles, until_ci: None, cfg, fingerprint: &fingerprint, on_start: &|_| {} };
    // The summary file's document, as `circuitc run --json` prints it.
    let (kind, doc) = match study_batch::run(&sf, study, &batch, &args)? {
        BatchOutcome::Sobol(r, _) => ("sobol", r.document(name)),
        BatchOutcome::Search(r) => ("search", r.document(name)),
        BatchOutcome::Local(r) => ("local", r.document(name)),
        BatchOutcome::Fit(r, _) => ("fit", r.document(name)),
    };
    Ok((kind.into(), doc.to_string()))
}

/// The points studies of `sf`, as results.json (the results schema).
fn points(sf: &StudyFile, cycles: Option<u32>) -> Result<(String, String), Failure> {
    let opts = RunOptions { cycles, waveforms: false, whole_run: false };
    let report = run_studies(sf, &opts, &|_, _| {}).map_err(Failure::Run)?;
    let model = match &report.baseline_outcome {
        Some(_) => Simulator::from_netlist(&sf.netlist).ok().map(|(s, _)| s.model_info(&sf.netlist.name)),
        None => None,
    };
    let doc = serde_json::to_string(&report.to_results(model)).map_err(|e| Failure::Run(format!("cannot write the results: {e}")))?;
    Ok(("points".into(), doc))
}

/// Every row of a complete batch directory (`OUT/<study>/`, its Parquet chunks): the column
/// names (`row`, the inputs, the outputs, the diagnostics `cycles`, `steps`, `residual` where
/// the directory records them), their values as little-endian f64 bytes (row-major),
/// the row count, and the failed rows as (row, message).
#[pyfunction]
fn read_batch<'py>(py: Python<'py>, dir: &str) -> PyResult<(Vec<String>, Bound<'py, PyBytes>, usize, Vec<(u64, String)>)> {
    let read = || -> Result<_, circuitc_batch::BatchError> {
        let dir = Path::new(dir);
        let m = circuitc_batch::read_manifest(dir)?;
        let mut names = vec!["row".to_string()];
        names.extend(m.input_names.iter().cloned());
        names.extend(m.output_names.iter().cloned());
        names.extend(m.diagnostic_names.iter().cloned());
        let columns = names.iter().map(|n| circuitc_batch::read_column(dir, n)).collect::<Result<Vec<_>, _>>()?;
        let status = circuitc_batch::read_status(dir)?;
        Ok((names, columns, status))
    };
    let (names, columns, status) = py.allow_threads(read).map_err(|e| py_error(py, Failure::from(e)))?;
    let rows = columns.first().map_or(0, Vec::len);
    let mut bytes = Vec::with_capacity(rows * columns.len() * 8);
    for r in 0..rows {
        for c in &columns {
            bytes.extend(c[r].to_le_bytes());
        }
    }
    let failed = status.failed.into_iter().map(|f| (f.row, f.message)).collect();
    Ok((names, PyBytes::new(py, &bytes), rows, failed))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("CircuitError", m.py().get_type::<CircuitError>())?;
    m.add_class::<Model>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    m.add_function(wrap_pyfunction!(read_batch, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
