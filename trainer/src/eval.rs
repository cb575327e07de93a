//! Prediction and evaluation with a trained checkpoint: letterbox the image to the network
//! size, run the network in eval mode, map the road probability back onto the original pixel
//! grid (bilinear), and score it against dense ground truth at the original resolution.

use crate::augment;
use crate::checkpoint::{self, Meta};
use crate::data::{DataError, Dataset, MEAN, STD};
use crate::metrics::{self, Counts, Scores};
use crate::pspnet::PspNet;
use candle_core::{DType, Device, ModuleT, Tensor};
use candle_nn::{VarBuilder, VarMap};
use image::RgbImage;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Errors of prediction and evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The checkpoint.
    #[error(transparent)]
    Checkpoint(#[from] checkpoint::CheckpointError),
    /// The dataset.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The network.
    #[error("{path}: {source}")]
    Candle {
        /// The file being processed.
        path: PathBuf,
        /// The cause.
        source: candle_core::Error,
    },
}

/// A trained network ready for inference.
pub struct Model {
    /// The network.
    pub net: PspNet,
    /// Its variables.
    pub varmap: VarMap,
    /// The checkpoint's metadata (architecture, network size).
    pub meta: Meta,
    /// Where it runs.
    pub device: Device,
}

/// Parses `cpu` or `cuda:N` (the latter needs the `cuda` feature).
pub fn parse_device(s: &str) -> candle_core::Result<Device> {
    if s == "cpu" {
        return Ok(Device::Cpu);
    }
    match s
        .strip_prefix("cuda:")
        .and_then(|n| n.parse::<usize>().ok())
    {
        Some(n) => Device::new_cuda(n),
        None => candle_core::bail!("device '{s}': expected 'cpu' or 'cuda:N'"),
    }
}

impl Model {
    /// Loads a checkpoint written by training (`best.safetensors` / `last.safetensors`).
    pub fn load(path: &Path, device: &Device) -> Result<Self, EvalError> {
        let (tensors, meta) = checkpoint::load(path)?;
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, device);
        let net = PspNet::new(vb, &meta.model, meta.seed).map_err(|source| EvalError::Candle {
            path: path.to_path_buf(),
            source,
        })?;
        checkpoint::restore_vars(path, &varmap, &tensors)?;
        Ok(Self {
            net,
            varmap,
            meta,
            device: device.clone(),
        })
    }

    /// Road probability per pixel of `img` (row-major, the image's size).
    pub fn predict(&self, img: &RgbImage) -> candle_core::Result<Vec<f32>> {
        predict_image(
            &self.net,
            img,
            self.meta.width,
            self.meta.height,
            &self.device,
        )
    }
}

/// Road probability of `img` at its own resolution with a network of input size
/// `width x height` (letterboxed; eval mode).
pub fn predict_image(
    net: &PspNet,
    img: &RgbImage,
    width: u32,
    height: u32,
    device: &Device,
) -> candle_core::Result<Vec<f32>> {
    let (w, h) = img.dimensions();
    let a = augment::letterbox(w, h, width, height);
    let (canvas, _) = augment::warp_image(img, &a, width, height);
    let n = (width * height) as usize;
    let mut x = vec![0f32; 3 * n];
    for (i, px) in canvas.pixels().enumerate() {
        for c in 0..3 {
            x[c * n + i] = (px.0[c] as f32 / 255.0 - MEAN[c]) / STD[c];
        }
    }
    let x = Tensor::from_vec(x, (1, 3, height as usize, width as usize), device)?;
    let logits = net.forward_t(&x, false)?;
    let prob: Vec<f32> = candle_nn::ops::sigmoid(&logits)?
        .flatten_all()?
        .to_device(&Device::Cpu)?
        .to_vec1()?;
    // Back onto the image grid: bilinear lookup at each pixel's canvas position.
    let mut out = vec![0f32; (w * h) as usize];
    let (cw, ch) = (width as f64 - 1.0, height as f64 - 1.0);
    for y in 0..h {
        for xx in 0..w {
            let (u, v) = a.apply(xx as f64, y as f64);
            let (u, v) = (u.clamp(0.0, cw), v.clamp(0.0, ch));
            let (x0, y0) = (u.floor() as usize, v.floor() as usize);
            let (x1, y1) = (
                (x0 + 1).min(width as usize - 1),
                (y0 + 1).min(height as usize - 1),
            );
            let (fx, fy) = ((u - x0 as f64) as f32, (v - y0 as f64) as f32);
            let at = |xi: usize, yi: usize| prob[yi * width as usize + xi];
            let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
            let bot = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
            out[(y * w + xx) as usize] = top * (1.0 - fy) + bot * fy;
        }
    }
    Ok(out)
}

/// Scores of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Overall scores (void ground-truth pixels not scored).
    pub scores: Scores,
    /// The same with void pixels scored as not road (present only when some pixel is void).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scores_void_as_not_road: Option<Scores>,
    /// Per frame: name and counts.
    pub frames: Vec<(String, Counts)>,
    /// Probability threshold for road.
    pub threshold: f32,
}

/// Reads a dense road mask as 1 (road), 0 (not road) and NaN (void: not scored), per
/// [`crate::data::gt_value`].
pub fn read_gt(path: &Path, size: (u32, u32)) -> Result<Vec<f32>, DataError> {
    let m = image::open(path)
        .map_err(|e| DataError::Io {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })?
        .to_luma8();
    if m.dimensions() != size {
        return Err(DataError::Size {
            path: path.to_path_buf(),
            found: m.dimensions(),
            expected: size,
        });
    }
    Ok(m.pixels()
        .map(|p| match crate::data::gt_value(p.0[0]) {
            Some(true) => 1.0,
            Some(false) => 0.0,
            None => f32::NAN,
        })
        .collect())
}

