//! Every parameter of a simulated drive, serialised to `scene.toml` next to the outputs.
//!
//! [`SceneParams::resolved`] fills the sensor-dependent values left unset (`None`) from the
//! lidar preset and the KITTI-like camera defaults, and [`SceneParams::validate`] checks
//! ranges once; the written `scene.toml` is always the resolved form, so it records every
//! value the run used.

use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::lidar::LidarPreset;

/// All parameters of one simulated sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneParams {
    /// Name of the scene family these parameters were drawn from (see [`crate::family`]);
    /// a record only, the scene is built from the values below. Default none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub family: Option<String>,
    /// Seed of every random choice (scene layout, noise). Default 0.
    pub seed: u64,
    /// Number of frames to write. Default 10.
    pub frames: usize,
    /// Road network and ground.
    pub road: RoadParams,
    /// Objects placed along the road.
    pub objects: ObjectParams,
    /// Ego vehicle motion.
    pub ego: EgoParams,
    /// Lidar model.
    pub lidar: LidarParams,
    /// Camera model.
    pub camera: CameraParams,
    /// Image rendering.
    pub render: RenderParams,
}

impl Default for SceneParams {
    fn default() -> Self {
        Self {
            family: None,
            seed: 0,
            frames: 10,
            road: RoadParams::default(),
            objects: ObjectParams::default(),
            ego: EgoParams::default(),
            lidar: LidarParams::default(),
            camera: CameraParams::default(),
            render: RenderParams::default(),
        }
    }
}

/// Road layout and ground shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoadParams {
    /// Width of one lane, metres. Default 3.5.
    pub lane_width: f64,
    /// Smallest curve radius of the main road, metres. Default 60.
    pub min_radius: f64,
    /// Largest curve radius, metres. Default 300.
    pub max_radius: f64,
    /// Largest turning angle of one curve, degrees. Default 50.
    pub max_turn_deg: f64,
    /// Length of straight pieces, `[min, max]` metres. Default `[40, 120]`.
    pub straight_length: [f64; 2],
    /// Largest longitudinal grade (rise over run). Default 0.08 (8%), at most 0.08.
    pub max_grade: f64,
    /// Length over which the grade changes, metres (vertical curve). Default 30.
    pub grade_transition: f64,
    /// Cross slope of the road surface from the crown to each edge (rise over run). Default 0.02.
    pub camber: f64,
    /// Curb heights are drawn uniformly in `[min, max]`, metres. Default `[0.08, 0.25]`.
    pub curb_height: [f64; 2],
    /// Sidewalk widths are drawn uniformly in `[min, max]`, metres. Default `[1.5, 3.5]`.
    pub sidewalk_width: [f64; 2],
    /// Probability that a 40 m block of one road side has a parking bay. Default 0.35.
    pub parking_probability: f64,
    /// Width of a parking bay (flush with the road, outside the lane), metres. Default 2.3.
    pub parking_width: f64,
    /// Mean distance between intersections along the main road, metres. Default 140.
    pub intersection_spacing: f64,
    /// Length of each arm of a crossing road, metres. Default 60.
    pub cross_road_length: f64,
    /// Width of painted lines, metres. Default 0.12.
    pub marking_width: f64,
    /// Dash and gap length of the centre line, metres. Default `[3, 6]`.
    pub dash_gap: [f64; 2],
    /// Amplitude of the terrain height noise, metres. Default 0.06.
    pub terrain_roughness: f64,
    /// Mean number of dips and speed ramps per 100 m of road. Default 0.8.
    pub bumps_per_100m: f64,
    /// Lanes in each direction of the main road (lane markings between them). Default 1.
    #[serde(skip_serializing_if = "is_one")]
    pub lanes: u32,
    /// Paved shoulder beyond the outer lane on each side (road class, edge line at the lane's
    /// outer edge), metres. Default 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub shoulder_width: f64,
    /// Curb kinds mixed in per block side: kind `k` is drawn with probability
    /// `curb_kinds[k].probability`, the remaining probability keeps the curb drawn from
    /// `curb_height`. Default none (every curb from `curb_height`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub curb_kinds: Vec<CurbKind>,
    /// Driveways (sections of 3-7 m with the curb lowered to `driveway_curb_height`) per
    /// 100 m of each road side. Default 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub driveways_per_100m: f64,
    /// Curb height in driveways, drawn uniformly in `[min, max]`, metres. Default `[0, 0.03]`.
    #[serde(skip_serializing_if = "is_default_driveway")]
    pub driveway_curb_height: [f64; 2],
    /// Probability that a block side has a sidewalk; without one the terrain begins flush at
    /// the road edge, with no curb. Default 1.
    #[serde(skip_serializing_if = "is_one_f")]
    pub sidewalk_probability: f64,
    /// Surface of the main carriageway. Default asphalt.
    #[serde(skip_serializing_if = "is_default")]
    pub surface: RoadSurface,
    /// Amplitude of the height noise of the carriageway (gravel, ruts), metres. Default 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub surface_roughness: f64,
    /// Height of the grass sward on terrain, metres: a return from grass comes from a height
    /// drawn uniformly between the soil and the sward's top, return by return (blades, not
    /// the soil, reflect it), so grass is rough at the scale of single returns where asphalt
    /// is not. Default 0 (returns from the soil's smooth surface).
    #[serde(skip_serializing_if = "is_zero")]
    pub grass_height: f64,
}

