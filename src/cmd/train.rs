//! `roadlabel train`: train the PSPNet road segmenter on a projected dataset.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use trainer::data::Negatives;
use trainer::loss::Weighting;
use trainer::pspnet::Encoder;
use trainer::train::{self, Event, TrainParams};

/// Train the road segmenter on a dataset written by `roadlabel project`.
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel train --data ds --out runs/r34 --epochs 20 --size 640x384\n  \
roadlabel train --data ds --out runs/mix50 --mix-2d 0.5 --encoder resnet18\n  \
roadlabel train --data ds --out runs/pre --encoder-weights resnet34.safetensors\n  \
roadlabel train --data ds --resume runs/r34 --epochs 30\n\n\
The same --out command again continues a run with a checkpoint of the same params (other\n\
params are refused); --resume continues with the run's own config.toml.\n\
The run folder gets config.toml, metrics.jsonl, curves.png, overlays/, last.safetensors and\n\
best.safetensors. --encoder-weights takes a torchvision ResNet state dict saved as safetensors,\n\
e.g. in Python: safetensors.torch.save_file(torchvision.models.resnet34(weights=\"DEFAULT\").state_dict(), F)"
)]
pub struct Args {
    /// Dataset folder (images/, road/, points/, optional gt/, manifest.json).
    #[arg(long)]
    pub data: PathBuf,
    /// Run folder to create (not needed with --resume).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// TrainParams TOML; flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue the run in this folder from its last.safetensors (its config.toml is used;
    /// only --epochs and --device may change).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Epochs.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Batch size.
    #[arg(long)]
    pub batch: Option<usize>,
    /// Network input size WxH (multiples of 32), e.g. 512x256.
    #[arg(long, value_parser = super::net_size)]
    pub size: Option<String>,
    /// Encoder: resnet18, resnet34 or resnet50.
    #[arg(long, value_parser = super::encoder_name)]
    pub encoder: Option<String>,
    /// Fraction of the training frames with gt/ trained on their dense masks (0..1).
    #[arg(long = "mix-2d")]
    pub mix_2d: Option<f64>,
    /// Torchvision-named ResNet weights (safetensors) for the encoder.
    #[arg(long)]
    pub encoder_weights: Option<PathBuf>,
    /// Random negatives: top-half (the reference), above-horizon, none.
    #[arg(long)]
    pub negatives: Option<String>,
    /// Mixed-batch loss weighting: per-image (default) or pooled.
    #[arg(long)]
    pub weighting: Option<String>,
    /// Peak learning rate.
    #[arg(long)]
    pub lr: Option<f64>,
    /// Decay of the moving average of the weights that is validated and saved (0..1; 0 = off,
    /// the last iterate). Default 0.99.
    #[arg(long)]
    pub ema_decay: Option<f64>,
    /// Run seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Loader threads.
    #[arg(long)]
    pub workers: Option<usize>,
    /// Turn augmentation off.
    #[arg(long)]
    pub no_augment: bool,
    /// cpu or cuda:N (needs a build with --features trainer/cuda).
    #[arg(long)]
    pub device: Option<String>,
}

fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s}: expected WxH, e.g. 512x256"))?;
    Ok((
        w.trim().parse().context("--size width")?,
        h.trim().parse().context("--size height")?,
    ))
}

fn apply_flags(p: &mut TrainParams, a: &Args) -> Result<()> {
    if let Some(v) = a.epochs {
        p.epochs = v;
    }
    if let Some(v) = a.batch {
        p.batch = v;
    }
    if let Some(s) = &a.size {
        (p.data.width, p.data.height) = parse_size(s)?;
    }
    if let Some(e) = &a.encoder {
        p.model.encoder = Encoder::parse(e)
            .with_context(|| format!("--encoder {e}: expected resnet18, resnet34 or resnet50"))?;
    }
    if let Some(v) = a.mix_2d {
        p.data.mix_2d = v;
    }
    if let Some(v) = &a.encoder_weights {
        p.encoder_weights = Some(v.clone());
    }
    if let Some(n) = &a.negatives {
        p.data.negatives = match n.as_str() {
            "top-half" => Negatives::TopHalf,
            "above-horizon" => Negatives::AboveHorizon,
            "none" => Negatives::None,
            _ => bail!("--negatives {n}: expected top-half, above-horizon or none"),
        };
    }
    if let Some(w) = &a.weighting {
        p.loss.weighting = match w.as_str() {
            "per-image" => Weighting::PerImage,
            "pooled" => Weighting::Pooled,
            _ => bail!("--weighting {w}: expected per-image or pooled"),
        };
    }
    if let Some(v) = a.lr {
        p.adam.lr = v;
    }
    if let Some(v) = a.ema_decay {
        p.ema_decay = v;
    }
    if let Some(v) = a.seed {
        p.seed = v;
    }
    if let Some(v) = a.workers {
        p.data.workers = v;
    }
    if a.no_augment {
        p.data.augment.enabled = false;
    }
    if let Some(d) = &a.device {
        p.device = d.clone();
    }
    Ok(())
}

