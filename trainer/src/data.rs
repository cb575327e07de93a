//! The projector's dataset (`DATASET/manifest.json`, `images/<frame>_<camera>.png`,
//! `road/<same>.png`, `points/<same>.png`, optional `gt/<same>.png`) turned into network inputs,
//! targets and loss masks, loaded on worker threads while the network computes.
//!
//! A **sparse** (lidar) sample has mask 1 at every pixel where a kept lidar point fell
//! (`points` = 255; target 1 where `road` = 255) plus random negatives (target 0): by default each
//! pixel of the top half with probability 0.05, drawn afresh every time the sample is loaded
//! (seeded by run seed, epoch and frame). A **dense** (2D) sample uses `gt` (255 = road, 0 = not
//! road, 128 = void, see [`gt_value`]) with mask 1 at every non-void pixel that comes from the
//! image. `mix_2d` picks which frames with `gt` are
//! trained dense.

use crate::augment::{self, Affine, AugmentParams};
use image::RgbImage;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;

/// ImageNet mean of the RGB channels (0..1 scale), as smp's ResNet encoders expect.
pub const MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet standard deviation of the RGB channels.
pub const STD: [f32; 3] = [0.229, 0.224, 0.225];

/// Errors of reading a dataset.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// A folder or file is missing or unreadable.
    #[error("{path}: {msg}")]
    Io {
        /// The path.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// A mask's size differs from its image's.
    #[error("{path}: size {found:?} differs from the image's {expected:?}")]
    Size {
        /// The mask file.
        path: PathBuf,
        /// Its size (w, h).
        found: (u32, u32),
        /// The image's size.
        expected: (u32, u32),
    },
    /// Bad parameters.
    #[error("data parameters: {0}")]
    Params(String),
}

/// Where random negatives (target 0, mask 1) go in sparse samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Negatives {
    /// Each pixel of the top half of the image with probability `negative_prob` (the reference).
    #[default]
    TopHalf,
    /// Each pixel above the highest projected lidar point of its column with probability
    /// `negative_prob`; columns without points get none.
    AboveHorizon,
    /// No random negatives.
    None,
}

/// Data and augmentation parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DataParams {
    /// Network input width (pixels, multiple of 32). Default 512.
    pub width: u32,
    /// Network input height (pixels, multiple of 32). Default 256.
    pub height: u32,
    /// Placement of random negatives. Default `top-half`.
    pub negatives: Negatives,
    /// Probability of a candidate pixel becoming a negative (0..1). Default 0.05.
    pub negative_prob: f64,
    /// Fraction of the training frames with `gt` that are trained with the dense mask instead
    /// of the lidar masks (0..1). Default 0.
    pub mix_2d: f64,
    /// Fraction of the frames with `gt` held out for validation (0..1). Default 0.2.
    pub val_fraction: f64,
    /// Loader threads. Default 2.
    pub workers: usize,
    /// Batches prepared ahead of the network. Default 2.
    pub prefetch: usize,
    /// Augmentation of training samples.
    pub augment: AugmentParams,
}

impl Default for DataParams {
    fn default() -> Self {
        Self {
            width: 512,
            height: 256,
            negatives: Negatives::TopHalf,
            negative_prob: 0.05,
            mix_2d: 0.0,
            val_fraction: 0.2,
            workers: 2,
            prefetch: 2,
            augment: AugmentParams::default(),
        }
    }
}

impl DataParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), DataError> {
        let bad = |m: String| Err(DataError::Params(m));
        if self.width == 0
            || self.height == 0
            || !self.width.is_multiple_of(32)
            || !self.height.is_multiple_of(32)
        {
            return bad(format!(
                "size {}x{} must be positive multiples of 32",
                self.width, self.height
            ));
        }
        for (n, v) in [
            ("negative_prob", self.negative_prob),
            ("mix_2d", self.mix_2d),
            ("val_fraction", self.val_fraction),
            ("augment.hflip", self.augment.hflip),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(format!("{n} = {v} must be in [0, 1]"));
            }
        }
        let a = &self.augment;
        if !(a.scale_min > 0.0 && a.scale_max >= a.scale_min) {
            return bad(format!(
                "augment scale range {}..{} is invalid",
                a.scale_min, a.scale_max
            ));
        }
        if self.workers == 0 {
            return bad("workers must be at least 1".into());
        }
        Ok(())
    }
}

