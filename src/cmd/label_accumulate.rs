//! `label --accumulate K`: each scan labelled with the help of its K neighbours on either side,
//! brought into its frame with the drive's poses (the per-frame work is
//! `autolabel::accumulate`).

use anyhow::{Context, Result};
use autolabel::accumulate::{label_drive, Accumulator};
use autolabel::label::Labeller;
use nalgebra::Isometry3;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Frames handed to the accumulator at a time; an interrupt is honoured between batches.
const BATCH: usize = 32;

/// The lidar pose of each frame of the drive (frame 0 first) or `None`, with a note, when the
/// drive has none: the layout's own poses (KITTI-360), else a KITTI sequence's `poses.txt`
/// with `calib.txt` (line `n` is the frame named `n`; poses stop at the first frame they do
/// not reach). Poses that cannot be read are an error.
pub fn drive_poses(drive: &dyn drives::Drive) -> Result<Option<Vec<Isometry3<f64>>>> {
    let root = drive.root();
    if let Some(p) = drive
        .poses()
        .with_context(|| format!("reading the poses of {}", root.display()))?
    {
        return Ok(Some(p));
    }
    let dir = if root.is_file() {
        root.parent().unwrap_or(root)
    } else {
        root
    };
    let Some(found) = calib::Poses::find(dir) else {
        eprintln!(
            "note: {} has no poses.txt (with calib.txt): --accumulate needs the drive's poses; labelling scan by scan",
            dir.display()
        );
        return Ok(None);
    };
    let poses = found.with_context(|| format!("reading the poses of {}", dir.display()))?;
    let mut by_index = Vec::with_capacity(drive.frames().len());
    for f in drive.frames() {
        let n: usize = f.name.parse().map_err(|_| {
            anyhow::anyhow!(
                "{}: frame name `{}` is not a frame number; --accumulate pairs scans with the lines of {} by number (000000.bin, 000001.bin, ...)",
                f.scan,
                f.name,
                poses.path.display()
            )
        })?;
        match poses.lidar.get(n) {
            Some(p) if n == by_index.len() => by_index.push(*p),
            _ => break,
        }
    }
    Ok(Some(by_index))
}

/// Label the frames `todo` (indices into the drive's frames, sorted) with their neighbours;
/// writes each frame's outputs into `out.0` (PLY when `out.1`) and returns the labelling time
/// of each frame written, milliseconds. Failures go to `report`; frames not started because of
/// an interrupt are counted in `not_started`.
#[allow(clippy::too_many_arguments)]
pub fn label_frames(
    lab: &Labeller,
    drive: &dyn drives::Drive,
    todo: &[usize],
    poses: &[Isometry3<f64>],
    (out, ply): (&Path, bool),
    tick: &(dyn Fn() + Sync),
    report: &(dyn Fn(usize, anyhow::Error) + Sync),
    not_started: &AtomicUsize,
) -> Vec<f64> {
    let acc = Accumulator::new(lab.clone());
    let available: Vec<usize> = (0..drive.frames().len()).collect();
    let done = std::sync::Mutex::new(Vec::new());
    let load = |i: usize| drive.read_scan(i).map_err(|e| e.to_string());
    for (b, batch) in todo.chunks(BATCH).enumerate() {
        if durable::interrupt::requested() {
            not_started.fetch_add(todo.len() - b * BATCH, Ordering::Relaxed);
            break;
        }
        label_drive(&acc, batch, &available, poses, load, |i, r| {
            let frame = &drive.frames()[i];
            let written = r.map_err(anyhow::Error::from).and_then(|a| {
                let cloud = if ply {
                    drive.read_scan(i)?
                } else {
                    Default::default()
                };
                let extra = serde_json::to_value(&a.stats)?;
                super::label::write_frame(frame, out, ply, &cloud, &a.result, Some(extra))?;
                Ok(a.result.stats.ms_total)
            });
            tick();
            match written {
                Ok(ms) => done.lock().map(|mut d| d.push(ms)).unwrap_or(()),
                Err(e) => report(i, e),
            }
        });
    }
    done.into_inner().unwrap_or_default()
}
