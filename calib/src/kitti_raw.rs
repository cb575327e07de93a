//! KITTI raw (`calib_cam_to_cam.txt` + `calib_velo_to_cam.txt`) and KITTI-360
//! (`perspective.txt` + `calib_cam_to_velo.txt`) calibration pairs.
//!
//! Both intrinsics files list, per camera `xx`: the raw image size `S_xx`, intrinsics `K_xx`,
//! distortion `D_xx` (k1 k2 p1 p2 k3), the pose `R_xx`, `T_xx` of camera `xx` relative to the
//! unrectified camera 0, and the rectified `S_rect_xx`, `R_rect_xx`, `P_rect_xx`. The rectified
//! images of all cameras share one orientation: `P_rect_xx` projects points given in the
//! rectified camera-0 frame, reached from unrectified camera 0 by `R_rect_00`.
//!
//! Two cameras are offered per `xx`:
//! - `image_xx` (rectified, for the `data_rect` / `image_xx/data` images that every benchmark
//!   uses): `K` and baseline from `P_rect_xx`, `t_cam_lidar = [I | K^-1 p4] * R_rect_00 * T`,
//!   no distortion, size `S_rect_xx`; projection equals `P_rect_xx * R_rect_00 * T * x`.
//! - `image_xx_raw` (unrectified, distorted images): `K_xx`, `D_xx`,
//!   `t_cam_lidar = [R_xx | T_xx] * T`, size `S_xx`.
//!
//! `T` is the lidar-to-camera-0 transform: `[R | T]` of `calib_velo_to_cam.txt` (KITTI raw), or
//! the inverse of the camera-0-to-lidar 3x4 in `calib_cam_to_velo.txt` (KITTI-360, a file of 12
//! numbers without a key).

use std::path::{Path, PathBuf};

use nalgebra::{Matrix4, Vector3};

use crate::camera::{Camera, Distortion, Rig};
use crate::error::CalibError;
use crate::geometry;
use crate::kitti::camera_from_projection;
use crate::text::{check_count, parse_numbers, KeyValues};

/// File names of the KITTI raw pair.
pub const RAW_FILES: [&str; 2] = ["calib_cam_to_cam.txt", "calib_velo_to_cam.txt"];
/// File names of the KITTI-360 pair.
pub const KITTI360_FILES: [&str; 2] = ["perspective.txt", "calib_cam_to_velo.txt"];

/// Read the KITTI raw pair in `dir` (a date folder such as `2011_09_26/`).
pub fn read_raw_dir(dir: &Path) -> Result<Rig, CalibError> {
    read_raw(&dir.join(RAW_FILES[0]), &dir.join(RAW_FILES[1]))
}

/// Read KITTI raw `calib_cam_to_cam.txt` and `calib_velo_to_cam.txt` (`R`, `T`). Cameras
/// `image_00`..`image_03` and `image_00_raw`..`image_03_raw` as far as the file lists them;
/// `P_rect_02` and `R_rect_00` are required.
pub fn read_raw(cam_to_cam: &Path, velo_to_cam: &Path) -> Result<Rig, CalibError> {
    let kv = KeyValues::read(cam_to_cam)?;
    let velo = KeyValues::read(velo_to_cam)?;
    let r = velo.rotation("R")?;
    let t = velo.numbers("T", &[3])?;
    let t_cam0_lidar = geometry::from_rt(&r, &Vector3::new(t[0], t[1], t[2]));
    cam_to_cam_rig(&kv, &t_cam0_lidar, "P_rect_02")
}

/// File name of the KITTI raw IMU-to-lidar calibration (in the date folder).
pub const IMU_TO_VELO_FILE: &str = "calib_imu_to_velo.txt";

/// Read KITTI raw `calib_imu_to_velo.txt`: the rigid transform `[R | T]` that maps points
/// of the OXTS IMU frame into the lidar frame (`x_velo = T_velo_imu * x_imu`).
pub fn read_imu_to_velo(path: &Path) -> Result<Matrix4<f64>, CalibError> {
    let kv = KeyValues::read(path)?;
    let r = kv.rotation("R")?;
    let t = kv.numbers("T", &[3])?;
    Ok(geometry::from_rt(&r, &Vector3::new(t[0], t[1], t[2])))
}

