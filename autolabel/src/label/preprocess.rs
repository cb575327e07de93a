//! Stage 1, preprocessing: which points are considered (finite, within the range limits,
//! outside the ego-vehicle box), their coordinates in the levelled frame, and their fine
//! cell and coarse bin.

use super::grids::Grids;
use super::mount::Mount;
use super::params::PreprocessParams;
use super::zones::azimuth;
use crate::PointCloud;

/// The considered points in the levelled frame (x, y horizontal, z = height above the expected
/// ground plane), structure of arrays in input order. Points not considered have
/// `valid = false`, zero coordinates and no cell.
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
    /// Grid azimuth, radians in `[0, 2 pi]` (`yaw` subtracted).
    pub az: Vec<f32>,
    /// Whether the point is considered.
    pub valid: Vec<bool>,
    /// Number of considered points.
    pub n_valid: usize,
    /// Fine cell of each point (`u32::MAX`: none).
    pub cell: Vec<u32>,
    /// Coarse bin of each point (`u32::MAX`: none).
    pub bin: Vec<u32>,
    /// Azimuth of the grid's origin in the levelled vehicle frame, radians.
    pub yaw: f32,
}

/// A sensor-frame point before the range cut: whether it is finite, outside the ego box and
/// within `max_range_m`, and its squared horizontal range.
#[inline]
fn admissible(p: &PreprocessParams, x: f32, y: f32, z: f32) -> (bool, f32) {
    // Non-short-circuit `&` and `|`: no branch, so that loops over points vectorise (a
    // non-finite coordinate fails the finite test whatever the others give).
    let finite = x.is_finite() & y.is_finite() & z.is_finite();
    let r2 = x * x + y * y;
    let ego = (x.abs() < p.ego_half_length_m) & (y.abs() < p.ego_half_width_m);
    (finite & (r2 <= p.max_range_m * p.max_range_m) & !ego, r2)
}

/// Whether a sensor-frame point passes the range limits and the ego box.
#[inline]
pub fn keep(p: &PreprocessParams, x: f32, y: f32, z: f32) -> bool {
    let (ok, r2) = admissible(p, x, y, z);
    ok & (r2 >= p.min_range_m * p.min_range_m)
}

/// [`keep`], or, nearer than the range cut, ground beside the ego box: `pz` (its height
/// above the mount's road plane) under [`PreprocessParams::near_ground_m`].
#[inline]
fn keep_levelled(p: &PreprocessParams, x: f32, y: f32, z: f32, pz: f32) -> bool {
    let (ok, r2) = admissible(p, x, y, z);
    let ground = (p.near_ground_m > 0.0) & (pz < p.near_ground_m);
    ok & ((r2 >= p.min_range_m * p.min_range_m) | ground)
}

/// `n` elements (the kept ones unchanged, new ones `x`), for buffers overwritten whole.
fn resize<T: Clone>(v: &mut Vec<T>, n: usize, x: T) {
    v.truncate(n);
    v.resize(n, x);
}

