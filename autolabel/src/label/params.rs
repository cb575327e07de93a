//! Parameters of the road labeller: one struct per step, each `Serialize + Deserialize +
//! Default` with `#[serde(default)]`, so a TOML file names only what it overrides.
//!
//! Defaults are those of the KITTI Velodyne HDL-64E preset (`hdl-64e`). Frames: "sensor
//! frame" is the scan's own (x forward, y left, z up); "levelled frame" is the sensor frame
//! rotated so that the (given or estimated) ground normal is +z, with the origin moved down
//! to the ground, so a levelled z is a height above the expected ground plane.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why parameters or an input cloud were refused.
#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    /// A parameter is out of range or inconsistent with another.
    #[error("invalid label parameter `{field}` = {value}: {why}")]
    InvalidParam {
        /// Dotted name of the field, e.g. `zones.sectors`.
        field: &'static str,
        /// The offending value, printed.
        value: String,
        /// What is required.
        why: &'static str,
    },
    /// A params TOML file could not be read or parsed.
    #[error("cannot load label parameters from {path}: {why}")]
    Config {
        /// The file.
        path: String,
        /// The reader's or parser's message.
        why: String,
    },
    /// The cloud's fields have different lengths.
    #[error("inconsistent point cloud: {0}")]
    BadCloud(String),
    /// An unknown sensor preset name.
    #[error("unknown sensor preset `{0}` (known: hdl-64e, vlp-16, vlp-32c, os1-64, os1-128, rs-helios-32, pandar64, hdl-32e)")]
    UnknownPreset(String),
}

/// Preprocessing: which points are considered at all. Points outside get label 0 (unknown).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PreprocessParams {
    /// Smallest horizontal range kept, metres (sensor frame, `hypot(x, y)`), but for ground
    /// beside the ego box (`near_ground_m`). Default 2.7. The zones and cells are laid out
    /// from `zones.inner_m` whatever this is. At 1 m on KITTI object frame 000003 the car's
    /// own returns beside the ego box entered the first cells and 17 % of the road was lost
    /// (`docs/protocol.md`), so the default stays; a sensor mounted low (1.2-1.5 m up, its
    /// lowest beam meeting the ground at 2.4-3.2 m) keeps its nearer ground by
    /// `near_ground_m`, which keeps only what lies on the road plane.
    pub min_range_m: f32,
    /// Largest horizontal range kept, metres. Default 80.
    pub max_range_m: f32,
    /// Ego-vehicle box, sensor frame: points with `|x| < ego_half_length_m` and
    /// `|y| < ego_half_width_m` are the vehicle itself. Metres; default 2.5.
    pub ego_half_length_m: f32,
    /// Half width of the ego box, metres. Default 1.2.
    pub ego_half_width_m: f32,
    /// Nearer than `min_range_m` (outside the ego box), a point is kept where it lies less
    /// than this above the road plane of the mount: the ground beside the vehicle that a
    /// low-mounted sensor's lowest beams reach (1.2-1.5 m up, they meet the ground at 2.4-3.2
    /// m); the vehicle's own returns there (mirrors, panels) stand higher. Metres; 0 keeps
    /// nothing nearer than `min_range_m`. Default 0.25 (set before any run, not tuned: a
    /// curb's top and a mount a few centimetres off stay under it, a car's sill does not).
    pub near_ground_m: f32,
}

impl PreprocessParams {
    /// The nearest horizontal range a kept point can lie at, metres: the range cut, or with
    /// `near_ground_m` the ego box's side.
    pub fn nearest_m(&self) -> f32 {
        if self.near_ground_m > 0.0 {
            self.min_range_m.min(self.ego_half_width_m)
        } else {
            self.min_range_m
        }
    }
}

impl Default for PreprocessParams {
    fn default() -> Self {
        Self {
            min_range_m: 2.7,
            max_range_m: 80.0,
            ego_half_length_m: 2.5,
            ego_half_width_m: 1.2,
            near_ground_m: 0.25,
        }
    }
}

/// Sensor mount: height above the road and tilt, given or estimated from the scan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MountParams {
    /// Always level with the mount estimated from the scan (true), or use the values below
    /// as a prior that `check` verifies (false). Default false.
    pub estimate: bool,
    /// Estimate the mount from every scan and compare it with the values below (the
    /// prior): where the height differs by more than `max_height_diff_m` or the road normal
    /// by more than `max_tilt_diff_deg`, the estimate levels the scan and the scan carries
    /// the warning `mount_disagrees`. Default true.
    pub check: bool,
    /// See `check`, metres. Default 0.15 (the labeller tolerates a mount 0.3 m off on
    /// flat ground; the estimator's scatter on a road is a few centimetres).
    pub max_height_diff_m: f32,
    /// See `check`, degrees. Default 3: above the tilt that the road's own grade and camber
    /// within the estimation band give (grade changes up to 4 % and 2 % camber, 2.6 deg).
    pub max_tilt_diff_deg: f32,
    /// Sensor height above the road, metres. Default 1.73 (KITTI).
    pub height_m: f32,
    /// Sensor roll (rotation about x, right-hand), degrees. Default 0.
    pub roll_deg: f32,
    /// Sensor pitch (rotation about y, right-hand), degrees. Default 0.
    pub pitch_deg: f32,
    /// Estimation: innermost horizontal range of the points used, metres. Default 3.
    pub est_min_range_m: f32,
    /// Estimation: outermost horizontal range of the points used, metres. Default 20.
    pub est_max_range_m: f32,
    /// Estimation: RANSAC inlier distance, metres. Default 0.08.
    pub est_inlier_m: f32,
    /// Estimation: the plane is refitted to the points within this distance of the sensor's
    /// x axis (the vehicle's lane and the road beside it, not the verges, ditches and banks
    /// around), metres; 0 keeps the plane through the whole band. Default 2.5 (chosen on the
    /// simulated tuning seeds: 1.25 / 2.5 / 3.5 m gave 25 / 26 / 24 rows at or above 93 road
    /// F1, 23 without the refit; a road whose far half falls away faster than the growth
    /// follows is levelled better by the wider corridor).
    pub est_lane_half_m: f32,
    /// Estimation: largest tilt accepted, degrees. Default 20.
    pub est_max_tilt_deg: f32,
    /// Estimation: RANSAC iterations. Default 200.
    pub est_iterations: u32,
    /// Seed of the estimation's RANSAC. Default 7.
    pub seed: u64,
}

impl Default for MountParams {
    fn default() -> Self {
        Self {
            estimate: false,
            check: true,
            max_height_diff_m: 0.15,
            max_tilt_diff_deg: 3.0,
            height_m: 1.73,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            est_min_range_m: 3.0,
            est_max_range_m: 20.0,
            est_inlier_m: 0.08,
            est_lane_half_m: 2.5,
            est_max_tilt_deg: 20.0,
            est_iterations: 200,
            seed: 7,
        }
    }
}

