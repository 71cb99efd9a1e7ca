//! One simulation of models/heart_lung.yaml: the paper's protocol (11 cycles from the initial
//! state), to periodic steady state, and to steady state from a warm start.
//!
//!     cargo bench -p circuitc-analysis --bench seed_model
//!
//! Each benchmark reuses one CVODE instance, as the batch studies do.

use circuitc_analysis::{RunOptions, Simulator};
use circuitc_model::Netlist;
use criterion::{criterion_group, criterion_main, Criterion};

fn seed() -> Netlist {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/heart_lung.yaml");
    let text = std::fs::read_to_string(path).expect("models/heart_lung.yaml");
    Netlist::from_yaml_str("heart_lung.yaml", &text).unwrap_or_else(|d| panic!("{d}"))
}

fn bench(c: &mut Criterion) {
    let netlist = seed();
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("setup"));
    let eleven = RunOptions { cycles: Some(11), ..Default::default() };
    let steady = RunOptions::default();
    for (name, opts) in [("11 cycles", &eleven), ("steady state", &steady)] {
        let o = sim.run(opts, None).expect("run");
        eprintln!("{name}: {} cycles, {} steps, {} rhs, {} jacobians", o.cycles, o.solver.steps, o.solver.rhs_evals, o.solver.jac_evals);
    }
    let warm = sim.run(&steady, None).expect("run").final_state;
    let o = sim.run(&steady, Some(&warm)).expect("run");
    eprintln!("warm steady state: {} cycles, {} steps", o.cycles, o.solver.steps);

    let mut g = c.benchmark_group("heart_lung");
    g.sample_size(20);
    g.bench_function("11 cycles from the initial state", |b| b.iter(|| sim.run(&eleven, None).expect("run")));
    g.bench_function("to periodic steady state", |b| b.iter(|| sim.run(&steady, None).expect("run")));
    g.bench_function("to steady state from a warm start", |b| b.iter(|| sim.run(&steady, Some(&warm)).expect("run")));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
