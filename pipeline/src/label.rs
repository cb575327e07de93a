//! Labelling a drive's frames into an output folder: `labels/<frame>.label` (written last:
//! its presence marks the frame done), `stats/<frame>.json`, `ply/<frame>.ply` for the frames
//! asked, and the folder's `config.toml`.
//!
//! A rerun skips a frame whose label file is newer than its scan and whose stats (and PLY,
//! when asked) are there; a folder labelled with other params is labelled again, with a note.

use crate::error::{write_atomic, PipelineError};
use autolabel::io;
use autolabel::label::{LabelResult, Labeller};
use rayon::prelude::*;
use serde_json::json;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// What a caller sees of a run while it goes (the library prints nothing).
pub trait Progress: Sync {
    /// The frames to label now are known (the others are done).
    fn start(&self, frames: usize);
    /// A frame was labelled or failed.
    fn tick(&self);
    /// A frame failed (`scan` names it); the others go on.
    fn failed(&self, scan: &str, error: &PipelineError);
    /// Something the user should know (params changed, no poses).
    fn note(&self, text: &str);
}

/// How to label a drive's frames.
#[derive(Debug, Clone, Default)]
pub struct LabelOptions {
    /// Write a coloured PLY for the frames whose index is below this (`usize::MAX`: all).
    pub ply: usize,
    /// Redo the frames already done.
    pub force: bool,
    /// Label each frame this many times and record the median time (0 and 1: once).
    pub repeat: u32,
    /// Write `config.toml` (a shard does not: `roadlabel merge` does).
    pub write_config: bool,
}

/// What labelling one drive's frames did.
#[derive(Debug, Clone, Default)]
pub struct DriveRun {
    /// Labelling time of each frame labelled now, milliseconds.
    pub labelled_ms: Vec<f64>,
    /// Frames already done.
    pub skipped: usize,
    /// Scans that failed, with the error (sorted).
    pub failed: Vec<(String, String)>,
    /// Frames labelled or tried now.
    pub tried: usize,
    /// Frames not started because an interrupt arrived.
    pub not_started: usize,
}

/// The names of a drive's first `limit` frames (all without a limit), in order.
pub fn frame_names(drive: &dyn drives::Drive, limit: Option<usize>) -> Vec<String> {
    let frames = drive.frames();
    let n = limit.map_or(frames.len(), |n| n.min(frames.len()));
    frames[..n].iter().map(|f| f.name.clone()).collect()
}

/// An error and its causes on one line (`a: b: c`), as a frame's failure is recorded.
pub fn one_line(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let t = c.to_string();
        if !s.contains(&t) {
            s = format!("{s}: {t}");
        }
        cause = c.source();
    }
    s
}

/// Labels the frames `range` of `drive` into `out` with `lab`; with `accumulate.scans` > 0
/// and poses, each with its neighbouring scans. Every frame is tried: a bad one goes to
/// `progress` and into [`DriveRun::failed`]; an error here stops the drive (its folder or
/// poses cannot be used).
pub fn label_drive(
    lab: &Labeller,
    drive: &dyn drives::Drive,
    out: &Path,
    range: std::ops::Range<usize>,
    opts: &LabelOptions,
    progress: &dyn Progress,
) -> Result<DriveRun, PipelineError> {
    let frames = drive.frames();
    for sub in ["labels", "stats"]
        .iter()
        .chain((opts.ply > 0).then_some(&"ply"))
    {
        let d = out.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| PipelineError::write(&d, e))?;
    }
    let poses = match lab.params().accumulate.scans {
        0 => None,
        _ => crate::accumulate::drive_poses(drive, progress)?,
    };
    // A drive without poses is labelled scan by scan: its config.toml says so.
    let config = match poses {
        None if lab.params().accumulate.scans > 0 => {
            let mut p = lab.params().clone();
            p.accumulate.scans = 0;
            p.to_toml_string()
        }
        _ => lab.params().to_toml_string(),
    };
    let before = std::fs::read_to_string(out.join("config.toml")).ok();
    let changed = before.as_deref().is_some_and(|b| b != config);
    if changed && !opts.force {
        progress.note(&format!(
            "{} was labelled with other parameters (its config.toml differs): every frame is labelled again",
            out.display()
        ));
    }
    if opts.write_config {
        write_atomic(&out.join("config.toml"), config.as_bytes())?;
    }
    let redo = opts.force || changed;
    let todo: Vec<usize> = range
        .clone()
        .filter(|&i| redo || !frame_done(out, &frames[i], i < opts.ply))
        .collect();
    progress.start(todo.len());
    let failures = Mutex::new(Vec::new());
    let not_started = AtomicUsize::new(0);
    let report = |i: usize, e: PipelineError| {
        let s = frames[i].scan.to_string();
        progress.failed(&s, &e);
        let line = format!("frame {s}: {}", one_line(&e));
        failures.lock().map(|mut f| f.push((s, line))).ok();
    };
    let labelled_ms: Vec<f64> = match &poses {
        Some(poses) => {
            let ctx = crate::accumulate::Batch {
                lab,
                drive,
                poses,
                out,
                ply: opts.ply,
            };
            ctx.label_frames(&todo, &|| progress.tick(), &report, &not_started)
        }
        None => todo
            .par_iter()
            .filter_map(|&i| {
                if durable::interrupt::requested() {
                    not_started.fetch_add(1, Ordering::Relaxed);
                    return None;
                }
                let r = label_one(lab, drive, i, out, i < opts.ply, opts.repeat);
                progress.tick();
                match r {
                    Ok(r) => Some(r.stats.ms_total),
                    Err(e) => {
                        report(i, e);
                        None
                    }
                }
            })
            .collect(),
    };
    let mut failed = failures.into_inner().unwrap_or_default();
    failed.sort();
    Ok(DriveRun {
        labelled_ms,
        skipped: range.len() - todo.len(),
        failed,
        tried: todo.len(),
        not_started: not_started.into_inner(),
    })
}

