//! The published-code variant reproduces the paper's numbers: the baseline Table (model
//! column) within 1 % and the Results text's percent changes at "50 %" resection
//! (alpha = n/N = 45/100) and "50 %" RV contractility loss (49 %) within 1 percentage point.
//! The paper's numbers are an independent reference (they come from the authors' own code).
//!
//! The points are those of models/lung_resection_published.yaml, read through the study file
//! (so its `set:` protocol, E(t) table and sampling at 0.0001 s and 9 cycles, is what is
//! tested), but only the three that are needed are simulated: the baseline, the last
//! afterload point and the last contractility point. Each runs from the circuit's initial
//! state, as the published code does (no warm start from the baseline: that would carry
//! the baseline's pulmonary pressure into a smaller compliance and change the blood volume).
//! The full published 0.0001 s protocol is used, nothing is coarsened, which makes this one of
//! the slower test files (its time: bench/README.md).

mod common;
use circuitc_analysis::study::{apply_point, Point, StudyFile, StudyKind};
use circuitc_analysis::{Metrics, RunOptions, Simulator};
use circuitc_model::Netlist;
use common::*;
use std::sync::OnceLock;

const STUDY: &str = "models/lung_resection_published.yaml";

fn study() -> &'static StudyFile {
    static STUDY_FILE: OnceLock<StudyFile> = OnceLock::new();
    STUDY_FILE.get_or_init(|| {
        let path = repo_path(STUDY);
        let file = circuitc_syntax::read_source(&path).unwrap_or_else(|d| panic!("{d}"));
        let tree = circuitc_syntax::parse_yaml(&file).unwrap_or_else(|d| panic!("{d}"));
        let load = |p: &std::path::Path, _: &circuitc_syntax::Span| {
            let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            Netlist::from_yaml_str(&p.display().to_string(), &text)
        };
        StudyFile::from_tree(&file, &tree, &load).unwrap_or_else(|d| panic!("{d}"))
    })
}

/// Simulate a netlist from its initial state with the file's own cycle count.
fn simulate_cycles(netlist: &Netlist, what: &str, cycles: u32) -> Metrics {
    let (mut sim, _) = Simulator::from_netlist(netlist).unwrap_or_else(|_| panic!("{what}: setup failed"));
    let out = sim.run(&RunOptions::default(), None).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_eq!(out.cycles, cycles, "{what}: wrong cycle count");
    out.metrics
}

/// The published sweeps read the cycle starting at 6.4 s (cycle 9).
fn simulate(netlist: &Netlist, what: &str) -> Metrics {
    simulate_cycles(netlist, what, 9)
}

const TABLE: [(&str, f64); 7] =
    [("RVSV", 68.10), ("RVEF", 65.14), ("LVEF", 57.40), ("LVSP", 135.18), ("RVSP", 29.11), ("PASP", 28.9), ("PADP", 11.85)];

fn check_table(what: &str, m: &Metrics) {
    for (k, expected) in TABLE {
        let v = m.get(k).unwrap_or_else(|| panic!("no metric {k}"));
        assert!((v - expected).abs() <= 0.01 * expected, "{what}: {k} {v:.3}, paper {expected} (more than 1 % off)");
    }
}

/// The study's baseline (the 0.0001 s, 9-cycle protocol), computed once for all tests.
fn baseline() -> &'static Metrics {
    static BASELINE: OnceLock<Metrics> = OnceLock::new();
    BASELINE.get_or_init(|| simulate(&study().netlist, "baseline"))
}

/// The last point of a study of the file, checked to be the published one.
fn last_point(name: &str, path: &str, expected: f64) -> Netlist {
    let sf = study();
    let s = sf.studies.iter().find(|s| s.name.value == name).unwrap_or_else(|| panic!("{STUDY} has no study `{name}`"));
    let StudyKind::Points(points) = &s.kind else { panic!("`{name}` is not a sweep") };
    let p: &Point = points.last().expect("a sweep has points");
    let (k, v, _) = &p.values[0];
    assert_eq!(k, path);
    match v {
        circuitc_analysis::study::PointValue::Number(x) => {
            assert!((x - expected).abs() < 1e-9, "{name}: last point {x}, expected {expected}")
        }
        other => panic!("{name}: last point {other:?}"),
    }
    apply_point(&sf.netlist, &s.transforms, p).unwrap_or_else(|d| panic!("{d}"))
}

fn check_changes(what: &str, metrics: &Metrics, paper: &[(&str, f64)]) {
    let base = baseline();
    let mut report = String::new();
    let mut bad = Vec::new();
    for (k, expected) in paper {
        let (m, b) = (metrics.get(k).unwrap_or_else(|| panic!("no metric {k}")), base.get(k).unwrap());
        let change = 100.0 * (m - b) / b;
        report.push_str(&format!("  {k:6} paper {expected:+7.2} %  ours {change:+7.2} %\n"));
        if (change - expected).abs() > 1.0 {
            bad.push(*k);
        }
    }
    eprintln!("{what}:\n{report}");
    assert!(bad.is_empty(), "{what}: {bad:?} off the paper by more than 1 percentage point\n{report}");
}

#[test]
fn baseline_reproduces_the_papers_table() {
    // The sweeps' baseline: E(t) and sampling at 0.0001 s, cycle starting at 6.4 s.
    check_table("study baseline (0.0001 s, 9 cycles)", baseline());
    // The circuit file on its own: the baseline run's protocol, 0.01 s, cycle starting at 8.0 s.
    check_table(
        "circuit baseline (0.01 s, 11 cycles)",
        &simulate_cycles(&load("models/heart_lung_published.yaml"), "circuit baseline", 11),
    );
}

#[test]
fn resection_of_45_percent_reproduces_the_papers_changes() {
    let m = simulate(&last_point("afterload", "alpha", 0.45), "alpha = 0.45");
    let paper = [
        ("RVEF", -12.2),
        ("RVSV", -4.1),
        ("RVEDV", 9.15),
        ("RVESV", 34.0),
        ("RVSP", 19.5),
        ("PASP", 49.1),
        ("PADP", 28.9),
        ("LVSP", -3.9),
        ("LVDP", -4.3),
    ];
    check_changes("afterload, alpha = 0.45", &m, &paper);
}

#[test]
fn contractility_loss_of_49_percent_reproduces_the_papers_changes() {
    let m = simulate(&last_point("contractility", "RV.Emax", 0.8 * 0.51), "RV.Emax x 0.51");
    let paper = [
        ("LVSV", -7.53),
        ("LVEDV", -6.78),
        ("LVESV", -5.78),
        ("LVSP", -7.29),
        ("LVDP", -8.01),
        ("RVSP", -21.7),
        ("PASP", -13.5),
        ("PADP", -7.12),
    ];
    check_changes("contractility, Emax_RV x 0.51", &m, &paper);
}
