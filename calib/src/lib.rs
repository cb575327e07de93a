//! Camera models, lidar-camera rigs and calibration file parsers.
//!
//! See [`camera`] for the projection convention (pixel centres at integer coordinates).

pub mod camera;

pub use camera::{Camera, Distortion, Projection, Rig};
