//! KITTI-360: `data_3d_raw/<seq>/velodyne_points/data/<frame>.bin` (and `timestamps.txt`),
//! `data_2d_raw/<seq>/image_0{0,1}/data_rect/<frame>.png`, `calibration/` (`perspective.txt`,
//! `calib_cam_to_velo.txt`, `calib_cam_to_pose.txt`), `data_poses/<seq>/poses.txt`.
//!
//! Open the dataset root (when it holds one sequence) or `ROOT/data_3d_raw/<seq>`.
//!
//! Poses: `poses.txt` lines `frame r11 r12 r13 t1 ... r33 t3`, the GPS/IMU ("pose") frame to
//! world; the lidar pose is `P * T_pose_cam0 * T_velo_cam0^-1` (`calib_cam_to_pose.txt`
//! `image_00`, `calib_cam_to_velo.txt`), then taken relative to the first frame. Every frame
//! needs a pose line (KITTI-360 leaves out frames where the car stands at the start).

use std::path::{Path, PathBuf};

use nalgebra::Matrix4;

use crate::error::DriveError;
use crate::frame::{Frame, ImageData};
use crate::kitti_raw::sensor_frames;
use crate::layout::Layout;
use crate::scan::read_scan;
use crate::Drive;

/// A KITTI-360 sequence.
#[derive(Debug)]
pub struct Kitti360Drive {
    root: PathBuf,
    seq: String,
    calib_dir: PathBuf,
    /// `None` when the calibration could not be read (labelling needs none; [`Drive::rig`] says why).
    rig: Option<calib::Rig>,
    frames: Vec<Frame>,
    cameras: Vec<String>,
}

fn subdirs(d: &Path) -> Vec<String> {
    let Ok(rd) = std::fs::read_dir(d) else {
        return Vec::new();
    };
    let mut v: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    v.sort();
    v
}

impl Kitti360Drive {
    /// Open the dataset root holding one sequence, or `ROOT/data_3d_raw/<seq>`; `calib`
    /// replaces `ROOT/calibration`.
    pub fn open(path: &Path, calib: Option<&Path>) -> Result<Self, DriveError> {
        let in_raw = path
            .parent()
            .and_then(|p| p.file_name())
            .is_some_and(|n| n == "data_3d_raw");
        let (root, seq) = if in_raw {
            let seq = path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            let root = path
                .parent()
                .and_then(Path::parent)
                .unwrap_or(Path::new("."));
            (root.to_path_buf(), seq)
        } else {
            let seqs = subdirs(&path.join("data_3d_raw"));
            match seqs.as_slice() {
                [one] => (path.to_path_buf(), one.clone()),
                [] => return Err(DriveError::layout(path, "no sequence in data_3d_raw/")),
                many => {
                    return Err(DriveError::layout(
                        path,
                        format!(
                            "{} sequences in data_3d_raw/ ({}): open one, e.g. {}",
                            many.len(),
                            many.join(", "),
                            path.join("data_3d_raw").join(&many[0]).display()
                        ),
                    ))
                }
            }
        };
        let calib_dir = calib
            .map(Path::to_path_buf)
            .unwrap_or_else(|| root.join("calibration"));
        let rig = calib::load(&calib_dir).ok();
        let images = root.join("data_2d_raw").join(&seq);
        let cameras: Vec<String> = rig
            .as_ref()
            .map(|r| r.names())
            .unwrap_or_default()
            .into_iter()
            .filter(|n| images.join(n).join("data_rect").is_dir())
            .map(str::to_string)
            .collect();
        let vel = root.join("data_3d_raw").join(&seq).join("velodyne_points");
        let frames = sensor_frames(
            &vel.join("data"),
            &vel.join("timestamps.txt"),
            &cameras,
            |c| images.join(c).join("data_rect"),
        )?;
        Ok(Kitti360Drive {
            root,
            seq,
            calib_dir,
            rig,
            frames,
            cameras,
        })
    }

    fn world_lidar_poses(&self) -> Result<Option<Vec<Matrix4<f64>>>, DriveError> {
        let path = self
            .root
            .join("data_poses")
            .join(&self.seq)
            .join("poses.txt");
        if !path.is_file() {
            return Ok(None);
        }
        let t_pose_cam0 = read_rigid_line(
            &self.calib_dir.join("calib_cam_to_pose.txt"),
            Some("image_00"),
        )?;
        let t_velo_cam0 = read_rigid_line(&self.calib_dir.join("calib_cam_to_velo.txt"), None)?;
        let inv = t_velo_cam0.try_inverse().ok_or_else(|| {
            DriveError::invalid(&self.calib_dir, "calib_cam_to_velo.txt is not invertible")
        })?;
        let t_pose_velo = t_pose_cam0 * inv;
        let text = std::fs::read_to_string(&path).map_err(|e| DriveError::io(&path, e))?;
        let mut by_frame = std::collections::HashMap::new();
        for (n, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|s| s.parse().ok())
                .collect::<Option<_>>()
                .filter(|v: &Vec<f64>| v.len() == 13)
                .ok_or_else(|| {
                    DriveError::invalid(
                        &path,
                        format!("line {}: expected a frame number and 12 numbers", n + 1),
                    )
                })?;
            by_frame.insert(
                v[0] as u64,
                calib::geometry::hom(&calib::geometry::mat3x4(&v[1..])),
            );
        }
        let mut out = Vec::with_capacity(self.frames.len());
        for f in &self.frames {
            let idx: u64 = f.name.parse().map_err(|_| {
                DriveError::invalid(&path, format!("frame `{}` is not a frame number", f.name))
            })?;
            let p = by_frame.get(&idx).ok_or_else(|| {
                DriveError::invalid(
                    &path,
                    format!("no pose of frame {idx} (frame `{}`)", f.name),
                )
            })?;
            out.push(p * t_pose_velo);
        }
        Ok(Some(out))
    }
}

/// A 3x4 rigid transform of 12 numbers: the line `key: ...` when `key` is given, else the
/// whole file.
fn read_rigid_line(path: &Path, key: Option<&str>) -> Result<Matrix4<f64>, DriveError> {
    let v = match key {
        Some(k) => calib::text::KeyValues::read(path)?.numbers(k, &[12])?,
        None => {
            let text = std::fs::read_to_string(path).map_err(|e| DriveError::io(path, e))?;
            let v = calib::text::parse_numbers(path, "cam_to_velo", text.split_whitespace())?;
            calib::text::check_count(path, "cam_to_velo", &v, &[12])?;
            v
        }
    };
    Ok(calib::geometry::hom(&calib::geometry::mat3x4(&v)))
}

impl Drive for Kitti360Drive {
    fn layout(&self) -> Layout {
        Layout::Kitti360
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
        format!(
            "{} (KITTI-360 pair), sequence {}",
            self.calib_dir.display(),
            self.seq
        )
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
        Ok(self
            .world_lidar_poses()?
            .map(|w| crate::poses::relative_to_first(&w)))
    }
}
