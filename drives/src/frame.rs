//! What a drive lists per frame: [`Frame`], where its scan and images come from.

use std::path::{Path, PathBuf};

/// Where a scan or an image is stored.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// A file of its own.
    File(PathBuf),
    /// A message of a ROS 2 bag.
    Message {
        /// The bag file.
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// The message's header stamp, nanoseconds.
        stamp_ns: u64,
    },
}

impl Source {
    /// The file holding it (the bag for a message): its modification time tells whether
    /// outputs made from it are stale.
    pub fn file(&self) -> &Path {
        match self {
            Source::File(p) => p,
            Source::Message { bag, .. } => bag,
        }
    }
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Source::File(p) => write!(f, "{}", p.display()),
            Source::Message {
                bag,
                topic,
                stamp_ns,
            } => write!(f, "{} {topic} @ {stamp_ns} ns", bag.display()),
        }
    }
}

/// One frame of a drive: a lidar scan and the images taken with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The frame's name, unique in the drive (output files are named after it).
    pub name: String,
    /// Where the scan is.
    pub scan: Source,
    /// The scan's time, seconds (since the Unix epoch where the layout says so), where the
    /// layout records one.
    pub timestamp_s: Option<f64>,
    /// Per camera (by the calibration's camera name) where its image of this frame is; a
    /// camera without an image of this frame is absent.
    pub images: Vec<(String, Source)>,
}

impl Frame {
    /// The image of `camera`, when the frame has one.
    pub fn image(&self, camera: &str) -> Option<&Source> {
        self.images
            .iter()
            .find(|(c, _)| c == camera)
            .map(|(_, s)| s)
    }
}

/// An image as a drive hands it over.
#[derive(Debug, Clone)]
pub enum ImageData {
    /// An image file (PNG, JPEG) to be opened as it is.
    File(PathBuf),
    /// Decoded pixels (images stored inside a bag).
    Pixels(image::RgbImage),
}
