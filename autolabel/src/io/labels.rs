//! SemanticKITTI `.label`: one little-endian uint32 per point, in scan order;
//! class id = low 16 bits, instance id = high 16 bits (see [`crate::classes`]).

use super::{read_bytes, write_atomic, FormatError};
use std::path::Path;

const FORMAT: &str = "SemanticKITTI .label";

/// Read a `.label` file as raw entries (use [`crate::classes::class_of`] for the class).
pub fn read_labels(path: impl AsRef<Path>) -> Result<Vec<u32>, FormatError> {
    let path = path.as_ref();
    let bytes = read_bytes(path, FORMAT)?;
    parse_labels(path, &bytes)
}

/// Parse the bytes of a `.label` file; `path` only names the file in errors.
pub fn parse_labels(path: &Path, bytes: &[u8]) -> Result<Vec<u32>, FormatError> {
    if !bytes.len().is_multiple_of(4) {
        return Err(FormatError::BadSize {
            path: path.to_path_buf(),
            size: bytes.len() as u64,
            record: 4,
            format: FORMAT,
            layout: "1 x uint32",
        });
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// Read the labels of the scan `scan_path`, which has `n_points` points: a count mismatch is
/// [`FormatError::CountMismatch`], naming both files and both counts.
pub fn read_labels_for(
    label_path: impl AsRef<Path>,
    scan_path: impl AsRef<Path>,
    n_points: usize,
) -> Result<Vec<u32>, FormatError> {
    let label_path = label_path.as_ref();
    let labels = read_labels(label_path)?;
    if labels.len() != n_points {
        return Err(FormatError::CountMismatch {
            path: label_path.to_path_buf(),
            scan_path: scan_path.as_ref().to_path_buf(),
            labels: labels.len(),
            points: n_points,
        });
    }
    Ok(labels)
}

/// The bytes of a `.label` file.
pub fn encode_labels(labels: &[u32]) -> Vec<u8> {
    labels.iter().flat_map(|l| l.to_le_bytes()).collect()
}

/// Write a `.label` file atomically.
pub fn write_labels(path: impl AsRef<Path>, labels: &[u32]) -> Result<(), FormatError> {
    write_atomic(path.as_ref(), &encode_labels(labels))
}
