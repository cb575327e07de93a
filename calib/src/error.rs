//! The error type of every parser and writer in this crate.
//!
//! Every variant names the file it is about; where a key of the file is involved it names the
//! key and what was expected, so a message alone tells the user what to fix, e.g.
//! `` `calib.txt`: key `Tr`: expected 12 numbers, found 9 ``.

use std::path::PathBuf;

/// Largest accepted deviation of a parsed rotation from a true rotation, both for
/// `|det R - 1|` and for the largest entry of `|R^T R - I|`.
///
/// KITTI's matrices are rigid only to a few parts in 10^4 (they were printed with 7 significant
/// digits after a least-squares fit), so the tolerance is loose enough for them and tight
/// enough to reject a transposed-and-scaled, sheared, mirrored or zero matrix.
pub const ROTATION_TOLERANCE: f64 = 1e-2;

/// Errors of the calibration parsers and writers.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    /// The file could not be read or written.
    #[error("`{path}`: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file holds nothing (or only blank lines).
    #[error("`{path}`: file is empty")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A key the format requires is absent.
    #[error("`{path}`: missing key `{key}`")]
    MissingKey {
        /// The file.
        path: PathBuf,
        /// The key that was looked for.
        key: String,
    },
    /// A key holds the wrong number of values.
    #[error("`{path}`: key `{key}`: expected {expected}, found {found}")]
    WrongCount {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// What was expected, in words ("12 numbers", "9 or 16 numbers").
        expected: String,
        /// How many values were found.
        found: usize,
    },
    /// A value that should be a number is not one.
    #[error("`{path}`: key `{key}`: `{token}` is not a number")]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// The offending text.
        token: String,
    },
    /// The rotation part of a transform is not a rotation within [`ROTATION_TOLERANCE`].
    #[error(
        "`{path}`: `{key}`: rotation part is not a rotation (det {det}, |R^T R - I| = {ortho:.3e}; \
         tolerance {tol:e})"
    )]
    NotRotation {
        /// The file.
        path: PathBuf,
        /// The key holding the matrix.
        key: String,
        /// Determinant of the 3x3 part.
        det: f64,
        /// Largest entry of `|R^T R - I|`.
        ortho: f64,
        /// The tolerance applied ([`ROTATION_TOLERANCE`]).
        tol: f64,
    },
    /// A matrix has the right size but not the required structure (a 4x4 whose last row is not
    /// `0 0 0 1`, a projection matrix that is not `K [I | t]`, a singular intrinsic matrix ...).
    #[error("`{path}`: `{key}`: {what}")]
    BadMatrix {
        /// The file.
        path: PathBuf,
        /// The key holding the matrix.
        key: String,
        /// What is wrong, in words.
        what: String,
    },
    /// A value is out of range or inconsistent (an image size of zero in one axis, a camera
    /// name used twice, ...).
    #[error("`{path}`: {what}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, in words.
        what: String,
    },
    /// JSON or TOML syntax or structure error.
    #[error("`{path}`: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// [`crate::load`] could not tell which calibration format a path holds.
    #[error("`{path}`: unknown calibration format ({why})")]
    UnknownFormat {
        /// The file or folder.
        path: PathBuf,
        /// What was looked for.
        why: String,
    },
    /// A camera name that the rig does not hold.
    #[error("no camera `{name}` in the rig (cameras: {available})")]
    UnknownCamera {
        /// The name asked for.
        name: String,
        /// The names the rig holds, comma separated.
        available: String,
    },
}

impl CalibError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        CalibError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn missing(path: impl Into<PathBuf>, key: &str) -> Self {
        CalibError::MissingKey {
            path: path.into(),
            key: key.to_string(),
        }
    }
    pub(crate) fn bad_matrix(path: impl Into<PathBuf>, key: &str, what: impl Into<String>) -> Self {
        CalibError::BadMatrix {
            path: path.into(),
            key: key.to_string(),
            what: what.into(),
        }
    }
    pub(crate) fn invalid(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        CalibError::Invalid {
            path: path.into(),
            what: what.into(),
        }
    }
}
