//! Regression tests for the bugs of issue 10, item 7, each through the `circuitc` binary.

mod common;

use common::{circuitc, json, repo_path, Cli};
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn write(name: &str, text: &str) -> PathBuf {
    common::write_temp("regressions", name, text)
}

fn run_file(name: &str, text: &str, extra: &[&str]) -> Cli {
    common::run_temp("regressions", name, text, extra)
}

fn seed() -> String {
    repo_path("models/heart_lung.yaml").to_str().unwrap().to_string()
}

fn close(got: f64, want: f64, rel: f64, what: &str) {
    assert!((got - want).abs() <= rel * want.abs(), "{what}: got {got}, expected {want} (relative {rel})");
}

/// Two RC pairs that share only ground. Each conserves its own volume: C_a P_a + C_b P_b is
/// constant and the pressures meet at that volume over (C_a + C_b) with time constant
/// R C_a C_b / (C_a + C_b).
const TWO_PIECES: &str = "nodes: [a, b, c, d]
elements:
  C1: {kind: compliance, node: a, C: 1, init: {P: 10}}
  R1: {kind: resistor, from: a, to: b, R: 1}
  C2: {kind: compliance, node: b, C: 1}
  C3: {kind: compliance, node: c, C: 2, init: {P: 6}}
  R2: {kind: resistor, from: c, to: d, R: 0.5}
  C4: {kind: compliance, node: d, C: 1}
simulation: {duration: 1 s, rtol: 1e-9, atol: 1e-10}
";

#[test]
fn sub_circuits_joined_only_through_ground_are_one_circuit() {
    let v = json(&run_file("two_pieces.yaml", TWO_PIECES, &["--json"]));
    let m = &v["metrics"];
    let get = |k: &str| m[k].as_f64().unwrap_or_else(|| panic!("no metric {k} in {m}"));
    // a, b: final pressure 5, time constant 1/2; c, d: final 12/3 = 4, time constant 1/3.
    let e2 = (-2.0f64).exp();
    let e3 = (-3.0f64).exp();
    close(get("ADP"), 5.0 + 5.0 * e2, 1e-6, "P_a(1)");
    close(get("BSP"), 5.0 - 5.0 * e2, 1e-6, "P_b(1)");
    close(get("CDP"), 4.0 + 2.0 * e3, 1e-6, "P_c(1)");
    close(get("DSP"), 4.0 - 4.0 * e3, 1e-6, "P_d(1)");
    close(get("CSP"), 6.0, 1e-9, "P_c(0)");
}

#[test]
fn a_piece_that_reaches_neither_the_circuit_nor_ground_is_refused_once() {
    let text = TWO_PIECES
        .replace("[a, b, c, d]", "[a, b, c, d, e, f]")
        .replace("simulation", "  R3: {kind: resistor, from: e, to: f, R: 1}\n  R4: {kind: resistor, from: f, to: e, R: 2}\nsimulation");
    let r = run_file("floating.yaml", &text, &[]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("floating.yaml:1:21"), "{}", r.stderr);
    assert!(r.stderr.contains("nodes `e`, `f` form a sub-circuit not connected to the rest or to ground"), "{}", r.stderr);
    assert!(r.stderr.contains("`R3`, `R4`"), "{}", r.stderr);
    // Not also "nothing defines the pressure" for the same nodes.
    assert!(!r.stderr.contains("nothing defines"), "{}", r.stderr);
}

#[test]
fn a_pressure_source_on_a_compliance_node_names_both_elements() {
    let text = TWO_PIECES.replace("simulation", "  PS: {kind: pressure_source, node: a, P: 5}\nsimulation");
    let r = run_file("source_on_state.yaml", &text, &[]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("source_on_state.yaml:9:3"), "{}", r.stderr);
    assert!(
        r.stderr.contains("`PS` prescribes the pressure of `a` against ground, but `C1` already makes that pressure a state"),
        "{}",
        r.stderr
    );
    assert!(!r.stderr.contains("both already states"), "{}", r.stderr);
    // The related note points at the compliance's line.
    assert!(r.stderr.contains("source_on_state.yaml:3:3"), "{}", r.stderr);
}

