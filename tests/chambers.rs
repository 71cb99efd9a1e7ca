//! The activated chamber kinds and tabulated waveforms, end to end (netlist -> compiled
//! system -> CVODE), against closed forms and conservation laws; and the located errors of
//! bad tables and of a chamber outlet without its inertance.

use circuitc_analysis::{RunOptions, Simulator};
use circuitc_model::Netlist;
use std::path::{Path, PathBuf};

fn netlist_at(path: &Path, yaml: &str) -> Netlist {
    std::fs::write(path, yaml).unwrap();
    let file = circuitc_syntax::read_source(path).unwrap();
    let ast = circuitc_syntax::parse_circuit_yaml(&file).unwrap_or_else(|d| panic!("{d}"));
    Netlist::from_ast(&ast).unwrap_or_else(|d| panic!("{d}"))
}

fn run(netlist: &Netlist) -> (Vec<String>, Vec<Vec<f64>>) {
    let (mut sim, _) = Simulator::from_netlist(netlist).unwrap_or_else(|_| panic!("setup failed"));
    let out = sim.run(&RunOptions { waveforms: true, ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    let w = out.waveforms.expect("waveforms");
    (w.columns, w.rows)
}

fn simulate(yaml: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    run(&Netlist::from_yaml_str("test.yaml", yaml).unwrap_or_else(|d| panic!("{d}")))
}

fn column(columns: &[String], name: &str) -> usize {
    columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {columns:?}"))
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("circuitc-chambers-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The error `resolve` gives, rendered with its location.
fn resolve_error(netlist: &Netlist) -> String {
    match netlist.resolve() {
        Ok(_) => panic!("expected an error"),
        Err(d) => {
            let (line, col) = d.span.as_ref().expect("a located error").line_col();
            format!("{}:{line}:{col}: {}", d.span.as_ref().unwrap().file.name, d.message)
        }
    }
}

#[test]
fn cosine_chamber_through_a_resistor_has_mean_pressure_of_the_source() {
    // A chamber filled through R from a constant Ps. In a periodic state the volume returns,
    // so the mean flow (Ps - P)/R is zero: the mean chamber pressure is Ps exactly. And P is
    // E(t) (V - V0) with svZeroDSolver's piecewise cosine at every output point.
    let (ps, r, emax, emin, v0, period) = (12.0, 0.05, 2.0, 0.1, 8.0, 1.0);
    let yaml = format!(
        "parameters: {{T: {period} s}}\nnodes: [lv, src]\nelements:\n\
         \x20 LV: {{kind: chamber_cosine, node: lv, Emax: {emax}, Emin: {emin}, V0: {v0}, contract_start: 0.207 s,\n\
         \x20       contract_duration: 0.08925 s, relax_start: 0.29625 s, relax_duration: 0.26975 s, init: {{V: 100 ml}}}}\n\
         \x20 R1: {{kind: resistor, from: src, to: lv, R: {r}}}\n\
         \x20 S: {{kind: pressure_source, node: src, P: {ps}}}\n\
         simulation: {{period: T, steady_tol: 1e-10, max_cycles: 400, output_step: 1 ms, rtol: 1e-10, atol: 1e-10}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let (v, p) = (column(&cols, "LV.V"), column(&cols, "P[lv]"));
    let t0 = rows[0][0];
    let act = |t: f64| {
        let s = (t - 0.207).rem_euclid(period);
        if s < 0.08925 {
            return 0.5 * (1.0 - (std::f64::consts::PI * s / 0.08925).cos());
        }
        let s = (t - 0.29625).rem_euclid(period);
        if s < 0.26975 {
            0.5 * (1.0 + (std::f64::consts::PI * s / 0.26975).cos())
        } else {
            0.0
        }
    };
    for row in &rows {
        let e = emin + (emax - emin) * act(row[0]);
        assert!((row[p] - e * (row[v] - v0)).abs() < 1e-9 * row[p].abs().max(1.0), "t = {}", row[0]);
    }
    // Mean over the final cycle by the trapezoidal rule on the 1 ms grid (rows span t0..t0+T).
    assert!((rows.last().unwrap()[0] - t0 - period).abs() < 1e-9);
    let mean: f64 = rows.windows(2).map(|w| 0.5 * (w[0][p] + w[1][p]) * (w[1][0] - w[0][0])).sum::<f64>() / period;
    // The activation's kinks limit the trapezoidal rule to about 1e-6 here.
    assert!((mean - ps).abs() < 1e-5 * ps, "mean P {mean} vs {ps}");
}

#[test]
fn exponential_passive_chamber_fills_as_its_closed_form() {
    // a = 0: P = A (exp(B x) - 1), x = V - V0, and R dx/dt = Ps - P. With w = exp(-B x) the
    // equation is linear: R dw/dt = B (A - (Ps + A) w), so w(t) = A/c + (w0 - A/c) exp(-B c t / R)
    // with c = Ps + A.
    let (a, b, v0, vi, ps, r): (f64, f64, f64, f64, f64, f64) = (0.8, 0.04, 10.0, 15.0, 6.0, 0.2);
    let yaml = format!(
        "nodes: [lv, src]\nelements:\n\
         \x20 LV: {{kind: chamber_waveform, node: lv, Emax: 1, Emin: 0, A: {a} mmHg, B: {b} /ml, V0: {v0}, a: 0, init: {{V: {vi}}}}}\n\
         \x20 R1: {{kind: resistor, from: src, to: lv, R: {r}}}\n\
         \x20 S: {{kind: pressure_source, node: src, P: {ps}}}\n\
         simulation: {{duration: 2 s, output_step: 0.01 s, rtol: 1e-11, atol: 1e-12}}\n"
    );
    let (cols, rows) = simulate(&yaml);
    let v = column(&cols, "LV.V");
    let c = ps + a;
    let w0 = (-b * (vi - v0)).exp();
    for row in &rows {
        let w = a / c + (w0 - a / c) * (-b * c * row[0] / r).exp();
        let exact = v0 - w.ln() / b;
        assert!((row[v] - exact).abs() < 1e-7 * exact, "t = {}: {} vs {exact}", row[0], row[v]);
    }
}

#[test]
fn outflow_inertance_oscillates_with_the_chamber_elastance() {
    // A passive chamber (a = 0, P = Emin (V - V0)) emptying through its outflow inertance into
    // a constant Ps: dV/dt = -q, L dq/dt = P - Ps, so V oscillates about V0 + Ps/Emin with
    // omega = sqrt(Emin / L): V(t) = V0 + Ps/Emin + (Vi - V0 - Ps/Emin) cos(omega t).
    let (emin, l, v0, vi, ps): (f64, f64, f64, f64, f64) = (0.5, 0.02, 10.0, 60.0, 8.0);
    let yaml = format!(
        "nodes: [lv, ao]\nelements:\n\
         \x20 LV: {{kind: chamber_two_hill, node: lv, out: ao, L: {l}, Emax: 0.5, Emin: {emin}, V0: {v0}, tau1: 0.2, tau2: 0.3, m1: 1.3, m2: 20,\n\
         \x20       T: 1 s, init: {{V: {vi}}}}}\n\
         \x20 S: {{kind: pressure_source, node: ao, P: {ps}}}\n\
         simulation: {{duration: 1 s, output_step: 0.005 s, rtol: 1e-11, atol: 1e-12}}\n"
    );
    // Emax = Emin: the activation changes nothing, so the law is linear and time-invariant.
    let (cols, rows) = simulate(&yaml);
    let (v, q) = (column(&cols, "LV.V"), column(&cols, "LV.q"));
    let omega = (emin / l).sqrt();
    let centre = v0 + ps / emin;
    for row in &rows {
        let exact = centre + (vi - centre) * (omega * row[0]).cos();
        assert!((row[v] - exact).abs() < 1e-6 * (vi - centre), "t = {}: {} vs {exact}", row[0], row[v]);
        let q_exact = (vi - centre) * omega * (omega * row[0]).sin();
        assert!((row[q] - q_exact).abs() < 1e-6 * (vi - centre) * omega, "t = {}", row[0]);
    }
}

/// The volume a linearly interpolated flow table delivers by time t: the integral of the
/// piecewise-linear curve, periodic with `period`.
fn linear_integral(ts: &[f64], qs: &[f64], period: f64, t: f64) -> f64 {
    let n = ts.len();
    let mut pts: Vec<(f64, f64)> = ts.iter().copied().zip(qs.iter().copied()).collect();
    pts.push((ts[0] + period, qs[0]));
    let q_at = |x: f64| {
        let x = ts[0] + (x - ts[0]).rem_euclid(period);
        let i = (0..n).rev().find(|&i| pts[i].0 <= x).unwrap();
        let ((ta, qa), (tb, qb)) = (pts[i], pts[i + 1]);
        qa + (qb - qa) * (x - ta) / (tb - ta)
    };
    // Exact for piecewise-linear integrands: Simpson's rule on each piece between breakpoints.
    let mut breaks: Vec<f64> = vec![0.0, t];
    for k in 0..=((t / period).ceil() as usize) {
        for &(tp, _) in &pts {
            let x = tp + k as f64 * period;
            if x > 0.0 && x < t {
                breaks.push(x);
            }
        }
    }
    breaks.sort_by(f64::total_cmp);
    breaks.windows(2).map(|w| (w[1] - w[0]) / 6.0 * (q_at(w[0]) + 4.0 * q_at(0.5 * (w[0] + w[1])) + q_at(w[1]))).sum()
}

#[test]
fn tabulated_inflow_fills_a_compliance_by_its_integral() {
    // Q(t) from a table into a compliance: C P(t) = integral of Q, exactly piecewise quadratic
    // for linear interpolation. The same table inline and from a CSV file next to the circuit,
    // in ms and ml/min by its header.
    let c = 1.5;
    let (ts, qs, period) = ([0.0, 0.1, 0.25, 0.4], [5.0, 60.0, -10.0, 0.0], 0.8);
    let d = dir();
    std::fs::write(d.join("inflow.csv"), "# measured\ntime [ms], Q [ml/min]\n0, 300\n100, 3600\n250, -600\n400, 0\n").unwrap();
    for (name, q) in [
        ("inline", "table([0, 0.1, 0.25, 0.4] s, [5, 60, -10, 0] ml/s, period = T)".to_string()),
        ("csv", "table(\"inflow.csv\", period = T)".to_string()),
    ] {
        let yaml = format!(
            "parameters: {{T: {period} s}}\nnodes: [a]\nelements:\n\
             \x20 Q: {{kind: flow_source, from: ground, to: a, Q: '{q}'}}\n\
             \x20 C1: {{kind: compliance, node: a, C: {c}}}\n\
             simulation: {{duration: 2 s, output_step: 0.01 s, rtol: 1e-11, atol: 1e-12}}\n"
        );
        let netlist = netlist_at(&d.join(format!("{name}.yaml")), &yaml);
        let (cols, rows) = run(&netlist);
        let p = column(&cols, "P[a]");
        for row in &rows {
            let exact = linear_integral(&ts, &qs, period, row[0]) / c;
            assert!((row[p] - exact).abs() < 1e-6 * 20.0, "{name}: t = {}: {} vs {exact}", row[0], row[p]);
        }
    }
}

#[test]
fn bad_tables_and_chamber_outlets_are_located() {
    let d = dir();
    std::fs::write(d.join("unsorted.csv"), "t, q\n0, 1\n0.2, 2\n0.1, 3\n").unwrap();
    let circuit = |name: &str, q: &str| {
        let yaml = format!(
            "parameters: {{T: 0.8 s}}\nnodes: [a]\nelements:\n  C1: {{kind: compliance, node: a, C: 1}}\n  Q: {{kind: flow_source, from: ground, to: a,\n      Q: '{q}'}}\nsimulation: {{duration: 1 s}}\n"
        );
        netlist_at(&d.join(format!("{name}.yaml")), &yaml)
    };
    // Line 6 holds the value; its text starts at column 11, inside the quotes. Each case names
    // the text the error must point at.
    let cases: &[(&str, &str, &str, &str)] = &[
        ("repeated", "table([0, 0.1, 0.1] s, [1, 2, 3])", "0.1] s", "the time 0.1 is repeated"),
        ("unsorted", "table([0, 0.3, 0.2], [1, 2, 3])", "0.2]", "not increasing: 0.2 comes after 0.3"),
        ("lengths", "table([0, 0.1, 0.2], [1, 2])", "[1, 2]", "3 times but 2 values"),
        ("missing", "table(\"nowhere.csv\")", "\"nowhere", "cannot read the table `nowhere.csv`"),
        ("longer", "table([0, 0.5, 0.9] s, [1, 2, 3], period = T)", "T)", "span 0.9 s, more than the period of 0.8 s"),
        ("open", "table([0, 0.4, 0.8] s, [1, 2, 3], period = T)", "T)", "must repeat the first value (1), but it is 3"),
        ("csv", "table(\"unsorted.csv\")", "\"unsorted", "unsorted.csv:4: the times are not increasing"),
        ("units", "table([0, 1] ml, [1, 2])", "[0, 1] ml", "times must be time (s), but `[0, 1] ml` is volume"),
    ];
    for (name, q, marker, needle) in cases {
        let e = resolve_error(&circuit(name, q));
        let at = format!("{name}.yaml:6:{}:", 11 + q.find(marker).unwrap());
        assert!(e.contains(&at) && e.contains(needle), "{name}: expected `{at}` and `{needle}` in: {e}");
    }

    // Shape errors of the call are found on reading the file.
    let yaml = "nodes: [a]\nelements:\n  C1: {kind: compliance, node: a, C: 1}\n  Q: {kind: flow_source, from: ground, to: a,\n      Q: 'table([0, 1], [1, 2], interp = cubic)'}\n";
    let e = Netlist::from_yaml_str("interp.yaml", yaml).unwrap_err().0.remove(0);
    assert_eq!(e.span.as_ref().unwrap().line_col(), (5, 42), "{}", e.message);
    assert!(e.message.contains("`interp` is `linear` or `spline`"), "{}", e.message);

    // A chamber's outlet comes with its inertance, and the inertance with the outlet.
    let chamber = |name: &str, extra: &str| {
        let yaml = format!(
            "parameters: {{T: 0.8 s}}\nnodes: [lv, ao]\nelements:\n  LV: {{kind: chamber_waveform, node: lv, Emax: 2, Emin: 0.1, a: 0,\n      {extra}}}\n  R: {{kind: resistor, from: lv, to: ao, R: 1}}\n  S: {{kind: pressure_source, node: ao, P: 5}}\n"
        );
        netlist_at(&d.join(format!("{name}.yaml")), &yaml)
    };
    let e = resolve_error(&chamber("no_l", "out: ao"));
    assert!(e.contains("no_l.yaml:4:3:") && e.contains("connects its port `out`, which needs `L` > 0"), "{e}");
    let e = resolve_error(&chamber("no_out", "L: 0.01"));
    assert!(e.contains("no_out.yaml:5:10:") && e.contains("`LV.L` is 0.01, but the port `out` it leads to is not connected"), "{e}");
}
