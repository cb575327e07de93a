//! Point clouds, their file formats, and the classical (non-neural) road labeller.
//!
//! - [`cloud`]: the [`PointCloud`] type shared by every stage.
//! - [`io`]: readers and writers for KITTI `.bin`, nuScenes `.pcd.bin`, PLY, PCD and
//!   SemanticKITTI `.label` files.
//! - [`classes`]: the SemanticKITTI class ids the tool reads and writes.

pub mod classes;
pub mod cloud;

pub use cloud::PointCloud;