/// A kind of curb, drawn per block side (see [`RoadParams::curb_kinds`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurbKind {
    /// Probability that a block side gets this kind. Default 0.
    pub probability: f64,
    /// Curb height drawn uniformly in `[min, max]`, metres (0 = sidewalk flush with the
    /// road). Default `[0, 0]`.
    pub height: [f64; 2],
}

impl Default for CurbKind {
    fn default() -> Self {
        Self {
            probability: 0.0,
            height: [0.0, 0.0],
        }
    }
}

/// Surface of the main carriageway.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RoadSurface {
    /// Asphalt with painted lines: SemanticKITTI road (40) and lane marking (60).
    #[default]
    Asphalt,
    /// Gravel or dirt, no lines: SemanticKITTI other-ground (49).
    Gravel,
}

/// Default curb height range of driveways, metres.
const DRIVEWAY_CURB_HEIGHT: [f64; 2] = [0.0, 0.03];

fn is_default_driveway(v: &[f64; 2]) -> bool {
    *v == DRIVEWAY_CURB_HEIGHT
}
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
fn is_one(v: &u32) -> bool {
    *v == 1
}
fn is_one_f(v: &f64) -> bool {
    *v == 1.0
}
fn is_false(v: &bool) -> bool {
    !*v
}

impl Default for RoadParams {
    fn default() -> Self {
        Self {
            lane_width: 3.5,
            min_radius: 60.0,
            max_radius: 300.0,
            max_turn_deg: 50.0,
            straight_length: [40.0, 120.0],
            max_grade: 0.08,
            grade_transition: 30.0,
            camber: 0.02,
            curb_height: [0.08, 0.25],
            sidewalk_width: [1.5, 3.5],
            parking_probability: 0.35,
            parking_width: 2.3,
            intersection_spacing: 140.0,
            cross_road_length: 60.0,
            marking_width: 0.12,
            dash_gap: [3.0, 6.0],
            terrain_roughness: 0.06,
            bumps_per_100m: 0.8,
            lanes: 1,
            shoulder_width: 0.0,
            curb_kinds: Vec::new(),
            driveways_per_100m: 0.0,
            driveway_curb_height: DRIVEWAY_CURB_HEIGHT,
            sidewalk_probability: 1.0,
            surface: RoadSurface::Asphalt,
            surface_roughness: 0.0,
            grass_height: 0.0,
        }
    }
}

