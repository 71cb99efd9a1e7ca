//! Leftovers of issue 10: a global parameter keeps its declared dimension when set to a bare
//! number; closed-loop volume is conserved per piece of a circuit joined through ground; a
//! table file is read once however often the circuit is resolved.

mod common;

use common::{json, Cli};
use std::path::PathBuf;

const TAG: &str = "topology-leftovers";

fn dir() -> PathBuf {
    common::temp_dir(TAG)
}

fn write(name: &str, text: &str) -> PathBuf {
    common::write_temp(TAG, name, text)
}

fn run_file(name: &str, text: &str, extra: &[&str]) -> Cli {
    common::run_temp(TAG, name, text, extra)
}

fn close(got: f64, want: f64, rel: f64, what: &str) {
    assert!((got - want).abs() <= rel * want.abs(), "{what}: got {got}, expected {want} (relative {rel})");
}

/// Node a is held at E_ao * 133.3 ml, so its mean pressure is that product.
const ELASTANCE_GLOBAL: &str = "parameters:
  E_ao: 0.6913 mmHg/ml
nodes: [a, b]
elements:
  P: {kind: pressure_source, node: a, P: E_ao*133.3 ml}
  R: {kind: resistor, from: a, to: b, R: 1}
  C: {kind: compliance, node: b, C: 1}
simulation: {duration: 0.5 s}
metrics: {pressures: [a]}
";

