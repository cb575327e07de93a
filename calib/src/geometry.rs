//! Matrix helpers shared by the parsers: building matrices from row-major numbers, checking
//! rotations, splitting a rectified projection matrix `P = K [I | t]`, Euler angles.

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3};

use crate::error::{CalibError, ROTATION_TOLERANCE};

/// A 3x3 matrix from 9 row-major numbers.
pub fn mat3(v: &[f64]) -> Matrix3<f64> {
    Matrix3::from_row_slice(&v[..9])
}

/// A 3x4 matrix from 12 row-major numbers.
pub fn mat3x4(v: &[f64]) -> Matrix3x4<f64> {
    Matrix3x4::from_row_slice(&v[..12])
}

/// A 4x4 transform from a 3x4 (last row `0 0 0 1`).
pub fn hom(m: &Matrix3x4<f64>) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    t.fixed_view_mut::<3, 4>(0, 0).copy_from(m);
    t
}

/// A 4x4 transform from a rotation and a translation.
pub fn from_rt(r: &Matrix3<f64>, t: &Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(t);
    m
}

/// A 4x4 embedding of a 3x3 rotation.
pub fn hom_rot(r: &Matrix3<f64>) -> Matrix4<f64> {
    from_rt(r, &Vector3::zeros())
}

/// `(det R, max |R^T R - I|)`.
pub fn rotation_defect(r: &Matrix3<f64>) -> (f64, f64) {
    let e = r.transpose() * r - Matrix3::identity();
    (r.determinant(), e.abs().max())
}

/// Check that `r` is a rotation within [`ROTATION_TOLERANCE`].
pub fn check_rotation(path: &Path, key: &str, r: &Matrix3<f64>) -> Result<(), CalibError> {
    let (det, ortho) = rotation_defect(r);
    let ok = (det - 1.0).abs() <= ROTATION_TOLERANCE && ortho <= ROTATION_TOLERANCE;
    if ok && r.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(CalibError::NotRotation {
            path: path.to_path_buf(),
            key: key.to_string(),
            det,
            ortho,
            tol: ROTATION_TOLERANCE,
        })
    }
}

/// Check that a 4x4 is a rigid transform: last row `0 0 0 1`, finite translation and a
/// rotation within tolerance.
pub fn check_rigid(path: &Path, key: &str, t: &Matrix4<f64>) -> Result<(), CalibError> {
    let last = [t[(3, 0)], t[(3, 1)], t[(3, 2)], t[(3, 3)]];
    if last != [0.0, 0.0, 0.0, 1.0] {
        return Err(CalibError::bad_matrix(
            path,
            key,
            format!("last row of the 4x4 must be `0 0 0 1`, found {last:?}"),
        ));
    }
    if !t.iter().all(|x| x.is_finite()) {
        return Err(CalibError::bad_matrix(
            path,
            key,
            "holds a non-finite value",
        ));
    }
    check_rotation(path, key, &t.fixed_view::<3, 3>(0, 0).into_owned())
}

/// Split a rectified projection matrix `P = K [I | t]` into `K` (with `K[2][2] = 1`) and
/// `t = K^-1 p4` (metres, in the rectified camera frame), so that `K [I | t] == P` up to the
/// overall scale of `P` (which does not change a projection).
///
/// Fails when the left 3x3 of `P` is not upper triangular with positive focal lengths (the
/// shape of every rectified KITTI matrix); a general `K [R | t]` is not accepted.
pub fn split_projection(
    path: &Path,
    key: &str,
    p: &Matrix3x4<f64>,
) -> Result<(Matrix3<f64>, Vector3<f64>), CalibError> {
    if !p.iter().all(|x| x.is_finite()) {
        return Err(CalibError::bad_matrix(
            path,
            key,
            "holds a non-finite value",
        ));
    }
    let m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let scale = m.abs().max();
    let lower = m[(1, 0)].abs().max(m[(2, 0)].abs()).max(m[(2, 1)].abs());
    if scale == 0.0 || lower > 1e-9 * scale || m[(2, 2)] <= 0.0 {
        return Err(CalibError::bad_matrix(
            path,
            key,
            "left 3x3 is not an upper-triangular intrinsic matrix K (expected a rectified P = K [I | t])",
        ));
    }
    let s = m[(2, 2)];
    let k = m / s;
    if k[(0, 0)] <= 0.0 || k[(1, 1)] <= 0.0 {
        return Err(CalibError::bad_matrix(
            path,
            key,
            format!(
                "focal lengths must be positive, found fx = {}, fy = {}",
                k[(0, 0)],
                k[(1, 1)]
            ),
        ));
    }
    let p4 = Vector3::new(p[(0, 3)], p[(1, 3)], p[(2, 3)]) / s;
    let kinv = k
        .try_inverse()
        .ok_or_else(|| CalibError::bad_matrix(path, key, "K is singular"))?;
    Ok((k, kinv * p4))
}

