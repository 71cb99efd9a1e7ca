//! The summaries of the batch studies (`sobol.json`, `search.json`, `local.json` in the
//! study's directory beside `manifest.json` and `chunks/`).

use crate::{nullable, Named};
use serde::{Deserialize, Serialize};

/// A batch study's summary file: `{"schema_version": 1, "study": NAME, "kind": "sobol" |
/// "search" | "local" | "fit", ...the kind's fields}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BatchResults {
    /// The schema version the file was written with ([`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The study's name in its study file (the directory's name, unless it was moved).
    pub study: String,
    /// The kind's analysis; its fields sit at the top level of the document beside `kind`.
    #[serde(flatten)]
    pub result: BatchResult,
}

/// A batch study's analysis, tagged by its kind.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BatchResult {
    /// A Sobol study's indices (`sobol.json`).
    Sobol(SobolResult),
    /// A search study's best rows (`search.json`).
    Search(SearchResult),
    /// A local study's sensitivities (`local.json`).
    Local(LocalResult),
    /// A calibration (`fit:`), in `fit.json`.
    Fit(crate::FitResult),
}

impl BatchResult {
    /// The summary's file name in the study's directory (`sobol.json`, ...).
    pub fn file_name(&self) -> &'static str {
        match self {
            BatchResult::Sobol(_) => "sobol.json",
            BatchResult::Search(_) => "search.json",
            BatchResult::Local(_) => "local.json",
            BatchResult::Fit(_) => "fit.json",
        }
    }

    /// The study kind this summary belongs to, as the points studies name theirs.
    pub fn kind(&self) -> crate::StudyKind {
        match self {
            BatchResult::Sobol(_) => crate::StudyKind::Sobol,
            BatchResult::Search(_) => crate::StudyKind::Search,
            BatchResult::Local(_) => crate::StudyKind::Local,
            BatchResult::Fit(_) => crate::StudyKind::Fit,
        }
    }
}

impl From<SobolResult> for BatchResult {
    fn from(r: SobolResult) -> Self {
        BatchResult::Sobol(r)
    }
}

impl From<SearchResult> for BatchResult {
    fn from(r: SearchResult) -> Self {
        BatchResult::Search(r)
    }
}

impl From<crate::FitResult> for BatchResult {
    fn from(r: crate::FitResult) -> Self {
        BatchResult::Fit(r)
    }
}

impl From<LocalResult> for BatchResult {
    fn from(r: LocalResult) -> Self {
        BatchResult::Local(r)
    }
}

/// The file names a batch study's summary can have, one per kind.
pub const BATCH_FILES: [&str; 4] = ["sobol.json", "search.json", "local.json", "fit.json"];

/// One parameter's indices for one metric. `S2[q]` is the second-order index of this
/// parameter with each later parameter `q` (the upper triangle), present with second order.
/// Undefined values (no usable group) are `null` in JSON, NaN here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamIndices {
    /// First-order index S1 (Saltelli 2010): the share of the metric's variance this parameter
    /// explains alone; dimensionless.
    #[serde(rename = "S1", deserialize_with = "nullable::f64")]
    pub s1: f64,
    /// Confidence half-width of `s1` (bootstrap, at the study's `conf_level`).
    #[serde(rename = "S1_conf", deserialize_with = "nullable::f64")]
    pub s1_conf: f64,
    /// Total index ST (Jansen): the share of variance this parameter takes part in, interactions
    /// included; dimensionless.
    #[serde(rename = "ST", deserialize_with = "nullable::f64")]
    pub st: f64,
    /// Confidence half-width of `st`.
    #[serde(rename = "ST_conf", deserialize_with = "nullable::f64")]
    pub st_conf: f64,
    /// Second-order indices with each later parameter (the upper triangle; see the type's doc).
    #[serde(rename = "S2", default, skip_serializing_if = "Option::is_none", deserialize_with = "some_named")]
    pub s2: Option<Named<f64>>,
    /// Confidence half-widths of `s2`.
    #[serde(rename = "S2_conf", default, skip_serializing_if = "Option::is_none", deserialize_with = "some_named")]
    pub s2_conf: Option<Named<f64>>,
}

fn some_named<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Named<f64>>, D::Error> {
    nullable::named(d).map(Some)
}

