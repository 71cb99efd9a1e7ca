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
    /// The file that was refused.
    pub path: PathBuf,
    /// What is wrong with it (no version, a newer version, another layout).
    pub problem: String,
    /// What rewrites it in the current schema.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{LocalResult, Named, RunResults, SolverCounts};

    fn file(test: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("circuitc-results-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{test}.json"));
        std::fs::write(&path, text).unwrap();
        path
    }

    fn run() -> RunResults {
        RunResults {
            schema_version: SCHEMA_VERSION,
            mode: "periodic".into(),
            metrics: Named(vec![("LVEF".into(), 57.5), ("X".into(), f64::NAN)]),
            cycles: 12,
            converged: Some(true),
            fixed_cycles: false,
            solver: SolverCounts { steps: 1, rhs_evals: 2, jac_evals: 3 },
            warnings: vec![],
            model: None,
        }
    }

    #[test]
    fn a_written_file_reads_back_with_nan_for_null() {
        let path = file("run", &serde_json::to_string(&run()).unwrap());
        let back: RunResults = read(&path, Redo::Run).unwrap().unwrap();
        assert_eq!(back.metrics.0[0], ("LVEF".to_string(), 57.5));
        assert!(back.metrics.get("X").unwrap().is_nan(), "null reads as NaN");
        assert_eq!((back.cycles, back.solver.jac_evals), (12, 3));
        assert_eq!(read::<RunResults>(&path.with_file_name("absent.json"), Redo::Run).unwrap(), None);
    }

    #[test]
    fn files_of_another_version_or_layout_are_refused_with_what_to_do() {
        let err = |text: &str, redo| read::<RunResults>(&file("bad", text), redo).unwrap_err().to_string();
        let e = err("{\"mode\": \"periodic\", \"metrics\": {}, \"cycles\": 1}", Redo::Run);
        assert!(e.contains("bad.json") && e.contains("no `schema_version`") && e.contains("circuitc run CIRCUIT --out DIR"), "{e}");
        let e = err("{\"schema_version\": 2}", Redo::Study);
        assert!(e.contains("results schema 2, newer than the 1") && e.contains("newer one"), "{e}");
        let e = err("{\"schema_version\": \"one\"}", Redo::Batch);
        assert!(e.contains("`schema_version` is \"one\"") && e.contains("--resume"), "{e}");
        let e = err("{\"schema_version\": 1,\n\"mode\": \"periodic\"}", Redo::Run);
        assert!(e.contains("missing field `metrics`") && e.contains("line 2"), "{e}");
        let e = err("[1, 2", Redo::Run);
        assert!(e.contains("not valid JSON"), "{e}");
        // The right version but another file's fields.
        let path = file("local", &serde_json::to_string(&run()).unwrap());
        let e = read::<LocalResult>(&path, Redo::Batch).unwrap_err().to_string();
        assert!(e.contains("not a results file of schema 1"), "{e}");
    }
}
