//! `metrics.json`: one circuit run.

use crate::{nullable, Named};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `metrics.json`: the metrics of one run at periodic steady state (or after a fixed cycle
/// count, or of a transient), how the run went, and which waveform columns are which.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResults {
    /// The schema version the file was written with ([`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// `periodic`, `fixed_cycles` or `transient`.
    pub mode: String,
    /// Metric name -> value, in the units of docs/design.md (mmHg, ml, %, l/min, ml/s).
    #[serde(deserialize_with = "nullable::named")]
    pub metrics: Named<f64>,
    /// Cycles integrated (1 for a transient, which is one stretch of time).
    pub cycles: u32,
    /// Absent for a transient, which has no steady state to reach.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    /// A fixed cycle count was run (`--cycles`, `simulation: cycles`): not reaching steady
    /// state is then a fact reported, not a failure.
    #[serde(default)]
    pub fixed_cycles: bool,
    /// CVODE's work for the whole run.
    #[serde(default)]
    pub solver: SolverCounts,
    /// What makes the result suspect though the run succeeded (a negative chamber volume).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Absent only in files a user trimmed; figures then find the columns by their names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelSummary>,
}

/// CVODE's work counters for a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverCounts {
    /// Internal steps taken.
    pub steps: u64,
    /// Right-hand side evaluations.
    pub rhs_evals: u64,
    /// Jacobian evaluations.
    pub jac_evals: u64,
}

/// The waveform columns of a chamber: its volume state (`LV.V`) and pressure (`P[lv]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChamberColumns {
    /// The waveform column of the chamber's volume state, ml.
    #[serde(default)]
    pub volume: Option<String>,
    /// The waveform column of the pressure at the chamber's node, mmHg.
    #[serde(default)]
    pub pressure: Option<String>,
}

/// What figures and the report need to know about the circuit: its name and period, which
/// waveform columns hold each chamber's volume and pressure and each reported vessel's
/// pressure, and the roles (`left_ventricle: LV`) the circuit declared or inferred.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelSummary {
    /// The circuit's `name:`.
    pub name: Option<String>,
    /// Seconds.
    #[serde(deserialize_with = "nullable::some_f64")]
    pub period: Option<f64>,
    /// Chamber (by its metric prefix, `LV`) -> its waveform columns.
    pub chambers: BTreeMap<String, ChamberColumns>,
    /// Reported vessel (`AO`) -> its pressure column (`P[ao]`).
    pub pressures: BTreeMap<String, String>,
    /// Role (`left_ventricle`) -> the chamber or vessel that has it (`LV`).
    pub roles: BTreeMap<String, String>,
}
