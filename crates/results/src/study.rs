//! `results.json`: the points studies of a study file (sweeps, grids, scenarios) and the
//! attributions computed on their grids.

use crate::{nullable, ModelSummary, Named};
use serde::{Deserialize, Serialize};

/// `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyResults {
    /// The schema version the file was written with ([`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The circuit without any study's changes, which every `change_pct` is against.
    pub baseline: Baseline,
    /// Study name -> its results, in the study file's order.
    pub studies: Named<StudyEntry>,
    /// The circuit's name, period, waveform columns and roles, for figures and the report.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelSummary>,
}

/// The study file's circuit without any study's changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// Metric name -> value at the baseline (units as in [`crate::RunResults::metrics`]).
    #[serde(deserialize_with = "nullable::named")]
    pub metrics: Named<f64>,
    /// Cycles integrated for the baseline.
    pub cycles: u32,
    /// `None` for a transient (`simulation: duration`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    /// What makes the baseline suspect though it ran (a negative chamber volume).
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// What a study is; figures and tables are chosen by this, never by the study's name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyKind {
    /// One parameter over a range (`sweep:`).
    Sweep,
    /// Every combination of several parameters' ranges (`grid:`).
    Grid,
    /// Named sets of values (`scenarios:`); every point has a label.
    Scenarios,
    /// Observed changes attributed to mechanisms on a grid study (`attribution:`).
    Attribution,
    /// A Sobol study (`sobol.json`). The batch kinds' results are [`crate::BatchResults`], in
    /// the study's own directory.
    Sobol,
    /// A search study (`search.json`).
    Search,
    /// A local sensitivity study (`local.json`).
    Local,
    /// Calibration to measurements (`fit:`), [`crate::FitResult`].
    Fit,
}

impl StudyKind {
    /// The name the study file and the JSON use (`sweep`, `sobol`, ...).
    pub fn name(self) -> &'static str {
        match self {
            StudyKind::Sweep => "sweep",
            StudyKind::Grid => "grid",
            StudyKind::Scenarios => "scenarios",
            StudyKind::Attribution => "attribution",
            StudyKind::Sobol => "sobol",
            StudyKind::Search => "search",
            StudyKind::Local => "local",
            StudyKind::Fit => "fit",
        }
    }
}

/// One study of `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyEntry {
    /// What the study is: sweep, grid, scenarios or attribution.
    pub kind: StudyKind,
    /// The varied parameter paths (for an attribution, its grid's).
    pub parameters: Vec<String>,
    /// The study's `description:` in the study file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The simulated points, in the study's order (for a grid, the first parameter varies
    /// slowest).
    #[serde(default)]
    pub points: Vec<PointResult>,
    /// Points whose run failed.
    #[serde(default)]
    pub failed: usize,
    /// The fit, for an attribution study (its `points` are empty; they are the grid's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attribution: Option<Attribution>,
}

/// A value a study point gives a path: a number (internal units) or a name (a lobe).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PointValue {
    /// A number, in the parameter's internal unit (mmHg, ml, s and their combinations).
    Number(f64),
    /// A name, for a parameter whose values are names (a resection's lobe).
    Name(String),
}

impl PointValue {
    /// The number, or `None` for a name.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            PointValue::Number(x) => Some(*x),
            PointValue::Name(_) => None,
        }
    }
}

/// One simulated point of a study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// Parameter path -> its value at this point.
    pub values: Named<PointValue>,
    /// The scenario's name (scenarios only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Metric name -> its value at this point.
    #[serde(deserialize_with = "nullable::named")]
    pub metrics: Named<f64>,
    /// 100 (metric - baseline) / baseline, per metric.
    #[serde(deserialize_with = "nullable::named")]
    pub change_pct: Named<f64>,
    /// `ok`, `warning` (an unphysical orbit; the reason is in `message`) or `failed`.
    pub status: String,
    /// Why the point failed or is suspect.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// Cycles the point was integrated for (absent when it failed before running).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles: Option<u32>,
}

impl PointResult {
    /// The point's metrics can be used (`ok`; `warning` points are shown but marked).
    pub fn ok(&self) -> bool {
        self.status == "ok"
    }
}

/// The attribution of observed changes (% against baseline, with SDs) to the two
/// parameters of a grid study: a chi-squared objective over the grid per cohort.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Attribution {
    /// The grid study it was computed on.
    pub grid: String,
    /// The objective's rise above its minimum that bounds the 95 % region (two parameters).
    pub delta_chi2: f64,
    /// Cohort name -> its fit, sorted by name.
    pub cohorts: Named<Cohort>,
}

/// One cohort's fit, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Cohort {
    /// The cohort was fitted.
    Fit(Box<CohortFit>),
    /// No grid point has all the cohort's metrics.
    Error {
        /// Why there is no fit, in words.
        error: String,
    },
}

/// A grid axis: a parameter path and its sorted distinct values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// The parameter path.
    pub name: String,
    /// Its values on the grid, ascending.
    pub values: Vec<f64>,
}

/// The grid point with the smallest objective.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestFit {
    /// Its value of the x-axis parameter.
    pub x: f64,
    /// Its value of the y-axis parameter.
    pub y: f64,
    /// The objective there: `sum ((model - observed) / sd)^2` over the cohort's metrics.
    pub objective: f64,
}

/// A metric's observed change, its SD and the model's change at the best fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitEntry {
    /// The observed change, % against baseline.
    pub observed: f64,
    /// The observed change's standard deviation, %.
    pub sd: f64,
    /// The model's change at the best fit, %; `None` when the best point lacks the metric.
    pub model: Option<f64>,
}

/// One cohort's fit over the grid: the objective at every point, its minimum, the 95 %
/// region and the model's changes there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CohortFit {
    /// The cohort's `description:` in the study file.
    #[serde(default)]
    pub description: Option<String>,
    /// The grid's first parameter (the objective's columns).
    pub x: Axis,
    /// The grid's second parameter (the objective's rows).
    pub y: Axis,
    /// `objective[row of y][column of x]`; `null` where the point failed.
    pub objective: Vec<Vec<Option<f64>>>,
    /// The grid point with the smallest objective.
    pub best: BestFit,
    /// The grid points `(x, y)` inside the 95 % region.
    pub region: Vec<[f64; 2]>,
    /// Parameter -> `[lowest, highest]` value inside the region.
    pub region_range: Named<[f64; 2]>,
    /// Metric -> observed and fitted change at the best point.
    pub fit: Named<FitEntry>,
    /// The region touches the grid's edge: the grid may cut it short.
    pub on_edge: bool,
}
