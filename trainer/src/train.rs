//! Training: Adam with warm-up and linear decay, seeded shuffling and augmentation, per-epoch
//! validation on frames with dense ground truth, atomic checkpoints and exact resume.
//!
//! Reproducibility: everything random in epoch `e` derives from the run seed and `e` (the
//! shuffle, each sample's augmentation and negatives) or is checkpointed (weights, batch-norm
//! buffers, Adam moments and step, the dropout stream position). A run killed mid-epoch and
//! resumed from `last.safetensors` replays that epoch and ends with the same weights as an
//! uninterrupted run (up to floating-point reassociation across thread counts).
//!
//! Run folder: `config.toml` (effective [`TrainParams`]), `metrics.jsonl` (one [`EpochMetrics`]
//! per line), `curves.svg`, `overlays/epochNNN_<frame>.png`, `last.safetensors`,
//! `best.safetensors` (best validation per-image-mean IoU; the latest epoch when there is no
//! validation set).
//!
//! An epoch ends by encoding its checkpoint, refused when a value is NaN or infinite, and
//! committing it with its metrics line as [`crate::run_folder`] describes; training stops with
//! [`TrainError::NonFinite`] at the first NaN or infinite loss, so the last good checkpoint
//! stays.

use crate::checkpoint::{self, CheckpointError, Meta};
use crate::data::{DataError, DataParams, Dataset, Job, Loader, Supervision};
use crate::ema::Ema;
use crate::eval::{self, EvalError};
use crate::loss::{self, LossParams};
use crate::metrics::Scores;
use crate::optim::{self, Adam, AdamParams};
use crate::plot;
use crate::pspnet::{Config, PspNet};
use crate::run_folder::{append_metrics, commit_epoch, kept, truncate_metrics, write_file};
pub use crate::run_folder::{read_metrics, recover, BEST, CURVES, LAST, METRICS};
use crate::weights::{self, LoadReport, WeightsError};
use candle_core::{DType, Device, ModuleT, Tensor};
use candle_nn::{VarBuilder, VarMap};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Everything a training run is configured by (the run's `config.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainParams {
    /// Number of passes over the training frames. Default 20.
    pub epochs: usize,
    /// Images per optimizer step. Default 4.
    pub batch: usize,
    /// Run seed: weights init, split, shuffling, augmentation, negatives, dropout. Default 0.
    pub seed: u64,
    /// Learning-rate warm-up length (epochs, fractional allowed; linear from 0). Default 1.
    pub warmup_epochs: f64,
    /// Learning rate at the last step as a fraction of the peak (linear decay). Default 0.5.
    pub final_lr_factor: f64,
    /// Validation overlays written per epoch (count). Default 3.
    pub overlays: usize,
    /// Decay of the moving average of the weights ([`crate::ema`]) that is validated,
    /// checkpointed and predicted with (0..1; 0 = off, the last iterate is used). Default 0.99
    /// (an average over roughly the last 100 steps).
    pub ema_decay: f64,
    /// Torchvision-named ResNet weights (safetensors) loaded into the encoder before training.
    /// Default none (random init).
    pub encoder_weights: Option<PathBuf>,
    /// `cpu` or `cuda:N` (needs the `cuda` feature). Default `cpu`.
    pub device: String,
    /// Architecture.
    pub model: Config,
    /// Data, augmentation and network size.
    pub data: DataParams,
    /// Optimizer.
    pub adam: AdamParams,
    /// Loss.
    pub loss: LossParams,
}

impl Default for TrainParams {
    fn default() -> Self {
        Self {
            epochs: 20,
            batch: 4,
            seed: 0,
            warmup_epochs: 1.0,
            final_lr_factor: 0.5,
            overlays: 3,
            ema_decay: 0.99,
            encoder_weights: None,
            device: "cpu".into(),
            model: Config::default(),
            data: DataParams::default(),
            adam: AdamParams::default(),
            loss: LossParams::default(),
        }
    }
}