/// One concentric zone of the coarse plane-fitting grid (Patchwork's concentric zone model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Zone {
    /// Outer horizontal range of the zone, metres (the inner is the previous zone's outer,
    /// or for the first `zones.inner_m`, or `preprocess.min_range_m` where that is farther).
    pub outer_m: f32,
    /// Number of radial rings of the zone.
    pub rings: u32,
    /// Number of azimuth sectors of the zone.
    pub sectors: u32,
}

/// Partition around the sensor: coarse zones for plane fits and a fine polar grid for
/// region growing, curbs and roughness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZoneParams {
    /// Coarse zones, inner to outer; the last `outer_m` should reach `preprocess.max_range_m`.
    /// Default: Patchwork++'s HDL-64E zones (2.7-12.4-22-41.4-80 m; 2/4/4/4 rings;
    /// 16/32/54/32 sectors).
    pub zones: Vec<Zone>,
    /// Azimuth sectors of the fine grid (over 360 degrees). Default 360.
    pub fine_sectors: u32,
    /// Angular spacing of the sensor's rings near the ground, degrees; sets the radial size of
    /// fine cells (`r^2 / h * spacing * ring_factor`) so each cell sees a ring. Default 0.42.
    pub ring_spacing_deg: f32,
    /// Elevations of the sensor's beams, degrees (any order), for sensors whose rings are
    /// not evenly spaced (VLP-32C, Pandar64: dense near the horizon, several degrees apart
    /// below it): the fine cells' radial size then follows the gap between the beams that
    /// meet the ground at each range, and `ring_spacing_deg` is unused. Default empty.
    pub beam_elevations_deg: Vec<f32>,
    /// Multiplier of the ring spacing for the fine cells' radial size. Default 1.2.
    pub ring_factor: f32,
    /// Smallest radial size of a fine cell, metres. Default 0.2.
    pub min_cell_m: f32,
    /// Largest radial size of a fine cell, metres. Default 4.
    pub max_cell_m: f32,
    /// Where the coarse zones and the fine cells are laid out from, metres: the first
    /// zone's rings and every fine cell's edge are measured from here (or from
    /// `preprocess.min_range_m` where that is farther), so that the range cut does not move
    /// them. Points nearer (down to the range cut) join the first zone's first ring, and the
    /// fine grid goes on inward in cells of `min_cell_m`. Default 2.7 (Patchwork++'s zones).
    pub inner_m: f32,
}

impl ZoneParams {
    /// The radius the zones and cells are laid out from (see `inner_m`), metres.
    pub fn anchor_m(&self, min_range_m: f32) -> f32 {
        self.inner_m.max(min_range_m)
    }
}

impl Default for ZoneParams {
    fn default() -> Self {
        Self {
            zones: vec![
                Zone {
                    outer_m: 12.3625,
                    rings: 2,
                    sectors: 16,
                },
                Zone {
                    outer_m: 22.025,
                    rings: 4,
                    sectors: 32,
                },
                Zone {
                    outer_m: 41.35,
                    rings: 4,
                    sectors: 54,
                },
                Zone {
                    outer_m: 80.0,
                    rings: 4,
                    sectors: 32,
                },
            ],
            fine_sectors: 360,
            ring_spacing_deg: 0.42,
            beam_elevations_deg: Vec::new(),
            ring_factor: 1.2,
            min_cell_m: 0.2,
            max_cell_m: 4.0,
            inner_m: 2.7,
        }
    }
}

/// Per-bin robust plane fit: lowest-point seeds, RANSAC, PCA refinement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlaneParams {
    /// Number of lowest points averaged for the seed height. Default 20.
    pub lowest_points: u32,
    /// Seeds are points below the lowest-points mean plus this, metres. Default 0.2.
    pub seed_margin_m: f32,
    /// Points lower than the expected ground by more than this are ignored as below-ground
    /// noise (reflections), metres. Default 0.6.
    pub below_ground_m: f32,
    /// Distance of a point to a bin's plane for it to be an inlier, metres. Default 0.15.
    pub inlier_m: f32,
    /// RANSAC iterations per bin. Default 16.
    pub ransac_iterations: u32,
    /// PCA refinement iterations after RANSAC. Default 1.
    pub pca_iterations: u32,
    /// Seed of the per-bin RANSAC (each bin derives its own stream). Default 1.
    pub seed: u64,
}

impl Default for PlaneParams {
    fn default() -> Self {
        Self {
            lowest_points: 20,
            seed_margin_m: 0.2,
            below_ground_m: 0.6,
            inlier_m: 0.15,
            ransac_iterations: 16,
            pca_iterations: 1,
            seed: 1,
        }
    }
}

/// Gates a bin's plane must pass to be ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GateParams {
    /// Largest angle between the plane normal and the levelled vertical, degrees. Default 25.
    pub max_tilt_deg: f32,
    /// Largest |height| of the plane at the bin centre above/below the expected ground,
    /// metres, at range 0. Default 0.4.
    pub max_elevation_m: f32,
    /// Added to `max_elevation_m` per metre of range (slopes far away), metres/metre.
    /// Default 0.03.
    pub elevation_per_m: f32,
    /// Largest standard deviation of inliers along the normal, metres. Default 0.06.
    pub max_flatness_m: f32,
    /// Fewest inliers for a bin plane. Default 6.
    pub min_inliers: u32,
}

impl Default for GateParams {
    fn default() -> Self {
        Self {
            max_tilt_deg: 25.0,
            max_elevation_m: 0.4,
            elevation_per_m: 0.03,
            max_flatness_m: 0.06,
            min_inliers: 6,
        }
    }
}

/// Region growing of the ground over the fine grid, from confident ground near the vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GrowParams {
    /// Seed cells lie within this horizontal range, metres. Default 8.
    pub seed_range_m: f32,
    /// ... or farther, up to this range, while the seeds hold fewer than `min_seed_points`
    /// ground points (sparse sensors, high mounts), metres. Default 20.
    pub seed_max_range_m: f32,
    /// See `seed_max_range_m`, points. Default 200.
    pub min_seed_points: u32,
    /// Seed cells' ground height within this of the expected ground, metres. Default 0.25.
    pub seed_height_m: f32,
    /// Largest height step between neighbouring ground cells, metres, plus the slope term.
    /// Default 0.3.
    pub max_step_m: f32,
    /// Largest ground slope crossed between cells, as rise over run. Default 0.2.
    pub max_slope: f32,
    /// Empty cells crossed in a row while growing (occlusion shadows). Default 3.
    pub max_gap_cells: u32,
    /// ... or, where more, this many times the distance between consecutive rings on flat
    /// ground there (far out the rings lie several of the largest cells apart; `zones.max_cell_m`),
    /// ring gaps; 0: `max_gap_cells` alone. Default 1.
    pub gap_rings: f32,
    /// A point is ground when it is at most this above its cell's ground height, metres.
    /// Default 0.15.
    pub point_above_m: f32,
    /// In a cell that also holds a point more than `obstacle_height_m` above its ground (a
    /// wall, a car's side, a trunk), a point is ground only up to this above the cell's
    /// ground height, metres. Default 0.09.
    pub obstacle_point_above_m: f32,
    /// Height above a cell's ground of the points that make it an obstacle cell, metres.
    /// Default 0.5.
    pub obstacle_height_m: f32,
    /// In a rough cell (see `roughness.max_std_m`) without an obstacle, the band above the
    /// cell's ground is `point_above_m` plus this many times the cell's height spread.
    /// Default 1.
    pub rough_spread_factor: f32,
    /// ... and at least this far below it is still ground (farther is below-ground noise and
    /// unknown), metres. Default 0.5.
    pub point_below_m: f32,
}

