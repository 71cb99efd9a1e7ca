//! `circuitc run STUDY.yaml`: run a study file's studies, print their tables, write results.

use crate::run::write_csv;
use crate::Failure;
use circuitc_analysis::study::{run_studies, StudyFile, StudyReport};
use circuitc_analysis::RunOptions;
use circuitc_results::{Attribution, Cohort, PointValue};
use circuitc_syntax::Diagnostic;
use std::io::{IsTerminal, Write};
use std::path::Path;

/// Metrics shown in the printed tables (all of them go to JSON and CSV).
const TABLE_METRICS: &[&str] =
    &["LVEDV", "LVESV", "LVSV", "LVEF", "LVSP", "RVEDV", "RVESV", "RVSV", "RVEF", "RVSP", "PASP", "PADP", "mPAP", "CO"];

/// Runs the study file: one study with `--study NAME` (a batch study only then), else every
/// points study (sweeps, grids, scenarios, attribution), noting the batch studies left out.
pub fn run(
    sf: &StudyFile,
    json: bool,
    out: Option<&Path>,
    cycles: Option<u32>,
    selected: Option<&str>,
    batch_args: &crate::batch::BatchArgs,
    batch_only: bool,
) -> Result<(), Failure> {
    let batch_names: Vec<&str> = sf.studies.iter().filter(|s| crate::batch::is_batch(s)).map(|s| s.name.value.as_str()).collect();
    let Some(name) = selected else {
        if batch_only {
            return Err(Failure::Input(
                Diagnostic::new(
                    "--samples, --shard, --resume, --overwrite and --chunk-rows apply to a batch study; select one with --study NAME",
                )
                .label(if batch_names.is_empty() {
                    "this file has no batch study (search, local or sobol)".to_string()
                } else {
                    format!("this file's batch studies: {}", batch_names.join(", "))
                })
                .into(),
            ));
        }
        if !batch_names.is_empty() && !json {
            eprintln!("not running the batch studies {} (run one with --study NAME)", batch_names.join(", "));
        }
        return run_points(sf, json, out, cycles);
    };
    let Some(study) = sf.studies.iter().find(|s| s.name.value == name) else {
        let names: Vec<&str> = sf.studies.iter().map(|s| s.name.value.as_str()).collect();
        return Err(Failure::Input(
            Diagnostic::new(format!("`{name}` is not a study of {}", sf.file.name))
                .label(format!("expected one of: {}", names.join(", ")))
                .suggest(name, names.iter().copied())
                .into(),
        ));
    };
    if crate::batch::is_batch(study) {
        return crate::batch::run(sf, study, batch_args);
    }
    if batch_only {
        return Err(Failure::Input(
            Diagnostic::at(
                &study.name.span,
                format!("`{name}` is not a batch study; --samples, --shard, --resume, --overwrite and --chunk-rows do not apply"),
            )
            .label("a sweep, grid, scenario or attribution study")
            .into(),
        ));
    }
    let only = sf.only(name);
    run_points(&only, json, out, cycles)
}

fn run_points(sf: &StudyFile, json: bool, out: Option<&Path>, cycles: Option<u32>) -> Result<(), Failure> {
    let opts = RunOptions { cycles, waveforms: false, whole_run: false };
    let started = std::time::Instant::now();
    let show = std::io::stderr().is_terminal() && !json;
    let progress = |done: usize, total: usize| {
        if show && (done.is_multiple_of(8) || done == total) {
            eprint!("\r  {done}/{total} simulations ({:.1} s)", started.elapsed().as_secs_f64());
            if done == total {
                eprintln!();
            }
        }
    };
    let report = run_studies(sf, &opts, &progress).map_err(Failure::Run)?;
    let elapsed = started.elapsed();
    if let Some(dir) = out {
        write_outputs(dir, sf, &report).map_err(|e| Failure::Run(format!("cannot write results to `{}`: {e}", dir.display())))?;
        crate::plot(dir)?;
    }
    if json {
        // The same document as results.json (schema version, baseline, studies).
        let model = baseline_model(sf, &report);
        println!("{}", serde_json::to_string_pretty(&report.to_results(model)).unwrap_or_default());
    } else {
        print_report(sf, &report, elapsed);
    }
    for w in &report.baseline.warnings {
        eprintln!("warning: baseline: {w}");
    }
    let warned: usize = report.results.iter().map(|(_, r)| r.points.iter().filter(|p| p.status == "warning").count()).sum();
    if warned > 0 {
        eprintln!("warning: {warned} simulation(s) reached an unphysical orbit (status `warning`; the reason is in their message)");
    }
    let failed: usize = report.results.iter().map(|(_, r)| r.failed).sum();
    if failed > 0 {
        eprintln!("{failed} simulation(s) failed; their status and message are in the results");
    }
    Ok(())
}

