//! Procedural driving scenes with a lidar model and a camera renderer, ground truth in both
//! domains: every lidar point carries its SemanticKITTI class, every image has a dense road
//! mask, and both sensors see the same scene from different places.
//!
//! - [`params`]: [`SceneParams`], every parameter of a drive (written as `scene.toml`).
//! - [`family`]: [`Family`], named kinds of drive (urban, highway, rural, offroad, hills)
//!   that draw a [`SceneParams`] per seed.
//! - [`route`], [`ground`]: the main road (curves, grades, dips, ramps) and the analytic
//!   height field around it (camber, lane markings, parking bays, curbs, sidewalks, crossing
//!   roads, rough terrain), intersected by ray marching.
//! - [`objects`]: cars, pedestrians, poles, fences, buildings and trees as `parry3d` shapes
//!   in a BVH.
//! - [`moving`]: vehicles that move between frames (moving-car, 252).
//! - [`scene`]: [`Scene`], one ray cast for both sensors, and the ego trajectory.
//! - [`lidar`]: presets ([`lidar::PRESET_NAMES`]) and the scan.
//! - [`camera`], [`render`]: the camera model and the rendered image and road mask.
//! - [`output`]: the KITTI odometry layout on disk ([`write_sequence`]).
//!
//! ```no_run
//! let params = simulate::SceneParams { frames: 2, ..Default::default() };
//! let stats = simulate::write_sequence(&params, "out".as_ref(), &|| {})?;
//! # Ok::<(), simulate::SimError>(())
//! ```

pub mod camera;
pub mod driveway;
pub mod error;
pub mod family;
pub mod ground;
pub mod lidar;
pub mod moving;
pub mod noise;
pub mod objects;
pub mod output;
pub mod params;
pub mod render;
pub mod route;
pub mod scene;

pub use camera::CameraModel;
pub use error::SimError;
pub use family::{Family, FAMILY_NAMES};
pub use lidar::{LidarPreset, Scan, PRESET_NAMES};
pub use output::{simulate_frame, write_sequence, Frame, FrameStats};
pub use params::SceneParams;
pub use scene::{Hit, Scene, Surface};
