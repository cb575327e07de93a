//! Readers and writers for lidar point-cloud and label files.
//!
//! | file name | format | module |
//! |---|---|---|
//! | `*.pcd.bin` | nuScenes: little-endian float32 `x y z intensity ring`, 20 B/point | [`nuscenes`] |
//! | `*.bin` | KITTI velodyne: little-endian float32 `x y z intensity`, 16 B/point | [`kitti`] |
//! | `*.ply` | PLY, ascii or binary (either endianness), element `vertex` | [`ply`] |
//! | `*.pcd` | PCL PCD v0.7 (`DATA ascii`, `binary`, `binary_compressed`) | [`pcd`] |
//! | `*.label` | SemanticKITTI: little-endian uint32 per point | [`labels`] |
//!
//! Extensions are matched case-insensitively. Every reader returns points in the file's own
//! order, so a label file lines up with point indices. Every reader also has a `parse_*`
//! function over bytes (used by the fuzz targets), which never panics on any input.
//!
//! **Empty files**: a file of 0 bytes is an error ([`FormatError::Empty`]) for every format,
//! because a 0-byte scan is almost always a failed or interrupted write. A well-formed PLY or
//! PCD file whose header declares 0 points is read as an empty cloud.
//!
//! **Non-finite coordinates**: [`read_cloud`] keeps them (KITTI and nuScenes never contain them;
//! organised PCD clouds mark missing returns with NaN). [`read_cloud_with`] counts, drops or
//! rejects them per [`ReadOptions::non_finite`].
//!
//! Writers are atomic: they write `<path>.tmp` and rename it over `<path>`.

pub mod kitti;
pub mod labels;
pub mod lzf;
pub mod nuscenes;
pub mod pcd;
pub mod ply;

mod error;
pub use error::FormatError;

use crate::PointCloud;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The on-disk formats [`read_cloud`] and [`write_cloud`] know, chosen by file name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Format {
    /// KITTI velodyne `.bin`.
    KittiBin,
    /// nuScenes `.pcd.bin`.
    NuscenesBin,
    /// PLY `.ply`.
    Ply,
    /// PCL `.pcd`.
    Pcd,
}

impl Format {
    /// The format a file name says (`*.pcd.bin` before `*.bin`; case-insensitive).
    pub fn from_path(path: &Path) -> Result<Format, FormatError> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if name.ends_with(".pcd.bin") {
            Ok(Format::NuscenesBin)
        } else if name.ends_with(".bin") {
            Ok(Format::KittiBin)
        } else if name.ends_with(".ply") {
            Ok(Format::Ply)
        } else if name.ends_with(".pcd") {
            Ok(Format::Pcd)
        } else {
            Err(FormatError::UnknownExtension {
                path: path.to_path_buf(),
            })
        }
    }
}

/// What [`read_cloud_with`] does with points whose x, y or z is NaN or infinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NonFinite {
    /// Keep them, in place, so that a label file still lines up with point indices; they are
    /// counted in [`ReadReport::non_finite`]. The default.
    #[default]
    Keep,
    /// Remove them (with every per-point field and label); counted in [`ReadReport::dropped`].
    Drop,
    /// Fail with [`FormatError::NonFinite`], naming the file and the first bad point index.
    Reject,
}

/// Options of [`read_cloud_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ReadOptions {
    /// Policy for points with a NaN or infinite coordinate. Default: [`NonFinite::Keep`].
    pub non_finite: NonFinite,
}

/// What [`read_cloud_with`] found while reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ReadReport {
    /// Number of points in the file with a NaN or infinite x, y or z.
    pub non_finite: usize,
    /// Number of points removed (only under [`NonFinite::Drop`]; then equal to `non_finite`).
    pub dropped: usize,
}

/// Read a point cloud, choosing the format from the file name (see the module table).
/// Non-finite points are kept in place.
pub fn read_cloud(path: impl AsRef<Path>) -> Result<PointCloud, FormatError> {
    read_raw(path.as_ref()).map(|(c, _)| c)
}

/// [`read_cloud`] with a policy for non-finite points, and a report of what was found.
pub fn read_cloud_with(
    path: impl AsRef<Path>,
    opts: &ReadOptions,
) -> Result<(PointCloud, ReadReport), FormatError> {
    read_labelled_with(path, opts).map(|(c, _, r)| (c, r))
}

/// Read a cloud and the per-point labels stored in the same file, if any (a `label` property
/// of a PLY vertex or a `label` field of a PCD; KITTI and nuScenes files hold none), applying
/// `opts` to both, so labels stay aligned with points after dropping.
pub fn read_labelled_with(
    path: impl AsRef<Path>,
    opts: &ReadOptions,
) -> Result<(PointCloud, Option<Vec<u32>>, ReadReport), FormatError> {
    let path = path.as_ref();
    let (cloud, labels) = read_raw(path)?;
    apply_non_finite(path, cloud, labels, opts.non_finite)
}

