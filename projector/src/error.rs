//! Errors of the projection of one frame.

use thiserror::Error;

/// Why a frame could not be projected.
#[derive(Debug, Error)]
pub enum ProjectError {
    /// A parameter is out of range.
    #[error("projection parameter `{field}` = {value}: expected {expected}")]
    Params {
        /// Field name.
        field: &'static str,
        /// The value given.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A TOML parameter document could not be parsed.
    #[error("projection parameters: {0}")]
    Toml(String),
    /// The label array does not have one entry per point.
    #[error("labels: {labels} entries for a scan of {points} points")]
    LabelCount {
        /// Number of labels.
        labels: usize,
        /// Number of points.
        points: usize,
    },
    /// The camera has no image size (0 x 0 means "take it from the image"; set it first).
    #[error("camera `{camera}`: image size unknown (0 x 0); set it from the image first")]
    NoImageSize {
        /// Camera name.
        camera: String,
    },
    /// The point cloud's coordinate arrays differ in length.
    #[error("point cloud is inconsistent: fields of different lengths")]
    InconsistentCloud,
}
