//! The study runners against analytic results.

mod common;

use std::f64::consts::PI;

use circuitc_batch::{
    local_study, merge, read_column, search_study, sobol_analyze, sobol_study, uniform_row, BatchError, Bounds, Goal, LocalOptions,
    NelderMeadOptions, Objective, Refine, RunConfig, Sampler, SearchOptions, SobolOptions, Target,
};
use circuitc_gsa::{sobol_indices, SaltelliDesign};
use circuitc_results::{BatchResult, BatchResults, Redo, SCHEMA_VERSION};
use common::*;

/// The study's summary file reads back, typed, as what the study returned (writer -> reader
/// through the results schema), with its version, kind and study name.
fn reads_back(dir: &std::path::Path, study: &str, expected: BatchResult) {
    let path = dir.join(expected.file_name());
    let f: BatchResults = circuitc_results::read(&path, Redo::Batch).unwrap().unwrap();
    assert_eq!((f.schema_version, f.study.as_str(), f.result.kind()), (SCHEMA_VERSION, study, expected.kind()));
    // NaN != NaN: compare the serialised forms (NaN is `null` in both).
    assert_eq!(serde_json::to_string(&f.result).unwrap(), serde_json::to_string(&expected).unwrap());
}

fn cfg(dir: &std::path::Path) -> RunConfig {
    let mut c = RunConfig::new(dir);
    c.chunk_rows = 1000;
    c.threads = Some(2);
    c.progress = false;
    c
}

fn ishigami_params() -> Vec<(String, Bounds)> {
    ["x1", "x2", "x3"].iter().map(|n| (n.to_string(), Bounds::linear(-PI, PI))).collect()
}

fn ishigami_make() -> Box<dyn circuitc_batch::Evaluator> {
    // A second, constant output checks that every metric is analysed on its own.
    boxed(&["y", "c"], |x| Ok(vec![ishigami(x), 3.0]))
}