/// Errors of training.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Bad parameters.
    #[error("training parameters: {0}")]
    Params(String),
    /// Dataset problems.
    #[error(transparent)]
    Data(#[from] DataError),
    /// Encoder weights.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// Checkpoints.
    #[error(transparent)]
    Checkpoint(#[from] checkpoint::CheckpointError),
    /// Validation.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// Run-folder files.
    #[error("{path}: {msg}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// The network or optimizer.
    #[error("training step: {0}")]
    Candle(#[from] candle_core::Error),
    /// Training diverged: a loss or a weight became NaN or infinite.
    #[error("epoch {epoch}, step {step}: {what}; training stopped ({kept})")]
    NonFinite {
        /// Epoch (1-based).
        epoch: usize,
        /// Optimizer step within the epoch (1-based).
        step: usize,
        /// What became non-finite.
        what: String,
        /// What the run folder keeps.
        kept: String,
    },
    /// An interrupt (SIGINT / SIGTERM, `durable::interrupt`) arrived: training stopped before
    /// the next step; the same command resumes from the last committed epoch.
    #[error("interrupted in epoch {epoch}; training stopped ({kept}); the same command goes on from the last committed epoch")]
    Interrupted {
        /// Epoch (1-based).
        epoch: usize,
        /// What the run folder keeps.
        kept: String,
    },
}

impl TrainParams {
    /// Checks ranges and consistency (NaN fails every check).
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), TrainError> {
        let bad = |m: String| Err(TrainError::Params(m));
        if self.epochs == 0 || self.batch == 0 {
            return bad(format!(
                "epochs ({}) and batch ({}) must be positive",
                self.epochs, self.batch
            ));
        }
        if !(self.adam.lr > 0.0)
            || !(0.0..1.0).contains(&self.adam.beta1)
            || !(0.0..1.0).contains(&self.adam.beta2)
        {
            return bad(format!(
                "adam lr {} > 0 and betas ({}, {}) in [0, 1) required",
                self.adam.lr, self.adam.beta1, self.adam.beta2
            ));
        }
        if !(self.warmup_epochs >= 0.0) || !(0.0..=1.0).contains(&self.final_lr_factor) {
            return bad(format!(
                "warmup_epochs {} >= 0 and final_lr_factor {} in [0, 1] required",
                self.warmup_epochs, self.final_lr_factor
            ));
        }
        if !(0.0..1.0).contains(&self.model.dropout) || self.model.psp_channels == 0 {
            return bad(format!(
                "model dropout {} in [0, 1) and psp_channels > 0 required",
                self.model.dropout
            ));
        }
        if !(0.0..1.0).contains(&self.ema_decay) {
            return bad(format!("ema_decay {} must be in [0, 1)", self.ema_decay));
        }
        if !(self.loss.pos_weight > 0.0) {
            return bad(format!(
                "loss pos_weight {} must be positive",
                self.loss.pos_weight
            ));
        }
        self.data.validate()?;
        Ok(())
    }

    /// Reads a TOML file (fields not named keep their defaults).
    pub fn from_toml_file(path: &Path) -> Result<Self, TrainError> {
        let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
        toml::from_str(&text).map_err(|e| io_err(path, format!("invalid TOML: {e}")))
    }
}

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Io {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

/// One line of `metrics.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochMetrics {
    /// Epoch (0-based).
    pub epoch: usize,
    /// Mean training loss over the epoch's steps.
    pub train_loss: f64,
    /// Learning rate of the epoch's last step.
    pub lr: f64,
    /// Validation scores (absent without validation frames).
    pub val: Option<Scores>,
    /// Wall time of the epoch (seconds).
    pub seconds: f64,
    /// Training throughput (images per second).
    pub images_per_s: f64,
}

/// Progress reported to the caller (the library never prints).
#[derive(Debug)]
pub enum Event<'a> {
    /// Before the first epoch.
    Start {
        /// First epoch to run (after a resume, the one after the checkpoint).
        start_epoch: usize,
        /// Total epochs.
        epochs: usize,
        /// Optimizer steps per epoch.
        steps_per_epoch: usize,
        /// Trainable scalar parameters.
        params: usize,
        /// Training and validation frame counts.
        frames: (usize, usize),
        /// What loading encoder weights did.
        encoder: Option<&'a LoadReport>,
    },
    /// After each optimizer step.
    Step {
        /// Epoch.
        epoch: usize,
        /// Step within the epoch (1-based).
        step: usize,
        /// Loss of this step.
        loss: f64,
        /// Learning rate used.
        lr: f64,
        /// Images per second over the epoch so far.
        images_per_s: f64,
    },
    /// After each epoch.
    Epoch(&'a EpochMetrics),
}

/// What a run ended with.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Metrics of the epochs run in this call.
    pub epochs: Vec<EpochMetrics>,
    /// Best validation per-image-mean IoU (-1 without validation).
    pub best_iou: f64,
}

