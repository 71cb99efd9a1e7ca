//! svZeroDSolver's own test cases (tests/svzerod/, BSD-3, upstream commit in SOURCE_COMMIT)
//! imported and run, every stored variable compared at every stored time with svZeroDSolver's
//! stored result: worst |circuitc - svZeroDSolver| / peak |svZeroDSolver| <= 1e-3. A case that
//! cannot pass is listed in tests/svzerod/known.txt with its measured worst error (or
//! `unmapped`) and why; the test checks each entry still holds.

mod common;

use circuitc_svzerod::{Table, Units};
use serde_json::Value;
use std::collections::HashMap;

const TOLERANCE: f64 = 1e-3;

/// A known case: the worst error measured (None: the importer refuses it) and why.
struct Known {
    worst: Option<f64>,
    reason: String,
}

fn known() -> HashMap<String, Known> {
    let text = std::fs::read_to_string(common::repo_path("tests/svzerod/known.txt")).unwrap();
    let mut out = HashMap::new();
    for line in text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')) {
        let mut parts = line.splitn(3, char::is_whitespace);
        let (case, worst, reason) = (parts.next().unwrap(), parts.next().unwrap_or(""), parts.next().unwrap_or("").trim());
        let worst = if worst == "unmapped" {
            None
        } else {
            Some(worst.parse::<f64>().unwrap_or_else(|_| panic!("known.txt: bad figure in `{line}`")))
        };
        assert!(reason.len() > 20, "known.txt: `{case}` needs a reason");
        out.insert(case.to_string(), Known { worst, reason: reason.to_string() });
    }
    out
}

/// The stored result as (variable, time) -> value; vessel-based files become
/// `flow:<in>`-style names through the case's vessel table, so rows are keyed by
/// (vessel, column) there.
fn stored(path: &std::path::Path) -> Vec<(String, Option<f64>, f64)> {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let names = v["name"].as_object().unwrap();
    let mut rows = Vec::new();
    let columns: Vec<&str> =
        ["y", "flow_in", "flow_out", "pressure_in", "pressure_out"].into_iter().filter(|c| v.get(*c).is_some()).collect();
    for (k, name) in names {
        let time = v["time"][k].as_f64();
        for c in &columns {
            let key = if *c == "y" { name.as_str().unwrap().to_string() } else { format!("{}|{c}", name.as_str().unwrap()) };
            rows.push((key, time, v[*c][k].as_f64().unwrap()));
        }
    }
    rows
}

/// Our series for a stored key: a variable name, or `vessel|column`.
fn ours<'a>(case: &circuitc_svzerod::Case, table: &'a Table, key: &str) -> Option<&'a [f64]> {
    let index = match key.split_once('|') {
        Some((vessel, col)) => {
            let (_, idx) = case.vessels.iter().find(|(n, _)| n == vessel)?;
            let k = ["flow_in", "flow_out", "pressure_in", "pressure_out"].iter().position(|c| *c == col)?;
            idx[k]
        }
        None => table.names.iter().position(|n| n == key)?,
    };
    Some(&table.values[index])
}

