//! What labelling one scan returns: the labels, the mount used, the bin planes, counts and
//! timings.

use super::candidates::BinPlane;
use super::checks::Warning;
use super::mount::Mount;
use super::roughness::CellStats;
use serde::{Deserialize, Serialize};

/// Counts and timings of one labelled scan.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LabelStats {
    /// Points in the scan.
    pub points: usize,
    /// Points labelled road (40).
    pub road: usize,
    /// Points labelled ground that is not road (49).
    pub other_ground: usize,
    /// Points labelled not ground (99).
    pub not_ground: usize,
    /// Points labelled unknown (0): not finite, outside the range limits, in the ego box, or
    /// below the ground.
    pub unknown: usize,
    /// Coarse bins with points.
    pub bins_fitted: usize,
    /// Coarse bins whose plane passed the gates.
    pub bins_ground: usize,
    /// Fine cells grown as ground.
    pub ground_cells: usize,
    /// Fine cells grown as road.
    pub road_cells: usize,
    /// Fine cells on the road's border with a curb-sized step between road and ground.
    pub curb_cells: usize,
    /// Points left out of the ground as a wall's lowest points ([`super::walls`]).
    #[serde(default)]
    pub wall_points: usize,
    /// Road points beyond a gutter relabelled other ground ([`super::gutter`]).
    #[serde(default)]
    pub gutter_points: usize,
    /// Whether intensity was used.
    pub used_intensity: bool,
    /// Median scatter of the seed road's heights within a cell (about a plane through the
    /// cell), metres; None without a smoothness reference.
    #[serde(default)]
    pub seed_scatter_m: Option<f32>,
    /// Time spent levelling (including mount estimation), milliseconds.
    pub ms_preprocess: f64,
    /// Time spent on plane fits and gates, milliseconds.
    pub ms_planes: f64,
    /// Time spent on cells and ground growing, milliseconds.
    pub ms_ground: f64,
    /// Time spent on curbs and the road, milliseconds.
    pub ms_road: f64,
    /// Total time, milliseconds.
    pub ms_total: f64,
}

/// The labels of one scan, with the fitted model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelResult {
    /// One SemanticKITTI class id per input point, input order: 40, 49, 99 or 0.
    pub labels: Vec<u16>,
    /// The mount used (given or estimated).
    pub mount: Mount,
    /// The mount estimated from the scan, when one was (`mount.check` or `mount.estimate`).
    pub mount_estimate: Option<Mount>,
    /// Planes of the coarse bins that had points.
    pub planes: Vec<BinPlane>,
    /// Counts and timings.
    pub stats: LabelStats,
    /// The scan's self-check warnings ([`super::checks`]).
    pub warnings: Vec<Warning>,
}

/// Intermediate state of one labelled scan, for inspection.
#[derive(Debug, Clone)]
pub struct Inspection {
    /// Fine cell of each point (`u32::MAX`: none).
    pub cell: Vec<u32>,
    /// Levelled height of each point, metres.
    pub z: Vec<f32>,
    /// Statistics of each fine cell.
    pub cells: Vec<CellStats>,
    /// Cells grown as ground.
    pub ground: Vec<bool>,
    /// Seed cells of the road.
    pub seeds: Vec<bool>,
    /// Cells grown as road.
    pub road: Vec<bool>,
    /// Cells next to a curb-sized step.
    pub curb: Vec<bool>,
    /// The fitted road surface, when there is one.
    pub surface: Option<super::surface::Surface>,
}

impl Inspection {
    /// An inspection with nothing in it.
    pub fn empty() -> Self {
        Self {
            cell: Vec::new(),
            z: Vec::new(),
            cells: Vec::new(),
            ground: Vec::new(),
            seeds: Vec::new(),
            road: Vec::new(),
            curb: Vec::new(),
            surface: None,
        }
    }
}
