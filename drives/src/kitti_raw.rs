//! KITTI raw synced drives: `<date>/<date>_drive_<n>_sync/velodyne_points/data/<frame>.bin`,
//! `image_0{0..3}/data/<frame>.png` (rectified), `velodyne_points/timestamps.txt`, and the
//! calibration (`calib_cam_to_cam.txt`, `calib_velo_to_cam.txt`) in the date folder (or in the
//! drive folder itself). Cameras `image_00`..`image_03` (rectified, [`calib::kitti_raw`]).
//! Poses: from the OXTS GPS/IMU records `oxts/data/<frame>.txt` where the drive has them,
//! with `calib_imu_to_velo.txt` from the calibration folder ([`crate::oxts`]).

use std::path::{Path, PathBuf};

use crate::error::DriveError;
use crate::frame::{Frame, ImageData, Source};
use crate::kitti::image_file;
use crate::layout::{files, Layout};
use crate::scan::{frame_name, read_scan};
use crate::Drive;

/// A KITTI raw synced drive.
#[derive(Debug)]
pub struct KittiRawDrive {
    root: PathBuf,
    calib_dir: PathBuf,
    /// `None` when the calibration could not be read (labelling needs none; [`Drive::rig`] says why).
    rig: Option<calib::Rig>,
    frames: Vec<Frame>,
    cameras: Vec<String>,
}

/// Frames of a KITTI-style sensor folder: `scan_dir/*.bin` sorted, timestamps from
/// `times`, images `image_dir(camera)/<frame>.png` for the cameras given.
pub(crate) fn sensor_frames(
    scan_dir: &Path,
    times: &Path,
    cameras: &[String],
    image_dir: impl Fn(&str) -> PathBuf,
) -> Result<Vec<Frame>, DriveError> {
    let scans = files(scan_dir, crate::layout::is_scan);
    if scans.is_empty() {
        return Err(DriveError::layout(scan_dir, "no scan files (.bin)"));
    }
    let stamps = crate::poses::read_kitti_times(times, scans.len())?;
    Ok(scans
        .into_iter()
        .enumerate()
        .map(|(i, scan)| {
            let name = frame_name(&scan);
            let images = cameras
                .iter()
                .filter_map(|c| {
                    image_file(&image_dir(c), &name).map(|p| (c.clone(), Source::File(p)))
                })
                .collect();
            Frame {
                name,
                scan: Source::File(scan),
                timestamp_s: stamps.as_ref().map(|t| t[i]),
                images,
            }
        })
        .collect())
}

impl KittiRawDrive {
    /// Open the drive folder `root`, with the calibration folder `calib` (default: the date
    /// folder above `root`, else `root`).
    pub fn open(root: &Path, calib: Option<&Path>) -> Result<Self, DriveError> {
        let scans = root.join("velodyne_points").join("data");
        if !scans.is_dir() {
            return Err(DriveError::layout(
                root,
                "not a KITTI raw synced drive: no velodyne_points/data/",
            ));
        }
        let calib_dir = match calib {
            Some(c) => c.to_path_buf(),
            None => {
                let has = |d: &Path| {
                    calib::kitti_raw::RAW_FILES
                        .iter()
                        .all(|f| d.join(f).is_file())
                };
                match root.parent().filter(|p| has(p)) {
                    Some(p) => p.to_path_buf(),
                    None if has(root) => root.to_path_buf(),
                    // Neither: reading it fails where a calibration is needed, naming the files.
                    None => root.parent().unwrap_or(root).to_path_buf(),
                }
            }
        };
        let rig = calib::load(&calib_dir).ok();
        let cameras: Vec<String> = rig
            .as_ref()
            .map(|r| r.names())
            .unwrap_or_default()
            .into_iter()
            .filter(|n| root.join(n).join("data").is_dir())
            .map(str::to_string)
            .collect();
        let frames = sensor_frames(
            &scans,
            &root.join("velodyne_points").join("timestamps.txt"),
            &cameras,
            |c| root.join(c).join("data"),
        )?;
        Ok(KittiRawDrive {
            root: root.to_path_buf(),
            calib_dir,
            rig,
            frames,
            cameras,
        })
    }
}

impl Drive for KittiRawDrive {
    fn layout(&self) -> Layout {
        Layout::KittiRaw
    }
    fn root(&self) -> &Path {
        &self.root
    }
    fn frames(&self) -> &[Frame] {
        &self.frames
    }
    fn cameras(&self) -> Vec<String> {
        self.cameras.clone()
    }
    fn calibration(&self) -> String {
        format!("{} (KITTI raw pair)", self.calib_dir.display())
    }
    fn calib_path(&self, _: usize) -> PathBuf {
        self.calib_dir.clone()
    }
    fn rig(&self, i: usize) -> Result<calib::Rig, DriveError> {
        crate::frame_at(self, i)?;
        match &self.rig {
            Some(r) => Ok(r.clone()),
            None => Ok(calib::load(&self.calib_dir)?),
        }
    }
    fn read_scan(&self, i: usize) -> Result<autolabel::PointCloud, DriveError> {
        read_scan(crate::frame_at(self, i)?.scan.file())
    }
    fn image(&self, i: usize, camera: &str) -> Result<ImageData, DriveError> {
        crate::file_image(self, i, camera)
    }
    fn poses(&self) -> Result<Option<Vec<nalgebra::Isometry3<f64>>>, DriveError> {
        let oxts = self.root.join("oxts").join("data");
        if !oxts.is_dir() {
            return Ok(None);
        }
        let t_velo_imu = calib::kitti_raw::read_imu_to_velo(
            &self.calib_dir.join(calib::kitti_raw::IMU_TO_VELO_FILE),
        )?;
        let names: Vec<&str> = self.frames.iter().map(|f| f.name.as_str()).collect();
        let world = crate::oxts::lidar_world_poses(&oxts, &names, &t_velo_imu)?;
        Ok(Some(crate::poses::relative_to_first(&world)))
    }
}
