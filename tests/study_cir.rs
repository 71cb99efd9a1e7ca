//! Study files in the compact language: `models/lung_resection.cir` declares the same studies
//! as `models/lung_resection.yaml`, so both must read into the same studies on the same
//! circuit and run to the same results; `circuitc convert` carries a study file either way;
//! bad study input gets located errors.

use circuitc_analysis::study::{Study, StudyFile, StudyKind};
use circuitc_model::Netlist;
use circuitc_syntax::{parse_cir_file, parse_yaml, read_source};
mod common;

use common::{circuitc, json, repo_path as repo};
use std::path::{Path, PathBuf};

fn load_circuit(path: &Path) -> Netlist {
    let file = read_source(path).unwrap_or_else(|d| panic!("{d}"));
    let ast = circuitc_syntax::parse_circuit_file(&file).unwrap_or_else(|d| panic!("{d}"));
    Netlist::from_ast(&ast).unwrap_or_else(|d| panic!("{d}"))
}

fn yaml_study(path: &Path) -> StudyFile {
    let file = read_source(path).unwrap_or_else(|d| panic!("{d}"));
    let tree = parse_yaml(&file).unwrap_or_else(|d| panic!("{d}"));
    let loader = |p: &Path, _: &circuitc_syntax::Span| Ok(load_circuit(p));
    StudyFile::from_tree(&file, &tree, &loader).unwrap_or_else(|d| panic!("{d}"))
}

fn cir_study(path: &Path) -> StudyFile {
    let file = read_source(path).unwrap_or_else(|d| panic!("{d}"));
    let cir = parse_cir_file(&file).unwrap_or_else(|d| panic!("{}", d.render()));
    StudyFile::from_cir(&file, &cir).unwrap_or_else(|d| panic!("{d}"))
}

/// `Debug` text with every source location (`FILE.yaml:3:14`, `FILE.cir:20:5`) removed: what
/// a study says, not where it was written.
fn without_spans(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut token = String::new();
    let flush = |token: &mut String, out: &mut String| {
        let is_span = [".yaml:", ".yml:", ".cir:"].iter().any(|ext| {
            token.rfind(ext).is_some_and(|i| {
                let rest = &token[i + ext.len()..];
                let mut parts = rest.split(':');
                matches!((parts.next(), parts.next(), parts.next()),
                    (Some(l), Some(c), None) if !l.is_empty() && !c.is_empty()
                        && l.chars().all(|ch| ch.is_ascii_digit()) && c.chars().all(|ch| ch.is_ascii_digit()))
            })
        });
        out.push_str(if is_span { "@" } else { token.as_str() });
        token.clear();
    };
    for ch in text.chars() {
        if ch.is_whitespace() || ",()[]{}".contains(ch) {
            flush(&mut token, &mut out);
            out.push(ch);
        } else {
            token.push(ch);
        }
    }
    flush(&mut token, &mut out);
    out
}

fn describe(s: &Study) -> String {
    without_spans(&format!("{s:?}"))
}

#[test]
fn without_spans_removes_locations_only() {
    assert_eq!(without_spans("Spanned { value: \"a\", span: m/x.cir:3:14 }"), "Spanned { value: \"a\", span: @ }");
    assert_eq!(without_spans("(\"RV.Emax\", Number(0.8), x.yaml:1:2)"), "(\"RV.Emax\", Number(0.8), @)");
    // A number or a name that merely mentions an extension stays.
    assert_eq!(without_spans("a.cir b.yaml:x 3:4"), "a.cir b.yaml:x 3:4");
}

#[test]
fn the_cir_study_file_declares_the_yaml_studies() {
    let y = yaml_study(&repo("models/lung_resection.yaml"));
    let c = cir_study(&repo("models/lung_resection.cir"));
    let names = |sf: &StudyFile| sf.studies.iter().map(|s| s.name.value.clone()).collect::<Vec<_>>();
    assert_eq!(names(&y), names(&c));
    assert_eq!(names(&c), ["afterload", "anatomical", "contractility", "combined", "attribution", "search", "local", "sobol", "fit_preop"]);
    for (a, b) in y.studies.iter().zip(&c.studies) {
        assert_eq!(describe(a), describe(b), "study `{}`", a.name.value);
        // Sanity: the comparison sees the points and settings, not only the names.
        match &b.kind {
            StudyKind::Points(p) => assert!(!p.is_empty()),
            StudyKind::Attribution(a) => assert_eq!(a.cohorts.len(), 9),
            StudyKind::Batch { settings, .. } => assert!(matches!(settings.value, circuitc_syntax::Tree::Map(_))),
        }
    }
    // Errors in the .cir studies point into the .cir file.
    assert!(c.studies[0].name.span.file.name.ends_with("lung_resection.cir"));
    // The same circuit: heart_lung.cir is the text form of heart_lung.yaml.
    assert_eq!(y.netlist.name, c.netlist.name);
    let (ry, sy) = circuitc_compile::compile_netlist(&y.netlist).unwrap_or_else(|d| panic!("{d}"));
    let (rc, sc) = circuitc_compile::compile_netlist(&c.netlist).unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(format!("{:?}", ry.primitives), format!("{:?}", rc.primitives));
    assert_eq!(ry.simulation, rc.simulation);
    assert_eq!(format!("{sy:?}"), format!("{sc:?}"));
}