/// Density of the objects along the road (all counts per 100 m of road and per side unless said).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectParams {
    /// Probability that a parking place (6 m) of a bay holds a car. Default 0.6.
    pub parked_car_fill: f64,
    /// Cars stopped in the opposite lane, per 100 m. Default 1.0.
    pub oncoming_cars: f64,
    /// Pedestrians on the sidewalks, per 100 m per side. Default 2.0.
    pub pedestrians: f64,
    /// Distance between street lamps / poles, metres. Default 30.
    pub pole_spacing: f64,
    /// Trees per 100 m per side. Default 4.
    pub trees: f64,
    /// Probability that a 25 m lot beside the road holds a building. Default 0.6.
    pub building_probability: f64,
    /// Probability that a 25 m lot without a building has a fence. Default 0.4.
    pub fence_probability: f64,
    /// Guard rails (metal rail 0.45-0.75 m high on posts every 2 m, SemanticKITTI fence) along
    /// both edges of the main road, this far beyond the carriageway edge, metres; `None` =
    /// no guard rails. Default `None`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub guard_rail_offset: Option<f64>,
    /// Vehicles driving along the main road, per 100 m of road (SemanticKITTI moving-car,
    /// 252; they move between frames: oncoming on the left carriageway, with the ego on its
    /// other lanes). Default 0: none, and the drive is as without this field.
    #[serde(skip_serializing_if = "is_zero")]
    pub moving_cars: f64,
    /// Speed range of the moving vehicles, metres per second (each draws its own, uniform).
    /// Default [6, 14].
    #[serde(skip_serializing_if = "is_default_moving_speed")]
    pub moving_speed: [f64; 2],
}

fn is_default_moving_speed(v: &[f64; 2]) -> bool {
    *v == DEFAULT_MOVING_SPEED
}

/// Default [`ObjectParams::moving_speed`], metres per second.
pub const DEFAULT_MOVING_SPEED: [f64; 2] = [6.0, 14.0];

impl Default for ObjectParams {
    fn default() -> Self {
        Self {
            parked_car_fill: 0.6,
            oncoming_cars: 1.0,
            pedestrians: 2.0,
            pole_spacing: 30.0,
            trees: 4.0,
            building_probability: 0.6,
            fence_probability: 0.4,
            guard_rail_offset: None,
            moving_cars: 0.0,
            moving_speed: DEFAULT_MOVING_SPEED,
        }
    }
}

/// Ego vehicle motion along the right lane of the main road.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EgoParams {
    /// Speed, metres per second. Default 8.
    pub speed: f64,
    /// Frame rate (lidar rotation rate), hertz. Default 10.
    pub frame_rate: f64,
    /// Distance along the road of the first frame, metres (the road starts at 0, so this much
    /// road lies behind the first scan). Default 100.
    pub start: f64,
    /// Lane driven, counted from the outer (right) lane: 0 is the outer lane, at most
    /// `road.lanes - 1`. Default 0.
    #[serde(skip_serializing_if = "is_zero_u")]
    pub lane: u32,
}

fn is_zero_u(v: &u32) -> bool {
    *v == 0
}

impl Default for EgoParams {
    fn default() -> Self {
        Self {
            speed: 8.0,
            frame_rate: 10.0,
            start: 100.0,
            lane: 0,
        }
    }
}