/// The indices from the first `base_samples` base samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceStep {
    /// How many base samples these indices use (N/8, N/4, N/2, N of the study's N).
    pub base_samples: u64,
    /// Groups left after excluding failed ones (equal to `base_samples` without failures).
    pub groups_used: u64,
    /// Parameter -> its indices from those groups.
    pub indices: Named<ParamIndices>,
}

/// A Sobol study's indices: `{"indices": {"<metric>": {"<parameter>": {"S1": .., "S1_conf":
/// .., "ST": .., "ST_conf": ..}}}, "convergence": {"<metric>": [{"base_samples": ..,
/// "groups_used": .., "indices": {..}}]}, "failed": n, ...}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolResult {
    /// Metric -> parameter -> indices, from all base samples left after exclusions.
    pub indices: Named<Named<ParamIndices>>,
    /// Metric -> the indices from growing prefixes of the base samples, to judge convergence.
    pub convergence: Named<Vec<ConvergenceStep>>,
    /// Failed rows of the batch.
    pub failed: u64,
    /// Base-sample groups excluded per metric (a group with a failed row).
    pub groups_excluded: Named<u64>,
    /// N, the base sample count of the Saltelli design.
    pub base_samples: u64,
    /// Whether the design has the `BA` rows and `S2` was computed.
    pub second_order: bool,
    /// Rows of the batch: `N (D + 2)`, or `N (2D + 2)` with second order, for D parameters.
    pub rows: u64,
    /// Bootstrap resamples behind each confidence half-width.
    pub num_resamples: usize,
    /// Confidence level of the half-widths (0.95 by default).
    pub conf_level: f64,
    /// Present when the study grew its base sample count until the intervals were narrow
    /// enough (`--until-ci`): the target and each stage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<Adaptive>,
}

/// An adaptive Sobol study: N doubled along one Sobol sequence (earlier rows reused) until
/// every S1 and ST interval half-width of the analysed metrics fell to `target`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adaptive {
    /// The half-width asked for (`S1_conf` and `ST_conf`, in index units).
    pub target: f64,
    /// Whether the last stage reached it (else N reached the study's `samples`).
    pub reached: bool,
    /// Every stage run, N doubling from the first.
    pub stages: Vec<AdaptiveStage>,
}

/// One stage of an adaptive study: N base samples and the widest intervals they gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveStage {
    /// N, the base samples analysed at this stage.
    pub base_samples: u64,
    /// Runs those base samples take: N (D + 2), or N (2D + 2) with second order.
    pub rows: u64,
    /// The widest S1 half-width over the analysed metrics and parameters (infinite, `null`
    /// in JSON, where an interval is undefined).
    #[serde(deserialize_with = "nullable::f64")]
    pub max_s1_conf: f64,
    /// The widest ST half-width, as `max_s1_conf`.
    #[serde(deserialize_with = "nullable::f64")]
    pub max_st_conf: f64,
    /// The metric and parameter of the widest interval.
    pub widest: String,
}

/// What a metric should be: a value, or anywhere in a range (inclusive).
/// In JSON a number or a two-element array `[lower, upper]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Goal {
    /// The metric must equal this value.
    Value(f64),
    /// The metric must lie in `[lower, upper]`; inside it contributes nothing to the objective.
    Range(f64, f64),
}

/// A search target: a metric, its goal and its weight in the objective.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// The metric's name, one of the evaluator's outputs (`LVEF`, `mPAP`).
    pub metric: String,
    /// What the metric should be.
    pub goal: Goal,
    /// Its weight w in the objective's sum (1 when absent).
    #[serde(default = "one")]
    pub weight: f64,
}

fn one() -> f64 {
    1.0
}

impl Target {
    /// A target of exactly `v` with weight 1.
    pub fn value(metric: &str, v: f64) -> Self {
        Target { metric: metric.into(), goal: Goal::Value(v), weight: 1.0 }
    }
    /// A target range `[lower, upper]` with weight 1.
    pub fn range(metric: &str, lower: f64, upper: f64) -> Self {
        Target { metric: metric.into(), goal: Goal::Range(lower, upper), weight: 1.0 }
    }
    /// The same target with weight `w`.
    pub fn weighted(mut self, w: f64) -> Self {
        self.weight = w;
        self
    }