impl Default for GrowParams {
    fn default() -> Self {
        Self {
            seed_range_m: 8.0,
            seed_max_range_m: 20.0,
            min_seed_points: 200,
            seed_height_m: 0.25,
            max_step_m: 0.3,
            max_slope: 0.2,
            max_gap_cells: 3,
            gap_rings: 1.0,
            point_above_m: 0.15,
            obstacle_point_above_m: 0.09,
            obstacle_height_m: 0.5,
            rough_spread_factor: 1.0,
            point_below_m: 0.5,
        }
    }
}

/// Curbs: height steps between the road and what borders it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurbParams {
    /// Smallest height step that is a curb, metres. Default 0.06.
    pub min_step_m: f32,
    /// Largest height step that is a curb (more is an obstacle), metres. Default 0.3.
    pub max_step_m: f32,
}

impl Default for CurbParams {
    fn default() -> Self {
        Self {
            min_step_m: 0.06,
            max_step_m: 0.3,
        }
    }
}

/// Most `road.max_gap_cells` (the growth's queue counts crossed cells in 7 bits, the eighth
/// marks a path across a lane marking).
pub const MAX_ROAD_GAP_CELLS: u32 = 126;

/// Road growth: from the vehicle's own lane over smooth ground that climbs no faster than a
/// road does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoadParams {
    /// Road cells start within this horizontal range of the sensor, metres. Default 6.
    pub seed_range_m: f32,
    /// ... or farther ahead and behind, up to this range, while the seed strip holds fewer
    /// than `min_seed_points` ground points (a sparse sensor's first ring), and farther on
    /// one side alone while that half of the strip holds fewer than half of them (a first
    /// ring ahead beyond a steep descent), metres. Default 15.
    pub seed_max_range_m: f32,
    /// See `seed_max_range_m`, points. Default 100.
    pub min_seed_points: u32,
    /// ... and within this lateral offset of the vehicle's axis (its own lane), metres. Default 2.
    pub seed_lateral_m: f32,
    /// ... and connected, without a climb no road makes, to the seed strip's cells within
    /// this lateral offset of the vehicle's axis: the ground the vehicle stands on (a car is
    /// 1.6-2.0 m wide, so its wheels lie within about 1 m of its axis), never a sidewalk
    /// beyond a curb ([`super::seeds`]). Metres; default 1 (from the vehicle's width, not
    /// tuned); `seed_lateral_m` or more: the whole strip.
    pub seed_core_m: f32,
    /// Road points lie at most this above the neighbouring road height, metres. Default 0.03.
    pub point_above_m: f32,
    /// Fastest rise of the road followed while growing it, rise over run (grades, camber).
    /// Default 0.03.
    pub max_rise: f32,
    /// A road cell lies at most this above the road's reference height, metres. Default 0.015.
    pub rise_tol_m: f32,
    /// Fastest rise followed along the vehicle's own track ([`super::track`]: within
    /// `seed_core_m` of its axis and `track_reach_m` ahead or behind), from ring to ring
    /// of one sector, where the track's other side rises alike, rise over run; elsewhere
    /// `max_rise` (and the surface's bounds) hold. Dips and speed ramps run across the whole
    /// road and its slope changes along it, while the track has no kerb beside it: past a
    /// dip the growth otherwise stopped at its climb across the whole road (simulated tuning
    /// seed 103, every family and sensor: 10-15 m road recall 35-58 %). Default 0.12: the
    /// steepest dips and ramps of the simulated roads (height x pi / length: 0.3 m over 8 m);
    /// on the tuning seeds 0.08 / 0.12 / 0.16 give road F1 91.9 / 92.0 / 92.0 and 3 / 2 / 2
    /// rows below 90 (docs/protocol.md). The allowance runs over the whole step from
    /// ring to ring (off the track over at most 1 m): with 1 m, a VLP-32C's rings 2.5-3 m
    /// apart in a dip stopped the growth at its climb (tuning seeds: urban VLP-32C without
    /// intensity road F1 88.8 -> 90.0). 0: `max_rise`.
    pub lane_rise: f32,
    /// How far ahead and behind the vehicle's track reaches (`lane_rise`,
    /// [`super::track`]), metres. Default 15, the seed strip's reach (`seed_max_range_m`'s
    /// default; the track reached that far before it had a parameter of its own). Farther,
    /// a road's grade change (a crest, the climb out of a sag) is followed ring to ring, but
    /// a road turning at a junction puts its kerb across the straight track, where both of
    /// the track's sides rise alike: on the simulated tuning seeds 25 / 30 / 40 m raised
    /// pooled road F1 92.45 -> 92.5 (urban VLP-32C without intensity 90.0 -> 90.2 / 90.7 /
    /// 90.9), while on development seeds 105-114 30 m let sidewalks in without intensity
    /// (urban HDL-64E 3.1 -> 4.3 % of the sidewalk labelled road, all rows 5.1 -> 5.8 %).
    pub track_reach_m: f32,
    /// Empty cells the road growth crosses in a row (between far rings, in shadows), at most
    /// 126. Default 3.
    pub max_gap_cells: u32,
    /// The second growth crosses a cell that is only too bright, entered from the next ring
    /// in the same sector (radially) within 30 degrees of the axis, like an empty cell: one
    /// beam's ring that reads brighter across the whole lane is a beam's gain, not a surface
    /// border (a border runs along the road and is met from the side; without the cone the
    /// SemanticKITTI check's road precision fell 96.2 -> 89.8). The crossed cell is not
    /// road. Default true.
    pub cross_bright_rings: bool,
    /// The second growth crosses a cell that is only too bright, like an empty cell, when its
    /// centre lies at most this far from the road cell whose references it carries: a lane
    /// marking (10-15 cm wide, a double centre line about 35 cm) reads brighter than the
    /// asphalt on both of its sides, so the road beyond an edge line (the 0.2-0.5 m to the
    /// pavement's edge, a shoulder) and between dashes is reached. A cell entered across it is
    /// road only where its mean reading is no higher than the road's where the growth left
    /// the road: a verge or a sidewalk behind the marking reads brighter (judged with the
    /// usual tolerance instead, a sidewalk cell whose noise passed let the growth onto the
    /// sidewalk: development seeds 115-124 with intensity, sidewalk labelled road 3.6 -> 4.7
    /// %). Runs of bright cells between road cells along a ring, spanning at most this,
    /// become road (a marking is road). Metres; 0: none crossed. Default 0.4 (from marking
    /// widths, not tuned).
    pub marking_m: f32,
    /// Points of a ground cell next to a road cell take the road's height (and can be road)
    /// only within this horizontal distance of the road cell, metres; 0: the whole cell. The
    /// road's edge crosses cells, but a large far cell (several metres on a sparse sensor) is
    /// not road across its whole extent because its neighbour is. Default 0.5 (set before any
    /// run, not tuned: about the fine cells' size near the sensor, where this changes little).
    pub edge_reach_m: f32,
    /// Beyond this horizontal range, ground outside the road that is smooth, not raised and
    /// not a curb is unknown (0), not other ground: the road growth's reach is no evidence
    /// there (a 64-beam sensor's rings lie more than 4 m apart beyond it). Metres; default 50.
    pub confident_range_m: f32,
    /// ... but only up to this far beyond the farthest road cell in its direction (within 2
    /// fine sectors): farther it is terrain beside the road, not the road's unreached
    /// continuation, and other ground. Metres; default 20.
    pub unknown_beyond_m: f32,
}

