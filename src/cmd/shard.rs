//! What `label` and `project` share to run as one shard of a work list (`--drives LIST.txt`,
//! `--shard K/N`): the work list, the split, the shard report. The arithmetic is the `shards`
//! crate's; this module only wires it to the command line and the output folder.

use crate::fsutil::write_atomic;
use anyhow::{Context, Result};
use shards::{DriveShare, FailedItem, ShardReport, ShardSpec, Usage, WorkList};
use std::path::Path;

/// clap value parser of `--shard K/N`.
pub fn shard_spec(s: &str) -> Result<ShardSpec, String> {
    s.parse().map_err(|e: shards::ShardError| e.to_string())
}

/// The work list: the drives of `--drives LIST`, or the single INPUT.
pub fn work_list(input: Option<&Path>, drives: Option<&Path>) -> Result<WorkList> {
    match (input, drives) {
        (_, Some(list)) => Ok(WorkList::read(list)?),
        (Some(input), None) => Ok(WorkList::single(input)),
        (None, None) => anyhow::bail!("give an input or --drives LIST.txt"),
    }
}

/// What a shard did, before the stage adds its own part.
pub struct ShardRun {
    /// Which shard.
    pub spec: ShardSpec,
    /// Every drive with the shard's frames of it.
    pub drives: Vec<DriveShare>,
    /// Frames processed now.
    pub done: usize,
    /// Frames whose outputs existed.
    pub skipped: usize,
    /// Frames that failed.
    pub failed: Vec<FailedItem>,
    /// Wall time, seconds.
    pub wall_s: f64,
}

/// Writes `OUT/shards/K-of-N.json` and returns its path.
pub fn write_report<T: serde::Serialize>(
    out: &Path,
    command: &str,
    run: ShardRun,
    payload: T,
) -> Result<std::path::PathBuf> {
    let report = ShardReport {
        version: 1,
        command: command.to_string(),
        shard: run.spec.k,
        of: run.spec.n,
        drives: run.drives,
        done: run.done,
        skipped: run.skipped,
        failed: run.failed,
        wall_s: run.wall_s,
        threads: rayon::current_num_threads(),
        usage: Usage::now(),
        payload,
    };
    let path = shards::report::path(out, run.spec);
    write_atomic(&path, &serde_json::to_vec_pretty(&report)?)
        .with_context(|| format!("writing the shard report {}", path.display()))?;
    Ok(path)
}

/// The line a shard prints at its end.
pub fn report_line(
    spec: ShardSpec,
    done: usize,
    skipped: usize,
    failed: usize,
    path: &Path,
) -> String {
    format!(
        "shard {spec}: {done} frames done, {skipped} already done, {failed} failed; report {}",
        path.display()
    )
}
