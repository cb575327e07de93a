//! nuScenes v1.0 JSON tables: `DATAROOT/v1.0-<version>/{sample,sample_data,calibrated_sensor,
//! ego_pose,sensor}.json` and the files they name (`samples/LIDAR_TOP/*.pcd.bin`,
//! `samples/CAM_*/*.jpg`), as the devkit reads them.
//!
//! Frames: the key-frame `LIDAR_TOP` sample_data, sorted by timestamp, named after their file
//! (without `.pcd.bin`); each frame's cameras are the key-frame camera sample_data of the same
//! sample. Calibration is per frame and camera, with the ego motion between the two
//! timestamps (as the devkit's `map_pointcloud_to_image`):
//! `T_cam_lidar = T_ego_cam^-1 * T_world_ego(cam time)^-1 * T_world_ego(lidar time) * T_ego_lidar`,
//! `K` = the camera's `camera_intrinsic`, the image size from its sample_data. Rotations are
//! quaternions `[w, x, y, z]`; timestamps microseconds. Poses: the lidar's world pose
//! `T_world_ego * T_ego_lidar` of each frame, relative to the first.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix4, Quaternion, UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::error::DriveError;
use crate::frame::{Frame, ImageData, Source};
use crate::layout::Layout;
use crate::scan::{frame_name, read_scan};
use crate::Drive;

/// The lidar channel read.
pub const LIDAR_CHANNEL: &str = "LIDAR_TOP";

/// The tables folder under `root`: a `v1.0-*` folder holding `sample_data.json` (the first by
/// name when there are several).
pub fn find_tables(root: &Path) -> Option<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("v1.0-"))
                && p.join("sample_data.json").is_file()
        })
        .collect();
    v.sort();
    v.into_iter().next()
}

#[derive(Deserialize)]
struct SampleData {
    token: String,
    sample_token: String,
    ego_pose_token: String,
    calibrated_sensor_token: String,
    filename: String,
    timestamp: i64,
    is_key_frame: bool,
    #[serde(default)]
    width: u32,
    #[serde(default)]
    height: u32,
}

#[derive(Deserialize)]
struct CalibratedSensor {
    token: String,
    sensor_token: String,
    translation: [f64; 3],
    rotation: [f64; 4],
    #[serde(default)]
    camera_intrinsic: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Sensor {
    token: String,
    channel: String,
    modality: String,
}

#[derive(Deserialize)]
struct EgoPose {
    token: String,
    translation: [f64; 3],
    rotation: [f64; 4],
}

#[derive(Deserialize)]
struct Sample {
    token: String,
}

fn table<T: for<'de> Deserialize<'de>>(dir: &Path, name: &str) -> Result<Vec<T>, DriveError> {
    let path = dir.join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).map_err(|e| DriveError::io(&path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| DriveError::invalid(&path, format!("not a nuScenes {name} table: {e}")))
}

/// A rigid transform from a nuScenes `translation` and `rotation` `[w, x, y, z]`.
fn rigid(path: &Path, what: &str, t: &[f64; 3], q: &[f64; 4]) -> Result<Matrix4<f64>, DriveError> {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (n - 1.0).abs() > 1e-3 {
        return Err(DriveError::invalid(
            path,
            format!("{what}: rotation {q:?} is not a unit quaternion (norm {n})"),
        ));
    }
    let r = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(r.to_rotation_matrix().matrix());
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&Vector3::from(*t));
    Ok(m)
}

/// One sensor reading: its file, pose and calibration.
#[derive(Debug, Clone)]
struct Reading {
    file: PathBuf,
    /// Ego to world at the reading's time.
    world_ego: Matrix4<f64>,
    /// Sensor to ego.
    ego_sensor: Matrix4<f64>,
    k: Option<Matrix3<f64>>,
    size: (u32, u32),
}

