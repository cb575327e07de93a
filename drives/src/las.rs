//! LAS / LAZ scans through the `las` crate: x, y, z (scaled and offset as the header says),
//! intensity scaled from 16 bits to 0..1 (KITTI's range), point order kept.
//!
//! A scan must be in the sensor frame (the labeller levels it around the origin): a file whose
//! points all lie more than [`MAX_ORIGIN_GAP_M`] from the origin's bounding box is refused as
//! georeferenced, since converting it to float32 would lose centimetres and the origin would
//! not be the sensor.

use std::path::Path;

use autolabel::PointCloud;
use las::Reader;

use crate::error::DriveError;

/// How far the origin may lie outside the points' bounding box, metres.
pub const MAX_ORIGIN_GAP_M: f64 = 500.0;

fn las_err(path: &Path, e: las::Error) -> DriveError {
    DriveError::Las {
        path: path.to_path_buf(),
        source: Box::new(e),
    }
}

/// Read a `.las` or `.laz` file.
pub fn read(path: &Path) -> Result<PointCloud, DriveError> {
    let mut reader = Reader::from_path(path).map_err(|e| las_err(path, e))?;
    let b = reader.header().bounds();
    let gap = |lo: f64, hi: f64| (lo - 0.0).max(0.0 - hi).max(0.0);
    let far = gap(b.min.x, b.max.x)
        .max(gap(b.min.y, b.max.y))
        .max(gap(b.min.z, b.max.z));
    if reader.header().number_of_points() > 0 && far > MAX_ORIGIN_GAP_M {
        return Err(DriveError::invalid(
            path,
            format!(
                "the points lie {far:.0} m from the origin (bounds x {:.1}..{:.1}, y {:.1}..{:.1}, z {:.1}..{:.1} m): \
                 a georeferenced cloud, not a scan in the sensor frame",
                b.min.x, b.max.x, b.min.y, b.max.y, b.min.z, b.max.z
            ),
        ));
    }
    let n = reader.header().number_of_points() as usize;
    let (mut x, mut y, mut z, mut i) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for p in reader.points() {
        let p = p.map_err(|e| las_err(path, e))?;
        x.push(p.x as f32);
        y.push(p.y as f32);
        z.push(p.z as f32);
        i.push(p.intensity as f32 / u16::MAX as f32);
    }
    let mut c = PointCloud::from_xyz(x, y, z);
    c.intensity = Some(i);
    Ok(c)
}
