//! The camera model of a simulated rig: a [`calib::Camera`] built from [`CameraParams`], plus
//! the ray through any pixel.

use nalgebra::{
    Isometry3, Matrix3, Matrix4, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};

use crate::params::CameraParams;

/// A pinhole camera rigidly mounted relative to the lidar.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    /// The camera as the rest of the tool sees it (`image_2`, `T_cam_lidar`, `K`, distortion).
    pub camera: calib::Camera,
    /// Pose of the camera frame (x right, y down, z forward) in the lidar frame.
    pub lidar_from_cam: Isometry3<f64>,
}

/// Rotation taking camera axes (x right, y down, z forward) to lidar axes (x forward, y left, z up).
pub fn lidar_from_cam_axes() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0))
}

impl CameraModel {
    /// Build the model from resolved parameters (`intrinsics` must be set; see
    /// [`crate::SceneParams::resolved`]).
    pub fn new(p: &CameraParams) -> CameraModel {
        let [fx, fy, cx, cy] = p.intrinsics.unwrap_or([
            p.width as f64,
            p.width as f64,
            p.width as f64 / 2.0,
            p.height as f64 / 2.0,
        ]);
        let [roll, pitch, yaw] = p.rotation_deg.map(f64::to_radians);
        let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll)
            * UnitQuaternion::from_rotation_matrix(&lidar_from_cam_axes());
        let lidar_from_cam = Isometry3::from_parts(
            Translation3::new(p.position[0], p.position[1], p.position[2]),
            r,
        );
        let t_cam_lidar: Matrix4<f64> = lidar_from_cam.inverse().to_homogeneous();
        let camera = calib::Camera {
            name: "image_2".into(),
            width: p.width,
            height: p.height,
            k: Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0),
            distortion: p.distortion.filter(|d| !d.is_zero()),
            rect: None,
            t_cam_lidar,
        };
        CameraModel {
            camera,
            lidar_from_cam,
        }
    }

    /// Unit direction, in the camera frame, of the ray through the continuous pixel
    /// coordinates `(u, v)` (pixel centres at integers), undoing the distortion by fixed-point
    /// iteration.
    pub fn ray_dir(&self, u: f64, v: f64) -> Vector3<f64> {
        let k = &self.camera.k;
        let yd = (v - k[(1, 2)]) / k[(1, 1)];
        let xd = (u - k[(0, 2)] - k[(0, 1)] * yd) / k[(0, 0)];
        let (mut x, mut y) = (xd, yd);
        if let Some(d) = &self.camera.distortion {
            for _ in 0..20 {
                let (ex, ey) = d.apply(x, y);
                x -= ex - xd;
                y -= ey - yd;
            }
        }
        Vector3::new(x, y, 1.0).normalize()
    }

    /// The camera centre in the lidar frame.
    pub fn centre_in_lidar(&self) -> Point3<f64> {
        Point3::from(self.lidar_from_cam.translation.vector)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_through_a_projected_point_returns_to_it() {
        let mut p = CameraParams {
            intrinsics: Some([370.0, 367.0, 312.5, 94.3]),
            distortion: Some(calib::Distortion {
                k1: -0.1,
                k2: 0.02,
                p1: 0.001,
                p2: -0.0005,
                k3: 0.0,
            }),
            ..CameraParams::default()
        };
        p.rotation_deg = [1.0, 2.0, -3.0];
        let m = CameraModel::new(&p);
        // Default axes: a point 10 m ahead of the camera projects near the principal point.
        for q in [[10.0, 0.5, -0.4], [20.0, -3.0, 1.0], [6.0, 2.0, -1.5]] {
            let pr = m.camera.project(q, 0.1).unwrap();
            let d = m.ray_dir(pr.u, pr.v);
            let c = m.camera.to_camera(q);
            let dc = c.normalize();
            assert!((d - dc).norm() < 1e-9, "{d:?} vs {dc:?}");
        }
        // The camera centre maps to the camera origin.
        let c = m.centre_in_lidar();
        let o = m.camera.to_camera([c.x, c.y, c.z]);
        assert!(o.norm() < 1e-12);
    }
}
