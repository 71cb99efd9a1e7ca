//! The model library (models/library/) against independent references: each model's metrics and
//! final-cycle waveforms against a separately written implementation of the paper's equations
//! (tests/reference/, Python/scipy, run at tight tolerance; its stored output is read here).

mod common;

use circuitc_analysis::{RunOptions, Simulator};
use common::*;
use std::collections::HashMap;

/// A reference's stored final cycle: columns by name, one row per grid point from the
/// cycle's start.
struct Table {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Table {
    fn read(rel: &str) -> Table {
        let text = std::fs::read_to_string(repo_path(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let mut lines = text.lines();
        let columns = lines.next().unwrap().split(',').map(str::to_string).collect();
        let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
        Table { columns, rows }
    }
    fn column(&self, name: &str) -> Vec<f64> {
        let i = self.columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[i]).collect()
    }
}

/// Runs a library model to periodic steady state; its final-cycle waveforms by column name.
fn run(rel: &str) -> (circuitc_analysis::Metrics, HashMap<String, Vec<f64>>) {
    let netlist = load(rel);
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("setup of {rel} failed"));
    let out = sim.run(&RunOptions { waveforms: true, ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out.converged, Some(true), "{rel} did not reach periodic steady state");
    let w = out.waveforms.expect("waveforms");
    let columns = w.columns.iter().enumerate().map(|(i, c)| (c.clone(), w.rows.iter().map(|r| r[i]).collect())).collect();
    (out.metrics, columns)
}

/// Worst |circuitc - reference| over the cycle, relative to the reference's peak |value|.
fn worst_of_peak(ours: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(ours.len(), reference.len(), "grids differ");
    let peak = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    ours.iter().zip(reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / peak
}

/// Regazzoni et al. 2022's closed loop: cosine-activated chambers, ideal-diode valves, RLC
/// arteries and veins, against tests/reference/regazzoni2022.py (DOP853 at 1e-12 with every
/// valve switch located, 97 beats to a 1e-11 periodic state).
/// Each waveform pair (ours, the reference's column) within 1e-4 of peak, and every metric the
/// reference has (at least 30 of them) within 1e-5 relative (1e-8 absolute for a metric of 0).
fn check_against_reference(
    waves: &HashMap<String, Vec<f64>>,
    reference: &Table,
    pairs: &[(&str, &str)],
    metrics: &circuitc_analysis::Metrics,
    ref_metrics: &HashMap<String, serde_json::Value>,
) {
    let mut worst = (0.0, "");
    for &(ours, theirs) in pairs {
        let e = worst_of_peak(&waves[ours], &reference.column(theirs));
        eprintln!("{ours:12} worst / peak {e:.2e}");
        if e > worst.0 {
            worst = (e, ours);
        }
    }
    assert!(worst.0 < 1e-4, "worst waveform error {:.2e} of peak in {}", worst.0, worst.1);
    let mut checked = 0;
    for (name, value) in &metrics.0 {
        let Some(expected) = ref_metrics.get(name.as_str()).and_then(|v| v.as_f64()) else { continue };
        let rel = (value - expected).abs() / expected.abs();
        eprintln!("{name:10} {value:12.6} reference {expected:12.6}  rel {rel:.1e}");
        // A metric that is 0 (the least flow of a valve held shut) is judged absolutely.
        assert!(rel < 1e-5 || (value - expected).abs() < 1e-8, "{name}: {value} against the reference's {expected}");
        checked += 1;
    }
    assert!(checked >= 30, "only {checked} metrics compared");
}

#[test]
fn regazzoni2022_matches_its_independent_reference() {
    // Its four ideal-diode valves are integrated one piece at a time, switching at dp = 0.
    assert_eq!(compile(&load("models/library/regazzoni2022/regazzoni2022.yaml")).switch_count(), 4);
    let (metrics, waves) = run("models/library/regazzoni2022/regazzoni2022.yaml");
    // The reference's phase grid is circuitc's output grid (0.5 ms from the cycle's start).
    let (reference, ref_metrics) = load_reference("regazzoni2022_reference", &waves);

    let pairs = [
        ("LA.V", "V_LA"),
        ("LV.V", "V_LV"),
        ("RA.V", "V_RA"),
        ("RV.V", "V_RV"),
        ("P[la]", "p_LA"),
        ("P[lv]", "p_LV"),
        ("P[ra]", "p_RA"),
        ("P[rv]", "p_RV"),
        ("P[ar_sys]", "p_AR_SYS"),
        ("P[ven_sys]", "p_VEN_SYS"),
        ("P[ar_pul]", "p_AR_PUL"),
        ("P[ven_pul]", "p_VEN_PUL"),
        ("L_AR_SYS.q", "Q_AR_SYS"),
        ("L_VEN_SYS.q", "Q_VEN_SYS"),
        ("L_AR_PUL.q", "Q_AR_PUL"),
        ("L_VEN_PUL.q", "Q_VEN_PUL"),
        ("Q[MV]", "Q_MV"),
        ("Q[AV]", "Q_AV"),
        ("Q[TV]", "Q_TV"),
        ("Q[PV]", "Q_PV"),
    ];
    // The library's bar is 1 % of peak and 0.5 % for metrics; the asserts are far tighter
    // (Regazzoni measured 3.3e-6 of peak at the aortic valve's flow, metrics 1.4e-7).
    check_against_reference(&waves, &reference, &pairs, &metrics, &ref_metrics);
}

/// A reference's final beat (`tests/reference/STEM.csv`) and metrics (`STEM.json`), checked to
/// lie on circuitc's output grid.
fn load_reference(stem: &str, waves: &HashMap<String, Vec<f64>>) -> (Table, HashMap<String, serde_json::Value>) {
    let table = Table::read(&format!("tests/reference/{stem}.csv"));
    let metrics = serde_json::from_str(&std::fs::read_to_string(repo_path(&format!("tests/reference/{stem}.json"))).unwrap()).unwrap();
    let (t, phase) = (&waves["t"], table.column("phase"));
    assert_eq!(t.len(), phase.len());
    assert!(((t[1] - t[0]) - (phase[1] - phase[0])).abs() < 1e-12);
    (table, metrics)
}

/// svZeroDSolver's closed-loop heart with coronaries (closedLoopHeart_withCoronaries,
/// volume-conserving form): exponential atria with the wrapping cosine, Fourier-elastance
/// ventricles, inertial valves held shut while closed, four R-L vessels into two systemic RCRs and
/// the left and right coronary trees (intramyocardial compliance against iml P_LV and imr P_RV),
/// against tests/reference/svzerod_coronary_heart.py --conserve-volume (DOP853 at 1e-11, every
/// valve opening and closing located, 17 beats to a 1e-10 periodic state).
#[test]
fn coronary_closed_loop_matches_its_independent_reference() {
    let rel = "models/library/coronary_closed_loop/coronary_closed_loop.yaml";
    let (metrics, mut waves) = run(rel);
    let (reference, ref_metrics) = load_reference("coronary_closed_loop_reference", &waves);
    // The intramyocardial volumes V_im = Cim (P_im,node - P_im), the block's own variables.
    for (tree, cim) in [("LCA", 0.003737025), ("RCA", 0.003463134)] {
        let v = waves[&format!("{tree}_Cim.dP")].iter().map(|x| cim * x).collect();
        waves.insert(format!("{tree}.Vim"), v);
    }
    let pairs = [
        ("RA.V", "V_RA"),
        ("RV.V", "V_RV"),
        ("LA.V", "V_LA"),
        ("LV.V", "V_LV"),
        ("P[ra]", "P_RA"),
        ("P[rv]", "P_RV"),
        ("P[la]", "P_LA"),
        ("P[lv]", "P_LV"),
        ("P[pul]", "P_pul"),
        ("P[ao]", "P_ao"),
        ("TV.q", "Q_TV"),
        ("PV.q", "Q_PV"),
        ("MV.q", "Q_MV"),
        ("AV.q", "Q_AV"),
        ("L_ao.q", "Q_branch0_seg0"),
        ("L_br.q", "Q_branch1_seg0"),
        ("L_lca.q", "Q_branch2_seg0"),
        ("L_rca.q", "Q_branch3_seg0"),
        ("P[sys]", "P_RCR_aorta"),
        ("P[br]", "P_RCR_aorta_br"),
        ("P[lca]", "P_LCA"),
        ("P[rca]", "P_RCA"),
        ("systemic.Pc", "Pc_RCR_aorta"),
        ("systemic_br.Pc", "Pc_RCR_aorta_br"),
        ("LCA_Ca.P", "Pa_LCA"),
        ("LCA.Vim", "Vim_LCA"),
        ("P[lca_pim]", "Pim_LCA"),
        ("Q[LCA_Rv]", "Qv_LCA"),
        ("RCA_Ca.P", "Pa_RCA"),
        ("RCA.Vim", "Vim_RCA"),
        ("P[rca_pim]", "Pim_RCA"),
        ("Q[RCA_Rv]", "Qv_RCA"),
    ];
    // The library's bar is 1 % of peak and 0.5 % for metrics; the asserts are far tighter.
    check_against_reference(&waves, &reference, &pairs, &metrics, &ref_metrics);
    // A closed loop that conserves its blood: the volume of the initial state, 277.73 ml.
    let volume = ["RA.V", "RV.V", "LA.V", "LV.V", "LCA.Vim", "RCA.Vim"].iter().map(|c| waves[*c][0]).sum::<f64>()
        + 1.090989 * waves["C_pul.P"][0]
        + 0.556854 * waves["C_ao.P"][0]
        + 0.238401833 * waves["systemic.Pc"][0]
        + 0.054096527 * waves["systemic_br.Pc"][0]
        + 0.000552427 * waves["LCA_Ca.P"][0]
        + 0.001055957 * waves["RCA_Ca.P"][0];
    let initial = ref_metrics["volume_start_ml"].as_f64().unwrap();
    assert!((volume - initial).abs() < 1e-6 * initial, "volume {volume} ml, initially {initial}");
    // The flow split: over a periodic beat no compliance takes net flow and no inertance holds a
    // mean drop, so each outlet's mean flow is (mean P_ao - mean P_RA) / its total resistance
    // (Pim drives Cim only), and the four split as their conductances: 77.64 % aorta, 17.44 %
    // branch, 1.87 % LCA, 3.06 % RCA.
    let totals = [
        ("L_ao", 0.003348073 + 0.134156617 + 1.356472458),
        ("L_br", 0.083363604 + 0.591224815 + 5.977939798),
        ("L_lca", 4.391852671 + 9.307638231 + 15.124912126 + 33.270958757),
        ("L_rca", 2.260479672 + 5.757416349 + 9.355801566 + 20.580381989),
    ];
    let mean = |el: &str| metrics.get(&format!("Qmean_{el}")).unwrap();
    let flow: f64 = totals.iter().map(|(el, _)| mean(el)).sum();
    let conductance: f64 = totals.iter().map(|(_, r)| 1.0 / r).sum();
    for (el, r) in totals {
        let (share, expected) = (mean(el) / flow, (1.0 / r) / conductance);
        eprintln!("{el}: {:.3} % of the aortic root's outflow, conductance share {:.3} %", 100.0 * share, 100.0 * expected);
        assert!((share - expected).abs() < 1e-6, "{el}: {share} of the flow, conductance share {expected}");
    }
}

/// The Fontan circulation (a 0D reduction of Aramburu et al. 2024): one ventricle and its atrium
/// (double-Hill elastance), two Mynard valves held shut while closed, upper and lower body beds,
/// a TCPC whose four limbs lose R q + K |q| q around a junction without storage, passive lungs;
/// against tests/reference/fontan.py (DOP853 at 1e-12, every valve opening, closing and release
/// located, beats to a 1e-10 periodic state).
#[test]
fn fontan_matches_its_independent_reference() {
    let rel = "models/library/fontan/fontan.yaml";
    // The two valves are the only switches: held shut when closed, released when dp > 0.
    assert_eq!(compile(&load(rel)).switch_count(), 2);
    let (metrics, waves) = run(rel);
    // No TCPC limb's flow reverses, so no integration step crosses the kink of K |q| q at q = 0.
    for limb in ["TCPC_svc", "TCPC_ivc", "TCPC_rpa", "TCPC_lpa"] {
        let q = metrics.get(&format!("Qmin_{limb}")).unwrap();
        assert!(q > 0.0, "{limb} reverses: Qmin {q}");
    }
    let (reference, ref_metrics) = load_reference("fontan_reference", &waves);
    let t = &waves["t"];
    let pairs = [
        ("A.V", "V_A"),
        ("V.V", "V_V"),
        ("AVV.q", "q_AVV"),
        ("AoV.q", "q_AoV"),
        ("AVV.xi", "xi_AVV"),
        ("AoV.xi", "xi_AoV"),
        ("P[atrium]", "p_A"),
        ("P[ventricle]", "p_V"),
        ("P[aorta]", "P_aorta"),
        ("P[upper_art]", "P_upper_art"),
        ("P[upper_ven]", "P_upper_ven"),
        ("P[svc]", "P_svc"),
        ("P[lower_art]", "P_lower_art"),
        ("P[lower_ven]", "P_lower_ven"),
        ("P[ivc]", "P_ivc"),
        ("P[tcpc]", "P_tcpc"),
        ("P[rpa]", "P_rpa"),
        ("P[lpa]", "P_lpa"),
        ("Q[TCPC_svc]", "Q_TCPC_svc"),
        ("Q[TCPC_ivc]", "Q_TCPC_ivc"),
        ("Q[TCPC_rpa]", "Q_TCPC_rpa"),
        ("Q[TCPC_lpa]", "Q_TCPC_lpa"),
        ("Q[R_lung_r]", "Q_R_lung_r"),
        ("Q[R_lung_l]", "Q_R_lung_l"),
        ("Q[R_c_up]", "Q_R_c_up"),
        ("Q[R_c_lo]", "Q_R_c_lo"),
    ];
    check_against_reference(&waves, &reference, &pairs, &metrics, &ref_metrics);
    // The TCPC junction conserves flow at every instant: SVC + IVC = RPA + LPA.
    let worst = (0..t.len())
        .map(|i| (waves["Q[TCPC_svc]"][i] + waves["Q[TCPC_ivc]"][i] - waves["Q[TCPC_rpa]"][i] - waves["Q[TCPC_lpa]"][i]).abs())
        .fold(0.0f64, f64::max);
    assert!(worst < 1e-9, "TCPC flow imbalance {worst} ml/s");
    // A closed loop: the blood it holds is the reference's, which its initial state fixed.
    let compliances = [
        ("C_ao.P", 0.2),
        ("C_a_up.P", 3.311),
        ("C_v_up.P", 0.2520),
        ("C_svc.P", 0.1),
        ("C_a_lo.P", 2.4921),
        ("C_v_lo.P", 0.18972),
        ("C_ivc.P", 0.9),
        ("C_rpa.P", 1.2),
        ("C_lpa.P", 0.8),
    ];
    let volume = waves["A.V"][0] + waves["V.V"][0] + compliances.iter().map(|(s, c)| c * waves[*s][0]).sum::<f64>();
    let expected = ref_metrics["volume_ml"].as_f64().unwrap();
    assert!((volume - expected).abs() < 1e-6 * expected, "volume {volume} ml, reference {expected}");
}

/// The Fontan studies (models/library/fontan/studies.yaml) run, and move the circulation the way
/// Fontan physiology says: a larger TCPC loss or pulmonary vascular resistance raises the caval
/// pressure and lowers the cardiac output, monotonically over each sweep.
#[test]
fn fontan_studies_run_and_move_the_circulation_the_expected_way() {
    // Looser tolerances than the file's (set for the comparison above): 11 runs in seconds.
    let file = repo_path("models/library/fontan/studies.yaml");
    let loose = ["--set", "simulation.rtol=1e-7", "--set", "simulation.atol=1e-9", "--set", "simulation.steady_tol=1e-6"];
    let out = json(&circuitc(&[&["run", file.to_str().unwrap(), "--json"][..], &loose[..]].concat()));
    for (study, parameter) in [("tcpc_loss", "K_scale"), ("pvr", "PVR_scale")] {
        let points = out["studies"][study]["points"].as_array().unwrap_or_else(|| panic!("no points in {study}"));
        assert!(points.len() >= 4, "{study}: {} points", points.len());
        let mut last: Option<(f64, f64, f64)> = None;
        for p in points {
            assert_eq!(p["status"], "ok", "{study}: {p}");
            let x = p["values"][parameter].as_f64().unwrap();
            let (co, svc) = (p["metrics"]["CO"].as_f64().unwrap(), p["metrics"]["mSVCP"].as_f64().unwrap());
            if let Some((x0, co0, svc0)) = last {
                assert!(x > x0, "{study}: {parameter} not increasing");
                assert!(co < co0 && svc > svc0, "{study} at {parameter} = {x}: CO {co0} -> {co}, mSVCP {svc0} -> {svc}");
            }
            last = Some((x, co, svc));
        }
    }
}

/// The Fontan file's local sensitivity study (a batch study) runs on the library model: no row
/// fails, and the output falls and the caval pressure rises with the TCPC loss and the PVR, the
/// PVR weighing far more (its sigma on CO at least ten times the TCPC loss's).
#[test]
fn fontan_local_sensitivity_runs() {
    let dir = std::env::temp_dir().join(format!("circuitc-fontan-local-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let file = repo_path("models/library/fontan/studies.yaml");
    let out = json(&circuitc(&["run", file.to_str().unwrap(), "--study", "local", "--out", dir.to_str().unwrap(), "--json"]));
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(out["failed"], 0, "{out}");
    let sigma = |metric: &str, parameter: &str| out["sigma"][metric][parameter].as_f64().unwrap_or_else(|| panic!("no sigma {metric} {parameter}"));
    for p in ["K_scale", "PVR_scale"] {
        assert!(sigma("CO", p) < 0.0 && sigma("mSVCP", p) > 0.0, "{p}: CO {}, mSVCP {}", sigma("CO", p), sigma("mSVCP", p));
    }
    assert!(sigma("CO", "PVR_scale").abs() > 10.0 * sigma("CO", "K_scale").abs());
}

/// Smith et al. 2004's minimal model: ventricles sharing a septum in a pericardium (the septal
/// volume solved each time), inertial valves, thoracic pressure, against
/// tests/reference/smith2004.py (DOP853 at 1e-12 in the paper's own volume states, every valve
/// opening and closing located, periodic state by Newton shooting to 1e-11).
#[test]
fn smith2004_matches_its_independent_reference() {
    let rel = "models/library/smith2004/smith2004.yaml";
    // Closed although a source holds the thorax: it only sets the pulmonary vessels' outside
    // pressure, so warm starts keep the blood volume. A leak from pa to the thorax would not.
    assert!(compile(&load(rel)).closed());
    let text = std::fs::read_to_string(repo_path(rel)).unwrap();
    let leaky = text.replace("  R_sys:", "  leak: {kind: resistor, from: pa, to: thorax, R: 100}\n  R_sys:");
    assert!(!compile(&circuitc_model::Netlist::from_yaml_str("leaky.yaml", &leaky).unwrap()).closed());
    let (metrics, waves) = run(rel);
    let (reference, ref_metrics) = load_reference("smith2004_reference", &waves);
    let t = &waves["t"];
    let pairs = [
        ("heart.V_lv", "V_lv"),
        ("heart.V_rv", "V_rv"),
        ("P[lv]", "P_lv"),
        ("P[rv]", "P_rv"),
        ("P[ao]", "P_ao"),
        ("P[vc]", "P_vc"),
        ("P[pa]", "P_pa"),
        ("P[pu]", "P_pu"),
        ("MT.q", "Q_mt"),
        ("AV.q", "Q_av"),
        ("TC.q", "Q_tc"),
        ("PV.q", "Q_pv"),
    ];
    check_against_reference(&waves, &reference, &pairs, &metrics, &ref_metrics);
    // A closed loop conserves its blood: the paper's 1500 ml at every point of the cycle
    // (vessel volumes V = P / E, pulmonary ones from the transmural pressure).
    let initial = ref_metrics["volume_ml"].as_f64().unwrap();
    assert!((initial - 1500.0).abs() < 1e-6);
    for k in 0..t.len() {
        let volume = waves["heart.V_lv"][k]
            + waves["heart.V_rv"][k]
            + waves["C_ao.P"][k] / 0.6913
            + waves["C_vc.P"][k] / 0.0059
            + waves["C_pa.dP"][k] / 0.369
            + waves["C_pu.dP"][k] / 0.0073;
        assert!((volume - initial).abs() < 1e-6 * initial, "volume {volume} ml at t = {}", t[k]);
    }
}

/// A sweep over Smith 2004 (warm-started from one point to the next) lands on the same orbits as
/// cold runs of each point: the thorax's pressure source keeps the loop closed, so each warm
/// start is rescaled to the point's own blood volume (a compliance sweep changes it).
#[test]
fn smith2004_sweeps_match_cold_runs() {
    let dir = std::env::temp_dir().join(format!("circuitc-smith-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let circuit = repo_path("models/library/smith2004/smith2004.yaml");
    let study = dir.join("study.yaml");
    std::fs::write(
        &study,
        format!(
            "circuit: {}\nstudies:\n  aorta:\n    sweep: {{C_ao.C: {{from: 1.1, to: 2.0, step: 0.45}}}}\n",
            circuit.display()
        ),
    )
    .unwrap();
    let out = circuitc(&["run", study.to_str().unwrap(), "--json"]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let points = json(&out)["studies"]["aorta"]["points"].as_array().unwrap().clone();
    assert_eq!(points.len(), 3);
    for p in &points {
        let c = p["values"]["C_ao.C"].as_f64().unwrap();
        let cold = circuitc(&["run", circuit.to_str().unwrap(), "--set", &format!("C_ao.C={c}"), "--json"]);
        assert_eq!(cold.code, 0, "{}", cold.stderr);
        let cold = json(&cold);
        for m in ["CO", "AOSP", "LVEDV", "RVEDV"] {
            let (warm, cold) = (p["metrics"][m].as_f64().unwrap(), cold["metrics"][m].as_f64().unwrap());
            assert!((warm - cold).abs() < 1e-6 * cold.abs(), "C_ao.C = {c}: {m} {warm} warm, {cold} cold");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Korakianitis & Shi 2006: double-cosine chambers with a pressure offset, four leaflet valves
/// (angle dynamics between two stops, orifice flow with a small inertance), sinus-artery-
/// arteriole-capillary-vein loops, against tests/reference/korakianitis_shi2006.py (Radau at
/// 1e-10 with the exact Jacobian, every stop reached or left located as an event).
#[test]
fn korakianitis_shi2006_matches_its_independent_reference() {
    let rel = "models/library/korakianitis_shi2006/korakianitis_shi2006.yaml";
    // Four valves, each with its stops found by root finding.
    assert_eq!(compile(&load(rel)).switch_count(), 4);
    let (metrics, waves) = run(rel);
    let (reference, ref_metrics) = load_reference("korakianitis_shi2006_reference", &waves);
    let pairs = [
        ("LA.V", "V_LA"),
        ("LV.V", "V_LV"),
        ("RA.V", "V_RA"),
        ("RV.V", "V_RV"),
        ("P[la]", "p_LA"),
        ("P[lv]", "p_LV"),
        ("P[ra]", "p_RA"),
        ("P[rv]", "p_RV"),
        ("P[sas]", "p_SAS"),
        ("P[sat]", "p_SAT"),
        ("P[svn]", "p_SVN"),
        ("P[pas]", "p_PAS"),
        ("P[pat]", "p_PAT"),
        ("P[pvn]", "p_PVN"),
        ("L_SAS.q", "Q_SAS"),
        ("L_SAT.q", "Q_SAT"),
        ("L_PAS.q", "Q_PAS"),
        ("L_PAT.q", "Q_PAT"),
        ("MV.q", "Q_MV"),
        ("AV.q", "Q_AV"),
        ("TV.q", "Q_TV"),
        ("PV.q", "Q_PV"),
        ("MV.theta", "theta_MV"),
        ("AV.theta", "theta_AV"),
        ("TV.theta", "theta_TV"),
        ("PV.theta", "theta_PV"),
    ];
    check_against_reference(&waves, &reference, &pairs, &metrics, &ref_metrics);
    // The leaflets never leave [5, 75] degrees.
    for v in ["MV", "AV", "TV", "PV"] {
        let th = &waves[&format!("{v}.theta")];
        assert!(th.iter().all(|&x| x >= 5f64.to_radians() - 1e-9 && x <= 75f64.to_radians() + 1e-9), "{v} left its stops");
    }
}
