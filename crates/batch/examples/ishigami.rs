//! A Sobol study of the Ishigami function through the whole pipeline, with a progress bar:
//!
//! ```text
//! cargo run --release -p circuitc-batch --example ishigami -- OUT_DIR [BASE_SAMPLES] [--shard K/N] [--resume]
//! ```
//!
//! Prints the study's JSON on stdout. Each evaluation sleeps 50 µs to look like a model.

use std::f64::consts::PI;

use circuitc_batch::{parse_shard, sobol_study, Bounds, Evaluator, RunConfig, SobolOptions};

struct Ishigami(Vec<String>);

impl Evaluator for Ishigami {
    fn output_names(&self) -> &[String] {
        &self.0
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Vec<f64>, String> {
        std::thread::sleep(std::time::Duration::from_micros(50));
        Ok(vec![x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()])
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args.first().expect("usage: ishigami OUT_DIR [BASE_SAMPLES] [--shard K/N] [--resume]");
    let base: u64 = args.get(1).filter(|a| !a.starts_with("--")).map_or(1 << 14, |a| a.parse().expect("BASE_SAMPLES is a number"));
    let mut cfg = RunConfig::new(out);
    cfg.resume = args.iter().any(|a| a == "--resume");
    if let Some(i) = args.iter().position(|a| a == "--shard") {
        match parse_shard(args.get(i + 1).map_or("", |s| s.as_str())) {
            Ok(s) => cfg.shard = Some(s),
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(e.exit_code());
            }
        }
    }
    let params: Vec<(String, Bounds)> = ["x1", "x2", "x3"].iter().map(|n| (n.to_string(), Bounds::linear(-PI, PI))).collect();
    let opts = SobolOptions { base_samples: base, ..Default::default() };
    let make = || Box::new(Ishigami(vec!["y".into()])) as Box<dyn Evaluator>;
    match sobol_study("sobol", "ishigami a=7 b=0.1", &params, &opts, &make, &cfg) {
        Ok(run) => {
            for w in &run.warnings {
                eprintln!("warning: {w}");
            }
            let s = &run.summary;
            eprintln!(
                "{} rows run in {:.2} s ({:.0} rows/s), {} chunks skipped, {} failed",
                s.rows_run,
                s.elapsed_s,
                s.rows_run as f64 / s.elapsed_s,
                s.chunks_skipped,
                s.failed
            );
            if let Some(r) = run.result {
                println!("{}", serde_json::to_string_pretty(&r).unwrap());
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