fn epoch_seed(seed: u64, epoch: usize, frame: usize) -> u64 {
    let mut h = seed ^ 0xA076_1D64_78BD_642F;
    for v in [epoch as u64, frame as u64] {
        h = (h ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 29;
    }
    h
}

/// Trains on the dataset `data_dir` into the run folder `run`. With `resume`, continues from
/// `run/last.safetensors` (the params should be those of `run/config.toml`; `epochs` may be
/// raised). Without, `run` must not hold a checkpoint yet.
pub fn train(
    data_dir: &Path,
    run: &Path,
    params: &TrainParams,
    resume: bool,
    on_event: &mut dyn FnMut(Event),
) -> Result<Summary, TrainError> {
    params.validate()?;
    let p = params;
    let device = eval::parse_device(&p.device)?;
    let ds = Arc::new(Dataset::open(data_dir)?);
    let (train_idx, val_idx) = ds.split(p.data.val_fraction, p.seed);
    let sup = ds.supervision(&train_idx, p.data.mix_2d, p.seed);
    if sup.is_empty() {
        return Err(TrainError::Data(DataError::Io {
            path: data_dir.to_path_buf(),
            msg: "no training frame has a points mask or a dense mask in use".into(),
        }));
    }
    std::fs::create_dir_all(run.join("overlays")).map_err(|e| io_err(run, e))?;
    let last = run.join(LAST);
    if !resume && last.exists() {
        return Err(io_err(
            &last,
            "exists: continue with --resume or choose another run folder",
        ));
    }
    recover(run)?;

    let varmap = VarMap::new();
    let net = PspNet::new(
        VarBuilder::from_varmap(&varmap, DType::F32, &device),
        &p.model,
        p.seed,
    )?;
    weights::init_seeded(&varmap, p.seed)?;
    let mut report = None;
    if let (Some(w), false) = (&p.encoder_weights, resume) {
        report = Some(weights::load_encoder_weights(&varmap, w)?);
    }
    let (trainable, buffers) = weights::split_vars(&varmap);
    let mut ema = if p.ema_decay > 0.0 {
        let all: Vec<_> = trainable.iter().chain(&buffers).cloned().collect();
        Some(Ema::new(all, p.ema_decay)?)
    } else {
        None
    };
    let mut adam = Adam::new(trainable, p.adam)?;

    let mut start_epoch = 0;
    let mut best = -1.0;
    let mut best_epoch = None;
    if resume {
        let meta = restore(&last, &varmap, ema.as_mut(), &mut adam, &net)?;
        start_epoch = meta.epochs_done;
        best = meta.best_iou;
        best_epoch = meta.best_epoch;
        truncate_metrics(&run.join(METRICS), start_epoch)?;
    } else {
        let text = toml::to_string(p).map_err(|e| io_err(&run.join("config.toml"), e))?;
        write_file(&run.join("config.toml"), text.as_bytes())?;
        let _ = std::fs::remove_file(run.join(METRICS));
    }

    let spe = sup.len().div_ceil(p.batch);
    let total = (p.epochs * spe) as u64;
    let warmup = (p.warmup_epochs * spe as f64).round() as u64;
    on_event(Event::Start {
        start_epoch,
        epochs: p.epochs,
        steps_per_epoch: spe,
        params: weights::count_params(&varmap),
        frames: (sup.len(), val_idx.len()),
        encoder: report.as_ref(),
    });
    let (h, w) = (p.data.height as usize, p.data.width as usize);
    let mut done = Vec::new();
    for epoch in start_epoch..p.epochs {
        let t0 = Instant::now();
        let jobs = epoch_jobs(&sup, p.seed, epoch);
        let (mut loss_sum, mut images, mut lr) = (0.0, 0usize, 0.0);
        for (k, batch) in Loader::spawn(ds.clone(), jobs, p.batch, p.data.clone()).enumerate() {
            if durable::interrupt::requested() {
                return Err(TrainError::Interrupted {
                    epoch: epoch + 1,
                    kept: kept(run, epoch),
                });
            }
            let b = batch?;
            lr = optim::lr_at(
                adam.step_count(),
                total,
                warmup,
                p.adam.lr,
                p.final_lr_factor,
            );
            adam.hp.lr = lr;
            let x = Tensor::from_vec(b.images, (b.len, 3, h, w), &device)?;
            let y = Tensor::from_vec(b.targets, (b.len, 1, h, w), &device)?;
            let m = Tensor::from_vec(b.masks, (b.len, 1, h, w), &device)?;
            let logits = net.forward_t(&x, true)?;
            let l = loss::masked_bce_with_logits(&logits, &y, &m, &p.loss)?;
            let lv = l.to_dtype(DType::F64)?.to_scalar::<f64>()?;
            if !lv.is_finite() {
                return Err(TrainError::NonFinite {
                    epoch: epoch + 1,
                    step: k + 1,
                    what: format!("the training loss is {lv}"),
                    kept: kept(run, epoch),
                });
            }
            let grads = l.backward()?;
            adam.step(&grads)?;
            if let Some(e) = ema.as_mut() {
                e.update(adam.step_count())?;
            }
            loss_sum += lv;
            images += b.len;
            on_event(Event::Step {
                epoch,
                step: k + 1,
                loss: lv,
                lr,
                images_per_s: images as f64 / t0.elapsed().as_secs_f64().max(1e-9),
            });
        }
        let train_secs = t0.elapsed().as_secs_f64();
        // From here to the checkpoint the variables hold the moving average.
        if let Some(e) = ema.as_mut() {
            e.swap()?;
        }
        let val = if val_idx.is_empty() {
            None
        } else {
            Some(validate(&net, &ds, &val_idx, p, &device, run, epoch)?)
        };
        let metrics = EpochMetrics {
            epoch,
            train_loss: loss_sum / spe as f64,
            lr,
            val,
            seconds: t0.elapsed().as_secs_f64(),
            images_per_s: images as f64 / train_secs.max(1e-9),
        };
        let iou = metrics.val.map(|s| s.iou_mean);
        let is_best = iou.is_none_or(|v| v > best);
        if let Some(v) = iou {
            best = best.max(v);
        }
        if is_best {
            best_epoch = Some(epoch);
        }
        let meta = Meta {
            epochs_done: epoch + 1,
            step: adam.step_count(),
            seed: p.seed,
            dropout_draws: net.dropout_draws(),
            best_iou: best,
            model: p.model.clone(),
            width: p.data.width,
            height: p.data.height,
            ema: ema.is_some(),
            best_epoch,
        };
        // Encoded (and checked for NaN) before anything of the epoch is written.
        let bytes = encode_epoch(&last, &varmap, &adam, ema.as_ref(), &meta)
            .map_err(|e| diverged(e, run, epoch, spe))?;
        append_metrics(&run.join(METRICS), &metrics)?;
        draw_curves(run)?;
        commit_epoch(run, &bytes, is_best)?;
        if let Some(e) = ema.as_mut() {
            e.swap()?;
        }
        on_event(Event::Epoch(&metrics));
        done.push(metrics);
    }
    Ok(Summary {
        epochs: done,
        best_iou: best,
    })
}

/// Restores the network, the moving average, the optimizer and the dropout stream from the
/// checkpoint `last`; returns its metadata.
fn restore(
    last: &Path,
    varmap: &VarMap,
    ema: Option<&mut Ema>,
    adam: &mut Adam,
    net: &PspNet,
) -> Result<Meta, TrainError> {
    let (tensors, meta) = checkpoint::load(last)?;
    // A run with the average checkpoints it under the names and the iterate under `train.`;
    // one without, the iterate under the names.
    let prefix = if meta.ema {
        checkpoint::TRAIN_PREFIX
    } else {
        ""
    };
    checkpoint::restore_vars_prefixed(last, varmap, &tensors, prefix)?;
    if let Some(e) = ema {
        // The average (from a run without one: the restored weights, where it restarts).
        e.load(|name, var| checkpoint::tensor_for(last, &tensors, name, var))?;
    }
    adam.load_state(&tensors, meta.step)?;
    net.set_dropout_draws(meta.dropout_draws);
    Ok(meta)
}

/// Scores the network on the validation frames after `epoch`, writing the first
/// `p.overlays` overlays.
fn validate(
    net: &PspNet,
    ds: &Dataset,
    val_idx: &[usize],
    p: &TrainParams,
    device: &Device,
    run: &Path,
    epoch: usize,
) -> Result<Scores, TrainError> {
    let mut shown = 0;
    let mut write_err = None;
    let ev = eval::evaluate_frames(
        net,
        ds,
        val_idx,
        (p.data.width, p.data.height),
        device,
        0.5,
        &mut |i, img, prob, gt| {
            if shown < p.overlays {
                shown += 1;
                let path = run
                    .join("overlays")
                    .join(format!("epoch{epoch:03}_{}.png", ds.frames[i].name));
                if let Err(e) = plot::save_png(&plot::overlay(img, prob, Some(gt), 0.5), &path) {
                    write_err = Some(io_err(&path, e));
                }
            }
        },
    )?;
    match write_err {
        Some(e) => Err(e),
        None => Ok(ev.scores),
    }
}

/// The checkpoint bytes of an epoch: the variables (the moving average while it is swapped
/// in), the Adam state and, with the average, the optimizer's iterate under `train.`.
fn encode_epoch(
    path: &Path,
    varmap: &VarMap,
    adam: &Adam,
    ema: Option<&Ema>,
    meta: &Meta,
) -> Result<Vec<u8>, CheckpointError> {
    let (mut state, _) = adam.state();
    if let Some(e) = ema {
        // Swapped: the averages hold the iterate now.
        for (name, t) in e.named() {
            state.insert(format!("{}{name}", checkpoint::TRAIN_PREFIX), t.clone());
        }
    }
    checkpoint::encode(path, varmap, &state, meta)
}

/// The loads of `epoch`: the training samples in the epoch's seeded order, each with its own
/// augmentation seed.
fn epoch_jobs(sup: &[(usize, Supervision)], seed: u64, epoch: usize) -> Vec<Job> {
    let mut order = sup.to_vec();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(epoch_seed(
        seed,
        epoch,
        usize::MAX,
    )));
    order
        .iter()
        .map(|&(frame, s)| Job {
            frame,
            sup: s,
            augment: true,
            seed: epoch_seed(seed, epoch, frame),
        })
        .collect()
}

