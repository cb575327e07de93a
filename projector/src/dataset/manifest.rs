//! `manifest.json`: what a dataset holds.

use serde::{Deserialize, Serialize};

use crate::{FrameCounts, ProjectParams};

/// One frame seen by one camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    /// Frame name (the scan's file name without extension).
    pub frame: String,
    /// Camera name.
    pub camera: String,
    /// `<frame>_<camera>`: the file stem of every output of this sample.
    pub name: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The image, relative to the dataset folder (`images/<name>.png`).
    pub image: String,
    /// The road mask (`road/<name>.png`, 255 = road point).
    pub road: String,
    /// The all-points mask (`points/<name>.png`, 255 = any kept point).
    pub points: String,
    /// The dense road mask (`gt/<name>.png`, 255 = road), when the drive has one.
    pub gt: Option<String>,
    /// The overlay picture (`overlay/<name>.png`).
    pub overlay: String,
    /// `train` or `val` (the split rule of [`super::DatasetOptions::val_every`]).
    pub split: String,
    /// Whether the `--format evocargo` files were written for this sample.
    pub evocargo: bool,
    /// Neighbouring scans on either side whose labelled ground was projected with the scan
    /// (K of `project --accumulate K`; 0: the scan alone).
    #[serde(default)]
    pub accumulated: usize,
    /// With `accumulated`: the range from the scan's sensor from which on the neighbours'
    /// points came along, metres ([`super::Neighbours::min_range_m`]).
    #[serde(default)]
    pub accumulated_from_m: f32,
    /// Projection statistics.
    pub counts: FrameCounts,
    /// With a dense mask: how many of the kept road points fell on a road pixel of it (the
    /// agreement of lidar labels and 2D ground truth; compare with `counts.road_points`).
    #[serde(default)]
    pub road_points_on_gt: Option<usize>,
}

/// A frame that failed, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailedFrame {
    /// Frame name.
    pub frame: String,
    /// The error message.
    pub error: String,
}

/// The whole `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Layout version (1).
    pub version: u32,
    /// The drive folder the dataset was made from.
    pub drive: String,
    /// The labels folder, if any.
    pub labels: Option<String>,
    /// The calibration file or folder.
    pub calib: String,
    /// Cameras projected into.
    pub cameras: Vec<String>,
    /// Whether the evocargo layout was written too.
    pub evocargo: bool,
    /// The validation split rule: every `val_every`-th frame (0 = none).
    pub val_every: usize,
    /// The projection parameters used.
    pub params: ProjectParams,
    /// One record per (frame, camera) written, sorted by name.
    pub samples: Vec<SampleRecord>,
    /// Frames that failed.
    pub failed: Vec<FailedFrame>,
    /// Sum of the counts over all samples.
    pub totals: FrameCounts,
    /// Over the samples with a dense mask: (kept road points on gt road, kept road points).
    pub gt_agreement: Option<(usize, usize)>,
}

impl Manifest {
    /// The manifest of the whole drive from the manifests of disjoint parts of its frames (the
    /// shards of `roadlabel project --shard`), in frame order: the first part's settings, every
    /// sample sorted by name, the failures in part order, totals recomputed. `None` for no part.
    /// The parts' settings are the caller's to compare ([`Self::settings`]).
    pub fn merged(parts: &[Manifest]) -> Option<Manifest> {
        let first = parts.first()?;
        let mut samples: Vec<SampleRecord> = parts
            .iter()
            .flat_map(|p| p.samples.iter().cloned())
            .collect();
        samples.sort_by(|a, b| a.name.cmp(&b.name));
        Some(Manifest {
            totals: total(&samples),
            gt_agreement: gt_agreement(&samples),
            samples,
            failed: parts
                .iter()
                .flat_map(|p| p.failed.iter().cloned())
                .collect(),
            ..first.clone()
        })
    }

    /// The manifest without its samples, failures and totals: what every part of one dataset
    /// must share.
    pub fn settings(&self) -> Manifest {
        Manifest {
            samples: vec![],
            failed: vec![],
            totals: FrameCounts::default(),
            gt_agreement: None,
            ..self.clone()
        }
    }
}

/// Sum of counts.
pub fn total(samples: &[SampleRecord]) -> FrameCounts {
    let mut t = FrameCounts::default();
    for s in samples {
        let c = &s.counts;
        t.points += c.points;
        t.neighbour_points += c.neighbour_points;
        t.neighbours_missing += c.neighbours_missing;
        t.in_front += c.in_front;
        t.in_image += c.in_image;
        t.occluded += c.occluded;
        t.unknown_skipped += c.unknown_skipped;
        t.kept += c.kept;
        t.road_points += c.road_points;
        t.road_pixels += c.road_pixels;
        t.point_pixels += c.point_pixels;
    }
    t
}

/// Sum of `(road_points_on_gt, road_points)` over the samples with a dense mask.
pub fn gt_agreement(samples: &[SampleRecord]) -> Option<(usize, usize)> {
    let with: Vec<_> = samples
        .iter()
        .filter_map(|s| s.road_points_on_gt.map(|g| (g, s.counts.road_points)))
        .collect();
    (!with.is_empty()).then(|| with.iter().fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1)))
}