fn label_one(
    lab: &Labeller,
    drive: &dyn drives::Drive,
    i: usize,
    out: &Path,
    ply: bool,
    repeat: u32,
) -> Result<LabelResult, PipelineError> {
    let frame = &drive.frames()[i];
    let scan = || frame.scan.to_string();
    let cloud = drive.read_scan(i)?;
    if cloud.is_empty() {
        return Err(PipelineError::Empty { scan: scan() });
    }
    let label = |c| {
        lab.label(c).map_err(|source| PipelineError::Label {
            scan: scan(),
            source,
        })
    };
    let mut r = label(&cloud)?;
    if repeat > 1 {
        let mut ms = vec![r.stats.ms_total];
        for _ in 1..repeat {
            ms.push(label(&cloud)?.stats.ms_total);
        }
        ms.sort_by(|a, b| a.total_cmp(b));
        r.stats.ms_total = ms[ms.len() / 2];
    }
    write_frame(frame, out, ply, &cloud, &r, None)?;
    Ok(r)
}

/// Writes a labelled frame's outputs: PLY (when asked for), stats (with `extra` under
/// `accumulate`), then the label file, whose presence marks the frame done.
pub(crate) fn write_frame(
    frame: &drives::Frame,
    out: &Path,
    ply: bool,
    cloud: &autolabel::PointCloud,
    r: &LabelResult,
    extra: Option<serde_json::Value>,
) -> Result<(), PipelineError> {
    let name = &frame.name;
    let raw: Vec<u32> = r.labels.iter().map(|&l| l as u32).collect();
    if ply {
        io::write_cloud(
            out.join("ply").join(format!("{name}.ply")),
            cloud,
            Some(&raw),
        )?;
    }
    let stats = json!({
        "frame": name,
        "scan": frame.scan.to_string(),
        "stats": r.stats,
        "mount": r.mount,
        "mount_estimate": r.mount_estimate,
        "warnings": r.warnings,
        "planes": r.planes,
        "accumulate": extra,
        "units": {"ms_*": "milliseconds", "height_m": "metres", "roll_deg/pitch_deg": "degrees",
                  "planes": "levelled frame: normal up, normal . p + offset = height above the plane"},
    });
    let path = out.join("stats").join(format!("{name}.json"));
    let text = serde_json::to_string(&stats).map_err(|source| PipelineError::Stats {
        path: path.clone(),
        source,
    })?;
    write_atomic(&path, text.as_bytes())?;
    // The label file last: its presence marks the frame done.
    io::labels::write_labels(out.join("labels").join(format!("{name}.label")), &raw)?;
    Ok(())
}

/// Whether a frame's outputs are complete and newer than its scan: the label file (written
/// last), its stats, its PLY when asked for. A scan rewritten after its label is redone.
fn frame_done(out: &Path, frame: &drives::Frame, ply: bool) -> bool {
    let (name, scan) = (&frame.name, frame.scan.file());
    let label = out.join("labels").join(format!("{name}.label"));
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let fresh = match (mtime(&label), mtime(scan)) {
        (Some(l), Some(s)) => l >= s,
        _ => false,
    };
    fresh
        && out.join("stats").join(format!("{name}.json")).is_file()
        && (!ply || out.join("ply").join(format!("{name}.ply")).is_file())
}
