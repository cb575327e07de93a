//! Spinning lidar presets (beam elevation tables, firings per revolution, range, noise) and
//! the scan of a scene: one ray per beam and firing, range noise, dropout, and intensity by
//! material and incidence angle. Every point carries the class of the surface it hit.

use autolabel::{classes, PointCloud};

use crate::error::SimError;
use crate::ground::GroundMaterial;
use crate::noise;
use crate::objects::ObjectMaterial;
use crate::scene::{Scene, Surface};

/// Names of the presets, as `--sensor` takes them: the one sensor registry, the labeller's
/// (every name has a simulated lidar below; `tests/params.rs` checks it).
pub use autolabel::label::presets::PRESET_NAMES;

/// A lidar model.
#[derive(Debug, Clone, PartialEq)]
pub struct LidarPreset {
    /// Preset name.
    pub name: &'static str,
    /// Beam elevations, degrees (any order).
    pub elevations_deg: Vec<f64>,
    /// Firings per revolution at 10 Hz.
    pub azimuth_steps: u32,
    /// Maximum range, metres.
    pub max_range: f64,
    /// Range noise, one standard deviation, metres (about half the datasheet accuracy).
    pub range_noise: f64,
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

// Velodyne VLP-32C and Hesai Pandar64 beam elevations: the manuals' tables, shared with the
// labeller's presets (which size their fine cells from them).
use autolabel::label::presets::{PANDAR64_BEAMS_DEG as PANDAR64, VLP32C_BEAMS_DEG as VLP32C};

/// RoboSense RS-Helios-32 (5515 variant: +15 to -55 degrees, denser near the horizon).
/// Approximation: the per-beam table of the user guide was not available here; the spacing
/// is 2 degrees above the horizon, 1.33 degrees within +-8, 2 degrees to -26, then widening.
const HELIOS32: [f64; 32] = [
    15.0, 13.0, 11.0, 9.0, 7.0, 5.5, 4.0, 2.67, 1.33, 0.0, -1.33, -2.67, -4.0, -5.33, -6.67, -8.0,
    -10.0, -12.0, -14.0, -16.0, -18.0, -20.0, -22.0, -24.0, -26.0, -28.5, -31.0, -34.0, -38.0,
    -43.0, -48.0, -55.0,
];

impl LidarPreset {
    /// The preset called `name` (one of [`PRESET_NAMES`]).
    pub fn by_name(name: &str) -> Result<LidarPreset, SimError> {
        let p = |name, el: Vec<f64>, steps, range, noise| LidarPreset {
            name,
            elevations_deg: el,
            azimuth_steps: steps,
            max_range: range,
            range_noise: noise,
        };
        Ok(match name {
            // HDL-64E S2 (KITTI): 26.9 degree field, upper block of 32 lasers +2 to -8.33 at
            // 1/3 degree, lower block of 32 lasers to -24.9 at about 1/2 degree; 0.1728 degree
            // azimuth steps at 10 Hz (2083 firings).
            "hdl-64e" => {
                let mut el = linspace(2.0, -8.33, 32);
                el.extend(linspace(-8.87, -24.9, 32));
                p("hdl-64e", el, 2083, 120.0, 0.02)
            }
            // VLP-16: -15 to +15 every 2 degrees, 0.2 degree at 10 Hz.
            "vlp-16" => p("vlp-16", linspace(-15.0, 15.0, 16), 1800, 100.0, 0.015),
            "vlp-32c" => p("vlp-32c", VLP32C.to_vec(), 1800, 200.0, 0.015),
            // Ouster OS1 (gen 1, 64 beams: 33.2 degree uniform field; 128 beams: 45 degrees).
            "os1-64" => p("os1-64", linspace(16.6, -16.6, 64), 1024, 120.0, 0.015),
            "os1-128" => p("os1-128", linspace(22.5, -22.5, 128), 1024, 120.0, 0.015),
            "rs-helios-32" => p("rs-helios-32", HELIOS32.to_vec(), 1800, 150.0, 0.01),
            "pandar64" => p("pandar64", PANDAR64.to_vec(), 1800, 200.0, 0.01),
            // HDL-32E: -30.67 to +10.67 every 4/3 degree, 0.16 degree at 10 Hz.
            "hdl-32e" => p("hdl-32e", linspace(-30.67, 10.67, 32), 2250, 100.0, 0.01),
            _ => {
                return Err(SimError::UnknownSensor {
                    name: name.into(),
                    known: PRESET_NAMES.join(", "),
                });
            }
        })
    }
}

/// One simulated scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// Points in the lidar frame (x forward, y left, z up), with intensity (0..1) and ring
    /// (0 = lowest beam).
    pub cloud: PointCloud,
    /// SemanticKITTI label per point: class in the low 16 bits, instance in the high 16.
    pub labels: Vec<u32>,
}

