//! Building a training dataset from a drive: `roadlabel project`.
//!
//! # Layout of `DATASET/`
//! - `images/<frame>_<camera>.png`: the camera image (copied when it is a PNG);
//! - `road/<...>.png`: 255 where a road point fell, else 0;
//! - `points/<...>.png`: 255 where any kept point fell (the loss mask), else 0;
//! - `gt/<...>.png`: the dense 2D road mask (255 road, 0 not road, 128 void: not scored), when
//!   the drive has one (see [`drive`]);
//! - `overlay/<...>.png`: road points green, other points red, over the image;
//! - `meta/<...>.json`: the [`SampleRecord`] of each sample (what makes a run resumable: a frame
//!   whose records all exist is skipped unless `force`);
//! - `manifest.json`: the [`Manifest`] (frames, cameras, sizes, counts, parameters, failures).
//!
//! With `evocargo` also the layout of the paper's public PyTorch code:
//! `images/{train,val}/<...>.jpg`, `seg_points/{train,val}/<...>.npy` (road pixels) and
//! `seg_points_total/{train,val}/<...>.npy` (all kept pixels), each an int64 `N x 2` array of
//! distinct `(row, col)` in row-major order, and `seg_masks/{train,val}/<...>.png` (0/255) when a
//! dense mask exists.
//!
//! # Train / validation split
//! With the frames sorted by name and numbered from 0, frame `i` is validation when
//! `val_every > 0` and `i % val_every == val_every - 1` (default 5: every fifth frame, 20 %), else
//! training; all cameras of a frame go to the same split. The split is written to every record,
//! for the trainer too.

pub mod drive;
pub mod error;
pub mod manifest;
pub mod neighbours;
pub mod npy;
pub mod sanity;
pub mod write;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;

pub use drive::{CalibSource, GtKind};
pub use error::{DatasetError, FrameError};
pub use manifest::{FailedFrame, Manifest, SampleRecord};
pub use neighbours::Neighbours;

use crate::{project_frame, ProjectParams};

/// What to build.
#[derive(Debug, Clone)]
pub struct DatasetOptions {
    /// The drive folder (KITTI layout).
    pub drive: PathBuf,
    /// Folder of `<frame>.label` files; `None`: every point goes to the points mask, none is road.
    pub labels: Option<PathBuf>,
    /// Calibration file, or folder of per-frame `<frame>.txt` files.
    pub calib: PathBuf,
    /// Cameras to project into; `None`: every camera of the calibration that has an image folder.
    pub cameras: Option<Vec<String>>,
    /// Output folder.
    pub out: PathBuf,
    /// Projection parameters.
    pub params: ProjectParams,
    /// Also write the evocargo layout.
    pub evocargo: bool,
    /// Validation split rule (see the module docs); default 5.
    pub val_every: usize,
    /// Redo frames whose outputs exist.
    pub force: bool,
    /// Project the labelled ground of each frame's neighbouring scans with it (needs
    /// `labels`); `None`: each scan alone.
    pub neighbours: Option<Neighbours>,
}

/// What happened to one frame.
#[derive(Debug)]
pub enum FrameOutcome {
    /// Projected and written.
    Done(Vec<SampleRecord>),
    /// Outputs existed (resumed run); the records were read back.
    Skipped(Vec<SampleRecord>),
    /// Failed; the batch went on.
    Failed(FrameError),
    /// Not started: an interrupt arrived first ([`durable::interrupt`]); a rerun does it.
    Interrupted,
}

/// Where the time went, seconds summed over all worker threads (so on `n` threads the wall
/// time is about the sum over `n`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageSeconds {
    /// Reading and decoding inputs: scan, labels, calibration, image, dense mask.
    pub read: f64,
    /// [`project_frame`] itself.
    pub project: f64,
    /// Encoding (PNG, JPEG, .npy, JSON) and writing outputs.
    pub write: f64,
}

/// Nanosecond counters behind [`StageSeconds`].
#[derive(Default)]
struct Timers {
    read: AtomicU64,
    project: AtomicU64,
    write: AtomicU64,
}

