//! The engine: chunked output, failures, resume (in-process and after `kill -9`), shards
//! and merge, refusals and bad input.

mod common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use circuitc_batch::{
    chunk_path, export_csv, export_npy, fingerprint, for_each_chunk, merge, parse_shard, read_column, read_manifest, read_status,
    run_batch, shard_chunks, BatchError, BatchPlan, Evaluator, RunConfig,
};
use common::*;

/// Inputs from the row index alone; outputs that stress every bit of the doubles.
fn plan(rows: u64) -> BatchPlan {
    BatchPlan {
        study: "analytic".into(),
        fingerprint: fingerprint(&["engine test", &rows.to_string()]),
        input_names: names(&["x", "y"]),
        rows,
        warm_from: None,
        inputs: Arc::new(|r, x| {
            x[0] = (r as f64 * 0.618_033_988_749_894_9).fract();
            x[1] = 1.0 + (r % 7) as f64 / 3.0;
        }),
    }
}

/// `f(x, y) = (sin(10 x) / y, exp(x) y)`; fails (Err) on every 50th row's x range, panics
/// on some others.
fn analytic(x: &[f64]) -> Result<Vec<f64>, String> {
    let (a, b) = (x[0], x[1]);
    if (a * 1000.0) as u64 % 50 == 7 {
        return Err(format!("no solution at x = {a}"));
    }
    if (a * 1000.0) as u64 % 97 == 3 {
        panic!("solver blew up at x = {a}");
    }
    Ok(vec![(10.0 * a).sin() / b, a.exp() * b])
}

fn make() -> Box<dyn Evaluator> {
    boxed(&["f", "g"], analytic)
}

fn cfg(dir: &std::path::Path, chunk_rows: u64) -> RunConfig {
    let mut c = RunConfig::new(dir);
    c.chunk_rows = chunk_rows;
    c.threads = Some(2);
    c.progress = false;
    c
}

fn expected_failures(rows: u64) -> (Vec<u64>, Vec<u64>) {
    let p = plan(rows);
    let (mut err, mut panics) = (vec![], vec![]);
    let mut x = [0.0; 2];
    for r in 0..rows {
        (p.inputs)(r, &mut x);
        let k = (x[0] * 1000.0) as u64;
        if k % 50 == 7 {
            err.push(r);
        } else if k % 97 == 3 {
            panics.push(r);
        }
    }
    (err, panics)
}