fn read_raw(path: &Path) -> Result<(PointCloud, Option<Vec<u32>>), FormatError> {
    match Format::from_path(path)? {
        Format::KittiBin => kitti::read_bin(path).map(|c| (c, None)),
        Format::NuscenesBin => nuscenes::read_pcd_bin(path).map(|c| (c, None)),
        Format::Ply => ply::read_ply(path),
        Format::Pcd => pcd::read_pcd(path),
    }
}

/// Apply a [`NonFinite`] policy to a cloud just read from `path` (and to its labels).
pub fn apply_non_finite(
    path: &Path,
    cloud: PointCloud,
    labels: Option<Vec<u32>>,
    policy: NonFinite,
) -> Result<(PointCloud, Option<Vec<u32>>, ReadReport), FormatError> {
    let bad =
        |i: usize| !(cloud.x[i].is_finite() && cloud.y[i].is_finite() && cloud.z[i].is_finite());
    let n_bad = (0..cloud.len()).filter(|&i| bad(i)).count();
    let mut report = ReadReport {
        non_finite: n_bad,
        dropped: 0,
    };
    match policy {
        NonFinite::Keep => Ok((cloud, labels, report)),
        NonFinite::Reject => match (0..cloud.len()).find(|&i| bad(i)) {
            Some(index) => Err(FormatError::NonFinite {
                path: path.to_path_buf(),
                index,
                point: cloud.xyz(index),
                count: n_bad,
            }),
            None => Ok((cloud, labels, report)),
        },
        NonFinite::Drop => {
            if n_bad == 0 {
                return Ok((cloud, labels, report));
            }
            let keep: Vec<usize> = (0..cloud.len()).filter(|&i| !bad(i)).collect();
            let labels = labels.map(|l| keep.iter().map(|&i| l[i]).collect());
            report.dropped = n_bad;
            Ok((cloud.select(&keep), labels, report))
        }
    }
}

/// Write a cloud, choosing the format from the file name: `.bin` KITTI (intensity 0 when
/// absent), `.pcd.bin` nuScenes (intensity and ring 0 when absent), `.ply` binary
/// little-endian PLY, `.pcd` binary PCD.
///
/// `labels` (one raw SemanticKITTI entry per point) are stored in PLY (`label` plus
/// `red green blue` from [`crate::classes::color`]) and PCD (`label`) files. KITTI and
/// nuScenes files cannot hold labels: passing some for them is an error
/// ([`FormatError::Unsupported`]); write them with [`labels::write_labels`].
pub fn write_cloud(
    path: impl AsRef<Path>,
    cloud: &PointCloud,
    labels: Option<&[u32]>,
) -> Result<(), FormatError> {
    let path = path.as_ref();
    let format = Format::from_path(path)?;
    check_writable(path, cloud, labels)?;
    match format {
        Format::KittiBin | Format::NuscenesBin if labels.is_some() => {
            Err(FormatError::Unsupported {
                path: path.to_path_buf(),
                what: "labels cannot be stored in a KITTI/nuScenes .bin; write a .label file with \
                   io::labels::write_labels"
                    .into(),
            })
        }
        Format::KittiBin => kitti::write_bin(path, cloud),
        Format::NuscenesBin => nuscenes::write_pcd_bin(path, cloud),
        Format::Ply => ply::write_ply(path, cloud, labels),
        Format::Pcd => pcd::write_pcd(path, cloud, labels),
    }
}

/// Check a cloud (and labels) before writing it to `path`.
pub(crate) fn check_writable(
    path: &Path,
    cloud: &PointCloud,
    labels: Option<&[u32]>,
) -> Result<(), FormatError> {
    if !cloud.is_consistent() {
        return Err(FormatError::Unsupported {
            path: path.to_path_buf(),
            what: "the cloud's fields have different lengths".into(),
        });
    }
    if let Some(l) = labels {
        if l.len() != cloud.len() {
            return Err(FormatError::Unsupported {
                path: path.to_path_buf(),
                what: format!("{} labels given for {} points", l.len(), cloud.len()),
            });
        }
    }
    Ok(())
}

/// Read a whole file; a 0-byte file is [`FormatError::Empty`].
pub(crate) fn read_bytes(path: &Path, format: &'static str) -> Result<Vec<u8>, FormatError> {
    let bytes = std::fs::read(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if bytes.is_empty() {
        return Err(FormatError::Empty {
            path: path.to_path_buf(),
            format,
        });
    }
    Ok(bytes)
}

/// Write `bytes` to `path` with the project's atomic writer.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FormatError> {
    durable::write_atomic(path, bytes).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Little-endian f32 values from a byte slice whose length is a multiple of 4 * `stride`.
pub(crate) fn f32_le(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
