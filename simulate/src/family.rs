//! Scene families: named constructors of [`SceneParams`], each drawing the parameters of one
//! scene from the ranges of its kind of drive, per seed.
//!
//! | family    | road                                             | sides                                                   |
//! |-----------|--------------------------------------------------|---------------------------------------------------------|
//! | `urban`   | 1 lane each way, 3.0-3.6 m, parking bays         | sidewalks behind normal (10-20 cm), low (3-8 cm), lowered (0-3 cm) or no curbs, 2-5 driveways (0-3 cm) per 100 m; buildings, parked cars |
//! | `highway` | 2-3 lanes each way, 3.5-3.75 m, 2.5-3.5 m shoulders, radii 400-1500 m | no curbs or sidewalks; guard rails 0.5-1.5 m beyond the shoulder; grass |
//! | `rural`   | 1 lane each way, 2.75-3.25 m                     | grass verges flush with the road edge (no curb), trees  |
//! | `offroad` | gravel track (other-ground, 49), 3.6-4.8 m wide, rough | rough terrain (10-25 cm), trees                   |
//! | `hills`   | grades up to 8 %, grade changes over 15-30 m, radii 40-150 m | sidewalks with curbs on half of the sides, grass on the rest |
//!
//! Every family also draws the lidar mount: height in [`MOUNT_HEIGHT_M`], tilt up to
//! [`MAX_TILT_DEG`] in a random direction (pitch `tilt_deg` and roll `roll_deg`), and the grass
//! sward's height in [`GRASS_HEIGHT_M`] (returns from grass scatter through it) and the spread of
//! the beams' gains in [`BEAM_GAIN_SD`] (real lasers do not read alike). The drawn
//! values are ordinary parameters, so `scene.toml` records them and re-running it rebuilds the
//! same scene without the family. The draws come from a stream of the seed of their own, so a
//! family's scene layout is the simulator's layout for the drawn parameters and that seed.

use std::f64::consts::TAU;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::error::SimError;
use crate::params::{CurbKind, RoadSurface, SceneParams};

/// Names of the families, as `--family` takes them.
pub const FAMILY_NAMES: [&str; 5] = ["urban", "highway", "rural", "offroad", "hills"];

/// Range of the drawn lidar mount height above the road, metres.
pub const MOUNT_HEIGHT_M: [f64; 2] = [1.2, 2.2];

/// Range of the drawn height of the grass sward (`road.grass_height`), metres: a mown lawn
/// to a short meadow.
pub const GRASS_HEIGHT_M: [f64; 2] = [0.02, 0.10];

/// Range of the drawn spread of the beams' gains (`lidar.beam_gain_sd`; KITTI's HDL-64E:
/// 0.19 between neighbouring beams, `docs/protocol.md`).
pub const BEAM_GAIN_SD: [f64; 2] = [0.1, 0.3];

/// Largest drawn lidar tilt (pitch and roll together), degrees.
pub const MAX_TILT_DEG: f64 = 5.0;

/// Crossing-road spacing of families without crossings (every straight piece is far shorter),
/// metres.
const NO_CROSSINGS: f64 = 1e9;

/// A family of scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Streets with sidewalks behind normal, low, lowered or no curbs; parked cars, buildings.
    Urban,
    /// Multi-lane roads with shoulders and guard rails, no curbs, gentle curves, grass.
    Highway,
    /// Two-lane roads with grass verges at road level, trees.
    Rural,
    /// Gravel tracks in rough terrain.
    Offroad,
    /// Steep grades, grade changes and curves.
    Hills,
}

impl Family {
    /// The family called `name` (one of [`FAMILY_NAMES`]).
    pub fn by_name(name: &str) -> Result<Family, SimError> {
        Ok(match name {
            "urban" => Family::Urban,
            "highway" => Family::Highway,
            "rural" => Family::Rural,
            "offroad" => Family::Offroad,
            "hills" => Family::Hills,
            _ => {
                return Err(SimError::UnknownFamily {
                    name: name.into(),
                    known: FAMILY_NAMES.join(", "),
                })
            }
        })
    }

    /// The family's name.
    pub fn name(self) -> &'static str {
        match self {
            Family::Urban => "urban",
            Family::Highway => "highway",
            Family::Rural => "rural",
            Family::Offroad => "offroad",
            Family::Hills => "hills",
        }
    }

    /// The parameters of the family's scene for `seed` (10 frames, `hdl-64e`, the default
    /// camera), drawn from the family's ranges and validated.
    pub fn params(self, seed: u64) -> Result<SceneParams, SimError> {
        let rng = &mut crate::route::stream(seed, 0xfa_0000 + self as u64);
        let mut p = SceneParams {
            family: Some(self.name().into()),
            seed,
            ..Default::default()
        };
        match self {
            Family::Urban => urban(&mut p, rng),
            Family::Highway => highway(&mut p, rng),
            Family::Rural => rural(&mut p, rng),
            Family::Offroad => offroad(&mut p, rng),
            Family::Hills => hills(&mut p, rng),
        }
        draw_mount(&mut p, rng);
        // The sward from a stream of its own: the layout and mount draws stay as they were.
        let grass = &mut crate::route::stream(seed, 0xfa_1000 + self as u64);
        p.road.grass_height = u(grass, GRASS_HEIGHT_M[0], GRASS_HEIGHT_M[1]);
        // The beams' gains from a stream of their own too.
        let beams = &mut crate::route::stream(seed, 0xbea_1000 + self as u64);
        p.lidar.beam_gain_sd = u(beams, BEAM_GAIN_SD[0], BEAM_GAIN_SD[1]);
        p.validate()?;
        Ok(p)
    }
}

fn u(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    rng.gen_range(lo..=hi)
}