/// Read the KITTI-360 pair in `dir` (the `calibration/` folder).
pub fn read_kitti360_dir(dir: &Path) -> Result<Rig, CalibError> {
    read_kitti360(&dir.join(KITTI360_FILES[0]), &dir.join(KITTI360_FILES[1]))
}

/// Read KITTI-360 `perspective.txt` and `calib_cam_to_velo.txt`. Cameras `image_00`,
/// `image_01` (rectified perspective cameras) and, where `K_xx` is listed, `image_00_raw`,
/// `image_01_raw`; `P_rect_00` and `R_rect_00` are required.
pub fn read_kitti360(perspective: &Path, cam_to_velo: &Path) -> Result<Rig, CalibError> {
    let kv = KeyValues::read(perspective)?;
    let t_velo_cam = read_bare_rigid(cam_to_velo)?;
    let t_cam0_lidar = t_velo_cam.try_inverse().ok_or_else(|| {
        CalibError::bad_matrix(cam_to_velo, "cam_to_velo", "transform is not invertible")
    })?;
    cam_to_cam_rig(&kv, &t_cam0_lidar, "P_rect_00")
}

/// A file holding only the 12 (or 16) numbers of a rigid 3x4 / 4x4, checked.
fn read_bare_rigid(path: &Path) -> Result<Matrix4<f64>, CalibError> {
    let text = std::fs::read_to_string(path).map_err(|e| CalibError::io(path, e))?;
    if text.trim().is_empty() {
        return Err(CalibError::Empty {
            path: path.to_path_buf(),
        });
    }
    let key = "cam_to_velo";
    let v = parse_numbers(path, key, text.split_whitespace())?;
    check_count(path, key, &v, &[12, 16])?;
    let m = geometry::hom(&geometry::mat3x4(&v));
    if v.len() == 16 && v[12..] != [0.0, 0.0, 0.0, 1.0] {
        return Err(CalibError::bad_matrix(
            path,
            key,
            "last row of the 4x4 must be `0 0 0 1`",
        ));
    }
    geometry::check_rigid(path, key, &m)?;
    Ok(m)
}

fn cam_to_cam_rig(
    kv: &KeyValues,
    t_cam0_lidar: &Matrix4<f64>,
    required: &str,
) -> Result<Rig, CalibError> {
    let path: PathBuf = kv.path.clone();
    if !kv.has(required) {
        return Err(CalibError::missing(&path, required));
    }
    let r_rect = kv.rotation("R_rect_00")?;
    let t_rect_lidar = geometry::hom_rot(&r_rect) * t_cam0_lidar;
    let ids = ["00", "01", "02", "03"];
    let mut rig = Rig::default();
    for id in ids {
        let pkey = format!("P_rect_{id}");
        if !kv.has(&pkey) {
            continue;
        }
        let p = kv.mat3x4(&pkey)?;
        let mut cam =
            camera_from_projection(&path, &pkey, &format!("image_{id}"), &p, &t_rect_lidar)?;
        if let Some((w, h)) = kv.size_opt(&format!("S_rect_{id}"))? {
            (cam.width, cam.height) = (w, h);
        }
        rig.cameras.push(cam);
    }
    for id in ids {
        let kkey = format!("K_{id}");
        if !kv.has(&kkey) {
            continue;
        }
        let k = kv.mat3(&kkey)?;
        geometry::check_intrinsics(&path, &kkey, &k)?;
        let d = kv.numbers(&format!("D_{id}"), &[4, 5])?;
        let distortion = Distortion {
            k1: d[0],
            k2: d[1],
            p1: d[2],
            p2: d[3],
            k3: d.get(4).copied().unwrap_or(0.0),
        };
        let r = kv.rotation(&format!("R_{id}"))?;
        let t = kv.numbers(&format!("T_{id}"), &[3])?;
        let pose = geometry::from_rt(&r, &Vector3::new(t[0], t[1], t[2]));
        let (width, height) = kv.size_opt(&format!("S_{id}"))?.unwrap_or((0, 0));
        rig.cameras.push(Camera {
            name: format!("image_{id}_raw"),
            width,
            height,
            k,
            distortion: Some(distortion),
            rect: None,
            t_cam_lidar: pose * t_cam0_lidar,
        });
    }
    Ok(rig)
}
