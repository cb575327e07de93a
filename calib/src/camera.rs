//! Pinhole cameras with optional distortion and rectification, and rigs of named cameras.
//!
//! # Projection convention
//! A lidar point `x` (metres, lidar frame) goes to the camera frame by the 4x4 transform
//! `T_cam_lidar` (`X = T x`; camera frame: x right, y down, z forward). If the camera has a
//! rectification rotation `R_rect`, `X <- R_rect X`. Points with `z <= min_depth` are behind
//! the camera. The normalised coordinates `(X/Z, Y/Z)` go through the OpenCV
//! radial-tangential distortion (k1, k2, p1, p2, k3) when present, then through `K`, giving
//! continuous pixel coordinates `(u, v)` with **pixel centres at integer coordinates** (the
//! KITTI / OpenCV convention: the top-left pixel covers `[-0.5, 0.5)` in both axes). The pixel
//! a point falls in is `(floor(u + 0.5), floor(v + 0.5))`, inside the image when
//! `0 <= col < width` and `0 <= row < height`.
//!
//! `T_cam_lidar` is a general 4x4 (not an `Isometry3`) because real calibration files (KITTI's
//! `Tr_velo_to_cam`) are rigid only to a few parts in 10^4; re-orthonormalising them would move
//! projected pixels. Parsers check that the rotation part is a rotation within a tolerance.

use nalgebra::{Matrix3, Matrix4, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::CalibError;

/// OpenCV radial-tangential ("plumb bob") distortion coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Distortion {
    /// Radial coefficient of r^2.
    pub k1: f64,
    /// Radial coefficient of r^4.
    pub k2: f64,
    /// Tangential coefficient p1.
    pub p1: f64,
    /// Tangential coefficient p2.
    pub p2: f64,
    /// Radial coefficient of r^6.
    #[serde(default)]
    pub k3: f64,
}

impl Distortion {
    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.k1 == 0.0 && self.k2 == 0.0 && self.p1 == 0.0 && self.p2 == 0.0 && self.k3 == 0.0
    }

    /// The largest squared normalised radius `r^2 = x^2 + y^2` up to which the radial part
    /// `r (1 + k1 r^2 + k2 r^4 + k3 r^6)` still grows with `r`, searched up to `r = 10`
    /// (84 degrees off-axis); `f64::INFINITY` when it grows throughout.
    ///
    /// Beyond it the polynomial folds back: points far outside the calibrated field of view
    /// (a lidar sees all around) would land inside the image. Projections reject them
    /// ([`Camera::project_camera_point`], [`crate::Projector`]). The tangential terms are
    /// ignored here (they are ~1e-3 of the radial ones for real lenses).
    pub fn max_radius2(&self) -> f64 {
        // d/dr [r (1 + k1 r^2 + k2 r^4 + k3 r^6)] = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3, s = r^2.
        let g = |s: f64| 1.0 + s * (3.0 * self.k1 + s * (5.0 * self.k2 + s * 7.0 * self.k3));
        let (n, s_end) = (10_000, 100.0);
        let mut lo = 0.0;
        for i in 1..=n {
            let hi = s_end * i as f64 / n as f64;
            if g(hi) <= 0.0 {
                let (mut a, mut b) = (lo, hi);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if g(m) > 0.0 {
                        a = m
                    } else {
                        b = m
                    }
                }
                return a;
            }
            lo = hi;
        }
        f64::INFINITY
    }

    /// Apply the distortion to normalised coordinates `(x, y)` (OpenCV's formula).
    #[inline]
    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        (xd, yd)
    }
}

/// One camera: intrinsics, image size, optional distortion and rectification, and its pose
/// relative to the lidar.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Name used on the command line and in output file names (`image_2`, `CAM_FRONT`, ...).
    pub name: String,
    /// Image width, pixels. `0` together with `height == 0` means "unknown: taken from the
    /// image" (KITTI calibration files carry no image size); see [`Camera::has_size`].
    pub width: u32,
    /// Image height, pixels; `0` (with `width == 0`) when unknown.
    pub height: u32,
    /// Intrinsic matrix `K` (pixels).
    pub k: Matrix3<f64>,
    /// Lens distortion applied to normalised coordinates, `None` for an ideal (or rectified) camera.
    pub distortion: Option<Distortion>,
    /// Rectification rotation applied in the camera frame before projection, `None` for identity.
    pub rect: Option<Matrix3<f64>>,
    /// Lidar-to-camera transform `T_cam_lidar` (metres), `X_cam = T * [x; 1]`.
    pub t_cam_lidar: Matrix4<f64>,
}

