//! `OUT/shards/K-of-N.json`: what one shard did.

use crate::{split, ShardError, ShardSpec, Usage, WorkList};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One drive of the work list and the frames a shard took of it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveShare {
    /// The output sub-folder (`""`: the output folder itself).
    pub key: String,
    /// The drive as listed.
    pub path: String,
    /// The drive's number of frames.
    pub frames: usize,
    /// The shard's first frame of the drive (index into the drive's frames in name order).
    pub start: usize,
    /// One past the shard's last frame of the drive (`start == end`: none).
    pub end: usize,
}

/// A frame that failed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailedItem {
    /// The drive's key.
    pub drive: String,
    /// The frame name (or the scan path).
    pub frame: String,
    /// Why.
    pub error: String,
}

/// What one shard did; `T` is the stage's own part (its stats).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardReport<T> {
    /// Layout version (1).
    pub version: u32,
    /// The subcommand (`label`, `project`).
    pub command: String,
    /// This shard's index, 0-based.
    pub shard: usize,
    /// The number of shards.
    pub of: usize,
    /// Every drive of the work list, with this shard's frames of it.
    pub drives: Vec<DriveShare>,
    /// Frames processed now.
    pub done: usize,
    /// Frames whose outputs existed (a resumed shard).
    pub skipped: usize,
    /// Frames that failed.
    pub failed: Vec<FailedItem>,
    /// Wall time of the shard, seconds.
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// CPU time and peak memory of the process (`None`: unavailable on this system).
    pub usage: Option<Usage>,
    /// The stage's own part.
    pub payload: T,
}

impl<T> ShardReport<T> {
    /// Which shard this is.
    pub fn spec(&self) -> ShardSpec {
        ShardSpec {
            k: self.shard,
            n: self.of,
        }
    }
}

/// The report's path: `OUT/shards/K-of-N.json`.
pub fn path(out: &Path, spec: ShardSpec) -> PathBuf {
    out.join("shards").join(spec.file_name())
}

/// Every drive of `work` with shard `spec`'s frames of it; `counts[d]` is drive `d`'s frames.
pub fn shares(work: &WorkList, counts: &[usize], spec: ShardSpec) -> Vec<DriveShare> {
    work.drives
        .iter()
        .zip(counts)
        .zip(split(counts, spec))
        .map(|((d, &frames), r)| DriveShare {
            key: d.key.clone(),
            path: d.path.display().to_string(),
            frames,
            start: r.start,
            end: r.end,
        })
        .collect()
}

/// Every report in `OUT/shards/` (files named `K-of-N.json`; other files are left alone),
/// sorted by file name, with the stage's part left as JSON.
pub fn read_all(out: &Path) -> Result<Vec<(PathBuf, ShardReport<serde_json::Value>)>, ShardError> {
    let dir = out.join("shards");
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ShardError::Io { path, source }
    };
    let mut found = vec![];
    for e in std::fs::read_dir(&dir).map_err(io(&dir))? {
        let p = e.map_err(io(&dir))?.path();
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
        let Some(spec) = name.as_deref().and_then(ShardSpec::from_file_name) else {
            continue;
        };
        let bytes = std::fs::read(&p).map_err(io(&p))?;
        let r: ShardReport<serde_json::Value> =
            serde_json::from_slice(&bytes).map_err(|e| ShardError::Report {
                path: p.clone(),
                what: e.to_string(),
            })?;
        if r.spec() != spec {
            return Err(ShardError::Report {
                path: p,
                what: format!("holds shard {} but is named after {spec}", r.spec()),
            });
        }
        found.push((p, r));
    }
    found.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(found)
}
