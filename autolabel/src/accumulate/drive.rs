//! A whole drive, accumulated: frames in chunks, each scan of a chunk (and of the K frames
//! around it) loaded once, the chunk's frames labelled in parallel (rayon).

use std::collections::HashMap;

use nalgebra::Isometry3;
use rayon::prelude::*;

use crate::label::LabelError;
use crate::PointCloud;

use super::{Accumulated, Accumulator};

/// Frames labelled per chunk (the chunk's scans and K on either side are held in memory).
const CHUNK: usize = 32;

/// Why a frame of a drive could not be labelled.
#[derive(Debug, thiserror::Error)]
pub enum AccumulateError {
    /// The frame's scan could not be read.
    #[error("frame {frame}: {message}")]
    Load {
        /// The frame number.
        frame: usize,
        /// The reader's message (naming the file).
        message: String,
    },
    /// The drive's poses do not reach the frame.
    #[error("frame {frame}: no pose (the drive's poses cover frames 0-{})", .poses.saturating_sub(1))]
    NoPose {
        /// The frame number.
        frame: usize,
        /// Number of poses.
        poses: usize,
    },
    /// The labeller failed.
    #[error("frame {frame}: {source}")]
    Label {
        /// The frame number.
        frame: usize,
        /// The labeller's error.
        source: LabelError,
    },
}

/// Label the frames `todo` of a drive whose scans exist for the frame numbers `available`
/// (both sorted), `poses[f]` being the lidar pose of frame `f`; `load(f)` reads frame `f`'s
/// scan and `sink(f, result)` receives each frame's result (from worker threads, in no set
/// order). A neighbour that cannot be read or has no pose is left out of its centres'
/// windows and counted in their `neighbours_missing`.
pub fn label_drive<L, S>(
    acc: &Accumulator,
    todo: &[usize],
    available: &[usize],
    poses: &[Isometry3<f64>],
    load: L,
    sink: S,
) where
    L: Fn(usize) -> Result<PointCloud, String> + Sync,
    S: Fn(usize, Result<Accumulated, AccumulateError>) + Sync,
{
    let k = acc.params().scans;
    for chunk in todo.chunks(CHUNK) {
        let (lo, hi) = (chunk[0].saturating_sub(k), chunk[chunk.len() - 1] + k);
        let needed: Vec<usize> = available
            .iter()
            .copied()
            .filter(|f| (lo..=hi).contains(f))
            .collect();
        let scans: HashMap<usize, Result<PointCloud, String>> =
            needed.par_iter().map(|&f| (f, load(f))).collect();
        chunk.par_iter().for_each(|&f| {
            sink(f, label_frame(acc, f, &needed, &scans, poses));
        });
    }
}

fn label_frame(
    acc: &Accumulator,
    f: usize,
    needed: &[usize],
    scans: &HashMap<usize, Result<PointCloud, String>>,
    poses: &[Isometry3<f64>],
) -> Result<Accumulated, AccumulateError> {
    let k = acc.params().scans;
    let centre = match scans.get(&f) {
        Some(Ok(c)) => c,
        Some(Err(m)) => {
            return Err(AccumulateError::Load {
                frame: f,
                message: m.clone(),
            })
        }
        None => {
            return Err(AccumulateError::Load {
                frame: f,
                message: "no scan for this frame".into(),
            })
        }
    };
    let pose_f = poses.get(f).ok_or(AccumulateError::NoPose {
        frame: f,
        poses: poses.len(),
    })?;
    let inv = pose_f.inverse();
    let mut neighbours = Vec::new();
    let mut missing = 0;
    for &j in needed {
        if j == f || j + k < f || j > f + k {
            continue;
        }
        match (scans.get(&j), poses.get(j)) {
            (Some(Ok(c)), Some(pj)) => neighbours.push((c, inv * pj)),
            _ => missing += 1,
        }
    }
    let mut r = acc
        .label_window(centre, &neighbours)
        .map_err(|source| AccumulateError::Label { frame: f, source })?;
    r.stats.neighbours_missing = missing;
    Ok(r)
}
