//! [`Layout`]: the drive layouts, and telling which one a folder holds from its files.

use std::path::Path;

/// The drive layouts, in the order [`detect`] tries them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Layout {
    /// KITTI odometry / SemanticKITTI sequence / simulated drive / KITTI object: `velodyne/`,
    /// `image_2/` ..., `calib.txt` or `calib/<frame>.txt`; also a plain folder of scans, or one
    /// scan file.
    Kitti,
    /// A KITTI raw synced drive: `<date>_drive_<n>_sync/velodyne_points/data/*.bin`,
    /// `image_0{0..3}/data/*.png`, `timestamps.txt`; calibration in the date folder.
    KittiRaw,
    /// KITTI-360: `data_3d_raw/<seq>/velodyne_points/data`, `data_2d_raw/<seq>/image_0{0,1}/data_rect`,
    /// `calibration/`, `data_poses/<seq>/poses.txt`.
    Kitti360,
    /// nuScenes v1.0 JSON tables (`v1.0-*/sample.json`, `sample_data.json`, ...), `samples/`.
    Nuscenes,
    /// A ROS 2 bag in MCAP (a `.mcap` file, or a rosbag2 folder holding one).
    Mcap,
    /// LAS / LAZ scans: a folder of `.las` / `.laz` files (or one file), one scan each.
    Las,
}

impl Layout {
    /// Every layout, in detection order.
    pub const ALL: [Layout; 6] = [
        Layout::Kitti,
        Layout::KittiRaw,
        Layout::Kitti360,
        Layout::Nuscenes,
        Layout::Mcap,
        Layout::Las,
    ];

    /// The name users type (`--layout NAME`).
    pub fn name(self) -> &'static str {
        match self {
            Layout::Kitti => "kitti",
            Layout::KittiRaw => "kitti-raw",
            Layout::Kitti360 => "kitti-360",
            Layout::Nuscenes => "nuscenes",
            Layout::Mcap => "mcap",
            Layout::Las => "las",
        }
    }
}

impl std::fmt::Display for Layout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

fn has_ext(p: &Path, exts: &[&str]) -> bool {
    let name = p
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    exts.iter().any(|e| name.ends_with(e))
}

/// Whether a file name is a LAS / LAZ scan.
pub fn is_las(p: &Path) -> bool {
    has_ext(p, &[".las", ".laz"])
}

/// Whether a file name is a scan [`crate::read_scan`] reads (autolabel's formats, LAS, LAZ).
pub fn is_scan(p: &Path) -> bool {
    autolabel::io::Format::from_path(p).is_ok() || is_las(p)
}

/// The files of `dir` (not recursive) that `keep` accepts; empty when it cannot be listed.
pub(crate) fn files(dir: &Path, keep: impl Fn(&Path) -> bool) -> Vec<std::path::PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<_> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && keep(p))
        .collect();
    v.sort();
    v
}

/// Which layout `path` holds, trying them in the order of [`Layout::ALL`]:
/// - a `.mcap` file: MCAP; a `.las` / `.laz` file: LAS; any other scan file: KITTI (one scan);
/// - a folder with `velodyne/`, or holding scans of the KITTI formats: KITTI;
/// - a folder with `data_3d_raw/`, or one inside `data_3d_raw/`: KITTI-360;
/// - a folder with `velodyne_points/data/`: KITTI raw;
/// - a folder with `v1.0-*/sample_data.json`, or holding `sample_data.json`: nuScenes;
/// - a folder holding a `.mcap` file: MCAP;
/// - a folder holding `.las` / `.laz` files: LAS.
pub fn detect(path: &Path) -> Option<Layout> {
    if path.is_file() {
        return if has_ext(path, &[".mcap"]) {
            Some(Layout::Mcap)
        } else if is_las(path) {
            Some(Layout::Las)
        } else if autolabel::io::Format::from_path(path).is_ok() {
            Some(Layout::Kitti)
        } else {
            None
        };
    }
    if !path.is_dir() {
        return None;
    }
    let kitti_scan = |p: &Path| autolabel::io::Format::from_path(p).is_ok();
    if path.join("velodyne").is_dir() || !files(path, kitti_scan).is_empty() {
        return Some(Layout::Kitti);
    }
    // A KITTI-360 sequence folder holds velodyne_points/data/ too: tell it by its parent first.
    let parent_is = |n: &str| {
        path.parent()
            .and_then(|p| p.file_name())
            .is_some_and(|f| f == n)
    };
    if path.join("data_3d_raw").is_dir() || parent_is("data_3d_raw") {
        return Some(Layout::Kitti360);
    }
    if path.join("velodyne_points").join("data").is_dir() {
        return Some(Layout::KittiRaw);
    }
    if path.join("sample_data.json").is_file() || crate::nuscenes::find_tables(path).is_some() {
        return Some(Layout::Nuscenes);
    }
    if !files(path, |p| has_ext(p, &[".mcap"])).is_empty() {
        return Some(Layout::Mcap);
    }
    if !files(path, is_las).is_empty() {
        return Some(Layout::Las);
    }
    None
}
