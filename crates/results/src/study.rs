//! `results.json`: the points studies of a study file (sweeps, grids, scenarios) and the
//! attributions computed on their grids.

use crate::{nullable, ModelSummary, Named};
use serde::{Deserialize, Serialize};

/// `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyResults {
    pub schema_version: u32,
    pub baseline: Baseline,
    /// Study name -> its results, in the study file's order.
    pub studies: Named<StudyEntry>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelSummary>,
}

/// The study file's circuit without any study's changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    #[serde(deserialize_with = "nullable::named")]
    pub metrics: Named<f64>,
    pub cycles: u32,
    /// `None` for a transient (`simulation: duration`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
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
    /// Batch studies (their results are [`crate::BatchResults`], in their own directory).
    Sobol,
    Search,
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
    pub kind: StudyKind,
    /// The varied parameter paths (for an attribution, its grid's).
    pub parameters: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(default)]
    pub points: Vec<PointResult>,
    #[serde(default)]
    pub failed: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attribution: Option<Attribution>,
}

/// A value a study point gives a path: a number (internal units) or a name (a lobe).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PointValue {
    Number(f64),
    Name(String),
}

impl PointValue {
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
    #[serde(deserialize_with = "nullable::named")]
    pub metrics: Named<f64>,
    /// 100 (metric - baseline) / baseline, per metric.
    #[serde(deserialize_with = "nullable::named")]
    pub change_pct: Named<f64>,
    /// `ok`, `warning` (an unphysical orbit; the reason is in `message`) or `failed`.
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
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
    pub cohorts: Named<Cohort>,
}

/// One cohort's fit, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Cohort {
    Fit(Box<CohortFit>),
    Error { error: String },
}

/// A grid axis: a parameter path and its sorted distinct values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    pub name: String,
    pub values: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestFit {
    pub x: f64,
    pub y: f64,
    pub objective: f64,
}

/// A metric's observed change, its SD and the model's change at the best fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitEntry {
    pub observed: f64,
    pub sd: f64,
    pub model: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CohortFit {
    #[serde(default)]
    pub description: Option<String>,
    pub x: Axis,
    pub y: Axis,
    /// `objective[row of y][column of x]`; `null` where the point failed.
    pub objective: Vec<Vec<Option<f64>>>,
    pub best: BestFit,
    /// The grid points `(x, y)` inside the 95 % region.
    pub region: Vec<[f64; 2]>,
    /// Parameter -> `[lowest, highest]` value inside the region.
    pub region_range: Named<[f64; 2]>,
    pub fit: Named<FitEntry>,
    /// The region touches the grid's edge: the grid may cut it short.
    pub on_edge: bool,
}
