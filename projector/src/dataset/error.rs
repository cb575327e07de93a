//! Errors of building a dataset: fatal ones (the drive cannot be read at all) and per-frame ones
//! (the frame is reported and the batch goes on).

use std::path::PathBuf;

use thiserror::Error;

/// An error that stops the whole run.
#[derive(Debug, Error)]
pub enum DatasetError {
    /// The drive folder has no `velodyne/` (or no scan in it).
    #[error("drive `{drive}`: {what}")]
    Drive {
        /// The drive folder.
        drive: PathBuf,
        /// What is missing.
        what: String,
    },
    /// The calibration could not be read.
    #[error("calibration: {0}")]
    Calib(#[from] calib::CalibError),
    /// No camera to project into.
    #[error("{0}")]
    Cameras(String),
    /// Invalid parameters.
    #[error(transparent)]
    Params(#[from] crate::ProjectError),
    /// An output could not be written.
    #[error("`{path}`: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The drive could not be opened (any layout of [`drives`]).
    #[error(transparent)]
    Open(drives::DriveError),
}

impl From<drives::DriveError> for DatasetError {
    fn from(e: drives::DriveError) -> Self {
        match e {
            drives::DriveError::Calib(c) => DatasetError::Calib(c),
            other => DatasetError::Open(other),
        }
    }
}

/// Why one frame failed. Every message starts with the frame name.
#[derive(Debug, Error)]
pub enum FrameError {
    /// The scan could not be read.
    #[error("frame {frame}: {source}")]
    Cloud {
        /// Frame name.
        frame: String,
        /// The reader's error (names the file).
        source: autolabel::FormatError,
    },
    /// The labels could not be read or do not match the scan.
    #[error("frame {frame}: labels: {source}")]
    Labels {
        /// Frame name.
        frame: String,
        /// The reader's error (names the files and both counts).
        source: autolabel::FormatError,
    },
    /// The label file is missing.
    #[error("frame {frame}: no label file `{path}`")]
    NoLabels {
        /// Frame name.
        frame: String,
        /// Where it was looked for.
        path: PathBuf,
    },
    /// The frame's calibration could not be read.
    #[error("frame {frame}: calibration: {source}")]
    Calib {
        /// Frame name.
        frame: String,
        /// The parser's error (names the file).
        source: calib::CalibError,
    },
    /// The calibration has no camera of that name.
    #[error("frame {frame}: calibration `{calib}` has no camera `{camera}` (it has: {available})")]
    MissingCamera {
        /// Frame name.
        frame: String,
        /// Camera asked for.
        camera: String,
        /// Calibration file.
        calib: PathBuf,
        /// Cameras it has, comma separated.
        available: String,
    },
    /// No image for the camera.
    #[error("frame {frame}: camera `{camera}`: no image `{path}` (.png, .jpg or .jpeg)")]
    MissingImage {
        /// Frame name.
        frame: String,
        /// Camera name.
        camera: String,
        /// Path looked for (without extension).
        path: PathBuf,
    },
    /// The image size differs from the calibration's.
    #[error(
        "frame {frame}: camera `{camera}`: image `{path}` is {width}x{height} but the calibration says {calib_width}x{calib_height}"
    )]
    ImageSize {
        /// Frame name.
        frame: String,
        /// Camera name.
        camera: String,
        /// The image.
        path: PathBuf,
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
        /// Calibrated width, pixels.
        calib_width: u32,
        /// Calibrated height, pixels.
        calib_height: u32,
    },
    /// A dense ground-truth mask has another size than the image.
    #[error("frame {frame}: ground truth `{path}` is {width}x{height}, the image {image_width}x{image_height}")]
    GtSize {
        /// Frame name.
        frame: String,
        /// The mask.
        path: PathBuf,
        /// Mask width.
        width: u32,
        /// Mask height.
        height: u32,
        /// Image width.
        image_width: u32,
        /// Image height.
        image_height: u32,
    },
    /// An image (camera image or mask) could not be decoded or encoded.
    #[error("frame {frame}: `{path}`: {source}")]
    Image {
        /// Frame name.
        frame: String,
        /// The file.
        path: PathBuf,
        /// The codec's error.
        source: image::ImageError,
    },
    /// Projection failed.
    #[error("frame {frame}: camera `{camera}`: {source}")]
    Project {
        /// Frame name.
        frame: String,
        /// Camera name.
        camera: String,
        /// The projection error.
        source: crate::ProjectError,
    },
    /// An output could not be written or read back.
    #[error("frame {frame}: `{path}`: {source}")]
    Io {
        /// Frame name.
        frame: String,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The drive could not give the frame's scan, image or calibration.
    #[error("frame {frame}: {source}")]
    Read {
        /// Frame name.
        frame: String,
        /// The drive's error.
        source: drives::DriveError,
    },
}
