//! One simulation: compile, integrate to periodic steady state (or a fixed cycle count),
//! and read metrics and waveforms from the final cycle.

use crate::metrics::{MetricPlan, Metrics};
use circuitc_compile::System;
use circuitc_model::{Netlist, PrimitiveKind, Resolved, Role, Roles, SimulationSettings};
use circuitc_results::{ChamberColumns, ModelSummary, Named, RunResults, SolverCounts};
use circuitc_solve::{run_periodic, sample_range, Cvode, PeriodicOptions, SolveError, SolverOptions, SolverStats};
use circuitc_syntax::Diagnostics;
use serde::Serialize;
use std::collections::BTreeMap;

/// How to run, beyond what the circuit file's `simulation:` section says.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Override the file's cycle count (`--cycles N`).
    pub cycles: Option<u32>,
    /// Keep the sampled waveforms (time, node pressures, states, flows).
    pub waveforms: bool,
    /// Sample every cycle, not only the final one.
    pub whole_run: bool,
}

/// Time series on the output grid: `columns[0]` is `t`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Waveforms {
    /// Column names: `t` (s), `P[node]` (mmHg), the states (`LV.V` in ml, `AV.q` in ml/s, ...),
    /// `Q[label]` (ml/s).
    pub columns: Vec<String>,
    /// One row per output time, in `columns` order.
    pub rows: Vec<Vec<f64>>,
}

/// CVODE's work for one run.
#[derive(Clone, Debug, Serialize)]
pub struct SolverReport {
    /// Internal steps taken.
    pub steps: u64,
    /// Right-hand side evaluations (failed ones included).
    pub rhs_evals: u64,
    /// Jacobian evaluations (failed ones included).
    pub jac_evals: u64,
}

impl From<SolverStats> for SolverReport {
    fn from(s: SolverStats) -> Self {
        SolverReport { steps: s.steps, rhs_evals: s.rhs_evals, jac_evals: s.jac_evals }
    }
}

/// What kind of run produced an outcome.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunMode {
    /// Cycle after cycle until the periodic steady state.
    Periodic,
    /// A fixed number of cycles (`--cycles`, `simulation: cycles`).
    FixedCycles,
    /// A one-off integration to `simulation: duration`: no cycles, no steady state.
    Transient,
}

/// A successful run: its metrics, how it went, and what the caller asked to keep.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// What kind of run it was.
    pub mode: RunMode,
    /// The metrics of the final cycle (a transient: of the whole run).
    pub metrics: Metrics,
    /// Cycles integrated (1 for a transient, which is one stretch of time).
    pub cycles: u32,
    /// Whether the cycle-boundary change fell below `steady_tol` (for a fixed cycle count,
    /// whether the count happened to reach steady state); `None` for a transient, which has
    /// no steady state to reach.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    /// A fixed cycle count was run (`--cycles`, `simulation: cycles`): not reaching steady
    /// state is then a fact to report, not a failure.
    pub fixed_cycles: bool,
    /// The last cycle-boundary change, the convergence measure compared with `steady_tol`
    /// (0 for a transient).
    #[serde(skip)]
    pub residual: f64,
    /// CVODE's work for this run alone.
    pub solver: SolverReport,
    /// The sampled waveforms, when [`RunOptions::waveforms`] asked for them.
    #[serde(skip)]
    pub waveforms: Option<Waveforms>,
    /// State at the end of the run (a warm start for nearby parameter sets).
    #[serde(skip)]
    pub final_state: Vec<f64>,
    /// Start time of the final cycle, the one the metrics are read from.
    #[serde(skip)]
    pub final_cycle_start: f64,
    /// What makes the result suspect though the run succeeded (a negative chamber volume).
    pub warnings: Vec<String>,
}

impl Outcome {
    /// `metrics.json`: this run in the results schema, with the circuit's summary.
    pub fn to_results(&self, model: Option<ModelSummary>) -> RunResults {
        let mode = match self.mode {
            RunMode::Periodic => "periodic",
            RunMode::FixedCycles => "fixed_cycles",
            RunMode::Transient => "transient",
        };
        RunResults {
            schema_version: circuitc_results::SCHEMA_VERSION,
            mode: mode.to_string(),
            metrics: Named(self.metrics.0.clone()),
            cycles: self.cycles,
            converged: self.converged,
            fixed_cycles: self.fixed_cycles,
            solver: SolverCounts { steps: self.solver.steps, rhs_evals: self.solver.rhs_evals, jac_evals: self.solver.jac_evals },
            warnings: self.warnings.clone(),
            model,
        }
    }