    /// The signed error of `y`: `y - t` for a value, the distance outside a range (zero
    /// inside), divided by the target (or by the violated bound) when `relative`. A zero
    /// target or bound has no relative error; the absolute error is used there.
    pub fn error(&self, y: f64, relative: bool) -> f64 {
        let (diff, scale) = match self.goal {
            Goal::Value(t) => (y - t, t),
            Goal::Range(lo, _) if y < lo => (y - lo, lo),
            Goal::Range(_, hi) if y > hi => (y - hi, hi),
            Goal::Range(..) => return 0.0,
        };
        if relative && scale != 0.0 {
            diff / scale.abs()
        } else {
            diff
        }
    }
}

/// A ranked row of the batch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RankedRow {
    /// 1 is the best.
    pub rank: usize,
    /// The row's index in the batch plan.
    pub row: u64,
    /// Its objective; lower is better.
    #[serde(deserialize_with = "nullable::f64")]
    pub objective: f64,
    /// Parameter -> its value in this row (the parameters' internal units).
    #[serde(deserialize_with = "nullable::named")]
    pub inputs: Named<f64>,
    /// Metric -> its value in this row.
    #[serde(deserialize_with = "nullable::named")]
    pub outputs: Named<f64>,
}

/// A Nelder-Mead polish of one of the best rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefinedPoint {
    /// Rank of the row the polish started from.
    pub start_rank: usize,
    /// That row's index in the batch plan.
    pub start_row: u64,
    /// The starting row's objective.
    #[serde(deserialize_with = "nullable::f64")]
    pub start_objective: f64,
    /// The objective at the polished point (`inf` if every evaluation failed).
    #[serde(deserialize_with = "nullable::f64")]
    pub objective: f64,
    /// Parameter -> its value at the polished point, inside the search bounds.
    #[serde(deserialize_with = "nullable::named")]
    pub inputs: Named<f64>,
    /// Outputs at `inputs` (NaN if that evaluation failed).
    #[serde(deserialize_with = "nullable::named")]
    pub outputs: Named<f64>,
    /// Objective evaluations (model runs) the polish made.
    pub evals: usize,
    /// Whether Nelder-Mead met its tolerances rather than stopping at an evaluation or
    /// iteration limit.
    pub converged: bool,
}

/// A search's best rows against its targets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchResult {
    /// Rows of the batch.
    pub rows: u64,
    /// Rows whose model run failed (no outputs).
    pub failed: u64,
    /// Rows with a finite objective (the rest failed or gave a non-finite target metric).
    pub scored: u64,
    /// The targets the rows were scored against.
    pub targets: Vec<Target>,
    /// The best rows, best first (at most the study's `top_k`).
    pub top: Vec<RankedRow>,
    /// In the order of their starting rows' ranks.
    pub refined: Vec<RefinedPoint>,
}

/// One entry of a local study's full table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalEntry {
    /// The metric.
    pub metric: String,
    /// The perturbed parameter.
    pub parameter: String,
    /// `(dy/y) / (dx/x)`, dimensionless; NaN (`null`) where undefined.
    #[serde(deserialize_with = "nullable::f64")]
    pub sigma: f64,
    /// The metric at the baseline, and with the parameter stepped up (and down).
    #[serde(deserialize_with = "nullable::f64")]
    pub y0: f64,
    /// Metric at the baseline.
    #[serde(deserialize_with = "nullable::f64")]
    pub y_plus: f64,
    /// Metric with the parameter at `x (1 + h)`.
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "nullable::some_f64")]
    pub y_minus: Option<f64>,
}

/// A local study's sensitivities.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalResult {
    /// Metric with the parameter at `x (1 - h)`; central differences only.
    pub rel_step: f64,
    /// Relative step h of the perturbation (0.01 is +1 %).
    pub central: bool,
    /// Parameter -> its baseline value (internal units).
    pub baseline: Named<f64>,
    /// `sigma[metric][parameter]`; `null` where undefined (a zero baseline metric, a failed run).
    #[serde(deserialize_with = "nullable::named2")]
    pub sigma: Named<Named<f64>>,
    /// Every (metric, parameter) pair, metric-major.
    pub table: Vec<LocalEntry>,
    /// The `top_k` pairs by |sigma| (undefined ones excluded), largest first.
    pub top: Vec<LocalEntry>,
    /// Rows whose model run failed; their sigmas are `null`.
    pub failed: u64,
}
