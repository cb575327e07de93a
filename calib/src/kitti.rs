//! KITTI odometry (`sequences/XX/calib.txt`) and KITTI object / road (`calib/XXXXXX.txt`)
//! calibration files, and a writer for the odometry form.
//!
//! Both hold the rectified projection matrices `P0..P3` (3x4, row-major), each of the form
//! `P_i = K_i [I | t_i]`, of the four cameras `image_0` (left grey), `image_1` (right grey),
//! `image_2` (left colour), `image_3` (right colour). The odometry file holds the
//! lidar-to-camera-0 transform `Tr` (3x4; some copies call it `Tr_velo_to_cam`, some give it as
//! a 4x4); the object / road file holds `Tr_velo_to_cam` and the rectification `R0_rect`.
//!
//! A camera `image_i` of the returned [`Rig`] has `k = K_i`, no rectification, no distortion,
//! and `t_cam_lidar = [I | K_i^-1 p4_i] * R0_rect * Tr` (`R0_rect = I` for odometry), so that
//! `K_i * T x` equals `P_i * R0_rect * Tr * x` exactly up to rounding: depth is the distance
//! along the optical axis of camera `i`. Neither file carries an image size: cameras are
//! returned with `width = height = 0` ("unknown"); set it with [`Rig::set_image_size`].

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4, Matrix4};

use crate::camera::{Camera, Rig};
use crate::error::CalibError;
use crate::geometry::{self, check_rigid};
use crate::text::KeyValues;

/// Names of the four KITTI cameras, as their image folders are called.
pub const CAMERA_NAMES: [&str; 4] = ["image_0", "image_1", "image_2", "image_3"];

/// Read a KITTI odometry `calib.txt`: `P0..P3` (`P2` required) and `Tr` (or `Tr_velo_to_cam`;
/// 12 or 16 numbers).
pub fn read_odometry(path: &Path) -> Result<Rig, CalibError> {
    let kv = KeyValues::read(path)?;
    let tr_key = if kv.has("Tr") || !kv.has("Tr_velo_to_cam") {
        "Tr"
    } else {
        "Tr_velo_to_cam"
    };
    let tr = kv.rigid(tr_key)?;
    cameras(&kv, &tr)
}

/// Read a KITTI object or road `calib/XXXXXX.txt`: `P0..P3` (`P2` required), `R0_rect` and
/// `Tr_velo_to_cam` (`Tr_imu_to_velo` and `Tr_cam_to_road` are ignored).
pub fn read_object(path: &Path) -> Result<Rig, CalibError> {
    let kv = KeyValues::read(path)?;
    let r0 = kv.rotation("R0_rect")?;
    let tr = kv.rigid("Tr_velo_to_cam")?;
    cameras(&kv, &(geometry::hom_rot(&r0) * tr))
}

/// Read either form: the object form when the file has `R0_rect`, the odometry form otherwise.
pub fn read(path: &Path) -> Result<Rig, CalibError> {
    let kv = KeyValues::read(path)?;
    if kv.has("R0_rect") {
        read_object(path)
    } else {
        read_odometry(path)
    }
}

/// The cameras `image_i` of every `Pi` present, composed with `t_rect_lidar` (the transform into
/// the rectified camera-0 frame).
fn cameras(kv: &KeyValues, t_rect_lidar: &Matrix4<f64>) -> Result<Rig, CalibError> {
    if !kv.has("P2") {
        return Err(CalibError::missing(&kv.path, "P2"));
    }
    let mut rig = Rig::default();
    for (i, name) in CAMERA_NAMES.iter().enumerate() {
        let key = format!("P{i}");
        if !kv.has(&key) {
            continue;
        }
        let p = kv.mat3x4(&key)?;
        rig.cameras.push(camera_from_projection(
            &kv.path,
            &key,
            name,
            &p,
            t_rect_lidar,
        )?);
    }
    Ok(rig)
}