/// An attribution's best fit and 95 % region per cohort.
fn print_attribution(o: &mut impl Write, name: &str, a: &Attribution) {
    let _ = writeln!(o, "{name}: attribution on grid `{}` (95% region: chi2 - min <= {:.2})", a.grid, a.delta_chi2);
    for (c, v) in a.cohorts.iter() {
        let v = match v {
            Cohort::Fit(v) => v,
            Cohort::Error { error } => {
                let _ = writeln!(o, "  {c:<28} no fit: {error}");
                continue;
            }
        };
        let (xn, yn) = (v.x.name.as_str(), v.y.name.as_str());
        let range = |k: &str| v.region_range.get(k).copied().unwrap_or([f64::NAN; 2]);
        let (rx, ry) = (range(xn), range(yn));
        let _ = writeln!(
            o,
            "  {c:<28} best {xn} = {:.3}, {yn} = {:.4} (chi2 {:.2}); region {xn} [{:.3}, {:.3}], {yn} [{:.4}, {:.4}]{}",
            v.best.x,
            v.best.y,
            v.best.objective,
            rx[0],
            rx[1],
            ry[0],
            ry[1],
            if v.on_edge { "  (region reaches the grid's edge)" } else { "" }
        );
    }
}

fn fmt_change(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:+.2}%"))
}