/// The error of an epoch's checkpoint encoding: [`TrainError::NonFinite`] after the epoch's
/// last step (`spe`) when a weight became NaN or infinite.
fn diverged(e: CheckpointError, run: &Path, epoch: usize, spe: usize) -> TrainError {
    match e {
        CheckpointError::NonFinite {
            tensor, nan, inf, ..
        } => TrainError::NonFinite {
            epoch: epoch + 1,
            step: spe,
            what: format!("tensor {tensor} holds {nan} NaN and {inf} infinite values"),
            kept: kept(run, epoch),
        },
        e => e.into(),
    }
}

fn draw_curves(run: &Path) -> Result<(), TrainError> {
    let ms = read_metrics(&run.join(METRICS))?;
    let loss: Vec<f64> = ms.iter().map(|m| m.train_loss).collect();
    let iou: Vec<f64> = ms
        .iter()
        .map(|m| m.val.map_or(f64::NAN, |v| v.iou_mean))
        .collect();
    let path = run.join(CURVES);
    let svg = plot::curves_svg(&loss, &iou).map_err(|e| io_err(&path, e))?;
    write_file(&path, svg.as_bytes())
}

/// Loads the params a run was started with (`run/config.toml`).
pub fn run_params(run: &Path) -> Result<TrainParams, TrainError> {
    TrainParams::from_toml_file(&run.join("config.toml"))
}

/// The device a params string names (re-exported for the CLI).
pub fn device(p: &TrainParams) -> candle_core::Result<Device> {
    eval::parse_device(&p.device)
}
