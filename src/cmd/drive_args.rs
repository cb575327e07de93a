//! The flags that choose how a drive is read (`--layout`, the bag's topics), shared by
//! `info`, `label`, `project` and `run`.

use anyhow::{Context, Result};
use std::path::Path;

/// How to read a drive.
#[derive(clap::Args, Debug, Clone)]
pub struct DriveArgs {
    /// The drive's layout (default: detected from its files): kitti (KITTI odometry,
    /// SemanticKITTI, simulated, KITTI object, a folder of scans), kitti-raw, kitti-360,
    /// nuscenes (v1.0 JSON tables), mcap (ROS 2 bag), las.
    #[arg(long, value_enum)]
    pub layout: Option<drives::Layout>,
    /// ROS 2 bags: the sensor_msgs/PointCloud2 topic (default: the bag's only one).
    #[arg(long)]
    pub lidar_topic: Option<String>,
    /// ROS 2 bags: comma-separated Image / CompressedImage topics (default: all of them).
    #[arg(long, value_delimiter = ',')]
    pub image_topics: Option<Vec<String>>,
    /// ROS 2 bags: largest difference between a scan's stamp and its image's, seconds.
    #[arg(long, default_value_t = drives::mcap::DEFAULT_MAX_GAP_S, value_parser = seconds)]
    pub max_stamp_gap: f64,
}

impl DriveArgs {
    /// The library's options, with the calibration `calib` replacing the drive's own.
    pub fn options(&self, calib: Option<&Path>) -> drives::OpenOptions {
        drives::OpenOptions {
            layout: self.layout,
            calib: calib.map(Path::to_path_buf),
            mcap: drives::mcap::McapOptions {
                lidar_topic: self.lidar_topic.clone(),
                image_topics: self.image_topics.clone(),
                max_gap_s: self.max_stamp_gap,
            },
        }
    }

    /// Open the drive at `path`.
    pub fn open(&self, path: &Path, calib: Option<&Path>) -> Result<Box<dyn drives::Drive>> {
        drives::open(path, &self.options(calib))
            .with_context(|| format!("opening the drive {}", path.display()))
    }
}

/// clap value parser of a duration in seconds, finite and >= 0 (anything else: exit 2).
fn seconds(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a number of seconds >= 0")),
    }
}
