//! The results schema end to end: what `circuitc run --out` writes reads back, typed and
//! versioned, as the same document (writer -> reader through crates/results), each study
//! with its kind.

mod common;

use circuitc_results::{Cohort, Redo, RunResults, StudyKind, StudyResults, SCHEMA_VERSION};
use common::{circuitc, repo_path};
use std::path::{Path, PathBuf};

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("circuitc-results-schema-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The file as written, and the typed value read back, serialised again: equal documents.
fn same_document<T: serde::Serialize>(path: &Path, typed: &T) {
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(serde_json::to_value(typed).unwrap(), written, "{} does not read back as written", path.display());
}

#[test]
fn a_run_reads_back_as_written() {
    let d = scratch("run");
    let out = d.join("out");
    let r = circuitc(&["run", repo_path("models/heart_lung.yaml").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let run: RunResults = circuitc_results::read(&out.join("metrics.json"), Redo::Run).unwrap().unwrap();
    same_document(&out.join("metrics.json"), &run);
    assert_eq!((run.schema_version, run.mode.as_str(), run.converged), (SCHEMA_VERSION, "periodic", Some(true)));
    // Mass balance: the left ventricle ejects what it fills with, SV = EDV - ESV.
    let m = |k: &str| *run.metrics.get(k).unwrap_or_else(|| panic!("no {k}"));
    assert!((m("LVSV") - (m("LVEDV") - m("LVESV"))).abs() < 1e-9);
    let model = run.model.unwrap();
    assert_eq!(model.roles.get("left_ventricle").map(String::as_str), Some("LV"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn every_points_study_kind_reads_back_with_its_kind() {
    let d = scratch("studies");
    std::fs::copy(repo_path("models/heart_lung.yaml"), d.join("heart_lung.yaml")).unwrap();
    // Names unlike their kinds: nothing may depend on a study's name.
    let study = d.join("kinds.yaml");
    std::fs::write(
        &study,
        "circuit: heart_lung.yaml\nstudies:\n\
         \x20 one:\n    sweep: {RV.Emax: {values: [0.7, 0.8]}}\n\
         \x20 two:\n    grid: {RV.Emax: {values: [0.7, 0.8]}, systemic.R: {values: [1.0, 1.1]}}\n\
         \x20 three:\n    scenarios: {weak: {RV.Emax: 0.6}, strong: {RV.Emax: 0.9}}\n\
         \x20 four:\n    attribution: {grid: two, cohorts: {c: {RVEF: -5}}}\n",
    )
    .unwrap();
    let out = d.join("out");
    let r = circuitc(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let path = out.join("results.json");
    let results: StudyResults = circuitc_results::read(&path, Redo::Study).unwrap().unwrap();
    same_document(&path, &results);
    assert_eq!(results.schema_version, SCHEMA_VERSION);
    let kinds: Vec<(&str, StudyKind)> = results.studies.iter().map(|(n, s)| (n, s.kind)).collect();
    assert_eq!(
        kinds,
        [("one", StudyKind::Sweep), ("two", StudyKind::Grid), ("three", StudyKind::Scenarios), ("four", StudyKind::Attribution)]
    );
    let grid = results.studies.get("two").unwrap();
    assert_eq!(grid.points.len(), 4);
    let labels: Vec<_> = results.studies.get("three").unwrap().points.iter().map(|p| p.label.clone().unwrap()).collect();
    assert_eq!(labels, ["weak", "strong"]);
    let a = results.studies.get("four").unwrap().attribution.as_ref().unwrap();
    let Some(Cohort::Fit(fit)) = a.cohorts.get("c") else { panic!("no fit for cohort c: {a:?}") };
    // The best point is the grid point of least chi2 = ((dRVEF + 5) / sd)^2, from the grid's own changes.
    let chi2 = |p: &circuitc_results::PointResult| ((p.change_pct.get("RVEF").unwrap() + 5.0) / 5.0).powi(2);
    let least = grid.points.iter().map(chi2).fold(f64::INFINITY, f64::min);
    assert!((fit.best.objective - least).abs() < 1e-12, "{} vs {least}", fit.best.objective);
    // The percent change is against the baseline, as its definition says.
    let base = *results.baseline.metrics.get("RVEF").unwrap();
    let p = &results.studies.get("one").unwrap().points[0];
    assert!((p.change_pct.get("RVEF").unwrap() - 100.0 * (p.metrics.get("RVEF").unwrap() - base) / base).abs() < 1e-9);
    let _ = std::fs::remove_dir_all(&d);
}
