//! `circuitc run | check | graph` on a circuit file.

use crate::Failure;
use circuitc_analysis::{Outcome, RunOptions, SetupError, Simulator};
use circuitc_compile::{to_dot, System};
use std::io::Write;
use std::path::Path;

fn setup(netlist: &circuitc_model::Netlist) -> Result<(Simulator, circuitc_model::Resolved), Failure> {
    Simulator::from_netlist(netlist).map_err(|e| match e {
        SetupError::Input(d) => Failure::Input(d),
        SetupError::Run(r) => Failure::Run(r.to_string()),
    })
}

pub fn run(
    netlist: &circuitc_model::Netlist,
    path: &Path,
    json: bool,
    out: Option<&Path>,
    cycles: Option<u32>,
    whole_run: bool,
) -> Result<(), Failure> {
    let (mut sim, _resolved) = setup(netlist)?;
    // With --out, the whole run is sampled: the final cycle and the approach to it.
    let opts = RunOptions { cycles, waveforms: out.is_some(), whole_run: whole_run || out.is_some() };
    let started = std::time::Instant::now();
    let outcome = sim.run(&opts, None).map_err(|e| Failure::Run(e.to_string()))?;
    let elapsed = started.elapsed();
    if let Some(dir) = out {
        let model = sim.model_info(&netlist.name);
        write_outputs(dir, path, &outcome, model).map_err(|e| Failure::Run(format!("cannot write results to `{}`: {e}", dir.display())))?;
        crate::plot(dir)?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&outcome).unwrap_or_default());
    } else {
        print_metrics(&netlist.name, &outcome, elapsed);
    }
    if !outcome.converged && !outcome.fixed_cycles {
        return Err(Failure::Run(format!(
            "no periodic steady state after {} cycles (last change between cycles {:.2e}, tolerance {:.0e}); raise `simulation: max_cycles` or run a fixed count with --cycles",
            outcome.cycles,
            outcome.residual,
            sim_tol(netlist)
        )));
    }
    Ok(())
}

fn sim_tol(netlist: &circuitc_model::Netlist) -> f64 {
    netlist.resolve().map(|r| r.simulation.steady_tol).unwrap_or(f64::NAN)
}

fn print_metrics(name: &str, o: &Outcome, elapsed: std::time::Duration) {
    let mut out = std::io::stdout().lock();
    let state = match (o.fixed_cycles, o.converged) {
        (true, _) => format!("fixed count, change over the last cycle {:.1e}", o.residual),
        (false, true) => "periodic steady state".to_string(),
        (false, false) => "NOT converged".to_string(),
    };
    let _ = writeln!(out, "{name}: {} cycles ({state})", o.cycles);
    for (k, v) in &o.metrics.0 {
        let _ = writeln!(out, "  {k:<8} {v:>10.3} {}", unit_of(k));
    }
    let _ = writeln!(
        out,
        "solver: {} steps, {} rhs, {} jacobians, {:.2} ms",
        o.solver.steps,
        o.solver.rhs_evals,
        o.solver.jac_evals,
        elapsed.as_secs_f64() * 1e3
    );
}

/// The unit a metric is reported in, from its name.
pub fn unit_of(metric: &str) -> &'static str {
    if ["Qmean_", "Qmax_", "Qmin_"].iter().any(|q| metric.starts_with(q)) {
        "ml/s"
    } else if metric == "CO" {
        "l/min"
    } else if metric.ends_with("EF") {
        "%"
    } else if metric.ends_with("DV") || metric.ends_with("SV") && !metric.ends_with("ESV") && metric.len() > 2 || metric.ends_with("ESV") {
        "ml"
    } else {
        "mmHg"
    }
}

/// metrics.json (metrics, run facts, which columns are which), waveforms.csv (final
/// cycle), waveforms_run.csv (the whole run) and a copy of the circuit file.
fn write_outputs(dir: &Path, circuit: &Path, o: &Outcome, model: serde_json::Value) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut doc = serde_json::to_value(o).unwrap_or_default();
    doc["model"] = model;
    std::fs::write(dir.join("metrics.json"), serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n")?;
    if let Some(w) = &o.waveforms {
        let final_cycle = w.rows.iter().filter(|r| r[0] >= o.final_cycle_start - 1e-12);
        write_csv(&dir.join("waveforms.csv"), &w.columns, final_cycle)?;
        write_csv(&dir.join("waveforms_run.csv"), &w.columns, w.rows.iter())?;
    }
    let ext = circuit.extension().and_then(|e| e.to_str()).unwrap_or("yaml");
    std::fs::copy(circuit, dir.join(format!("circuit.{ext}")))?;
    Ok(())
}

/// Shortest round-trip text, in exponent form for very small or large magnitudes (a closed
/// valve's opening is ~1e-160, which plain decimal would spell out in full).
pub fn number(v: f64) -> String {
    if v == 0.0 || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

pub fn write_csv<'a>(path: &Path, columns: &[String], rows: impl Iterator<Item = &'a Vec<f64>>) -> std::io::Result<()> {
    let mut csv = csv::Writer::from_path(path)?;
    csv.write_record(columns)?;
    for row in rows {
        csv.write_record(row.iter().map(|&v| number(v)))?;
    }
    csv.flush()?;
    Ok(())
}

pub fn check(netlist: &circuitc_model::Netlist, path: &Path) -> Result<(), Failure> {
    let resolved = netlist.resolve()?;
    let system = System::compile(netlist, &resolved)?;
    println!("{}: ok", path.display());
    println!("nodes ({}): {}", system.node_names.len(), system.node_names.join(", "));
    println!("elements ({}{}):", resolved.elements.len(), if netlist.transforms.is_empty() { "" } else { ", after transforms" });
    for e in &resolved.elements {
        let values: Vec<String> = e
            .kind
            .params
            .iter()
            .zip(&e.values)
            .filter(|(p, _)| matches!(p.name, "R" | "Za" | "C" | "L" | "Emax"))
            .map(|(p, v)| format!("{}={v:.5}", p.name))
            .collect();
        println!("  {:<14} {:<24} {:<16} {}", e.name, e.kind.name, e.ports.join(" -> "), values.join(" "));
    }
    println!("states ({}):", system.len());
    for (i, (name, v)) in system.state_names.iter().zip(&system.y0).enumerate() {
        println!("  {i:>3}  {name:<16} initial {v}");
    }
    Ok(())
}

pub fn graph(netlist: &circuitc_model::Netlist) -> Result<(), Failure> {
    let resolved = netlist.resolve()?;
    System::compile(netlist, &resolved)?;
    print!("{}", to_dot(&netlist.name, &resolved.primitives));
    Ok(())
}