/// Worst relative error over every stored variable circuitc has (and the ones it lacks, and
/// the worst after t = 0), or why there is none.
fn compare(name: &str) -> Result<(f64, String, Vec<String>, f64), String> {
    let dir = common::repo_path("tests/svzerod");
    let file = circuitc_syntax::read_source(&dir.join(format!("cases/{name}.json"))).unwrap();
    let mut case = circuitc_svzerod::import(&file, Units::Cgs).map_err(|d| format!("import: {d}"))?;
    let out = circuitc_svzerod::run(&mut case).map_err(|e| format!("run: {e}"))?;
    let rows = stored(&dir.join(format!("results/result_{name}.json")));
    let dt = case.period / f64::from(case.points_per_cycle - 1);
    let mut series: HashMap<&str, Vec<(Option<f64>, f64)>> = HashMap::new();
    for (key, t, y) in &rows {
        series.entry(key.as_str()).or_default().push((*t, *y));
    }
    let mut worst = (0.0, String::new(), Vec::new(), 0.0_f64);
    for (key, points) in series {
        let Some(mine) = ours(&case, &out.table, key) else {
            worst.2.push(key.to_string());
            continue;
        };
        let peak = points.iter().map(|p| p.1.abs()).fold(0.0, f64::max).max(1e-300);
        for (t, y) in points {
            let value = match t {
                Some(t) => *mine.get((t / dt).round() as usize).ok_or_else(|| format!("no output at t = {t} for `{key}`"))?,
                None => mine.iter().sum::<f64>() / mine.len() as f64,
            };
            let e = (value - y).abs() / peak;
            if t.is_some_and(|t| t > 0.0) {
                worst.3 = worst.3.max(e);
            }
            if e > worst.0 {
                worst.0 = e;
                worst.1 = format!("{key} at t = {t:?}: {value} vs {y}");
            }
        }
    }
    Ok(worst)
}