impl Default for RoadParams {
    fn default() -> Self {
        Self {
            seed_range_m: 6.0,
            seed_max_range_m: 15.0,
            min_seed_points: 100,
            seed_lateral_m: 2.0,
            seed_core_m: 1.0,
            point_above_m: 0.03,
            max_rise: 0.03,
            rise_tol_m: 0.015,
            lane_rise: 0.12,
            track_reach_m: 15.0,
            max_gap_cells: 3,
            cross_bright_rings: true,
            marking_m: 0.4,
            edge_reach_m: 0.5,
            confident_range_m: 50.0,
            unknown_beyond_m: 20.0,
        }
    }
}

/// The road surface fitted from below to the first road growth ([`super::surface`]); the
/// road is grown again relative to it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceParams {
    /// Road cells lie at most this above the fitted road surface, metres, beyond the climb
    /// over it that the growth follows where its cells' rings show one (ahead and behind, with
    /// intensity: `curbs::Bounds::climb_seen`); 0 turns the surface off. Default 0.07.
    pub above_m: f32,
    /// ... and at most this below it, metres. Default 0.15.
    pub below_m: f32,
    /// Cells more than this above the current fit leave the surface fit's next round (what
    /// stands above the road is not road), metres. Default 0.07 (0.03 and 0.02 lift the
    /// simulated tuning seeds' pooled road F1 76.5 -> 78.2 / 78.3, but on the SemanticKITTI
    /// check road recall falls 94.0 -> 56.4 / 51.2: real asphalt lies farther from any smooth
    /// fit than the simulator's).
    pub fit_above_m: f32,
    /// Reweighting rounds of the surface fit. Default 6.
    pub iterations: u32,
    /// Fastest rise followed by the second road growth, relative to the surface, rise
    /// over run, where intensity bounds the road too: the surface's own error, not a road
    /// grade (the surface has the grades and camber). Default 0.03.
    pub max_rise: f32,
    /// The same where the road has no intensity cue (x, y, z only): then the height is the
    /// only bound of a sidewalk behind a low (3-8 cm) kerb. Default 0 (chosen on simulated
    /// tuning seeds 100-102 with 3-8 cm kerbs: sidewalk labelled road 94.5 / 45.5 / 95.2 %
    /// -> 10.2 / 4.8 / 3.5 %; with 8-25 cm kerbs road recall 96.3 -> 90.6 %).
    pub max_rise_without_intensity: f32,
    /// Knot spacing of the surface's longitudinal profile (grade changes within the scan,
    /// such as the road climbing out of a sag ahead; see [`super::surface::fit`]),
    /// metres; 0 fits the quadratic alone. Default 10 (on SemanticKITTI 00 frames 0-2: road
    /// precision 93.34 -> 93.71, F1 94.28 -> 94.49; 5 m: F1 94.02, 15 m: 94.33).
    pub profile_m: f32,
    /// Knot spacing of the surface's lateral profile, held concave (a crowned road: both
    /// halves slope away from the centre line, which a quadratic does not follow across
    /// several lanes, and the road beyond the crown then lies under the fit; see
    /// [`super::surface::fit`]), metres; 0: none. Used only with the longitudinal profile
    /// (`profile_m > 0`). Default 4 (chosen on the simulated tuning seeds 100-104, every
    /// family x sensor x intensity, 400 scans: pooled road F1 72.2 (none) -> 76.4 / 76.5 /
    /// 76.5 for 3 / 4 / 6 m, sidewalk labelled road 14.0 -> 14.4 / 14.2 / 14.2 %; without
    /// intensity 65.4 -> 74.1; unconstrained, 2 m: 71.6 and 20.4 %).
    pub lateral_m: f32,
    /// Times the surface is fitted again after the second growth, each time to the first
    /// growth's road plus every cell of the vehicle's lane strip (`road.seed_lateral_m` of
    /// its axis, where no sidewalk lies) that a later growth reached, and the road grown
    /// again under it; only while a growth reaches along the strip beyond the cells the
    /// surface was fitted to (a road climbing out of a sag or over a crest beyond the first
    /// fit; see [`super::lane_refit`]). Count; 0 turns it off. Default 3 (chosen on the
    /// simulated tuning seeds 100-104: pooled road F1 91.1 -> 91.2 / 91.2 for 3 / 8,
    /// urban VLP-32C with intensity 84.4 -> 89.6 / 90.0; the refit to every road cell of the
    /// second growth, tried before, let sidewalks in: docs/protocol.md).
    pub refits: u32,
}

impl Default for SurfaceParams {
    fn default() -> Self {
        Self {
            above_m: 0.07,
            below_m: 0.15,
            fit_above_m: 0.07,
            iterations: 6,
            max_rise: 0.03,
            max_rise_without_intensity: 0.0,
            profile_m: 10.0,
            lateral_m: 4.0,
            refits: 3,
        }
    }
}

/// Raised cells: ground standing above nearby smooth ground (sidewalks, islands), not road
/// even where the curb between them is lowered ([`super::curbs::raised_cells`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RaisedParams {
    /// A ground cell more than `step_m` above a smooth ground cell (4 or more ground
    /// points) within this radius is not road, metres; 0 turns the test off. Default 1.2.
    pub radius_m: f32,
    /// See `radius_m`, metres. Default 0.09.
    pub step_m: f32,
    /// Apply the test also when intensity is used. Default false: with intensity the
    /// brightness gate bounds the road, and on the HDL-64E the test's height noise costs
    /// more road than it saves (measured in BENCHMARKS.md); without intensity it is the main
    /// bound of the road where curbs are lowered.
    pub with_intensity: bool,
}

impl Default for RaisedParams {
    fn default() -> Self {
        Self {
            radius_m: 1.2,
            step_m: 0.09,
            with_intensity: false,
        }
    }
}

