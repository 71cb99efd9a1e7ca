//! Running an imported case the way svZeroDSolver runs it (a fixed number of cycles from its
//! initial state) and writing its output layout.

use crate::blocks::Probe;
use crate::Case;
use circuitc_analysis::{RunOptions, SetupError, Simulator, Waveforms};
use circuitc_compile::System;
use circuitc_syntax::Diagnostics;
use std::collections::HashMap;
use std::fmt::Write;

/// Every output variable on the output times, in the file's units.
pub struct Table {
    /// svZeroDSolver's variable names, in [`Case::variables`] order.
    pub names: Vec<String>,
    /// Output times, s from the start of what is written (the last cycle, or the run).
    pub times: Vec<f64>,
    /// `values[variable][time]`.
    pub values: Vec<Vec<f64>>,
}

/// A finished run: the table and svZeroDSolver's CSV of it.
pub struct Output {
    /// Every variable on the output times.
    pub table: Table,
    /// The table in svZeroDSolver's CSV layout (vessel- or variable-based, as the file asks).
    pub csv: String,
    /// The YAML that was run (initial state included).
    pub yaml: String,
}

/// Why a case did not run: its circuit is refused (bad input) or the run failed.
#[derive(Debug)]
pub enum RunError {
    /// The imported circuit is refused: located errors in the generated YAML.
    Input(Diagnostics),
    /// The simulation failed, with the reason.
    Run(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Input(d) => write!(f, "{d}"),
            RunError::Run(m) => f.write_str(m),
        }
    }
}

impl From<String> for RunError {
    fn from(m: String) -> Self {
        RunError::Run(m)
    }
}

impl From<Diagnostics> for RunError {
    fn from(d: Diagnostics) -> Self {
        RunError::Input(d)
    }
}

fn setup(case: &Case, yaml: &str) -> Result<(Simulator, circuitc_model::Netlist, circuitc_model::Resolved), RunError> {
    let netlist = case.netlist(yaml)?;
    let (sim, resolved) = Simulator::from_netlist(&netlist).map_err(|e| match e {
        SetupError::Input(d) => RunError::Input(d),
        SetupError::Run(r) => RunError::Run(r.to_string()),
    })?;
    Ok((sim, netlist, resolved))
}

/// svZeroDSolver's steady initial state: the state the steady variant settles in, by state name.
pub fn steady_state(case: &Case) -> Result<HashMap<String, f64>, RunError> {
    let yaml = case.steady_yaml();
    let netlist = case.netlist(&yaml)?;
    if circuitc_compile::compile_netlist(&netlist)?.1.len() == 0 {
        return Ok(HashMap::new());
    }
    let (mut sim, _, _) = setup(case, &yaml)?;
    let outcome = sim.run(&RunOptions::default(), None).map_err(|e| e.to_string())?;
    Ok(sim.system().state_names.iter().cloned().zip(outcome.final_state).collect())
}

/// Run the case (its steady initial state first, when it asks for one) and tabulate every
/// svZeroDSolver variable at its output times.
pub fn run(case: &mut Case) -> Result<Output, RunError> {
    if case.steady_initial {
        case.init = steady_state(case)?;
    }
    let yaml = case.yaml();
    let netlist = case.netlist(&yaml)?;
    let (_, mut system) = circuitc_compile::compile_netlist(&netlist)?;
    let (waves, start) = if system.len() == 0 { algebraic(case, &mut system)? } else { integrate(case, &yaml)? };
    let rows: Vec<&Vec<f64>> = waves.rows.iter().filter(|r| r[0] >= start - 1e-9).collect();
    let col: HashMap<&str, usize> = waves.columns.iter().enumerate().map(|(i, c)| (c.as_str(), i)).collect();
    let first_state = 1 + system.node_names.len();
    let y0 = rows.first().map(|r| r[first_state..first_state + system.len()].to_vec()).unwrap_or_default();
    let mut values = vec![Vec::with_capacity(rows.len()); case.variables.len()];
    let mut ydot = vec![0.0; system.len()];
    for r in &rows {
        let y = &r[first_state..first_state + system.len()];
        system.rhs(r[0], y, &mut ydot).map_err(|_| format!("the right-hand side failed at t = {}", r[0]))?;
        for (k, v) in case.variables.iter().enumerate() {
            let x = probe(&v.probe, r, y, &y0, &ydot, &col, &system)
                .ok_or_else(|| RunError::Run(format!("no circuit quantity for `{}`", v.name)))?;
            values[k].push(case.units.from_internal(v.dim, x));
        }
    }
    let times = rows.iter().map(|r| r[0] - start).collect();
    let table = Table { names: case.variables.iter().map(|v| v.name.clone()).collect(), times, values };
    let csv = csv(case, &table);
    Ok(Output { table, csv, yaml })
}

