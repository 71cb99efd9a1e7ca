//! Every element's flow in the output and as metrics (against closed forms), roles instead of
//! element names (a renamed seed circuit reports and draws the same), and the waveform files'
//! time column (each grid time once).

mod common;

use circuitc_analysis::{RunOptions, Simulator};
use circuitc_model::{Netlist, Role};
use common::*;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("circuitc-flows-roles-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn metrics_of(yaml: &str) -> circuitc_analysis::Metrics {
    let netlist = Netlist::from_yaml_str("test.yaml", yaml).unwrap_or_else(|d| panic!("{d}"));
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("setup failed"));
    sim.run(&RunOptions::default(), None).unwrap_or_else(|e| panic!("{e}")).metrics
}

/// Q(t) = Q0 + A sin(w t) into node `a`, which has a compliance C and drains through an RCR
/// (Za, C2, R) to ground.
fn driven(q0: f64, a: f64, flows: &str) -> String {
    format!(
        "parameters: {{T: 0.8 s}}\nnodes: [a]\nelements:\n  src: {{kind: flow_source, from: ground, to: a, Q: \"{q0} + {a}*sin(2*pi*t/T)\"}}\n\
         \x20 Ca: {{kind: compliance, node: a, C: 0.5}}\n  W: {{kind: rcr, from: a, to: ground, Za: 0.05, R: 1.2, C: 1.5}}\n\
         simulation: {{period: T, steady_tol: 1e-10, max_cycles: 500, rtol: 1e-10, atol: 1e-10}}\nmetrics: {{flows: [{flows}]}}\n"
    )
}

#[test]
fn flow_metrics_of_a_sinusoidal_source_and_its_load_match_the_closed_form() {
    let (q0, a) = (80.0, 30.0);
    let m = metrics_of(&driven(q0, a, "src, W, W.R"));
    let get = |k: &str| m.get(k).unwrap_or_else(|| panic!("no metric {k} in {:?}", m.names().collect::<Vec<_>>()));
    // The source: exactly its waveform (its peaks fall on the grid: T/4 and 3T/4 of 1000 steps).
    assert!((get("Qmean_src") - q0).abs() < 1e-9 * q0, "{}", get("Qmean_src"));
    assert!((get("Qmax_src") - (q0 + a)).abs() < 1e-9 * q0);
    assert!((get("Qmin_src") - (q0 - a)).abs() < 1e-9 * q0);
    // At periodic steady state no compliance gains volume over a cycle: every series element
    // carries the mean inflow. `W` is the RCR's inflow (its Za), `W.R` its outflow.
    for name in ["W", "W.R"] {
        let mean = get(&format!("Qmean_{name}"));
        assert!((mean - q0).abs() < 1e-6 * q0, "{name}: mean {mean} vs {q0}");
    }
    // The outflow's amplitude: the source current divided between Ca, C2 and R. With
    // admittances Ya = i w Ca, the RCR impedance Z = Za + R / (1 + i w R C2):
    // q_in = A / (1 + Ya Z);  q_R = q_in / (1 + i w R C2).
    let w = 2.0 * PI / 0.8;
    let (za, r, c2, ca) = (0.05, 1.2, 1.5, 0.5);
    let mul = |x: (f64, f64), y: (f64, f64)| (x.0 * y.0 - x.1 * y.1, x.0 * y.1 + x.1 * y.0);
    let div = |x: (f64, f64), y: (f64, f64)| {
        let d = y.0 * y.0 + y.1 * y.1;
        ((x.0 * y.0 + x.1 * y.1) / d, (x.1 * y.0 - x.0 * y.1) / d)
    };
    let rc = (1.0, w * r * c2);
    let z = {
        let (re, im) = div((r, 0.0), rc);
        (za + re, im)
    };
    let yz = mul((0.0, w * ca), z);
    let q_in = div((a, 0.0), (1.0 + yz.0, yz.1));
    let q_r = div(q_in, rc);
    for (name, q) in [("W", q_in), ("W.R", q_r)] {
        let amp = (q.0 * q.0 + q.1 * q.1).sqrt();
        // The grid of 1000 points per cycle misses a peak by at most amp (1 - cos(pi/1000)).
        let tol = amp * 5e-6 + 1e-6;
        let (max, min) = (get(&format!("Qmax_{name}")), get(&format!("Qmin_{name}")));
        assert!((max - (q0 + amp)).abs() < tol, "{name}: max {max} vs {}", q0 + amp);
        assert!((min - (q0 - amp)).abs() < tol, "{name}: min {min} vs {}", q0 - amp);
    }
}