/// Whether `train --out RUN` continues RUN: it has a checkpoint and a config.toml that equals
/// the effective params but for the epochs, the device and the workers (what `--resume` may
/// change). A checkpoint trained with other params is refused, naming `--resume`.
fn continues(run: &Path, p: &TrainParams) -> Result<bool> {
    if !run.join("last.safetensors").is_file() {
        return Ok(false);
    }
    let mut own = train::run_params(run)?;
    own.epochs = p.epochs;
    own.device = p.device.clone();
    own.data.workers = p.data.workers;
    if own != *p {
        bail!(
            "{} holds a checkpoint trained with other parameters (its config.toml differs from these): continue it with `--resume {}` or train into another --out",
            run.display(),
            run.display()
        );
    }
    eprintln!(
        "note: {} holds a checkpoint of these parameters: continuing it",
        run.display()
    );
    Ok(true)
}

/// Run the subcommand.
pub fn run(a: Args) -> Result<()> {
    // Keep freed tensors' memory in the process: fewer page faults per step (see trainer::ops::alloc).
    trainer::ops::tune_allocator();
    let (run_dir, params, resume) = match (&a.resume, &a.out) {
        (Some(r), out) => {
            if out.as_ref().is_some_and(|o| o != r) {
                bail!(
                    "--out {} differs from --resume {}",
                    out.as_ref()
                        .map(|o| o.display().to_string())
                        .unwrap_or_default(),
                    r.display()
                );
            }
            let changed = a.config.is_some()
                || a.batch.is_some()
                || a.size.is_some()
                || a.encoder.is_some()
                || a.mix_2d.is_some()
                || a.encoder_weights.is_some()
                || a.negatives.is_some()
                || a.weighting.is_some()
                || a.lr.is_some()
                || a.ema_decay.is_some()
                || a.seed.is_some()
                || a.no_augment;
            if changed {
                bail!("--resume continues with the run's own config.toml: only --epochs, --device and --workers may be given");
            }
            let mut p = train::run_params(r)?;
            // A run killed before its first checkpoint has nothing to continue from: it
            // starts again with its own config.
            let has_checkpoint = r.join("last.safetensors").is_file();
            if !has_checkpoint {
                eprintln!(
                    "note: {} has no checkpoint yet: training starts from its config.toml",
                    r.display()
                );
            }
            if let Some(v) = a.epochs {
                p.epochs = v;
            }
            if let Some(d) = &a.device {
                p.device = d.clone();
            }
            if let Some(v) = a.workers {
                p.data.workers = v;
            }
            (r.clone(), p, has_checkpoint)
        }
        (None, Some(out)) => {
            let mut p = match &a.config {
                Some(c) => TrainParams::from_toml_file(c)?,
                None => TrainParams::default(),
            };
            apply_flags(&mut p, &a)?;
            let resume = continues(out, &p)?;
            (out.clone(), p, resume)
        }
        (None, None) => bail!("give --out RUN for a new run or --resume RUN to continue one"),
    };
    params.validate()?;
    let _lock = crate::fsutil::lock_folder(&run_dir)?;
    let mut bar: Option<indicatif::ProgressBar> = None;
    let mut spe = 0;
    let summary = train::train(&a.data, &run_dir, &params, resume, &mut |ev| match ev {
        Event::Start {
            start_epoch,
            epochs,
            steps_per_epoch,
            params: n,
            frames,
            encoder,
        } => {
            spe = steps_per_epoch;
            eprintln!(
                "{} {} ({} trainable parameters), {} training frames, {} validation frames, {} steps per epoch, epochs {}..{}",
                if resume { "resuming" } else { "training" },
                params.model.encoder.name(),
                n,
                frames.0,
                frames.1,
                steps_per_epoch,
                start_epoch + 1,
                epochs
            );
            if let Some(r) = encoder {
                eprintln!(
                    "encoder weights: {} tensors loaded, {} unused (layer3/layer4/fc)",
                    r.loaded.len(),
                    r.unused.len()
                );
                if !r.missing.is_empty() {
                    eprintln!("  missing (kept at init): {}", r.missing.join(", "));
                }
                if !r.unexpected.is_empty() {
                    eprintln!("  unexpected (ignored): {}", r.unexpected.join(", "));
                }
            }
        }
        Event::Step {
            epoch,
            step,
            loss,
            lr,
            images_per_s,
        } => {
            let b = bar.get_or_insert_with(|| {
                crate::ui::progress(spe as u64, &format!("epoch {}", epoch + 1))
            });
            b.set_position(step as u64);
            b.set_message(format!(
                "loss {loss:.4} lr {lr:.2e} {images_per_s:.1} img/s"
            ));
        }
        Event::Epoch(m) => {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
            match &m.val {
                Some(v) => eprintln!(
                    "epoch {}: loss {:.4}, val IoU {:.4} (pooled {:.4}), {:.1} img/s, {:.1} s",
                    m.epoch + 1,
                    m.train_loss,
                    v.iou_mean,
                    v.iou_pooled,
                    m.images_per_s,
                    m.seconds
                ),
                None => eprintln!(
                    "epoch {}: loss {:.4}, {:.1} img/s, {:.1} s",
                    m.epoch + 1,
                    m.train_loss,
                    m.images_per_s,
                    m.seconds
                ),
            }
        }
    })?;
    println!(
        "{}: {} epochs run, best val IoU {}",
        run_dir.display(),
        summary.epochs.len(),
        if summary.best_iou >= 0.0 {
            format!("{:.4}", summary.best_iou)
        } else {
            "n/a (no gt frames)".into()
        }
    );
    Ok(())
}
