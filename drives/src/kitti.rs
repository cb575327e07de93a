//! The KITTI folder layouts, as the rest of roadlabel always read them: KITTI odometry and
//! SemanticKITTI sequences, simulated drives (`sequences/00`), KITTI object / road
//! (`velodyne/`, `image_2/`, `calib/<frame>.txt`), a plain folder of scans, or one scan file.
//! A folder of LAS / LAZ scans is read the same way (layout [`Layout::Las`]).
//!
//! Frames: the scan files of `velodyne/` (or of the folder itself when it has no `velodyne/`),
//! sorted by name, named by their file name without the scan extension. Cameras: the
//! calibration's cameras with an image folder named like them (`image_2/<frame>.png`,
//! `.jpg` or `.jpeg`). Calibration: the one given, else `calib.txt`, else `calib/`.

use std::path::{Path, PathBuf};

use crate::error::DriveError;
use crate::frame::{Frame, ImageData, Source};
use crate::layout::{files, is_scan, Layout};
use crate::scan::{frame_name, read_scan};
use crate::Drive;

/// Where the calibration of a frame comes from.
#[derive(Debug, Clone)]
pub enum CalibSource {
    /// One calibration for the whole drive.
    Single {
        /// The file (or folder) it was read from.
        path: PathBuf,
        /// The rig.
        rig: calib::Rig,
    },
    /// One file per frame, `<dir>/<frame>.txt` (KITTI object / road).
    PerFrame {
        /// The folder.
        dir: PathBuf,
    },
}

impl CalibSource {
    /// `path` is a file (one calibration), a folder holding `<frame>.txt` for the first frame
    /// (per-frame files), or a folder `calib::load` understands (KITTI raw / KITTI-360 pair).
    pub fn open(path: &Path, first_frame: Option<&str>) -> Result<Self, calib::CalibError> {
        if path.is_dir() {
            if let Some(f) = first_frame {
                if path.join(format!("{f}.txt")).is_file() {
                    return Ok(CalibSource::PerFrame {
                        dir: path.to_path_buf(),
                    });
                }
            }
        }
        Ok(CalibSource::Single {
            path: path.to_path_buf(),
            rig: calib::load(path)?,
        })
    }

    /// The calibration file of `frame`.
    pub fn path_for(&self, frame: &str) -> PathBuf {
        match self {
            CalibSource::Single { path, .. } => path.clone(),
            CalibSource::PerFrame { dir } => dir.join(format!("{frame}.txt")),
        }
    }

    /// The rig of `frame`.
    pub fn rig_for(&self, frame: &str) -> Result<calib::Rig, calib::CalibError> {
        match self {
            CalibSource::Single { rig, .. } => Ok(rig.clone()),
            CalibSource::PerFrame { .. } => calib::load(&self.path_for(frame)),
        }
    }
}

/// The calibration a KITTI folder holds: `calib.txt`, else `calib/`, else none.
pub fn default_calib(root: &Path) -> Option<PathBuf> {
    let file = root.join("calib.txt");
    if file.is_file() {
        Some(file)
    } else if root.join("calib").is_dir() {
        Some(root.join("calib"))
    } else {
        None
    }
}

/// The scan files of a KITTI folder (`velodyne/`, else the folder itself; or the one file),
/// sorted by name; refused when empty or when two share a frame name.
pub fn list_scans(input: &Path) -> Result<Vec<PathBuf>, DriveError> {
    if input.is_file() {
        return Ok(vec![input.to_path_buf()]);
    }
    if !input.is_dir() {
        return Err(DriveError::layout(input, "no such file or folder"));
    }
    let dir = if input.join("velodyne").is_dir() {
        input.join("velodyne")
    } else {
        input.to_path_buf()
    };
    if let Err(e) = std::fs::read_dir(&dir) {
        return Err(DriveError::io(&dir, e));
    }
    let v = files(&dir, is_scan);
    // Two scans with one frame name (scan.bin and scan.ply, or two names that differ only
    // in bytes that are not UTF-8) would write the same label file.
    let mut names: std::collections::HashMap<String, &PathBuf> = Default::default();
    for p in &v {
        if let Some(other) = names.insert(frame_name(p), p) {
            return Err(DriveError::layout(
                &dir,
                format!(
                    "{} and {} have the same frame name `{}`: their labels would overwrite each other; move one of them",
                    other.display(),
                    p.display(),
                    frame_name(p)
                ),
            ));
        }
    }
    if v.is_empty() {
        return Err(DriveError::layout(
            &dir,
            "no scan files (.bin, .pcd.bin, .ply, .pcd, .las, .laz)",
        ));
    }
    Ok(v)
}