/// A nuScenes dataset (all scenes of its tables).
#[derive(Debug)]
pub struct NuscenesDrive {
    root: PathBuf,
    tables: PathBuf,
    frames: Vec<Frame>,
    lidar: Vec<Reading>,
    /// Per frame, per camera.
    cams: Vec<Vec<(String, Reading)>>,
    cameras: Vec<String>,
}

impl NuscenesDrive {
    /// Open a dataroot (holding `v1.0-*/`) or the tables folder itself.
    pub fn open(path: &Path) -> Result<Self, DriveError> {
        let (root, tables) = if path.join("sample_data.json").is_file() {
            (
                path.parent().unwrap_or(Path::new(".")).to_path_buf(),
                path.to_path_buf(),
            )
        } else {
            let t = find_tables(path).ok_or_else(|| {
                DriveError::layout(path, "no nuScenes tables: no v1.0-*/sample_data.json")
            })?;
            (path.to_path_buf(), t)
        };
        let samples: Vec<Sample> = table(&tables, "sample")?;
        let data: Vec<SampleData> = table(&tables, "sample_data")?;
        let cs: HashMap<String, CalibratedSensor> =
            table::<CalibratedSensor>(&tables, "calibrated_sensor")?
                .into_iter()
                .map(|c| (c.token.clone(), c))
                .collect();
        let sensors: HashMap<String, Sensor> = table::<Sensor>(&tables, "sensor")?
            .into_iter()
            .map(|s| (s.token.clone(), s))
            .collect();
        let poses: HashMap<String, EgoPose> = table::<EgoPose>(&tables, "ego_pose")?
            .into_iter()
            .map(|p| (p.token.clone(), p))
            .collect();
        let known: std::collections::HashSet<&str> =
            samples.iter().map(|s| s.token.as_str()).collect();
        let tpath = |n: &str| tables.join(format!("{n}.json"));
        let reading = |sd: &SampleData| -> Result<(String, String, Reading), DriveError> {
            let c = cs.get(&sd.calibrated_sensor_token).ok_or_else(|| {
                DriveError::invalid(
                    &tpath("sample_data"),
                    format!(
                        "sample_data {}: unknown calibrated_sensor {}",
                        sd.token, sd.calibrated_sensor_token
                    ),
                )
            })?;
            let s = sensors.get(&c.sensor_token).ok_or_else(|| {
                DriveError::invalid(
                    &tpath("calibrated_sensor"),
                    format!(
                        "calibrated_sensor {}: unknown sensor {}",
                        c.token, c.sensor_token
                    ),
                )
            })?;
            let p = poses.get(&sd.ego_pose_token).ok_or_else(|| {
                DriveError::invalid(
                    &tpath("sample_data"),
                    format!(
                        "sample_data {}: unknown ego_pose {}",
                        sd.token, sd.ego_pose_token
                    ),
                )
            })?;
            let k = if s.modality == "camera" {
                let k: Vec<f64> = c.camera_intrinsic.iter().flatten().copied().collect();
                if k.len() != 9 {
                    return Err(DriveError::invalid(
                        &tpath("calibrated_sensor"),
                        format!(
                            "calibrated_sensor {}: camera_intrinsic must be 3x3",
                            c.token
                        ),
                    ));
                }
                let k = Matrix3::from_row_slice(&k);
                calib::geometry::check_intrinsics(
                    &tpath("calibrated_sensor"),
                    &format!("{}.camera_intrinsic", c.token),
                    &k,
                )?;
                Some(k)
            } else {
                None
            };
            let r = Reading {
                file: root.join(&sd.filename),
                world_ego: rigid(&tpath("ego_pose"), &p.token, &p.translation, &p.rotation)?,
                ego_sensor: rigid(
                    &tpath("calibrated_sensor"),
                    &c.token,
                    &c.translation,
                    &c.rotation,
                )?,
                k,
                size: (sd.width, sd.height),
            };
            Ok((s.channel.clone(), s.modality.clone(), r))
        };
        let mut lidar: Vec<(i64, &SampleData, Reading)> = Vec::new();
        let mut cams_of: HashMap<&str, Vec<(String, Reading)>> = HashMap::new();
        for sd in data
            .iter()
            .filter(|d| d.is_key_frame && known.contains(d.sample_token.as_str()))
        {
            let (channel, modality, r) = reading(sd)?;
            if channel == LIDAR_CHANNEL {
                lidar.push((sd.timestamp, sd, r));
            } else if modality == "camera" {
                cams_of
                    .entry(sd.sample_token.as_str())
                    .or_default()
                    .push((channel, r));
            }
        }
        if lidar.is_empty() {
            return Err(DriveError::layout(
                &tables,
                "no key-frame LIDAR_TOP sample_data",
            ));
        }
        lidar.sort_by_key(|(t, _, _)| *t);
        let order = |n: &str| {
            calib::json::NUSCENES_CAMERAS
                .iter()
                .position(|c| *c == n)
                .unwrap_or(usize::MAX)
        };
        let mut cameras: Vec<String> = cams_of.values().flatten().map(|(c, _)| c.clone()).collect();
        cameras.sort_by(|a, b| order(a).cmp(&order(b)).then(a.cmp(b)));
        cameras.dedup();
        let mut frames = Vec::new();
        let mut cams = Vec::new();
        let mut readings = Vec::new();
        for (t, sd, r) in lidar {
            let mut c = cams_of.remove(sd.sample_token.as_str()).unwrap_or_default();
            c.sort_by(|a, b| order(&a.0).cmp(&order(&b.0)).then(a.0.cmp(&b.0)));
            frames.push(Frame {
                name: frame_name(Path::new(&sd.filename)),
                scan: Source::File(r.file.clone()),
                timestamp_s: Some(t as f64 * 1e-6),
                images: c
                    .iter()
                    .map(|(n, r)| (n.clone(), Source::File(r.file.clone())))
                    .collect(),
            });
            cams.push(c);
            readings.push(r);
        }
        Ok(NuscenesDrive {
            root,
            tables,
            frames,
            lidar: readings,
            cams,
            cameras,
        })
    }
}