/// One frame of the dataset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// `<frame>_<camera>` (file stem).
    pub name: String,
    /// Camera image.
    pub image: PathBuf,
    /// Road-point mask, if present.
    pub road: Option<PathBuf>,
    /// All-points mask, if present.
    pub points: Option<PathBuf>,
    /// Dense road mask, if present.
    pub gt: Option<PathBuf>,
    /// The split the manifest assigns (`train` / `val`), if any.
    pub split: Option<String>,
}

/// A dataset folder.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The folder.
    pub root: PathBuf,
    /// Frames sorted by name.
    pub frames: Vec<Frame>,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> DataError {
    DataError::Io {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

impl Dataset {
    /// Opens a dataset: lists `images/` (png or jpg) and pairs each with its masks. A present
    /// `manifest.json` must be valid JSON; the `split` of its `samples` (by `name`) is kept.
    pub fn open(root: &Path) -> Result<Self, DataError> {
        let manifest = root.join("manifest.json");
        let mut splits = std::collections::HashMap::new();
        if manifest.exists() {
            let text = std::fs::read_to_string(&manifest).map_err(|e| io_err(&manifest, e))?;
            let v = serde_json::from_str::<serde_json::Value>(&text)
                .map_err(|e| io_err(&manifest, format!("invalid JSON: {e}")))?;
            for s in v
                .get("samples")
                .and_then(|s| s.as_array())
                .into_iter()
                .flatten()
            {
                if let (Some(n), Some(sp)) = (
                    s.get("name").and_then(|n| n.as_str()),
                    s.get("split").and_then(|n| n.as_str()),
                ) {
                    splits.insert(n.to_string(), sp.to_string());
                }
            }
        }
        let images = root.join("images");
        let rd =
            std::fs::read_dir(&images).map_err(|e| io_err(&images, format!("cannot list: {e}")))?;
        let mut frames = Vec::new();
        for entry in rd {
            let path = entry.map_err(|e| io_err(&images, e))?.path();
            let ext = path
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("")
                .to_ascii_lowercase();
            if !matches!(ext.as_str(), "png" | "jpg" | "jpeg") {
                continue;
            }
            let Some(name) = path
                .file_stem()
                .and_then(|s| s.to_str())
                .map(str::to_string)
            else {
                continue;
            };
            let find = |dir: &str| {
                let p = root.join(dir).join(format!("{name}.png"));
                p.exists().then_some(p)
            };
            frames.push(Frame {
                road: find("road"),
                points: find("points"),
                gt: find("gt"),
                split: splits.get(&name).cloned(),
                image: path,
                name,
            });
        }
        if frames.is_empty() {
            return Err(io_err(&images, "no images (png/jpg) found"));
        }
        frames.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(Self {
            root: root.to_path_buf(),
            frames,
        })
    }

    /// Splits into (train, validation) frame indices. When the manifest marks frames with `gt`
    /// as `val` (and `val_fraction > 0`), those validate and every manifest-`val` frame is kept
    /// out of training. Otherwise a seeded `val_fraction` of the frames with `gt` (at least one
    /// when any has `gt` and the fraction is positive) validates; the rest trains.
    pub fn split(&self, val_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
        let is_val = |i: usize| self.frames[i].split.as_deref() == Some("val");
        let manifest_val: Vec<usize> = (0..self.frames.len())
            .filter(|&i| is_val(i) && self.frames[i].gt.is_some())
            .collect();
        if val_fraction > 0.0 && !manifest_val.is_empty() {
            let train = (0..self.frames.len()).filter(|&i| !is_val(i)).collect();
            return (train, manifest_val);
        }
        let mut with_gt: Vec<usize> = (0..self.frames.len())
            .filter(|&i| self.frames[i].gt.is_some())
            .collect();
        with_gt.shuffle(&mut ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_0001));
        let mut n_val = (val_fraction * with_gt.len() as f64).round() as usize;
        if val_fraction > 0.0 && !with_gt.is_empty() {
            n_val = n_val.max(1);
        }
        let mut val: Vec<usize> = with_gt[..n_val].to_vec();
        val.sort();
        let train = (0..self.frames.len())
            .filter(|i| !val.contains(i))
            .collect();
        (train, val)
    }

    /// Which training frames use their dense mask: a seeded `mix_2d` share of those with `gt`
    /// (`round(mix_2d * n)`). Returns, per training frame, its supervision, leaving out frames
    /// that have neither a used dense mask nor a `points` mask.
    pub fn supervision(
        &self,
        train: &[usize],
        mix_2d: f64,
        seed: u64,
    ) -> Vec<(usize, Supervision)> {
        let mut with_gt: Vec<usize> = train
            .iter()
            .copied()
            .filter(|&i| self.frames[i].gt.is_some())
            .collect();
        with_gt.shuffle(&mut ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_0002));
        let n_dense = (mix_2d * with_gt.len() as f64).round() as usize;
        let dense = &with_gt[..n_dense];
        train
            .iter()
            .filter_map(|&i| {
                if dense.contains(&i) {
                    Some((i, Supervision::Dense))
                } else if self.frames[i].points.is_some() {
                    Some((i, Supervision::Sparse))
                } else {
                    None
                }
            })
            .collect()
    }
}

