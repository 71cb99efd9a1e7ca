//! Engine overhead: rows per second with a trivial evaluator (so everything measured is the
//! engine: row inputs, scheduling, failure handling, Parquet encoding, atomic writes).
//!
//! ```text
//! cargo bench -p circuitc-batch --bench engine_overhead [-- ROWS]
//! ```

use std::sync::Arc;
use std::time::Instant;

use circuitc_batch::{fingerprint, run_batch, BatchPlan, Bounds, Evaluator, RunConfig};
use circuitc_gsa::SaltelliDesign;

struct Trivial(Vec<String>);

impl Evaluator for Trivial {
    fn output_names(&self) -> &[String] {
        &self.0
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Vec<f64>, String> {
        // 18 outputs, like the circuit's metric set.
        Ok((0..18).map(|k| x[k % x.len()] * (k + 1) as f64).collect())
    }
}

fn main() {
    let rows: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(2_000_000);
    let names: Vec<String> = (0..18).map(|k| format!("m{k}")).collect();
    // The paper's Sobol design shape: 10 parameters, N (D + 2) rows.
    let design = SaltelliDesign::new(rows.div_ceil(12), 10, false, 0, Some(0));
    let bounds = vec![Bounds::log(0.1, 10.0); 10];
    let plan = BatchPlan {
        study: "bench".into(),
        fingerprint: fingerprint(&["bench", &rows.to_string()]),
        input_names: (0..10).map(|k| format!("p{k}")).collect(),
        rows: design.rows(),
        warm_from: None,
        inputs: Arc::new(move |r, x| design.row_mapped(r, &bounds, x)),
    };
    for threads in [1, 2] {
        let dir = std::env::temp_dir().join(format!("circuitc-batch-bench-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut cfg = RunConfig::new(&dir);
        cfg.threads = Some(threads);
        cfg.progress = false;
        let make = || Box::new(Trivial(names.clone())) as Box<dyn Evaluator>;
        let t0 = Instant::now();
        let s = run_batch(&plan, &make, &cfg).unwrap();
        let dt = t0.elapsed().as_secs_f64();
        let bytes: u64 = std::fs::read_dir(dir.join("chunks")).unwrap().map(|e| e.unwrap().metadata().unwrap().len()).sum();
        println!(
            "{threads} thread(s): {} rows (10 inputs, 18 outputs) in {dt:.2} s = {:.0} rows/s, {:.1} bytes/row on disk, {} chunks",
            s.rows_run,
            s.rows_run as f64 / dt,
            bytes as f64 / s.rows_run as f64,
            s.chunks
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