/// Where a point lands in a camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Continuous column coordinate (pixel centres at integers).
    pub u: f64,
    /// Continuous row coordinate (pixel centres at integers).
    pub v: f64,
    /// Depth along the optical axis, metres (after rectification).
    pub depth: f64,
}

impl Projection {
    /// The pixel `(col, row)` the point falls in: `(floor(u + 0.5), floor(v + 0.5))`.
    #[inline]
    pub fn pixel(&self) -> (i64, i64) {
        ((self.u + 0.5).floor() as i64, (self.v + 0.5).floor() as i64)
    }
}

impl Camera {
    /// An ideal pinhole camera (no distortion, no rectification).
    pub fn pinhole(
        name: impl Into<String>,
        width: u32,
        height: u32,
        k: Matrix3<f64>,
        t_cam_lidar: Matrix4<f64>,
    ) -> Self {
        Camera {
            name: name.into(),
            width,
            height,
            k,
            distortion: None,
            rect: None,
            t_cam_lidar,
        }
    }

    /// True when the image size is known (`width` and `height` both non-zero). Parsers of
    /// formats without an image size (KITTI odometry and object `calib.txt`) leave `0 x 0`;
    /// set it from the image with [`Rig::set_image_size`] before asking which pixels are inside.
    #[inline]
    pub fn has_size(&self) -> bool {
        self.width > 0 && self.height > 0
    }

    /// The full 3x4-equivalent transform into the (rectified) camera frame: `R_rect * T_cam_lidar`.
    pub fn t_rect_lidar(&self) -> Matrix4<f64> {
        match &self.rect {
            Some(r) => {
                let mut r4 = Matrix4::identity();
                r4.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
                r4 * self.t_cam_lidar
            }
            None => self.t_cam_lidar,
        }
    }

    /// Transform a lidar point into the rectified camera frame (`R_rect (T x)`, without forming
    /// the product matrix). For many points use [`Camera::projector`].
    #[inline]
    pub fn to_camera(&self, p: [f64; 3]) -> Vector3<f64> {
        let t = &self.t_cam_lidar;
        let r = t.fixed_view::<3, 3>(0, 0);
        let c = r * Vector3::new(p[0], p[1], p[2]) + Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]);
        match &self.rect {
            Some(rr) => rr * c,
            None => c,
        }
    }

    /// Project a point given in the (rectified) camera frame. `None` when `z <= min_depth`, or
    /// when the camera has distortion and the point lies beyond the radius where the
    /// distortion polynomial stops growing ([`Distortion::max_radius2`]).
    #[inline]
    pub fn project_camera_point(&self, c: &Vector3<f64>, min_depth: f64) -> Option<Projection> {
        // Negated on purpose: a NaN depth is rejected too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(c.z > min_depth) {
            return None;
        }
        let (mut x, mut y) = (c.x / c.z, c.y / c.z);
        if let Some(d) = &self.distortion {
            if x * x + y * y > d.max_radius2() {
                return None;
            }
            (x, y) = d.apply(x, y);
        }
        let k = &self.k;
        let u = k[(0, 0)] * x + k[(0, 1)] * y + k[(0, 2)];
        let v = k[(1, 1)] * y + k[(1, 2)];
        Some(Projection { u, v, depth: c.z })
    }

    /// Project a lidar point. `None` when it is not in front of the camera (`depth <= min_depth`)
    /// or outside the valid radius of its distortion ([`Distortion::max_radius2`]). Goes through [`Camera::projector`] (bit-identical to it); for many points build the
    /// projector once instead.
    pub fn project(&self, p: [f64; 3], min_depth: f64) -> Option<Projection> {
        self.projector().with_min_depth(min_depth).project_f64(p)
    }

    /// True when the pixel `(col, row)` lies inside the image. Always false while the size is
    /// unknown (`0 x 0`).
    #[inline]
    pub fn contains_pixel(&self, col: i64, row: i64) -> bool {
        col >= 0 && row >= 0 && col < self.width as i64 && row < self.height as i64
    }

    /// The camera centre in the lidar frame, metres.
    pub fn centre_in_lidar(&self) -> Option<Vector3<f64>> {
        let inv = self.t_cam_lidar.try_inverse()?;
        Some(Vector3::new(inv[(0, 3)], inv[(1, 3)], inv[(2, 3)]))
    }
}

/// A set of named cameras sharing one lidar.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rig {
    /// The cameras, in the order the calibration file lists them.
    pub cameras: Vec<Camera>,
}

impl Rig {
    /// The camera called `name`.
    pub fn camera(&self, name: &str) -> Option<&Camera> {
        self.cameras.iter().find(|c| c.name == name)
    }