/// Lidar model: a preset plus mounting and noise. Unset (`None`) values come from the preset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarParams {
    /// Sensor preset name (see [`crate::lidar::PRESET_NAMES`]). Default `hdl-64e`.
    pub sensor: String,
    /// Height of the lidar's origin above the road under the vehicle, metres. Default 1.73 (KITTI).
    pub mount_height: f64,
    /// Forward tilt (pitch, nose down positive) of the lidar, degrees. Default 0.
    pub tilt_deg: f64,
    /// Sideways tilt (roll about the forward axis, left side up positive) of the lidar,
    /// applied after the pitch, degrees. Default 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub roll_deg: f64,
    /// Write every intensity as 0 (sensors or converters that drop the channel). Default false.
    #[serde(skip_serializing_if = "is_false")]
    pub zero_intensity: bool,
    /// Beam elevation angles, degrees; `None` = the preset's table.
    pub elevations_deg: Option<Vec<f64>>,
    /// Firings per revolution; `None` = the preset's.
    pub azimuth_steps: Option<u32>,
    /// Largest range, metres; `None` = the preset's.
    pub max_range: Option<f64>,
    /// Returns closer than this are dropped (the vehicle itself), metres. Default 2.5.
    pub min_range: f64,
    /// Range noise, one standard deviation, metres; `None` = the preset's.
    pub range_noise: Option<f64>,
    /// Probability that a return is lost, at short range. Default 0.01.
    pub dropout: f64,
    /// Extra dropout probability at the maximum range (grows with the square of range). Default 0.25.
    pub dropout_far: f64,
    /// Intensity noise, one standard deviation (intensity in 0..1). Default 0.03.
    pub intensity_noise: f64,
    /// Spread of the beams' gains: each beam's intensities are scaled by `max(0, 1 + g)`,
    /// `g` normal with this standard deviation, drawn per beam from the scene's seed (real
    /// lasers do not read alike: on KITTI's HDL-64E neighbouring beams' readings of the same
    /// ground differ by a ratio of spread 0.19, one beam reading 0.00 where its neighbours
    /// read 0.2-0.3). Default 0 (all beams alike).
    #[serde(skip_serializing_if = "is_zero")]
    pub beam_gain_sd: f64,
    /// Spread of the beams' offsets: each beam's intensities are shifted by `o`, normal with
    /// this standard deviation, drawn per beam from the scene's seed, before the clip to
    /// [0, 1], so that a beam with a negative offset reads a dark surface as 0 (real lasers
    /// do: on KITTI object testing frame 000003, 17 of the 45 HDL-64E lasers that cross the
    /// lane read its dark asphalt as exactly 0.00, the others 0.03-0.25; about 0.15 fits that
    /// and SemanticKITTI frame 000000, `docs/protocol.md`). Default 0 (no offsets).
    #[serde(skip_serializing_if = "is_zero")]
    pub beam_offset_sd: f64,
}

impl Default for LidarParams {
    fn default() -> Self {
        Self {
            sensor: "hdl-64e".into(),
            mount_height: 1.73,
            tilt_deg: 0.0,
            roll_deg: 0.0,
            zero_intensity: false,
            elevations_deg: None,
            azimuth_steps: None,
            max_range: None,
            min_range: 2.5,
            range_noise: None,
            dropout: 0.01,
            dropout_far: 0.25,
            intensity_noise: 0.03,
            beam_gain_sd: 0.0,
            beam_offset_sd: 0.0,
        }
    }
}

/// Camera model (KITTI `image_2`-like by default). Unset intrinsics are KITTI sequence 00's
/// `P2` intrinsics scaled to the image size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraParams {
    /// Image width, pixels. Default 640.
    pub width: u32,
    /// Image height, pixels. Default 192.
    pub height: u32,
    /// Focal lengths and principal point `[fx, fy, cx, cy]`, pixels; `None` = KITTI's
    /// (718.856, 718.856, 607.193, 185.216 for 1241x376) scaled to the image size.
    pub intrinsics: Option<[f64; 4]>,
    /// Camera centre in the lidar frame (x forward, y left, z up), metres. Default
    /// `[0.288, 0.049, -0.057]`: KITTI sequence 00's `image_2` from its `P2` and `Tr`.
    pub position: [f64; 3],
    /// Extra rotation of the camera (roll about its optical axis, pitch down, yaw left), degrees.
    /// Default `[0, 0, 0]`: optical axis along the lidar's x axis.
    pub rotation_deg: [f64; 3],
    /// Lens distortion (OpenCV radial-tangential), `None` for an ideal pinhole. Default `None`.
    pub distortion: Option<calib::Distortion>,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            width: 640,
            height: 192,
            intrinsics: None,
            position: [0.288, 0.049, -0.057],
            rotation_deg: [0.0, 0.0, 0.0],
            distortion: None,
        }
    }
}

