//! Every kind of bad input gets a located message (file, line, column, snippet, what was
//! expected) and exit code 2, never a panic; a failed or unconverged run exits 1.

mod common;

use common::circuitc;
use std::path::PathBuf;

const GOOD: &str = "nodes: [a, b]
elements:
  C1: {kind: compliance, node: a, C: 1, init: {P: 10}}
  R1: {kind: resistor, from: a, to: b, R: 1}
  C2: {kind: compliance, node: b, C: 1}
simulation: {duration: 1 s}
";

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("circuitc-bad-input-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Write `text` as NAME.yaml, run `circuitc run` on it, and check exit code 2 and a message
/// at `line:col` containing every one of `needles`.
fn expect_error(name: &str, text: &str, line_col: &str, needles: &[&str]) {
    let path = dir().join(format!("{name}.yaml"));
    std::fs::write(&path, text).unwrap();
    let run = circuitc(&["run", path.to_str().unwrap()]);
    assert_eq!(run.code, 2, "{name}: exit code {} with stderr:\n{}", run.code, run.stderr);
    let at = format!("{name}.yaml:{line_col}");
    assert!(run.stderr.contains(&at), "{name}: expected location {at} in:\n{}", run.stderr);
    assert!(run.stderr.contains(" | "), "{name}: expected a snippet in:\n{}", run.stderr);
    for n in needles {
        assert!(run.stderr.contains(n), "{name}: expected `{n}` in:\n{}", run.stderr);
    }
    assert!(!run.stderr.contains("panicked"), "{name} panicked:\n{}", run.stderr);
}

#[test]
fn the_good_circuit_runs() {
    let path = dir().join("good.yaml");
    std::fs::write(&path, GOOD).unwrap();
    let run = circuitc(&["run", path.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
}

#[test]
fn yaml_syntax_error() {
    expect_error("syntax", "nodes: [a\nelements: {}\n", "2:9", &["invalid YAML"]);
}

#[test]
fn empty_file() {
    expect_error("empty", "# nothing here\n", "1:1", &["empty", "expected"]);
}

#[test]
fn unknown_element_kind_suggests_the_nearest() {
    expect_error(
        "kind",
        &GOOD.replace("kind: resistor", "kind: resistr"),
        "4:14",
        &["unknown element kind `resistr`", "did you mean `resistor`?"],
    );
}

#[test]
fn unknown_parameter() {
    expect_error("unknown_param", &GOOD.replace("R: 1}", "R: 1, Rx: 2}"), "4:46", &["no field `Rx`", "expected one of"]);
}

#[test]
fn missing_parameter() {
    expect_error("missing_param", &GOOD.replace(", R: 1}", "}"), "4:3", &["missing its parameter `R`", "resistance"]);
}

#[test]
fn wrong_unit_dimension() {
    expect_error("unit", &GOOD.replace("R: 1}", "R: 1 ml/mmHg}"), "4:43", &["wrong unit", "resistance", "mmHg*s/ml"]);
}

#[test]
fn negative_zero_and_non_finite_values() {
    expect_error("negative", &GOOD.replace("R: 1}", "R: -2}"), "4:43", &["-2", "greater than zero"]);
    expect_error("zero", &GOOD.replace("C: 1,", "C: 0,"), "3:38", &["greater than zero"]);
    expect_error("non_finite", &GOOD.replace("R: 1}", "R: exp(1000)}"), "4:43", &["finite"]);
}

#[test]
fn expression_with_unknown_name() {
    expect_error("unknown_name", &GOOD.replace("R: 1}", "R: 2*Rsys}"), "4:45", &["Rsys"]);
}

#[test]
fn expression_cycle() {
    let text = format!("parameters: {{a: 2*b, b: a+1}}\n{}", GOOD.replace("R: 1}", "R: a}"));
    expect_error("cycle", &text, "1:25", &["depends on itself", "a -> b -> a"]);
}

#[test]
fn division_by_zero() {
    let text = format!("parameters: {{a: 2, b: 2}}\n{}", GOOD.replace("R: 1}", "R: 1/(a-b)}"));
    expect_error("division", &text, "5:45", &["division by zero"]);
}

#[test]
fn undeclared_node() {
    expect_error("undeclared", &GOOD.replace("to: b, R", "to: bb, R"), "4:37", &["undeclared node `bb`", "did you mean `b`?"]);
}

#[test]
fn duplicate_element_and_node_names() {
    let dup_el = GOOD.replace("  C2: {kind: compliance, node: b, C: 1}", "  C1: {kind: compliance, node: b, C: 1}");
    expect_error("duplicate_element", &dup_el, "5:3", &["duplicate element `C1`", "first defined here"]);
    expect_error("duplicate_node", &GOOD.replace("[a, b]", "[a, b, a]"), "1:15", &["node `a` is declared twice"]);
}

#[test]
fn dangling_node() {
    let text = GOOD.replace("[a, b]", "[a, b, c]").replace("simulation", "  R2: {kind: resistor, from: b, to: c, R: 1}\nsimulation");
    expect_error("dangling", &text, "1:15", &["dangling", "R2"]);
}

#[test]
fn disconnected_sub_circuit() {
    // Reaching neither the circuit nor ground (a piece that meets the circuit only at ground
    // is part of it: tests/regressions.rs).
    let text = GOOD
        .replace("[a, b]", "[a, b, c, d]")
        .replace("simulation", "  R2: {kind: resistor, from: c, to: d, R: 1}\n  R3: {kind: resistor, from: d, to: c, R: 2}\nsimulation");
    expect_error("island", &text, "1:15", &["not connected to the rest or to ground", "R2", "R3"]);
}

#[test]
fn node_whose_pressure_nothing_defines() {
    let text = "nodes: [a, b, m]
elements:
  C1: {kind: compliance, node: a, C: 1}
  L1: {kind: inertance, from: a, to: m, L: 0.01}
  L2: {kind: inertance, from: m, to: b, L: 0.01}
  C2: {kind: compliance, node: b, C: 1}
  R1: {kind: resistor, from: b, to: a, R: 1}
simulation: {duration: 1 s}
";
    expect_error("undefined_pressure", text, "1:15", &["nothing defines the pressure of node `m`", "L1", "L2"]);
}

#[test]
fn unknown_set_path() {
    let path = dir().join("set.yaml");
    std::fs::write(&path, GOOD).unwrap();
    let run = circuitc(&["run", path.to_str().unwrap(), "--set", "R1.Rr=2"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("unknown parameter `R1.Rr`") && run.stderr.contains("did you mean `R1.R`?"), "{}", run.stderr);
    assert!(run.stderr.contains("<--set>:1:1"), "{}", run.stderr);
}

#[test]
fn missing_file() {
    let run = circuitc(&["run", "/nonexistent/circuit.yaml"]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("cannot read `/nonexistent/circuit.yaml`"), "{}", run.stderr);
}

#[test]
fn solver_failure_exits_1_with_time_cycle_and_cvode_message() {
    // The inflow turns into NaN after t = 0.5 s, so CVODE cannot get past it.
    let text =
        GOOD.replace("simulation", "  Q: {kind: flow_source, from: ground, to: a, Q: \"sqrt((0.5 s - t) / (1 s)) * 1 ml/s\"}\nsimulation");
    let path = dir().join("solver_failure.yaml");
    std::fs::write(&path, text).unwrap();
    let run = circuitc(&["run", path.to_str().unwrap()]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(run.stderr.contains("cycle 1") && run.stderr.contains("t = 0.5"), "{}", run.stderr);
    assert!(run.stderr.contains("CV_"), "CVODE's flag expected: {}", run.stderr);
}

#[test]
fn no_steady_state_exits_1() {
    let path = dir().join("unconverged.yaml");
    let text = GOOD.replace("simulation: {duration: 1 s}", "simulation: {period: 1 s, max_cycles: 2, steady_tol: 1e-12}");
    std::fs::write(&path, text).unwrap();
    let run = circuitc(&["run", path.to_str().unwrap()]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(run.stderr.contains("no periodic steady state after 2 cycles"), "{}", run.stderr);
}

#[test]
fn set_reaches_simulation_settings() {
    let path = dir().join("set_simulation.yaml");
    std::fs::write(&path, GOOD.replace("simulation: {duration: 1 s}", "simulation: {period: 1 s}")).unwrap();
    let file = path.to_str().unwrap();
    // Adding two settings the file does not have makes the steady state unreachable.
    let run = circuitc(&["run", file, "--set", "simulation.max_cycles=2", "--set", "simulation.steady_tol=1e-12"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(run.stderr.contains("no periodic steady state after 2 cycles"), "{}", run.stderr);
    let run = circuitc(&["run", file, "--set", "simulation.rtoll=1e-3"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("unknown simulation setting `rtoll`") && run.stderr.contains("did you mean `rtol`?"), "{}", run.stderr);
    let run = circuitc(&["run", file, "--set", "simulation.rtol=-1"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("<--set>:1:17"), "the value is pointed at: {}", run.stderr);
}