/// Which labels a sample is trained with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Supervision {
    /// Lidar points and random negatives.
    Sparse,
    /// The dense `gt` mask.
    Dense,
}

/// A sample ready for the network, on the `width x height` canvas.
#[derive(Debug, Clone)]
pub struct Item {
    /// Frame name.
    pub name: String,
    /// Normalised image, planar RGB `(3, h, w)`.
    pub image: Vec<f32>,
    /// Target (0/1), `(h, w)`.
    pub target: Vec<f32>,
    /// Loss mask (0/1), `(h, w)`.
    pub mask: Vec<f32>,
    /// The canvas as an RGB image (for overlays).
    pub canvas: RgbImage,
    /// Per canvas pixel, whether it comes from the image (not a letterbox bar or warp border).
    pub valid: Vec<bool>,
}

/// The meaning of a dense mask value (`gt/*.png`, 8-bit grey): `Some(true)` road (192-255,
/// written as 255), `Some(false)` not road (0-63, written as 0), `None` void (64-191, written
/// as 128): not scored and not trained, like KITTI road's black "don't care" pixels or the
/// simulator's parking bays (the project's road protocol leaves parking unscored).
pub fn gt_value(v: u8) -> Option<bool> {
    match v {
        192..=255 => Some(true),
        0..=63 => Some(false),
        _ => None,
    }
}

fn read_rgb(path: &Path) -> Result<RgbImage, DataError> {
    Ok(image::open(path).map_err(|e| io_err(path, e))?.to_rgb8())
}

fn read_mask(path: &Path, size: (u32, u32)) -> Result<Vec<u8>, DataError> {
    let m = image::open(path).map_err(|e| io_err(path, e))?.to_luma8();
    if m.dimensions() != size {
        return Err(DataError::Size {
            path: path.to_path_buf(),
            found: m.dimensions(),
            expected: size,
        });
    }
    Ok(m.into_raw())
}

/// Loads one sample. `augment` applies the random augmentation; `seed` drives it and the random
/// negatives.
pub fn load_item(
    frame: &Frame,
    sup: Supervision,
    p: &DataParams,
    augment: bool,
    seed: u64,
) -> Result<Item, DataError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut img = read_rgb(&frame.image)?;
    let (w, h) = img.dimensions();
    let geo = if augment && p.augment.enabled {
        let g = augment::random_affine(&p.augment, w, h, &mut rng);
        augment::apply_hsv(&mut img, augment::random_hsv_gains(&p.augment, &mut rng));
        g
    } else {
        Affine::identity()
    };
    let a = augment::letterbox(w, h, p.width, p.height).then_after(&geo);
    let (canvas, valid) = augment::warp_image(&img, &a, p.width, p.height);
    let n = (p.width * p.height) as usize;
    let mut target = vec![0f32; n];
    let mut mask = vec![0f32; n];
    match sup {
        Supervision::Dense => {
            let gt_path = frame
                .gt
                .as_ref()
                .ok_or_else(|| io_err(&frame.image, "no gt mask for a dense sample"))?;
            let gt = read_mask(gt_path, (w, h))?;
            for (i, v) in augment::warp_nearest(&gt, w, h, &a, p.width, p.height)
                .into_iter()
                .enumerate()
            {
                if let Some(road) = v.and_then(gt_value) {
                    mask[i] = 1.0;
                    target[i] = if road { 1.0 } else { 0.0 };
                }
            }
        }
        Supervision::Sparse => {
            let pts = sparse_points(frame, (w, h), p, &mut rng)?;
            for (i, v) in augment::move_points(&pts, &a, p.width, p.height) {
                mask[i] = 1.0;
                if v > 127 {
                    target[i] = 1.0; // a road point wins a collision
                }
            }
        }
    }
    let mut image = vec![0f32; 3 * n];
    for (i, px) in canvas.pixels().enumerate() {
        for c in 0..3 {
            image[c * n + i] = (px.0[c] as f32 / 255.0 - MEAN[c]) / STD[c];
        }
    }
    Ok(Item {
        name: frame.name.clone(),
        image,
        target,
        mask,
        canvas,
        valid,
    })
}