/// Image rendering: light, exposure and noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderParams {
    /// Sun elevation above the horizon, degrees. Default 40.
    pub sun_elevation_deg: f64,
    /// Sun azimuth in the world frame (0 = along the road's start direction, counter-clockwise),
    /// degrees. Default 35.
    pub sun_azimuth_deg: f64,
    /// Sun irradiance relative to the sky's. Default 2.2.
    pub sun_strength: f64,
    /// Cast shadow rays toward the sun. Default true.
    pub shadows: bool,
    /// Frame-to-frame exposure variation, one standard deviation (relative gain). Default 0.06.
    pub exposure_noise: f64,
    /// Per-pixel sensor noise, one standard deviation (0..1 scale). Default 0.012.
    pub pixel_noise: f64,
    /// Largest distance a camera ray travels, metres. Default 150.
    pub max_distance: f64,
}

impl Default for RenderParams {
    fn default() -> Self {
        Self {
            sun_elevation_deg: 40.0,
            sun_azimuth_deg: 35.0,
            sun_strength: 2.2,
            shadows: true,
            exposure_noise: 0.06,
            pixel_noise: 0.012,
            max_distance: 150.0,
        }
    }
}

/// KITTI sequence 00 `P2` intrinsics and image size (`calib.txt`, 1241x376 images).
pub const KITTI_P2: [f64; 4] = [718.856, 718.856, 607.1928, 185.2157];
/// KITTI sequence 00 image size, pixels.
pub const KITTI_SIZE: [u32; 2] = [1241, 376];

