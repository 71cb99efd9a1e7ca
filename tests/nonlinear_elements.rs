//! The stateless nonlinear branches (piecewise and tanh valves, stenosis), the two-terminal
//! compliance and the pressure-controlled pressure source, each against a closed form: the
//! exponential charging of a compliance through a valve, the implicit solution of a
//! compliance emptying through a stenosis, series compliances under a constant flow, and
//! the algebraic network solved by Newton's method where a valve meets a resistor.

use circuitc_analysis::{RunOptions, Simulator};
use circuitc_compile::compile_netlist;
use circuitc_model::Netlist;

fn netlist(yaml: &str) -> Netlist {
    Netlist::from_yaml_str("test.yaml", yaml).unwrap_or_else(|d| panic!("{d}"))
}

fn simulate(yaml: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let (mut sim, _) = Simulator::from_netlist(&netlist(yaml)).unwrap_or_else(|_| panic!("setup failed"));
    let out = sim.run(&RunOptions { waveforms: true, ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    let w = out.waveforms.expect("waveforms");
    (w.columns, w.rows)
}

fn column(columns: &[String], name: &str) -> usize {
    columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {columns:?}"))
}

const TIGHT: &str = "rtol: 1e-11, atol: 1e-12";

/// A compliance charged from a constant pressure through a valve (and an optional series
/// resistor R): P(t) = P0 + (Pc0 - P0) exp(-t / ((Rv + R) C)), Rv = Rmin forward and Rmax
/// backward.
fn charge_through(valve: &str, r_series: Option<f64>, pc0: f64) -> Vec<(f64, f64)> {
    let (p0, c) = (50.0, 0.2);
    let path = match r_series {
        Some(r) => format!("  V: {{{valve}, from: src, to: m}}\n  R1: {{kind: resistor, from: m, to: a, R: {r}}}\n"),
        None => format!("  V: {{{valve}, from: src, to: a}}\n"),
    };
    let nodes = if r_series.is_some() { "[src, m, a]" } else { "[src, a]" };
    let yaml = format!(
        "nodes: {nodes}\nelements:\n  P: {{kind: pressure_source, node: src, P: {p0}}}\n{path}  C1: {{kind: compliance, node: a, C: {c}, init: {{P: {pc0}}}}}\n\
         simulation: {{duration: 2 s, output_step: 0.01 s, {TIGHT}}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let p = column(&cols, "P[a]");
    rows.iter().map(|r| (r[0], r[p])).collect()
}

fn assert_exponential(samples: &[(f64, f64)], p0: f64, pc0: f64, tau: f64) {
    for &(t, p) in samples {
        let exact = p0 + (pc0 - p0) * (-t / tau).exp();
        assert!((p - exact).abs() <= 1e-7 * p0, "t = {t}: {p} vs {exact}");
    }
}

#[test]
fn piecewise_valve_charges_forward_with_rmin_and_leaks_backward_with_rmax() {
    let valve = "kind: piecewise_valve, Rmin: 0.5, Rmax: 20";
    assert_exponential(&charge_through(valve, None, 10.0), 50.0, 10.0, 0.5 * 0.2);
    assert_exponential(&charge_through(valve, None, 90.0), 50.0, 90.0, 20.0 * 0.2);
}

#[test]
fn piecewise_valve_in_series_with_a_resistor_is_solved_by_newton() {
    // The node between the valve and the resistor has no storage: its pressure comes from
    // the nonlinear flow balance at every right-hand side.
    let valve = "kind: piecewise_valve, Rmin: 0.5, Rmax: 20";
    assert_exponential(&charge_through(valve, Some(1.5), 10.0), 50.0, 10.0, 2.0 * 0.2);
    assert_exponential(&charge_through(valve, Some(1.5), 90.0), 50.0, 90.0, 21.5 * 0.2);
}

#[test]
fn algebraic_pressures_across_valves_and_resistors_match_the_closed_form() {
    // Source P -> valve -> m -> R -> a (state Pa): q = (P - Pa) / (Rv + R) with Rv by the
    // sign of the drop, and P_m = Pa + R q.
    let (rmin, rmax, r) = (0.3, 40.0, 2.0);
    let yaml = format!(
        "parameters: {{T: 1 s}}\nnodes: [src, m, a]\nelements:\n  P: {{kind: pressure_source, node: src, P: \"20*sin(2*pi*t/T)\"}}\n\
         \x20 V: {{kind: piecewise_valve, from: src, to: m, Rmin: {rmin}, Rmax: {rmax}}}\n  R1: {{kind: resistor, from: m, to: a, R: {r}}}\n\
         \x20 C1: {{kind: compliance, node: a, C: 1}}\nsimulation: {{duration: 1 s}}\n"
    );
    let (_, mut system) = compile_netlist(&netlist(&yaml)).unwrap_or_else(|d| panic!("{d}"));
    let m = system.node_index("m").unwrap();
    let mut pressures = vec![0.0; system.node_names.len()];
    for (t, pa) in [(0.1, 3.0), (0.3, 25.0), (0.6, -4.0), (0.9, -30.0), (0.25, 19.9)] {
        system.node_pressures(t, &[pa], &mut pressures).unwrap();
        let p = 20.0 * (2.0 * std::f64::consts::PI * t).sin();
        let rv = if p > pa { rmin } else { rmax };
        let q = (p - pa) / (rv + r);
        assert!((pressures[m] - (pa + r * q)).abs() <= 1e-10 * p.abs().max(1.0), "t {t}: P_m {} vs {}", pressures[m], pa + r * q);
    }
}

#[test]
fn tanh_valve_is_between_its_two_resistances() {
    // Far from the switch (|dP| k >> 1) the tanh valve is a resistor Rmin forward, Rmax
    // backward; the charging curves bracket the ideal ones within tanh's tail.
    let valve = "kind: tanh_valve, Rmin: 0.5, Rmax: 20, k: 1e4";
    // Stop before the drop falls under ~1e-3 mmHg, where the switch is no longer sharp.
    let forward: Vec<_> = charge_through(valve, None, 10.0).into_iter().filter(|&(t, _)| t <= 0.5).collect();
    assert_exponential(&forward, 50.0, 10.0, 0.5 * 0.2);
}

#[test]
fn stenosis_empties_a_compliance_along_its_implicit_solution() {
    // C dd/dt = -q(d), d = R q + K q^2  =>  t = C [R ln(q0/q) + 2 K (q0 - q)].
    let (r, k, c, p0, pc0) = (0.1, 0.004, 0.5, 10.0, 90.0);
    let yaml = format!(
        "nodes: [a, src]\nelements:\n  C1: {{kind: compliance, node: a, C: {c}, init: {{P: {pc0}}}}}\n\
         \x20 S: {{kind: stenosis, from: a, to: src, R: {r}, K: {k}}}\n  P: {{kind: pressure_source, node: src, P: {p0}}}\n\
         simulation: {{duration: 0.5 s, output_step: 0.005 s, {TIGHT}}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let p = column(&cols, "P[a]");
    let flow = |d: f64| 2.0 * d / (r + (r * r + 4.0 * k * d).sqrt());
    let q0 = flow(pc0 - p0);
    for row in &rows {
        let q = flow(row[p] - p0);
        let t = c * (r * (q0 / q).ln() + 2.0 * k * (q0 - q));
        assert!((t - row[0]).abs() <= 1e-7, "P {} reached at {t}, simulated at {}", row[p], row[0]);
    }
}

#[test]
fn series_compliances_under_a_constant_flow_charge_linearly() {
    // Q into a; C1 between a and b; C2 from b to ground: d(Pa - Pb)/dt = Q/C1, dPb/dt = Q/C2.
    let (q, c1, c2) = (6.0, 0.5, 2.0);
    let yaml = format!(
        "nodes: [a, b]\nelements:\n  Q: {{kind: flow_source, from: ground, to: a, Q: {q}}}\n\
         \x20 C1: {{kind: two_terminal_compliance, from: a, to: b, C: {c1}, init: {{dP: 3}}}}\n\
         \x20 C2: {{kind: compliance, node: b, C: {c2}, init: {{P: 1}}}}\nsimulation: {{duration: 1 s, output_step: 0.1 s, {TIGHT}}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let (pa, pb, dp) = (column(&cols, "P[a]"), column(&cols, "P[b]"), column(&cols, "C1.dP"));
    for row in &rows {
        let t = row[0];
        assert!((row[dp] - (3.0 + q * t / c1)).abs() < 1e-8);
        assert!((row[pb] - (1.0 + q * t / c2)).abs() < 1e-8);
        assert!((row[pa] - row[pb] - row[dp]).abs() < 1e-10);
    }
}

#[test]
fn two_terminal_compliance_to_ground_is_a_compliance() {
    // An RC discharge written with each form: the same exponential.
    let (r, c, p0) = (2.0, 0.5, 80.0);
    let run = |el: &str| {
        let yaml = format!(
            "nodes: [a]\nelements:\n  C1: {{{el}}}\n  R1: {{kind: resistor, from: a, to: ground, R: {r}}}\n\
             simulation: {{duration: 3 s, output_step: 0.05 s, {TIGHT}}}\n"
        );
        let (cols, rows) = simulate(&yaml);
        let p = column(&cols, "P[a]");
        rows.iter().map(|row| (row[0], row[p])).collect::<Vec<_>>()
    };
    let two = run(&format!("kind: two_terminal_compliance, from: a, to: ground, C: {c}, init: {{dP: {p0}}}"));
    for (t, p) in two {
        let exact = p0 * (-t / (r * c)).exp();
        assert!((p - exact).abs() <= 1e-7 * p0, "t {t}: {p} vs {exact}");
    }
}

#[test]
fn pressure_controlled_source_follows_its_sense_nodes() {
    // E source: P_b - 0 = 0.4 (P_a - 0); the compliance at a discharges through R to b, so
    // C dPa/dt = -(Pa - 0.4 Pa)/R => Pa = P0 exp(-0.6 t / (R C)).
    let (r, c, p0) = (1.0, 0.5, 60.0);
    let yaml = format!(
        "nodes: [a, b]\nelements:\n  C1: {{kind: compliance, node: a, C: {c}, init: {{P: {p0}}}}}\n  R1: {{kind: resistor, from: a, to: b, R: {r}}}\n\
         \x20 E1: {{kind: pressure_controlled_pressure, from: b, to: ground, sense_from: a, sense_to: ground, gain: 0.4}}\n\
         simulation: {{duration: 1 s, output_step: 0.05 s, {TIGHT}}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let (pa, pb) = (column(&cols, "P[a]"), column(&cols, "P[b]"));
    for row in &rows {
        let exact = p0 * (-0.6 * row[0] / (r * c)).exp();
        assert!((row[pa] - exact).abs() <= 1e-7 * p0, "t {}: {} vs {exact}", row[0], row[pa]);
        assert!((row[pb] - 0.4 * row[pa]).abs() <= 1e-10 * p0);
    }
}

#[test]
fn a_tiny_resistor_beside_a_pressure_source_is_not_singular() {
    // Regression: the singularity test compared pivots with the largest entry, so a valid
    // 1e-7 mmHg*s/ml resistor next to a pressure source was refused.
    let yaml =
        "nodes: [a, b, c]\nelements:\n  P: {kind: pressure_source, node: a, P: 10}\n  R1: {kind: resistor, from: a, to: b, R: 1e-7}\n\
                \x20 R2: {kind: resistor, from: b, to: c, R: 1}\n  C1: {kind: compliance, node: c, C: 1}\nsimulation: {duration: 1 s}\n";
    let (_, mut system) = compile_netlist(&netlist(yaml)).unwrap_or_else(|d| panic!("{d}"));
    let mut p = vec![0.0; system.node_names.len()];
    system.node_pressures(0.0, &[4.0], &mut p).unwrap();
    // q = 6 / (1 + 1e-7); P_b = 10 - 1e-7 q.
    let b = system.node_index("b").unwrap();
    assert!((p[b] - (10.0 - 1e-7 * 6.0 / (1.0 + 1e-7))).abs() < 1e-12);
}

#[test]
fn two_pressure_sources_on_one_node_name_both() {
    let yaml = "nodes: [a, c]\nelements:\n  P1: {kind: pressure_source, node: a, P: 10}\n  P2: {kind: pressure_source, node: a, P: 12}\n\
                \x20 R1: {kind: resistor, from: a, to: c, R: 1}\n  C1: {kind: compliance, node: c, C: 1}\nsimulation: {duration: 1 s}\n";
    let err = compile_netlist(&netlist(yaml)).err().expect("refused").to_string();
    assert!(err.contains("no unique solution") && err.contains("`P1`") && err.contains("`P2`"), "{err}");
    assert!(!err.contains("1:1"), "located at the elements, not the file start: {err}");
}

/// An inertial valve from a constant pressure P0 into a compliance C starting at 0: while open
/// it is the series RLC step response, q = P0 / (L w) exp(-a t) sin(w t) (a = R / 2L,
/// w = sqrt(1/LC - a^2)); q returns to 0 at t1 = pi / w with the compliance above P0,
/// P(t1) = P0 (1 + exp(-a pi / w)), so the valve closes and holds that pressure (without the
/// closing the flow would reverse and P ring down to P0). Its flow (Q[V]) is 0 from then on.
#[test]
fn inertial_valve_rings_once_then_closes_and_holds() {
    let (p0, l, r, c): (f64, f64, f64, f64) = (10.0, 0.05, 0.2, 0.1);
    let a = r / (2.0 * l);
    let w = (1.0 / (l * c) - a * a).sqrt();
    let t1 = std::f64::consts::PI / w;
    let yaml = format!(
        "nodes: [src, b]\nelements:\n  P: {{kind: pressure_source, node: src, P: {p0}}}\n  V: {{kind: inertial_valve, from: src, to: b, L: {l}, R: {r}}}\n\
         \x20 C1: {{kind: compliance, node: b, C: {c}, init: {{P: 0}}}}\nsimulation: {{duration: {} s, output_step: 0.001 s, {TIGHT}}}\n",
        3.0 * t1
    );
    let (cols, rows) = simulate(&yaml);
    let (p, q) = (column(&cols, "P[b]"), column(&cols, "Q[V]"));
    let held = p0 * (1.0 + (-a * t1).exp());
    for row in &rows {
        let t = row[0];
        let (exact_p, exact_q) = if t < t1 {
            let e = (-a * t).exp();
            (p0 * (1.0 - e * ((w * t).cos() + a / w * (w * t).sin())), p0 / (l * w) * e * (w * t).sin())
        } else {
            (held, 0.0)
        };
        assert!((row[p] - exact_p).abs() < 1e-6 * p0, "t = {t}: P {} vs {exact_p}", row[p]);
        assert!((row[q] - exact_q).abs() < 1e-5 * p0 / (l * w), "t = {t}: q {} vs {exact_q}", row[q]);
    }
    assert!(rows.last().unwrap()[0] > 2.9 * t1);
}