/// The sparse supervision of a frame in source pixels: `(x, y, 255)` for road points,
/// `(x, y, 0)` for other points and random negatives.
fn sparse_points<R: Rng>(
    frame: &Frame,
    size: (u32, u32),
    p: &DataParams,
    rng: &mut R,
) -> Result<Vec<(u32, u32, u8)>, DataError> {
    let (w, h) = size;
    let pts_path = frame
        .points
        .as_ref()
        .ok_or_else(|| io_err(&frame.image, "no points mask for a sparse sample"))?;
    let pts = read_mask(pts_path, size)?;
    let road = match &frame.road {
        Some(r) => read_mask(r, size)?,
        None => vec![0; pts.len()],
    };
    let mut out = Vec::new();
    let mut top = vec![h; w as usize]; // highest point row per column
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            if pts[i] > 127 || road[i] > 127 {
                out.push((x, y, if road[i] > 127 { 255 } else { 0 }));
                top[x as usize] = top[x as usize].min(y);
            }
        }
    }
    let limit = |x: u32| match p.negatives {
        Negatives::TopHalf => h / 2,
        Negatives::AboveHorizon => {
            if top[x as usize] == h {
                0
            } else {
                top[x as usize]
            }
        }
        Negatives::None => 0,
    };
    if p.negative_prob > 0.0 {
        for y in 0..h {
            for x in 0..w {
                if y < limit(x) && rng.gen::<f64>() < p.negative_prob {
                    let i = (y * w + x) as usize;
                    if pts[i] <= 127 && road[i] <= 127 {
                        out.push((x, y, 0));
                    }
                }
            }
        }
    }
    Ok(out)
}

/// A batch of items stacked as `(b, 3, h, w)` images and `(b, 1, h, w)` targets and masks.
#[derive(Debug, Clone)]
pub struct Batch {
    /// The items (their per-item buffers are moved into the stacked arrays).
    pub names: Vec<String>,
    /// Stacked images.
    pub images: Vec<f32>,
    /// Stacked targets.
    pub targets: Vec<f32>,
    /// Stacked masks.
    pub masks: Vec<f32>,
    /// Batch size.
    pub len: usize,
}

/// One sample to load: frame index, supervision, augmentation on/off, seed.
#[derive(Debug, Clone, Copy)]
pub struct Job {
    /// Index into [`Dataset::frames`].
    pub frame: usize,
    /// Which labels.
    pub sup: Supervision,
    /// Augment or not.
    pub augment: bool,
    /// Seed of this load.
    pub seed: u64,
}

/// Background loader: a thread prepares the batches of `jobs` in order on a pool of `workers`
/// threads and hands them over through a bounded channel (`prefetch` batches ahead).
pub struct Loader {
    rx: Receiver<Result<Batch, DataError>>,
}

impl Loader {
    /// Starts loading `jobs` in batches of `batch` (the last may be smaller).
    pub fn spawn(ds: Arc<Dataset>, jobs: Vec<Job>, batch: usize, p: DataParams) -> Self {
        let (tx, rx) = sync_channel(p.prefetch.max(1));
        std::thread::spawn(move || {
            let pool = match rayon::ThreadPoolBuilder::new()
                .num_threads(p.workers.max(1))
                .build()
            {
                Ok(pool) => pool,
                Err(e) => {
                    let _ = tx.send(Err(DataError::Params(format!(
                        "cannot start loader threads: {e}"
                    ))));
                    return;
                }
            };
            for chunk in jobs.chunks(batch.max(1)) {
                let items: Result<Vec<Item>, DataError> = pool.install(|| {
                    chunk
                        .par_iter()
                        .map(|j| load_item(&ds.frames[j.frame], j.sup, &p, j.augment, j.seed))
                        .collect()
                });
                let msg = items.map(stack);
                let failed = msg.is_err();
                if tx.send(msg).is_err() || failed {
                    return;
                }
            }
        });
        Self { rx }
    }
}

impl Iterator for Loader {
    type Item = Result<Batch, DataError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.rx.recv().ok()
    }
}

/// Stacks items into a batch.
pub fn stack(items: Vec<Item>) -> Batch {
    let len = items.len();
    let mut b = Batch {
        names: Vec::with_capacity(len),
        images: Vec::new(),
        targets: Vec::new(),
        masks: Vec::new(),
        len,
    };
    for it in items {
        b.names.push(it.name);
        b.images.extend_from_slice(&it.image);
        b.targets.extend_from_slice(&it.target);
        b.masks.extend_from_slice(&it.mask);
    }
    b
}