impl SceneParams {
    /// Read a `scene.toml` (every field optional).
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::io(path, e))?;
        toml::from_str(&text).map_err(|e| SimError::Parse {
            path: path.into(),
            msg: e.to_string(),
        })
    }

    /// The TOML text of these parameters.
    pub fn to_toml(&self) -> Result<String, SimError> {
        toml::to_string(self)
            .map_err(|e| SimError::Invalid(format!("cannot serialise params: {e}")))
    }

    /// A copy with every `None` filled from the lidar preset and the camera defaults, validated.
    pub fn resolved(&self) -> Result<Self, SimError> {
        let mut p = self.clone();
        let preset = LidarPreset::by_name(&p.lidar.sensor)?;
        let l = &mut p.lidar;
        l.elevations_deg
            .get_or_insert_with(|| preset.elevations_deg.clone());
        l.azimuth_steps.get_or_insert(preset.azimuth_steps);
        l.max_range.get_or_insert(preset.max_range);
        l.range_noise.get_or_insert(preset.range_noise);
        let c = &mut p.camera;
        if c.intrinsics.is_none() {
            // Scale about pixel edges: a pixel-centre coordinate u maps to (u + 0.5) s - 0.5.
            let sx = c.width as f64 / KITTI_SIZE[0] as f64;
            let sy = c.height as f64 / KITTI_SIZE[1] as f64;
            let [fx, fy, cx, cy] = KITTI_P2;
            c.intrinsics = Some([
                fx * sx,
                fy * sy,
                (cx + 0.5) * sx - 0.5,
                (cy + 0.5) * sy - 0.5,
            ]);
        }
        p.validate()?;
        Ok(p)
    }

    /// Check every range; called by [`Self::resolved`].
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Invalid(m));
        if !(1..=100_000).contains(&self.frames) {
            return bad(format!("frames = {} must be in [1, 100000]", self.frames));
        }
        let r = &self.road;
        if !(r.max_grade >= 0.0 && r.max_grade <= 0.08) {
            return bad(format!(
                "road.max_grade = {} must be in [0, 0.08]",
                r.max_grade
            ));
        }
        if !(r.lane_width > 1.0 && r.lane_width < 10.0) {
            return bad(format!(
                "road.lane_width = {} m must be in (1, 10)",
                r.lane_width
            ));
        }
        if !(r.min_radius >= 20.0 && r.max_radius >= r.min_radius) {
            return bad(format!(
                "road radii [{}, {}] m: need 20 <= min_radius <= max_radius",
                r.min_radius, r.max_radius
            ));
        }
        if !(r.curb_height[0] >= 0.0
            && r.curb_height[1] >= r.curb_height[0]
            && r.curb_height[1] <= 0.5)
        {
            return bad(format!(
                "road.curb_height = {:?} m must be ordered within [0, 0.5]",
                r.curb_height
            ));
        }
        if !(r.sidewalk_width[0] > 0.0 && r.sidewalk_width[1] >= r.sidewalk_width[0]) {
            return bad(format!(
                "road.sidewalk_width = {:?} m must be positive and ordered",
                r.sidewalk_width
            ));
        }
        if !(r.straight_length[0] >= 10.0 && r.straight_length[1] >= r.straight_length[0]) {
            return bad(format!(
                "road.straight_length = {:?} m: need 10 <= min <= max",
                r.straight_length
            ));
        }
        if !(r.camber >= 0.0 && r.camber <= 0.06) {
            return bad(format!("road.camber = {} must be in [0, 0.06]", r.camber));
        }
        if !(r.terrain_roughness >= 0.0 && r.terrain_roughness <= 0.3) {
            return bad(format!(
                "road.terrain_roughness = {} m must be in [0, 0.3]",
                r.terrain_roughness
            ));
        }
        if !(r.grass_height >= 0.0 && r.grass_height <= 0.3) {
            return bad(format!(
                "road.grass_height = {} m must be in [0, 0.3]",
                r.grass_height
            ));
        }
        if r.intersection_spacing.is_nan() || r.intersection_spacing <= 50.0 {
            return bad(format!(
                "road.intersection_spacing = {} m must exceed 50",
                r.intersection_spacing
            ));
        }
        self.validate_road_kinds()?;
        let e = &self.ego;
        if e.lane >= r.lanes {
            return bad(format!(
                "ego.lane = {} must be below road.lanes = {}",
                e.lane, r.lanes
            ));
        }
        if !(e.speed >= 0.0 && e.speed < 60.0 && e.frame_rate > 0.0 && e.start >= 0.0) {
            return bad(format!(
                "ego speed {} m/s, frame_rate {} Hz, start {} m out of range",
                e.speed, e.frame_rate, e.start
            ));
        }
        let l = &self.lidar;
        if let Some(el) = &l.elevations_deg {
            if el.is_empty() || el.iter().any(|a| a.is_nan() || a.abs() >= 90.0) {
                return bad("lidar.elevations_deg must be non-empty, each within (-90, 90)".into());
            }
        }
        if matches!(l.azimuth_steps, Some(n) if !(16..=20000).contains(&n)) {
            return bad(format!(
                "lidar.azimuth_steps = {:?} must be in [16, 20000]",
                l.azimuth_steps
            ));
        }
        if matches!(l.max_range, Some(m) if !(m > l.min_range && m <= 1000.0)) {
            return bad(format!(
                "lidar.max_range = {:?} m must exceed min_range {}",
                l.max_range, l.min_range
            ));
        }
        let prob = |v: f64| (0.0..=1.0).contains(&v);
        if !(prob(l.dropout)
            && prob(l.dropout_far)
            && l.intensity_noise >= 0.0
            && l.beam_gain_sd >= 0.0
            && l.beam_offset_sd >= 0.0)
        {
            return bad(
                "lidar.dropout, dropout_far must be in [0, 1], intensity_noise, beam_gain_sd and beam_offset_sd >= 0".into(),
            );
        }
        if !(l.mount_height > 0.3
            && l.mount_height < 5.0
            && l.tilt_deg.abs() < 45.0
            && l.roll_deg.abs() < 45.0)
        {
            return bad(format!(
                "lidar mount_height {} m / tilt {} deg / roll {} deg out of range",
                l.mount_height, l.tilt_deg, l.roll_deg
            ));
        }
        let c = &self.camera;
        if !(8..=8192).contains(&c.width) || !(8..=8192).contains(&c.height) {
            return bad(format!(
                "camera image {}x{} must be 8..8192 in each axis",
                c.width, c.height
            ));
        }
        if let Some([fx, fy, _, _]) = c.intrinsics {
            if !(fx > 0.0 && fy > 0.0) {
                return bad(format!(
                    "camera.intrinsics focal lengths {fx}, {fy} must be positive"
                ));
            }
        }
        let o = &self.objects;
        if ![
            o.parked_car_fill,
            o.building_probability,
            o.fence_probability,
        ]
        .into_iter()
        .all(prob)
            || o.pole_spacing <= 1.0
            || o.pedestrians < 0.0
            || o.trees < 0.0
            || o.oncoming_cars < 0.0
            || !(o.moving_cars >= 0.0 && o.moving_cars <= 50.0)
            || !(o.moving_speed[0] > 0.0
                && o.moving_speed[0] <= o.moving_speed[1]
                && o.moving_speed[1] < 100.0)
        {
            return bad(
                "objects: probabilities in [0, 1], pole_spacing > 1 m, densities >= 0, moving_cars in [0, 50] per 100 m, 0 < moving_speed[0] <= moving_speed[1] < 100 m/s".into(),
            );
        }
        if matches!(o.guard_rail_offset, Some(d) if !(0.0..=10.0).contains(&d)) {
            return bad(format!(
                "objects.guard_rail_offset = {:?} m must be in [0, 10]",
                o.guard_rail_offset
            ));
        }
        if !(self.render.max_distance > 1.0 && self.render.sun_elevation_deg.abs() <= 90.0) {
            return bad(
                "render.max_distance must exceed 1 m, sun elevation within [-90, 90]".into(),
            );
        }
        Ok(())
    }

    /// Check the lane, shoulder, curb-kind, sidewalk and surface parameters of the road.
    fn validate_road_kinds(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Invalid(m));
        let r = &self.road;
        if !(1..=5).contains(&r.lanes) {
            return bad(format!("road.lanes = {} must be in [1, 5]", r.lanes));
        }
        if !(r.shoulder_width >= 0.0 && r.shoulder_width <= 5.0) {
            return bad(format!(
                "road.shoulder_width = {} m must be in [0, 5]",
                r.shoulder_width
            ));
        }
        let mut total = 0.0;
        for (k, c) in r.curb_kinds.iter().enumerate() {
            if !(c.probability >= 0.0
                && c.height[0] >= 0.0
                && c.height[1] >= c.height[0]
                && c.height[1] <= 0.5)
            {
                return bad(format!(
                    "road.curb_kinds[{k}]: probability {} must be >= 0, height {:?} m ordered within [0, 0.5]",
                    c.probability, c.height
                ));
            }
            total += c.probability;
        }
        if total > 1.0 + 1e-9 {
            return bad(format!(
                "road.curb_kinds: probabilities sum to {total}, at most 1"
            ));
        }
        let [lo, hi] = r.driveway_curb_height;
        if !(r.driveways_per_100m >= 0.0
            && r.driveways_per_100m <= 20.0
            && lo >= 0.0
            && hi >= lo
            && hi <= 0.5)
        {
            return bad(format!(
                "road.driveways_per_100m = {} must be in [0, 20], driveway_curb_height = {:?} m ordered within [0, 0.5]",
                r.driveways_per_100m, r.driveway_curb_height
            ));
        }
        if !(0.0..=1.0).contains(&r.sidewalk_probability) {
            return bad(format!(
                "road.sidewalk_probability = {} must be in [0, 1]",
                r.sidewalk_probability
            ));
        }
        if !(r.surface_roughness >= 0.0 && r.surface_roughness <= 0.1) {
            return bad(format!(
                "road.surface_roughness = {} m must be in [0, 0.1]",
                r.surface_roughness
            ));
        }
        Ok(())
    }

    /// Length of road the drive needs: start, the distance driven, and 250 m ahead (100 m more
    /// than the sensors see, so the route's far end never shows), metres.
    pub fn route_length(&self) -> f64 {
        let driven = self.ego.speed / self.ego.frame_rate * self.frames.saturating_sub(1) as f64;
        self.ego.start + driven + 250.0
    }
}