    /// A run to periodic steady state that did not get there (a failure; a fixed count or
    /// a transient that ends anywhere is not).
    pub fn unconverged(&self) -> bool {
        self.mode == RunMode::Periodic && self.converged != Some(true)
    }
}

/// A failed run: CVODE's own message with the time and cycle it failed in.
#[derive(Clone, Debug)]
pub struct RunFailure {
    /// The cycle being integrated, counting from 1 (0: the solver could not be set up).
    pub cycle: u32,
    /// CVODE's error, with the time it failed at.
    pub error: SolveError,
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "simulation failed in cycle {} at t = {:.6} s: {}: {}",
            self.cycle, self.error.t, self.error.flag_name, self.error.message
        )
    }
}

impl std::error::Error for RunFailure {}

/// Everything needed to run one parameter set; reusable across parameter sets (one CVODE
/// instance, one set of buffers), as the batch studies do.
pub struct Simulator {
    cvode: Option<Cvode<System>>,
    plan: MetricPlan,
    roles: Roles,
    settings: circuitc_model::SimulationSettings,
    /// Where a warm start begins: the first cycle boundary after every activation delay, so
    /// a state saved at any cycle boundary of a periodic run continues exactly on its orbit.
    warm_t0: f64,
}

/// First multiple of the period at or after the largest chamber activation delay.
fn warm_start_time(resolved: &Resolved) -> f64 {
    let period = resolved.simulation.period;
    let td = resolved.elements.iter().filter_map(|e| e.kind.param_index("Td").map(|i| e.values[i])).fold(0.0, f64::max);
    period * (td / period).ceil().max(1.0)
}

/// The metric plan of a compiled system: which state and node feed which metric. Metrics are
/// named by role (`LVEDV` for the left ventricle, whatever the chamber is called).
pub fn metric_plan(system: &System, resolved: &Resolved) -> MetricPlan {
    let roles = &resolved.roles;
    let mut found: Vec<(String, usize, usize)> = Vec::new();
    for p in &resolved.primitives {
        // A chamber is named as its element; one of coupled chambers by its label (`heart.lv`).
        let (name, node, state) = match &p.kind {
            PrimitiveKind::Chamber { node, state, .. } => (&p.element, node, state),
            PrimitiveKind::CoupledChamber { node, state, .. } => (&p.label, node, state),
            _ => continue,
        };
        if let (Some(s), Some(n)) = (system.state_index(state), system.node_index(node)) {
            found.push((name.clone(), s, n));
        }
    }
    // Ventricles first: the metrics researchers read first.
    let rank = |element: &str| match roles.role_of(element, true) {
        Some(Role::LeftVentricle) => 0,
        Some(Role::RightVentricle) => 1,
        _ => 2,
    };
    found.sort_by_key(|c| rank(&c.0));
    let cardiac_output = resolved.cardiac_output.as_ref().and_then(|c| found.iter().position(|x| &x.0 == c));
    let chambers = found.into_iter().map(|(element, s, n)| (roles.chamber_prefix(&element), s, n)).collect();
    let pressures = resolved.pressure_metrics.iter().filter_map(|n| system.node_index(n).map(|i| (roles.node_prefix(n), i))).collect();
    let flows = resolved
        .flow_metrics
        .iter()
        .filter_map(|(name, labels)| {
            let ks: Option<Vec<usize>> = labels.iter().map(|label| system.flow_labels.iter().position(|l| l == label)).collect();
            ks.map(|ks| (name.clone(), ks))
        })
        .collect();
    MetricPlan { chambers, pressures, flows, cardiac_output, period: resolved.simulation.period }
}

/// The file's `atol` for every state, or each state's own (`System::state_tolerances`).
fn set_tolerances(cv: &mut Cvode<System>, s: &SimulationSettings) -> Result<(), SolveError> {
    match s.atol {
        Some(atol) => cv.set_tolerances(s.rtol, atol),
        None => {
            let atol = cv.system().state_tolerances(s.rtol);
            cv.set_tolerances_per_state(s.rtol, &atol)
        }
    }
}

impl Simulator {
    /// Set up CVODE for a compiled system with the resolved circuit's simulation settings.
    pub fn new(system: System, resolved: &Resolved) -> Result<Simulator, RunFailure> {
        let plan = metric_plan(&system, resolved);
        let s = &resolved.simulation;
        let options = SolverOptions {
            rtol: s.rtol,
            atol: s.atol.unwrap_or(1e-8),
            max_steps: 500_000,
            small_lu: s.small_lu,
            ..SolverOptions::default()
        };
        let y0 = system.y0.clone();
        let system = system.with_freezing(s.freeze_valves);
        let mut cvode = Cvode::new(system, 0.0, &y0, &options).map_err(|error| RunFailure { cycle: 0, error })?;
        set_tolerances(&mut cvode, s).map_err(|error| RunFailure { cycle: 0, error })?;
        Ok(Simulator { cvode: Some(cvode), plan, roles: resolved.roles.clone(), settings: s.clone(), warm_t0: warm_start_time(resolved) })
    }

