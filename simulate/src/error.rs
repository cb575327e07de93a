//! Errors of the simulator.

use std::path::PathBuf;

/// Everything that can go wrong while simulating or writing a sequence.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A parameter is out of range or inconsistent.
    #[error("invalid scene parameters: {0}")]
    Invalid(String),
    /// An unknown lidar preset name.
    #[error("unknown lidar preset `{name}` (known: {known})")]
    UnknownSensor {
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// An unknown scene family name.
    #[error("unknown scene family `{name}` (known: {known})")]
    UnknownFamily {
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A scene file could not be parsed.
    #[error("cannot parse scene file {path}: {msg}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        msg: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An output file could not be written (the writer's error).
    #[error("cannot write {path}: {msg}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What the writer said.
        msg: String,
    },
    /// An image could not be encoded.
    #[error("cannot write image {path}: {msg}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What the encoder said.
        msg: String,
    },
}

impl SimError {
    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        SimError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