#[test]
fn steady_flow_through_resistors_in_series_and_parallel() {
    // 12 ml/s into a node that drains through R1 (2) in parallel with R2 then R3 (1 + 3): the
    // parallel branches split the flow by their conductances, 2/3 and 1/3 (a compliance gives
    // the node its state, and starts at the steady pressure 12 / (1/2 + 1/4) = 16).
    let yaml = "nodes: [a, b]\nelements:\n  src: {kind: flow_source, from: ground, to: a, Q: 12}\n  Ca: {kind: compliance, node: a, C: 0.1, init: {P: 16}}\n\
                \x20 R1: {kind: resistor, from: a, to: ground, R: 2}\n  R2: {kind: resistor, from: a, to: b, R: 1}\n\
                \x20 R3: {kind: resistor, from: b, to: ground, R: 3}\n\
                simulation: {duration: 1 s, output_step: 0.01 s, rtol: 1e-10, atol: 1e-10}\nmetrics: {flows: [R1, R2, R3]}\n";
    let m = metrics_of(yaml);
    for (name, q) in [("R1", 8.0), ("R2", 4.0), ("R3", 4.0)] {
        for stat in ["Qmean", "Qmax", "Qmin"] {
            let v = m.get(&format!("{stat}_{name}")).unwrap();
            assert!((v - q).abs() < 1e-8, "{stat}_{name} = {v}, expected {q}");
        }
    }
}

#[test]
fn a_flow_metric_of_something_without_a_flow_is_a_located_error() {
    let d = match Netlist::from_yaml_str("t.yaml", &driven(1.0, 0.0, "nope")) {
        Err(d) => d,
        Ok(_) => panic!("unknown element accepted"),
    };
    let text = d.to_string();
    assert!(text.contains("unknown element `nope`") && text.contains("t.yaml:"), "{text}");
    // A compliance has no branch flow of its own: refused once the circuit is expanded.
    let n = Netlist::from_yaml_str("t.yaml", &driven(1.0, 0.0, "Ca")).unwrap();
    let d = n.resolve().err().expect("a compliance's flow accepted");
    assert!(d.message.contains("`Ca` carries no flow"), "{}", d.message);
    assert_eq!(d.span.as_ref().map(|s| s.line_col().0), Some(8), "{}", d.render());
}

