//! The one error type of the crate.

use std::fmt;
use std::path::{Path, PathBuf};

/// Why a batch, a study or a read did not happen.
///
/// [`BatchError::exit_code`] maps the variants onto the command line's convention: bad input
/// and refusals are 2, failures while running or reading are 1.
#[derive(Debug)]
pub enum BatchError {
    /// Bad input: zero samples, bad bounds, unknown names, a shard out of range, ...
    Invalid(String),
    /// An output directory (or a set of shard directories) was written by something else:
    /// a different study, fingerprint, row count, chunk size or shard. Never mixed.
    Mismatch(String),
    /// A directory does not hold every chunk the operation needs.
    Incomplete(String),
    /// A file could not be read or written.
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's error, in words.
        message: String,
    },
    /// A chunk file is not valid Parquet or not the layout this crate writes.
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The evaluator could not be created (its factory panicked), or the study's analysis
    /// could not be computed from the outputs.
    Run(String),
}

impl BatchError {
    /// 2 for bad input and refusals (`Invalid`, `Mismatch`), 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            BatchError::Invalid(_) | BatchError::Mismatch(_) => 2,
            _ => 1,
        }
    }

    pub(crate) fn io(path: &Path, e: impl fmt::Display) -> Self {
        BatchError::Io { path: path.to_path_buf(), message: e.to_string() }
    }

    pub(crate) fn format(path: &Path, e: impl fmt::Display) -> Self {
        BatchError::Format { path: path.to_path_buf(), message: e.to_string() }
    }
}

impl fmt::Display for BatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BatchError::Invalid(m) => write!(f, "invalid input: {m}"),
            BatchError::Mismatch(m) => write!(f, "refused: {m}"),
            BatchError::Incomplete(m) => write!(f, "incomplete batch: {m}"),
            BatchError::Io { path, message } => write!(f, "{}: {message}", path.display()),
            BatchError::Format { path, message } => {
                write!(f, "{}: not a circuitc-batch chunk: {message}", path.display())
            }
            BatchError::Run(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for BatchError {}

pub(crate) fn invalid(m: impl Into<String>) -> BatchError {
    BatchError::Invalid(m.into())
}
