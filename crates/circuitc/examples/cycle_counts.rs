//! Cycles to periodic steady state with and without Anderson acceleration over the paper's
//! designs: the figures in bench/README.md behind `DEFAULT_ANDERSON`,
//! crates/solve/src/periodic.rs and the batch studies' `start` setting.
//!
//!     cargo run --release -p circuitc --example cycle_counts -- search 64
//!     cargo run --release -p circuitc --example cycle_counts -- sobol 256 [--circuit-tolerances]
//!
//! Runs every row of the Saltelli design of that study of models/lung_resection.yaml with N
//! base samples (the same rows as `circuitc run models/lung_resection.yaml --study NAME
//! --samples N`, which does not report cycle counts), with the study's
//! solver settings (`--circuit-tolerances`: the circuit's own), plain (anderson 0), accelerated
//! (the default, 5) and accelerated from the baseline's periodic state (`start: baseline`),
//! and prints the mean and largest cycle counts. Run from the repository root.

use circuitc_analysis::{RunOptions, Simulator};
use circuitc_batch::{search_plan, sobol_plan, Bounds, Sampler, SobolOptions};
use circuitc_model::Netlist;

/// The boxes and solver settings of the `search` and `sobol` studies of models/lung_resection.yaml.
const SEARCH_BOX: &[(&str, f64, f64)] = &[
    ("pulmonary.C", 1.33, 53.33),
    ("pulmonary.Za", 0.00225, 0.075),
    ("pulmonary.R", 0.0225, 0.675),
    ("systemic.C", 0.2667, 7.99),
    ("systemic.Za", 0.015, 0.45),
    ("systemic.R", 0.225, 4.5),
];
const SOBOL_BOX: &[(&str, f64, f64)] = &[
    ("pulmonary.C", 0.667, 13.333),
    ("pulmonary.Za", 7.5e-4, 4.5e-2),
    ("pulmonary.R", 0.0375, 0.375),
    ("RV.Emax", 0.2, 2.0),
    ("RV.Emin", 0.01, 0.16),
];
const STUDY_SOLVER: &[&str] = &["simulation.rtol=1e-4", "simulation.atol=1e-6", "simulation.steady_tol=1e-4"];

fn load() -> Netlist {
    let path = "models/heart_lung.yaml";
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| fail(&format!("{path}: {e} (run from the repository root)")));
    Netlist::from_yaml_str(path, &text).unwrap_or_else(|d| fail(&d.to_string()))
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(2)
}

fn set(n: &mut Netlist, arg: &str) {
    n.set_from_arg(arg).unwrap_or_else(|d| fail(&format!("{arg}: {}", d.message)));
}

/// Cycles of one run to steady state, or None if it failed or did not converge.
fn cycles(n: &Netlist, start: Option<&[f64]>) -> Option<u32> {
    let (mut sim, _) = Simulator::from_netlist(n).ok()?;
    let out = sim.run(&RunOptions::default(), start).ok()?;
    (out.converged == Some(true)).then_some(out.cycles)
}

fn design(study: &str, n: u64, circuit_tolerances: bool) {
    let (bx, plan) = match study {
        "search" => {
            let params = params(SEARCH_BOX);
            let sampler = Sampler::Saltelli { second_order: false, scramble: Some(0), skip: 0 };
            (SEARCH_BOX, search_plan(study, "", &params, &sampler, n).unwrap_or_else(|e| fail(&e.to_string())).0)
        }
        "sobol" => {
            let opts = SobolOptions { base_samples: n, ..Default::default() };
            (SOBOL_BOX, sobol_plan(study, "", &params(SOBOL_BOX), &opts).unwrap_or_else(|e| fail(&e.to_string())).0)
        }
        other => fail(&format!("unknown design `{other}`: expected search or sobol")),
    };
    let mut base = load();
    if !circuit_tolerances {
        for s in STUDY_SOLVER {
            set(&mut base, s);
        }
    }
    // `start: baseline`: every sample from the baseline's periodic state (rescaled by the
    // simulator to the sample's own blood volume).
    let warm = {
        let (mut sim, _) = Simulator::from_netlist(&base).unwrap_or_else(|e| fail(&format!("{e:?}")));
        sim.run(&RunOptions::default(), None).unwrap_or_else(|e| fail(&e.to_string())).final_state
    };
    let mut x = vec![0.0; bx.len()];
    for (label, depth, start) in [("plain", 0, None), ("accelerated", 5, None), ("accelerated, warm start", 5, Some(&warm))] {
        let (mut total, mut most, mut done, mut failed) = (0u64, 0u32, 0u64, 0u64);
        for r in 0..plan.rows {
            (plan.inputs)(r, &mut x);
            let mut net = base.clone();
            set(&mut net, &format!("simulation.anderson={depth}"));
            for ((path, _, _), v) in bx.iter().zip(&x) {
                set(&mut net, &format!("{path}={v:e}"));
            }
            match cycles(&net, start.map(Vec::as_slice)) {
                Some(c) => {
                    total += u64::from(c);
                    most = most.max(c);
                    done += 1;
                }
                None => failed += 1,
            }
        }
        let mean = total as f64 / done.max(1) as f64;
        println!("{study}, N = {n} ({} runs), {label}: {mean:.1} cycles on average, {most} at most, {failed} failed", plan.rows);
    }
}

fn params(bx: &[(&str, f64, f64)]) -> Vec<(String, Bounds)> {
    bx.iter().map(|(p, lo, hi)| (p.to_string(), Bounds::linear(*lo, *hi))).collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let study = args.first().map_or("search", String::as_str);
    let n = args.get(1).map_or(Ok(64), |s| s.parse()).unwrap_or_else(|_| fail("N must be a whole number"));
    design(study, n, args.iter().any(|a| a == "--circuit-tolerances"));
}
