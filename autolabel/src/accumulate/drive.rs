//! A whole drive, accumulated: frames in chunks, each scan of a chunk (and of the K frames
//! around it) loaded once, the chunk's frames labelled in parallel (rayon).

use std::collections::HashMap;
use std::time::Instant;

use nalgebra::Isometry3;
use rayon::prelude::*;

use crate::label::LabelError;
use crate::PointCloud;

use super::temporal::{self, Splat};
use super::{ms, set_labels, Accumulated, Accumulator};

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
/// windows and counted in their `neighbours_missing`. With the temporal vote on, the K
/// frames either side of a chunk are labelled with their windows too (their votes count),
/// and the scans 2K either side are read.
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
    let p = acc.params();
    let k = p.scans;
    let temporal = k > 0 && p.temporal_voxel_m > 0.0;
    let reach = if temporal { 2 * k } else { k };
    for chunk in todo.chunks(CHUNK) {
        let within = |r: usize, f: &usize| {
            (chunk[0].saturating_sub(r)..=chunk[chunk.len() - 1] + r).contains(f)
        };
        let needed: Vec<usize> = available
            .iter()
            .copied()
            .filter(|f| within(reach, f))
            .collect();
        let scans: HashMap<usize, Result<PointCloud, String>> =
            needed.par_iter().map(|&f| (f, load(f))).collect();
        let d = Drive {
            acc,
            needed: &needed,
            scans: &scans,
            poses,
        };
        if !temporal {
            chunk.par_iter().for_each(|&f| sink(f, d.label_frame(f)));
            continue;
        }
        let windows: Vec<usize> = needed.iter().copied().filter(|f| within(k, f)).collect();
        let (mut results, splats): (HashMap<_, _>, HashMap<_, _>) = windows
            .par_iter()
            .map(|&f| d.label_and_splat(f, chunk.binary_search(&f).is_ok()))
            .map(|(f, r, s)| ((f, r), (f, s)))
            .unzip();
        let own: Vec<_> = chunk
            .iter()
            .filter_map(|f| Some((*f, results.remove(f)?)))
            .collect();
        own.into_par_iter()
            .for_each(|(f, r)| sink(f, r.map(|a| d.temporal_frame(f, a, &splats))));
    }
}

/// A frame's splat on the temporal lattice (none when its labelling failed) and the time it
/// took, milliseconds.
type Splatted = Option<(Splat, f64)>;

/// The scans of a chunk (and around it) with the drive's poses.
struct Drive<'a> {
    acc: &'a Accumulator,
    needed: &'a [usize],
    scans: &'a HashMap<usize, Result<PointCloud, String>>,
    poses: &'a [Isometry3<f64>],
}

impl Drive<'_> {
    /// Frame `f` labelled with its window and splatted (`corners`: for its own vote).
    fn label_and_splat(
        &self,
        f: usize,
        corners: bool,
    ) -> (usize, Result<Accumulated, AccumulateError>, Splatted) {
        let result = self.label_frame(f);
        let t = Instant::now();
        let splat = match (&result, self.scans.get(&f), self.poses.get(f)) {
            (Ok(a), Some(Ok(scan)), Some(pose)) => {
                let v = self.acc.params().temporal_voxel_m;
                Some(Splat::new(scan, pose, &a.result.labels, v, corners))
            }
            _ => None,
        };
        (f, result, splat.map(|s| (s, ms(t))))
    }

    /// Frame `f`'s labels `a` voted by the splats of its window's frames.
    fn temporal_frame(
        &self,
        f: usize,
        mut a: Accumulated,
        splats: &HashMap<usize, Splatted>,
    ) -> Accumulated {
        let Some(Some((own, ms_splat))) = splats.get(&f) else {
            return a;
        };
        let t = Instant::now();
        let p = self.acc.params();
        let others: Vec<&Splat> = (f.saturating_sub(p.scans)..=f + p.scans)
            .filter(|&j| j != f)
            .filter_map(|j| splats.get(&j)?.as_ref().map(|(s, _)| s))
            .collect();
        let (labels, st) = temporal::vote(&a.result.labels, own, &others, p.temporal_min_weight);
        set_labels(&mut a.result, labels);
        a.stats.temporal = st;
        a.stats.ms_temporal = ms_splat + ms(t);
        a.result.stats.ms_total += a.stats.ms_temporal;
        a
    }

    fn label_frame(&self, f: usize) -> Result<Accumulated, AccumulateError> {
        let (acc, needed, scans, poses) = (self.acc, self.needed, self.scans, self.poses);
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
}
