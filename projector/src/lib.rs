//! Projects labelled lidar scans into camera images: the sparse supervision of "Lidar
//! Annotation Is All You Need" (Sharafutdinov et al., 2023).
//!
//! - [`project_frame`]: one scan (+ optional SemanticKITTI labels) into one camera, giving the
//!   road mask, the all-points (loss) mask, the kept points with their pixels and per-frame counts;
//!   the z-buffer occlusion filter is described in [`frame`].
//! - [`ProjectParams`]: minimum depth, occlusion filter, dilation (serde/TOML).
//!
//! Per-point projection goes through [`calib::Projector`] (the matrices composed once per frame,
//! f64 arithmetic from the f32 coordinates, so pixels match an f64 numpy `P * R0 * Tr * x`).

pub mod dataset;
mod dilate;
pub mod error;
pub mod frame;
pub mod params;

pub use error::ProjectError;
pub use frame::{project_frame, FrameCounts, FrameMasks, PointPixel};
pub use params::{DilateTarget, ProjectParams};
