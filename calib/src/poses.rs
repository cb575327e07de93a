//! The poses of a drive: per frame, the pose of the lidar in the drive's first lidar frame.
//!
//! [`Poses`] is the one type every layout's poses are read into. KITTI odometry and
//! SemanticKITTI (and the simulator, which writes the same files) give `poses.txt`: one line
//! per frame, 12 numbers, the row-major 3x4 pose `P_k` of camera 0 at frame `k` in the
//! camera-0 frame of frame 0; `calib.txt`'s `Tr` maps lidar to camera 0. The lidar pose is
//! `Tr^-1 * P_k * Tr` (a point of lidar frame `k` into lidar frame 0), composed with the
//! inverse of frame 0's so that frame 0 is exactly the identity.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Matrix4, Translation3, UnitQuaternion};

use crate::error::CalibError;
use crate::geometry;
use crate::text::{parse_numbers, KeyValues};

/// Per-frame lidar poses of a drive (`world_from_lidar`, the world being the first lidar
/// frame), metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Poses {
    /// The file the poses were read from (for error messages).
    pub path: PathBuf,
    /// Pose of the lidar at each frame, frame 0 first.
    pub lidar: Vec<Isometry3<f64>>,
}

/// A rigid 4x4 as an isometry (the rotation is the nearest true rotation; [`geometry`]'s
/// check has already bounded how far off it may be).
fn isometry(m: &Matrix4<f64>) -> Isometry3<f64> {
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let q = UnitQuaternion::from_matrix(&r);
    Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), q)
}

impl Poses {
    /// Read a KITTI odometry `poses.txt` (camera-0 poses) and the lidar-to-camera-0 `Tr` of
    /// its `calib.txt`. Every line must hold 12 finite numbers forming a rigid transform;
    /// errors name the file and the line.
    pub fn read_kitti(poses: &Path, calib: &Path) -> Result<Poses, CalibError> {
        let kv = KeyValues::read(calib)?;
        let key = if kv.has("Tr") || !kv.has("Tr_velo_to_cam") {
            "Tr"
        } else {
            "Tr_velo_to_cam"
        };
        let tr = kv.rigid(key)?;
        let text = std::fs::read_to_string(poses).map_err(|e| CalibError::io(poses, e))?;
        Self::parse_kitti(poses, &text, &tr)
    }

