//! A label folder's `summary.json`: the totals and self-check warnings over every labelled
//! frame of the folder (this run's and earlier runs'), read back from the per-frame stats, and
//! the last line `roadlabel label` prints. `roadlabel merge` writes it this way too.

use crate::error::{write_atomic, PipelineError};
use crate::label::DriveRun;
use autolabel::label::params::CheckParams;
use autolabel::label::{checks, Mount};
use serde_json::json;
use std::path::Path;

/// What a folder's `summary.json` says beside the per-frame stats.
pub struct Summary<'a> {
    /// The input as given.
    pub input: &'a str,
    /// The sensor preset.
    pub sensor: &'a str,
    /// The names of every frame of the input (in order).
    pub frames: &'a [String],
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// Whether consecutive frames are consecutive scans ([`drives::Drive::frames_in_sequence`]):
    /// only then is a jump of the mount estimate between them a warning.
    pub sequence: bool,
}

/// Writes `out/summary.json` (the totals and warnings over every labelled frame of the
/// folder) and returns `label`'s last line. `roadlabel merge` writes it this way too.
pub fn write_summary(
    out: &Path,
    s: &Summary,
    run: &DriveRun,
    checks: &CheckParams,
) -> Result<Written, PipelineError> {
    let mut ms = run.labelled_ms.clone();
    ms.sort_by(|a, b| a.total_cmp(b));
    let median = if ms.is_empty() { 0.0 } else { ms[ms.len() / 2] };
    let failures: Vec<&str> = run.failed.iter().map(|f| f.0.as_str()).collect();
    let folder = FolderSummary::read(out, s.frames, s.sequence, checks)?;
    let summary = json!({
        "input": s.input,
        "sensor": s.sensor,
        "frames": s.frames.len(),
        "labelled": run.labelled_ms.len(),
        "skipped_done": run.skipped,
        "failed": failures,
        "interrupted_not_started": run.not_started,
        "frames_with_labels": folder.frames,
        "points": folder.counts[0],
        "road": folder.counts[1],
        "other_ground": folder.counts[2],
        "not_ground": folder.counts[3],
        "unknown": folder.counts[4],
        "warnings": folder.by_name,
        "frames_with_warnings": folder.warned,
        "median_ms_per_scan": median,
        "wall_s": s.wall_s,
        "threads": s.threads,
        "units": {"wall_s": "seconds", "median_ms_per_scan": "milliseconds (this invocation's frames)",
                  "points/road/...": "points, over every labelled frame of the folder"},
    });
    let path = out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).map_err(|source| PipelineError::Stats {
        path: path.clone(),
        source,
    })?;
    write_atomic(&path, text.as_bytes())?;
    let line = format!(
        "labelled {} frames ({} already done, {} failed) in {:.2} s; median {:.2} ms/scan; {} warnings on {} frames{}; output {}",
        run.labelled_ms.len(),
        run.skipped,
        run.failed.len(),
        s.wall_s,
        median,
        folder.total_warnings(),
        folder.warned.len(),
        folder.names_line(),
        out.display()
    );
    let warned = folder
        .warned
        .iter()
        .map(|(frame, w)| {
            let names = w
                .iter()
                .map(|x| x["warning"].as_str().unwrap_or("unknown").to_string());
            (frame.clone(), names.collect())
        })
        .collect();
    Ok(Written { line, warned })
}

/// What [`write_summary`] wrote: `label`'s last line and the self-check warnings of the folder.
#[derive(Debug, Clone)]
pub struct Written {
    /// The line `roadlabel label` prints.
    pub line: String,
    /// Frame -> the names of its warnings (mount jumps included), for the frames with any.
    pub warned: std::collections::BTreeMap<String, Vec<String>>,
}

/// The folder's totals over every frame with labels (this run's and earlier runs'), from
/// the per-frame stats files, and the self-check warnings, including mount jumps between
/// consecutive frames (name order).
struct FolderSummary {
    /// Frames with a stats file.
    frames: usize,
    /// Points, road, other ground, not ground, unknown.
    counts: [u64; 5],
    /// Warning name -> number of frames with it.
    by_name: std::collections::BTreeMap<String, usize>,
    /// Frame -> its warnings.
    warned: std::collections::BTreeMap<String, Vec<serde_json::Value>>,
}

impl FolderSummary {
    fn read(
        out: &Path,
        frames: &[String],
        sequence: bool,
        checks: &CheckParams,
    ) -> Result<Self, PipelineError> {
        let mut f = FolderSummary {
            frames: 0,
            counts: [0; 5],
            by_name: Default::default(),
            warned: Default::default(),
        };
        let mut prev: Option<Mount> = None;
        for name in frames {
            let path = out.join("stats").join(format!("{name}.json"));
            let Ok(text) = std::fs::read_to_string(&path) else {
                prev = None;
                continue;
            };
            let v: serde_json::Value =
                serde_json::from_str(&text).map_err(|source| PipelineError::Stats {
                    path: path.clone(),
                    source,
                })?;
            f.frames += 1;
            for (k, key) in ["points", "road", "other_ground", "not_ground", "unknown"]
                .iter()
                .enumerate()
            {
                f.counts[k] += v["stats"][key].as_u64().unwrap_or(0);
            }
            let mut w: Vec<serde_json::Value> =
                v["warnings"].as_array().cloned().unwrap_or_default();
            let est: Option<Mount> = serde_json::from_value(v["mount_estimate"].clone()).ok();
            if let (true, Some(a), Some(b)) = (sequence, &prev, &est) {
                if let Some(j) = checks::mount_jump(a, b, checks) {
                    w.extend(serde_json::to_value(j).ok());
                }
            }
            prev = est;
            for x in &w {
                let n = x["warning"].as_str().unwrap_or("unknown").to_string();
                *f.by_name.entry(n).or_default() += 1;
            }
            if !w.is_empty() {
                f.warned.insert(name.clone(), w);
            }
        }
        Ok(f)
    }

    fn total_warnings(&self) -> usize {
        self.by_name.values().sum()
    }

    /// ` (name: count, ...)` or nothing.
    fn names_line(&self) -> String {
        if self.by_name.is_empty() {
            return String::new();
        }
        let parts: Vec<String> = self
            .by_name
            .iter()
            .map(|(k, v)| format!("{k}: {v}"))
            .collect();
        format!(" ({})", parts.join(", "))
    }
}