/// Mount height in [`MOUNT_HEIGHT_M`]; tilt of magnitude up to [`MAX_TILT_DEG`] toward a
/// uniform direction, split into pitch and roll.
fn draw_mount(p: &mut SceneParams, rng: &mut ChaCha8Rng) {
    p.lidar.mount_height = u(rng, MOUNT_HEIGHT_M[0], MOUNT_HEIGHT_M[1]);
    let tilt = u(rng, 0.0, MAX_TILT_DEG);
    let dir = u(rng, 0.0, TAU);
    p.lidar.tilt_deg = tilt * dir.cos();
    p.lidar.roll_deg = tilt * dir.sin();
}

fn urban(p: &mut SceneParams, rng: &mut ChaCha8Rng) {
    let r = &mut p.road;
    r.lane_width = u(rng, 3.0, 3.6);
    r.max_grade = u(rng, 0.0, 0.05);
    r.curb_height = [0.10, 0.20];
    r.curb_kinds = vec![
        CurbKind {
            probability: 0.25,
            height: [0.03, 0.08],
        },
        CurbKind {
            probability: 0.2,
            height: [0.0, 0.03],
        },
        CurbKind {
            probability: 0.15,
            height: [0.0, 0.0],
        },
    ];
    r.sidewalk_width = [1.5, 4.0];
    r.driveways_per_100m = u(rng, 2.0, 5.0);
    let o = &mut p.objects;
    o.parked_car_fill = u(rng, 0.4, 0.8);
    o.building_probability = u(rng, 0.5, 0.85);
    o.pedestrians = u(rng, 1.0, 4.0);
    p.ego.speed = u(rng, 6.0, 12.0);
}

fn highway(p: &mut SceneParams, rng: &mut ChaCha8Rng) {
    let r = &mut p.road;
    r.lanes = if rng.gen::<f64>() < 0.5 { 2 } else { 3 };
    r.lane_width = u(rng, 3.5, 3.75);
    r.shoulder_width = u(rng, 2.5, 3.5);
    r.min_radius = 400.0;
    r.max_radius = 1500.0;
    r.max_turn_deg = 25.0;
    r.straight_length = [100.0, 300.0];
    r.max_grade = u(rng, 0.01, 0.04);
    r.grade_transition = 80.0;
    r.sidewalk_probability = 0.0;
    r.parking_probability = 0.0;
    r.intersection_spacing = NO_CROSSINGS;
    r.bumps_per_100m = 0.0;
    r.terrain_roughness = u(rng, 0.03, 0.08);
    let o = &mut p.objects;
    o.guard_rail_offset = Some(u(rng, 0.5, 1.5));
    o.pedestrians = 0.0;
    o.trees = u(rng, 0.5, 2.0);
    o.building_probability = 0.0;
    o.fence_probability = 0.0;
    o.oncoming_cars = u(rng, 0.2, 1.0);
    p.ego.speed = u(rng, 20.0, 30.0);
    p.ego.lane = rng.gen_range(0..p.road.lanes);
}

fn rural(p: &mut SceneParams, rng: &mut ChaCha8Rng) {
    let r = &mut p.road;
    r.lane_width = u(rng, 2.75, 3.25);
    r.min_radius = 80.0;
    r.max_grade = u(rng, 0.02, 0.06);
    r.sidewalk_probability = 0.0;
    r.parking_probability = 0.0;
    r.intersection_spacing = NO_CROSSINGS;
    r.terrain_roughness = u(rng, 0.02, 0.04);
    let o = &mut p.objects;
    o.trees = u(rng, 4.0, 10.0);
    o.building_probability = u(rng, 0.0, 0.15);
    o.fence_probability = u(rng, 0.0, 0.3);
    o.pedestrians = 0.0;
    o.oncoming_cars = u(rng, 0.2, 1.0);
    p.ego.speed = u(rng, 10.0, 20.0);
}

fn offroad(p: &mut SceneParams, rng: &mut ChaCha8Rng) {
    let r = &mut p.road;
    r.surface = RoadSurface::Gravel;
    r.lane_width = u(rng, 1.8, 2.4);
    r.camber = u(rng, 0.0, 0.01);
    r.surface_roughness = u(rng, 0.02, 0.05);
    r.terrain_roughness = u(rng, 0.1, 0.25);
    r.min_radius = 30.0;
    r.max_radius = 150.0;
    r.max_turn_deg = 70.0;
    r.max_grade = u(rng, 0.02, 0.08);
    r.bumps_per_100m = 1.5;
    r.sidewalk_probability = 0.0;
    r.parking_probability = 0.0;
    r.intersection_spacing = NO_CROSSINGS;
    let o = &mut p.objects;
    o.trees = u(rng, 6.0, 14.0);
    o.building_probability = 0.0;
    o.fence_probability = u(rng, 0.0, 0.15);
    o.pedestrians = 0.0;
    o.oncoming_cars = u(rng, 0.0, 0.3);
    p.ego.speed = u(rng, 4.0, 8.0);
}

fn hills(p: &mut SceneParams, rng: &mut ChaCha8Rng) {
    let r = &mut p.road;
    r.max_grade = 0.08;
    r.grade_transition = u(rng, 15.0, 30.0);
    r.min_radius = 40.0;
    r.max_radius = 150.0;
    r.max_turn_deg = 70.0;
    r.straight_length = [30.0, 80.0];
    r.lane_width = u(rng, 3.0, 3.5);
    r.sidewalk_probability = 0.5;
    r.parking_probability = u(rng, 0.0, 0.2);
    let o = &mut p.objects;
    o.building_probability = u(rng, 0.2, 0.5);
    o.trees = u(rng, 3.0, 8.0);
    p.ego.speed = u(rng, 6.0, 12.0);
}