#[test]
fn waveforms_hold_every_flow_and_each_time_once() {
    let dir = scratch("waves");
    let circuit = dir.join("driven.yaml");
    std::fs::write(&circuit, driven(80.0, 30.0, "src")).unwrap();
    let out = dir.join("out");
    let r = circuitc(&["run", circuit.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for file in ["waveforms.csv", "waveforms_run.csv"] {
        let mut rd = csv::Reader::from_path(out.join(file)).unwrap();
        let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
        for col in ["Q[src]", "Q[W.Za]", "Q[W.R]"] {
            assert!(header.iter().any(|h| h == col), "{file}: no column {col} in {header:?}");
        }
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        let (t, src) = (col("t"), col("Q[src]"));
        let rows: Vec<Vec<f64>> = rd.records().map(|r| r.unwrap().iter().map(|v| v.parse().unwrap()).collect()).collect();
        for w in rows.windows(2) {
            assert!(w[1][t] > w[0][t], "{file}: t = {} follows t = {}", w[1][t], w[0][t]);
        }
        // The source's column is its waveform.
        for row in &rows {
            let exact = 80.0 + 30.0 * (2.0 * PI * row[t] / 0.8).sin();
            assert!((row[src] - exact).abs() < 1e-9 * 80.0, "t = {}: {} vs {exact}", row[t], row[src]);
        }
        if file == "waveforms.csv" {
            // One cycle of 1000 steps, both ends included.
            assert_eq!(rows.len(), 1001);
            assert!((rows[1000][t] - rows[0][t] - 0.8).abs() < 1e-9);
        }
    }
}

// ---- roles ------------------------------------------------------------------------------------

/// The seed circuit with every element and node renamed (comments dropped).
fn renamed_seed() -> String {
    let names = [
        ("la", "n_one"),
        ("lv", "n_two"),
        ("ao", "n_three"),
        ("ra", "n_four"),
        ("rv", "n_five"),
        ("pa", "n_six"),
        ("LA", "Ch_a"),
        ("LV", "Ch_b"),
        ("RA", "Ch_c"),
        ("RV", "Ch_d"),
        ("MV", "Vl_a"),
        ("AV", "Vl_b"),
        ("TV", "Vl_c"),
        ("PV", "Vl_d"),
        ("systemic", "Wk_a"),
        ("pulmonary", "Wk_b"),
    ];
    let text = std::fs::read_to_string(repo_path("models/heart_lung.yaml")).unwrap();
    let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut out = String::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("");
        let mut word = String::new();
        for c in line.chars().chain(['\n']) {
            if is_word(c) {
                word.push(c);
                continue;
            }
            out.push_str(names.iter().find(|(a, _)| *a == word).map_or(word.as_str(), |(_, b)| b));
            word.clear();
            out.push(c);
        }
    }
    for (old, _) in names {
        assert!(!out.split(|c: char| !is_word(c)).any(|w| w == old), "`{old}` left in:\n{out}");
    }
    out
}

#[test]
fn roles_are_inferred_from_the_structure_of_the_seed_circuit() {
    let seed = load("models/heart_lung.yaml");
    assert!(!seed.roles.declared);
    let want = [
        (Role::LeftVentricle, "LV"),
        (Role::RightVentricle, "RV"),
        (Role::LeftAtrium, "LA"),
        (Role::RightAtrium, "RA"),
        (Role::SystemicArtery, "ao"),
        (Role::PulmonaryArtery, "pa"),
    ];
    for (role, holder) in want {
        assert_eq!(seed.roles.holder(role), Some(holder), "{role:?}");
    }
    let renamed = Netlist::from_yaml_str("renamed.yaml", &renamed_seed()).unwrap_or_else(|d| panic!("{d}"));
    let got: Vec<(Role, &str)> = Role::ALL.iter().map(|&r| (r, renamed.roles.holder(r).unwrap_or("-"))).collect();
    assert_eq!(
        got,
        [
            (Role::LeftVentricle, "Ch_b"),
            (Role::RightVentricle, "Ch_d"),
            (Role::LeftAtrium, "Ch_a"),
            (Role::RightAtrium, "Ch_c"),
            (Role::SystemicArtery, "n_three"),
            (Role::PulmonaryArtery, "n_six"),
        ]
    );
    // The cardiac output is the left ventricle's even when `metrics:` does not name it.
    let no_co = renamed_seed().replace("  cardiac_output: Ch_b\n", "");
    assert_ne!(no_co, renamed_seed());
    let n = Netlist::from_yaml_str("no_co.yaml", &no_co).unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(n.cardiac_output.as_ref().map(|c| c.value.as_str()), Some("Ch_b"));
}

fn figures(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.join("figures"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "svg"))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    v
}

