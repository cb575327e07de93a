//! Fast projection of many lidar points through one camera.
//!
//! [`Camera::project`] is convenient for single points; a frame of 120k points should go
//! through a [`Projector`], which composes `R_rect * T_cam_lidar` into one 3x4 once and then
//! costs 9 multiply-adds, one division and the intrinsics per point. [`Camera::project`] is
//! itself implemented through a [`Projector`], so both give bit-identical results.

use crate::camera::{Camera, Distortion, Projection};

/// A camera prepared for projecting many points. Built by [`Camera::projector`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projector {
    /// Rows of the 3x4 `R_rect * T_cam_lidar` (lidar frame to rectified camera frame).
    a: [[f64; 4]; 3],
    /// `fx, skew, cx, fy, cy` of `K`.
    fx: f64,
    s: f64,
    cx: f64,
    fy: f64,
    cy: f64,
    distortion: Option<Distortion>,
    /// [`Distortion::max_radius2`] of `distortion` (infinite without distortion).
    max_r2: f64,
    width: u32,
    height: u32,
    min_depth: f64,
}

impl Camera {
    /// A [`Projector`] for this camera, with `min_depth = 0` (points must have depth > 0).
    pub fn projector(&self) -> Projector {
        let t = self.t_rect_lidar();
        let mut a = [[0.0; 4]; 3];
        for (r, row) in a.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = t[(r, c)];
            }
        }
        let k = &self.k;
        let distortion = self.distortion.filter(|d| !d.is_zero());
        Projector {
            a,
            fx: k[(0, 0)],
            s: k[(0, 1)],
            cx: k[(0, 2)],
            fy: k[(1, 1)],
            cy: k[(1, 2)],
            distortion,
            max_r2: distortion.map_or(f64::INFINITY, |d| d.max_radius2()),
            width: self.width,
            height: self.height,
            min_depth: 0.0,
        }
    }
}

impl Projector {
    /// The same projector with points at depth `<= min_depth` (metres) rejected.
    pub fn with_min_depth(mut self, min_depth: f64) -> Self {
        self.min_depth = min_depth;
        self
    }

    /// Image width, pixels (0 when unknown).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height, pixels (0 when unknown).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Project a lidar point (metres, lidar frame); `None` when `depth <= min_depth` (or the
    /// point is not finite), or beyond the valid radius of the distortion
    /// ([`Distortion::max_radius2`]).
    #[inline]
    pub fn project(&self, p: [f32; 3]) -> Option<Projection> {
        self.project_f64([p[0] as f64, p[1] as f64, p[2] as f64])
    }

    /// [`Projector::project`] for an `f64` point.
    #[inline]
    pub fn project_f64(&self, p: [f64; 3]) -> Option<Projection> {
        let a = &self.a;
        let z = a[2][0] * p[0] + a[2][1] * p[1] + a[2][2] * p[2] + a[2][3];
        // Negated on purpose: a NaN depth is rejected too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(z > self.min_depth) {
            return None;
        }
        let x = a[0][0] * p[0] + a[0][1] * p[1] + a[0][2] * p[2] + a[0][3];
        let y = a[1][0] * p[0] + a[1][1] * p[1] + a[1][2] * p[2] + a[1][3];
        let (mut xn, mut yn) = (x / z, y / z);
        if let Some(d) = &self.distortion {
            if xn * xn + yn * yn > self.max_r2 {
                return None;
            }
            (xn, yn) = d.apply(xn, yn);
        }
        let u = self.fx * xn + self.s * yn + self.cx;
        let v = self.fy * yn + self.cy;
        Some(Projection { u, v, depth: z })
    }

    /// The pixel `(col, row)` a point falls in, when it is in front of the camera and inside
    /// the image (`None` otherwise, and always `None` while the image size is unknown).
    #[inline]
    pub fn pixel(&self, p: [f32; 3]) -> Option<(u32, u32)> {
        let pr = self.project(p)?;
        let (c, r) = ((pr.u + 0.5).floor(), (pr.v + 0.5).floor());
        if c >= 0.0 && r >= 0.0 && c < self.width as f64 && r < self.height as f64 {
            Some((c as u32, r as u32))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix3, Matrix4};

    use crate::{Camera, Distortion};

    fn cam() -> Camera {
        let mut c = Camera::pinhole(
            "c",
            1392,
            512,
            Matrix3::new(
                959.791, 0.0, 696.0217, 0.0, 956.9251, 224.1806, 0.0, 0.0, 1.0,
            ),
            Matrix4::new(
                0.0, -1.0, 0.0, 0.06, 0.0, 0.0, -1.0, -0.08, 1.0, 0.0, 0.0, -0.27, 0.0, 0.0, 0.0,
                1.0,
            ),
        );
        c.rect = Some(crate::geometry::rotation_from_rpy_deg(0.4, -0.3, 0.2));
        // D_02 of KITTI raw 2011_09_26.
        c.distortion = Some(Distortion {
            k1: -3.691481e-01,
            k2: 1.968681e-01,
            p1: 1.353473e-03,
            p2: 5.677587e-04,
            k3: -6.770705e-02,
        });
        c
    }

    #[test]
    fn projector_agrees_with_the_step_by_step_path() {
        // Fast path (composed 3x4) against Camera::to_camera + project_camera_point.
        let c = cam();
        let proj = c.projector();
        let mut n = 0;
        for i in 0..2000 {
            let t = i as f64 * 0.37;
            let p = [
                3.0 + 40.0 * (t.sin() + 1.0),
                30.0 * (1.3 * t).cos(),
                -2.0 + (0.7 * t).sin(),
            ];
            let a = proj.project_f64(p);
            let b = c.project_camera_point(&c.to_camera(p), 0.0);
            assert_eq!(a.is_some(), b.is_some(), "{p:?}");
            if let (Some(a), Some(b)) = (a, b) {
                assert!(
                    (a.u - b.u).abs() < 1e-9 && (a.v - b.v).abs() < 1e-9,
                    "{p:?}"
                );
                assert!((a.depth - b.depth).abs() < 1e-12);
                n += 1;
            }
        }
        assert!(n > 500, "{n} points projected");
    }

    #[test]
    fn distortion_radius_limit() {
        let d = cam().distortion.unwrap();
        let s = d.max_radius2();
        // 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 vanishes there, and r * radial peaks.
        let g = 1.0 + 3.0 * d.k1 * s + 5.0 * d.k2 * s * s + 7.0 * d.k3 * s * s * s;
        assert!(g.abs() < 1e-9 && s > 0.9 && s < 2.0, "s = {s}, g = {g}");
        let f = |s: f64| s.sqrt() * (1.0 + d.k1 * s + d.k2 * s * s + d.k3 * s * s * s);
        assert!(f(s) > f(s * 0.99) && f(s) > f(s * 1.01));
        // Pure barrel with positive k1 grows everywhere.
        assert_eq!(
            Distortion {
                k1: 0.1,
                ..Default::default()
            }
            .max_radius2(),
            f64::INFINITY
        );
        // A point 80 degrees off-axis is rejected instead of folding back into the image.
        let c = cam();
        let off = c.t_cam_lidar.try_inverse().unwrap();
        let x = off * nalgebra::Vector4::new(5.0 * 80f64.to_radians().tan(), 0.0, 5.0, 1.0);
        let mut plain = c.clone();
        plain.rect = None;
        assert!(plain.project([x.x, x.y, x.z], 0.0).is_none());
        assert!(plain.projector().project_f64([x.x, x.y, x.z]).is_none());
    }
}
