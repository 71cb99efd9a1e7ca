//! Sweep and grid points start from a neighbouring point's periodic orbit (one step along the
//! last axis) rather than the baseline's: each point still reaches its own steady state, and the
//! results do not depend on how many threads ran them.

mod common;
use common::*;
use std::process::Command;

const STUDY: &str = "circuit: heart_lung.yaml
studies:
  far: {sweep: {pulmonary.C: {values: [2, 3, 4, 5, 6, 7, 8]}}}
  grid: {grid: {RV.Emax: {values: [0.5, 0.7]}, pulmonary.R: {values: [0.05, 0.1, 0.2, 0.3]}}}
";

fn run(dir: &std::path::Path, threads: &str) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_circuitc"))
        .args(["run", dir.join("study.yaml").to_str().unwrap(), "--json"])
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn neighbour_warm_starts_reach_each_points_own_orbit_whatever_the_threads() {
    let dir = std::env::temp_dir().join(format!("circuitc-sweep-warm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(repo_path("models/heart_lung.yaml"), dir.join("heart_lung.yaml")).unwrap();
    std::fs::write(dir.join("study.yaml"), STUDY).unwrap();
    let one = run(&dir, "1");
    let two = run(&dir, "2");
    assert_eq!(one["studies"], two["studies"], "the points depend on the thread count");
    // Each point against its own run from the circuit's initial state: the same orbit within
    // the steady-state tolerance (steady_tol 1e-5 of the state; 2e-4 on the metrics).
    let seed = repo_path("models/heart_lung.yaml");
    let points = one["studies"]["far"]["points"].as_array().unwrap();
    for p in points {
        let c = p["values"]["pulmonary.C"].as_f64().unwrap();
        assert!(p["cycles"].as_u64().unwrap() >= 2, "{p}");
        let cold = json(&circuitc(&["run", seed.to_str().unwrap(), "--set", &format!("pulmonary.C={c}"), "--json"]));
        for m in ["LVEF", "RVEF", "mPAP", "CO", "RVEDV"] {
            let (w, c0) = (p["metrics"][m].as_f64().unwrap(), cold["metrics"][m].as_f64().unwrap());
            assert!((w - c0).abs() <= 2e-4 * c0.abs(), "pulmonary.C = {c}: {m} {w} warm, {c0} cold");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