#[test]
fn a_changed_study_is_seen_as_different() {
    // The comparison above can fail: one changed number in the .cir gives a different study.
    let text = std::fs::read_to_string(repo("models/lung_resection.cir")).unwrap();
    let changed = text.replacen("step=0.05}}", "step=0.1}}", 1);
    assert_ne!(text, changed);
    let dir = tmp("changed");
    std::fs::copy(repo("models/heart_lung.cir"), dir.join("heart_lung.cir")).unwrap();
    std::fs::write(dir.join("lung_resection.cir"), changed).unwrap();
    let y = yaml_study(&repo("models/lung_resection.yaml"));
    let c = cir_study(&dir.join("lung_resection.cir"));
    assert_ne!(describe(&y.studies[0]), describe(&c.studies[0]));
    assert_eq!(describe(&y.studies[1]), describe(&c.studies[1]));
}

fn tmp(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("circuitc-study-cir-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn p(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn run_gives_the_yaml_results() {
    let yaml = repo("models/lung_resection.yaml");
    let cir = repo("models/lung_resection.cir");
    // Two quick studies (the whole file is ~190 simulations).
    for study in ["afterload", "anatomical"] {
        let a = json(&circuitc(&["run", p(&yaml), "--study", study, "--json"]));
        let b = json(&circuitc(&["run", p(&cir), "--study", study, "--json"]));
        assert!(a["studies"][study]["points"].as_array().is_some_and(|p| p.len() >= 8), "{a}");
        assert_eq!(a, b, "study `{study}`");
    }
}

#[test]
fn check_lists_the_same_studies() {
    let a = circuitc(&["check", p(&repo("models/lung_resection.yaml"))]);
    let b = circuitc(&["check", p(&repo("models/lung_resection.cir"))]);
    assert_eq!(a.code, 0, "{}", a.stderr);
    assert_eq!(b.code, 0, "{}", b.stderr);
    // The first line names the file; the rest (circuit, states, studies) must agree.
    let rest = |s: &str| s.lines().skip(1).map(str::to_string).collect::<Vec<_>>();
    assert_eq!(rest(&a.stdout), rest(&b.stdout));
    assert!(b.stdout.contains("sobol") && b.stdout.contains("run with --study sobol"), "{}", b.stdout);
}

#[test]
fn convert_carries_a_study_file_both_ways() {
    let dir = tmp("convert");
    let cir = dir.join("from_yaml.cir");
    let yaml = dir.join("from_cir.yaml");
    let back = dir.join("back.cir");
    let c = circuitc(&["convert", p(&repo("models/lung_resection.yaml")), p(&cir)]);
    assert_eq!(c.code, 0, "{}", c.stderr);
    let c = circuitc(&["convert", p(&repo("models/lung_resection.cir")), p(&yaml)]);
    assert_eq!(c.code, 0, "{}", c.stderr);
    let c = circuitc(&["convert", p(&yaml), p(&back)]);
    assert_eq!(c.code, 0, "{}", c.stderr);
    // Each converted file is self-contained (the circuit is embedded) and says the same.
    let y = yaml_study(&repo("models/lung_resection.yaml"));
    for sf in [cir_study(&cir), yaml_study(&yaml), cir_study(&back)] {
        assert!(sf.circuit_path.is_none());
        assert_eq!(sf.studies.len(), y.studies.len());
        for (a, b) in y.studies.iter().zip(&sf.studies) {
            assert_eq!(describe(a), describe(b), "study `{}` of {}", a.name.value, sf.file.name);
        }
        let (ry, _) = circuitc_compile::compile_netlist(&y.netlist).unwrap();
        let (rc, _) = circuitc_compile::compile_netlist(&sf.netlist).unwrap();
        assert_eq!(format!("{:?}", ry.primitives), format!("{:?}", rc.primitives));
    }
    // A converted .cir study file is formatted: formatting keeps it.
    let f = circuitc(&["fmt", "--check", p(&cir)]);
    assert_eq!(f.code, 0, "{}", f.stderr);
    let f = circuitc(&["fmt", "--check", p(&repo("models/lung_resection.cir"))]);
    assert_eq!(f.code, 0, "{}", f.stderr);
}

fn expect_error(name: &str, text: &str, line_col: &str, needle: &str) {
    let dir = tmp(name);
    std::fs::copy(repo("models/heart_lung.cir"), dir.join("heart_lung.cir")).unwrap();
    let path = dir.join(format!("{name}.cir"));
    std::fs::write(&path, format!("include \"heart_lung.cir\"\n{text}")).unwrap();
    let o = circuitc(&["check", p(&path)]);
    assert_eq!(o.code, 2, "{name}: {}", o.stderr);
    assert!(o.stderr.contains(&format!("{name}.cir:{line_col}")), "{name}: expected {line_col} in\n{}", o.stderr);
    assert!(o.stderr.contains(needle), "{name}: expected `{needle}` in\n{}", o.stderr);
}

#[test]
fn bad_studies_point_into_the_cir_file() {
    expect_error("unknown_param", "study a sweep={RV.Emx={from=0.4, to=0.8, step=0.1}}\n", "2:16", "did you mean `RV.Emax`?");
    expect_error("unknown_field", "study a\n    sweeep={T={values=[0.8]}}\n", "3:5", "unknown study field `sweeep`");
    expect_error("empty_range", "study a sweep={RV.Emax={from=0.4, to=0.8, step=-0.1}}\n", "2:48", "the range is empty");
    expect_error("twice", "study a sweep={T={values=[0.8]}}\nstudy a sweep={T={values=[0.9]}}\n", "3:7", "duplicate study `a`");
    expect_error("no_grid", "study a attribution={grid=b, cohorts={x={RVEF=-5}}}\n", "2:27", "not a two-parameter grid study");
    expect_error("yaml_colon", "study a sweep={T: {values: [0.8]}}\n", "2:17", "expected `=`");
}

#[test]
fn a_cir_study_file_is_not_a_circuit() {
    // Named as the circuit of a YAML study file, a .cir study file is refused by name.
    let dir = tmp("not_a_circuit");
    std::fs::copy(repo("models/heart_lung.cir"), dir.join("heart_lung.cir")).unwrap();
    std::fs::copy(repo("models/lung_resection.cir"), dir.join("lung_resection.cir")).unwrap();
    std::fs::write(dir.join("s.yaml"), "circuit: lung_resection.cir\nstudies:\n  a: {sweep: {T: {values: [0.8]}}}\n").unwrap();
    let o = circuitc(&["check", p(&dir.join("s.yaml"))]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("declares studies") && o.stderr.contains("lung_resection.cir:"), "{}", o.stderr);
}

#[test]
fn a_batch_study_of_a_cir_file_resumes() {
    // The batch fingerprint of a .cir study file must be the same from run to run, ignore the
    // other studies, and see a change to the study itself.
    let dir = tmp("resume");
    std::fs::copy(repo("models/heart_lung.cir"), dir.join("heart_lung.cir")).unwrap();
    let text = std::fs::read_to_string(repo("models/lung_resection.cir")).unwrap();
    let study = dir.join("s.cir");
    let out = dir.join("out");
    std::fs::write(&study, &text).unwrap();
    let run = |extra: &[&str]| circuitc(&[&["run", p(&study), "--study", "local", "--out", p(&out), "--json"], extra].concat());
    assert_eq!(run(&[]).code, 0);
    std::fs::write(&study, text.replacen("step=0.05}}", "step=0.1}}", 1)).unwrap();
    let again = run(&["--resume"]);
    assert_eq!(again.code, 0, "{}", again.stderr);
    assert!(again.stderr.contains("0 run now"), "{}", again.stderr);
    std::fs::write(&study, text.replacen("step=1 %", "step=2 %", 1)).unwrap();
    let changed = run(&["--resume"]);
    assert_eq!(changed.code, 2, "{}", changed.stderr);
    assert!(changed.stderr.contains("different batch"), "{}", changed.stderr);
}
