//! Lidar poses of a drive as [`Isometry3`]: each frame's lidar pose in the first frame's lidar
//! frame (`x_first = pose * x_frame`). Also the KITTI timestamp lines the raw and 360 layouts
//! share.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion};

use crate::error::DriveError;

/// A rigid 4x4 as an isometry (the rotation re-orthonormalised from its matrix).
pub fn isometry(m: &Matrix4<f64>) -> Isometry3<f64> {
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
    Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rot)
}

/// World poses (4x4, lidar to world) to poses in the first one's frame.
pub fn relative_to_first(world: &[Matrix4<f64>]) -> Vec<Isometry3<f64>> {
    let Some(first) = world.first() else {
        return Vec::new();
    };
    let inv0 = isometry(first).inverse();
    world.iter().map(|m| inv0 * isometry(m)).collect()
}

/// Seconds since the Unix epoch of a KITTI timestamp line `YYYY-MM-DD HH:MM:SS.fffffffff`
/// (the recording's local time, taken as UTC).
pub fn parse_kitti_time(line: &str) -> Option<f64> {
    let (date, time) = line.trim().split_once(' ')?;
    let d: Vec<i64> = date
        .split('-')
        .map(|s| s.parse().ok())
        .collect::<Option<_>>()?;
    let t: Vec<&str> = time.split(':').collect();
    if d.len() != 3 || t.len() != 3 {
        return None;
    }
    let (h, m): (i64, i64) = (t[0].parse().ok()?, t[1].parse().ok()?);
    let s: f64 = t[2].parse().ok()?;
    Some((days_from_civil(d[0], d[1], d[2]) * 86400 + h * 3600 + m * 60) as f64 + s)
}

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146097 + doe - 719468
}

/// The timestamps file of a KITTI raw / KITTI-360 sensor folder, one line per frame; `None`
/// when there is no such file. A line that does not parse is an error naming it.
pub fn read_kitti_times(path: &Path, frames: usize) -> Result<Option<Vec<f64>>, DriveError> {
    if !path.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(path).map_err(|e| DriveError::io(path, e))?;
    let mut out = Vec::with_capacity(frames);
    for (i, line) in text.lines().filter(|l| !l.trim().is_empty()).enumerate() {
        out.push(parse_kitti_time(line).ok_or_else(|| {
            DriveError::invalid(
                path,
                format!("line {}: `{line}` is not `YYYY-MM-DD HH:MM:SS.f`", i + 1),
            )
        })?);
    }
    if out.len() < frames {
        return Err(DriveError::invalid(
            path,
            format!("{} timestamps for {frames} scans", out.len()),
        ));
    }
    Ok(Some(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kitti_time_is_unix_seconds() {
        // date -u -d '2011-09-26 13:02:25' +%s -> 1317042145
        let t = parse_kitti_time("2011-09-26 13:02:25.964389445").unwrap();
        assert!((t - (1_317_042_145.0 + 0.964_389_445)).abs() < 1e-6, "{t}");
        assert!(parse_kitti_time("2011-09-26T13:02:25").is_none());
    }

    #[test]
    fn poses_are_relative_to_the_first() {
        let mut a = Matrix4::identity();
        a[(0, 3)] = 5.0;
        let mut b = a;
        b[(1, 3)] = 2.0;
        let p = relative_to_first(&[a, b]);
        assert!((p[0].translation.vector.norm()) < 1e-12);
        assert!((p[1].translation.vector - nalgebra::Vector3::new(0.0, 2.0, 0.0)).norm() < 1e-12);
    }
}