#[test]
fn check_prints_every_parameter_with_significant_digits_and_units() {
    let text = TWO_PIECES.replace("R: 1}", "R: 1e-6}");
    let path = write("tiny_r.yaml", &text);
    let r = circuitc(&["check", path.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("R = 1e-6 mmHg*s/ml"), "{}", r.stdout);
    assert!(r.stdout.contains("C = 2 ml/mmHg"), "{}", r.stdout);
    assert!(!r.stdout.contains("0.00000"), "{}", r.stdout);

    // Every chamber parameter, in the file's values converted to internal units (T = 0.8 s).
    let r = circuitc(&["check", &seed()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let lv = r.stdout.lines().skip_while(|l| !l.trim_start().starts_with("LV ")).nth(1).unwrap_or_default();
    for want in [
        "Emax = 3 mmHg/ml",
        "Emin = 0.08 mmHg/ml",
        "V0 = 10 ml",
        "tau1 = 0.2152 s",
        "tau2 = 0.3616 s",
        "m1 = 1.32,",
        "m2 = 27.4,",
        "Td = 0 s",
        "T = 0.8 s",
    ] {
        assert!(lv.contains(want), "`{want}` not in the LV line `{lv}`:\n{}", r.stdout);
    }
}

#[test]
fn a_duration_run_is_reported_as_a_transient() {
    let r = run_file("transient.yaml", TWO_PIECES, &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("transient from t = 0 to 1 s"), "{}", r.stdout);
    assert!(!r.stdout.contains("cycles") && !r.stdout.contains("periodic steady state"), "{}", r.stdout);
    let v = json(&run_file("transient.yaml", TWO_PIECES, &["--json"]));
    assert_eq!(v["mode"], "transient", "{v}");
    assert!(v.get("converged").is_none(), "a transient claims no convergence: {v}");
    // A periodic run still says what it is.
    let v = json(&circuitc(&["run", &seed(), "--json", "--set", "simulation.rtol=1e-4", "--set", "simulation.steady_tol=1e-3"]));
    assert_eq!(v["mode"], "periodic");
    assert_eq!(v["converged"], true);
}

/// Run circuitc with its stdout a pipe whose reading end is already closed.
#[cfg(unix)]
fn with_closed_stdout(args: &[&str]) -> std::process::Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    Command::new(env!("CARGO_BIN_EXE_circuitc")).args(args).stdout(writer).stderr(Stdio::piped()).output().unwrap()
}

#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    use std::os::unix::process::ExitStatusExt;
    for args in [vec!["elements"], vec!["check", &seed()]] {
        let out = with_closed_stdout(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert_ne!(out.status.code(), Some(101), "{args:?}: {stderr}");
        // Ended by SIGPIPE (13), as any Unix filter writing to a closed pipe.
        assert_eq!(out.status.signal(), Some(13), "{args:?}: {:?} {stderr}", out.status);
    }
}

#[test]
fn a_too_fine_output_grid_is_a_located_error() {
    let periodic = TWO_PIECES.replace("duration: 1 s", "period: 0.8 s, output_step: 1e-9 s");
    let r = run_file("fine_grid.yaml", &periodic, &[]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("fine_grid.yaml:9:42"), "{}", r.stderr);
    assert!(r.stderr.contains("8.000e8 output points per cycle"), "{}", r.stderr);
    assert!(r.stderr.contains("at least 8e-6 s"), "{}", r.stderr);

    let transient = TWO_PIECES.replace("duration: 1 s", "duration: 1 s, output_step: 1e-7 s");
    let r = run_file("fine_transient.yaml", &transient, &[]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("1.000e7 output points per run"), "{}", r.stderr);

    let r = circuitc(&["run", &seed(), "--set", "simulation.output_step=1e-9"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("<--set>:1:24") && r.stderr.contains("output points per cycle"), "{}", r.stderr);
}

#[test]
fn zero_inertance_or_compliance_names_the_simpler_element() {
    let base = "nodes: [a, b]
elements:
  C1: {kind: compliance, node: a, C: 1, init: {P: 10}}
  L1: {kind: inertance, from: a, to: b, L: 0.01}
  C2: {kind: compliance, node: b, C: 1}
simulation: {duration: 1 s}
";
    let cases = [
        ("zero_l.yaml", base.replace("L: 0.01", "L: 0"), "4:44", "use a resistor"),
        ("zero_c.yaml", base.replace("C: 1}", "C: 0}"), "5:38", "remove the compliance"),
        (
            "zero_rcr.yaml",
            base.replace("L1: {kind: inertance, from: a, to: b, L: 0.01}", "W: {kind: rcr, from: a, to: b, Za: 0.1, R: 1, C: 0}"),
            "4:52",
            "one resistor of resistance Za + R",
        ),
    ];
    for (name, text, at, hint) in cases {
        let r = run_file(name, &text, &[]);
        assert_eq!(r.code, 2, "{name}: {}", r.stderr);
        assert!(r.stderr.contains(&format!("{name}:{at}")), "{name}: expected {at} in {}", r.stderr);
        assert!(r.stderr.contains(hint), "{name}: {}", r.stderr);
    }
}

#[test]
fn a_negative_chamber_volume_is_a_warning_naming_the_chamber() {
    // A fixed count: whether this unphysical orbit ever settles within max_cycles depends on
    // the integrator's path (it did before valves were frozen, not since), not on the warning.
    let r = circuitc(&["run", &seed(), "--set", "RV.V0=1e9", "--cycles", "20", "--json"]);
    let v = json(&r);
    let warnings: Vec<&str> = v["warnings"].as_array().expect("a warnings field").iter().map(|w| w.as_str().unwrap()).collect();
    // Every chamber whose smallest volume (ESV) is below zero is named, with a time.
    let mut negative = Vec::new();
    for chamber in ["LV", "RV", "LA", "RA"] {
        let esv = v["metrics"][format!("{chamber}ESV")].as_f64().unwrap();
        let named = warnings.iter().any(|w| w.contains(&format!("chamber `{chamber}` has a negative volume")) && w.contains("at t = "));
        assert_eq!(esv < 0.0, named, "{chamber}: ESV {esv}, warnings {warnings:?}");
        if esv < 0.0 {
            negative.push(chamber);
        }
    }
    assert!(!negative.is_empty(), "RV.V0 = 1e9 ml is meant to drive a volume below zero: {v}");
    // The text run says it on stderr (two cycles are enough to empty a chamber).
    let r = circuitc(&["run", &seed(), "--set", "RV.V0=1e9", "--cycles", "2"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("warning: chamber `") && r.stderr.contains("has a negative volume in the final cycle"), "{}", r.stderr);
    // A physiological run has none.
    let v = json(&circuitc(&["run", &seed(), "--json"]));
    assert_eq!(v["warnings"], serde_json::json!([]));
}

#[test]
fn json_on_stdout_is_the_results_schema() {
    // `circuitc run CIRCUIT --json` prints metrics.json's document, with its version and the
    // circuit's summary (which columns are which), so scripts read stdout and files alike.
    let v = json(&circuitc(&["run", &seed(), "--cycles", "2", "--json"]));
    assert_eq!(v[circuitc_results::VERSION_KEY], circuitc_results::SCHEMA_VERSION);
    let run: circuitc_results::RunResults = serde_json::from_value(v).unwrap();
    assert_eq!(run.cycles, 2);
    assert!(run.model.unwrap().chambers.contains_key("LV"));
    // A points study prints results.json's document.
    let study = format!("circuit: {}\nstudies:\n  r: {{sweep: {{systemic.R: {{values: [1.0, 1.2]}}}}}}\n", seed());
    let v = json(&run_file("json_study.yaml", &study, &["--json", "--cycles", "2"]));
    assert_eq!(v[circuitc_results::VERSION_KEY], circuitc_results::SCHEMA_VERSION);
    let doc: circuitc_results::StudyResults = serde_json::from_value(v).unwrap();
    assert_eq!(doc.studies.get("r").unwrap().points.len(), 2);
}

#[test]
fn a_study_point_with_a_negative_volume_has_status_warning() {
    let circuit = seed();
    let study = format!("circuit: {circuit}\nstudies:\n  v0: {{sweep: {{RV.V0: {{values: [10, 1e9]}}}}}}\n");
    // A fixed count: warm-started from the baseline, V0 = 1e9 ml finds no steady state.
    let v = json(&run_file("v0_study.yaml", &study, &["--json", "--cycles", "2"]));
    let points = v["studies"]["v0"]["points"].as_array().unwrap();
    let status: Vec<&str> = points.iter().map(|p| p["status"].as_str().unwrap()).collect();
    assert_eq!(status, ["ok", "warning"], "{v}");
    assert!(points[1]["message"].as_str().unwrap().contains("negative volume"), "{v}");
    assert_eq!(v["studies"]["v0"]["failed"], 0);
}

#[test]
fn zero_cycles_is_refused() {
    let r = circuitc(&["run", &seed(), "--cycles", "0"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--cycles") && r.stderr.contains("at least one cycle"), "{}", r.stderr);
    assert!(r.stdout.is_empty(), "{}", r.stdout);
}
