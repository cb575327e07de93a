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
        Projector {
            a,
            fx: k[(0, 0)],
            s: k[(0, 1)],
            cx: k[(0, 2)],
            fy: k[(1, 1)],
            cy: k[(1, 2)],
            distortion: self.distortion.filter(|d| !d.is_zero()),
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
    /// point is not finite).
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