impl Timers {
    fn add(counter: &AtomicU64, since: Instant) {
        counter.fetch_add(since.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }

    fn seconds(&self) -> StageSeconds {
        let s = |c: &AtomicU64| c.load(Ordering::Relaxed) as f64 * 1e-9;
        StageSeconds {
            read: s(&self.read),
            project: s(&self.project),
            write: s(&self.write),
        }
    }
}

/// The result of a run.
#[derive(Debug)]
pub struct DatasetSummary {
    /// Time per stage over the frames done now.
    pub seconds: StageSeconds,
    /// Frames projected now.
    pub done: usize,
    /// Frames skipped because their outputs existed.
    pub skipped: usize,
    /// Frames that failed, with their errors.
    pub failed: Vec<FrameError>,
    /// Frames not started because an interrupt arrived (the manifest holds the others).
    pub interrupted: usize,
    /// The manifest written.
    pub manifest: Manifest,
}

/// The sub-folders of a dataset.
const DIRS: [&str; 6] = ["images", "road", "points", "gt", "overlay", "meta"];
/// The sub-folders of the evocargo layout, each with `train/` and `val/`.
const EVOCARGO_DIRS: [&str; 4] = ["images", "seg_points", "seg_points_total", "seg_masks"];

/// Every folder under a dataset's root that this crate writes files into.
pub fn output_dirs() -> Vec<String> {
    let evo = EVOCARGO_DIRS
        .iter()
        .flat_map(|d| ["train", "val"].map(|s| format!("{d}/{s}")));
    DIRS.iter().map(|d| d.to_string()).chain(evo).collect()
}

/// Build the dataset from a drive folder in KITTI layout (`opts.drive`, calibration
/// `opts.calib`); see [`build_dataset_from`] for every other layout. Frames run in parallel
/// (rayon); `on_frame` is called once per frame as it finishes (for a progress bar). Per-frame
/// failures are collected, not fatal; the manifest is written at the end in every case.
pub fn build_dataset(
    opts: &DatasetOptions,
    on_frame: &(dyn Fn(&str, &FrameOutcome) + Sync),
) -> Result<DatasetSummary, DatasetError> {
    let summary = build_frames(opts, None, on_frame)?;
    write_manifest(&opts.out, &summary.manifest)?;
    Ok(summary)
}

/// Writes `out/manifest.json`.
pub fn write_manifest(out: &Path, manifest: &Manifest) -> Result<(), DatasetError> {
    let path = out.join("manifest.json");
    let json = serde_json::to_vec_pretty(manifest).map_err(|e| DatasetError::Io {
        path: path.clone(),
        source: e.into(),
    })?;
    write::write_atomic(&path, &json).map_err(|source| DatasetError::Io { path, source })
}

/// [`build_dataset`] over the frames `frames` of the drive (indices in name order; `None`: all)
/// without writing `manifest.json`: one shard's part. The train / validation split still
/// follows each frame's index in the whole drive, and the returned manifest holds only these
/// frames (see [`Manifest::merged`]).
pub fn build_frames(
    opts: &DatasetOptions,
    frames: Option<std::ops::Range<usize>>,
    on_frame: &(dyn Fn(&str, &FrameOutcome) + Sync),
) -> Result<DatasetSummary, DatasetError> {
    opts.params.validate()?;
    let drive = drives::kitti::KittiDrive::open(&opts.drive, Some(&opts.calib))?;
    build_frames_from(&drive, opts, frames, on_frame)
}

/// Build the dataset from an opened drive of any layout ([`drives::open`]); `opts.drive` and
/// `opts.calib` are only recorded in the manifest.
pub fn build_dataset_from(
    drive: &dyn drives::Drive,
    opts: &DatasetOptions,
    on_frame: &(dyn Fn(&str, &FrameOutcome) + Sync),
) -> Result<DatasetSummary, DatasetError> {
    let summary = build_frames_from(drive, opts, None, on_frame)?;
    write_manifest(&opts.out, &summary.manifest)?;
    Ok(summary)
}

/// [`build_frames`] over an opened drive of any layout.
pub fn build_frames_from(
    drive: &dyn drives::Drive,
    opts: &DatasetOptions,
    frames: Option<std::ops::Range<usize>>,
    on_frame: &(dyn Fn(&str, &FrameOutcome) + Sync),
) -> Result<DatasetSummary, DatasetError> {
    opts.params.validate()?;
    let cameras = choose_cameras(opts, drive)?;
    let mkdir = |p: PathBuf| {
        std::fs::create_dir_all(&p).map_err(|source| DatasetError::Io { path: p, source })
    };
    for d in DIRS {
        mkdir(opts.out.join(d))?;
    }
    if opts.evocargo {
        for d in EVOCARGO_DIRS {
            for s in ["train", "val"] {
                mkdir(opts.out.join(d).join(s))?;
            }
        }
    }
    let timers = Timers::default();
    let todo: Vec<usize> = (0..drive.frames().len())
        .filter(|i| frames.as_ref().is_none_or(|r| r.contains(i)))
        .collect();
    // With neighbours, frames go in runs whose neighbours' ground is read once per run.
    let run = match opts.neighbours {
        Some(_) => NEIGHBOUR_RUN,
        None => todo.len().max(1),
    };
    let mut outcomes: Vec<(String, FrameOutcome)> = Vec::with_capacity(todo.len());
    for chunk in todo.chunks(run) {
        let ctxs: Vec<FrameCtx> = chunk
            .iter()
            .map(|&i| FrameCtx::new(opts, drive, i, &cameras, &timers))
            .collect();
        let resumed: Vec<Option<Vec<SampleRecord>>> = ctxs.par_iter().map(|c| c.resume()).collect();
        let to_run = ctxs.iter().zip(&resumed).filter(|(_, r)| r.is_none());
        let ground = neighbour_ground(opts, drive, to_run.map(|(c, _)| c.index), &timers);
        let chunk_outcomes: Vec<(String, FrameOutcome)> = ctxs
            .par_iter()
            .zip(resumed)
            .map(|(ctx, resumed)| {
                let outcome = match resumed {
                    Some(records) => FrameOutcome::Skipped(records),
                    None if durable::interrupt::requested() => FrameOutcome::Interrupted,
                    None => match ctx.run(&ground) {
                        Ok(records) => FrameOutcome::Done(records),
                        Err(e) => FrameOutcome::Failed(e),
                    },
                };
                on_frame(ctx.frame, &outcome);
                (ctx.frame.to_string(), outcome)
            })
            .collect();
        outcomes.extend(chunk_outcomes);
    }

    let (mut done, mut skipped, mut interrupted) = (0, 0, 0);
    let (mut samples, mut failed, mut failed_records) = (vec![], vec![], vec![]);
    for (frame, o) in outcomes {
        match o {
            FrameOutcome::Done(r) => {
                done += 1;
                samples.extend(r);
            }
            FrameOutcome::Skipped(r) => {
                skipped += 1;
                samples.extend(r);
            }
            FrameOutcome::Failed(e) => {
                failed_records.push(FailedFrame {
                    frame,
                    error: e.to_string(),
                });
                failed.push(e);
            }
            FrameOutcome::Interrupted => interrupted += 1,
        }
    }
    samples.sort_by(|a, b| a.name.cmp(&b.name));
    let manifest = Manifest {
        version: 1,
        drive: opts.drive.display().to_string(),
        labels: opts.labels.as_ref().map(|p| p.display().to_string()),
        calib: opts.calib.display().to_string(),
        cameras: cameras.clone(),
        evocargo: opts.evocargo,
        val_every: opts.val_every,
        params: opts.params.clone(),
        totals: manifest::total(&samples),
        gt_agreement: manifest::gt_agreement(&samples),
        samples,
        failed: failed_records,
    };
    Ok(DatasetSummary {
        seconds: timers.seconds(),
        done,
        skipped,
        failed,
        interrupted,
        manifest,
    })
}

/// The cameras asked for, or every camera of the calibration with images in the drive.
fn choose_cameras(
    opts: &DatasetOptions,
    drive: &dyn drives::Drive,
) -> Result<Vec<String>, DatasetError> {
    if let Some(c) = &opts.cameras {
        if c.is_empty() {
            return Err(DatasetError::Cameras("--cameras: empty list".into()));
        }
        return Ok(c.clone());
    }
    let found = drive.cameras();
    if found.is_empty() {
        let rig = drive.rig(0)?;
        return Err(DatasetError::Cameras(format!(
            "no camera of the calibration `{}` ({}) has an image folder in `{}`",
            drive.calib_path(0).display(),
            rig.names().join(", "),
            drive.root().display()
        )));
    }
    Ok(found)
}

/// Frames projected together when each takes its neighbours' ground along: the neighbours of
/// a run are read once for all of its frames.
const NEIGHBOUR_RUN: usize = 32;

/// Frame `index`'s labels from `dir/<frame>.label`, checked against its `points`.
fn frame_labels(
    drive: &dyn drives::Drive,
    dir: &Path,
    index: usize,
    points: usize,
) -> Result<Vec<u32>, FrameError> {
    let f = &drive.frames()[index];
    let path = dir.join(format!("{}.label", f.name));
    if !path.is_file() {
        return Err(FrameError::NoLabels {
            frame: f.name.clone(),
            path,
        });
    }
    autolabel::io::labels::read_labels_for(&path, f.scan.file(), points).map_err(|source| {
        FrameError::Labels {
            frame: f.name.clone(),
            source,
        }
    })
}

/// The labelled ground of every neighbour of the frames `run` (none without
/// `opts.neighbours`), each scan and label file read once; one that cannot be read is `None`
/// (a frame that failed to label: its neighbours go without it and count it missing). The
/// reading counts in `timers.read`.
fn neighbour_ground(
    opts: &DatasetOptions,
    drive: &dyn drives::Drive,
    run: impl Iterator<Item = usize>,
    timers: &Timers,
) -> neighbours::GroundCache {
    let (Some(nb), Some(dir)) = (&opts.neighbours, &opts.labels) else {
        return Default::default();
    };
    let n = drive.frames().len();
    // Neighbours without a pose are not read: they are counted missing.
    let need: std::collections::BTreeSet<usize> = run
        .flat_map(|i| nb.of(i, n))
        .filter(|&j| j < nb.poses.len())
        .collect();
    need.into_par_iter()
        .map(|j| {
            let t = Instant::now();
            let scan = drive.read_scan(j).ok();
            let labels = scan
                .as_ref()
                .and_then(|s| frame_labels(drive, dir, j, s.len()).ok());
            let ground = scan
                .zip(labels)
                .map(|(s, l)| neighbours::Ground::of(&s, &l));
            Timers::add(&timers.read, t);
            (j, ground)
        })
        .collect()
}

/// Everything one frame needs.
struct FrameCtx<'a> {
    opts: &'a DatasetOptions,
    drive: &'a dyn drives::Drive,
    index: usize,
    cameras: &'a [String],
    frame: &'a str,
    scan: &'a Path,
    split: &'static str,
    timers: &'a Timers,
}

