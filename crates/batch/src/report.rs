//! Summary files (CSV and JSON) and a name-ordered map for readable JSON.

use std::path::Path;

use circuitc_results::{BatchResult, BatchResults, SCHEMA_VERSION};
use serde::Serialize;

use crate::error::BatchError;
use crate::store::{fmt_f64, write_atomic};

pub use circuitc_results::Named;

/// JSON has no NaN: serde_json writes non-finite floats as `null`, which is what we want.
pub(crate) fn write_json<T: Serialize>(dir: &Path, name: &str, value: &T) -> Result<(), BatchError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| BatchError::Run(format!("cannot serialise {name}: {e}")))?;
    text.push('\n');
    write_atomic(&dir.join(name), text.as_bytes())
}

/// Writes a study's summary (`sobol.json`, ...) in the results schema: versioned, tagged
/// with its kind and the study's name (from the directory's manifest).
pub(crate) fn write_results(dir: &Path, result: BatchResult) -> Result<(), BatchError> {
    let study = crate::store::read_manifest(dir)?.study;
    let name = result.file_name();
    write_json(dir, name, &BatchResults { schema_version: SCHEMA_VERSION, study, result })
}

/// A CSV cell.
pub(crate) enum Cell {
    S(String),
    F(f64),
    U(u64),
}

impl Cell {
    fn text(&self) -> String {
        match self {
            Cell::S(s) => s.clone(),
            Cell::F(v) => fmt_f64(*v),
            Cell::U(v) => v.to_string(),
        }
    }
}

pub(crate) fn write_csv(dir: &Path, name: &str, header: &[String], rows: &[Vec<Cell>]) -> Result<(), BatchError> {
    let path = dir.join(name);
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| BatchError::io(&path, e);
    w.write_record(header).map_err(err)?;
    for r in rows {
        w.write_record(r.iter().map(Cell::text)).map_err(err)?;
    }
    let bytes = w.into_inner().map_err(|e| BatchError::io(&path, e.error()))?;
    write_atomic(&path, &bytes)
}

pub(crate) fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}