/// The image of `frame` in folder `dir`: `<frame>.png`, `.jpg` or `.jpeg`.
pub fn image_file(dir: &Path, frame: &str) -> Option<PathBuf> {
    ["png", "jpg", "jpeg"]
        .iter()
        .map(|e| dir.join(format!("{frame}.{e}")))
        .find(|p| p.is_file())
}

/// A KITTI-style folder drive.
#[derive(Debug)]
pub struct KittiDrive {
    root: PathBuf,
    layout: Layout,
    frames: Vec<Frame>,
    cameras: Vec<String>,
    /// The calibration asked for or found; read lazily on error so that labelling, which needs
    /// none, works beside a broken calibration file.
    calib_path: Option<PathBuf>,
    calib: Option<CalibSource>,
}

impl KittiDrive {
    /// Open `input` (folder or scan file) with the calibration `calib`, else the folder's own.
    pub fn open(input: &Path, calib: Option<&Path>) -> Result<Self, DriveError> {
        let scans = list_scans(input)?;
        let root = if input.is_file() {
            input.parent().map(Path::to_path_buf).unwrap_or_default()
        } else {
            input.to_path_buf()
        };
        let layout = if scans.iter().all(|s| crate::layout::is_las(s)) {
            Layout::Las
        } else {
            Layout::Kitti
        };
        let names: Vec<String> = scans.iter().map(|s| frame_name(s)).collect();
        let calib_path = calib
            .map(Path::to_path_buf)
            .or_else(|| default_calib(&root));
        let calib = calib_path
            .as_ref()
            .and_then(|p| CalibSource::open(p, names.first().map(String::as_str)).ok());
        let cameras: Vec<String> = match calib.as_ref().and_then(|c| c.rig_for(&names[0]).ok()) {
            Some(rig) => rig
                .names()
                .into_iter()
                .filter(|n| root.join(n).is_dir())
                .map(str::to_string)
                .collect(),
            None => Vec::new(),
        };
        let frames = scans
            .into_iter()
            .zip(names)
            .map(|(scan, name)| {
                let images = cameras
                    .iter()
                    .filter_map(|c| {
                        image_file(&root.join(c), &name).map(|p| (c.clone(), Source::File(p)))
                    })
                    .collect();
                Frame {
                    name,
                    scan: Source::File(scan),
                    timestamp_s: None,
                    images,
                }
            })
            .collect();
        Ok(KittiDrive {
            root,
            layout,
            frames,
            cameras,
            calib_path,
            calib,
        })
    }

    /// Where the calibration comes from, when the drive has one.
    pub fn calib_source(&self) -> Option<&CalibSource> {
        self.calib.as_ref()
    }
}

impl Drive for KittiDrive {
    fn layout(&self) -> Layout {
        self.layout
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
        match &self.calib {
            None => match &self.calib_path {
                Some(p) => format!("{} (unreadable)", p.display()),
                None => "none".into(),
            },
            Some(CalibSource::Single { path, .. }) => path.display().to_string(),
            Some(CalibSource::PerFrame { dir }) => format!("{}/<frame>.txt", dir.display()),
        }
    }

    fn frames_in_sequence(&self) -> bool {
        !matches!(self.calib, Some(CalibSource::PerFrame { .. }))
    }

    fn calib_path(&self, frame: usize) -> PathBuf {
        match (&self.calib, self.frames.get(frame)) {
            (Some(c), Some(f)) => c.path_for(&f.name),
            _ => self
                .calib_path
                .clone()
                .unwrap_or_else(|| self.root.join("calib.txt")),
        }
    }

    fn rig(&self, frame: usize) -> Result<calib::Rig, DriveError> {
        let f = crate::frame_at(self, frame)?;
        match (&self.calib, &self.calib_path) {
            (Some(c), _) => Ok(c.rig_for(&f.name)?),
            (None, Some(p)) => Ok(CalibSource::open(p, Some(&f.name))?.rig_for(&f.name)?),
            (None, None) => Err(DriveError::layout(
                &self.root,
                "no calibration: neither calib.txt nor calib/ (give one with --calib)",
            )),
        }
    }

    fn read_scan(&self, frame: usize) -> Result<autolabel::PointCloud, DriveError> {
        read_scan(crate::frame_at(self, frame)?.scan.file())
    }

    fn image(&self, frame: usize, camera: &str) -> Result<ImageData, DriveError> {
        crate::file_image(self, frame, camera)
    }
}