fn print_report(sf: &StudyFile, r: &StudyReport, elapsed: std::time::Duration) {
    let mut o = std::io::stdout().lock();
    let _ = writeln!(o, "{}: baseline ({} cycles)", sf.netlist.name, r.baseline.cycles);
    let shown: Vec<&str> = TABLE_METRICS.iter().copied().filter(|m| r.baseline.metrics.get(m).is_some()).collect();
    let _ = writeln!(o, "  {}", shown.iter().map(|m| format!("{m:>8}")).collect::<String>());
    let _ =
        writeln!(o, "  {}", shown.iter().map(|m| format!("{:>8.2}", r.baseline.metrics.get(m).unwrap_or(f64::NAN))).collect::<String>());
    for (name, s) in &r.results {
        let _ = writeln!(o);
        if let Some(a) = &s.attribution {
            print_attribution(&mut o, name, a);
            continue;
        }
        let _ = writeln!(
            o,
            "{name}: {} points{}, % change against baseline",
            s.points.len(),
            if s.failed > 0 { format!(", {} failed", s.failed) } else { String::new() }
        );
        if s.points.len() > 60 {
            let _ = writeln!(o, "  (grid of {} points over {}: see --json or --out)", s.points.len(), s.parameters.join(" x "));
            continue;
        }
        let key_width = 24;
        let _ = writeln!(o, "  {:<key_width$}{}", s.parameters.join(", "), shown.iter().map(|m| format!("{m:>8}")).collect::<String>());
        for p in &s.points {
            let key = p.label.clone().unwrap_or_else(|| {
                p.values
                    .iter()
                    .map(|(_, v)| match v {
                        PointValue::Number(x) => format!("{x:.4}"),
                        PointValue::Name(s) => s.clone(),
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            });
            if p.status == "failed" {
                let _ = writeln!(o, "  {key:<key_width$}failed: {}", p.message.as_deref().unwrap_or(""));
                continue;
            }
            let warning = match (p.status.as_str(), &p.message) {
                ("warning", Some(m)) => format!("  warning: {m}"),
                _ => String::new(),
            };
            let _ = writeln!(
                o,
                "  {key:<key_width$}{}{warning}",
                shown.iter().map(|m| format!("{:>8}", fmt_change(p.change_pct.get(m)))).collect::<String>()
            );
        }
    }
    let n: usize = r.results.iter().map(|(_, s)| s.points.len()).sum::<usize>() + 1;
    let _ = writeln!(o, "\n{n} simulations in {:.2} s", elapsed.as_secs_f64());
}

/// The circuit's summary for figures, when the baseline ran.
fn baseline_model(sf: &StudyFile, r: &StudyReport) -> Option<circuitc_results::ModelSummary> {
    r.baseline_outcome.as_ref()?;
    circuitc_analysis::Simulator::from_netlist(&sf.netlist).ok().map(|(s, _)| s.model_info(&sf.netlist.name))
}

/// results.json, one CSV per study (a row per point), final-cycle waveforms of the baseline
/// and of every 1-D sweep point, and a copy of the study and circuit files.
fn write_outputs(dir: &Path, sf: &StudyFile, r: &StudyReport) -> std::io::Result<()> {
    std::fs::create_dir_all(dir.join("waveforms"))?;
    let doc = r.to_results(baseline_model(sf, r));
    std::fs::write(dir.join("results.json"), serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n")?;
    if let Some(w) = r.baseline_outcome.as_ref().and_then(|b| b.waveforms.as_ref()) {
        let start = r.baseline_outcome.as_ref().map_or(0.0, |b| b.final_cycle_start);
        write_csv(&dir.join("waveforms/baseline.csv"), &w.columns, w.rows.iter().filter(|row| row[0] >= start - 1e-12))?;
    }
    for (name, s) in &r.results {
        if s.points.is_empty() {
            continue;
        }
        let metrics: Vec<String> = r.baseline.metrics.names().map(str::to_string).collect();
        let mut csv = csv::Writer::from_path(dir.join(format!("{name}.csv")))?;
        let mut header: Vec<String> = vec!["label".into()];
        header.extend(s.parameters.iter().cloned());
        header.extend(metrics.iter().cloned());
        header.extend(metrics.iter().map(|m| format!("d{m}_pct")));
        header.extend(["status".to_string(), "message".to_string()]);
        csv.write_record(&header)?;
        for p in &s.points {
            let mut row = vec![p.label.clone().unwrap_or_default()];
            row.extend(s.parameters.iter().map(|k| {
                p.values.get(k).map_or_else(String::new, |v| match v {
                    PointValue::Number(x) => format!("{x}"),
                    PointValue::Name(s) => s.clone(),
                })
            }));
            row.extend(metrics.iter().map(|m| p.metrics.get(m).map_or_else(String::new, |v| format!("{v}"))));
            row.extend(metrics.iter().map(|m| p.change_pct.get(m).map_or_else(String::new, |v| format!("{v}"))));
            row.push(p.status.clone());
            row.push(p.message.clone().unwrap_or_default());
            csv.write_record(&row)?;
        }
        csv.flush()?;
        if s.points.iter().any(|p| p.waveforms.is_some()) {
            std::fs::create_dir_all(dir.join("waveforms").join(name))?;
            for (k, p) in s.points.iter().enumerate() {
                if let Some(w) = &p.waveforms {
                    write_csv(&dir.join(format!("waveforms/{name}/{k}.csv")), &w.columns, w.rows.iter())?;
                }
            }
        }
    }
    // The study file under its own format's extension (`study.cir` for the text language).
    let ext = if circuitc_syntax::Format::of(&sf.file.name) == circuitc_syntax::Format::Cir { "cir" } else { "yaml" };
    std::fs::copy(&sf.file.name, dir.join(format!("study.{ext}")))?;
    if let Some(c) = &sf.circuit_path {
        std::fs::copy(c, dir.join("circuit.yaml"))?;
    }
    Ok(())
}