#[test]
fn every_stored_case_matches_or_is_known() {
    let known = known();
    let mut cases: Vec<String> = std::fs::read_dir(common::repo_path("tests/svzerod/cases"))
        .unwrap()
        .map(|e| e.unwrap().path().file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    cases.sort();
    assert!(cases.len() >= 30, "the svZeroDSolver cases are missing");
    let mut failures = Vec::new();
    for name in &cases {
        let started = std::time::Instant::now();
        let result = compare(name);
        let secs = started.elapsed().as_secs_f64();
        match (&result, known.get(name)) {
            (Ok((w, at, missing, _)), None) => {
                eprintln!("{name}: worst {w:.2e} ({at}) {secs:.2} s");
                if *w > TOLERANCE {
                    failures.push(format!("{name}: worst {w:.3e} > {TOLERANCE:e} at {at}"));
                }
                if !missing.is_empty() {
                    failures.push(format!("{name}: circuitc has no variable {}", missing.join(", ")));
                }
            }
            (Err(e), None) => failures.push(format!("{name}: {e}")),
            (Ok((w, at, missing, after)), Some(k)) => {
                eprintln!("{name}: worst {w:.2e} ({at}), after t = 0 {after:.2e}, lacking {missing:?}, {secs:.2} s; known: {}", k.reason);
                match k.worst {
                    // The entry's figure must still be what a run measures (within 20 %).
                    Some(kw) if (w / kw - 1.0).abs() <= 0.2 => {}
                    Some(kw) => failures.push(format!("{name}: measured {w:.3e}, known.txt says {kw:.3e}: update the entry")),
                    None => failures.push(format!("{name}: now runs (worst {w:.3e}); known.txt says unmapped")),
                }
            }
            (Err(e), Some(k)) => {
                eprintln!("{name}: {} known: {}", e.lines().next().unwrap_or(""), k.reason);
                if k.worst.is_some() {
                    failures.push(format!("{name}: known.txt has a measured figure, but: {e}"));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn scratch(test: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("circuitc-svzerod-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `circuitc run CASE.json --out DIR` writes svZeroDSolver's vessel-based CSV; the bifurcation
/// case's values are its file's own closed-form solution (Q1 = Q2 = 2.5, junction 600,
/// outlets 350, inlet 1100).
#[test]
fn run_writes_svzerod_csv_with_the_analytic_bifurcation() {
    let dir = scratch("run");
    let case = common::repo_path("tests/svzerod/cases/steadyFlow_bifurcationR_R1.json");
    let r = common::circuitc(&["run", case.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let text = std::fs::read_to_string(dir.join("svzerod.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("name,time,flow_in,flow_out,pressure_in,pressure_out"));
    let expect = [
        ("branch0_seg0", [5.0, 5.0, 1100.0, 600.0]),
        ("branch1_seg0", [2.5, 2.5, 600.0, 350.0]),
        ("branch2_seg0", [2.5, 2.5, 600.0, 350.0]),
    ];
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 3 * 5, "3 vessels at the 5 points of the last cycle");
    for row in rows {
        let f: Vec<&str> = row.split(',').collect();
        let (_, want) = expect.iter().find(|(n, _)| *n == f[0]).unwrap();
        for (k, w) in want.iter().enumerate() {
            let got: f64 = f[2 + k].parse().unwrap();
            assert!((got - w).abs() < 1e-9 * w.abs(), "{row}: column {k} is {got}, expected {w}");
        }
    }
}

/// `circuitc import` writes a circuit both readers accept, with the steady initial state.
#[test]
fn import_writes_yaml_and_cir() {
    let dir = scratch("import");
    let case = common::repo_path("tests/svzerod/cases/pulsatileFlow_R_RCR.json");
    for out in ["case.yaml", "case.cir"] {
        let path = dir.join(out);
        let r = common::circuitc(&["import", case.to_str().unwrap(), "-o", path.to_str().unwrap()]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let check = common::circuitc(&["check", path.to_str().unwrap()]);
        assert_eq!(check.code, 0, "{}", check.stderr);
        assert!(check.stdout.contains("OUT.Pc"), "{}", check.stdout);
    }
    // The steady initial state: the RCR's capacitor starts at the mean inflow through Rd
    // plus Pd (a closed form of the file's numbers: Pc = Pd + Rd mean(Q)).
    let yaml = std::fs::read_to_string(dir.join("case.yaml")).unwrap();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&case).unwrap()).unwrap();
    let bc = v["boundary_conditions"].as_array().unwrap();
    let q: Vec<f64> = bc.iter().find(|b| b["bc_type"] == "FLOW").unwrap()["bc_values"]["Q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let rcr = &bc.iter().find(|b| b["bc_type"] == "RCR").unwrap()["bc_values"];
    let pc = rcr["Pd"].as_f64().unwrap() + rcr["Rd"].as_f64().unwrap() * q.iter().sum::<f64>() / q.len() as f64;
    let line = yaml.lines().find(|l| l.trim_start().starts_with("OUT:")).unwrap();
    let init: f64 = line.split("Pc: ").nth(1).unwrap().split(' ').next().unwrap().trim_matches('"').parse().unwrap();
    assert!((init * 1333.22387415 - pc).abs() < 1e-6 * pc, "{line}: expected Pc = {pc} dyn/cm^2");
}

/// An unknown block type or field is an error at its line and column, naming it.
#[test]
fn unknown_blocks_and_fields_are_located() {
    let dir = scratch("errors");
    let case = std::fs::read_to_string(common::repo_path("tests/svzerod/cases/steadyFlow_R_R.json")).unwrap();
    let cases = [
        ("\"RESISTANCE\"", "\"RESISTANCEE\"", "unknown or unmapped bc_type `RESISTANCEE`", "did you mean `RESISTANCE`"),
        ("\"R_poiseuille\"", "\"R_poisseuille\"", "unknown field `R_poisseuille`", "did you mean `R_poiseuille`"),
        ("\"BloodVessel\"", "\"BloodVesselXYZ\"", "unknown or unmapped zero_d_element_type `BloodVesselXYZ`", "expected one of"),
    ];
    for (from, to, message, hint) in cases {
        let bad = case.replacen(from, to, 1);
        let offset = bad.find(to).unwrap();
        let line = bad[..offset].matches('\n').count() + 1;
        let path = dir.join("bad.json");
        std::fs::write(&path, &bad).unwrap();
        let r = common::circuitc(&["run", path.to_str().unwrap()]);
        assert_eq!(r.code, 2, "{}", r.stderr);
        assert!(r.stderr.contains(message) && r.stderr.contains(hint), "{}", r.stderr);
        assert!(r.stderr.contains(&format!("bad.json:{line}:")), "expected line {line}:\n{}", r.stderr);
    }
    // Circuit options would be ignored by an svZeroDSolver run: refused.
    let case = common::repo_path("tests/svzerod/cases/steadyFlow_R_R.json");
    let r = common::circuitc(&["run", case.to_str().unwrap(), "--set", "OUT.R=2"]);
    assert!(r.code == 2 && r.stderr.contains("svZeroDSolver file"), "{}", r.stderr);
}

/// A study over an imported case (`circuit: case.json`): scaling the RCR's distal resistance
/// Rd by k changes the mean outlet pressure, mean(Q) (Rp + k Rd) + Pd at periodic steady state
/// (the mean of a linear circuit's periodic response is its response to the mean inflow), by
/// (Rp + k Rd) / (Rp + Rd) - 1.
#[test]
fn study_sweeps_a_parameter_of_an_imported_case() {
    let dir = scratch("study");
    let case = common::repo_path("tests/svzerod/cases/pulsatileFlow_R_RCR.json");
    let study = dir.join("study.yaml");
    let text = format!(
        "circuit: {}\nstudies:\n  distal:\n    sweep: {{OUT.R: {{from: 100 %, to: 200 %, step: 50 %, relative: true}}}}\n",
        case.display()
    );
    std::fs::write(&study, text).unwrap();
    let out = common::json(&common::circuitc(&["run", study.to_str().unwrap(), "--json"]));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&case).unwrap()).unwrap();
    let rcr = &v["boundary_conditions"].as_array().unwrap().iter().find(|b| b["bc_type"] == "RCR").unwrap()["bc_values"];
    let (rp, rd) = (rcr["Rp"].as_f64().unwrap(), rcr["Rd"].as_f64().unwrap());
    let points = out["studies"]["distal"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    for (p, k) in points.iter().zip([1.0, 1.5, 2.0]) {
        let got = p["change_pct"]["mBRANCH0_SEG0__OUTP"].as_f64().unwrap();
        let want = 100.0 * ((rp + k * rd) / (rp + rd) - 1.0);
        assert!((got - want).abs() < 1e-4 * want.abs().max(1.0), "Rd x {k}: {got} %, expected {want} %");
    }
}

/// import -> export -> import gives the same circuit (netlist and initial state) for every case
/// in the exportable subset, and the export refuses what it cannot write by name.
#[test]
fn export_round_trips_the_mappable_subset() {
    let mut round_trips = 0;
    for entry in std::fs::read_dir(common::repo_path("tests/svzerod/cases")).unwrap() {
        let path = entry.unwrap().path();
        let file = circuitc_syntax::read_source(&path).unwrap();
        let Ok(mut case) = circuitc_svzerod::import(&file, Units::Cgs) else { continue };
        // The cases the compiler refuses (known.txt) have no circuit to export.
        if case.steady_initial {
            let Ok(init) = circuitc_svzerod::steady_state(&case) else { continue };
            case.init = init;
        }
        let yaml = case.yaml();
        let ast = circuitc_syntax::parse_circuit_yaml(&circuitc_syntax::SourceFile::new("a.yaml", yaml.clone())).unwrap();
        let json = match circuitc_svzerod::export(&ast, Units::Cgs) {
            Ok(j) => j,
            Err(d) => {
                let text = d.to_string();
                assert!(
                    text.contains("has no svZeroDSolver block") || text.contains("neither its own connection"),
                    "{}: {text}",
                    path.display()
                );
                continue;
            }
        };
        let again = circuitc_syntax::SourceFile::new(path.display().to_string(), json.clone());
        let mut back = circuitc_svzerod::import(&again, Units::Cgs).unwrap_or_else(|d| panic!("{}: {d}\n{json}", path.display()));
        if back.steady_initial {
            back.init = circuitc_svzerod::steady_state(&back).unwrap();
        }
        let ast_back = circuitc_syntax::parse_circuit_yaml(&circuitc_syntax::SourceFile::new("b.yaml", back.yaml())).unwrap();
        assert!(circuitc_syntax::circuit_eq(&ast, &ast_back), "{}:\n{yaml}\n---\n{}", path.display(), back.yaml());
        round_trips += 1;
    }
    assert!(round_trips >= 15, "only {round_trips} cases round-trip");
}

/// piecewise_Chamber_and_Valve (LinearElastanceChamber, PiecewiseValve, `initial_condition`)
/// against the exact solution of svZeroDSolver's own block equations for that file
/// (tests/reference/svzerod_piecewise.py: scipy DOP853 at 1e-11 with every valve switch located,
/// sharing no code with circuitc): every variable svZeroDSolver writes, at every output time of
/// the 30th cycle, within 1e-5 of its peak (measured 1.5e-7). The stored result is 2.1e-2 off that
/// solution (its first-order switching error, known.txt), so it cannot be the check here.
#[test]
fn piecewise_chamber_and_valve_matches_its_independent_reference() {
    let path = common::repo_path("tests/svzerod/cases/piecewise_Chamber_and_Valve.json");
    let file = circuitc_syntax::read_source(&path).unwrap();
    let mut case = circuitc_svzerod::import(&file, Units::Cgs).unwrap();
    let out = circuitc_svzerod::run(&mut case).unwrap();
    let text = std::fs::read_to_string(common::repo_path("tests/reference/svzerod_piecewise_reference.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), out.table.times.len(), "the reference's grid is the file's 689 output times");
    let mut names: Vec<&str> = out.table.names.iter().map(|s| s.as_str()).collect();
    let mut theirs: Vec<&str> = header[1..].to_vec();
    names.sort_unstable();
    theirs.sort_unstable();
    assert_eq!(names, theirs, "circuitc writes exactly svZeroDSolver's variables");
    for (k, t) in out.table.times.iter().enumerate() {
        assert!((t - rows[k][0]).abs() < 1e-9, "time {k}: {t} vs {}", rows[k][0]);
    }
    let mut worst = (0.0, "");
    for (c, name) in header.iter().enumerate().skip(1) {
        let reference: Vec<f64> = rows.iter().map(|r| r[c]).collect();
        let ours = &out.table.values[out.table.names.iter().position(|n| n == name).unwrap()];
        let peak = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let e = ours.iter().zip(&reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / peak;
        if e > worst.0 {
            worst = (e, name);
        }
    }
    eprintln!("piecewise_Chamber_and_Valve against its reference: worst {:.2e} in {}", worst.0, worst.1);
    assert!(worst.0 < 1e-5, "worst {:.3e} of peak in {}", worst.0, worst.1);
}

/// The reference CSV's columns by name and its rows.
fn reference_table(rel: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(common::repo_path(rel)).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    (header, lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect())
}

/// closedLoopHeart_singleVessel (ClosedLoopHeartAndPulmonary, ClosedLoopRCR, an R+L vessel),
/// mapped as svZeroDSolver's equations read, against their exact solution
/// (tests/reference/svzerod_closed_loop_heart.py: scipy DOP853 at 1e-11, every valve opening and
/// closing located, sharing no code with circuitc): the vessel's four columns and the heart's
/// twelve variables over the 10th cycle, within 1e-5 of peak (measured 2e-7). The stored result
/// is 23 % of peak off that solution (known.txt: svZeroDSolver's step is T/99 = 10 ms).
#[test]
fn closed_loop_heart_matches_its_independent_reference() {
    let path = common::repo_path("tests/svzerod/cases/closedLoopHeart_singleVessel.json");
    let file = circuitc_syntax::read_source(&path).unwrap();
    // The file's numbers are mmHg, ml, s (its comments divide by pConv = 1333.34).
    let mut case = circuitc_svzerod::import(&file, Units::Mmhg).unwrap();
    let out = circuitc_svzerod::run(&mut case).unwrap();
    let (header, rows) = reference_table("tests/reference/svzerod_closed_loop_heart_reference.csv");
    assert_eq!(rows.len(), out.table.times.len());
    let mut worst = (0.0, String::new());
    for (c, name) in header.iter().enumerate().skip(1) {
        let ours = ours(&case, &out.table, &format!("branch0_seg0|{name}")).or_else(|| ours(&case, &out.table, name)).unwrap();
        let reference: Vec<f64> = rows.iter().map(|r| r[c]).collect();
        let peak = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let e = ours.iter().zip(&reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / peak;
        if e > worst.0 {
            worst = (e, name.clone());
        }
    }
    eprintln!("closedLoopHeart_singleVessel against its reference: worst {:.2e} in {}", worst.0, worst.1);
    assert!(worst.0 < 1e-5, "worst {:.3e} of peak in {}", worst.0, worst.1);
}

/// The blood volume of closedLoopHeart_singleVessel: four chambers, Cp P_pul, Cpa P_aorta and the
/// RCR's C Pc, from the run's own variables.
fn closed_loop_volume(table: &Table, k: usize) -> f64 {
    let v = |n: &str| table.values[table.names.iter().position(|x| x == n).unwrap_or_else(|| panic!("no {n}"))][k];
    let (cp, cpa, c) = (1.090989, 0.556854, 0.238401833);
    v("V_RA:CLH")
        + v("V_RV:CLH")
        + v("V_LA:CLH")
        + v("V_LV:CLH")
        + cp * v("P_pul:CLH")
        + cpa * v("pressure:CLH:J_heart_outlet")
        + c * v("pressure_c:RCR_aorta")
}

/// ClosedLoopHeartAndPulmonary does not conserve volume (it fills the left atrium with the
/// right ventricle's outflow): as svZeroDSolver writes it, the volume goes from the initial
/// condition's 277.728 ml to the reference's 280.579 ml at the start of the 10th cycle; in the
/// volume-conserving form (`--conserve-volume`) it stays at 277.728 ml at every output time.
#[test]
fn closed_loop_heart_volume_faithful_and_conserving() {
    let path = common::repo_path("tests/svzerod/cases/closedLoopHeart_singleVessel.json");
    let file = circuitc_syntax::read_source(&path).unwrap();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let ic = &v["initial_condition"];
    let initial: f64 = ["V_RA:CLH", "V_RV:CLH", "V_LA:CLH", "V_LV:CLH"].iter().map(|n| ic[*n].as_f64().unwrap()).sum::<f64>()
        + 1.090989 * ic["P_pul:CLH"].as_f64().unwrap();
    let facts: Value = serde_json::from_str(
        &std::fs::read_to_string(common::repo_path("tests/reference/svzerod_closed_loop_heart_reference.json")).unwrap(),
    )
    .unwrap();
    let drifted = facts["volume_at_cycle_starts_ml"][9].as_f64().unwrap();
    let mut faithful = circuitc_svzerod::import(&file, Units::Mmhg).unwrap();
    let out = circuitc_svzerod::run(&mut faithful).unwrap();
    let first = closed_loop_volume(&out.table, 0);
    assert!((first - drifted).abs() < 1e-6 * drifted, "faithful: {first} ml at the 10th cycle's start, reference {drifted}");
    assert!((first - initial).abs() > 1.0, "the faithful block should not conserve {initial} ml");
    let options = circuitc_svzerod::Options { conserve_volume: true };
    let mut conserving = circuitc_svzerod::import_with(&file, Units::Mmhg, options).unwrap();
    let out = circuitc_svzerod::run(&mut conserving).unwrap();
    for k in 0..out.table.times.len() {
        let v = closed_loop_volume(&out.table, k);
        assert!((v - initial).abs() < 1e-7 * initial, "conserving: {v} ml at t = {}, initially {initial}", out.table.times[k]);
    }
}

/// closedLoopHeart_singleVessel_decomposed (ChamberElastanceInductor and its exponential variant
/// with the fourier and wrapping_cosine activations, ValveTanh, BloodVesselRC, a capacitor-only
/// BloodVessel) against the exact solution of svZeroDSolver's block equations for that file
/// (tests/reference/svzerod_decomposed_heart.py: scipy Radau at 1e-10, sharing no code with
/// circuitc): every vessel column and chamber volume at the file's 1000 output times of its one
/// cycle. The stored result starts from an inconsistent zero state (known.txt).
#[test]
fn decomposed_heart_matches_its_independent_reference() {
    let path = common::repo_path("tests/svzerod/cases/closedLoopHeart_singleVessel_decomposed.json");
    let file = circuitc_syntax::read_source(&path).unwrap();
    let mut case = circuitc_svzerod::import(&file, Units::Mmhg).unwrap();
    let out = circuitc_svzerod::run(&mut case).unwrap();
    let (header, rows) = reference_table("tests/reference/svzerod_decomposed_heart_reference.csv");
    assert_eq!(rows.len(), out.table.times.len());
    let mut worst = (0.0, String::new());
    for (c, name) in header.iter().enumerate().skip(1) {
        let ours = ours(&case, &out.table, name).unwrap_or_else(|| panic!("no {name}"));
        let reference: Vec<f64> = rows.iter().map(|r| r[c]).collect();
        let peak = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let e = ours.iter().zip(&reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / peak;
        if e > worst.0 {
            worst = (e, name.clone());
        }
    }
    eprintln!("closedLoopHeart_singleVessel_decomposed against its reference: worst {:.2e} in {}", worst.0, worst.1);
    assert!(worst.0 < 1e-5, "worst {:.3e} of peak in {}", worst.0, worst.1);
}

/// closedLoopHeart_withCoronaries (the closed-loop heart with two ClosedLoopRCR outlets and the
/// ClosedLoopCoronaryLeft / Right trees, their intramyocardial pressures iml P_LV and imr P_RV),
/// the file as written (one cycle of 10000 points from its initial state), against the exact
/// solution of svZeroDSolver's block equations for it (tests/reference/svzerod_coronary_heart.py:
/// scipy DOP853 at 1e-11, every valve switch located, sharing no code with circuitc): the four
/// vessels' columns and both coronaries' volume_im at t = k T / 99, within 1e-5 of peak
/// (measured 1.1e-7, the left coronary's flow).
#[test]
fn closed_loop_coronaries_match_their_independent_reference() {
    let path = common::repo_path("tests/svzerod/cases/closedLoopHeart_withCoronaries.json");
    let file = circuitc_syntax::read_source(&path).unwrap();
    let mut case = circuitc_svzerod::import(&file, Units::Mmhg).unwrap();
    let out = circuitc_svzerod::run(&mut case).unwrap();
    assert_eq!(out.table.times.len(), 10000);
    let (header, rows) = reference_table("tests/reference/svzerod_coronary_heart_reference.csv");
    assert_eq!(rows.len(), 100);
    let mut worst = (0.0, String::new());
    for (c, name) in header.iter().enumerate().skip(1) {
        let ours = ours(&case, &out.table, name).unwrap_or_else(|| panic!("no {name}"));
        let reference: Vec<f64> = rows.iter().map(|r| r[c]).collect();
        let peak = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // The reference's times are every 101st of the file's 10000 (T / 99 = 101 T / 9999).
        let e = reference.iter().enumerate().fold(0.0f64, |m, (k, b)| m.max((ours[101 * k] - b).abs())) / peak;
        if e > worst.0 {
            worst = (e, name.clone());
        }
    }
    eprintln!("closedLoopHeart_withCoronaries against its reference: worst {:.2e} in {}", worst.0, worst.1);
    assert!(worst.0 < 1e-5, "worst {:.3e} of peak in {}", worst.0, worst.1);
}

/// svZeroDSolver's own check of closedLoopHeart_withCoronaries (its tests/test_solver.py,
/// test_closed_loop_heart_with_coronaries): mean and peak aortic pressure, mean and peak aortic
/// flow (branch0_seg0's pressure_in and flow_in over the file's one cycle). circuitc measures
/// 8.7e-6, 5.0e-6, 3.4e-6 and 2.6e-4 from those figures while it is 1.1e-7 from the exact solution
/// (test above): the differences are svZeroDSolver's generalized-alpha error at its 0.1 ms step,
/// largest in the peak flow just after the aortic valve opens (a switch placed to a step).
#[test]
fn closed_loop_coronaries_reproduce_svzerodsolvers_own_figures() {
    let path = common::repo_path("tests/svzerod/cases/closedLoopHeart_withCoronaries.json");
    let file = circuitc_syntax::read_source(&path).unwrap();
    let mut case = circuitc_svzerod::import(&file, Units::Mmhg).unwrap();
    let out = circuitc_svzerod::run(&mut case).unwrap();
    let p = ours(&case, &out.table, "branch0_seg0|pressure_in").unwrap();
    let q = ours(&case, &out.table, "branch0_seg0|flow_in").unwrap();
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let max = |x: &[f64]| x.iter().fold(f64::MIN, |m, v| m.max(*v));
    let figures = [
        ("mean aortic pressure", mean(p), 50.162313086833805, 2e-5),
        ("peak aortic pressure", max(p), 69.01524513715958, 2e-5),
        ("mean aortic flow", mean(q), 38.05442038841015, 2e-5),
        ("peak aortic flow", max(q), 171.35198346122127, 5e-4),
    ];
    for (what, got, theirs, tol) in figures {
        let rel = (got - theirs).abs() / theirs;
        eprintln!("{what}: circuitc {got:.6}, svZeroDSolver {theirs:.6}, rel {rel:.1e}");
        assert!(rel < tol, "{what}: {got} against svZeroDSolver's {theirs} (rel {rel:.2e})");
    }
}

/// A closed-loop coronary's bad field, or a heart without the intramyocardial scaling it reads, is
/// an error at its line naming it.
#[test]
fn closed_loop_coronary_errors_are_located() {
    let dir = scratch("coronary-errors");
    let case = std::fs::read_to_string(common::repo_path("tests/svzerod/cases/closedLoopHeart_withCoronaries.json")).unwrap();
    let cases = [
        ("\"Ram\": 15.124912126", "\"Rm\": 15.124912126", "\"Rm\"", "unknown field `Rm`"),
        ("\"imr\": 0.806369,", "\"imx\": 0.806369,", "\"bc_type\": \"ClosedLoopCoronaryRight\"", "has no `imr`"),
        ("\"Cim\": 0.003737025", "\"Cim\": -0.003737025", "\"Cim\": -", "`Cim` = -0.003737025 of `LCA` cannot be mapped"),
    ];
    for (from, to, at, message) in cases {
        let bad = case.replacen(from, to, 1);
        let line = bad[..bad.find(at).unwrap()].matches('\n').count() + 1;
        let path = dir.join("bad.json");
        std::fs::write(&path, &bad).unwrap();
        let r = common::circuitc(&["run", path.to_str().unwrap()]);
        assert_eq!(r.code, 2, "{}", r.stderr);
        assert!(r.stderr.contains(message), "expected `{message}`:\n{}", r.stderr);
        assert!(r.stderr.contains("bad.json:"), "no location:\n{}", r.stderr);
        eprintln!("{message}: line {line}\n{}", r.stderr.lines().take(3).collect::<Vec<_>>().join("\n"));
    }
}
