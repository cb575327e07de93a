//! Camera models, lidar-camera rigs and calibration file parsers.
//!
//! - [`camera`]: [`Camera`], [`Rig`] and the projection convention (pixel centres at integer
//!   coordinates, pixel = `(floor(u + 0.5), floor(v + 0.5))`); an image size of `0 x 0` means
//!   "unknown: taken from the image" ([`Camera::has_size`], [`Rig::set_image_size`]).
//! - [`projector`]: [`Projector`], the per-frame fast path ([`Camera::projector`]).
//! - [`load`]: reads any supported format, detected from the path and contents:
//!   KITTI odometry and object / road ([`kitti`]), KITTI raw and KITTI-360 ([`kitti_raw`]),
//!   nuScenes / mmdetection3d JSON ([`json`]) and our TOML rig ([`rig_toml`], example in
//!   `calib/examples/rig.toml`). [`kitti::write_odometry`] and [`rig_toml::write`] write.
//! - [`poses`]: [`Poses`], per-frame lidar poses of a drive (KITTI odometry `poses.txt` + `Tr`).
//! - [`CalibError`]: every error names the file, and the key and what was expected.
//!
//! Camera names are what users type: `image_0`..`image_3` (KITTI odometry / object),
//! `image_00`..`image_03` and `image_00_raw`.. (KITTI raw, KITTI-360), `CAM_FRONT` ...
//! (nuScenes), or whatever the TOML file says.
//!
//! ```no_run
//! let mut rig = calib::load("kitti-object/training/calib/000000.txt".as_ref())?;
//! rig.set_image_size("image_2", 1224, 370)?; // KITTI files carry no image size
//! let proj = rig.get("image_2")?.projector();
//! let pixel = proj.pixel([10.0, 1.0, -1.5]); // Some((col, row)) when inside the image
//! # Ok::<(), calib::CalibError>(())
//! ```
//!
//! # The TOML rig format
//! One `[[camera]]` table per camera; see [`rig_toml`] for every key. This is
//! `calib/examples/rig.toml` (the KITTI object frame 000000 rig, tested to load and to
//! project like the KITTI file it was written from):
//!
#![doc = concat!("```toml\n", include_str!("../examples/rig.toml"), "```")]

pub mod camera;
pub mod error;
pub mod geometry;
pub mod json;
pub mod kitti;
pub mod kitti_raw;
mod load;
pub mod poses;
pub mod projector;
pub mod rig_toml;
pub mod text;

pub use camera::{Camera, Distortion, Projection, Rig};
pub use error::{CalibError, ROTATION_TOLERANCE};
pub use load::{detect, load, load_kitti360, load_kitti_raw, Format};
pub use poses::Poses;
pub use projector::Projector;