#[test]
fn a_renamed_seed_circuit_reports_and_draws_the_same() {
    let dir = scratch("renamed");
    let renamed = dir.join("renamed.yaml");
    std::fs::write(&renamed, renamed_seed()).unwrap();
    let seed = repo_path("models/heart_lung.yaml");
    let (a, b) = (dir.join("seed"), dir.join("renamed"));
    for (circuit, out) in [(&seed, &a), (&renamed, &b)] {
        let r = circuitc(&["run", circuit.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    let doc = |d: &Path| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(d.join("metrics.json")).unwrap()).unwrap() };
    let (da, db) = (doc(&a), doc(&b));
    let (ma, mb) = (da["metrics"].as_object().unwrap(), db["metrics"].as_object().unwrap());
    let keys = |m: &serde_json::Map<String, serde_json::Value>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(ma), keys(mb));
    for (k, v) in ma {
        let (x, y) = (v.as_f64().unwrap(), mb[k].as_f64().unwrap());
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{k}: seed {x}, renamed {y}");
    }
    assert_eq!(da["model"]["roles"], db["model"]["roles"]);
    assert_eq!(da["model"]["roles"]["left_ventricle"], "LV");
    let (fa, fb) = (figures(&a), figures(&b));
    assert_eq!(fa.iter().map(|f| &f.0).collect::<Vec<_>>(), fb.iter().map(|f| &f.0).collect::<Vec<_>>());
    assert_eq!(fa.len(), 3, "{:?}", fa.iter().map(|f| &f.0).collect::<Vec<_>>());
    // Same panels, titles, legends and curves: the vector figures are the same text.
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between the seed and the renamed circuit");
    }
}

#[test]
fn declared_roles_name_the_metrics_and_bad_ones_are_located() {
    // Roles declared the other way round swap the metric names, whatever the chambers are called.
    let swapped = renamed_seed().replace(
        "metrics:",
        "roles: {left_ventricle: Ch_d, right_ventricle: Ch_b, systemic_artery: n_six, pulmonary_artery: n_three}\nmetrics:",
    );
    let inferred = metrics_of(&renamed_seed());
    let declared = metrics_of(&swapped);
    for (a, b) in [("LVEDV", "RVEDV"), ("RVSP", "LVSP"), ("PASP", "AOSP"), ("mAOP", "mPAP")] {
        assert_eq!(inferred.get(a), declared.get(b), "{a} vs {b}");
    }
    // Declared roles are all the roles: the atria are not inferred beside them.
    assert!(declared.get("LAEDV").is_none() && declared.get("Ch_aEDV").is_some());
    let bad = [
        ("roles: {left_ventrikel: Ch_b}\nmetrics:", "unknown role `left_ventrikel`", "did you mean `left_ventricle`"),
        ("roles: {left_ventricle: Vl_a}\nmetrics:", "`Vl_a` is not a chamber", "expected the name of the chamber"),
        ("roles: {systemic_artery: Ch_b}\nmetrics:", "`Ch_b` is not a node", "expected the name of the node"),
        ("roles: {left_ventricle: Ch_b, right_ventricle: Ch_b}\nmetrics:", "already has the role `left_ventricle`", ""),
    ];
    for (with, message, hint) in bad {
        let text = renamed_seed().replace("metrics:", with);
        let d = Netlist::from_yaml_str("roles.yaml", &text).err().unwrap_or_else(|| panic!("accepted: {with}"));
        let shown = d.to_string();
        assert!(shown.contains(message) && shown.contains(hint) && shown.contains("roles.yaml:"), "{shown}");
    }
    // A chamber called `LV` that is not the left ventricle would report as one: refused.
    let text = std::fs::read_to_string(repo_path("models/heart_lung.yaml"))
        .unwrap()
        .replace("metrics:", "roles: {left_ventricle: RV, right_ventricle: LA}\nmetrics:");
    let d = Netlist::from_yaml_str("clash.yaml", &text).err().expect("clash accepted");
    assert!(d.to_string().contains("chamber `LV` would report the left ventricle metrics"), "{d}");
}
