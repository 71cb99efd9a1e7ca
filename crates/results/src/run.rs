//! `metrics.json`: one circuit run.

use crate::{nullable, Named};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `metrics.json`: the metrics of one run at periodic steady state (or after a fixed cycle
/// count, or of a transient), how the run went, and which waveform columns are which.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResults {
    pub schema_version: u32,
    /// `periodic`, `fixed_cycles` or `transient`.
    pub mode: String,
    /// Metric name -> value, in the units of docs/design.md (mmHg, ml, %, l/min, ml/s).
    #[serde(deserialize_with = "nullable::named")]
    pub metrics: Named<f64>,
    pub cycles: u32,
    /// Absent for a transient, which has no steady state to reach.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    #[serde(default)]
    pub fixed_cycles: bool,
    #[serde(default)]
    pub solver: SolverCounts,
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Absent only in files a user trimmed; figures then find the columns by their names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelSummary>,
}

/// CVODE's work counters for a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverCounts {
    pub steps: u64,
    pub rhs_evals: u64,
    pub jac_evals: u64,
}

/// The waveform columns of a chamber: its volume state (`LV.V`) and pressure (`P[lv]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChamberColumns {
    #[serde(default)]
    pub volume: Option<String>,
    #[serde(default)]
    pub pressure: Option<String>,
}

/// What figures and the report need to know about the circuit: its name and period, which
/// waveform columns hold each chamber's volume and pressure and each reported vessel's
/// pressure, and the roles (`left_ventricle: LV`) the circuit declared or inferred.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelSummary {
    pub name: Option<String>,
    /// Seconds.
    #[serde(deserialize_with = "nullable::some_f64")]
    pub period: Option<f64>,
    pub chambers: BTreeMap<String, ChamberColumns>,
    /// Reported vessel (`AO`) -> its pressure column (`P[ao]`).
    pub pressures: BTreeMap<String, String>,
    /// Role (`left_ventricle`) -> the chamber or vessel that has it (`LV`).
    pub roles: BTreeMap<String, String>,
}