    /// Names of all cameras.
    pub fn names(&self) -> Vec<&str> {
        self.cameras.iter().map(|c| c.name.as_str()).collect()
    }

    /// The camera called `name`, or [`CalibError::UnknownCamera`] listing the names there are.
    pub fn get(&self, name: &str) -> Result<&Camera, CalibError> {
        self.camera(name).ok_or_else(|| self.unknown(name))
    }

    /// Set the image size of camera `name` (pixels), e.g. from the first image read, for
    /// formats whose files carry no size.
    pub fn set_image_size(
        &mut self,
        name: &str,
        width: u32,
        height: u32,
    ) -> Result<(), CalibError> {
        let err = self.unknown(name);
        let cam = self
            .cameras
            .iter_mut()
            .find(|c| c.name == name)
            .ok_or(err)?;
        cam.width = width;
        cam.height = height;
        Ok(())
    }

    fn unknown(&self, name: &str) -> CalibError {
        CalibError::UnknownCamera {
            name: name.to_string(),
            available: self.names().join(", "),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera {
            name: "c".into(),
            width: 100,
            height: 50,
            k: Matrix3::new(100.0, 0.0, 49.5, 0.0, 100.0, 24.5, 0.0, 0.0, 1.0),
            distortion: None,
            rect: None,
            t_cam_lidar: Matrix4::identity(),
        }
    }

    #[test]
    fn principal_point_and_rounding() {
        let c = cam();
        let p = c.project([0.0, 0.0, 2.0], 0.0).unwrap();
        assert!((p.u - 49.5).abs() < 1e-12 && (p.v - 24.5).abs() < 1e-12);
        // 49.5 + 0.5 = 50 -> pixel 50 (a point on a pixel boundary goes to the right/lower pixel).
        assert_eq!(p.pixel(), (50, 25));
        // Slightly left of the boundary.
        let q = c.project([-0.001, -0.001, 1.0], 0.0).unwrap();
        assert_eq!(q.pixel(), (49, 24));
        assert!(c.project([0.0, 0.0, -1.0], 0.0).is_none());
        assert!(c.contains_pixel(99, 49) && !c.contains_pixel(100, 0) && !c.contains_pixel(0, -1));
    }

    #[test]
    fn unknown_size_and_set_image_size() {
        let mut c = cam();
        c.width = 0;
        c.height = 0;
        assert!(!c.has_size() && !c.contains_pixel(0, 0));
        let mut rig = Rig { cameras: vec![c] };
        rig.set_image_size("c", 10, 5).unwrap();
        let c = rig.get("c").unwrap();
        assert!(c.has_size() && c.contains_pixel(9, 4) && !c.contains_pixel(10, 4));
        let e = rig.set_image_size("nope", 1, 1).unwrap_err().to_string();
        assert!(e.contains("`nope`") && e.contains("cameras: c"), "{e}");
    }

    #[test]
    fn to_camera_applies_rect_after_extrinsics() {
        let mut c = cam();
        // T: rotate 90 degrees about z, then translate by (1, 2, 3).
        c.t_cam_lidar = Matrix4::new(
            0.0, -1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 1.0,
        );
        // rect: swap x and y (a reflection is fine for this check).
        c.rect = Some(Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0));
        // T (1, 0, 0) = (1, 3, 3); rect -> (3, 1, 3).
        let x = c.to_camera([1.0, 0.0, 0.0]);
        assert_eq!((x.x, x.y, x.z), (3.0, 1.0, 3.0));
        let h = c.t_rect_lidar() * nalgebra::Vector4::new(1.0, 0.0, 0.0, 1.0);
        assert_eq!((h.x, h.y, h.z), (3.0, 1.0, 3.0));
    }

    #[test]
    fn distortion_matches_hand_computation() {
        // x = 0.1, y = 0.2: r2 = 0.05; radial = 1 + 0.1*0.05 + 0.01*0.0025 = 1.000025 + 0.005
        let d = Distortion {
            k1: 0.1,
            k2: 0.01,
            p1: 0.001,
            p2: 0.002,
            k3: 0.0,
        };
        let (xd, yd) = d.apply(0.1, 0.2);
        let radial = 1.0 + 0.1 * 0.05 + 0.01 * 0.05 * 0.05;
        let ex = 0.1 * radial + 2.0 * 0.001 * 0.02 + 0.002 * (0.05 + 0.02);
        let ey = 0.2 * radial + 0.001 * (0.05 + 0.08) + 2.0 * 0.002 * 0.02;
        assert!((xd - ex).abs() < 1e-15 && (yd - ey).abs() < 1e-15);
    }
}