/// Check an intrinsic matrix: finite, upper triangular, `K[2][2] = 1`, positive focal lengths.
pub fn check_intrinsics(path: &Path, key: &str, k: &Matrix3<f64>) -> Result<(), CalibError> {
    let ok = k.iter().all(|x| x.is_finite())
        && k[(1, 0)] == 0.0
        && k[(2, 0)] == 0.0
        && k[(2, 1)] == 0.0
        && (k[(2, 2)] - 1.0).abs() < 1e-12
        && k[(0, 0)] > 0.0
        && k[(1, 1)] > 0.0;
    if ok {
        Ok(())
    } else {
        Err(CalibError::bad_matrix(
            path,
            key,
            "not an intrinsic matrix [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0",
        ))
    }
}

/// Rotation from roll, pitch, yaw in **degrees**: `R = Rz(yaw) * Ry(pitch) * Rx(roll)`
/// (right-handed, active rotations about the fixed x, y, z axes, applied roll first).
pub fn rotation_from_rpy_deg(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.to_radians().sin_cos();
    let (sp, cp) = pitch.to_radians().sin_cos();
    let (sy, cy) = yaw.to_radians().sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}

/// `R_cam_lidar` of a camera mounted with attitude roll, pitch, yaw (**degrees**) in the lidar
/// frame (x forward, y left, z up).
///
/// At `0, 0, 0` the camera looks along lidar +x with image right = lidar -y and image down =
/// lidar -z. The attitude `A = Rz(yaw) * Ry(pitch) * Rx(roll)` (see [`rotation_from_rpy_deg`])
/// then turns it within the lidar frame: positive yaw turns the camera to the left, positive
/// pitch tilts it down, positive roll turns it about its viewing direction by the right-hand
/// rule about lidar +x (its left side goes up). `R_cam_lidar = B A^T` with `B` the axis swap
/// of the zero attitude.
pub fn mount_rotation_deg(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let b = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
    b * rotation_from_rpy_deg(roll, pitch, yaw).transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_projection_recovers_k_and_baseline() {
        // P1 of KITTI odometry sequence 00: K [I | t] with t = (-386.1448 / 718.856, 0, 0).
        let p = Matrix3x4::new(
            718.856, 0.0, 607.1928, -386.1448, 0.0, 718.856, 185.2157, 0.0, 0.0, 0.0, 1.0, 0.0,
        );
        let (k, t) = split_projection(Path::new("x"), "P1", &p).unwrap();
        assert_eq!(k[(0, 2)], 607.1928);
        assert!((t.x - (-386.1448 / 718.856)).abs() < 1e-15 && t.y == 0.0 && t.z == 0.0);
        // A scaled P gives the same K and t.
        let (k2, t2) = split_projection(Path::new("x"), "P1", &(p * 2.0)).unwrap();
        assert!((k2 - k).abs().max() < 1e-12 && (t2 - t).abs().max() < 1e-15);
        // A rotated P is rejected.
        let mut q = p;
        q[(2, 0)] = 0.1;
        assert!(split_projection(Path::new("x"), "P1", &q).is_err());
    }

    #[test]
    fn rpy_matches_hand_rotations() {
        // Rz(90) maps x to y; Ry(90) maps x to -z; Rx(90) maps y to z.
        let v = |r: Matrix3<f64>, x: [f64; 3]| r * Vector3::new(x[0], x[1], x[2]);
        assert!(
            (v(rotation_from_rpy_deg(0.0, 0.0, 90.0), [1.0, 0.0, 0.0]) - Vector3::y()).norm()
                < 1e-15
        );
        assert!(
            (v(rotation_from_rpy_deg(0.0, 90.0, 0.0), [1.0, 0.0, 0.0]) + Vector3::z()).norm()
                < 1e-15
        );
        assert!(
            (v(rotation_from_rpy_deg(90.0, 0.0, 0.0), [0.0, 1.0, 0.0]) - Vector3::z()).norm()
                < 1e-15
        );
        // Yaw is applied last: roll 90 then yaw 90 takes y to z (roll) and leaves it there.
        let r = rotation_from_rpy_deg(90.0, 0.0, 90.0);
        assert!((v(r, [0.0, 1.0, 0.0]) - Vector3::z()).norm() < 1e-15);
    }

    #[test]
    fn mount_rotation_looks_where_it_says() {
        // Zero attitude: camera axes (rows) are lidar -y, -z, +x.
        let want = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
        assert!((mount_rotation_deg(0.0, 0.0, 0.0) - want).abs().max() < 1e-15);
        // Yaw 90: looks along lidar +y, so a point at y = 5 is straight ahead at depth 5.
        let c = mount_rotation_deg(0.0, 0.0, 90.0) * Vector3::new(0.0, 5.0, 0.0);
        assert!((c - Vector3::new(0.0, 0.0, 5.0)).norm() < 1e-14, "{c}");
        // Pitch 10 (down): the point 5 m ahead and 5 tan(10 deg) below is straight ahead.
        let d = 10f64.to_radians();
        let c = mount_rotation_deg(0.0, 10.0, 0.0) * Vector3::new(5.0, 0.0, -5.0 * d.tan());
        assert!(
            c.x.abs() < 1e-14 && c.y.abs() < 1e-14 && (c.z - 5.0 / d.cos()).abs() < 1e-14,
            "{c}"
        );
        let (det, ortho) = rotation_defect(&mount_rotation_deg(3.0, -7.0, 20.0));
        assert!((det - 1.0).abs() < 1e-14 && ortho < 1e-14);
    }
}