#[test]
fn rows_outputs_and_failures_are_recorded() {
    let dir = test_dir("records");
    let rows = 2500;
    let s = run_batch(&plan(rows), &make, &cfg(&dir, 300)).unwrap();
    assert!(s.complete);
    assert_eq!((s.chunks, s.chunks_run, s.chunks_skipped), (9, 9, 0));
    let (err, panics) = expected_failures(rows);
    assert!(!err.is_empty() && !panics.is_empty());
    assert_eq!(s.failed, (err.len() + panics.len()) as u64);

    // Every ok row holds exactly f(inputs); failed rows are NaN with their message.
    let p = plan(rows);
    let (x, y) = (read_column(&dir, "x").unwrap(), read_column(&dir, "y").unwrap());
    let (f, g) = (read_column(&dir, "f").unwrap(), read_column(&dir, "g").unwrap());
    let row = read_column(&dir, "row").unwrap();
    let st = read_status(&dir).unwrap();
    assert_eq!(st.rows, rows);
    assert_eq!(st.ok + st.failed.len() as u64, rows);
    let mut buf = [0.0; 2];
    for r in 0..rows as usize {
        (p.inputs)(r as u64, &mut buf);
        assert_eq!(row[r], r as f64);
        assert_eq!((x[r].to_bits(), y[r].to_bits()), (buf[0].to_bits(), buf[1].to_bits()));
        let failed = err.contains(&(r as u64)) || panics.contains(&(r as u64));
        if failed {
            assert!(f[r].is_nan() && g[r].is_nan());
        } else {
            assert_eq!(f[r], (10.0 * buf[0]).sin() / buf[1]);
            assert_eq!(g[r], buf[0].exp() * buf[1]);
        }
    }
    for fr in &st.failed {
        if err.contains(&fr.row) {
            assert!(fr.message.starts_with("no solution at x = "), "{}", fr.message);
        } else {
            assert!(panics.contains(&fr.row));
            assert!(fr.message.contains("evaluator panicked: solver blew up at x =") && fr.message.contains("engine.rs"), "{}", fr.message);
        }
    }

    // Whole chunks for a pass over all columns, in order.
    let mut next = 0u64;
    for_each_chunk(&dir, |t| {
        assert_eq!(t.first_row, next);
        next += t.rows as u64;
        for i in 0..t.rows {
            assert_eq!(t.ok[i], !t.outputs[0][i].is_nan());
            assert_eq!(t.messages[i].is_empty(), t.ok[i]);
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(next, rows);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resume_after_interruption_equals_an_uninterrupted_run() {
    let rows = 3000;
    let full = test_dir("resume-full");
    run_batch(&plan(rows), &make, &cfg(&full, 256)).unwrap();

    let part = test_dir("resume-part");
    let mut c = cfg(&part, 256);
    c.max_chunks = Some(4);
    let s = run_batch(&plan(rows), &make, &c).unwrap();
    assert!(!s.complete);
    assert_eq!(s.chunks_run, 4);
    // Analyses refuse an incomplete directory.
    assert!(matches!(read_column(&part, "f"), Err(BatchError::Incomplete(_))));

    // A stale temp file (a write killed mid-way) and a damaged chunk are not trusted.
    std::fs::write(part.join("chunks/.chunk-0000000005.parquet.999.tmp"), b"half").unwrap();
    std::fs::write(chunk_path(&part, 2), b"PAR1 truncated").unwrap();

    // Another batch is refused and leaves the directory alone (the same one is continued,
    // with or without resume: below).
    let mut other = plan(rows);
    other.fingerprint = fingerprint(&["another model"]);
    let e = run_batch(&other, &make, &cfg(&part, 256)).unwrap_err();
    assert!(matches!(e, BatchError::Mismatch(_)), "{e}");
    assert!(e.to_string().contains("already holds a different batch"), "{e}");
    assert!(part.join("chunks/.chunk-0000000005.parquet.999.tmp").exists());

    let mut c = cfg(&part, 256);
    c.threads = Some(1); // another thread count: results must not depend on it
    let s = run_batch(&plan(rows), &make, &c).unwrap();
    assert!(s.complete);
    assert_eq!(s.chunks_skipped, 3, "chunks 0, 1, 3 kept; 2 redone");
    assert_eq!(s.chunks_run, s.chunks - 3);
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(s.warnings[0].contains("redoing chunk 2"));
    assert!(!part.join("chunks/.chunk-0000000005.parquet.999.tmp").exists());

    assert_eq!(table_bits(&part), table_bits(&full));
    assert_eq!(dir_bytes(&part), dir_bytes(&full));

    // Resuming a finished batch does nothing.
    let s = run_batch(&plan(rows), &make, &c).unwrap();
    assert_eq!((s.chunks_run, s.chunks_skipped), (0, s.chunks));
    for d in [full, part] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

const CHILD_ENV: &str = "CIRCUITC_BATCH_KILL_CHILD_DIR";

fn slow_make() -> Box<dyn Evaluator> {
    boxed(&["f", "g"], |x| {
        std::thread::sleep(Duration::from_micros(700));
        analytic(x)
    })
}

/// The child process of `resume_after_kill_9`: a slow batch that the parent kills. Ignored in
/// ordinary runs (the parent starts it with `--ignored`); run on its own
/// (`cargo test -p circuitc-batch --test engine -- --ignored kill9_child_process`) it does the
/// same slow batch in a scratch directory and checks that it completes.
#[test]
#[ignore = "child process of resume_after_kill_9, which runs it"]
fn kill9_child_process() {
    let (dir, own) = match std::env::var(CHILD_ENV) {
        Ok(d) => (std::path::PathBuf::from(d), false),
        Err(_) => (test_dir("kill9-child-alone"), true),
    };
    let mut c = cfg(&dir, 100);
    c.resume = true;
    let s = run_batch(&plan(4000), &slow_make, &c).unwrap();
    assert!(s.complete && s.chunks == 40, "{s:?}");
    if own {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn resume_after_kill_9() {
    let rows = 4000;
    let dir = test_dir("kill9");
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "kill9_child_process", "--ignored", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, &dir)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let count = || {
        std::fs::read_dir(dir.join("chunks"))
            .map(|r| {
                r.flatten()
                    .filter(|e| e.file_name().to_string_lossy().ends_with(".parquet"))
                    .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
                    .count()
            })
            .unwrap_or(0)
    };
    while count() < 3 {
        assert!(t0.elapsed() < Duration::from_secs(60), "child made no progress");
        assert!(child.try_wait().unwrap().is_none(), "child exited early");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = count() as u64;

    let mut c = cfg(&dir, 100);
    c.resume = true;
    let s = run_batch(&plan(rows), &make, &c).unwrap();
    assert!(s.complete);
    assert!(s.chunks_skipped >= 3 && s.chunks_skipped == done, "{s:?}");
    assert!(s.chunks_run > 0, "the child finished before it was killed");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);

    let full = test_dir("kill9-full");
    run_batch(&plan(rows), &make, &cfg(&full, 100)).unwrap();
    assert_eq!(table_bits(&dir), table_bits(&full));
    assert_eq!(dir_bytes(&dir), dir_bytes(&full));
    for d in [dir, full] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn shards_and_merge_equal_a_single_run() {
    let rows = 2900;
    let full = test_dir("shard-full");
    let single = run_batch(&plan(rows), &make, &cfg(&full, 250)).unwrap();

    let mut dirs = Vec::new();
    let mut covered = 0;
    for k in 1..=3 {
        let d = test_dir(&format!("shard-{k}"));
        let mut c = cfg(&d, 250);
        c.shard = Some((k, 3));
        let s = run_batch(&plan(rows), &make, &c).unwrap();
        assert!(s.complete);
        covered += s.chunks;
        // A shard is not a whole batch.
        let m = read_manifest(&d).unwrap();
        assert_eq!(m.shard.map(|s| (s.k, s.n)), Some((k, 3)));
        dirs.push(d);
    }
    assert_eq!(covered, 12);
    assert_eq!(shard_chunks(12, Some((2, 3))), (4, 8));

    // Incomplete sets are refused.
    let out = test_dir("shard-merged").join("out");
    let e = merge(&[dirs[0].clone(), dirs[2].clone()], &out).unwrap_err();
    assert!(matches!(e, BatchError::Incomplete(_)), "{e}");
    assert!(e.to_string().contains("shard missing"), "{e}");
    let e = merge(&[dirs[0].clone(), dirs[1].clone(), dirs[0].clone()], &out).unwrap_err();
    assert!(e.to_string().contains("both hold chunk"), "{e}");

    // Any order works.
    let m = merge(&[dirs[2].clone(), dirs[0].clone(), dirs[1].clone()], &out).unwrap();
    assert!(m.complete);
    assert_eq!(m.failed, single.failed);
    assert_eq!(table_bits(&out), table_bits(&full));
    assert_eq!(dir_bytes(&out), dir_bytes(&full));

    // A shard with a chunk deleted is incomplete.
    std::fs::remove_file(chunk_path(&dirs[1], 5)).unwrap();
    let out2 = out.with_file_name("out2");
    let e = merge(&dirs, &out2).unwrap_err();
    assert!(matches!(e, BatchError::Incomplete(_)), "{e}");

    // Shards of another batch are refused.
    let other = test_dir("shard-other");
    let mut p = plan(rows);
    p.fingerprint = fingerprint(&["another model"]);
    let mut c = cfg(&other, 250);
    c.shard = Some((2, 3));
    run_batch(&p, &make, &c).unwrap();
    let e = merge(&[dirs[0].clone(), other.clone(), dirs[2].clone()], &out2).unwrap_err();
    assert!(matches!(e, BatchError::Mismatch(_)), "{e}");
    assert!(e.to_string().contains("fingerprint"), "{e}");
    for d in dirs.into_iter().chain([full, other, out.parent().unwrap().to_path_buf()]) {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn resume_refuses_another_batch() {
    let dir = test_dir("refuse");
    run_batch(&plan(500), &make, &cfg(&dir, 100)).unwrap();
    let mut c = cfg(&dir, 100);
    c.resume = true;

    let mut p = plan(500);
    p.fingerprint = fingerprint(&["the model changed"]);
    let e = run_batch(&p, &make, &c).unwrap_err();
    assert!(matches!(e, BatchError::Mismatch(_)) && e.exit_code() == 2);
    assert!(e.to_string().contains("fingerprint"), "{e}");

    let mut p = plan(500);
    p.study = "sobol".into();
    let e = run_batch(&p, &make, &c).unwrap_err();
    assert!(e.to_string().contains("study `analytic`, not `sobol`"), "{e}");

    let mut p = plan(600);
    p.fingerprint = plan(500).fingerprint;
    let e = run_batch(&p, &make, &c).unwrap_err();
    assert!(e.to_string().contains("500 rows, not 600"), "{e}");

    let mut c2 = c.clone();
    c2.chunk_rows = 50;
    let e = run_batch(&plan(500), &make, &c2).unwrap_err();
    assert!(e.to_string().contains("chunks of 100 rows, not 50"), "{e}");

    let mut c2 = c.clone();
    c2.shard = Some((1, 2));
    let e = run_batch(&plan(500), &make, &c2).unwrap_err();
    assert!(e.to_string().contains("the whole batch, not shard 1/2"), "{e}");

    let other_outputs = || boxed(&["f", "h"], analytic);
    let e = run_batch(&plan(500), &other_outputs, &c).unwrap_err();
    assert!(e.to_string().contains("outputs [f, g], not [f, h]"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_rejected_with_clear_errors() {
    let dir = test_dir("bad");
    fn invalid<T: std::fmt::Debug>(r: Result<T, BatchError>, needle: &str) {
        let e = r.unwrap_err();
        assert!(matches!(e, BatchError::Invalid(_)), "{e}");
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains(needle), "`{e}` lacks `{needle}`");
    }
    for (k, n) in [(0, 3), (4, 3), (1, 0)] {
        let mut c = cfg(&dir, 10);
        c.shard = Some((k, n));
        invalid(run_batch(&plan(10), &make, &c), "out of range");
    }
    invalid(parse_shard("4/3"), "out of range");
    invalid(parse_shard("two/3"), "K/N");
    assert_eq!(parse_shard("2/3").unwrap(), (2, 3));
    invalid(run_batch(&plan(0), &make, &cfg(&dir, 10)), "zero samples");
    invalid(run_batch(&plan(10), &make, &cfg(&dir, 0)), "chunk_rows");
    let mut p = plan(10);
    p.input_names = names(&["x", "x"]);
    invalid(run_batch(&p, &make, &cfg(&dir, 10)), "appears twice");
    let mut p = plan(10);
    p.input_names = names(&["x", "status"]);
    invalid(run_batch(&p, &make, &cfg(&dir, 10)), "reserved");
    let clash = || boxed(&["x", "g"], analytic);
    invalid(run_batch(&plan(10), &clash, &cfg(&dir, 10)), "both an input and an output");
    // Nothing was written by the refused runs.
    assert!(!dir.join("manifest.json").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn wrong_output_counts_are_failures_and_a_panicking_factory_is_an_error() {
    let dir = test_dir("counts");
    let short = || boxed(&["f", "g"], |x| Ok(if x[1] > 2.0 { vec![1.0] } else { vec![1.0, 2.0] }));
    let s = run_batch(&plan(70), &short, &cfg(&dir, 32)).unwrap();
    let st = read_status(&dir).unwrap();
    assert_eq!(s.failed, st.failed.len() as u64);
    assert!(s.failed > 0);
    assert!(st.failed[0].message.contains("returned 1 outputs, expected 2"));
    std::fs::remove_dir_all(&dir).unwrap();

    let dir = test_dir("factory");
    let bad = || -> Box<dyn Evaluator> { panic!("cannot compile the model") };
    let e = run_batch(&plan(10), &bad, &cfg(&dir, 10)).unwrap_err();
    assert!(e.to_string().contains("cannot compile the model"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn csv_and_npy_exports_hold_the_same_numbers() {
    let dir = test_dir("export");
    run_batch(&plan(300), &make, &cfg(&dir, 128)).unwrap();
    let csv_path = dir.join("table.csv");
    export_csv(&dir, &csv_path).unwrap();
    let mut rdr = csv::Reader::from_path(&csv_path).unwrap();
    assert_eq!(rdr.headers().unwrap().iter().collect::<Vec<_>>(), ["row", "x", "y", "f", "g", "status", "message"]);
    let f = read_column(&dir, "f").unwrap();
    let mut n = 0;
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.unwrap();
        let v: f64 = rec[3].parse().unwrap();
        assert!(v.to_bits() == f[i].to_bits() || (v.is_nan() && f[i].is_nan()));
        assert_eq!(&rec[5] == "ok", !f[i].is_nan());
        n += 1;
    }
    assert_eq!(n, 300);

    let files = export_npy(&dir, &dir.join("npy")).unwrap();
    assert_eq!(files.len(), 5);
    let bytes = std::fs::read(dir.join("npy/f.npy")).unwrap();
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + header_len) % 64, 0);
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(header.contains("'descr': '<f8'") && header.contains("'shape': (300,)"));
    let data = &bytes[10 + header_len..];
    assert_eq!(data.len(), 300 * 8);
    for (i, c) in data.chunks(8).enumerate() {
        assert_eq!(u64::from_le_bytes(c.try_into().unwrap()), f[i].to_bits());
    }
    let ok = std::fs::read(dir.join("npy/ok.npy")).unwrap();
    let ok = &ok[ok.len() - 300..];
    assert!(ok.iter().zip(&f).all(|(&o, v)| (o == 1) != v.is_nan()));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn more_shards_than_chunks_and_a_single_row() {
    let dir = test_dir("tiny");
    let s = run_batch(&plan(1), &make, &cfg(&dir, 4096)).unwrap();
    assert!(s.complete && s.chunks == 1);
    assert_eq!(read_column(&dir, "x").unwrap().len(), 1);
    let mut dirs = Vec::new();
    for k in 1..=3 {
        let d = test_dir(&format!("tiny-shard-{k}"));
        let mut c = cfg(&d, 4096);
        c.shard = Some((k, 3));
        let s = run_batch(&plan(1), &make, &c).unwrap();
        assert!(s.complete);
        dirs.push(d);
    }
    let out = test_dir("tiny-merged").join("out");
    merge(&dirs, &out).unwrap();
    assert_eq!(dir_bytes(&out), dir_bytes(&dir));
    for d in dirs.into_iter().chain([dir, out.parent().unwrap().to_path_buf()]) {
        std::fs::remove_dir_all(d).unwrap();
    }
}
