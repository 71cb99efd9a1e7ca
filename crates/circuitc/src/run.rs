//! `circuitc run | check | graph` on a circuit file.

use crate::Failure;
use circuitc_analysis::{Outcome, RunMode, RunOptions, SetupError, Simulator};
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
    let (mut sim, resolved) = setup(netlist)?;
    // With --out, the whole run is sampled: the final cycle and the approach to it.
    let opts = RunOptions { cycles, waveforms: out.is_some(), whole_run: whole_run || out.is_some() };
    let started = std::time::Instant::now();
    let outcome = sim.run(&opts, None).map_err(|e| Failure::Run(e.to_string()))?;
    let elapsed = started.elapsed();
    let model = sim.model_info(&netlist.name);
    if let Some(dir) = out {
        write_outputs(dir, path, &outcome, model.clone())
            .map_err(|e| Failure::Run(format!("cannot write results to `{}`: {e}", dir.display())))?;
        crate::plot(dir)?;
    }
    if json {
        // The same document as metrics.json, so a script reads stdout and files alike.
        println!("{}", serde_json::to_string_pretty(&outcome.to_results(Some(model))).unwrap_or_default());
    } else {
        print_metrics(&netlist.name, &outcome, resolved.simulation.duration.unwrap_or(f64::NAN), elapsed);
    }
    for w in &outcome.warnings {
        eprintln!("warning: {w}");
    }
    if outcome.unconverged() {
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

/// "1 cycle", "7 cycles".
fn cycles(n: u32) -> String {
    if n == 1 {
        "1 cycle".to_string()
    } else {
        format!("{n} cycles")
    }
}

fn print_metrics(name: &str, o: &Outcome, duration: f64, elapsed: std::time::Duration) {
    let mut out = std::io::stdout().lock();
    let _ = match (o.mode, o.converged) {
        (RunMode::Transient, _) => writeln!(out, "{name}: transient from t = 0 to {duration} s (a one-off run, no steady state)"),
        (RunMode::FixedCycles, _) => {
            writeln!(out, "{name}: {} (fixed count, change over the last cycle {:.1e})", cycles(o.cycles), o.residual)
        }
        (RunMode::Periodic, Some(true)) => writeln!(out, "{name}: {} (periodic steady state)", cycles(o.cycles)),
        (RunMode::Periodic, _) => writeln!(out, "{name}: {} (NOT converged)", cycles(o.cycles)),
    };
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

pub use circuitc_analysis::metrics::unit_of;

/// metrics.json (metrics, run facts, which columns are which), waveforms.csv (final
/// cycle), waveforms_run.csv (the whole run) and a copy of the circuit file.
fn write_outputs(dir: &Path, circuit: &Path, o: &Outcome, model: circuitc_results::ModelSummary) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let doc = o.to_results(Some(model));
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

/// Six significant digits without trailing zeros, in exponent form outside [1e-3, 1e6): a
/// 1e-6 resistance must not print as 0.00000.
pub fn significant(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    // The exponent after rounding to six digits (9.999995 rounds up to 10).
    let exp: i32 = format!("{v:.5e}").split_once('e').and_then(|(_, e)| e.parse().ok()).unwrap_or(0);
    if (-3..6).contains(&exp) {
        let s = format!("{v:.*}", (5 - exp) as usize);
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.5e}");
        let (mantissa, e) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = if mantissa.contains('.') { mantissa.trim_end_matches('0').trim_end_matches('.') } else { mantissa };
        format!("{mantissa}e{e}")
    }
}

pub fn check(netlist: &circuitc_model::Netlist, path: &Path) -> Result<(), Failure> {
    let resolved = netlist.resolve()?;
    let system = System::compile(netlist, &resolved)?;
    println!("{}: ok", path.display());
    println!("nodes ({}): {}", system.node_names.len(), system.node_names.join(", "));
    println!("elements ({}{}):", resolved.elements.len(), if netlist.transforms.is_empty() { "" } else { ", after transforms" });
    for e in &resolved.elements {
        println!("  {:<14} {:<24} {}", e.name, e.kind.name, e.ports.join(" -> "));
        let values: Vec<String> = e
            .kind
            .params
            .iter()
            .zip(&e.values)
            .zip(&e.waveforms)
            .map(|((p, &v), wave)| {
                let unit = p.dim.to_string();
                let unit = if unit == "1" { String::new() } else { format!(" {unit}") };
                // A waveform's value is the one at t = 0.
                let at = if wave.is_some() { "(t=0)" } else { "" };
                format!("{}{at} = {}{unit}", p.name, significant(v))
            })
            .collect();
        if !values.is_empty() {
            println!("      {}", values.join(", "));
        }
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

#[cfg(test)]
mod tests {
    use super::significant;

    #[test]
    fn significant_digits_keep_small_and_large_values_readable() {
        let cases = [
            (1e-6, "1e-6"),
            (0.0775, "0.0775"),
            (1.1032, "1.1032"),
            (0.2152, "0.2152"),
            (-2.5, "-2.5"),
            (3.0, "3"),
            (0.0, "0"),
            (0.001, "0.001"),
            // Rounding to six digits moves it to the next decade.
            (0.00099999999, "0.001"),
            (9.9999999, "10"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e6"),
            (1e9, "1e9"),
            (0.000123456789, "1.23457e-4"),
        ];
        for (v, want) in cases {
            assert_eq!(significant(v), want, "{v}");
        }
    }
}