#[test]
fn ishigami_first_and_total_order_within_bootstrap_intervals() {
    let dir = test_dir("ishigami");
    let opts = SobolOptions { base_samples: 4096, ..Default::default() };
    let run = sobol_study("gsa_small", "ishigami", &ishigami_params(), &opts, &ishigami_make, &cfg(&dir)).unwrap();
    assert!(run.warnings.is_empty(), "{:?}", run.warnings);
    assert_eq!(run.summary.rows, 4096 * 5);
    let r = run.result.unwrap();
    reads_back(&dir, "gsa_small", BatchResult::Sobol(r.clone()));
    assert_eq!(r.failed, 0);
    let (s1, st, _) = ishigami_indices();
    let y = r.indices.get("y").unwrap();
    for (j, name) in ["x1", "x2", "x3"].iter().enumerate() {
        let p = y.get(name).unwrap();
        assert!((p.s1 - s1[j]).abs() <= p.s1_conf, "S1[{name}] = {} ± {}, analytic {}", p.s1, p.s1_conf, s1[j]);
        assert!((p.st - st[j]).abs() <= p.st_conf, "ST[{name}] = {} ± {}, analytic {}", p.st, p.st_conf, st[j]);
        // The intervals are informative, not huge.
        assert!(p.s1_conf < 0.1 && p.st_conf < 0.1);
        assert!(p.s2.is_none());
    }
    // A constant metric has all indices zero (SALib's convention).
    let c = r.indices.get("c").unwrap().get("x1").unwrap();
    assert_eq!((c.s1, c.st), (0.0, 0.0));

    // Convergence: N/8 .. N, the last equal to the main result.
    let conv = r.convergence.get("y").unwrap();
    assert_eq!(conv.iter().map(|s| s.base_samples).collect::<Vec<_>>(), [512, 1024, 2048, 4096]);
    assert_eq!(&conv[3].indices, y);

    // The JSON has the documented shape; the CSV files are there.
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("sobol.json")).unwrap()).unwrap();
    let x2 = &json["indices"]["y"]["x2"];
    for k in ["S1", "S1_conf", "ST", "ST_conf"] {
        assert!(x2[k].is_f64(), "{k} missing in {x2}");
    }
    assert_eq!(json["failed"], 0);
    assert!(json["convergence"]["y"].is_array());
    let csv = std::fs::read_to_string(dir.join("sobol_indices.csv")).unwrap();
    assert!(csv.starts_with("metric,parameter,S1,S1_conf,ST,ST_conf\ny,x1,"));
    assert_eq!(csv.lines().count(), 1 + 2 * 3);
    assert!(dir.join("sobol_convergence.csv").exists());

    // Re-analysing with other bootstrap settings through a resume computes no row.
    let opts2 = SobolOptions { num_resamples: 50, metrics: Some(vec!["y".into()]), ..opts.clone() };
    let mut c = cfg(&dir);
    c.resume = true;
    let run2 = sobol_study("gsa_small", "ishigami", &ishigami_params(), &opts2, &ishigami_make, &c).unwrap();
    assert_eq!(run2.summary.chunks_run, 0);
    let r2 = run2.result.unwrap();
    assert_eq!(r2.indices.len(), 1);
    assert_eq!(r2.indices.get("y").unwrap().get("x1").unwrap().s1, y.get("x1").unwrap().s1);

    // Another seed is another design: resume refuses.
    let opts3 = SobolOptions { scramble: Some(7), ..opts.clone() };
    let e = sobol_study("sobol", "ishigami", &ishigami_params(), &opts3, &ishigami_make, &c).unwrap_err();
    assert!(matches!(e, BatchError::Mismatch(_)) && e.to_string().contains("fingerprint"), "{e}");
    let e = sobol_study("sobol", "another model", &ishigami_params(), &opts, &ishigami_make, &c).unwrap_err();
    assert!(matches!(e, BatchError::Mismatch(_)), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ishigami_second_order_sharded_and_merged() {
    let opts = SobolOptions {
        base_samples: 2048,
        second_order: true,
        scramble: None,
        metrics: Some(vec!["y".into()]),
        convergence: false,
        ..Default::default()
    };
    let params = ishigami_params();
    let mut dirs = Vec::new();
    for k in 1..=2 {
        let d = test_dir(&format!("ishigami-s2-shard{k}"));
        let mut c = cfg(&d);
        c.shard = Some((k, 2));
        let run = sobol_study("sobol", "ishigami", &params, &opts, &ishigami_make, &c).unwrap();
        assert!(run.summary.complete && run.result.is_none(), "a shard is not analysed");
        // Analysing a shard is refused.
        let e = sobol_analyze(&d, &params, &opts).unwrap_err();
        assert!(e.to_string().contains("merge the shards first"), "{e}");
        dirs.push(d);
    }
    let out = test_dir("ishigami-s2-merged").join("out");
    merge(&dirs, &out).unwrap();
    let r = sobol_analyze(&out, &params, &opts).unwrap();
    assert_eq!(r.rows, 2048 * 8);
    let (s1, st, s13) = ishigami_indices();
    let y = r.indices.get("y").unwrap();
    for (j, name) in ["x1", "x2", "x3"].iter().enumerate() {
        let p = y.get(name).unwrap();
        assert!((p.s1 - s1[j]).abs() <= p.s1_conf, "S1[{name}]");
        assert!((p.st - st[j]).abs() <= p.st_conf, "ST[{name}]");
    }
    let x1 = y.get("x1").unwrap();
    let (s2, c2) = (x1.s2.as_ref().unwrap(), x1.s2_conf.as_ref().unwrap());
    for (q, want) in [("x2", 0.0), ("x3", s13)] {
        let (v, c) = (*s2.get(q).unwrap(), *c2.get(q).unwrap());
        assert!((v - want).abs() <= c, "S2[x1,{q}] = {v} ± {c}, analytic {want}");
    }
    let x2 = y.get("x2").unwrap();
    let (v, c) = (*x2.s2.as_ref().unwrap().get("x3").unwrap(), *x2.s2_conf.as_ref().unwrap().get("x3").unwrap());
    assert!(v.abs() <= c, "S2[x2,x3] = {v} ± {c}");
    assert!(y.get("x3").unwrap().s2.is_none(), "no later parameter");
    let s2csv = std::fs::read_to_string(out.join("sobol_s2.csv")).unwrap();
    assert_eq!(s2csv.lines().count(), 1 + 3);
    for d in dirs.into_iter().chain([out.parent().unwrap().to_path_buf()]) {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn g_function_within_bootstrap_intervals() {
    let a = [0.0, 1.0, 4.5, 9.0];
    let dir = test_dir("gfun");
    let params: Vec<(String, Bounds)> = (0..4).map(|i| (format!("x{i}"), Bounds::linear(0.0, 1.0))).collect();
    let make = move || boxed(&["g"], move |x| Ok(vec![g_function(x, &a)]));
    let opts = SobolOptions { base_samples: 4096, convergence: false, ..Default::default() };
    let r = sobol_study("sobol", "g", &params, &opts, &make, &cfg(&dir)).unwrap().result.unwrap();
    let (s1, st) = g_indices(&a);
    for (j, (_, p)) in r.indices.get("g").unwrap().iter().enumerate() {
        assert!((p.s1 - s1[j]).abs() <= p.s1_conf, "S1[{j}] {} vs {}", p.s1, s1[j]);
        assert!((p.st - st[j]).abs() <= p.st_conf, "ST[{j}] {} vs {}", p.st, st[j]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Failure policy: a base-sample group with a failed row is left out, and the indices are
/// those of the remaining groups.
#[test]
fn sobol_excludes_base_sample_groups_with_failures() {
    let dir = test_dir("sobol-failures");
    // Fails (Err or panic) on a thin slab of x3, unrelated to the output's structure.
    let fails = |x: &[f64]| (((x[2] + PI) * 1000.0) as u64).is_multiple_of(37);
    let make = move || {
        boxed(&["y"], move |x| {
            if fails(x) {
                if x[0] > 0.0 {
                    panic!("diverged");
                }
                return Err("did not converge".into());
            }
            Ok(vec![ishigami(x)])
        })
    };
    let n = 2048;
    let opts = SobolOptions { base_samples: n, convergence: true, ..Default::default() };
    let r = sobol_study("sobol", "ishigami-failing", &ishigami_params(), &opts, &make, &cfg(&dir)).unwrap().result.unwrap();

    // The expected exclusions and indices, from the design itself.
    let design = SaltelliDesign::new(n, 3, false, 0, Some(0));
    let bounds = [Bounds::linear(-PI, PI); 3];
    let mut x = [0.0; 3];
    let (mut failed_rows, mut bad_groups, mut kept) = (0, 0, Vec::new());
    let mut kept_first_half = Vec::new();
    for g in 0..n {
        let mut group = Vec::new();
        let mut bad = false;
        for r in g * 5..(g + 1) * 5 {
            design.row_mapped(r, &bounds, &mut x);
            if fails(&x) {
                failed_rows += 1;
                bad = true;
            }
            group.push(ishigami(&x));
        }
        if bad {
            bad_groups += 1;
        } else {
            if g < n / 2 {
                kept_first_half.extend_from_slice(&group);
            }
            kept.extend(group);
        }
    }
    assert!(bad_groups > 20 && failed_rows >= bad_groups, "the test needs failures");
    assert_eq!(r.failed, failed_rows);
    assert_eq!(*r.groups_excluded.get("y").unwrap(), bad_groups);
    let want = sobol_indices(&kept, 3, false, 100, 0.95, 0).unwrap();
    let got = r.indices.get("y").unwrap();
    for (j, (_, p)) in got.iter().enumerate() {
        assert_eq!((p.s1, p.st, p.s1_conf), (want.s1[j], want.st[j], want.s1_conf[j]));
    }
    // The convergence step at N/2 uses the first N/2 groups, minus their failures.
    let half = &r.convergence.get("y").unwrap()[2];
    assert_eq!(half.base_samples, n / 2);
    assert_eq!(half.groups_used as usize, kept_first_half.len() / 5);
    let want_half = sobol_indices(&kept_first_half, 3, false, 100, 0.95, 0).unwrap();
    assert_eq!(half.indices.get("x2").unwrap().st, want_half.st[1]);
    // And the answer is still the Ishigami one.
    let (s1, st, _) = ishigami_indices();
    for (j, (_, p)) in got.iter().enumerate() {
        assert!((p.s1 - s1[j]).abs() <= p.s1_conf && (p.st - st[j]).abs() <= p.st_conf);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sobol_bad_input() {
    let dir = test_dir("sobol-bad");
    let c = cfg(&dir);
    let run = |params: &[(String, Bounds)], opts: &SobolOptions| sobol_study("sobol", "m", params, opts, &ishigami_make, &c);
    let invalid = |r: Result<_, BatchError>, needle: &str| {
        let e = r.unwrap_err();
        assert!(matches!(e, BatchError::Invalid(_)) && e.exit_code() == 2, "{e}");
        assert!(e.to_string().contains(needle), "`{e}` lacks `{needle}`");
    };
    let ok = ishigami_params();
    let zero = SobolOptions { base_samples: 0, ..Default::default() };
    invalid(run(&ok, &zero), "zero");
    let mut p = ok.clone();
    p[1].1 = Bounds::linear(2.0, 2.0);
    invalid(run(&p, &SobolOptions::default()), "parameter `x2`: lower bound 2 must be less than upper bound 2");
    p[1].1 = Bounds::log(0.0, 5.0);
    invalid(run(&p, &SobolOptions::default()), "parameter `x2`: log-scale bounds must be positive");
    let unknown = SobolOptions { metrics: Some(vec!["LVEF".into()]), ..Default::default() };
    invalid(run(&ok, &unknown), "unknown metric `LVEF`");
    assert!(!dir.join("manifest.json").exists(), "nothing ran");

    // A base count that is not a power of two runs, with a warning (as SALib).
    let odd = SobolOptions { base_samples: 100, convergence: false, ..Default::default() };
    let r = run(&ok, &odd).unwrap();
    assert_eq!(r.warnings.len(), 1);
    assert!(r.warnings[0].contains("not a power of two"), "{:?}", r.warnings);
    assert!(r.result.is_some());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Outputs linear in the parameters: the objective is a quadratic bowl with its minimum
/// where every target is met, at x* = (2, 3, 1.5).
fn bowl_make() -> Box<dyn circuitc_batch::Evaluator> {
    boxed(&["m1", "m2", "m3", "prod"], |x| Ok(vec![x[0] + 0.5 * x[1], x[1] - 0.25 * x[2], x[2] + 0.1 * x[0], x[0] * x[1]]))
}

fn bowl_targets() -> Vec<Target> {
    let xs = [2.0, 3.0, 1.5];
    vec![
        Target::value("m1", xs[0] + 0.5 * xs[1]),
        Target::value("m2", xs[1] - 0.25 * xs[2]).weighted(2.0),
        Target::value("m3", xs[2] + 0.1 * xs[0]),
        // Met at the optimum (6): contributes nothing there.
        Target::range("prod", 5.0, 7.0),
    ]
}

fn bowl_objective(y: &[f64]) -> f64 {
    let t = [3.5, 2.625, 1.7];
    let w = [1.0, 2.0, 1.0];
    let mut s = 0.0;
    for i in 0..3 {
        s += w[i] * ((y[i] - t[i]) / t[i]).powi(2);
    }
    if y[3] < 5.0 {
        s += ((y[3] - 5.0) / 5.0).powi(2);
    } else if y[3] > 7.0 {
        s += ((y[3] - 7.0) / 7.0).powi(2);
    }
    s
}

#[test]
fn search_recovers_the_optimum_of_a_quadratic_bowl() {
    let dir = test_dir("search");
    let params: Vec<(String, Bounds)> =
        vec![("a".into(), Bounds::linear(0.5, 10.0)), ("b".into(), Bounds::log(0.5, 10.0)), ("c".into(), Bounds::linear(0.0, 5.0))];
    let opts = SearchOptions {
        sampler: Sampler::Sobol { scramble: Some(3), skip: 0 },
        samples: 4096,
        targets: bowl_targets(),
        objective: Objective::SumSquaredRelative,
        top_k: 5,
        refine: Some(Refine { starts: 2, options: NelderMeadOptions::default() }),
    };
    let run = search_study("search", "bowl", &params, &opts, &bowl_make, &cfg(&dir)).unwrap();
    assert!(run.warnings.is_empty());
    let r = run.result.unwrap();
    reads_back(&dir, "search", BatchResult::Search(r.clone()));
    assert_eq!((r.rows, r.failed, r.scored), (4096, 0, 4096));
    assert_eq!(r.top.len(), 5);

    // The ranking is the true one: recompute every row's objective independently.
    let cols: Vec<Vec<f64>> = ["m1", "m2", "m3", "prod"].iter().map(|m| read_column(&dir, m).unwrap()).collect();
    let mut all: Vec<(f64, u64)> =
        (0..4096).map(|i| (bowl_objective(&[cols[0][i], cols[1][i], cols[2][i], cols[3][i]]), i as u64)).collect();
    all.sort_by(|a, b| a.partial_cmp(b).unwrap());
    for (k, t) in r.top.iter().enumerate() {
        assert_eq!(t.rank, k + 1);
        assert_eq!(t.row, all[k].1);
        assert!((t.objective - all[k].0).abs() <= 1e-12 * (1.0 + all[k].0));
    }
    let best = &r.top[0];
    let xs = [2.0, 3.0, 1.5];
    for (j, (_, v)) in best.inputs.iter().enumerate() {
        assert!((v - xs[j]).abs() < 0.6, "best sample {:?}", best.inputs);
    }
    // Nelder-Mead from the best rows reaches the optimum.
    assert_eq!(r.refined.len(), 2);
    for p in &r.refined {
        assert!(p.objective < 1e-12, "refined objective {}", p.objective);
        for (j, (_, v)) in p.inputs.iter().enumerate() {
            assert!((v - xs[j]).abs() < 1e-4, "refined {:?}", p.inputs);
        }
        assert!((p.outputs.get("prod").unwrap() - 6.0).abs() < 1e-3);
    }
    let top_csv = std::fs::read_to_string(dir.join("search_top.csv")).unwrap();
    assert!(top_csv.starts_with("rank,row,objective,a,b,c,m1,m2,m3,prod\n1,"));
    assert!(dir.join("search_refined.csv").exists() && dir.join("search.json").exists());

    // New targets re-rank through a resume without recomputing rows.
    let mut opts2 = opts.clone();
    opts2.targets = vec![Target::value("m1", 8.0)];
    opts2.refine = None;
    opts2.top_k = 1;
    let mut c = cfg(&dir);
    c.resume = true;
    let run2 = search_study("search", "bowl", &params, &opts2, &bowl_make, &c).unwrap();
    assert_eq!(run2.summary.chunks_run, 0);
    let t = &run2.result.unwrap().top[0];
    let m1 = t.outputs.get("m1").unwrap();
    assert!((m1 - 8.0).abs() < 0.1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn search_samplers_lhs_uniform_saltelli() {
    let params: Vec<(String, Bounds)> =
        vec![("a".into(), Bounds::linear(0.5, 10.0)), ("b".into(), Bounds::linear(0.5, 10.0)), ("c".into(), Bounds::linear(0.0, 5.0))];
    let base = SearchOptions {
        sampler: Sampler::Lhs { seed: 11 },
        samples: 1000,
        targets: bowl_targets(),
        objective: Objective::default(),
        top_k: 3,
        refine: None,
    };
    // LHS: exactly one point per stratum in every dimension.
    let dir = test_dir("search-lhs");
    let r = search_study("search", "bowl", &params, &base, &bowl_make, &cfg(&dir)).unwrap();
    assert_eq!(r.summary.rows, 1000);
    for (name, b) in &params {
        let col = read_column(&dir, name).unwrap();
        let mut hit = vec![false; 1000];
        for v in col {
            let k = ((v - b.lower) / (b.upper - b.lower) * 1000.0).floor() as usize;
            assert!(!hit[k.min(999)], "two points in stratum {k} of {name}");
            hit[k.min(999)] = true;
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();

    // Uniform rows are circuitc_gsa::uniform's, computed by random access.
    let dir = test_dir("search-uniform");
    let opts = SearchOptions { sampler: Sampler::Uniform { seed: 5 }, samples: 777, ..base.clone() };
    search_study("search", "bowl", &params, &opts, &bowl_make, &cfg(&dir)).unwrap();
    let u = circuitc_gsa::uniform(777, 3, 5);
    let a = read_column(&dir, "c").unwrap();
    for i in 0..777 {
        assert_eq!(a[i], params[2].1.map(u[i][2]));
    }
    let mut row = [0.0; 3];
    uniform_row(5, 3, 776, &mut row);
    assert_eq!(row.to_vec(), u[776]);
    std::fs::remove_dir_all(&dir).unwrap();

    // Saltelli: N (D + 2) rows; a custom objective.
    let dir = test_dir("search-saltelli");
    let opts = SearchOptions {
        sampler: Sampler::Saltelli { second_order: true, scramble: None, skip: 0 },
        samples: 64,
        objective: Objective::Custom(std::sync::Arc::new(|y: &[f64]| (y[3] - 20.0).abs())),
        targets: vec![],
        ..base.clone()
    };
    let r = search_study("search", "bowl", &params, &opts, &bowl_make, &cfg(&dir)).unwrap();
    assert_eq!(r.summary.rows, 64 * 8);
    let top = r.result.unwrap().top;
    assert!((top[0].outputs.get("prod").unwrap() - 20.0).abs() == top[0].objective);
    std::fs::remove_dir_all(&dir).unwrap();

    // Bad input.
    let dir = test_dir("search-bad");
    let bad = |o: &SearchOptions, needle: &str| {
        let e = search_study("search", "bowl", &params, o, &bowl_make, &cfg(&dir)).unwrap_err();
        assert!(matches!(e, BatchError::Invalid(_)), "{e}");
        assert!(e.to_string().contains(needle), "`{e}` lacks `{needle}`");
    };
    bad(&SearchOptions { samples: 0, ..base.clone() }, "zero");
    bad(&SearchOptions { targets: vec![Target::value("LVEF", 0.6)], ..base.clone() }, "unknown metric `LVEF`");
    bad(
        &SearchOptions { targets: vec![Target { metric: "m1".into(), goal: Goal::Range(3.0, 1.0), weight: 1.0 }], ..base.clone() },
        "lower <= upper",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn local_sensitivity_of_a_power_law() {
    // y = x1^2 / x2: sigma = 2 and -1 exactly in the limit; z = 5 (constant): sigma 0;
    // w = x1 - 3 with x1 = 3 at baseline: y0 = 0, undefined.
    let make = || boxed(&["y", "z", "w"], |x| Ok(vec![x[0] * x[0] / x[1], 5.0, x[0] - 3.0]));
    let params = vec![("x1".to_string(), 3.0), ("x2".to_string(), 0.7)];
    let h = 0.01;

    let dir = test_dir("local-fwd");
    let r = local_study("local", "power", &params, &LocalOptions::default(), &make, &cfg(&dir)).unwrap().result.unwrap();
    // Undefined sigmas (`null`) read back as NaN.
    reads_back(&dir, "local", BatchResult::Local(r.clone()));
    let y = r.sigma.get("y").unwrap();
    let (s1, s2) = (*y.get("x1").unwrap(), *y.get("x2").unwrap());
    // Forward differences: ((1 + h)^p - 1) / h = p + p (p - 1) h / 2 + O(h^2).
    assert!((s1 - ((1.0f64 + h).powi(2) - 1.0) / h).abs() < 1e-9, "{s1}");
    assert!((s2 - ((1.0f64 + h).powi(-1) - 1.0) / h).abs() < 1e-9, "{s2}");
    assert!((s1 - 2.0).abs() < 0.011 && (s2 + 1.0).abs() < 0.011);
    assert_eq!(*r.sigma.get("z").unwrap().get("x1").unwrap(), 0.0);
    assert!(r.sigma.get("w").unwrap().get("x1").unwrap().is_nan());
    assert_eq!(r.table.len(), 6);
    // Top by |sigma|: x1 then x2 on y; undefined ones left out.
    assert_eq!((r.top[0].metric.as_str(), r.top[0].parameter.as_str()), ("y", "x1"));
    assert_eq!((r.top[1].metric.as_str(), r.top[1].parameter.as_str()), ("y", "x2"));
    assert!(r.top.iter().all(|e| !e.sigma.is_nan()));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("local.json")).unwrap()).unwrap();
    assert!(json["sigma"]["w"]["x1"].is_null());
    assert!(dir.join("local_sensitivity.csv").exists() && dir.join("local_top.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();

    let dir = test_dir("local-central");
    let opts = LocalOptions { central: true, top_k: 1, metrics: Some(vec!["y".into()]), ..Default::default() };
    let run = local_study("local", "power", &params, &opts, &make, &cfg(&dir)).unwrap();
    assert_eq!(run.summary.rows, 5);
    let r = run.result.unwrap();
    reads_back(&dir, "local", BatchResult::Local(r.clone()));
    let y = r.sigma.get("y").unwrap();
    // Central: ((1 + h)^p - (1 - h)^p) / (2h): exactly 2 for p = 2, -1 / (1 - h^2) for p = -1.
    assert!((y.get("x1").unwrap() - 2.0).abs() < 1e-12);
    assert!((y.get("x2").unwrap() + 1.0 / (1.0 - h * h)).abs() < 1e-12);
    assert_eq!(r.top.len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();

    let dir = test_dir("local-bad");
    let e = local_study("local", "p", &[("x1".into(), 0.0)], &LocalOptions::default(), &make, &cfg(&dir)).unwrap_err();
    assert!(e.to_string().contains("nonzero"), "{e}");
    let e = local_study("local", "p", &params, &LocalOptions { rel_step: 0.0, ..Default::default() }, &make, &cfg(&dir)).unwrap_err();
    assert!(e.to_string().contains("relative step"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn adaptive_sobol_stops_at_the_first_n_whose_intervals_are_narrow() {
    let dir = test_dir("adaptive");
    let target = 0.05;
    // The study's samples are the cap; the stages double from 64 along the same design.
    let opts = SobolOptions { base_samples: 1 << 15, convergence: false, ..Default::default() };
    let run =
        circuitc_batch::sobol_adaptive("adaptive", "ishigami", &ishigami_params(), &opts, target, &ishigami_make, &cfg(&dir)).unwrap();
    let r = run.result.unwrap();
    let a = r.adaptive.clone().unwrap();
    assert!(a.reached, "{a:?}");
    let ns: Vec<u64> = a.stages.iter().map(|s| s.base_samples).collect();
    assert_eq!(ns[0], circuitc_batch::ADAPTIVE_START);
    assert!(ns.windows(2).all(|w| w[1] == 2 * w[0]), "{ns:?}");
    let n = *ns.last().unwrap();
    assert_eq!((r.base_samples, r.rows), (n, n * 5));
    assert!(n < opts.base_samples, "stopped before the cap");
    // It stopped at the first stage whose widest half-width is within the target.
    for (i, s) in a.stages.iter().enumerate() {
        let w = s.max_s1_conf.max(s.max_st_conf);
        assert_eq!(w <= target, i + 1 == a.stages.len(), "stage {i}: {s:?}");
    }
    // Only the chunks holding the first N (D + 2) rows were computed.
    let chunks = std::fs::read_dir(dir.join("chunks")).unwrap().count() as u64;
    assert_eq!(chunks, (n * 5).div_ceil(1000));
    // The stage's indices are those of a plain study of N base samples: the same rows.
    let plain_dir = test_dir("adaptive-plain");
    let plain_opts = SobolOptions { base_samples: n, ..opts.clone() };
    let plain =
        sobol_study("plain", "ishigami", &ishigami_params(), &plain_opts, &ishigami_make, &cfg(&plain_dir)).unwrap().result.unwrap();
    assert_eq!(serde_json::to_string(&r.indices).unwrap(), serde_json::to_string(&plain.indices).unwrap());
    let (s1, st, _) = ishigami_indices();
    let y = r.indices.get("y").unwrap();
    for (j, name) in ["x1", "x2", "x3"].iter().enumerate() {
        let p = y.get(name).unwrap();
        assert!((p.s1 - s1[j]).abs() <= p.s1_conf && (p.st - st[j]).abs() <= p.st_conf, "{name}: {p:?}");
    }
    reads_back(&dir, "adaptive", BatchResult::Sobol(r));
    // A full run afterwards continues the same directory, reusing every chunk.
    let full = sobol_study("adaptive", "ishigami", &ishigami_params(), &opts, &ishigami_make, &cfg(&dir)).unwrap();
    assert_eq!(full.summary.chunks_skipped, chunks);
    assert!(full.result.unwrap().adaptive.is_none());
}
