//! Reading a results file with its version checked.

use crate::{SCHEMA_VERSION, VERSION_KEY};
use serde::de::DeserializeOwned;
use std::fmt;
use std::path::{Path, PathBuf};

/// What rewrites a results file in the current schema, for the message when one is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Redo {
    /// `metrics.json`: run the circuit again.
    Run,
    /// `results.json`: run the study file again.
    Study,
    /// A batch summary: re-analyse the batch (`--resume` recomputes no sample).
    Batch,
}

impl Redo {
    fn advice(self) -> &'static str {
        match self {
            Redo::Run => "re-run the circuit with this circuitc (`circuitc run CIRCUIT --out DIR`) to rewrite it",
            Redo::Study => "re-run the study file with this circuitc (`circuitc run STUDY.yaml --out DIR`) to rewrite it",
            Redo::Batch => {
                "re-analyse the batch with this circuitc (`circuitc run STUDY.yaml --study NAME --out ROOT --resume`: \
                 no sample is recomputed) to rewrite it"
            }
        }
    }
}

/// A results file that exists but cannot be read: it names the file, what is wrong and what
/// to do.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadError {
    pub path: PathBuf,
    pub problem: String,
    pub advice: String,
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}; {}", self.path.display(), self.problem, self.advice)
    }
}

impl std::error::Error for ReadError {}

/// Reads the results file `path` as a `T` of schema version [`SCHEMA_VERSION`]: `Ok(None)`
/// when there is no such file; an error when it is not JSON, has no `schema_version` (written
/// before the schema, or not by circuitc), another version, or not `T`'s fields.
pub fn read<T: DeserializeOwned>(path: &Path, redo: Redo) -> Result<Option<T>, ReadError> {
    if !path.is_file() {
        return Ok(None);
    }
    let fail = |problem: String, advice: &str| ReadError { path: path.to_path_buf(), problem, advice: advice.to_string() };
    let text = std::fs::read_to_string(path).map_err(|e| fail(format!("cannot read it: {e}"), "check the file's permissions"))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| fail(format!("not valid JSON ({e})"), redo.advice()))?;
    match value.get(VERSION_KEY) {
        None => {
            return Err(fail(
                format!("no `{VERSION_KEY}`: written by a circuitc older than results schema {SCHEMA_VERSION}, or not by circuitc"),
                redo.advice(),
            ))
        }
        Some(v) => match v.as_u64() {
            Some(n) if n == SCHEMA_VERSION as u64 => {}
            Some(n) if n > SCHEMA_VERSION as u64 => {
                return Err(fail(
                    format!("results schema {n}, newer than the {SCHEMA_VERSION} this circuitc reads"),
                    "read it with the circuitc that wrote it, or a newer one",
                ))
            }
            _ => return Err(fail(format!("`{VERSION_KEY}` is {v}; this circuitc reads results schema {SCHEMA_VERSION}"), redo.advice())),
        },
    }
    // From the text, not the value: serde_json's errors then give the line and column.
    serde_json::from_str(&text).map(Some).map_err(|e| fail(format!("not a results file of schema {SCHEMA_VERSION} ({e})"), redo.advice()))
}
