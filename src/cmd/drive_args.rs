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

/// [`DriveArgs`] as a shard report records them, so that `roadlabel merge` reads each drive
/// as the shards did (the same layout, topics and stamp tolerance).
#[derive(serde::Serialize, serde::Deserialize, Debug, Clone, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ReadFlags {
    /// `--layout` (its name; `None`: detected).
    pub layout: Option<String>,
    /// `--lidar-topic`.
    pub lidar_topic: Option<String>,
    /// `--image-topics`.
    pub image_topics: Option<Vec<String>>,
    /// `--max-stamp-gap`, seconds (`None` in reports written before it was recorded: the
    /// default).
    pub max_stamp_gap_s: Option<f64>,
}

impl From<&DriveArgs> for ReadFlags {
    fn from(a: &DriveArgs) -> Self {
        ReadFlags {
            layout: a.layout.map(|l| l.name().to_string()),
            lidar_topic: a.lidar_topic.clone(),
            image_topics: a.image_topics.clone(),
            max_stamp_gap_s: Some(a.max_stamp_gap),
        }
    }
}

impl ReadFlags {
    /// The flags back as [`DriveArgs`]; a layout name this binary does not know is an error.
    pub fn drive_args(&self) -> Result<DriveArgs> {
        use clap::ValueEnum;
        let layout =
            match &self.layout {
                Some(name) => Some(drives::Layout::from_str(name, true).map_err(|e| {
                    anyhow::anyhow!("unknown layout `{name}` in a shard report: {e}")
                })?),
                None => None,
            };
        Ok(DriveArgs {
            layout,
            lidar_topic: self.lidar_topic.clone(),
            image_topics: self.image_topics.clone(),
            max_stamp_gap: self
                .max_stamp_gap_s
                .unwrap_or(drives::mcap::DEFAULT_MAX_GAP_S),
        })
    }
}

/// clap value parser of a duration in seconds, finite and >= 0 (anything else: exit 2).
fn seconds(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a number of seconds >= 0")),
    }
}