/// Called per evaluated frame with its index, image, probability and ground truth.
pub type FrameCallback<'a> = dyn FnMut(usize, &RgbImage, &[f32], &[f32]) + 'a;

/// Evaluates `net` on the frames `which` of `ds` that have `gt`, at the original resolution;
/// `each` is called with every frame's image, probability and ground truth (for overlays).
pub fn evaluate_frames(
    net: &PspNet,
    ds: &Dataset,
    which: &[usize],
    size: (u32, u32),
    device: &Device,
    threshold: f32,
    each: &mut FrameCallback,
) -> Result<Evaluation, EvalError> {
    let mut frames = Vec::new();
    let mut void_as_not_road = Vec::new();
    let mut any_void = false;
    for &i in which {
        let f = &ds.frames[i];
        let Some(gt_path) = &f.gt else { continue };
        let img = image::open(&f.image)
            .map_err(|e| DataError::Io {
                path: f.image.clone(),
                msg: e.to_string(),
            })?
            .to_rgb8();
        let gt = read_gt(gt_path, img.dimensions())?;
        let prob = predict_image(net, &img, size.0, size.1, device).map_err(|source| {
            EvalError::Candle {
                path: f.image.clone(),
                source,
            }
        })?;
        let valid: Vec<bool> = gt.iter().map(|g| !g.is_nan()).collect();
        let all = vec![true; gt.len()];
        frames.push((f.name.clone(), Counts::of(&prob, &gt, &valid, threshold)));
        void_as_not_road.push(Counts::of(&prob, &gt, &all, threshold));
        any_void |= valid.iter().any(|v| !v);
        each(i, &img, &prob, &gt);
    }
    let counts: Vec<Counts> = frames.iter().map(|(_, c)| *c).collect();
    Ok(Evaluation {
        scores: metrics::scores(&counts),
        scores_void_as_not_road: any_void.then(|| metrics::scores(&void_as_not_road)),
        frames,
        threshold,
    })
}

/// Image files (png, jpg) directly in `dir`, sorted.
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>, DataError> {
    let rd = std::fs::read_dir(dir).map_err(|e| DataError::Io {
        path: dir.to_path_buf(),
        msg: format!("cannot list: {e}"),
    })?;
    let mut out: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let ext = p
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("")
                .to_ascii_lowercase();
            matches!(ext.as_str(), "png" | "jpg" | "jpeg")
        })
        .collect();
    out.sort();
    Ok(out)
}

/// Predicts one image file and writes `out/prob/<stem>.png` (probability x 255),
/// `out/mask/<stem>.png` (255 where `prob >= threshold`) and `out/overlay/<stem>.png`
/// (predicted road green). Returns the fraction of pixels predicted road.
pub fn predict_to_files(
    model: &Model,
    image: &Path,
    out: &Path,
    threshold: f32,
) -> Result<f64, EvalError> {
    let io = |path: &Path, e: &dyn std::fmt::Display| {
        EvalError::Data(DataError::Io {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })
    };
    let img = image::open(image).map_err(|e| io(image, &e))?.to_rgb8();
    let prob = model.predict(&img).map_err(|source| EvalError::Candle {
        path: image.to_path_buf(),
        source,
    })?;
    let (w, h) = img.dimensions();
    let stem = image
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("image");
    let p8: Vec<u8> = prob
        .iter()
        .map(|&p| (p * 255.0).round().clamp(0.0, 255.0) as u8)
        .collect();
    let bin: Vec<u8> = prob
        .iter()
        .map(|&p| if p >= threshold { 255 } else { 0 })
        .collect();
    let road = bin.iter().filter(|&&b| b == 255).count() as f64 / bin.len().max(1) as f64;
    for (sub, data) in [("prob", p8), ("mask", bin)] {
        let dir = out.join(sub);
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, &e))?;
        let path = dir.join(format!("{stem}.png"));
        let tmp = dir.join(format!("{stem}.png.tmp"));
        let g = image::GrayImage::from_raw(w, h, data).ok_or_else(|| io(&path, &"buffer size"))?;
        g.save_with_format(&tmp, image::ImageFormat::Png)
            .map_err(|e| io(&path, &e))?;
        std::fs::rename(&tmp, &path).map_err(|e| io(&path, &e))?;
    }
    let dir = out.join("overlay");
    std::fs::create_dir_all(&dir).map_err(|e| io(&dir, &e))?;
    let path = dir.join(format!("{stem}.png"));
    crate::plot::save_png(&crate::plot::overlay(&img, &prob, None, threshold), &path)
        .map_err(|e| io(&path, &e))?;
    Ok(road)
}

/// Evaluates a model on every frame of `ds` with `gt`, at the original resolution.
pub fn evaluate_dataset(
    model: &Model,
    ds: &Dataset,
    threshold: f32,
) -> Result<Evaluation, EvalError> {
    let all: Vec<usize> = (0..ds.frames.len()).collect();
    let size = (model.meta.width, model.meta.height);
    evaluate_frames(
        &model.net,
        ds,
        &all,
        size,
        &model.device,
        threshold,
        &mut |_, _, _, _| {},
    )
}
