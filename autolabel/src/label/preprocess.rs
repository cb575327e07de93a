//! Preprocessing: which points are considered (finite, within the range limits, outside the
//! ego-vehicle box) and their coordinates in the levelled frame.

use super::mount::Mount;
use super::params::PreprocessParams;
use crate::PointCloud;

/// The considered points in the levelled frame (x, y horizontal, z = height above the expected
/// ground plane), structure of arrays in input order. Points not considered have `valid = false`
/// and unspecified coordinates.
#[derive(Debug, Clone, Default)]
pub struct Levelled {
    /// Levelled x, metres.
    pub x: Vec<f32>,
    /// Levelled y, metres.
    pub y: Vec<f32>,
    /// Height above the expected ground plane, metres.
    pub z: Vec<f32>,
    /// Horizontal range in the levelled frame, metres.
    pub r: Vec<f32>,
    /// Whether the point is considered.
    pub valid: Vec<bool>,
    /// Number of valid points.
    pub n_valid: usize,
}

/// Whether a sensor-frame point passes the range limits and the ego box.
#[inline]
pub fn keep(p: &PreprocessParams, x: f32, y: f32, z: f32) -> bool {
    if !(x.is_finite() && y.is_finite() && z.is_finite()) {
        return false;
    }
    let r2 = x * x + y * y;
    if r2 < p.min_range_m * p.min_range_m || r2 > p.max_range_m * p.max_range_m {
        return false;
    }
    !(x.abs() < p.ego_half_length_m && y.abs() < p.ego_half_width_m)
}

/// Level the cloud with the mount's rotation and height.
pub fn level(cloud: &PointCloud, p: &PreprocessParams, mount: &Mount) -> Levelled {
    let n = cloud.len();
    let mut out = Levelled {
        x: vec![0.0; n],
        y: vec![0.0; n],
        z: vec![0.0; n],
        r: vec![0.0; n],
        valid: vec![false; n],
        n_valid: 0,
    };
    let m = mount.rotation();
    let h = mount.height_m;
    for i in 0..n {
        let (x, y, z) = (cloud.x[i], cloud.y[i], cloud.z[i]);
        if !keep(p, x, y, z) {
            continue;
        }
        let lx = m[0][0] * x + m[0][1] * y + m[0][2] * z;
        let ly = m[1][0] * x + m[1][1] * y + m[1][2] * z;
        let lz = m[2][0] * x + m[2][1] * y + m[2][2] * z + h;
        out.x[i] = lx;
        out.y[i] = ly;
        out.z[i] = lz;
        out.r[i] = (lx * lx + ly * ly).sqrt();
        out.valid[i] = true;
        out.n_valid += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_non_finite_ego_and_out_of_range() {
        let p = PreprocessParams::default();
        let c = PointCloud::from_xyz(
            vec![f32::NAN, 1.0, 0.5, 10.0, 100.0, f32::INFINITY],
            vec![0.0, 1.5, 0.5, 0.0, 0.0, 0.0],
            vec![0.0, -1.7, -1.7, -1.7, -1.7, 0.0],
        );
        let l = level(
            &c,
            &p,
            &Mount {
                height_m: 1.7,
                roll_deg: 0.0,
                pitch_deg: 0.0,
                estimated: false,
            },
        );
        // 1.0/1.5 is inside the ego box (|x| < 2.5, |y| < 1.2)? |y| = 1.5 is not: kept only if
        // its range 1.8 m passes min_range 2.7: it does not.
        assert_eq!(l.valid, vec![false, false, false, true, false, false]);
        assert!((l.z[3] - 0.0).abs() < 1e-6);
        assert!((l.r[3] - 10.0).abs() < 1e-6);
    }
}