/// Integrate the case: the waveforms and the start time of what svZeroDSolver writes.
fn integrate(case: &Case, yaml: &str) -> Result<(Waveforms, f64), RunError> {
    let (mut sim, _, _) = setup(case, yaml)?;
    let opts = RunOptions { cycles: None, waveforms: true, whole_run: case.all_cycles };
    let outcome = sim.run(&opts, None).map_err(|e| e.to_string())?;
    let start = if case.all_cycles { 0.0 } else { outcome.final_cycle_start };
    Ok((outcome.waveforms.ok_or_else(|| "the run kept no waveforms".to_string())?, start))
}

/// A circuit without states (resistors and sources only) has nothing to integrate: its
/// pressures and flows at each output time follow from the network alone.
fn algebraic(case: &Case, system: &mut System) -> Result<(Waveforms, f64), String> {
    let dt = case.period / f64::from(case.points_per_cycle - 1);
    let last = f64::from(case.cycles - 1) * case.period;
    let start = if case.all_cycles { 0.0 } else { last };
    let steps = ((case.period * f64::from(case.cycles) - start) / dt).round() as usize;
    let mut columns = vec!["t".to_string()];
    columns.extend(system.node_names.iter().map(|n| format!("P[{n}]")));
    columns.extend(system.flow_labels.iter().map(|l| format!("Q[{l}]")));
    let (mut p, mut q) = (vec![0.0; system.node_names.len()], vec![0.0; system.flow_labels.len()]);
    let mut rows = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let t = start + k as f64 * dt;
        system.node_pressures(t, &[], &mut p).map_err(|_| format!("the network solve failed at t = {t}"))?;
        system.flows(t, &[], &mut q).map_err(|_| format!("the network solve failed at t = {t}"))?;
        rows.push(std::iter::once(t).chain(p.iter().copied()).chain(q.iter().copied()).collect());
    }
    Ok((Waveforms { columns, rows }, start))
}

fn probe(p: &Probe, row: &[f64], y: &[f64], y0: &[f64], ydot: &[f64], col: &HashMap<&str, usize>, sys: &System) -> Option<f64> {
    match p {
        Probe::Pressure(node) => col.get(format!("P[{node}]").as_str()).map(|&i| row[i]),
        Probe::Flow { label, minus_c } => {
            let q = row[*col.get(format!("Q[{label}]").as_str())?];
            match minus_c {
                Some((state, c)) => Some(q - c * ydot[sys.state_index(state)?]),
                None => Some(q),
            }
        }
        Probe::State { name, factor, relative } => {
            let i = sys.state_index(name)?;
            Some(factor * (y[i] - if *relative { y0[i] } else { 0.0 }))
        }
        Probe::Rate { state, factor } => Some(factor * ydot[sys.state_index(state)?]),
        Probe::Sum(terms) => terms.iter().map(|(w, p)| Some(w * probe(p, row, y, y0, ydot, col, sys)?)).sum(),
    }
}

/// svZeroDSolver's CSV: `name,time,y` per variable, or per vessel
/// `name,time,flow_in,flow_out,pressure_in,pressure_out`; with `output_mean_only`, one row of
/// means per variable or vessel and no time.
fn csv(case: &Case, t: &Table) -> String {
    let mut out = String::new();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    if case.variable_based {
        out.push_str("name,time,y\n");
        for (k, name) in t.names.iter().enumerate() {
            if case.mean_only {
                let _ = writeln!(out, "{name},,{:e}", mean(&t.values[k]));
                continue;
            }
            for (i, time) in t.times.iter().enumerate() {
                let _ = writeln!(out, "{name},{time:e},{:e}", t.values[k][i]);
            }
        }
    } else {
        out.push_str("name,time,flow_in,flow_out,pressure_in,pressure_out\n");
        for (name, idx) in &case.vessels {
            if case.mean_only {
                let m: Vec<String> = idx.iter().map(|&k| format!("{:e}", mean(&t.values[k]))).collect();
                let _ = writeln!(out, "{name},,{}", m.join(","));
                continue;
            }
            for (i, time) in t.times.iter().enumerate() {
                let v: Vec<String> = idx.iter().map(|&k| format!("{:e}", t.values[k][i])).collect();
                let _ = writeln!(out, "{name},{time:e},{}", v.join(","));
            }
        }
    }
    out
}
