//! The summaries of the batch studies (`sobol.json`, `search.json`, `local.json` in the
//! study's directory beside `manifest.json` and `chunks/`).

use crate::{nullable, Named};
use serde::{Deserialize, Serialize};

/// A batch study's summary file: `{"schema_version": 1, "study": NAME, "kind": "sobol" |
/// "search" | "local" | "fit", ...the kind's fields}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BatchResults {
    pub schema_version: u32,
    /// The study's name in its study file (the directory's name, unless it was moved).
    pub study: String,
    #[serde(flatten)]
    pub result: BatchResult,
}

/// A batch study's analysis, tagged by its kind.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BatchResult {
    Sobol(SobolResult),
    Search(SearchResult),
    Local(LocalResult),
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

    pub fn kind(&self) -> crate::StudyKind {
        match self {
            BatchResult::Sobol(_) => crate::StudyKind::Sobol,
            BatchResult::Search(_) => crate::StudyKind::Search,
            BatchResult::Local(_) => crate::StudyKind::Local,
            BatchResult::Fit(_) => crate::StudyKind::Fit,
        }
    }
}

/// The file names a batch study's summary can have, one per kind.
pub const BATCH_FILES: [&str; 4] = ["sobol.json", "search.json", "local.json", "fit.json"];

/// One parameter's indices for one metric. `S2[q]` is the second-order index of this
/// parameter with each later parameter `q` (the upper triangle), present with second order.
/// Undefined values (no usable group) are `null` in JSON, NaN here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamIndices {
    #[serde(rename = "S1", deserialize_with = "nullable::f64")]
    pub s1: f64,
    #[serde(rename = "S1_conf", deserialize_with = "nullable::f64")]
    pub s1_conf: f64,
    #[serde(rename = "ST", deserialize_with = "nullable::f64")]
    pub st: f64,
    #[serde(rename = "ST_conf", deserialize_with = "nullable::f64")]
    pub st_conf: f64,
    #[serde(rename = "S2", default, skip_serializing_if = "Option::is_none", deserialize_with = "some_named")]
    pub s2: Option<Named<f64>>,
    #[serde(rename = "S2_conf", default, skip_serializing_if = "Option::is_none", deserialize_with = "some_named")]
    pub s2_conf: Option<Named<f64>>,
}

fn some_named<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Named<f64>>, D::Error> {
    nullable::named(d).map(Some)
}

/// The indices from the first `base_samples` base samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceStep {
    pub base_samples: u64,
    /// Groups left after excluding failed ones (equal to `base_samples` without failures).
    pub groups_used: u64,
    pub indices: Named<ParamIndices>,
}

/// A Sobol study's indices: `{"indices": {"<metric>": {"<parameter>": {"S1": .., "S1_conf":
/// .., "ST": .., "ST_conf": ..}}}, "convergence": {"<metric>": [{"base_samples": ..,
/// "groups_used": .., "indices": {..}}]}, "failed": n, ...}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolResult {
    pub indices: Named<Named<ParamIndices>>,
    pub convergence: Named<Vec<ConvergenceStep>>,
    /// Failed rows of the batch.
    pub failed: u64,
    /// Base-sample groups excluded per metric (a group with a failed row).
    pub groups_excluded: Named<u64>,
    pub base_samples: u64,
    pub second_order: bool,
    pub rows: u64,
    pub num_resamples: usize,
    pub conf_level: f64,
}

/// What a metric should be: a value, or anywhere in a range (inclusive).
/// In JSON a number or a two-element array `[lower, upper]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Goal {
    Value(f64),
    Range(f64, f64),
}

/// A search target: a metric, its goal and its weight in the objective.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    pub metric: String,
    pub goal: Goal,
    #[serde(default = "one")]
    pub weight: f64,
}

fn one() -> f64 {
    1.0
}

impl Target {
    pub fn value(metric: &str, v: f64) -> Self {
        Target { metric: metric.into(), goal: Goal::Value(v), weight: 1.0 }
    }
    pub fn range(metric: &str, lower: f64, upper: f64) -> Self {
        Target { metric: metric.into(), goal: Goal::Range(lower, upper), weight: 1.0 }
    }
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
    pub row: u64,
    #[serde(deserialize_with = "nullable::f64")]
    pub objective: f64,
    #[serde(deserialize_with = "nullable::named")]
    pub inputs: Named<f64>,
    #[serde(deserialize_with = "nullable::named")]
    pub outputs: Named<f64>,
}

/// A Nelder-Mead polish of one of the best rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefinedPoint {
    pub start_rank: usize,
    pub start_row: u64,
    #[serde(deserialize_with = "nullable::f64")]
    pub start_objective: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub objective: f64,
    #[serde(deserialize_with = "nullable::named")]
    pub inputs: Named<f64>,
    /// Outputs at `inputs` (NaN if that evaluation failed).
    #[serde(deserialize_with = "nullable::named")]
    pub outputs: Named<f64>,
    pub evals: usize,
    pub converged: bool,
}

/// A search's best rows against its targets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchResult {
    pub rows: u64,
    pub failed: u64,
    /// Rows with a finite objective (the rest failed or gave a non-finite target metric).
    pub scored: u64,
    pub targets: Vec<Target>,
    pub top: Vec<RankedRow>,
    /// In the order of their starting rows' ranks.
    pub refined: Vec<RefinedPoint>,
}

/// One entry of a local study's full table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalEntry {
    pub metric: String,
    pub parameter: String,
    /// `(dy/y) / (dx/x)`, dimensionless; NaN (`null`) where undefined.
    #[serde(deserialize_with = "nullable::f64")]
    pub sigma: f64,
    /// The metric at the baseline, and with the parameter stepped up (and down).
    #[serde(deserialize_with = "nullable::f64")]
    pub y0: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub y_plus: f64,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "nullable::some_f64")]
    pub y_minus: Option<f64>,
}

/// A local study's sensitivities.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalResult {
    pub rel_step: f64,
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
    pub failed: u64,
}
