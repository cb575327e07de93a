//! The error type of every reader and writer in [`crate::io`].

use std::path::PathBuf;

/// What went wrong reading or writing a point-cloud or label file. Every variant names the
/// file; the message says what is wrong with it.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The file could not be opened, read or written.
    #[error("`{}`: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file has 0 bytes.
    #[error("`{}`: the file is empty (0 bytes), expected a {format} file", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
        /// The format expected, e.g. "KITTI .bin".
        format: &'static str,
    },
    /// A fixed-record file whose size is not a whole number of records.
    #[error(
        "`{}`: size {size} bytes is not a multiple of {record} ({format}: {layout} per point)",
        path.display()
    )]
    BadSize {
        /// The file.
        path: PathBuf,
        /// File size, bytes.
        size: u64,
        /// Record size, bytes.
        record: usize,
        /// Format name, e.g. "KITTI .bin".
        format: &'static str,
        /// Record layout, e.g. "4 x float32".
        layout: &'static str,
    },
    /// The file name has none of the extensions the readers know.
    #[error(
        "`{}`: unknown point-cloud file extension (expected .bin, .pcd.bin, .ply or .pcd)",
        path.display()
    )]
    UnknownExtension {
        /// The file.
        path: PathBuf,
    },
    /// A malformed header (PLY, PCD).
    #[error("`{}`: bad {format} header: {what}", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// Format name.
        format: &'static str,
        /// What is wrong.
        what: String,
    },
    /// The data ends before all points the header declares.
    #[error(
        "`{}`: truncated {format} file: {what}",
        path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Format name.
        format: &'static str,
        /// What was expected and what was found.
        what: String,
    },
    /// A PCD field whose TYPE/SIZE combination is not a known scalar type.
    #[error(
        "`{}`: PCD field `{field}` has TYPE {ty} SIZE {size}, which is not one of \
         F4 F8 U1 U2 U4 U8 I1 I2 I4 I8",
        path.display()
    )]
    UnknownType {
        /// The file.
        path: PathBuf,
        /// The field's name.
        field: String,
        /// The TYPE letter as written.
        ty: String,
        /// The SIZE as written.
        size: String,
    },
    /// A field the reader needs (x, y or z) is not in the file.
    #[error("`{}`: {format} file has no `{field}` field", path.display())]
    MissingField {
        /// The file.
        path: PathBuf,
        /// Format name.
        format: &'static str,
        /// The missing field.
        field: &'static str,
    },
    /// A value in the point data is malformed (ascii text that is not a number, a ring index
    /// that is not an integer, corrupt compressed data, ...).
    #[error("`{}`: bad {format} data: {what}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// Format name.
        format: &'static str,
        /// What is wrong, with the point index or line where known.
        what: String,
    },
    /// A point with a NaN or infinite coordinate, under [`super::NonFinite::Reject`].
    #[error(
        "`{}`: point {index} has a non-finite coordinate {point:?} ({count} such points in the file)",
        path.display()
    )]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Index of the first such point.
        index: usize,
        /// Its coordinates.
        point: [f32; 3],
        /// How many points in the file have a non-finite coordinate.
        count: usize,
    },
    /// A label file whose entry count differs from its scan's point count.
    #[error(
        "`{}` has {labels} labels but its scan `{}` has {points} points",
        path.display(),
        scan_path.display()
    )]
    CountMismatch {
        /// The label file.
        path: PathBuf,
        /// The scan the labels belong to.
        scan_path: PathBuf,
        /// Entries in the label file.
        labels: usize,
        /// Points in the scan.
        points: usize,
    },
    /// Something the format cannot hold or the writer was given inconsistent input.
    #[error("`{}`: {what}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What cannot be done.
        what: String,
    },
}

impl FormatError {
    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            FormatError::Io { path, .. }
            | FormatError::Empty { path, .. }
            | FormatError::BadSize { path, .. }
            | FormatError::UnknownExtension { path }
            | FormatError::Header { path, .. }
            | FormatError::Truncated { path, .. }
            | FormatError::UnknownType { path, .. }
            | FormatError::MissingField { path, .. }
            | FormatError::Data { path, .. }
            | FormatError::NonFinite { path, .. }
            | FormatError::CountMismatch { path, .. }
            | FormatError::Unsupported { path, .. } => path,
        }
    }
}
