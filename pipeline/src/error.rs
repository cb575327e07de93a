//! [`PipelineError`]: what can stop a frame or a drive, naming the file.

use std::path::PathBuf;

/// What went wrong labelling a drive (a frame's error is reported and the others go on; the
/// others stop the drive).
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The drive could not be read.
    #[error(transparent)]
    Drive(#[from] drives::DriveError),
    /// A scan file or label file could not be read or written.
    #[error(transparent)]
    Format(#[from] autolabel::io::FormatError),
    /// The labeller refused a scan.
    #[error("labelling {scan}: {source}")]
    Label {
        /// The scan.
        scan: String,
        /// The labeller's error.
        source: autolabel::label::LabelError,
    },
    /// Labelling a scan with its neighbours failed.
    #[error("labelling {scan} with its neighbouring scans: {source}")]
    Accumulate {
        /// The scan.
        scan: String,
        /// The accumulator's error.
        source: autolabel::accumulate::AccumulateError,
    },
    /// A scan without points.
    #[error("{scan}: the scan holds no points")]
    Empty {
        /// The scan.
        scan: String,
    },
    /// An output could not be written (or its folder created).
    #[error("writing {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A per-frame stats file of the output folder is not one.
    #[error("{}: not a stats file: {source}", path.display())]
    Stats {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// The drive's poses could not be read.
    #[error("reading the poses of {}: {source}", path.display())]
    Poses {
        /// The drive or sequence folder.
        path: PathBuf,
        /// The reader's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A frame of a drive with `poses.txt` whose name is not its line number.
    #[error("{scan}: frame name `{name}` is not a frame number; --accumulate pairs scans with the lines of {} by number (000000.bin, 000001.bin, ...)", poses.display())]
    FrameNumber {
        /// The scan.
        scan: String,
        /// Its frame name.
        name: String,
        /// The poses file.
        poses: PathBuf,
    },
}

impl PipelineError {
    pub(crate) fn write(path: &std::path::Path, source: std::io::Error) -> Self {
        PipelineError::Write {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Writes `path` atomically with the project's one writer ([`durable::write_atomic`]).
pub(crate) fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<(), PipelineError> {
    durable::write_atomic(path, bytes).map_err(|e| PipelineError::write(path, e))
}
