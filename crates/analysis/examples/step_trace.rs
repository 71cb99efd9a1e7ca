//! Where CVODE spends its steps in one cycle of a circuit after 12 cycles: steps per 10 ms
//! bin, the smallest step in each, and which state's weighted local error limited each step.
//! `ATOL_Q` and `ATOL_XI` set separate absolute tolerances for valve flows and openings.
//!
//!     cargo run --release -p circuitc-analysis --example step_trace -- models/heart_lung.yaml [rtol] [atol]

use circuitc_compile::compile_netlist;
use circuitc_model::Netlist;
use circuitc_solve::{Cvode, SolverOptions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).map(String::as_str).unwrap_or("models/heart_lung.yaml");
    let rtol: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1e-6);
    let atol: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(rtol * 1e-2);
    let text = std::fs::read_to_string(path).expect("circuit file");
    let netlist = Netlist::from_yaml_str(path, &text).unwrap_or_else(|d| panic!("{d}"));
    let (resolved, system) = compile_netlist(&netlist).unwrap_or_else(|d| panic!("{d}"));
    let period = resolved.simulation.period;
    let y0 = system.y0.clone();
    let xi_atol: Option<f64> = std::env::var("ATOL_XI").ok().and_then(|v| v.parse().ok());
    let q_atol: Option<f64> = std::env::var("ATOL_Q").ok().and_then(|v| v.parse().ok());
    let atols: Vec<f64> = system
        .state_names
        .iter()
        .map(|s| {
            if s.ends_with(".xi") {
                xi_atol.unwrap_or(atol)
            } else if s.ends_with(".q") {
                q_atol.unwrap_or(atol)
            } else {
                atol
            }
        })
        .collect();
    let mut cv = Cvode::new(system, 0.0, &y0, &SolverOptions { rtol, atol, ..Default::default() }).expect("cvode");
    cv.set_tolerances_per_state(rtol, &atols).expect("tolerances");
    let cycles = 12;
    let mut per_cycle = Vec::new();
    for k in 1..=cycles {
        let before = cv.stats().steps;
        cv.advance_to(period * k as f64).expect("advance");
        per_cycle.push(cv.stats().steps - before);
    }
    println!("steps per cycle: {per_cycle:?}");
    let bins = (period / 0.01).round() as usize;
    let mut count = vec![0u32; bins];
    let mut hmin = vec![f64::INFINITY; bins];
    let mut limiting = std::collections::BTreeMap::new();
    let t_end = period * (cycles + 1) as f64;
    let t_start = cv.t();
    let s0 = cv.stats();
    while cv.t() < t_end - 1e-12 {
        let t = cv.step(t_end).expect("step");
        let b = (((t - t_start) / 0.01) as usize).min(bins - 1);
        count[b] += 1;
        let errs = cv.weighted_local_errors().expect("local errors");
        let worst = (0..errs.len()).max_by(|&i, &j| errs[i].total_cmp(&errs[j])).unwrap_or(0);
        *limiting.entry((b, worst)).or_insert(0u32) += 1;
        hmin[b] = hmin[b].min(cv.last_step());
    }
    let s1 = cv.stats();
    println!(
        "last cycle: {} steps, {} rhs, {} jac, {} setups, {} error-test failures, {} nonlinear failures",
        s1.steps - s0.steps,
        s1.rhs_evals - s0.rhs_evals,
        s1.jac_evals - s0.jac_evals,
        s1.linear_setups - s0.linear_setups,
        s1.error_test_failures - s0.error_test_failures,
        s1.nonlinear_convergence_failures - s0.nonlinear_convergence_failures
    );
    let names = cv.system().state_names.clone();
    let mut by_state = vec![0u32; names.len()];
    for (&(_, s), &c) in &limiting {
        by_state[s] += c;
    }
    println!("steps by the state with the largest weighted local error:");
    for (s, c) in by_state.iter().enumerate() {
        println!("  {:14} {c}", names[s]);
    }
    for b in 0..bins {
        let top: Vec<String> = limiting.iter().filter(|((bb, _), _)| *bb == b).map(|((_, st), c)| format!("{}:{c}", names[*st])).collect();
        println!(
            "{:5.0} ms {:5} steps  hmin {:.2e}  {:24} {}",
            b as f64 * 10.0,
            count[b],
            hmin[b],
            "#".repeat((count[b] / 4) as usize),
            top.join(" ")
        );
    }
}