    /// Compile and prepare a netlist in one call.
    pub fn from_netlist(netlist: &Netlist) -> Result<(Simulator, Resolved), SetupError> {
        let resolved = netlist.resolve().map_err(|d| SetupError::Input(d.into()))?;
        let system = System::compile(netlist, &resolved).map_err(SetupError::Input)?;
        let sim = Simulator::new(system, &resolved).map_err(SetupError::Run)?;
        Ok((sim, resolved))
    }

    /// Which waveform columns hold each chamber's volume and pressure and each reported
    /// node's pressure (for plots and reports), which of them has which role
    /// (`"roles": {"left_ventricle": "LV"}`), and the period.
    pub fn model_info(&self, name: &str) -> ModelSummary {
        let sys = self.system();
        let chambers: BTreeMap<String, ChamberColumns> = self
            .plan
            .chambers
            .iter()
            .map(|(c, state, node)| {
                let columns = ChamberColumns {
                    volume: Some(sys.state_names[*state].clone()),
                    pressure: Some(format!("P[{}]", sys.node_names[*node])),
                };
                (c.clone(), columns)
            })
            .collect();
        let pressures: BTreeMap<String, String> =
            self.plan.pressures.iter().map(|(p, node)| (p.clone(), format!("P[{}]", sys.node_names[*node]))).collect();
        let roles: BTreeMap<String, String> = self
            .roles
            .assigned
            .iter()
            .map(|(role, _)| (role.name(), role.prefix()))
            .filter(|(_, key)| chambers.contains_key(*key) || pressures.contains_key(*key))
            .map(|(role, key)| (role.to_string(), key.to_string()))
            .collect();
        ModelSummary { name: Some(name.to_string()), period: Some(self.settings.period), chambers, pressures, roles }
    }

    /// The compiled system being integrated.
    pub fn system(&self) -> &System {
        self.cvode.as_ref().expect("simulator holds a solver").system()
    }

    /// Swap in another compiled system of the same size (a new parameter set), keeping
    /// CVODE's memory.
    pub fn replace(&mut self, system: System, resolved: &Resolved) -> Result<(), RunFailure> {
        // CVODE's root finding was set up for the old system's switches (frozen valves).
        let system = system.with_freezing(resolved.simulation.freeze_valves);
        let same_size = self.system().len() == system.len()
            && self.system().switch_count() == system.switch_count()
            && self.settings.small_lu == resolved.simulation.small_lu;
        self.plan = metric_plan(&system, resolved);
        self.roles = resolved.roles.clone();
        self.settings = resolved.simulation.clone();
        self.warm_t0 = warm_start_time(resolved);
        if same_size {
            let cv = self.cvode.as_mut().expect("simulator holds a solver");
            *cv.system_mut() = system;
            set_tolerances(cv, &self.settings).map_err(|error| RunFailure { cycle: 0, error })?;
            Ok(())
        } else {
            *self = Simulator::new(system, resolved)?;
            Ok(())
        }
    }

