//! Closed Mynard valves frozen by root finding, and per-state tolerances: the seed's metrics
//! stay within 1e-4 of a tight run that integrates every closed valve's leak, with far fewer
//! steps; a frozen valve holds q = xi = 0 only while its pressure drop is not positive; a
//! regurgitant valve never freezes.

mod common;

use circuitc_analysis::{Outcome, RunOptions, Simulator};
use circuitc_compile::System;
use common::*;

/// Run the seed circuit with freezing on or off, at the file's tolerances or tight ones.
fn seed(freezing: bool, tight: bool, waveforms: bool) -> Outcome {
    let netlist = load("models/heart_lung.yaml");
    let mut resolved = netlist.resolve().unwrap_or_else(|d| panic!("{d}"));
    if tight {
        resolved.simulation.rtol = 1e-10;
        resolved.simulation.atol = Some(1e-12);
        resolved.simulation.steady_tol = 1e-9;
    }
    resolved.simulation.freeze_valves = freezing;
    let system = System::compile(&netlist, &resolved).unwrap_or_else(|d| panic!("{d}"));
    let mut sim = Simulator::new(system, &resolved).unwrap_or_else(|e| panic!("{e}"));
    let out = sim.run(&RunOptions { waveforms, ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out.converged, Some(true));
    out
}

#[test]
fn frozen_valves_keep_every_seed_metric_within_1e_4_of_a_tight_run() {
    let truth = seed(false, true, false);
    let fast = seed(true, false, false);
    let mut worst = (0.0, String::new());
    for (name, want) in &truth.metrics.0 {
        let got = fast.metrics.get(name).unwrap();
        let rel = (got - want).abs() / want.abs().max(1e-12);
        if rel > worst.0 {
            worst = (rel, name.clone());
        }
    }
    // Measured: 2.7e-5 (AODP; the leak a frozen valve drops moves CO by 2.3e-5), ~2e-6 before.
    assert!(worst.0 < 1e-4, "worst metric {} off by {:.2e}", worst.1, worst.0);
    eprintln!("worst metric error {:.2e} ({})", worst.0, worst.1);
}

#[test]
fn freezing_and_per_state_tolerances_halve_the_steps() {
    // The old default: no freezing, atol 1e-8 on every state.
    let netlist = load("models/heart_lung.yaml");
    let mut resolved = netlist.resolve().unwrap_or_else(|d| panic!("{d}"));
    resolved.simulation.atol = Some(1e-8);
    resolved.simulation.freeze_valves = false;
    let system = System::compile(&netlist, &resolved).unwrap();
    let old = Simulator::new(system, &resolved).unwrap().run(&RunOptions::default(), None).unwrap();
    let new = seed(true, false, false);
    let per_cycle = |o: &Outcome| o.solver.steps as f64 / f64::from(o.cycles);
    eprintln!("steps per cycle: {:.0} before, {:.0} now", per_cycle(&old), per_cycle(&new));
    // Measured 1,696 -> 796 steps per cycle.
    assert!(per_cycle(&new) < 0.6 * per_cycle(&old), "{} vs {}", per_cycle(&new), per_cycle(&old));
}

#[test]
fn a_frozen_valve_holds_still_only_while_it_is_closed() {
    let out = seed(true, false, true);
    let w = out.waveforms.unwrap();
    let col = |name: &str| w.columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
    for (valve, from, to) in [("MV", "P[la]", "P[lv]"), ("AV", "P[lv]", "P[ao]"), ("TV", "P[ra]", "P[rv]"), ("PV", "P[rv]", "P[pa]")] {
        let (q, xi, a, b) = (col(&format!("{valve}.q")), col(&format!("{valve}.xi")), col(from), col(to));
        let frozen: Vec<&Vec<f64>> = w.rows.iter().filter(|r| r[q] == 0.0 && r[xi] == 0.0).collect();
        // Every valve of the seed is closed for a good part of the beat.
        assert!(frozen.len() * 10 > w.rows.len(), "{valve}: frozen in {} of {} samples", frozen.len(), w.rows.len());
        for r in frozen {
            assert!(r[a] - r[b] <= 1e-6, "{valve} frozen at t = {} with a forward drop {}", r[0], r[a] - r[b]);
        }
    }
}

#[test]
fn a_regurgitant_valve_never_freezes() {
    let text = std::fs::read_to_string(repo_path("models/heart_lung.yaml")).unwrap();
    let leaky = text.replacen("Kvc: 199.9,", "Kvc: 199.9, Mrg: 0.01,", 1);
    assert_ne!(leaky, text);
    let netlist = circuitc_model::Netlist::from_yaml_str("leaky.yaml", &leaky).unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(compile(&netlist).switch_count(), 3, "the aortic valve leaks, so only three valves may freeze");
    assert_eq!(compile(&load("models/heart_lung.yaml")).switch_count(), 4);
}