#[test]
fn a_bare_number_set_on_a_global_takes_its_declared_unit() {
    let map = |o: &Cli| json(o)["metrics"]["mAP"].as_f64().unwrap_or_else(|| panic!("no mAP in {}", o.stdout));
    close(map(&run_file("eao.yaml", ELASTANCE_GLOBAL, &["--json"])), 0.6913 * 133.3, 1e-12, "as declared");
    close(map(&run_file("eao.yaml", ELASTANCE_GLOBAL, &["--json", "--set", "E_ao=0.7"])), 0.7 * 133.3, 1e-12, "bare --set");
    // The same value in another unit: 0.7 mmHg/ml = 93.3257... Pa/ml.
    let pa = format!("E_ao={} Pa/ml", 0.7 * circuitc_expr::MMHG_IN_PA);
    close(map(&run_file("eao.yaml", ELASTANCE_GLOBAL, &["--json", "--set", &pa])), 0.7 * 133.3, 1e-12, "--set with a unit");
    // A value of another dimension is refused at the value, naming the parameter.
    let r = run_file("eao.yaml", ELASTANCE_GLOBAL, &["--set", "E_ao=0.7 ml"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("wrong unit for parameter `E_ao`"), "{}", r.stderr);
    assert!(r.stderr.contains("<--set>:1:6"), "{}", r.stderr);
}

#[test]
fn a_study_sweep_of_a_global_with_units_takes_its_declared_unit() {
    let circuit = write("eao_circuit.yaml", ELASTANCE_GLOBAL);
    let study = format!(
        "circuit: {}\nstudies:\n  e: {{sweep: {{E_ao: {{values: [0.6, 0.7]}}}}}}\n  rel: {{sweep: {{E_ao: {{values: [2], relative: true}}}}}}\n",
        circuit.display()
    );
    let v = json(&run_file("eao_study.yaml", &study, &["--json"]));
    let points = v["studies"]["e"]["points"].as_array().unwrap_or_else(|| panic!("{v}"));
    let got: Vec<f64> = points.iter().map(|p| p["metrics"]["mAP"].as_f64().unwrap_or_else(|| panic!("{p}"))).collect();
    assert_eq!(got.len(), 2, "{v}");
    close(got[0], 0.6 * 133.3, 1e-12, "E_ao = 0.6");
    close(got[1], 0.7 * 133.3, 1e-12, "E_ao = 0.7");
    let rel = v["studies"]["rel"]["points"][0]["metrics"]["mAP"].as_f64().unwrap_or_else(|| panic!("{v}"));
    close(rel, 2.0 * 0.6913 * 133.3, 1e-12, "twice the declared value");
}

/// Two pieces joined only through ground: a closed loop of two compliances (its blood volume
/// C1 P1(0) + C2 P2(0) is conserved, and the pressures settle at that volume over C1 + C2)
/// and an open RCR fed by a pulsatile flow source (its mean pressure is the mean flow times
/// Za + R).
const TWO_PIECES: &str = "parameters: {T: 1 s}
nodes: [a, b, c]
elements:
  C1: {kind: compliance, node: a, C: 1, init: {P: 10}}
  R1: {kind: resistor, from: a, to: b, R: 1}
  R2: {kind: resistor, from: b, to: a, R: 1}
  C2: {kind: compliance, node: b, C: 1, init: {P: 0}}
  Q: {kind: flow_source, from: ground, to: c, Q: 5 + 3*sin(2*pi*t/T)}
  W: {kind: rcr, from: c, to: ground, Za: 0.1, R: 1, C: 0.5}
simulation: {period: T, rtol: 1e-9, atol: 1e-10, steady_tol: 1e-9}
metrics: {pressures: [a, b, c]}
";

#[test]
fn closed_loop_volume_is_decided_per_piece_joined_through_ground() {
    let netlist = circuitc_model::Netlist::from_yaml_str("pieces.yaml", TWO_PIECES).unwrap_or_else(|d| panic!("{d}"));
    let system = common::compile(&netlist);
    let pieces = &system.closed_pieces;
    assert_eq!(pieces.len(), 1, "one closed piece: {pieces:?}");
    let mut states: Vec<&str> = pieces[0].storage.iter().map(|&(i, _)| system.state_names[i].as_str()).collect();
    states.sort();
    assert_eq!(states, ["C1.P", "C2.P"]);
    assert_eq!(pieces[0].volume(&system.y0), 10.0);
}

/// A sweep warm-starts every point from another point's orbit; the closed piece must be
/// rescaled to the point's own volume (C1 * 10 ml) although the circuit as a whole is open.
#[test]
fn a_sweep_over_a_closed_piece_finds_each_points_own_orbit() {
    let circuit = write("pieces.yaml", TWO_PIECES);
    let study = format!("circuit: {}\nstudies:\n  c1: {{sweep: {{C1.C: {{values: [1, 2, 4, 0.5]}}}}}}\n", circuit.display());
    let v = json(&run_file("pieces_study.yaml", &study, &["--json"]));
    let base = &v["baseline"]["metrics"];
    close(base["mAP"].as_f64().unwrap(), 5.0, 1e-6, "baseline P_a");
    let points = v["studies"]["c1"]["points"].as_array().unwrap_or_else(|| panic!("{v}"));
    for (p, c1) in points.iter().zip([1.0, 2.0, 4.0, 0.5]) {
        let m = &p["metrics"];
        let want = 10.0 * c1 / (c1 + 1.0);
        close(m["mAP"].as_f64().unwrap(), want, 1e-6, &format!("P_a at C1 = {c1}"));
        close(m["mBP"].as_f64().unwrap(), want, 1e-6, &format!("P_b at C1 = {c1}"));
        // The open piece: mean inflow 5 ml/s through Za + R = 1.1.
        close(m["mCP"].as_f64().unwrap(), 5.5, 1e-6, &format!("P_c at C1 = {c1}"));
    }
}

/// A table file is read and parsed once however often its circuit is resolved (a study
/// resolves once per sample), gives the same waveform every time, and is read again when it
/// changes.
#[test]
fn a_table_file_is_read_once_per_process_until_it_changes() {
    let d = dir().join("table_once");
    std::fs::create_dir_all(&d).unwrap();
    let csv = d.join("inflow.csv");
    std::fs::write(&csv, "time [ms], Q [ml/s]\n0, 10\n250, 80\n500, 20\n1000, 10\n").unwrap();
    let circuit = d.join("c.yaml");
    let text = "parameters: {T: 1 s}
nodes: [a]
elements:
  Q: {kind: flow_source, from: ground, to: a, Q: 'table(\"inflow.csv\", period = T)'}
  R: {kind: resistor, from: a, to: ground, R: 1}
  C: {kind: compliance, node: a, C: 1}
";
    let netlist = circuitc_model::Netlist::from_yaml_str(circuit.to_str().unwrap(), text).unwrap_or_else(|d| panic!("{d}"));
    let inflow = |n: &circuitc_model::Netlist| -> Vec<f64> {
        let r = n.resolve().unwrap_or_else(|d| panic!("{d}"));
        let q = r
            .primitives
            .iter()
            .find_map(|p| match &p.kind {
                circuitc_model::PrimitiveKind::FlowSource { q, .. } => Some(q.clone()),
                _ => None,
            })
            .expect("the flow source");
        [0.0, 0.125, 0.25, 0.5, 0.75, 1.25].iter().map(|&t| q.eval(t)).collect()
    };
    // The table's points, linear between them, periodic.
    let want = [10.0, 45.0, 80.0, 20.0, 15.0, 80.0];
    for _ in 0..200 {
        assert_eq!(inflow(&netlist), want);
    }
    assert_eq!(circuitc_expr::table_file_reads(&csv), 1, "read once for 200 resolves");
    // Changed on disk (another length): read again, and the new values are used.
    std::fs::write(&csv, "time [ms], Q [ml/s]\n0, 10\n250, 100\n500, 20\n1000, 10\n").unwrap();
    assert_eq!(inflow(&netlist), [10.0, 55.0, 100.0, 20.0, 15.0, 100.0]);
    assert_eq!(circuitc_expr::table_file_reads(&csv), 2);
}