    /// Run from the system's initial state, or warm-start from `y0`, a state saved at a
    /// cycle boundary of another parameter set's run (a nearby periodic orbit).
    ///
    /// A warm start never changes the answer: a fixed cycle count (the paper's protocol)
    /// always runs from the initial state, and in a closed loop (each closed piece of a circuit
    /// joined through ground) the warm state is rescaled to the blood volume this parameter
    /// set's own initial state holds there, because that volume
    /// selects the periodic orbit (a smaller compliance at the same pressure holds less).
    pub fn run(&mut self, opts: &RunOptions, y0: Option<&[f64]>) -> Result<Outcome, RunFailure> {
        let fixed = opts.cycles.or(self.settings.cycles).is_some();
        let cv = self.cvode.as_mut().expect("simulator holds a solver");
        let warm = y0.filter(|w| !fixed && self.settings.duration.is_none() && w.len() == cv.system().len());
        let start = match warm {
            Some(w) => cv.system().with_piece_volumes(w, &cv.system().y0),
            None => cv.system().y0.clone(),
        };
        let before = cv.stats();
        // A cold start begins at t = 0 as the paper does; a warm start at a cycle boundary
        // where every chamber is already periodic.
        let t0 = if warm.is_some() { self.warm_t0 } else { 0.0 };
        cv.reinit(t0, &start).map_err(|error| RunFailure { cycle: 1, error })?;
        let plan = &self.plan;
        let s = &self.settings;
        let nodes = cv.system().node_names.len();
        let n = cv.system().len();
        let mut pressures = vec![0.0; nodes];
        // Flows are computed only when something reads them.
        let need_flows = opts.waveforms || !plan.flows.is_empty();
        let mut flows = vec![0.0; if need_flows { cv.system().flow_labels.len() } else { 0 }];
        let mut acc = plan.start();
        let mut waves = opts.waveforms.then(|| {
            let sys = cv.system();
            let mut columns = vec!["t".to_string()];
            columns.extend(sys.node_names.iter().map(|n| format!("P[{n}]")));
            columns.extend(sys.state_names.iter().cloned());
            columns.extend(sys.flow_labels.iter().map(|l| format!("Q[{l}]")));
            Waveforms { columns, rows: Vec::new() }
        });
        let mut sample = |sys: &mut System, t: f64, y: &[f64]| {
            // Dense output between accepted steps can, rarely, defeat the nonlinear branch
            // solve: that sample shows as NaN instead of a stale pressure.
            if sys.node_pressures(t, y, &mut pressures).is_err() {
                pressures.fill(f64::NAN);
            }
            if need_flows && sys.flows(t, y, &mut flows).is_err() {
                flows.fill(f64::NAN);
            }
            if let Some(w) = waves.as_mut() {
                let mut row = Vec::with_capacity(1 + pressures.len() + y.len() + flows.len());
                row.push(t);
                row.extend_from_slice(&pressures);
                row.extend_from_slice(y);
                row.extend_from_slice(&flows);
                w.rows.push(row);
            }
            plan.push(&mut acc, t, y, &pressures, &flows);
        };
        let whole_run = opts.whole_run && opts.waveforms;
        let (cycles, converged, residual, final_start) = if let Some(duration) = s.duration {
            sample_range(cv, duration, s.output_step, &mut sample).map_err(|error| RunFailure { cycle: 1, error })?;
            (1, None, 0.0, 0.0)
        } else {
            let popts = PeriodicOptions {
                t0,
                period: s.period,
                fixed_cycles: opts.cycles.or(s.cycles),
                max_cycles: s.max_cycles,
                tol: s.steady_tol,
                output_step: s.output_step,
                sample_all: whole_run,
                compare: cv.system().storage_states(),
                anderson: s.anderson as usize,
            };
            let run = run_periodic(cv, &popts, &mut sample).map_err(|e| RunFailure { cycle: e.cycle, error: e.error })?;
            (run.cycles, Some(run.converged), run.residual, run.final_cycle_start)
        };
        if whole_run {
            // Every cycle was sampled: the metrics are those of the final one only.
            acc = plan.start();
            if let Some(w) = &waves {
                for row in w.rows.iter().filter(|r| r[0] >= final_start - 1e-12) {
                    plan.push(&mut acc, row[0], &row[1 + nodes..1 + nodes + n], &row[1..1 + nodes], &row[1 + nodes + n..]);
                }
            }
        }
        let after = cv.stats();
        let stats = SolverStats {
            steps: after.steps - before.steps,
            rhs_evals: after.rhs_evals - before.rhs_evals,
            jac_evals: after.jac_evals - before.jac_evals,
            ..SolverStats::default()
        };
        let mode = match (s.duration, opts.cycles.or(s.cycles)) {
            (Some(_), _) => RunMode::Transient,
            (None, Some(_)) => RunMode::FixedCycles,
            (None, None) => RunMode::Periodic,
        };
        let span = if mode == RunMode::Transient { "the run" } else { "the final cycle" };
        let warnings = plan
            .negative_volumes(&acc)
            .into_iter()
            .map(|(chamber, v, t)| {
                format!("chamber `{chamber}` has a negative volume in {span}: {v:.4e} ml at t = {t:.4} s (the orbit is not physical)")
            })
            .collect();
        Ok(Outcome {
            mode,
            metrics: plan.finish(&acc),
            cycles,
            converged,
            fixed_cycles: mode == RunMode::FixedCycles,
            residual,
            solver: stats.into(),
            waveforms: waves,
            final_state: cv.state().to_vec(),
            final_cycle_start: final_start,
            warnings,
        })
    }
}

/// Why a simulation could not even start.
#[derive(Debug)]
pub enum SetupError {
    /// The circuit does not resolve or compile (bad values, a bad topology): located errors.
    Input(Diagnostics),
    /// CVODE refused the system before the first step.
    Run(RunFailure),
}
