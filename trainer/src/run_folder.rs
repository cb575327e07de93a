//! The run folder as one committed whole. An epoch ends by writing, in this order: its
//! `metrics.jsonl` line and `curves.svg`, then `last.safetensors`, the commit point (it
//! records the epochs done and which epoch is the best, [`Meta::best_epoch`]), then, when the
//! epoch is the best, `best.safetensors` with the same bytes; every file goes through
//! [`crate::atomic`]. Wherever a kill or a full disk stops this, [`recover`] (run at the start
//! of every run, and by the pipelines before they take a run as finished) brings the folder
//! to the state `last.safetensors` records: it removes temporary files and copies `last` to
//! `best` when the stop fell between the two; a resume then drops the metrics lines of
//! epochs after it ([`truncate_metrics`]), keeping the earlier lines byte for byte.

use crate::atomic;
use crate::checkpoint::{self, CheckpointError, Meta};
use crate::train::{io_err, EpochMetrics, TrainError};
use std::path::Path;

/// The run folder's latest checkpoint (the commit point of an epoch).
pub const LAST: &str = "last.safetensors";
/// The run folder's best checkpoint.
pub const BEST: &str = "best.safetensors";
/// The run folder's metrics log.
pub const METRICS: &str = "metrics.jsonl";
/// The run folder's training curves (SVG; `curves.png` before, without axis text).
pub const CURVES: &str = "curves.svg";
/// Files of the run folder written through a temporary file (`<name>.tmp`); `curves.png`,
/// `config` and `metrics` are names earlier versions used (`curves.png.tmp`, `config.tmp`,
/// `metrics.tmp`).
pub(crate) const WRITTEN: &[&str] = &[
    LAST,
    BEST,
    METRICS,
    "config.toml",
    CURVES,
    "curves.png",
    "config",
    "metrics",
];

/// What a run stopped in `epoch` (0-based) keeps on disk.
pub(crate) fn kept(run: &Path, epoch: usize) -> String {
    if epoch == 0 {
        "no checkpoint was written".into()
    } else {
        format!(
            "{} holds epoch {epoch}, the last good one",
            run.join(LAST).display()
        )
    }
}

/// Commits an epoch: `last.safetensors` first (the commit point), then, when the epoch is the
/// best, `best.safetensors` with the same bytes. A kill between the two leaves a `last` that
/// records its own epoch as the best beside an older `best`, which [`recover`] mends.
pub(crate) fn commit_epoch(run: &Path, bytes: &[u8], is_best: bool) -> Result<(), CheckpointError> {
    checkpoint::write(&run.join(LAST), bytes)?;
    if is_best {
        checkpoint::write(&run.join(BEST), bytes)?;
    }
    Ok(())
}

/// Brings the run folder `run` to the state its `last.safetensors` records and returns that
/// file's metadata (None when there is no checkpoint yet): removes the temporary files of
/// writes a kill interrupted and, when `last` records its own epoch as the best one and
/// `best.safetensors` does not hold that epoch (a kill or a failed write between the two),
/// copies `last` to `best`. A `best` that holds another epoch than the recorded one and
/// cannot be copied from `last` is an error. Files of older versions record no best epoch:
/// see [`recover_older_best`].
pub fn recover(run: &Path) -> Result<Option<Meta>, TrainError> {
    let last = run.join(LAST);
    let meta = if last.exists() {
        Some(checkpoint::read_meta(&last)?)
    } else {
        None
    };
    if let Some(m) = meta.as_ref().filter(|m| m.best_epoch.is_none()) {
        recover_older_best(run, m)?;
    }
    atomic::remove_stale(run, WRITTEN).map_err(|e| io_err(run, e))?;
    let Some(meta) = meta else {
        return Ok(None);
    };
    let Some(b) = meta.best_epoch else {
        return Ok(Some(meta));
    };
    let best = run.join(BEST);
    let held = checkpoint::read_meta(&best).ok().map(|m| m.epochs_done);
    if held == Some(b + 1) {
        return Ok(Some(meta));
    }
    if b + 1 != meta.epochs_done {
        return Err(io_err(
            &best,
            format!(
                "holds {}, but {} records epoch {} as the best; it cannot be recovered",
                held.map_or("no readable checkpoint".into(), |e| format!("epoch {e}")),
                last.display(),
                b + 1
            ),
        ));
    }
    copy_last_to_best(run)?;
    Ok(Some(meta))
}

/// Older versions wrote `last`, then `best` through a complete `best.safetensors.tmp` renamed
/// into place; a kill before the rename left the best epoch there. When that file holds the
/// epoch of `last` (`meta`), that epoch was the best, and `last` (the same bytes) becomes
/// `best`.
fn recover_older_best(run: &Path, meta: &Meta) -> Result<(), TrainError> {
    let tmp = atomic::tmp_path(&run.join(BEST));
    let left = checkpoint::read_meta(&tmp).ok();
    if left.is_some_and(|m| m.epochs_done == meta.epochs_done && m.best_iou == meta.best_iou) {
        copy_last_to_best(run)?;
    }
    Ok(())
}

fn copy_last_to_best(run: &Path) -> Result<(), TrainError> {
    let last = run.join(LAST);
    let bytes = std::fs::read(&last).map_err(|e| io_err(&last, e))?;
    Ok(checkpoint::write(&run.join(BEST), &bytes)?)
}

/// Writes a run-folder file atomically ([`atomic::write_atomic`]).
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    atomic::write_atomic(path, bytes).map_err(|e| io_err(path, e))
}

/// Reads `metrics.jsonl` (missing file: empty).
pub fn read_metrics(path: &Path) -> Result<Vec<EpochMetrics>, TrainError> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(Vec::new());
    };
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).map_err(|e| io_err(path, format!("bad line: {e}"))))
        .collect()
}

/// Appends one line to `metrics.jsonl`.
pub(crate) fn append_metrics(path: &Path, m: &EpochMetrics) -> Result<(), TrainError> {
    let mut line = serde_json::to_string(m).map_err(|e| io_err(path, e))?;
    line.push('\n');
    durable::append(path, line.as_bytes()).map_err(|e| io_err(path, e))
}

/// Keeps the lines of epochs before `epochs_done` byte for byte and drops the rest: the line
/// of an epoch whose checkpoint was not written, or half a line, a kill left behind. The file
/// is rewritten (atomically) only when something is dropped.
pub(crate) fn truncate_metrics(path: &Path, epochs_done: usize) -> Result<(), TrainError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io_err(path, e)),
    };
    let mut keep = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let complete = line.ends_with('\n');
        if complete && line.trim().is_empty() {
            keep += line.len();
            continue;
        }
        match serde_json::from_str::<EpochMetrics>(line) {
            Ok(m) if complete && m.epoch < epochs_done => keep += line.len(),
            Ok(_) => break,
            Err(_) if !complete => break,
            Err(e) => return Err(io_err(path, format!("line {}: {e}", i + 1))),
        }
    }
    if keep < text.len() {
        write_file(path, &text.as_bytes()[..keep])?;
    }
    Ok(())
}