impl Levelled {
    /// Level `cloud` with the mount's rotation and height and bin every point (reusing this
    /// value's buffers).
    pub fn compute(&mut self, cloud: &PointCloud, p: &PreprocessParams, mount: &Mount, g: &Grids) {
        let n = cloud.len();
        // Every element is written below: the buffers are only sized (no fill).
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.r,
            &mut self.az,
        ] {
            resize(v, n, 0f32);
        }
        resize(&mut self.valid, n, false);
        resize(&mut self.cell, n, u32::MAX);
        resize(&mut self.bin, n, u32::MAX);
        let m = mount.rotation();
        let h0 = mount.height_m;
        // Branch-free (vectorised): the levelled coordinates of every point, zero where it
        // is not considered.
        for (((((&x, &y), &z), ox), (oy, oz)), ov) in cloud
            .x
            .iter()
            .zip(&cloud.y)
            .zip(&cloud.z)
            .zip(self.x.iter_mut())
            .zip(self.y.iter_mut().zip(self.z.iter_mut()))
            .zip(self.valid.iter_mut())
        {
            let px = m[0][0] * x + m[0][1] * y + m[0][2] * z;
            let py = m[1][0] * x + m[1][1] * y + m[1][2] * z;
            let pz = m[2][0] * x + m[2][1] * y + m[2][2] * z + h0;
            let ok = keep_levelled(p, x, y, z, pz);
            *ox = if ok { px } else { 0.0 };
            *oy = if ok { py } else { 0.0 };
            *oz = if ok { pz } else { 0.0 };
            *ov = ok;
        }
        self.n_valid = self.valid.iter().filter(|&&v| v).count();
        // Second moments of the horizontal positions (for the grid's yaw, see below); the
        // points not considered add zeros.
        let (mut sxx, mut sxy, mut syy) = (0f64, 0f64, 0f64);
        if mount.estimated {
            for (&px, &py) in self.x.iter().zip(&self.y) {
                sxx += (px * px) as f64;
                sxy += (px * py) as f64;
                syy += (py * py) as f64;
            }
        }
        // With an estimated mount the levelling rotation's yaw is a convention that a tilted
        // copy of the scan would not reproduce exactly (it differs at second order in the
        // tilt); the grid's azimuth origin is then taken from the data (the principal axis of
        // the points' horizontal positions), which any levelled copy of the scan shares.
        self.yaw = if mount.estimated {
            (0.5 * (2.0 * sxy).atan2(sxx - syy)) as f32
        } else {
            0.0
        };
        self.bin_points(g);
    }

    /// Range, grid azimuth, fine cell and coarse bin of every valid point.
    fn bin_points(&mut self, g: &Grids) {
        let yaw = self.yaw;
        // Branch-free (vectorised) range and azimuth, then cells and bins.
        for ((r, a), (&px, &py)) in self
            .r
            .iter_mut()
            .zip(self.az.iter_mut())
            .zip(self.x.iter().zip(self.y.iter()))
        {
            *r = (px * px + py * py).sqrt();
            let t = azimuth(py, px) - yaw;
            *a = if t < 0.0 {
                t + std::f32::consts::TAU
            } else {
                t
            };
        }
        for (((&ok, &r), &a), (cell, bin)) in self
            .valid
            .iter()
            .zip(&self.r)
            .zip(&self.az)
            .zip(self.cell.iter_mut().zip(self.bin.iter_mut()))
        {
            (*cell, *bin) = (u32::MAX, u32::MAX);
            if !ok {
                continue;
            }
            let a = if a >= std::f32::consts::TAU {
                a - std::f32::consts::TAU
            } else {
                a
            };
            let c = g.fine.cell(r, a);
            if c != u32::MAX {
                *cell = c;
                *bin = g.cell_bin[c as usize];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::params::LabelParams;
    use super::*;

    #[test]
    fn drops_non_finite_ego_and_out_of_range() {
        let params = LabelParams::default();
        let c = PointCloud::from_xyz(
            vec![f32::NAN, 1.0, 0.5, 10.0, 100.0, f32::INFINITY, 1.0],
            vec![0.0, 1.5, 0.5, 0.0, 0.0, 0.0, 1.5],
            vec![0.0, -1.7, -1.7, -1.7, -1.7, 0.0, -1.2],
        );
        let mut l = Levelled::default();
        let mount = Mount {
            height_m: 1.7,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            estimated: false,
        };
        l.compute(&c, &params.preprocess, &mount, &Grids::new(&params));
        // 1.0/1.5 is inside the ego box (|x| < 2.5, |y| < 1.2)? |y| = 1.5 is not. Its range
        // 1.8 m is inside min_range 2.7, but it lies on the road plane (levelled z 0, under
        // near_ground_m 0.25): kept; the same place 0.5 m up (the last point) is not.
        assert_eq!(l.valid, vec![false, true, false, true, false, false, false]);
        assert!(l.cell[1] != u32::MAX, "a near ground point has a cell");
        assert!((l.z[3] - 0.0).abs() < 1e-6);
        assert!((l.r[3] - 10.0).abs() < 1e-6);
        assert!(l.cell[3] != u32::MAX && l.cell[0] == u32::MAX);
    }
}
