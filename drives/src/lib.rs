//! Drive readers: one [`Drive`] trait over every layout a user unpacks.
//!
//! | layout | what [`detect`] looks for | module |
//! |---|---|---|
//! | `kitti` | `velodyne/` (KITTI odometry, SemanticKITTI, simulated, KITTI object) or a folder of scans | [`kitti`] |
//! | `kitti-raw` | `velodyne_points/data/` of a `<date>_drive_<n>_sync` folder | [`kitti_raw`] |
//! | `kitti-360` | `data_3d_raw/<seq>/velodyne_points/data` | [`kitti360`] |
//! | `nuscenes` | `v1.0-*/sample_data.json` (the v1.0 JSON tables) | [`nuscenes`] |
//! | `mcap` | a `.mcap` ROS 2 bag (PointCloud2, Image / CompressedImage, CameraInfo, tf_static) | [`mcap`] |
//! | `las` | `.las` / `.laz` scans | [`las`], through [`kitti`] |
//!
//! A drive lists its frames in order ([`Frame`]: name, scan source, timestamp where the layout
//! has one, per camera its image), gives each frame's calibration ([`Drive::rig`]: per frame
//! where the layout calibrates per sample, as nuScenes), reads scans and images, and the lidar
//! poses where the layout has them ([`Drive::poses`]).
//!
//! ```no_run
//! let drive = drives::open("2011_09_26/2011_09_26_drive_0001_sync".as_ref(), &Default::default())?;
//! let cloud = drive.read_scan(0)?;
//! let cam = drive.rig(0)?.get("image_02")?.clone();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod error;
#[cfg(feature = "fixtures")]
pub mod fixtures;
pub mod frame;
pub mod kitti;
pub mod kitti360;
pub mod kitti_raw;
pub mod las;
pub mod layout;
pub mod mcap;
pub mod nuscenes;
pub mod oxts;
pub mod poses;
pub mod scan;

use std::path::{Path, PathBuf};

pub use error::DriveError;
pub use frame::{Frame, ImageData, Source};
pub use kitti::CalibSource;
pub use layout::{detect, Layout};
pub use scan::{frame_name, read_scan};

/// How to open a drive.
#[derive(Debug, Clone, Default)]
pub struct OpenOptions {
    /// The layout; `None`: [`detect`]ed from the files.
    pub layout: Option<Layout>,
    /// A calibration file or folder replacing the drive's own (for `kitti`: `calib.txt`, a
    /// KITTI object `calib/` folder, or any file `calib::load` reads).
    pub calib: Option<PathBuf>,
    /// Options of ROS 2 bags.
    pub mcap: mcap::McapOptions,
}

/// A drive: frames in order, each with a scan and camera images, and their calibration.
pub trait Drive: Send + Sync {
    /// The layout it was read as.
    fn layout(&self) -> Layout;
    /// The folder (or bag) it was opened from.
    fn root(&self) -> &Path;
    /// The frames, in order.
    fn frames(&self) -> &[Frame];
    /// The calibrated cameras that have images in the drive, in the calibration's order.
    fn cameras(&self) -> Vec<String>;
    /// Where the calibration comes from, in words (files, topics).
    fn calibration(&self) -> String;
    /// The calibration file of frame `i` (for messages).
    fn calib_path(&self, i: usize) -> PathBuf;
    /// The calibration of frame `i`: lidar to each camera.
    fn rig(&self, i: usize) -> Result<calib::Rig, DriveError>;
    /// The scan of frame `i`, points in the file's order.
    fn read_scan(&self, i: usize) -> Result<autolabel::PointCloud, DriveError>;
    /// The image of frame `i` taken by `camera`.
    fn image(&self, i: usize, camera: &str) -> Result<ImageData, DriveError>;
    /// The lidar pose of each frame in the first frame's lidar frame, where the layout has
    /// poses (`None` where it has none).
    fn poses(&self) -> Result<Option<Vec<nalgebra::Isometry3<f64>>>, DriveError> {
        Ok(None)
    }
    /// Whether images are matched to scans by time stamp (a bag), so that a frame may have no
    /// image of a camera within the tolerance: a consumer then leaves that camera out of that
    /// frame instead of failing it. Where images are files of the frame (every other
    /// layout), a missing one is an error.
    fn images_by_stamp(&self) -> bool {
        false
    }
    /// Whether consecutive frames are consecutive scans of one drive, so that checks between
    /// them (the mount estimate jumping) mean something. False where each frame is a capture
    /// of its own (KITTI object / road: a calibration file per frame).
    fn frames_in_sequence(&self) -> bool {
        true
    }
}

/// Open the drive at `path` (a folder or a file), in the layout asked for or the one detected.
pub fn open(path: &Path, opts: &OpenOptions) -> Result<Box<dyn Drive>, DriveError> {
    if !path.exists() {
        return Err(DriveError::layout(path, "no such file or folder"));
    }
    let layout = match opts.layout.or_else(|| detect(path)) {
        Some(l) => l,
        None => {
            return Err(DriveError::layout(
                path,
                "not a drive of any known layout (kitti: velodyne/ or scan files; kitti-raw: velodyne_points/data/; \
                 kitti-360: data_3d_raw/; nuscenes: v1.0-*/sample_data.json; mcap: a .mcap bag; las: .las/.laz files)",
            ))
        }
    };
    let calib = opts.calib.as_deref();
    if calib.is_some() && matches!(layout, Layout::Nuscenes | Layout::Mcap) {
        return Err(DriveError::layout(
            path,
            format!("a {layout} drive carries its own calibration: --calib does not apply"),
        ));
    }
    Ok(match layout {
        Layout::Kitti | Layout::Las => Box::new(kitti::KittiDrive::open(path, calib)?),
        Layout::KittiRaw => Box::new(kitti_raw::KittiRawDrive::open(path, calib)?),
        Layout::Kitti360 => Box::new(kitti360::Kitti360Drive::open(path, calib)?),
        Layout::Nuscenes => Box::new(nuscenes::NuscenesDrive::open(path)?),
        Layout::Mcap => Box::new(mcap::McapDrive::open(path, &opts.mcap)?),
    })
}

/// Frame `i` of `d`, or an error naming the index.
pub(crate) fn frame_at<D: Drive + ?Sized>(d: &D, i: usize) -> Result<&Frame, DriveError> {
    d.frames().get(i).ok_or_else(|| DriveError::NoSuch {
        frame: i.to_string(),
        what: format!("the drive has {} frames", d.frames().len()),
    })
}

/// The image file of frame `i` for `camera` (layouts whose images are files).
pub(crate) fn file_image<D: Drive + ?Sized>(
    d: &D,
    i: usize,
    camera: &str,
) -> Result<ImageData, DriveError> {
    let f = frame_at(d, i)?;
    match f.image(camera) {
        Some(Source::File(p)) => Ok(ImageData::File(p.clone())),
        _ => Err(DriveError::NoSuch {
            frame: f.name.clone(),
            what: format!("no image of camera `{camera}`"),
        }),
    }
}