impl<'a> FrameCtx<'a> {
    fn new(
        opts: &'a DatasetOptions,
        drive: &'a dyn drives::Drive,
        index: usize,
        cameras: &'a [String],
        timers: &'a Timers,
    ) -> Self {
        let f = &drive.frames()[index];
        let v = opts.val_every;
        Self {
            opts,
            drive,
            index,
            cameras,
            frame: &f.name,
            scan: f.scan.file(),
            split: if v > 0 && index % v == v - 1 {
                "val"
            } else {
                "train"
            },
            timers,
        }
    }

    fn meta_path(&self, camera: &str) -> PathBuf {
        self.opts
            .out
            .join("meta")
            .join(format!("{}_{camera}.json", self.frame))
    }

    /// The records of a finished frame, when every camera's record exists and matches what is
    /// asked now (same evocargo choice, same split); `None` to (re)do the frame.
    fn resume(&self) -> Option<Vec<SampleRecord>> {
        if self.opts.force {
            return None;
        }
        let mut out = Vec::with_capacity(self.cameras.len());
        for cam in self.cameras {
            let bytes = std::fs::read(self.meta_path(cam)).ok()?;
            let r: SampleRecord = serde_json::from_slice(&bytes).ok()?;
            if (self.opts.evocargo && !r.evocargo) || r.split != self.split {
                return None;
            }
            if (r.accumulated, r.accumulated_from_m) != self.accumulation() {
                return None;
            }
            let all_there = [&r.image, &r.road, &r.points, &r.overlay]
                .iter()
                .all(|p| self.opts.out.join(p).is_file());
            if !all_there {
                return None;
            }
            out.push(r);
        }
        Some(out)
    }