/// Lidar reflectivity (0..1) of a surface at normal incidence.
pub fn reflectivity(s: Surface, scene: &Scene) -> f64 {
    match s {
        Surface::Ground(m) => match m {
            GroundMaterial::Asphalt => 0.2,
            GroundMaterial::Paint => 0.75,
            GroundMaterial::ParkingAsphalt => 0.26,
            GroundMaterial::Concrete => 0.38,
            GroundMaterial::Grass => 0.32,
            GroundMaterial::Gravel => 0.28,
        },
        Surface::Object(i) => match scene.objects.items[i].material {
            ObjectMaterial::CarPaint => 0.3,
            ObjectMaterial::Glass => 0.06,
            ObjectMaterial::Person => 0.25,
            ObjectMaterial::Metal => 0.45,
            ObjectMaterial::Wood => 0.35,
            ObjectMaterial::Facade => 0.3,
            ObjectMaterial::Bark => 0.3,
            ObjectMaterial::Foliage => 0.4,
        },
    }
}

/// Scan the scene from the lidar pose of frame `frame`. Deterministic in
/// `(scene, frame)`; points are in firing order (azimuth-major, from behind, clockwise).
/// With `lidar.zero_intensity` every intensity is 0.
pub fn scan(scene: &Scene, frame: usize) -> Scan {
    let scene = &*scene.at_frame(frame);
    let l = &scene.params.lidar;
    let el = l.elevations_deg.as_deref().unwrap_or(&[]);
    let mut order: Vec<usize> = (0..el.len()).collect();
    order.sort_by(|&a, &b| el[a].total_cmp(&el[b]));
    let steps = l.azimuth_steps.unwrap_or(1800) as usize;
    let max_range = l.max_range.unwrap_or(100.0);
    let sigma = l.range_noise.unwrap_or(0.0);
    let pose = scene.lidar_pose(frame);
    let rot = pose.rotation.to_rotation_matrix();
    let o = pose.translation.vector;
    let origin = [o.x, o.y, o.z];
    let seed = noise::key(scene.params.seed, 0x11da, frame as u64, 0);
    let grass_height = scene.params.road.grass_height;
    let beams: Vec<(f64, f64)> = order
        .iter()
        .map(|&b| (el[b].to_radians().cos(), el[b].to_radians().sin()))
        .collect();
    // Each beam's gain, from the scene's seed (the same in every frame).
    let gains: Vec<f64> = order
        .iter()
        .map(|&b| {
            let k = noise::key(scene.params.seed, 0xbea_9a17, b as u64, 0);
            (1.0 + l.beam_gain_sd * noise::normal(k)).max(0.0)
        })
        .collect();
    // ... and its offset, from a stream of its own.
    let offsets: Vec<f64> = order
        .iter()
        .map(|&b| {
            let k = noise::key(scene.params.seed, 0x000f_f5e7, b as u64, 0);
            l.beam_offset_sd * noise::normal(k)
        })
        .collect();
    let cap = steps * beams.len();
    let (mut x, mut y, mut z) = (
        Vec::with_capacity(cap),
        Vec::with_capacity(cap),
        Vec::with_capacity(cap),
    );
    let (mut inten, mut ring, mut labels) = (
        Vec::with_capacity(cap),
        Vec::with_capacity(cap),
        Vec::with_capacity(cap),
    );
    for a in 0..steps {
        let az = std::f64::consts::PI - std::f64::consts::TAU * a as f64 / steps as f64;
        let (sa, ca) = az.sin_cos();
        for (r, &(ce, se)) in beams.iter().enumerate() {
            let dl = nalgebra::Vector3::new(ce * ca, ce * sa, se);
            let dw = rot * dl;
            let d = [dw.x, dw.y, dw.z];
            let Some(hit) = scene.cast(origin, d, 0.05, max_range, false) else {
                continue;
            };
            if hit.t < l.min_range {
                continue;
            }
            let k = noise::key(seed, a as u64, r as u64, 0);
            let frac = hit.t / max_range;
            if noise::uniform(k) < l.dropout + l.dropout_far * frac * frac {
                continue;
            }
            let t = hit.t + sigma * noise::normal(k ^ 1);
            let cosi = (hit.normal[0] * d[0] + hit.normal[1] * d[1] + hit.normal[2] * d[2]).abs();
            let i = reflectivity(hit.surface, scene) * (0.55 + 0.45 * cosi) * gains[r]
                + offsets[r]
                + l.intensity_noise * noise::normal(k ^ 2);
            // A return from grass comes from a blade the ray meets on its way down through
            // the sward, `rise` above the soil: on the ray, earlier by `rise` over the ray's
            // descent per metre towards the soil (at most 1 / GRAZING: a grazing ray runs
            // through the sward for metres). Like every return, it lies on its laser's ray.
            let rise = match hit.surface {
                Surface::Ground(GroundMaterial::Grass) if grass_height > 0.0 => {
                    grass_height * noise::uniform(k ^ 3)
                }
                _ => 0.0,
            };
            const GRAZING: f64 = 0.02;
            let t = if rise > 0.0 {
                let t = t - rise / cosi.max(GRAZING);
                if t < l.min_range {
                    continue;
                }
                t
            } else {
                t
            };
            let pt = t * dl;
            x.push(pt.x as f32);
            y.push(pt.y as f32);
            z.push(pt.z as f32);
            inten.push(if l.zero_intensity {
                0.0
            } else {
                i.clamp(0.0, 1.0) as f32
            });
            ring.push(r as u16);
            labels.push(classes::pack(hit.class, hit.instance));
        }
    }
    let mut cloud = PointCloud::from_xyz(x, y, z);
    cloud.intensity = Some(inten);
    cloud.ring = Some(ring);
    Scan { cloud, labels }
}