    /// Parse the text of a KITTI `poses.txt` read from `path`, with the lidar-to-camera-0
    /// transform `tr`.
    pub fn parse_kitti(path: &Path, text: &str, tr: &Matrix4<f64>) -> Result<Poses, CalibError> {
        let tr_inv = tr
            .try_inverse()
            .ok_or_else(|| CalibError::bad_matrix(path, "Tr", "is not invertible"))?;
        let mut cam = Vec::new();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let key = format!("line {}", i + 1);
            let v = parse_numbers(path, &key, line.split_whitespace())?;
            if v.len() != 12 {
                return Err(CalibError::WrongCount {
                    path: path.to_path_buf(),
                    key,
                    expected: "12 numbers (a 3x4 pose)".into(),
                    found: v.len(),
                });
            }
            let m = geometry::hom(&geometry::mat3x4(&v));
            geometry::check_rigid(path, &key, &m)?;
            cam.push(m);
        }
        if cam.is_empty() {
            return Err(CalibError::Empty {
                path: path.to_path_buf(),
            });
        }
        let lidar: Vec<Isometry3<f64>> = cam.iter().map(|p| isometry(&(tr_inv * p * tr))).collect();
        let first_inv = lidar[0].inverse();
        Ok(Poses {
            path: path.to_path_buf(),
            lidar: lidar.iter().map(|p| first_inv * p).collect(),
        })
    }

    /// The poses of a drive folder in KITTI odometry layout: `poses.txt` and `calib.txt` in
    /// `dir`, or in its parent when `dir` is a `velodyne/` folder. `None` when the folder has
    /// no `poses.txt`; an error when it has one that cannot be read (or no `calib.txt`).
    pub fn find(dir: &Path) -> Option<Result<Poses, CalibError>> {
        let seq = if dir.file_name().is_some_and(|n| n == "velodyne") {
            dir.parent()?
        } else {
            dir
        };
        let poses = seq.join("poses.txt");
        if !poses.is_file() {
            return None;
        }
        let calib = seq.join("calib.txt");
        if !calib.is_file() {
            return Some(Err(CalibError::invalid(
                &poses,
                format!(
                    "camera-0 poses need `Tr` of {}, which does not exist",
                    calib.display()
                ),
            )));
        }
        Some(Self::read_kitti(&poses, &calib))
    }

    /// Number of frames with a pose.
    pub fn len(&self) -> usize {
        self.lidar.len()
    }

    /// True when there is no pose (never for a parsed file).
    pub fn is_empty(&self) -> bool {
        self.lidar.is_empty()
    }

    /// The lidar pose of frame `frame`, or an error naming the frame and the file.
    pub fn get(&self, frame: usize) -> Result<&Isometry3<f64>, CalibError> {
        self.lidar.get(frame).ok_or_else(|| {
            CalibError::invalid(
                &self.path,
                format!(
                    "no pose for frame {frame} (the file holds {} poses, frames 0-{})",
                    self.len(),
                    self.len().saturating_sub(1)
                ),
            )
        })
    }

    /// The transform taking points of lidar frame `from` into lidar frame `to`:
    /// `pose(to)^-1 * pose(from)`.
    pub fn relative(&self, to: usize, from: usize) -> Result<Isometry3<f64>, CalibError> {
        Ok(self.get(to)?.inverse() * self.get(from)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tr() -> Matrix4<f64> {
        // A lidar-to-camera transform: x forward, y left, z up into x right, y down, z forward.
        Matrix4::new(
            0.0, -1.0, 0.0, 0.1, 0.0, 0.0, -1.0, -0.2, 1.0, 0.0, 0.0, -0.3, 0.0, 0.0, 0.0, 1.0,
        )
    }

    #[test]
    fn camera_moving_forward_is_lidar_moving_along_x() {
        // Camera 0 moves 2 m along its optical axis (z): the lidar moves 2 m along its x.
        let text = "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 2\n";
        let p = Poses::parse_kitti(Path::new("poses.txt"), text, &tr()).unwrap();
        assert_eq!(p.len(), 2);
        let t = p.get(1).unwrap().translation.vector;
        assert!(
            (t - nalgebra::Vector3::new(2.0, 0.0, 0.0)).norm() < 1e-12,
            "{t}"
        );
        let rel = p.relative(0, 1).unwrap();
        let q = rel * nalgebra::Point3::new(1.0, 0.0, 0.0);
        assert!((q.x - 3.0).abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_file_and_line() {
        let text = "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n";
        let e = Poses::parse_kitti(Path::new("seq/poses.txt"), text, &tr()).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("seq/poses.txt") && m.contains("line 2") && m.contains("found 11"),
            "{m}"
        );
        let text = "1 0 0 0 0 1 0 0 0 0 1 0\n2 0 0 0 0 1 0 0 0 0 1 0\n";
        let m = Poses::parse_kitti(Path::new("p.txt"), text, &tr())
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 2") && m.contains("not a rotation"), "{m}");
        let text = "1 0 0 0 0 1 0 x 0 0 1 0\n";
        let m = Poses::parse_kitti(Path::new("p.txt"), text, &tr())
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 1") && m.contains("`x`"), "{m}");
        let p = Poses::parse_kitti(Path::new("p.txt"), "1 0 0 0 0 1 0 0 0 0 1 0\n", &tr()).unwrap();
        let m = p.get(3).unwrap_err().to_string();
        assert!(
            m.contains("p.txt") && m.contains("frame 3") && m.contains("1 poses"),
            "{m}"
        );
    }
}
