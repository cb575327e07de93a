//! [`load`]: read any supported calibration, telling the format from the path and contents.

use std::path::Path;

use crate::camera::Rig;
use crate::error::CalibError;
use crate::kitti_raw::{KITTI360_FILES, RAW_FILES};
use crate::text::KeyValues;
use crate::{json, kitti, kitti_raw, rig_toml};

/// The calibration formats [`load`] understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// KITTI odometry `calib.txt` (`P0..P3`, `Tr`).
    KittiOdometry,
    /// KITTI object / road `calib/*.txt` (`P0..P3`, `R0_rect`, `Tr_velo_to_cam`).
    KittiObject,
    /// KITTI raw `calib_cam_to_cam.txt` + `calib_velo_to_cam.txt` (a folder, or either file).
    KittiRaw,
    /// KITTI-360 `perspective.txt` + `calib_cam_to_velo.txt` (a folder, or either file).
    Kitti360,
    /// nuScenes / mmdetection3d JSON (`images.<name>.cam2img`, `lidar2cam`).
    Json,
    /// Our TOML rig ([`crate::rig_toml`]).
    Toml,
}

/// Which format `path` holds.
///
/// - a folder: the KITTI raw pair, the KITTI-360 pair (also under `calibration/`), or a
///   `calib.txt` in it;
/// - `calib_cam_to_cam.txt`, `calib_velo_to_cam.txt`: KITTI raw (pair read from the folder);
/// - `perspective.txt`, `calib_cam_to_velo.txt`: KITTI-360 (pair read from the folder);
/// - `*.json`: JSON; `*.toml`: TOML;
/// - any other file of `key: numbers` lines: KITTI object when it has `R0_rect`, else KITTI
///   odometry when it has `P2`.
pub fn detect(path: &Path) -> Result<(Format, std::path::PathBuf), CalibError> {
    let p = path.to_path_buf();
    if path.is_dir() {
        let all = |names: &[&str], d: &Path| names.iter().all(|n| d.join(n).is_file());
        if all(&RAW_FILES, path) {
            return Ok((Format::KittiRaw, p));
        }
        if all(&KITTI360_FILES, path) {
            return Ok((Format::Kitti360, p));
        }
        if all(&KITTI360_FILES, &path.join("calibration")) {
            return Ok((Format::Kitti360, path.join("calibration")));
        }
        if path.join("calib.txt").is_file() {
            return detect(&path.join("calib.txt"));
        }
        return Err(CalibError::UnknownFormat {
            path: p,
            why: format!(
                "folder holds neither {} nor {} nor calib.txt",
                RAW_FILES.join(" + "),
                KITTI360_FILES.join(" + ")
            ),
        });
    }
    if !path.exists() {
        return Err(CalibError::io(
            path,
            std::io::Error::from(std::io::ErrorKind::NotFound),
        ));
    }
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    if RAW_FILES.contains(&name) {
        return Ok((Format::KittiRaw, dir));
    }
    if KITTI360_FILES.contains(&name) {
        return Ok((Format::Kitti360, dir));
    }
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("json") => return Ok((Format::Json, p)),
        Some("toml") => return Ok((Format::Toml, p)),
        _ => {}
    }
    let kv = KeyValues::read(path)?;
    if kv.has("R0_rect") {
        Ok((Format::KittiObject, p))
    } else if kv.has("P2") {
        Ok((Format::KittiOdometry, p))
    } else {
        Err(CalibError::UnknownFormat {
            path: p,
            why: "a `key: numbers` file without `P2` or `R0_rect`".into(),
        })
    }
}

/// Read the calibration at `path` (file or folder) in whichever supported format it holds;
/// see [`detect`].
pub fn load(path: &Path) -> Result<Rig, CalibError> {
    let (format, p) = detect(path)?;
    match format {
        Format::KittiOdometry => kitti::read_odometry(&p),
        Format::KittiObject => kitti::read_object(&p),
        Format::KittiRaw => kitti_raw::read_raw_dir(&p),
        Format::Kitti360 => kitti_raw::read_kitti360_dir(&p),
        Format::Json => json::read(&p),
        Format::Toml => rig_toml::read(&p),
    }
}

/// Read the KITTI raw pair in folder `dir`.
pub fn load_kitti_raw(dir: &Path) -> Result<Rig, CalibError> {
    kitti_raw::read_raw_dir(dir)
}

/// Read the KITTI-360 pair in folder `dir`.
pub fn load_kitti360(dir: &Path) -> Result<Rig, CalibError> {
    kitti_raw::read_kitti360_dir(dir)
}