/// The lowest points of walls seen by sparse rings (see [`super::walls`]): not ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WallParams {
    /// A return within this horizontal distance counts as right above a point, metres.
    /// Default 0.1.
    pub radius_m: f32,
    /// ... when it lies at least this higher, metres. Default 0.1.
    pub min_rise_m: f32,
    /// ... and at most this many ring gaps higher (a ring gap: the range times the spacing of
    /// the rings where they meet the ground there: `zones.beam_elevations_deg`, else
    /// `zones.ring_spacing_deg`); 0 turns the test off. Default 1.6.
    pub gap_factor: f32,
    /// The test applies where one ring gap is at least this, metres (HDL-64E: beyond 26 m;
    /// VLP-16: beyond 5.4 m). Default 0.3.
    pub min_gap_m: f32,
}

impl Default for WallParams {
    fn default() -> Self {
        Self {
            radius_m: 0.1,
            min_rise_m: 0.1,
            gap_factor: 1.6,
            min_gap_m: 0.3,
        }
    }
}

/// The intensity channel levelled beam by beam before the intensity cues use it (see
/// [`super::beams`]): lasers that read darker or brighter than their neighbours, and the
/// fall-off with range, are taken out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BeamParams {
    /// Level the intensity beam by beam. Default true.
    pub level_intensity: bool,
    /// Width of the elevation slices (sensor frame) that stand for beams, degrees, 0.05-2;
    /// well below the beams' spacing so that no slice holds two beams. Default 0.1.
    pub slice_deg: f32,
    /// A slice is compared with the nearest slices with ground candidates at least this far
    /// below and above it in elevation (other beams), degrees. Default 0.25 (beams 0.42
    /// degrees apart on an HDL-64E).
    pub neighbour_deg: f32,
    /// A neighbour lies at most this far in elevation, degrees: farther beams meet the ground
    /// too far apart to see the same surface (a VLP-16's beams, 2 degrees apart, meet flat
    /// ground 1.2 m apart at 8 m and 4 m apart at 15 m from 1.73 m up; an HDL-64E's 0.42
    /// degrees, 0.25 m and 0.8 m), so a VLP-16's beams have no neighbour: they are levelled
    /// on the vehicle's lane instead (`lane_half_m`). Default 1.0.
    pub max_neighbour_deg: f32,
    /// Azimuth sectors in which slices are compared. Default 90.
    pub sectors: u32,
    /// Fewest sectors in which both slices saw ground candidates for their difference to
    /// count (and for a slice to be levelled on its own). Default 12.
    pub min_pairs: u32,
    /// Half-width of the vehicle's lane strip (`|y|` in the levelled frame, ahead and behind)
    /// on which the beams that have no neighbour within `max_neighbour_deg` are levelled
    /// instead, metres; 0: they are not levelled. Default 1.5 (half a lane).
    pub lane_half_m: f32,
    /// The lane strip ends this far from the sensor, metres (farther, a curve takes it off
    /// the road). Default 20.
    pub lane_max_range_m: f32,
    /// Fewest candidates of a beam in the lane strip for it to be levelled there. Default 20.
    pub lane_min_points: u32,
}

impl Default for BeamParams {
    fn default() -> Self {
        Self {
            level_intensity: true,
            slice_deg: 0.1,
            neighbour_deg: 0.25,
            max_neighbour_deg: 1.0,
            sectors: 90,
            min_pairs: 12,
            lane_half_m: 1.5,
            lane_max_range_m: 20.0,
            lane_min_points: 20,
        }
    }
}

/// Roughness and intensity: what smooth road looks like.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoughnessParams {
    /// Largest standard deviation of a road cell's ground heights, metres. Default 0.03.
    pub max_std_m: f32,
    /// Use intensity when the cloud has it. Default true.
    pub use_intensity: bool,
    /// A road cell's mean intensity is at most this many robust spreads of a road cell's mean
    /// above the median intensity of the seed road's ground points (brighter only: sidewalks
    /// and terrain are brighter than asphalt in KITTI). The spread of a mean of `n` points is
    /// that of the seed cells' means (1.4826 x median absolute deviation) with the points'
    /// own spread over sqrt(n) added in quadrature ([`super::brightness::Brightness`]).
    /// Unitless; default 0.8.
    pub max_intensity_sigma: f32,
    /// Weight of a new road cell's intensity in the road's moving reference intensity (the
    /// road's intensity falls off with range; a brighter surface next to it is a jump).
    /// 0..=1, default 0 (a fixed reference: following lets gradual transitions leak).
    pub intensity_follow: f32,
    /// A road cell's ground heights scatter (about a plane through the cell) above the seed
    /// road's cells' median by at most this many deviations of a road cell's scatter (the
    /// seed cells' spread and the cell's own sampling error in quadrature,
    /// [`super::smoothness::Smoothness`]): grass at road level scatters through its sward
    /// where asphalt does not. Unitless; 0 turns the test off. Default 1 (on the tuning
    /// seeds 0.5 / 1 / 2 / 3 gave pooled road F1 88.3 / 88.0 / 86.5 / 84.9; the simulator's
    /// road cells scatter alike, real ones do not, and 1 is the tightest bound that passes
    /// about 84 % of normally varying road cells).
    pub max_std_sigma: f32,
    /// The smoothness bound is never below this scatter, metres. Default 0.008 (0.003, 0.004,
    /// 0.006 and 0.008 score within 0.1 road F1 on the tuning seeds; the largest keeps the
    /// most of a road that scatters more than the simulator's).
    pub min_std_m: f32,
    /// Where the road has no intensity cue and its scatter falls with range (on the ground
    /// cells of the vehicle's lane strip, [`super::smoothness::falls_with_range`]): beyond
    /// the seeds' range a cell whose scatter exceeds `min_std_m` scaled down by the grazing
    /// angle (the seeds' range over the cell's), but never this, is also rougher than the
    /// road when its scatter pooled
    /// with its ground neighbours' exceeds the seed road's bound there (with that floor). A
    /// lawn mown to 2-3 cm scatters 6-7 mm at every range, below `min_std_m`, where the
    /// road's scatter falls to 1-2 mm; a cell's own 3-5 points cannot tell it, the 20-30 of
    /// a neighbourhood can. Metres; 0 turns the test off. Default 0.004 (chosen on the
    /// simulated development seeds 105-124 and the tuning seeds, without intensity: pooled
    /// road F1 91.8 -> 92.0 on 105-114 (sidewalk labelled road 5.1 -> 4.9 %), 91.1 -> 95.4 on
    /// rural 115-124 (VLP-32C 78.8 -> 89.0), 92.6 on the tuning seeds; 0.003 cost urban
    /// VLP-32C on the tuning seeds 1.7 points, 0.005 gained less on 115-124).
    pub pooled_min_std_m: f32,
}

impl Default for RoughnessParams {
    fn default() -> Self {
        Self {
            max_std_sigma: 1.0,
            min_std_m: 0.008,
            pooled_min_std_m: 0.004,
            max_std_m: 0.03,
            use_intensity: true,
            max_intensity_sigma: 0.8,
            intensity_follow: 0.0,
        }
    }
}

