//! Joining shard directories into one directory equal to a single run's.

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::engine::{manifest_diffs, BatchSummary};
use crate::error::{invalid, BatchError};
use crate::store::{self, chunk_path, read_manifest, write_manifest, DirLock, Manifest, ManifestExt, CHUNK_DIR, LOCK};

/// Merges shard directories (any order) into `out_dir`.
///
/// Refuses shards of different studies, fingerprints, row counts, chunk sizes or columns;
/// requires that the shards' chunk ranges cover the whole batch exactly once and that every
/// shard is complete. The chunk files are copied unchanged (each atomically), and the merged
/// manifest is the one a single uninterrupted run writes, so the result is byte-identical to
/// such a run's directory. `out_dir` must be new, empty, or an earlier (perhaps interrupted)
/// merge of the same batch; it is locked while the merge writes it ([`DirLock`]). Every
/// shard chunk is checked against its shard's recorded checksum before anything is copied.
pub fn merge(shard_dirs: &[PathBuf], out_dir: &Path) -> Result<BatchSummary, BatchError> {
    let t0 = Instant::now();
    if shard_dirs.is_empty() {
        return Err(invalid("merge needs at least one shard directory"));
    }
    let mut shards: Vec<(PathBuf, Manifest)> = Vec::new();
    for d in shard_dirs {
        shards.push((d.clone(), read_manifest(d)?));
    }
    let reference = shards[0].1.clone();
    for (d, m) in &shards[1..] {
        let diffs = manifest_diffs(&reference, m, false);
        if !diffs.is_empty() {
            return Err(BatchError::Mismatch(format!(
                "{} and {} are shards of different batches ({}); merge only shards of one batch",
                shard_dirs[0].display(),
                d.display(),
                diffs.join("; ")
            )));
        }
    }

    // Coverage: sorted by first chunk, the ranges must tile 0..chunks.
    let mut order: Vec<usize> = (0..shards.len()).collect();
    order.sort_by_key(|&i| (shards[i].1.first_chunk, shards[i].1.end_chunk));
    let mut next = 0u64;
    let mut prev: Option<&Path> = None;
    for &i in &order {
        let (d, m) = &shards[i];
        if m.first_chunk == m.end_chunk {
            continue; // an empty shard (more shards than chunks) holds nothing
        }
        if m.first_chunk > next {
            return Err(BatchError::Incomplete(format!(
                "chunks {next}..{} (rows {}..{}) are in none of the given directories; is a shard missing?",
                m.first_chunk,
                next * m.chunk_rows,
                (m.first_chunk * m.chunk_rows).min(m.rows)
            )));
        }
        if m.first_chunk < next {
            return Err(invalid(format!(
                "{} and {} both hold chunk {}; give each shard once",
                prev.map_or_else(|| "?".into(), |p| p.display().to_string()),
                d.display(),
                m.first_chunk
            )));
        }
        next = m.end_chunk;
        prev = Some(d);
    }
    if next < reference.chunks {
        return Err(BatchError::Incomplete(format!(
            "chunks {next}..{} (rows {}..{}) are in none of the given directories; is a shard missing?",
            reference.chunks,
            next * reference.chunk_rows,
            reference.rows
        )));
    }

    let mut merged = Manifest { shard: None, first_chunk: 0, end_chunk: reference.chunks, ..reference.clone() };
    merged.checksums = shards.iter().flat_map(|(_, m)| m.checksums.iter().map(|(c, h)| (*c, h.clone()))).collect();
    let out_canon = fs::canonicalize(out_dir).ok();
    for (d, _) in &shards {
        if out_canon.is_some() && fs::canonicalize(d).ok() == out_canon {
            return Err(invalid(format!(
                "the merge output {} is one of the shards; write the merge to a new directory",
                out_dir.display()
            )));
        }
    }
    let (_lock, lock_warning) = DirLock::acquire(out_dir)?;
    if store::manifest_exists(out_dir) {
        let old = read_manifest(out_dir)?;
        if old.identity() != merged.identity() {
            return Err(BatchError::Mismatch(format!(
                "{} already holds another batch ({}); merge into a new directory",
                out_dir.display(),
                manifest_diffs(&old, &merged, true).join("; ")
            )));
        }
    } else if fs::read_dir(out_dir).map_err(|e| BatchError::io(out_dir, e))?.flatten().any(|e| e.file_name() != LOCK) {
        return Err(invalid(format!("the merge output {} is not empty; merge into a new directory", out_dir.display())));
    }

    // Check every shard completely before writing anything.
    let mut failed = 0;
    for (d, m) in &shards {
        for c in m.first_chunk..m.end_chunk {
            failed += store::verify_chunk(d, m, c)?;
            if !merged.checksums.contains_key(&c) {
                // A shard written before checksums were recorded.
                merged.checksums.insert(c, store::file_sha256(&chunk_path(d, c))?);
            }
        }
    }
    fs::create_dir_all(out_dir.join(CHUNK_DIR)).map_err(|e| BatchError::io(&out_dir.join(CHUNK_DIR), e))?;
    store::remove_stale_tmp(out_dir)?;
    let mut copied = 0;
    for (d, m) in &shards {
        for c in m.first_chunk..m.end_chunk {
            copy_atomic(&chunk_path(d, c), &chunk_path(out_dir, c))?;
            copied += 1;
        }
    }
    write_manifest(out_dir, &merged)?;
    Ok(BatchSummary {
        study: merged.study.clone(),
        fingerprint: merged.fingerprint.clone(),
        out_dir: out_dir.to_path_buf(),
        input_names: merged.input_names.clone(),
        output_names: merged.output_names.clone(),
        rows: merged.rows,
        shard: None,
        chunks: merged.chunks,
        chunks_skipped: 0,
        chunks_run: copied,
        rows_run: 0,
        failed,
        complete: true,
        elapsed_s: t0.elapsed().as_secs_f64(),
        warnings: lock_warning.into_iter().collect(),
    })
}

fn copy_atomic(from: &Path, to: &Path) -> Result<(), BatchError> {
    let name = to.file_name().unwrap().to_string_lossy();
    let tmp = to.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    fs::copy(from, &tmp).map_err(|e| BatchError::io(from, e))?;
    File::open(&tmp).and_then(|f| f.sync_all()).map_err(|e| BatchError::io(&tmp, e))?;
    fs::rename(&tmp, to).map_err(|e| BatchError::io(to, e))
}
