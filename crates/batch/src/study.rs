//! What the study runners share.

use serde::{Deserialize, Serialize};

use crate::engine::BatchSummary;
use crate::error::{invalid, BatchError};
use crate::store::Manifest;

/// A study run: what the batch did, and the analysis once every row is in.
///
/// `result` is `None` when the batch is not complete in this directory: a shard (analyse
/// the merged directory with the study's `*_analyze` function), or a run stopped early by
/// `max_chunks`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyRun<R> {
    pub summary: BatchSummary,
    pub result: Option<R>,
    /// Warnings about the design (a base count that is not a power of two, ...) and the run.
    pub warnings: Vec<String>,
}

/// The metrics to analyse: the requested ones, each checked against the outputs, or all.
pub(crate) fn select_metrics(requested: Option<&[String]>, outputs: &[String]) -> Result<Vec<String>, BatchError> {
    match requested {
        None => Ok(outputs.to_vec()),
        Some([]) => Err(invalid("the list of metrics is empty")),
        Some(req) => {
            for m in req {
                if !outputs.contains(m) {
                    return Err(invalid(format!("unknown metric `{m}`; the model's outputs are: {}", outputs.join(", "))));
                }
            }
            Ok(req.to_vec())
        }
    }
}

/// An analysis needs the whole batch: refuses a shard directory or one with other inputs.
pub(crate) fn check_whole(m: &Manifest, names: &[String], rows: u64) -> Result<(), BatchError> {
    if m.shard.is_some() || m.first_chunk != 0 || m.end_chunk != m.chunks {
        return Err(BatchError::Invalid(
            "this directory holds one shard of the batch; merge the shards first and analyse \
             the merged directory"
                .into(),
        ));
    }
    if m.input_names != names {
        return Err(BatchError::Mismatch(format!(
            "the directory's inputs are [{}], the study's parameters are [{}]",
            m.input_names.join(", "),
            names.join(", ")
        )));
    }
    if m.rows != rows {
        return Err(BatchError::Mismatch(format!("the directory holds {} rows, the study's design has {rows}", m.rows)));
    }
    Ok(())
}

pub(crate) fn is_complete_whole(s: &BatchSummary) -> bool {
    s.complete && s.shard.is_none()
}
