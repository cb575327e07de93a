//! A whole drive, accumulated: frames in chunks, each scan of a chunk (and of the K frames
//! around it) loaded once, the chunk's frames labelled in parallel (rayon), then voted by
//! the frames of their windows (the temporal vote).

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
/// windows and counted in their `neighbours_missing`. `stop()` is asked before each chunk;
/// the frames of `todo` not started because it said so are returned.
///
/// With the temporal vote on, each frame's window is labelled once: the K frames after a
/// chunk (labelled for its vote) and the chunk's last K (voting in the next chunk) are carried
/// over to the next chunk, and frames within K of `todo` that are not in it are labelled for
/// their votes.
pub fn label_drive<L, S, P>(
    acc: &Accumulator,
    todo: &[usize],
    available: &[usize],
    poses: &[Isometry3<f64>],
    load: L,
    sink: S,
    stop: P,
) -> usize
where
    L: Fn(usize) -> Result<PointCloud, String> + Sync,
    S: Fn(usize, Result<Accumulated, AccumulateError>) + Sync,
    P: Fn() -> bool,
{
    let p = acc.params();
    let k = p.scans;
    let temporal = k > 0 && p.temporal_voxel_m > 0.0;
    let mut carried: HashMap<usize, Labelled> = HashMap::new();
    for (c, chunk) in todo.chunks(CHUNK).enumerate() {
        if stop() {
            return todo.len() - c * CHUNK;
        }
        let (first, last) = (chunk[0], chunk[chunk.len() - 1]);
        let around = |lo: usize, hi: usize, r: usize| -> Vec<usize> {
            let range = lo.saturating_sub(r)..=hi + r;
            available
                .iter()
                .copied()
                .filter(|f| range.contains(f))
                .collect()
        };
        if !temporal {
            let d = Drive::load(acc, around(first, last, k), &load, poses);
            chunk.par_iter().for_each(|&f| sink(f, d.label_frame(f)));
            continue;
        }
        carried.retain(|&f, _| f + k >= first);
        let fresh: Vec<usize> = around(first, last, k)
            .into_iter()
            .filter(|f| !carried.contains_key(f))
            .collect();
        if let (Some(&lo), Some(&hi)) = (fresh.first(), fresh.last()) {
            let d = Drive::load(acc, around(lo, hi, k), &load, poses);
            let labelled: Vec<_> = fresh
                .par_iter()
                .map(|&f| d.label_and_splat(f, todo.binary_search(&f).is_ok()))
                .collect();
            carried.extend(labelled);
        }
        let own: Vec<_> = chunk
            .iter()
            .map(|&f| {
                let r = carried.get_mut(&f).and_then(|l| l.result.take());
                (f, r.unwrap_or_else(|| Err(no_scan(f))))
            })
            .collect();
        own.into_par_iter().for_each(|(f, r)| {
            sink(f, r.map(|a| temporal_frame(acc, f, a, &carried)));
        });
    }
    0
}

fn no_scan(frame: usize) -> AccumulateError {
    AccumulateError::Load {
        frame,
        message: "no scan for this frame".into(),
    }
}

/// A frame labelled with its window (the result kept only for a frame of `todo`, until it is
/// voted) and its splat on the temporal lattice (none when the labelling failed) with the
/// time the splat took, milliseconds.
struct Labelled {
    result: Option<Result<Accumulated, AccumulateError>>,
    splat: Option<(Splat, f64)>,
}

/// Frame `f`'s labels `a` voted by the splats of its window's frames in `labelled`.
fn temporal_frame(
    acc: &Accumulator,
    f: usize,
    mut a: Accumulated,
    labelled: &HashMap<usize, Labelled>,
) -> Accumulated {
    let splat = |j: usize| labelled.get(&j).and_then(|l| l.splat.as_ref());
    let Some((own, ms_splat)) = splat(f) else {
        return a;
    };
    let t = Instant::now();
    let p = acc.params();
    let others: Vec<&Splat> = (f.saturating_sub(p.scans)..=f + p.scans)
        .filter(|&j| j != f)
        .filter_map(|j| splat(j).map(|(s, _)| s))
        .collect();
    let (labels, st) = temporal::vote(&a.result.labels, own, &others, p.temporal_min_weight);
    set_labels(&mut a.result, labels);
    a.stats.temporal = st;
    a.stats.ms_temporal = ms_splat + ms(t);
    a.result.stats.ms_total += a.stats.ms_temporal;
    a
}

/// The scans of a chunk (and around it) with the drive's poses.
struct Drive<'a> {
    acc: &'a Accumulator,
    needed: Vec<usize>,
    scans: HashMap<usize, Result<PointCloud, String>>,
    poses: &'a [Isometry3<f64>],
}

impl<'a> Drive<'a> {
    /// The scans of the frames `needed` read by `load`, in parallel.
    fn load<L>(
        acc: &'a Accumulator,
        needed: Vec<usize>,
        load: &L,
        poses: &'a [Isometry3<f64>],
    ) -> Self
    where
        L: Fn(usize) -> Result<PointCloud, String> + Sync,
    {
        let scans = needed.par_iter().map(|&f| (f, load(f))).collect();
        Self {
            acc,
            needed,
            scans,
            poses,
        }
    }

    /// Frame `f` labelled with its window and splatted (`own`: for its own vote, and then
    /// its result is kept).
    fn label_and_splat(&self, f: usize, own: bool) -> (usize, Labelled) {
        let result = self.label_frame(f);
        let t = Instant::now();
        let splat = match (&result, self.scans.get(&f), self.poses.get(f)) {
            (Ok(a), Some(Ok(scan)), Some(pose)) => {
                let v = self.acc.params().temporal_voxel_m;
                Some(Splat::new(scan, pose, &a.result.labels, v, own))
            }
            _ => None,
        };
        let splat = splat.map(|s| (s, ms(t)));
        let result = own.then_some(result);
        (f, Labelled { result, splat })
    }

    fn label_frame(&self, f: usize) -> Result<Accumulated, AccumulateError> {
        let (acc, needed, scans, poses) = (self.acc, &self.needed, &self.scans, self.poses);
        let k = acc.params().scans;
        let centre = match scans.get(&f) {
            Some(Ok(c)) => c,
            Some(Err(m)) => {
                return Err(AccumulateError::Load {
                    frame: f,
                    message: m.clone(),
                })
            }
            None => return Err(no_scan(f)),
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
