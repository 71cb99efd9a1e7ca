//! Circuits with closed-form solutions: RC discharge, an RCR driven by a sinusoidal flow
//! (its steady-state impedance), and an R-L step response. Agreement to 1e-6 relative.

use circuitc_analysis::{RunOptions, Simulator};
use circuitc_model::Netlist;

fn simulate(yaml: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let netlist = Netlist::from_yaml_str("test.yaml", yaml).unwrap_or_else(|d| panic!("{d}"));
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("setup failed"));
    let out = sim.run(&RunOptions { waveforms: true, ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    let w = out.waveforms.expect("waveforms");
    (w.columns, w.rows)
}

fn column(columns: &[String], name: &str) -> usize {
    columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {columns:?}"))
}

#[test]
fn rc_discharge_is_exponential() {
    // C dP/dt = -P / R  =>  P(t) = P0 exp(-t / (R C)).
    let (r, c, p0) = (2.0, 0.5, 80.0);
    let yaml = format!(
        "nodes: [a]\nelements:\n  C1: {{kind: compliance, node: a, C: {c}, init: {{P: {p0}}}}}\n  R1: {{kind: resistor, from: a, to: ground, R: {r}}}\n\
         simulation: {{duration: 3 s, output_step: 0.01 s, rtol: 1e-11, atol: 1e-12}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let p = column(&cols, "P[a]");
    assert_eq!(rows.len(), 301);
    for row in &rows {
        let exact = p0 * (-row[0] / (r * c)).exp();
        assert!((row[p] - exact).abs() <= 1e-6 * exact, "t = {}: {} vs {exact}", row[0], row[p]);
    }
}

#[test]
fn rcr_matches_its_impedance_under_sinusoidal_flow() {
    // Q(t) = Q0 sin(w t) into an RCR to ground. At steady state
    // P_in(t) = Q0 |Z| sin(w t + arg Z),  Z(w) = Za + R / (1 + i w R C).
    let (za, r, c, q0, period) = (0.05, 1.0, 1.2, 100.0, 0.8);
    let w = 2.0 * std::f64::consts::PI / period;
    let yaml = format!(
        "parameters: {{T: {period} s}}\nnodes: [inlet]\nelements:\n  Q: {{kind: flow_source, from: ground, to: inlet, Q: \"{q0}*sin(2*pi*t/T)\"}}\n\
         \x20 W: {{kind: rcr, from: inlet, to: ground, Za: {za}, R: {r}, C: {c}}}\n\
         simulation: {{period: T, steady_tol: 1e-11, max_cycles: 400, output_step: 0.004 s, rtol: 1e-11, atol: 1e-12}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let p = column(&cols, "P[inlet]");
    // Z = Za + R (1 - i w R C) / (1 + (w R C)^2)
    let d = 1.0 + (w * r * c).powi(2);
    let (re, im) = (za + r / d, -r * w * r * c / d);
    let (mag, phase) = ((re * re + im * im).sqrt(), im.atan2(re));
    let amplitude = q0 * mag;
    for row in &rows {
        let exact = amplitude * (w * row[0] + phase).sin();
        assert!((row[p] - exact).abs() <= 1e-6 * amplitude, "t = {}: {} vs {exact}", row[0], row[p]);
    }
}

#[test]
fn rl_step_response() {
    // Pressure step P0 across R then L: L dq/dt = P0 - R q  =>  q = P0/R (1 - exp(-R t / L)).
    let (p0, r, l) = (10.0, 0.5, 0.02);
    let yaml = format!(
        "nodes: [a, b]\nelements:\n  P: {{kind: pressure_source, node: a, P: {p0} mmHg}}\n  R1: {{kind: resistor, from: a, to: b, R: {r}}}\n\
         \x20 L1: {{kind: inertance, from: b, to: ground, L: {l}}}\n\
         simulation: {{duration: 0.3 s, output_step: 0.001 s, rtol: 1e-11, atol: 1e-12}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let q = column(&cols, "L1.q");
    let pb = column(&cols, "P[b]");
    let qinf = p0 / r;
    for row in rows.iter().skip(1) {
        let exact = qinf * (1.0 - (-r * row[0] / l).exp());
        assert!((row[q] - exact).abs() <= 1e-6 * exact.max(1e-3 * qinf), "t = {}: {} vs {exact}", row[0], row[q]);
        // The node between R and L sits at P0 - R q.
        assert!((row[pb] - (p0 - r * row[q])).abs() <= 1e-9 * p0);
    }
}

#[test]
fn a_circuit_without_states_follows_its_sources() {
    // Resistors and sources only: nothing to integrate, the network gives P(t) directly. A
    // flow source into a, R1 from a to b, R2 from b to ground: P[a] = Q (R1 + R2), P[b] = Q R2.
    let (r1, r2) = (2.0, 3.0);
    let yaml = format!(
        "parameters: {{T: 0.8 s}}\nnodes: [a, b]\nelements:\n  Q: {{kind: flow_source, from: ground, to: a, Q: \"10 + 5*sin(2*pi*t/T)\"}}\n\
         \x20 R1: {{kind: resistor, from: a, to: b, R: {r1}}}\n  R2: {{kind: resistor, from: b, to: ground, R: {r2}}}\n\
         simulation: {{period: T, output_step: 0.01 s}}\n"
    );
    let netlist = Netlist::from_yaml_str("test.yaml", &yaml).unwrap_or_else(|d| panic!("{d}"));
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("setup failed"));
    let out = sim.run(&RunOptions { waveforms: true, ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out.cycles, 1, "a circuit without states is periodic from its first cycle");
    assert!(!out.unconverged());
    let w = out.waveforms.expect("waveforms");
    let (t, a, b) = (column(&w.columns, "t"), column(&w.columns, "P[a]"), column(&w.columns, "P[b]"));
    assert_eq!(w.rows.len(), 81);
    for row in &w.rows {
        let q = 10.0 + 5.0 * (2.0 * std::f64::consts::PI * row[t] / 0.8).sin();
        assert!((row[a] - q * (r1 + r2)).abs() < 1e-9 * q * (r1 + r2), "t = {}: P[a] {} against {}", row[t], row[a], q * (r1 + r2));
        assert!((row[b] - q * r2).abs() < 1e-9 * q * r2, "t = {}: P[b] {}", row[t], row[b]);
    }
}