/// Self-checks of every labelled scan: results that are implausible for the sensor carry
/// named warnings (see [`super::checks`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CheckParams {
    /// Fewest ground points (road and other ground) per considered point, 0..1. Default 0.1.
    pub min_ground_share: f32,
    /// Most ground points per considered point, 0..1. Default 0.97.
    pub max_ground_share: f32,
    /// An intensity channel with fewer distinct values than this (among up to 4096 sampled
    /// points) carries no information: the intensity cues are off for that scan. Default 16.
    pub min_intensity_values: u32,
    /// Largest change of the estimated mount height between consecutive scans of a drive,
    /// metres. Default 0.1.
    pub max_mount_jump_m: f32,
    /// Largest change of the estimated road normal between consecutive scans, degrees.
    /// Default 2.
    pub max_mount_jump_deg: f32,
}

impl Default for CheckParams {
    fn default() -> Self {
        Self {
            min_ground_share: 0.1,
            max_ground_share: 0.97,
            min_intensity_values: 16,
            max_mount_jump_m: 0.1,
            max_mount_jump_deg: 2.0,
        }
    }
}

/// The road's edge at a gutter where no curb stands (see [`super::gutter`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GutterParams {
    /// Least rise of the cross slope across a hinge (outer less inner, rise over run) for a
    /// gutter; 0 turns the stage off. Default 0.03 (a 2 % camber and a 1.5 % sidewalk slope
    /// make 0.035).
    pub kink: f32,
    /// ... and least height of the outer plane above the inner one's extension at the
    /// window's end, metres. Default 0.015.
    pub rise_m: f32,
    /// Width of each of the two windows fitted at a hinge, metres. Default 1.5.
    pub window_m: f32,
    /// Length of a slice along the vehicle's axis, metres. Default 1.
    pub slice_m: f32,
    /// Slices cover this far ahead and behind the vehicle, metres. Default 20.
    pub reach_m: f32,
    /// Fewest road points in each window, count: a sparse sensor's window holds too few
    /// rings to tell a kink from the offsets between rings. Default 80.
    pub min_points: usize,
    /// Fewest road points in each window of a ring profile (one beam's points ahead of or
    /// behind the vehicle: no offsets between rings there), count; 0 turns ring profiles
    /// off. Default 20.
    pub ring_min_points: usize,
    /// Least share of each window's 5 cm lateral bins holding a road point: a sparse
    /// sensor's slice holds segments of a few rings, whose offsets look like a kink.
    /// Default 0.5.
    pub min_cover: f32,
    /// A road point beyond the gutter stays road within this height of the inner plane's
    /// extension, metres. Default 0.005.
    pub keep_m: f32,
    /// Steepest cross slope of the inner window (rise over run): steeper is no road's
    /// profile. Default 0.08.
    pub max_slope: f32,
    /// Steepest cross slope of the outer window at the sharpest kink (rise over run): a
    /// sidewalk's is bounded (accessible paths: 2 %, plus the levelling's error), where a
    /// street's own cross-section can rise to its curb faster (SemanticKITTI 00 frames 3-5,
    /// which no floor scores: 5.7 %). Default 0.05 (tuning seeds, sidewalk labelled road with
    /// 0.04 / 0.05 / 0.06: 2.7 / 2.6 / 2.6 %, road F1 92.3 each).
    pub max_outer_slope: f32,
    /// Innermost hinge, metres from the vehicle's axis (the lane under the vehicle is
    /// road). Default 1.
    pub from_m: f32,
    /// Apply the stage also when intensity is used. Default false: with intensity the
    /// brightness gate bounds the road at a sidewalk (simulated tuning seeds with intensity:
    /// sidewalk labelled road 1.6 % without the stage, 1.3 % with it), and a real street's
    /// own cross-section can rise to its curb (SemanticKITTI 00 frames 3-5, which no floor
    /// scores: 5.7 % over the last 1.75 m before the curb, which the stage cuts).
    pub with_intensity: bool,
}

impl Default for GutterParams {
    fn default() -> Self {
        Self {
            kink: 0.03,
            rise_m: 0.015,
            window_m: 1.5,
            slice_m: 1.0,
            reach_m: 20.0,
            min_points: 80,
            ring_min_points: 20,
            min_cover: 0.5,
            keep_m: 0.005,
            max_slope: 0.08,
            max_outer_slope: 0.05,
            from_m: 1.0,
            with_intensity: false,
        }
    }
}

/// All parameters of the labeller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct LabelParams {
    /// Preprocessing.
    pub preprocess: PreprocessParams,
    /// Sensor mount.
    pub mount: MountParams,
    /// Zones and fine grid.
    pub zones: ZoneParams,
    /// Plane fits.
    pub plane: PlaneParams,
    /// Plane gates.
    pub gates: GateParams,
    /// Ground region growing.
    pub grow: GrowParams,
    /// Curb steps.
    pub curbs: CurbParams,
    /// Road growth.
    pub road: RoadParams,
    /// Road surface.
    pub surface: SurfaceParams,
    /// Raised cells.
    pub raised: RaisedParams,
    /// Wall feet.
    pub walls: WallParams,
    /// Roughness and intensity.
    pub roughness: RoughnessParams,
    /// The intensity levelled beam by beam.
    pub beams: BeamParams,
    /// Self-checks.
    pub checks: CheckParams,
    /// The road's edge at a gutter.
    pub gutter: GutterParams,
    /// Labels from neighbouring scans (`label --accumulate K`; off by default).
    pub accumulate: crate::accumulate::AccumulateParams,
}

fn bad(field: &'static str, value: impl ToString, why: &'static str) -> LabelError {
    LabelError::InvalidParam {
        field,
        value: value.to_string(),
        why,
    }
}

fn pos(field: &'static str, v: f32) -> Result<(), LabelError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(field, v, "must be a finite number > 0"))
    }
}

/// A seed range's farthest reach: at least the near range.
fn seed_reach(field: &'static str, max_m: f32, near_m: f32) -> Result<(), LabelError> {
    if max_m.is_nan() || max_m < near_m {
        Err(bad(field, max_m, "must be >= seed_range_m"))
    } else {
        Ok(())
    }
}

/// `v` within `range` (NaN is not), else the error `why`.
fn within(
    field: &'static str,
    v: f32,
    range: std::ops::RangeInclusive<f32>,
    why: &'static str,
) -> Result<(), LabelError> {
    if range.contains(&v) {
        Ok(())
    } else {
        Err(bad(field, v, why))
    }
}

fn nonneg(field: &'static str, v: f32) -> Result<(), LabelError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(bad(field, v, "must be a finite number >= 0"))
    }
}

