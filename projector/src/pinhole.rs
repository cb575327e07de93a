//! Per-point projection with the camera's matrices composed once per frame.
//!
//! The pixel convention is the `calib` crate's: pixel centres at integer coordinates, a point
//! falls in pixel `(floor(u + 0.5), floor(v + 0.5))`. All arithmetic is in f64 from the f32
//! point coordinates, so pixels agree with an f64 numpy computation `P * R0 * Tr * x` to far
//! below the smallest distance to a pixel boundary seen on KITTI (about 1e-6 px; the difference
//! in rounding of the composed matrix is about 1e-12 px).

use calib::Camera;

/// A camera prepared for projecting many points: `M = K * [R_rect * T_cam_lidar]_{3x4}` for a
/// camera without distortion, otherwise the 3x4 transform into the rectified camera frame
/// followed by the camera's own distortion and `K`.
#[derive(Debug, Clone)]
pub struct PointProjector<'a> {
    camera: &'a Camera,
    /// Rows of the 3x4 matrix applied to `[x, y, z, 1]`: the full `K T` without distortion,
    /// the camera-frame transform `T` with it.
    m: [[f64; 4]; 3],
    distorted: bool,
    width: i64,
    height: i64,
    min_depth: f64,
}

/// A point that lands inside the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Column, pixels.
    pub col: u32,
    /// Row, pixels.
    pub row: u32,
    /// Depth along the optical axis, metres.
    pub depth: f64,
}

/// Where a point goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Landing {
    /// Behind the camera or closer than the minimum depth (or a non-finite coordinate).
    Behind,
    /// In front of the camera but outside the image.
    Outside,
    /// Inside the image.
    Inside(Hit),
}

impl<'a> PointProjector<'a> {
    /// Prepare `camera` (its `width`/`height` must be set) for points in front of
    /// `min_depth` metres.
    pub fn new(camera: &'a Camera, min_depth: f64) -> Self {
        let t = camera.t_rect_lidar();
        let distorted = camera.distortion.is_some_and(|d| !d.is_zero());
        let mut m = [[0.0; 4]; 3];
        if distorted {
            for (r, row) in m.iter_mut().enumerate() {
                for (c, v) in row.iter_mut().enumerate() {
                    *v = t[(r, c)];
                }
            }
        } else {
            let kt = camera.k * t.fixed_view::<3, 4>(0, 0);
            for (r, row) in m.iter_mut().enumerate() {
                for (c, v) in row.iter_mut().enumerate() {
                    *v = kt[(r, c)];
                }
            }
        }
        Self {
            camera,
            m,
            distorted,
            width: camera.width as i64,
            height: camera.height as i64,
            min_depth,
        }
    }

    /// Project one lidar point (metres, lidar frame).
    #[inline(always)]
    pub fn project(&self, x: f32, y: f32, z: f32) -> Landing {
        let (x, y, z) = (x as f64, y as f64, z as f64);
        let m = &self.m;
        let w = m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3];
        if !(w > self.min_depth) {
            return Landing::Behind;
        }
        let a = m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3];
        let b = m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3];
        let (u, v) = if self.distorted {
            match self
                .camera
                .project_camera_point(&nalgebra::Vector3::new(a, b, w), self.min_depth)
            {
                Some(p) => (p.u, p.v),
                None => return Landing::Behind,
            }
        } else {
            (a / w, b / w)
        };
        let col = (u + 0.5).floor();
        let row = (v + 0.5).floor();
        // Compare in f64 first so huge or NaN coordinates never reach the integer cast.
        if col >= 0.0 && row >= 0.0 && col < self.width as f64 && row < self.height as f64 {
            Landing::Inside(Hit {
                col: col as u32,
                row: row as u32,
                depth: w,
            })
        } else {
            Landing::Outside
        }
    }

    /// Image width, pixels.
    pub fn width(&self) -> u32 {
        self.width as u32
    }

    /// Image height, pixels.
    pub fn height(&self) -> u32 {
        self.height as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use calib::Distortion;
    use nalgebra::{Matrix3, Matrix4};

    fn camera(distortion: Option<Distortion>) -> Camera {
        // A KITTI-like lidar-to-camera rotation (camera z = lidar x, camera x = -lidar y,
        // camera y = -lidar z) with a small translation and a rectification rotation.
        #[rustfmt::skip]
        let t = Matrix4::new(
            0.0, -1.0, 0.0, 0.02,
            0.0, 0.0, -1.0, -0.08,
            1.0, 0.0, 0.0, -0.27,
            0.0, 0.0, 0.0, 1.0,
        );
        let rect = nalgebra::Rotation3::from_euler_angles(0.01, -0.02, 0.005).into_inner();
        Camera {
            name: "image_2".into(),
            width: 640,
            height: 192,
            k: Matrix3::new(360.0, 0.0, 319.5, 0.0, 360.0, 95.5, 0.0, 0.0, 1.0),
            distortion,
            rect: Some(rect),
            t_cam_lidar: t,
        }
    }

    /// The fast path against the calib crate's reference `Camera::project` on a grid of points.
    fn agrees_with_camera_project(cam: &Camera) {
        let pp = PointProjector::new(cam, 0.1);
        let mut inside = 0;
        for i in 0..40 {
            for j in 0..40 {
                for k in 0..5 {
                    let p = [
                        -5.0 + i as f32 * 0.9,
                        -15.0 + j as f32 * 0.77,
                        -2.0 + k as f32 * 0.8,
                    ];
                    let want = cam
                        .project([p[0] as f64, p[1] as f64, p[2] as f64], 0.1)
                        .map(|q| {
                            let (c, r) = q.pixel();
                            (cam.contains_pixel(c, r), c, r, q.depth)
                        });
                    match (pp.project(p[0], p[1], p[2]), want) {
                        (Landing::Behind, None) => {}
                        (Landing::Outside, Some((false, _, _, _))) => {}
                        (Landing::Inside(h), Some((true, c, r, d))) => {
                            inside += 1;
                            assert_eq!((h.col as i64, h.row as i64), (c, r));
                            assert!((h.depth - d).abs() < 1e-12);
                        }
                        (got, want) => panic!("point {p:?}: fast {got:?}, reference {want:?}"),
                    }
                }
            }
        }
        assert!(
            inside > 500,
            "only {inside} points inside: the grid misses the image"
        );
    }

    #[test]
    fn pinhole_matches_reference_projection() {
        agrees_with_camera_project(&camera(None));
    }

    #[test]
    fn distorted_matches_reference_projection() {
        let d = Distortion {
            k1: -0.37,
            k2: 0.2,
            p1: 0.001,
            p2: -0.0005,
            k3: -0.07,
        };
        agrees_with_camera_project(&camera(Some(d)));
    }

    #[test]
    fn non_finite_points_are_behind() {
        let cam = camera(None);
        let pp = PointProjector::new(&cam, 0.1);
        assert_eq!(pp.project(f32::NAN, 0.0, 0.0), Landing::Behind);
        // +inf depth gives NaN pixel coordinates: never inside the image.
        assert!(!matches!(
            pp.project(f32::INFINITY, 0.0, 0.0),
            Landing::Inside(_)
        ));
        assert!(!matches!(pp.project(1e30, 1e30, 0.0), Landing::Inside(_)));
    }
}
