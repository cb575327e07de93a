//! nuScenes lidar `.pcd.bin`: little-endian float32 `x, y, z, intensity, ring`, 20 bytes per
//! point, no header (despite the name, not a PCD file). Intensity is 0..255; ring is the beam
//! index stored as a float.

use super::{f32_le, read_bytes, write_atomic, FormatError};
use crate::PointCloud;
use std::path::Path;

const FORMAT: &str = "nuScenes .pcd.bin";
/// Bytes per point.
pub const RECORD: usize = 20;

/// Read a nuScenes `.pcd.bin` sweep (intensity and ring are always present).
pub fn read_pcd_bin(path: impl AsRef<Path>) -> Result<PointCloud, FormatError> {
    let path = path.as_ref();
    let bytes = read_bytes(path, FORMAT)?;
    parse_pcd_bin(path, &bytes)
}

/// Parse the bytes of a nuScenes `.pcd.bin` file; `path` only names the file in errors.
/// A ring value that is not an integer in 0..=65535 is an error.
pub fn parse_pcd_bin(path: &Path, bytes: &[u8]) -> Result<PointCloud, FormatError> {
    if !bytes.len().is_multiple_of(RECORD) {
        return Err(FormatError::BadSize {
            path: path.to_path_buf(),
            size: bytes.len() as u64,
            record: RECORD,
            format: FORMAT,
            layout: "5 x float32",
        });
    }
    let n = bytes.len() / RECORD;
    let (mut x, mut y, mut z) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let mut inten = Vec::with_capacity(n);
    let mut ring = Vec::with_capacity(n);
    for (i, rec) in bytes.chunks_exact(RECORD).enumerate() {
        x.push(f32_le(rec, 0));
        y.push(f32_le(rec, 4));
        z.push(f32_le(rec, 8));
        inten.push(f32_le(rec, 12));
        let r = f32_le(rec, 16);
        if !(r >= 0.0 && r <= u16::MAX as f32 && r.fract() == 0.0) {
            return Err(FormatError::Data {
                path: path.to_path_buf(),
                format: FORMAT,
                what: format!("point {i}: ring {r} is not an integer in 0..=65535"),
            });
        }
        ring.push(r as u16);
    }
    Ok(PointCloud {
        x,
        y,
        z,
        intensity: Some(inten),
        ring: Some(ring),
        time: None,
    })
}

/// The bytes of a nuScenes `.pcd.bin` file for `cloud` (intensity and ring 0 where absent).
pub fn encode_pcd_bin(cloud: &PointCloud) -> Vec<u8> {
    let n = cloud.len();
    let mut out = Vec::with_capacity(n * RECORD);
    for i in 0..n {
        let inten = cloud.intensity.as_ref().map_or(0.0, |v| v[i]);
        let ring = cloud.ring.as_ref().map_or(0.0, |v| v[i] as f32);
        for v in [cloud.x[i], cloud.y[i], cloud.z[i], inten, ring] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Write a nuScenes `.pcd.bin` sweep atomically (intensity and ring 0 where absent).
pub fn write_pcd_bin(path: impl AsRef<Path>, cloud: &PointCloud) -> Result<(), FormatError> {
    let path = path.as_ref();
    super::check_writable(path, cloud, None)?;
    write_atomic(path, &encode_pcd_bin(cloud))
}