/// A camera (size unknown) from a rectified `P = K [I | t]` and the transform into the
/// rectified reference frame: `t_cam_lidar = [I | t] * t_rect_lidar`.
pub(crate) fn camera_from_projection(
    path: &Path,
    key: &str,
    name: &str,
    p: &Matrix3x4<f64>,
    t_rect_lidar: &Matrix4<f64>,
) -> Result<Camera, CalibError> {
    let (k, t) = geometry::split_projection(path, key, p)?;
    let shift = geometry::from_rt(&Matrix3::identity(), &t);
    Ok(Camera::pinhole(name, 0, 0, k, shift * t_rect_lidar))
}

/// Format a number as KITTI's tools print it (C's `%.12e`: `7.188560000000e+02`).
pub fn format_number(x: f64) -> String {
    let s = format!("{x:.12e}");
    let (mant, exp) = s.split_once('e').expect("`{:e}` always has an exponent");
    let exp: i32 = exp.parse().expect("`{:e}` exponent is an integer");
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{mant}e{sign}{:02}", exp.abs())
}

fn line(key: &str, v: impl IntoIterator<Item = f64>) -> String {
    let nums: Vec<String> = v.into_iter().map(format_number).collect();
    format!("{key}: {}\n", nums.join(" "))
}

fn row_major<const R: usize, const C: usize>(
    m: &nalgebra::SMatrix<f64, R, C>,
) -> impl Iterator<Item = f64> + '_ {
    (0..R).flat_map(move |r| (0..C).map(move |c| m[(r, c)]))
}

/// Write a KITTI odometry `calib.txt` holding `P0..P3` and `Tr` (the top 3x4 of `tr`), in the
/// number format KITTI uses (`%.12e`, one space between numbers, `\n` line ends), atomically
/// (`path.tmp`, then rename). `tr` must be rigid ([`crate::ROTATION_TOLERANCE`]).
pub fn write_odometry(
    path: &Path,
    p: &[Matrix3x4<f64>; 4],
    tr: &Matrix4<f64>,
) -> Result<(), CalibError> {
    check_rigid(path, "Tr", tr)?;
    for (i, pi) in p.iter().enumerate() {
        geometry::split_projection(path, &format!("P{i}"), pi)?;
    }
    let mut text = String::new();
    for (i, pi) in p.iter().enumerate() {
        text += &line(&format!("P{i}"), row_major(pi));
    }
    let tr34: Matrix3x4<f64> = tr.fixed_view::<3, 4>(0, 0).into_owned();
    text += &line("Tr", row_major(&tr34));
    write_atomic(path, text.as_bytes())
}

/// Write a `calib.txt` for a single camera seen as all four: every `P_i = [K | 0]`, so the
/// camera `image_2` read back has `k = K` and `t_cam_lidar = tr` (as have the other three).
pub fn write_odometry_single(
    path: &Path,
    k: &Matrix3<f64>,
    tr: &Matrix4<f64>,
) -> Result<(), CalibError> {
    let mut p = Matrix3x4::zeros();
    p.fixed_view_mut::<3, 3>(0, 0).copy_from(k);
    write_odometry(path, &[p; 4], tr)
}

/// Write `bytes` to `path` with the project's atomic writer.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CalibError> {
    durable::write_atomic(path, bytes).map_err(|e| CalibError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_format_is_c_percent_12e() {
        // Values as printed in sequence 00's calib.txt.
        assert_eq!(format_number(718.856), "7.188560000000e+02");
        assert_eq!(format_number(-0.1130887), "-1.130887000000e-01");
        assert_eq!(format_number(0.0), "0.000000000000e+00");
        assert_eq!(format_number(1.0), "1.000000000000e+00");
        assert_eq!(format_number(4.276802385584e-04), "4.276802385584e-04");
        assert_eq!(format_number(1.5e120), "1.500000000000e+120");
    }
}
