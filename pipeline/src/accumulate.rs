//! Frames labelled with the help of their K neighbours on either side, brought into their
//! frame with the drive's poses (the per-frame work is `autolabel::accumulate`).

use crate::error::PipelineError;
use crate::label::{write_frame, Progress};
use autolabel::accumulate::{label_drive, AccumulateError, Accumulated, Accumulator};
use autolabel::label::Labeller;
use nalgebra::Isometry3;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The lidar pose of each frame of the drive (frame 0 first) or `None`, with a note, when the
/// drive has none: the layout's own poses (KITTI-360, KITTI raw), else a KITTI sequence's
/// `poses.txt` with `calib.txt` (line `n` is the frame named `n`; poses stop at the first
/// frame they do not reach). Poses that cannot be read are an error.
pub fn drive_poses(
    drive: &dyn drives::Drive,
    progress: &dyn Progress,
) -> Result<Option<Vec<Isometry3<f64>>>, PipelineError> {
    let root = drive.root();
    if let Some(p) = drive.poses()? {
        return Ok(Some(p));
    }
    let dir = if root.is_file() {
        root.parent().unwrap_or(root)
    } else {
        root
    };
    let Some(found) = calib::Poses::find(dir) else {
        progress.note(&format!(
            "{} has no poses.txt (with calib.txt): --accumulate needs the drive's poses; going scan by scan",
            dir.display()
        ));
        return Ok(None);
    };
    let poses = found.map_err(|e| PipelineError::Poses {
        path: dir.to_path_buf(),
        source: Box::new(e),
    })?;
    let mut by_index = Vec::with_capacity(drive.frames().len());
    for f in drive.frames() {
        let n: usize = f.name.parse().map_err(|_| PipelineError::FrameNumber {
            scan: f.scan.to_string(),
            name: f.name.clone(),
            poses: poses.path.clone(),
        })?;
        match poses.lidar.get(n) {
            Some(p) if n == by_index.len() => by_index.push(*p),
            _ => break,
        }
    }
    Ok(Some(by_index))
}

/// What labelling frames with their neighbours needs: the labeller, the drive and its poses,
/// the output folder and the frames below `ply` that get a PLY.
pub(crate) struct Batch<'a> {
    pub lab: &'a Labeller,
    pub drive: &'a dyn drives::Drive,
    pub poses: &'a [Isometry3<f64>],
    pub out: &'a Path,
    pub ply: usize,
}

impl Batch<'_> {
    /// Labels the frames `todo` (indices into the drive's frames, sorted) with their
    /// neighbours, writes each frame's outputs and returns the labelling time of each frame
    /// written, milliseconds. Failures go to `report`; frames not started because of an
    /// interrupt are counted in `not_started`.
    pub fn label_frames(
        &self,
        todo: &[usize],
        tick: &(dyn Fn() + Sync),
        report: &(dyn Fn(usize, PipelineError) + Sync),
        not_started: &AtomicUsize,
    ) -> Vec<f64> {
        let (drive, out) = (self.drive, self.out);
        let acc = Accumulator::new(self.lab.clone());
        let available: Vec<usize> = (0..drive.frames().len()).collect();
        let done = std::sync::Mutex::new(Vec::new());
        let load = |i: usize| drive.read_scan(i).map_err(|e| e.to_string());
        let stop = durable::interrupt::requested;
        let sink = |i: usize, r: Result<Accumulated, AccumulateError>| {
            let frame = &drive.frames()[i];
            let ply = i < self.ply;
            let written = r
                .map_err(|source| PipelineError::Accumulate {
                    scan: frame.scan.to_string(),
                    source,
                })
                .and_then(|a| {
                    let cloud = if ply {
                        drive.read_scan(i)?
                    } else {
                        Default::default()
                    };
                    let extra = serde_json::to_value(&a.stats).ok();
                    write_frame(frame, out, ply, &cloud, &a.result, extra)?;
                    Ok(a.result.stats.ms_total)
                });
            tick();
            match written {
                Ok(ms) => done.lock().map(|mut d| d.push(ms)).unwrap_or(()),
                Err(e) => report(i, e),
            }
        };
        let skipped = label_drive(&acc, todo, &available, self.poses, load, sink, stop);
        not_started.fetch_add(skipped, Ordering::Relaxed);
        done.into_inner().unwrap_or_default()
    }
}
