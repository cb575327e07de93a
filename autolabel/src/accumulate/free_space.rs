//! The free-space test that keeps moving objects out of the accumulation: a point of a
//! neighbouring scan, brought into the scan's frame, is left out when the scan's own nearest
//! return along the point's direction lies clearly beyond it (the scan saw through where the
//! point was: it has moved, as a passing car has).

use crate::PointCloud;

use super::params::AccumulateParams;

/// Lowest and highest elevation the image covers, degrees (every preset's field lies
/// within; points outside are never called moving).
const EL_MIN_DEG: f32 = -60.0;
const EL_MAX_DEG: f32 = 30.0;

/// `atan2(y, x)` to about 1e-5 rad (a polynomial for `atan` on [-1, 1]; the bins are
/// thousands of times coarser), several times faster than the libm call.
#[inline]
pub fn fast_atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    if ax == 0.0 && ay == 0.0 {
        return 0.0;
    }
    let swap = ay > ax;
    let z = if swap { ax / ay } else { ay / ax };
    let z2 = z * z;
    let mut a = z
        * (0.999_977_26
            + z2 * (-0.332_623_47
                + z2 * (0.193_543_46
                    + z2 * (-0.116_432_87 + z2 * (0.052_653_32 + z2 * -0.011_721_2)))));
    if swap {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y.is_sign_negative() {
        -a
    } else {
        a
    }
}

/// Per (azimuth, elevation) bin the range of the scan's nearest return, metres.
#[derive(Debug, Clone)]
pub struct RangeImage {
    az_bins: usize,
    el_bins: usize,
    /// Bins per radian.
    az_scale: f32,
    el_scale: f32,
    /// Nearest range per bin (`INFINITY`: no return).
    near: Vec<f32>,
    margin_m: f32,
    /// Flat-road range change across one elevation bin per squared metre of range.
    flat_per_m2: f32,
}

impl RangeImage {
    /// The image of `cloud` (its own frame); `mount_height_m` sizes the flat-road term of
    /// the margin.
    pub fn new(cloud: &PointCloud, p: &AccumulateParams, mount_height_m: f32) -> Self {
        let az_bins = (360.0 / p.azimuth_bin_deg).ceil() as usize;
        let el_bins = ((EL_MAX_DEG - EL_MIN_DEG) / p.elevation_bin_deg).ceil() as usize;
        let mut im = RangeImage {
            az_bins,
            el_bins,
            az_scale: 1.0 / p.azimuth_bin_deg.to_radians(),
            el_scale: 1.0 / p.elevation_bin_deg.to_radians(),
            near: vec![f32::INFINITY; az_bins * el_bins],
            margin_m: p.free_space_margin_m,
            flat_per_m2: p.elevation_bin_deg.to_radians() / mount_height_m.max(0.1),
        };
        for i in 0..cloud.len() {
            let q = cloud.xyz(i);
            if let Some((b, r)) = im.bin(q) {
                if r < im.near[b] {
                    im.near[b] = r;
                }
            }
        }
        im
    }

    /// The bin of a point and its range; `None` for non-finite points, the origin and
    /// elevations outside the image.
    #[inline]
    fn bin(&self, q: [f32; 3]) -> Option<(usize, f32)> {
        let rxy2 = q[0] * q[0] + q[1] * q[1];
        let r = (rxy2 + q[2] * q[2]).sqrt();
        if !r.is_finite() || r <= 0.0 {
            return None;
        }
        let el = fast_atan2(q[2], rxy2.sqrt()) - EL_MIN_DEG.to_radians();
        let e = (el * self.el_scale) as isize;
        if el < 0.0 || e >= self.el_bins as isize {
            return None;
        }
        let az = fast_atan2(q[1], q[0]) + std::f32::consts::PI;
        let a = ((az * self.az_scale) as usize).min(self.az_bins - 1);
        Some((e as usize * self.az_bins + a, r))
    }

    /// True when the scan's nearest return along `q`'s direction lies beyond `q` by more
    /// than the margin: `q` is in space the scan saw to be free.
    #[inline]
    pub fn sees_beyond(&self, q: [f32; 3]) -> bool {
        let Some((b, r)) = self.bin(q) else {
            return false;
        };
        let near = self.near[b];
        near.is_finite() && near > r + self.margin_m + self.flat_per_m2 * r * r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_matches_libm() {
        let mut worst = 0.0f32;
        for i in 0..2000 {
            let a = i as f32 * 0.01 - 10.0;
            for (y, x) in [(a, 1.0), (1.0, a), (-a, -3.0), (a.sin(), a.cos())] {
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2e-5, "worst error {worst} rad");
    }

    #[test]
    fn a_point_in_front_of_a_wall_the_scan_sees_is_free_space() {
        // The scan sees a wall 20 m ahead; a point 10 m ahead on the same line of sight is
        // in free space, one just in front of the wall (within the margin) or behind it is
        // not, nor one in a direction the scan has no return.
        let n = 50;
        let mut x = Vec::new();
        let (mut y, mut z) = (Vec::new(), Vec::new());
        for i in 0..n {
            for k in 0..n {
                x.push(20.0);
                y.push(-2.0 + 4.0 * i as f32 / n as f32);
                z.push(-1.0 + 2.0 * k as f32 / n as f32);
            }
        }
        let wall = PointCloud::from_xyz(x, y, z);
        let im = RangeImage::new(&wall, &AccumulateParams::default(), 1.73);
        assert!(im.sees_beyond([10.0, 0.1, 0.1]));
        assert!(!im.sees_beyond([19.8, 0.1, 0.1]));
        assert!(!im.sees_beyond([25.0, 0.1, 0.1]));
        assert!(!im.sees_beyond([-10.0, 0.1, 0.1]));
    }
}