impl LabelParams {
    /// Check ranges and consistency once, before any work.
    pub fn validate(&self) -> Result<(), LabelError> {
        self.accumulate.validate()?;
        let p = &self.preprocess;
        nonneg("preprocess.min_range_m", p.min_range_m)?;
        nonneg("preprocess.near_ground_m", p.near_ground_m)?;
        pos("preprocess.max_range_m", p.max_range_m)?;
        if p.max_range_m <= p.min_range_m {
            return Err(bad(
                "preprocess.max_range_m",
                p.max_range_m,
                "must exceed min_range_m",
            ));
        }
        nonneg("preprocess.ego_half_length_m", p.ego_half_length_m)?;
        nonneg("preprocess.ego_half_width_m", p.ego_half_width_m)?;
        let m = &self.mount;
        pos("mount.height_m", m.height_m)?;
        if !(m.roll_deg.is_finite() && m.roll_deg.abs() < 45.0) {
            return Err(bad(
                "mount.roll_deg",
                m.roll_deg,
                "must be within (-45, 45)",
            ));
        }
        if !(m.pitch_deg.is_finite() && m.pitch_deg.abs() < 45.0) {
            return Err(bad(
                "mount.pitch_deg",
                m.pitch_deg,
                "must be within (-45, 45)",
            ));
        }
        pos("mount.est_inlier_m", m.est_inlier_m)?;
        pos("mount.est_max_tilt_deg", m.est_max_tilt_deg)?;
        if m.est_max_range_m <= m.est_min_range_m {
            return Err(bad(
                "mount.est_max_range_m",
                m.est_max_range_m,
                "must exceed est_min_range_m",
            ));
        }
        if m.est_iterations == 0 || m.est_iterations > 100_000 {
            return Err(bad(
                "mount.est_iterations",
                m.est_iterations,
                "must be 1..=100000",
            ));
        }
        pos("mount.max_height_diff_m", m.max_height_diff_m)?;
        pos("mount.max_tilt_diff_deg", m.max_tilt_diff_deg)?;
        let z = &self.zones;
        if z.zones.is_empty() {
            return Err(bad("zones.zones", "[]", "needs at least one zone"));
        }
        pos("zones.inner_m", z.inner_m)?;
        let mut inner = z.anchor_m(p.min_range_m);
        for zone in &z.zones {
            if !(zone.outer_m.is_finite() && zone.outer_m > inner) {
                return Err(bad(
                    "zones.zones.outer_m",
                    zone.outer_m,
                    "must increase, starting above zones.inner_m and min_range_m",
                ));
            }
            if zone.rings == 0 || zone.sectors == 0 || zone.rings > 64 || zone.sectors > 1024 {
                return Err(bad(
                    "zones.zones.rings/sectors",
                    format!("{}/{}", zone.rings, zone.sectors),
                    "must be 1..=64 / 1..=1024",
                ));
            }
            inner = zone.outer_m;
        }
        if !(4..=4096).contains(&z.fine_sectors) {
            return Err(bad(
                "zones.fine_sectors",
                z.fine_sectors,
                "must be 4..=4096",
            ));
        }
        pos("zones.ring_spacing_deg", z.ring_spacing_deg)?;
        if z.beam_elevations_deg.len() > 1024
            || z.beam_elevations_deg
                .iter()
                .any(|e| !(e.is_finite() && e.abs() < 90.0))
        {
            return Err(bad(
                "zones.beam_elevations_deg",
                format!("{} values", z.beam_elevations_deg.len()),
                "must be at most 1024 finite elevations within (-90, 90)",
            ));
        }
        pos("zones.ring_factor", z.ring_factor)?;
        pos("zones.min_cell_m", z.min_cell_m)?;
        if !(z.max_cell_m.is_finite() && z.max_cell_m >= z.min_cell_m) {
            return Err(bad(
                "zones.max_cell_m",
                z.max_cell_m,
                "must be >= min_cell_m",
            ));
        }
        let cells = crate::label::zones::FineGrid::radial_edges(self).len();
        if cells > 4096 {
            return Err(bad(
                "zones.min_cell_m",
                z.min_cell_m,
                "gives more than 4096 radial cells",
            ));
        }
        let pl = &self.plane;
        if pl.lowest_points == 0 {
            return Err(bad("plane.lowest_points", 0, "must be >= 1"));
        }
        nonneg("plane.seed_margin_m", pl.seed_margin_m)?;
        pos("plane.below_ground_m", pl.below_ground_m)?;
        pos("plane.inlier_m", pl.inlier_m)?;
        if pl.ransac_iterations > 10_000 || pl.pca_iterations > 100 || pl.lowest_points > 100_000 {
            return Err(bad(
                "plane.ransac_iterations/pca_iterations/lowest_points",
                format!(
                    "{}/{}/{}",
                    pl.ransac_iterations, pl.pca_iterations, pl.lowest_points
                ),
                "must be at most 10000 / 100 / 100000",
            ));
        }
        let g = &self.gates;
        if !(g.max_tilt_deg > 0.0 && g.max_tilt_deg < 90.0) {
            return Err(bad(
                "gates.max_tilt_deg",
                g.max_tilt_deg,
                "must be within (0, 90)",
            ));
        }
        pos("gates.max_elevation_m", g.max_elevation_m)?;
        nonneg("gates.elevation_per_m", g.elevation_per_m)?;
        pos("gates.max_flatness_m", g.max_flatness_m)?;
        if g.min_inliers < 3 {
            return Err(bad("gates.min_inliers", g.min_inliers, "must be >= 3"));
        }
        let gr = &self.grow;
        pos("grow.seed_range_m", gr.seed_range_m)?;
        seed_reach(
            "grow.seed_max_range_m",
            gr.seed_max_range_m,
            gr.seed_range_m,
        )?;
        pos("grow.seed_height_m", gr.seed_height_m)?;
        pos("grow.max_step_m", gr.max_step_m)?;
        nonneg("grow.max_slope", gr.max_slope)?;
        nonneg("grow.gap_rings", gr.gap_rings)?;
        pos("grow.point_above_m", gr.point_above_m)?;
        pos("grow.point_below_m", gr.point_below_m)?;
        pos("grow.obstacle_point_above_m", gr.obstacle_point_above_m)?;
        pos("grow.obstacle_height_m", gr.obstacle_height_m)?;
        nonneg("grow.rough_spread_factor", gr.rough_spread_factor)?;
        let c = &self.curbs;
        pos("curbs.min_step_m", c.min_step_m)?;
        if !(c.max_step_m.is_finite() && c.max_step_m > c.min_step_m) {
            return Err(bad(
                "curbs.max_step_m",
                c.max_step_m,
                "must exceed min_step_m",
            ));
        }
        let rd = &self.road;
        pos("road.seed_range_m", rd.seed_range_m)?;
        seed_reach(
            "road.seed_max_range_m",
            rd.seed_max_range_m,
            rd.seed_range_m,
        )?;
        pos("road.seed_lateral_m", rd.seed_lateral_m)?;
        nonneg("road.seed_core_m", rd.seed_core_m)?;
        pos("road.point_above_m", rd.point_above_m)?;
        nonneg("road.max_rise", rd.max_rise)?;
        pos("road.rise_tol_m", rd.rise_tol_m)?;
        nonneg("road.lane_rise", rd.lane_rise)?;
        nonneg("road.track_reach_m", rd.track_reach_m)?;
        pos("road.confident_range_m", rd.confident_range_m)?;
        nonneg("road.unknown_beyond_m", rd.unknown_beyond_m)?;
        let sf = &self.surface;
        nonneg("surface.above_m", sf.above_m)?;
        pos("surface.below_m", sf.below_m)?;
        if sf.iterations > 100 {
            return Err(bad(
                "surface.iterations",
                sf.iterations as f32,
                "must be at most 100",
            ));
        }
        if sf.refits > 20 {
            return Err(bad(
                "surface.refits",
                sf.refits as f32,
                "must be at most 20",
            ));
        }
        nonneg("surface.profile_m", sf.profile_m)?;
        nonneg("surface.lateral_m", sf.lateral_m)?;
        nonneg("surface.fit_above_m", sf.fit_above_m)?;
        nonneg("surface.max_rise", sf.max_rise)?;
        nonneg(
            "surface.max_rise_without_intensity",
            sf.max_rise_without_intensity,
        )?;
        let gu = &self.gutter;
        nonneg("gutter.kink", gu.kink)?;
        nonneg("gutter.rise_m", gu.rise_m)?;
        nonneg("gutter.keep_m", gu.keep_m)?;
        nonneg("gutter.from_m", gu.from_m)?;
        pos("gutter.max_slope", gu.max_slope)?;
        pos("gutter.max_outer_slope", gu.max_outer_slope)?;
        within(
            "gutter.min_cover",
            gu.min_cover,
            0.0..=1.0,
            "must be within [0, 1]",
        )?;
        let metres = "must be within [0.1, 5] metres";
        within("gutter.window_m", gu.window_m, 0.1..=5.0, metres)?;
        within("gutter.slice_m", gu.slice_m, 0.1..=5.0, metres)?;
        within(
            "gutter.reach_m",
            gu.reach_m,
            1.0..=100.0,
            "must be within [1, 100] metres",
        )?;
        let ra = &self.raised;
        nonneg("raised.radius_m", ra.radius_m)?;
        if ra.radius_m > 10.0 {
            return Err(bad("raised.radius_m", ra.radius_m, "must be at most 10 m"));
        }
        pos("raised.step_m", ra.step_m)?;
        let ck = &self.checks;
        let share = |v: f32| v.is_finite() && (0.0..=1.0).contains(&v);
        if !(share(ck.min_ground_share)
            && share(ck.max_ground_share)
            && ck.min_ground_share < ck.max_ground_share)
        {
            return Err(bad(
                "checks.min_ground_share/max_ground_share",
                format!("{}/{}", ck.min_ground_share, ck.max_ground_share),
                "must be within [0, 1], min below max",
            ));
        }
        pos("checks.max_mount_jump_m", ck.max_mount_jump_m)?;
        pos("checks.max_mount_jump_deg", ck.max_mount_jump_deg)?;
        let r = &self.roughness;
        let w = &self.walls;
        pos("walls.radius_m", w.radius_m)?;
        nonneg("walls.min_rise_m", w.min_rise_m)?;
        nonneg("walls.gap_factor", w.gap_factor)?;
        nonneg("walls.min_gap_m", w.min_gap_m)?;
        pos("roughness.max_std_m", r.max_std_m)?;
        let b = &self.beams;
        // Slices at least 0.05 degrees wide: the levelling's slice count stays within its
        // bound (`beams::MAX_SLICES`) for any ground a scan can hold.
        if !(b.slice_deg >= 0.05 && b.slice_deg <= 2.0) {
            return Err(bad(
                "beams.slice_deg",
                b.slice_deg,
                "must be within [0.05, 2]",
            ));
        }
        pos("beams.neighbour_deg", b.neighbour_deg)?;
        pos("beams.max_neighbour_deg", b.max_neighbour_deg)?;
        nonneg("beams.lane_half_m", b.lane_half_m)?;
        pos("beams.lane_max_range_m", b.lane_max_range_m)?;
        if b.sectors == 0 || b.sectors > 3600 {
            return Err(bad("beams.sectors", b.sectors, "must be within 1..=3600"));
        }
        nonneg("road.edge_reach_m", self.road.edge_reach_m)?;
        nonneg("road.marking_m", self.road.marking_m)?;
        if self.road.max_gap_cells > MAX_ROAD_GAP_CELLS {
            return Err(bad(
                "road.max_gap_cells",
                self.road.max_gap_cells,
                "must be at most 126 (the growth counts crossed cells in 7 bits)",
            ));
        }
        pos("roughness.max_intensity_sigma", r.max_intensity_sigma)?;
        nonneg("roughness.max_std_sigma", r.max_std_sigma)?;
        nonneg("roughness.min_std_m", r.min_std_m)?;
        nonneg("roughness.pooled_min_std_m", r.pooled_min_std_m)?;
        if !(r.intensity_follow >= 0.0 && r.intensity_follow <= 1.0) {
            return Err(bad(
                "roughness.intensity_follow",
                r.intensity_follow,
                "must be within [0, 1]",
            ));
        }
        Ok(())
    }