    /// A drive's error as this frame's: scans and calibration keep their own variants.
    fn read_err(&self, e: drives::DriveError) -> FrameError {
        let frame = self.frame.to_string();
        match e {
            drives::DriveError::Scan(source) => FrameError::Cloud { frame, source },
            drives::DriveError::Calib(source) => FrameError::Calib { frame, source },
            source => FrameError::Read { frame, source },
        }
    }

    fn io(&self, path: &Path) -> impl FnOnce(std::io::Error) -> FrameError + '_ {
        let path = path.to_path_buf();
        move |source| FrameError::Io {
            frame: self.frame.to_string(),
            path,
            source,
        }
    }

    fn write(&self, rel: &str, bytes: &[u8]) -> Result<(), FrameError> {
        let path = self.opts.out.join(rel);
        write::write_atomic(&path, bytes).map_err(self.io(&path))
    }

    /// The neighbouring scans on either side projected with each scan and the range they
    /// start at (`(0, 0.0)`: none).
    fn accumulation(&self) -> (usize, f32) {
        self.opts
            .neighbours
            .as_ref()
            .map_or((0, 0.0), |n| (n.scans, n.min_range_m))
    }

    /// Append the labelled ground of this frame's neighbouring scans (read into `ground`) to
    /// its `cloud` and `labels`: `(points added, neighbours left out)`; a neighbour whose
    /// scan or labels could not be read (a frame that failed to label) is left out.
    fn add_neighbours(
        &self,
        nb: &Neighbours,
        ground: &neighbours::GroundCache,
        cloud: &mut autolabel::PointCloud,
        labels: &mut Vec<u32>,
    ) -> (usize, usize) {
        let (mut added, mut missing) = (0, 0);
        for j in nb.of(self.index, self.drive.frames().len()) {
            match (ground.get(&j), nb.relative(self.index, j)) {
                (Some(Some(g)), Some(t)) => {
                    added += neighbours::append_ground(cloud, labels, g, &t, nb.min_range_m)
                }
                _ => missing += 1,
            }
        }
        (added, missing)
    }

    /// Project the frame (with `ground`, its neighbours' ground, when asked for) and write
    /// its samples.
    fn run(&self, ground: &neighbours::GroundCache) -> Result<Vec<SampleRecord>, FrameError> {
        let frame = self.frame.to_string();
        let t_read = Instant::now();
        let mut cloud = self
            .drive
            .read_scan(self.index)
            .map_err(|e| self.read_err(e))?;
        let mut labels = match &self.opts.labels {
            None => None,
            Some(dir) => Some(frame_labels(self.drive, dir, self.index, cloud.len())?),
        };
        let mut along = (0, 0);
        if let (Some(nb), Some(l)) = (&self.opts.neighbours, &mut labels) {
            along = self.add_neighbours(nb, ground, &mut cloud, l);
        }
        let rig = self.drive.rig(self.index).map_err(|e| self.read_err(e))?;
        // Check every camera before writing anything, so a bad frame leaves no partial outputs.
        let mut prepared = Vec::with_capacity(self.cameras.len());
        for name in self.cameras {
            let Some(cam) = rig.camera(name) else {
                return Err(FrameError::MissingCamera {
                    frame,
                    camera: name.clone(),
                    calib: self.drive.calib_path(self.index),
                    available: rig.names().join(", "),
                });
            };
            let listed = self.drive.frames()[self.index].image(name).is_some();
            let data = match listed {
                true => self
                    .drive
                    .image(self.index, name)
                    .map_err(|e| self.read_err(e))?,
                // No image of this camera within the bag's stamp tolerance: not a sample.
                false if self.drive.images_by_stamp() => continue,
                false => {
                    return Err(FrameError::MissingImage {
                        frame: frame.clone(),
                        camera: name.clone(),
                        path: self.drive.root().join(name).join(self.frame),
                    })
                }
            };
            let (img_path, img) = match data {
                drives::ImageData::File(img_path) => {
                    let img = image::open(&img_path)
                        .map_err(|source| FrameError::Image {
                            frame: frame.clone(),
                            path: img_path.clone(),
                            source,
                        })?
                        .to_rgb8();
                    (img_path, img)
                }
                // Decoded pixels (a bag's image): messages name the bag; PNG bytes are encoded.
                drives::ImageData::Pixels(img) => (self.scan.to_path_buf(), img),
            };
            let mut cam = cam.clone();
            if cam.has_size() && (cam.width, cam.height) != img.dimensions() {
                return Err(FrameError::ImageSize {
                    frame,
                    camera: name.clone(),
                    path: img_path,
                    width: img.width(),
                    height: img.height(),
                    calib_width: cam.width,
                    calib_height: cam.height,
                });
            }
            (cam.width, cam.height) = img.dimensions();
            let gt = match drive::gt_path(self.drive.root(), name, self.frame) {
                None => None,
                Some((path, kind)) => {
                    let g = drive::read_gt(&path, kind).map_err(|source| FrameError::Image {
                        frame: frame.clone(),
                        path: path.clone(),
                        source,
                    })?;
                    if g.dimensions() != img.dimensions() {
                        return Err(FrameError::GtSize {
                            frame,
                            path,
                            width: g.width(),
                            height: g.height(),
                            image_width: img.width(),
                            image_height: img.height(),
                        });
                    }
                    Some(g)
                }
            };
            prepared.push((cam, img_path, img, gt));
        }
        Timers::add(&self.timers.read, t_read);
        let mut records = Vec::with_capacity(prepared.len());
        for (cam, img_path, img, gt) in prepared {
            let t_project = Instant::now();
            let mut masks = project_frame(&cloud, labels.as_deref(), &cam, &self.opts.params)
                .map_err(|source| FrameError::Project {
                    frame: frame.clone(),
                    camera: cam.name.clone(),
                    source,
                })?;
            (
                masks.counts.neighbour_points,
                masks.counts.neighbours_missing,
            ) = along;
            Timers::add(&self.timers.project, t_project);
            let t_write = Instant::now();
            records.push(self.write_sample(&cam.name, &img_path, &img, gt.as_ref(), &masks)?);
            Timers::add(&self.timers.write, t_write);
        }
        Ok(records)
    }

    fn write_sample(
        &self,
        camera: &str,
        img_path: &Path,
        img: &image::RgbImage,
        gt: Option<&image::GrayImage>,
        masks: &crate::FrameMasks,
    ) -> Result<SampleRecord, FrameError> {
        let name = format!("{}_{camera}", self.frame);
        let rel = |dir: &str| format!("{dir}/{name}.png");
        let is_png = img_path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"))
            && img_path != self.scan;
        let image_bytes = if is_png {
            std::fs::read(img_path).map_err(self.io(img_path))?
        } else {
            write::png_rgb(img).map_err(self.io(img_path))?
        };
        self.write(&rel("images"), &image_bytes)?;
        self.write(
            &rel("road"),
            &write::png_gray(&masks.road).map_err(self.io(Path::new(&rel("road"))))?,
        )?;
        self.write(
            &rel("points"),
            &write::png_gray(&masks.points).map_err(self.io(Path::new(&rel("points"))))?,
        )?;
        let ov = write::overlay(img, &masks.road, &masks.points);
        self.write(
            &rel("overlay"),
            &write::png_rgb(&ov).map_err(self.io(Path::new(&rel("overlay"))))?,
        )?;
        if let Some(g) = gt {
            self.write(
                &rel("gt"),
                &write::png_gray(g).map_err(self.io(Path::new(&rel("gt"))))?,
            )?;
        }
        if self.opts.evocargo {
            let s = self.split;
            let jpg = format!("images/{s}/{name}.jpg");
            self.write(
                &jpg,
                &write::jpeg_rgb(img).map_err(self.io(Path::new(&jpg)))?,
            )?;
            let road = npy::encode_i64_pairs(&write::set_pixels(&masks.road));
            self.write(&format!("seg_points/{s}/{name}.npy"), &road)?;
            let all = npy::encode_i64_pairs(&write::set_pixels(&masks.points));
            self.write(&format!("seg_points_total/{s}/{name}.npy"), &all)?;
            if let Some(g) = gt {
                // The paper's layout has no void: road 255, everything else 0.
                let mut b = g.clone();
                b.pixels_mut()
                    .for_each(|p| p.0[0] = if p.0[0] == drive::GT_ROAD { 255 } else { 0 });
                let p = format!("seg_masks/{s}/{name}.png");
                self.write(&p, &write::png_gray(&b).map_err(self.io(Path::new(&p)))?)?;
            }
        }
        let (accumulated, accumulated_from_m) = self.accumulation();
        let record = SampleRecord {
            frame: self.frame.to_string(),
            camera: camera.to_string(),
            name: name.clone(),
            width: masks.width,
            height: masks.height,
            image: rel("images"),
            road: rel("road"),
            points: rel("points"),
            gt: gt.map(|_| rel("gt")),
            overlay: rel("overlay"),
            split: self.split.to_string(),
            evocargo: self.opts.evocargo,
            accumulated,
            accumulated_from_m,
            counts: masks.counts,
            road_points_on_gt: gt.map(|g| {
                masks
                    .pixels
                    .iter()
                    .filter(|p| p.road && g.get_pixel(p.col, p.row)[0] == 255)
                    .count()
            }),
        };
        let meta = self.meta_path(camera);
        let json = serde_json::to_vec_pretty(&record).map_err(|e| FrameError::Io {
            frame: self.frame.to_string(),
            path: meta.clone(),
            source: e.into(),
        })?;
        write::write_atomic(&meta, &json).map_err(self.io(&meta))?;
        Ok(record)
    }
}
