//! Labels from neighbouring scans: each scan of a drive is labelled with the help of the K
//! scans before and after it (`label --accumulate K`).
//!
//! For a scan (the *centre*), [`Accumulator::label_window`] runs four steps, one file each:
//! 1. [`free_space::RangeImage`]: the centre's nearest return per (azimuth, elevation) bin.
//! 2. [`window::gather`]: the neighbours' points brought into the centre's frame by the
//!    drive's poses and shifted vertically onto its ground ([`align`]), those nearer than `min_range_m` left out (the centre alone is dense
//!    there), and those in space the centre saw to be free left out as moving (a car that
//!    drove on: its points would smear over the road).
//! 3. The labeller on the accumulated cloud (the centre's points first, then the kept
//!    neighbour points), and, with `on_disagreement = "single"`, on the centre alone.
//! 4. [`vote::vote`]: each centre point at least `min_range_m` from the sensor takes the
//!    label of its `vote_neighbours` nearest labelled points within `vote_radius_m` in the
//!    accumulated cloud (itself among them; weight `1 - d / radius`) when the winner holds
//!    at least `min_agreement` of the weight; otherwise, by the documented rule
//!    [`OnDisagreement`], its own label in the accumulated labelling (the default), its
//!    single-scan label or unknown. Nearer points keep their label in
//!    the accumulated labelling.
//!
//! [`drive::label_drive`] runs this over a whole drive, loading each scan once per chunk
//! of frames and labelling the chunk's frames in parallel; then (`temporal_voxel_m > 0`)
//! each frame's labels are voted once more by the labels of the frames of its window in the
//! drive's frame ([`temporal`]), so that a place keeps its label from one scan to the next.

pub mod align;
pub mod drive;
pub mod floor;
pub mod free_space;
pub mod lattice;
pub mod params;
pub mod radix;
pub mod temporal;
pub mod vote;
pub mod window;

pub use drive::{label_drive, AccumulateError};
pub use params::{AccumulateParams, OnDisagreement};
pub use temporal::TemporalStats;
pub use vote::VoteStats;
pub use window::Neighbour;

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::label::points::Counts;
use crate::label::{LabelError, LabelResult, Labeller};
use crate::PointCloud;

/// Counts and timings of one accumulated scan.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AccumulateStats {
    /// Neighbouring scans brought in.
    pub neighbours: usize,
    /// Neighbouring scans of the drive left out (unreadable, or without a pose).
    pub neighbours_missing: usize,
    /// Neighbour points kept in the accumulated cloud.
    pub neighbour_points: usize,
    /// Neighbour points left out as moving.
    pub moving_left_out: usize,
    /// The plane `[a, b, c]` (`a + b x + c y`, metres) each neighbour brought in was shifted
    /// down by to lie on the scan's ground (`align_heights`; zeros: no shift).
    #[serde(default)]
    pub shift_planes: Vec<[f32; 3]>,
    /// Neighbouring scans left out because their ground lay apart from the scan's by more
    /// than the poses are trusted to (a `neighbour_apart` warning each).
    #[serde(default)]
    pub neighbours_apart: usize,
    /// The vote's counts.
    pub vote: VoteStats,
    /// The temporal vote's counts (zeros when it is off).
    #[serde(default)]
    pub temporal: TemporalStats,
    /// Time spent on the range image and gathering, milliseconds.
    pub ms_gather: f64,
    /// Time spent labelling (the accumulated cloud, and the scan alone), milliseconds.
    pub ms_label: f64,
    /// Time spent voting (tree and queries), milliseconds.
    pub ms_vote: f64,
    /// Time spent on the temporal vote (splatting the scan and voting it), milliseconds.
    #[serde(default)]
    pub ms_temporal: f64,
}

/// One accumulated scan: the scan's labels (one per point of the scan) with the labelling's
/// mount, planes and warnings, and the accumulation's counts.
#[derive(Debug, Clone)]
pub struct Accumulated {
    /// The result; `stats` counts the scan's own points, `ms_total` is the whole window.
    pub result: LabelResult,
    /// The accumulation's counts.
    pub stats: AccumulateStats,
}

/// The labeller with its `[accumulate]` params.
#[derive(Debug, Clone)]
pub struct Accumulator {
    labeller: Labeller,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Give `result` the scan's `labels` (one per point) and count them in its stats.
fn set_labels(result: &mut LabelResult, labels: Vec<u16>) {
    let c = Counts::of(&labels);
    result.stats.points = labels.len();
    (result.stats.road, result.stats.other_ground) = (c.road, c.other_ground);
    (result.stats.not_ground, result.stats.unknown) = (c.not_ground, c.unknown);
    result.labels = labels;
}

impl Accumulator {
    /// An accumulator labelling with `labeller` (its params' `accumulate` section applies).
    pub fn new(labeller: Labeller) -> Self {
        Self { labeller }
    }

    /// The `[accumulate]` params.
    pub fn params(&self) -> &AccumulateParams {
        &self.labeller.params().accumulate
    }

    /// The labeller.
    pub fn labeller(&self) -> &Labeller {
        &self.labeller
    }

    /// Label `scan` with the help of `neighbours` (each with the transform taking its
    /// points into the scan's frame).
    pub fn label_window(
        &self,
        scan: &PointCloud,
        neighbours: &[Neighbour<'_>],
    ) -> Result<Accumulated, LabelError> {
        let p = self.params();
        let t0 = Instant::now();
        let mount_h = self.labeller.params().mount.height_m;
        let image = free_space::RangeImage::new(scan, p, mount_h);
        let g = window::gather(scan, neighbours, &image, p);
        let ms_gather = ms(t0);
        let t1 = Instant::now();
        let mut acc = self
            .labeller
            .label_sources(&g.cloud, &g.sources, Some(&g.elevation))?;
        // The labels of points whose neighbours disagree (`window`: their own, no copy).
        let other = match p.on_disagreement {
            OnDisagreement::Single => Some(self.labeller.label(scan)?.labels),
            OnDisagreement::Unknown => Some(vec![crate::classes::UNKNOWN; scan.len()]),
            OnDisagreement::Window => None,
        };
        let fallback = other.as_deref().unwrap_or(&acc.labels[..g.own]);
        let ms_label = ms(t1);
        let t2 = Instant::now();
        let xyz = g.cloud.xyz_vec();
        let (labels, vote) = vote::vote(&xyz, &acc.labels, g.own, fallback, p);
        let ms_vote = ms(t2);
        set_labels(&mut acc, labels);
        acc.stats.ms_total = ms(t0);
        acc.warnings.extend(
            g.apart_m
                .iter()
                .map(|&m| crate::label::Warning::NeighbourApart { apart_m: m }),
        );
        Ok(Accumulated {
            result: acc,
            stats: AccumulateStats {
                neighbours: neighbours.len() - g.apart_m.len(),
                neighbours_missing: 0,
                neighbour_points: g.cloud.len() - g.own,
                moving_left_out: g.moving,
                shift_planes: g.shift_planes.clone(),
                neighbours_apart: g.apart_m.len(),
                vote,
                ms_gather,
                ms_label,
                ms_vote,
                ..Default::default()
            },
        })
    }
}
