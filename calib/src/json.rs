//! nuScenes-style (mmdetection3d info) JSON calibration, as in `nuscenes/calib.json`:
//!
//! ```json
//! { "images": { "CAM_FRONT": { "cam2img": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]],
//!                              "lidar2cam": [[...4], [...4], [...4], [0, 0, 0, 1]] }, ... } }
//! ```
//!
//! `lidar2cam` (4x4, row-major rows) maps lidar coordinates to the camera frame; `cam2img` is
//! `K` (3x3), or a rectified `P = K [I | t]` as 3x4 or 4x4 (mmdetection3d's KITTI infos), whose
//! translation is folded into `t_cam_lidar` as for KITTI. Cameras are named by their keys
//! (`CAM_FRONT` ...), in nuScenes order (`CAM_FRONT`, `CAM_FRONT_RIGHT`, `CAM_FRONT_LEFT`,
//! `CAM_BACK`, `CAM_BACK_LEFT`, `CAM_BACK_RIGHT`), other keys after them alphabetically.
//! Entries without `lidar2cam` (mmdetection3d lists `CAM0`, `CAM1` with intrinsics only) are
//! left out. Image size: the entry's `width` / `height` when present, else 1600 x 900 for the
//! nuScenes camera names (`CAM_*`, all nuScenes cameras are 1600 x 900), else unknown (`0 x 0`).

use std::path::Path;

use nalgebra::{Matrix3x4, Matrix4};
use serde_json::Value;

use crate::camera::Rig;
use crate::error::CalibError;
use crate::geometry;
use crate::kitti::camera_from_projection;

/// The nuScenes camera order.
pub const NUSCENES_CAMERAS: [&str; 6] = [
    "CAM_FRONT",
    "CAM_FRONT_RIGHT",
    "CAM_FRONT_LEFT",
    "CAM_BACK",
    "CAM_BACK_LEFT",
    "CAM_BACK_RIGHT",
];

/// Image size of every nuScenes camera, pixels.
pub const NUSCENES_SIZE: (u32, u32) = (1600, 900);

/// Read a nuScenes / mmdetection3d calibration JSON.
pub fn read(path: &Path) -> Result<Rig, CalibError> {
    let text = std::fs::read_to_string(path).map_err(|e| CalibError::io(path, e))?;
    if text.trim().is_empty() {
        return Err(CalibError::Empty {
            path: path.to_path_buf(),
        });
    }
    let v: Value = serde_json::from_str(&text).map_err(|e| CalibError::Syntax {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let images = v
        .get("images")
        .ok_or_else(|| CalibError::missing(path, "images"))?
        .as_object()
        .ok_or_else(|| CalibError::invalid(path, "`images` must be an object of cameras"))?;
    let mut names: Vec<&String> = images.keys().collect();
    let rank = |n: &str| {
        NUSCENES_CAMERAS
            .iter()
            .position(|c| *c == n)
            .unwrap_or(usize::MAX)
    };
    names.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.cmp(b)));
    let mut rig = Rig::default();
    for name in names {
        let cam = &images[name];
        let Some(l2c) = cam.get("lidar2cam") else {
            continue;
        };
        let key_l2c = format!("images.{name}.lidar2cam");
        let key_k = format!("images.{name}.cam2img");
        let l2c = matrix(path, &key_l2c, l2c)?;
        if l2c.len() != 16 {
            return Err(count_err(path, &key_l2c, "16 numbers (4x4)", l2c.len()));
        }
        let t = Matrix4::from_row_slice(&l2c);
        geometry::check_rigid(path, &key_l2c, &t)?;
        let k = cam
            .get("cam2img")
            .ok_or_else(|| CalibError::missing(path, &key_k))?;
        let k = matrix(path, &key_k, k)?;
        let p = match k.len() {
            9 => {
                let mut p = Matrix3x4::zeros();
                p.fixed_view_mut::<3, 3>(0, 0)
                    .copy_from(&geometry::mat3(&k));
                p
            }
            12 | 16 => geometry::mat3x4(&k),
            n => return Err(count_err(path, &key_k, "9, 12 or 16 numbers", n)),
        };
        let mut c = camera_from_projection(path, &key_k, name, &p, &t)?;
        let size = |key: &str| -> Result<Option<u32>, CalibError> {
            match cam.get(key) {
                None => Ok(None),
                Some(x) => x
                    .as_u64()
                    .filter(|&n| n > 0 && n <= u32::MAX as u64)
                    .map(|n| Some(n as u32))
                    .ok_or_else(|| {
                        CalibError::invalid(
                            path,
                            format!("`images.{name}.{key}` must be a positive integer, found {x}"),
                        )
                    }),
            }
        };
        (c.width, c.height) = match (size("width")?, size("height")?) {
            (Some(w), Some(h)) => (w, h),
            (None, None) if name.starts_with("CAM_") => NUSCENES_SIZE,
            (None, None) => (0, 0),
            _ => {
                return Err(CalibError::invalid(
                    path,
                    format!("`images.{name}` has only one of `width` and `height`"),
                ))
            }
        };
        rig.cameras.push(c);
    }
    if rig.cameras.is_empty() {
        return Err(CalibError::invalid(
            path,
            "no camera in `images` has a `lidar2cam`",
        ));
    }
    Ok(rig)
}

fn count_err(path: &Path, key: &str, expected: &str, found: usize) -> CalibError {
    CalibError::WrongCount {
        path: path.to_path_buf(),
        key: key.to_string(),
        expected: expected.to_string(),
        found,
    }
}

/// A matrix given as an array of row arrays, flattened row-major (rows must have equal length).
fn matrix(path: &Path, key: &str, v: &Value) -> Result<Vec<f64>, CalibError> {
    let bad = || CalibError::bad_matrix(path, key, "expected an array of rows of numbers");
    let rows = v.as_array().ok_or_else(bad)?;
    let mut out = Vec::new();
    let mut width = None;
    for row in rows {
        let row = row.as_array().ok_or_else(bad)?;
        if *width.get_or_insert(row.len()) != row.len() {
            return Err(CalibError::bad_matrix(
                path,
                key,
                "rows have different lengths",
            ));
        }
        for x in row {
            let n = x
                .as_f64()
                .filter(|n| n.is_finite())
                .ok_or_else(|| CalibError::NotANumber {
                    path: path.to_path_buf(),
                    key: key.to_string(),
                    token: x.to_string(),
                })?;
            out.push(n);
        }
    }
    Ok(out)
}