impl Drive for NuscenesDrive {
    fn layout(&self) -> Layout {
        Layout::Nuscenes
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
            "{} (calibrated_sensor + ego_pose, per sample)",
            self.tables.display()
        )
    }
    fn calib_path(&self, _: usize) -> PathBuf {
        self.tables.join("calibrated_sensor.json")
    }
    fn rig(&self, i: usize) -> Result<calib::Rig, DriveError> {
        crate::frame_at(self, i)?;
        let l = &self.lidar[i];
        let world_lidar = l.world_ego * l.ego_sensor;
        let mut rig = calib::Rig::default();
        for (name, c) in &self.cams[i] {
            let world_cam = c.world_ego * c.ego_sensor;
            let inv = world_cam.try_inverse().ok_or_else(|| {
                DriveError::invalid(
                    &self.calib_path(i),
                    format!("{name}: camera pose is not invertible"),
                )
            })?;
            rig.cameras.push(calib::Camera {
                name: name.clone(),
                width: c.size.0,
                height: c.size.1,
                k: c.k.unwrap_or_else(Matrix3::identity),
                distortion: None,
                rect: None,
                t_cam_lidar: inv * world_lidar,
            });
        }
        Ok(rig)
    }
    fn read_scan(&self, i: usize) -> Result<autolabel::PointCloud, DriveError> {
        read_scan(crate::frame_at(self, i)?.scan.file())
    }
    fn image(&self, i: usize, camera: &str) -> Result<ImageData, DriveError> {
        crate::file_image(self, i, camera)
    }
    fn poses(&self) -> Result<Option<Vec<nalgebra::Isometry3<f64>>>, DriveError> {
        let w: Vec<Matrix4<f64>> = self
            .lidar
            .iter()
            .map(|r| r.world_ego * r.ego_sensor)
            .collect();
        Ok(Some(crate::poses::relative_to_first(&w)))
    }
}
