//! Warm starts: a row the plan starts from another row's end state gets exactly that state,
//! wherever the chunk and shard boundaries fall, and a failed anchor means a cold start.

mod common;

use std::sync::Arc;

use circuitc_batch::{chunk_path, evaluate_rows, fingerprint, merge, read_column, run_batch, BatchPlan, Evaluator, RunConfig};
use common::*;

/// Groups of 6 rows: row `6g` starts cold, rows `6g+1..6g+5` from row `6g`'s end state; in
/// odd groups the anchor is the group's last row instead (as a Saltelli BA_i row's B row
/// comes after it), so anchors lie on both sides of chunk boundaries.
const GROUP: u64 = 6;
const ROWS: u64 = 60;
/// Row 12 fails, so rows 13..17 must start cold.
const FAILING: f64 = 12.0;

fn plan() -> BatchPlan {
    BatchPlan {
        study: "warm".into(),
        fingerprint: fingerprint(&["warm start test"]),
        input_names: names(&["x"]),
        rows: ROWS,
        inputs: Arc::new(|r, x| x[0] = r as f64),
        warm_from: Some(Arc::new(|r| {
            let a = anchor(r);
            (a != r).then_some(a)
        })),
    }
}

/// y = x + 1000 s, where s is the start state's value (0 cold); the end state is [x].
struct Marked {
    names: Vec<String>,
}

impl Evaluator for Marked {
    fn output_names(&self) -> &[String] {
        &self.names
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Vec<f64>, String> {
        self.evaluate_warm(x, None).map(|(y, _)| y)
    }
    fn evaluate_warm(&mut self, x: &[f64], start: Option<&[f64]>) -> Result<(Vec<f64>, Vec<f64>), String> {
        if x[0] == FAILING {
            return Err("fails on purpose".into());
        }
        let s = start.map_or(0.0, |s| s[0]);
        Ok((vec![x[0] + 1000.0 * s], vec![x[0]]))
    }
}

fn make() -> Box<dyn Evaluator> {
    Box::new(Marked { names: names(&["y"]) })
}

fn anchor(r: u64) -> u64 {
    let first = r - r % GROUP;
    if (r / GROUP) % 2 == 0 {
        first
    } else {
        first + GROUP - 1
    }
}

fn expected(r: u64) -> f64 {
    let anchor = anchor(r);
    if r as f64 == FAILING {
        f64::NAN
    } else if r == anchor || anchor as f64 == FAILING {
        r as f64
    } else {
        r as f64 + 1000.0 * anchor as f64
    }
}

fn cfg(dir: &std::path::Path, chunk_rows: u64, shard: Option<(u64, u64)>) -> RunConfig {
    let mut c = RunConfig::new(dir);
    c.chunk_rows = chunk_rows;
    c.threads = Some(2);
    c.progress = false;
    c.shard = shard;
    c
}

fn check(dir: &std::path::Path) {
    let y = read_column(dir, "y").unwrap();
    assert_eq!(y.len() as u64, ROWS);
    for (r, v) in y.iter().enumerate() {
        let e = expected(r as u64);
        assert!(v == &e || (v.is_nan() && e.is_nan()), "row {r}: {v}, expected {e}");
    }
}

#[test]
fn warm_rows_start_from_their_anchor_across_chunks_and_shards() {
    // Chunks of 4 and 7 cut groups apart, so anchors are recomputed in the next chunk.
    for chunk_rows in [4, 7, 100] {
        let dir = test_dir(&format!("warm-{chunk_rows}"));
        let s = run_batch(&plan(), &make, &cfg(&dir, chunk_rows, None)).unwrap();
        assert!(s.complete && s.failed == 1, "{s:?}");
        check(&dir);
    }
    // Three shards of 7-row chunks, merged, give the same bytes as one run.
    let shards: Vec<_> = (1..=3)
        .map(|k| {
            let dir = test_dir(&format!("warm-shard-{k}"));
            run_batch(&plan(), &make, &cfg(&dir, 7, Some((k, 3)))).unwrap();
            dir
        })
        .collect();
    let merged = test_dir("warm-merged");
    let _ = std::fs::remove_dir_all(&merged);
    merge(&shards, &merged).unwrap();
    check(&merged);
    let single = test_dir("warm-single");
    run_batch(&plan(), &make, &cfg(&single, 7, None)).unwrap();
    for c in 0..ROWS.div_ceil(7) {
        assert_eq!(std::fs::read(chunk_path(&merged, c)).unwrap(), std::fs::read(chunk_path(&single, c)).unwrap(), "chunk {c}");
    }
}

#[test]
fn without_warm_starts_every_row_starts_cold() {
    let dir = test_dir("cold");
    let p = BatchPlan { warm_from: None, ..plan() };
    run_batch(&p, &make, &cfg(&dir, 7, None)).unwrap();
    let y = read_column(&dir, "y").unwrap();
    for (r, v) in y.iter().enumerate() {
        assert!(v == &(r as f64) || (r as f64 == FAILING && v.is_nan()), "row {r}: {v}");
    }
}

#[test]
fn rows_in_memory_start_from_their_anchor_as_in_chunks() {
    // evaluate_rows (no directory) gives every row what the chunks hold, failure included.
    let rows = evaluate_rows(&plan(), &make).unwrap();
    assert_eq!(rows.len() as u64, ROWS);
    for (r, v) in rows.iter().enumerate() {
        match v {
            Ok(y) => assert_eq!(y, &[expected(r as u64)], "row {r}"),
            Err(m) => assert!(r as f64 == FAILING && m.contains("on purpose"), "row {r}: {m}"),
        }
    }
}
