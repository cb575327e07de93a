//! Point clouds, their file formats, and the classical (non-neural) road labeller.
//!
//! - [`cloud`]: the [`PointCloud`] type shared by every stage.
//! - [`io`]: readers and writers for KITTI `.bin`, nuScenes `.pcd.bin`, PLY, PCD and
//!   SemanticKITTI `.label` files.
//! - [`accumulate`]: labels from neighbouring scans of a drive (poses, free-space test for
//!   moving objects, nearest-neighbour voting).
//! - [`classes`]: the SemanticKITTI class ids the tool reads and writes.

pub mod accumulate;
pub mod classes;
pub mod cloud;
pub mod io;
pub mod label;

pub use cloud::PointCloud;
pub use io::{
    read_cloud, read_cloud_with, write_cloud, FormatError, NonFinite, ReadOptions, ReadReport,
};
