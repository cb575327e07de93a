//! [`DriveError`]: every error names the file or folder and what is wrong with it.

use std::path::PathBuf;

/// What went wrong opening or reading a drive.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// The folder is not a drive of the layout asked for (or of any known layout).
    #[error("`{}`: {what}", path.display())]
    Layout {
        /// The folder or file.
        path: PathBuf,
        /// What was expected and not found.
        what: String,
    },
    /// A file could not be read.
    #[error("`{}`: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A file of the drive is malformed.
    #[error("`{}`: {what}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A calibration file could not be read.
    #[error(transparent)]
    Calib(#[from] calib::CalibError),
    /// A scan file could not be read.
    #[error(transparent)]
    Scan(#[from] autolabel::io::FormatError),
    /// A LAS / LAZ file could not be read.
    #[error("`{}`: LAS: {source}", path.display())]
    Las {
        /// The file.
        path: PathBuf,
        /// The las crate's error.
        source: Box<las::Error>,
    },
    /// An MCAP bag could not be read.
    #[error("`{}`: MCAP: {source}", path.display())]
    Mcap {
        /// The bag.
        path: PathBuf,
        /// The mcap crate's error.
        source: Box<mcap::McapError>,
    },
    /// An image could not be decoded.
    #[error("`{}`: image: {source}", path.display())]
    Image {
        /// The file (or bag) holding it.
        path: PathBuf,
        /// The decoder's error.
        source: image::ImageError,
    },
    /// A frame index past the end of the drive, or a camera the drive does not have.
    #[error("frame {frame}: {what}")]
    NoSuch {
        /// The frame index or name.
        frame: String,
        /// What is missing.
        what: String,
    },
}

impl DriveError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        DriveError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn invalid(path: &std::path::Path, what: impl Into<String>) -> Self {
        DriveError::Invalid {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }

    pub(crate) fn layout(path: &std::path::Path, what: impl Into<String>) -> Self {
        DriveError::Layout {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }
}