    /// Parse parameters from TOML text (missing fields take defaults) and validate them.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, LabelError> {
        let p: LabelParams = toml::from_str(text).map_err(|e| LabelError::Config {
            path: origin.to_string(),
            why: e.to_string(),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// These params with the fields named in TOML `text` overridden (e.g. a sensor preset
    /// plus a user's config file), validated.
    pub fn overridden_by(&self, text: &str, origin: &str) -> Result<Self, LabelError> {
        let cfg = |why: String| LabelError::Config {
            path: origin.to_string(),
            why,
        };
        let mut base: toml::Table =
            toml::from_str(&self.to_toml_string()).map_err(|e| cfg(e.to_string()))?;
        let over: toml::Table = toml::from_str(text).map_err(|e| cfg(e.to_string()))?;
        fn merge(a: &mut toml::Table, b: toml::Table) {
            for (k, v) in b {
                match (a.get_mut(&k), v) {
                    (Some(toml::Value::Table(x)), toml::Value::Table(y)) => merge(x, y),
                    (_, v) => {
                        a.insert(k, v);
                    }
                }
            }
        }
        merge(&mut base, over);
        let p: LabelParams = base
            .try_into()
            .map_err(|e: toml::de::Error| cfg(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// Load parameters from a TOML file and validate them.
    pub fn from_toml_file(path: &Path) -> Result<Self, LabelError> {
        let text = std::fs::read_to_string(path).map_err(|e| LabelError::Config {
            path: path.display().to_string(),
            why: e.to_string(),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// These parameters as TOML text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The growth counts crossed cells in 7 bits: more gap cells are refused by name, not
    /// clamped without a word.
    #[test]
    fn too_many_gap_cells_are_refused_by_name() {
        let mut p = LabelParams::default();
        p.road.max_gap_cells = MAX_ROAD_GAP_CELLS;
        assert!(p.validate().is_ok());
        p.road.max_gap_cells = MAX_ROAD_GAP_CELLS + 1;
        let err = p.validate().unwrap_err().to_string();
        assert!(err.contains("road.max_gap_cells"), "{err}");
    }
}
