//! KITTI velodyne `.bin`: little-endian float32 `x, y, z, intensity`, 16 bytes per point,
//! no header.

use super::{f32_le, read_bytes, write_atomic, FormatError};
use crate::PointCloud;
use std::path::Path;

const FORMAT: &str = "KITTI .bin";
/// Bytes per point.
pub const RECORD: usize = 16;

/// Read a KITTI `.bin` scan (intensity is always present).
pub fn read_bin(path: impl AsRef<Path>) -> Result<PointCloud, FormatError> {
    let path = path.as_ref();
    let bytes = read_bytes(path, FORMAT)?;
    parse_bin(path, &bytes)
}

/// Parse the bytes of a KITTI `.bin` file; `path` only names the file in errors.
/// Zero bytes is an empty cloud here (the file readers reject 0-byte files).
pub fn parse_bin(path: &Path, bytes: &[u8]) -> Result<PointCloud, FormatError> {
    if !bytes.len().is_multiple_of(RECORD) {
        return Err(FormatError::BadSize {
            path: path.to_path_buf(),
            size: bytes.len() as u64,
            record: RECORD,
            format: FORMAT,
            layout: "4 x float32",
        });
    }
    let n = bytes.len() / RECORD;
    let mut c = PointCloud {
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        z: Vec::with_capacity(n),
        intensity: Some(Vec::with_capacity(n)),
        ..PointCloud::default()
    };
    let inten = c.intensity.as_mut().expect("set above");
    for rec in bytes.chunks_exact(RECORD) {
        c.x.push(f32_le(rec, 0));
        c.y.push(f32_le(rec, 4));
        c.z.push(f32_le(rec, 8));
        inten.push(f32_le(rec, 12));
    }
    Ok(c)
}

/// The bytes of a KITTI `.bin` file for `cloud` (intensity 0 where the cloud has none).
pub fn encode_bin(cloud: &PointCloud) -> Vec<u8> {
    let n = cloud.len();
    let mut out = Vec::with_capacity(n * RECORD);
    for i in 0..n {
        let inten = cloud.intensity.as_ref().map_or(0.0, |v| v[i]);
        for v in [cloud.x[i], cloud.y[i], cloud.z[i], inten] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Write a KITTI `.bin` scan atomically (intensity 0 where the cloud has none; ring and time
/// are not stored).
pub fn write_bin(path: impl AsRef<Path>, cloud: &PointCloud) -> Result<(), FormatError> {
    let path = path.as_ref();
    super::check_writable(path, cloud, None)?;
    write_atomic(path, &encode_bin(cloud))
}
