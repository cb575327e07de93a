//! `roadlabel train`: train the PSPNet road segmenter on a projected dataset.

use super::usage::usage;
use super::values::{EncoderArg, NegativesArg, WeightingArg};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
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
The run folder gets config.toml, metrics.jsonl, curves.svg, overlays/, last.safetensors and\n\
best.safetensors. --encoder-weights takes a torchvision (or smp) ResNet state dict saved as\n\
safetensors; every encoder tensor must load (else exit 2), e.g. in Python:\n\
safetensors.torch.save_file(torchvision.models.resnet34(weights=\"DEFAULT\").state_dict(), F)"
)]
pub struct Args {
    /// Dataset folder (images/, road/, points/, optional gt/, manifest.json).
    #[arg(long)]
    pub data: PathBuf,
    /// Run folder to create (not needed with --resume).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// TrainParams TOML; flags override it (`roadlabel config print train` prints the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue the run in this folder from its last.safetensors (its config.toml is used;
    /// only --epochs and --device may change).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Epochs.
    #[arg(long, help = with_default("Epochs", dflt().epochs))]
    pub epochs: Option<usize>,
    /// Batch size.
    #[arg(long, help = with_default("Batch size (images per step)", dflt().batch))]
    pub batch: Option<usize>,
    /// Network input size WxH (multiples of 32), e.g. 512x256.
    #[arg(long, value_parser = super::net_size, help = with_default(
        "Network input size WxH (multiples of 32)",
        format!("{}x{}", dflt().data.width, dflt().data.height),
    ))]
    pub size: Option<String>,
    /// Encoder.
    #[arg(long, help = with_default("Encoder", dflt().model.encoder.name()))]
    pub encoder: Option<EncoderArg>,
    /// Fraction of the training frames with gt/ trained on their dense masks (0..1).
    #[arg(long = "mix-2d", help = with_default(
        "Fraction of the training frames with gt/ trained on their dense masks (0..1)",
        dflt().data.mix_2d,
    ))]
    pub mix_2d: Option<f64>,
    /// ResNet encoder weights (safetensors), torchvision or smp names; all or nothing.
    #[arg(long, help = with_default(
        "ResNet encoder weights (safetensors) with torchvision names (conv1.weight, layer1.0.bn1.bias, ...) \
         or smp's (encoder.conv1.weight, ...); every encoder tensor must load, else exit 2",
        "none, random init",
    ))]
    pub encoder_weights: Option<PathBuf>,
    /// Random negatives.
    #[arg(long, help = with_default("Random negatives", super::values::name_of(&NegativesArg::TopHalf)))]
    pub negatives: Option<NegativesArg>,
    /// Mixed-batch loss weighting.
    #[arg(long, help = with_default("Mixed-batch loss weighting", super::values::name_of(&WeightingArg::PerImage)))]
    pub weighting: Option<WeightingArg>,
    /// Peak learning rate.
    #[arg(long, help = with_default("Peak learning rate", dflt().adam.lr))]
    pub lr: Option<f64>,
    /// Decay of the moving average of the weights that is validated and saved.
    #[arg(long, help = with_default(
        "Decay of the moving average of the weights that is validated and saved (0..1; 0 = off, the last iterate)",
        dflt().ema_decay,
    ))]
    pub ema_decay: Option<f64>,
    /// Run seed.
    #[arg(long, help = with_default("Run seed", dflt().seed))]
    pub seed: Option<u64>,
    /// Loader threads.
    #[arg(long, help = with_default("Loader threads", dflt().data.workers))]
    pub workers: Option<usize>,
    /// Turn augmentation off.
    #[arg(long)]
    pub no_augment: bool,
    /// cpu or cuda:N.
    #[arg(long, help = with_default("cpu or cuda:N (needs a build with --features trainer/cuda)", dflt().device))]
    pub device: Option<String>,
}

fn dflt() -> TrainParams {
    TrainParams::default()
}

/// A flag's help with its default, as clap shows defaults (`[default: 20]`): these flags are
/// options over the --config file, so clap cannot hold the default itself.
fn with_default(what: &str, default: impl std::fmt::Display) -> String {
    format!("{what} [default: {default}, or the --config file's]")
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
    if let Some(e) = a.encoder {
        p.model.encoder = e.encoder();
    }
    if let Some(v) = a.mix_2d {
        p.data.mix_2d = v;
    }
    if let Some(v) = &a.encoder_weights {
        p.encoder_weights = Some(v.clone());
    }
    if let Some(n) = a.negatives {
        p.data.negatives = n.negatives();
    }
    if let Some(w) = a.weighting {
        p.loss.weighting = w.weighting();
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
        return Err(usage(format!(
            "{} holds a checkpoint trained with other parameters (its config.toml differs from these): continue it with `--resume {}` or train into another --out",
            run.display(),
            run.display()
        )));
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
            if let Some(o) = out.as_ref().filter(|o| *o != r) {
                return Err(usage(format!(
                    "--out {} differs from --resume {}",
                    o.display(),
                    r.display()
                )));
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
                return Err(usage("--resume continues with the run's own config.toml: only --epochs, --device and --workers may be given"));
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
        (None, None) => {
            return Err(usage(
                "give --out RUN for a new run or --resume RUN to continue one",
            ))
        }
    };
    params.validate()?;
    let _lock = crate::fsutil::lock_folder(&run_dir)?;
    crate::ui::watch_interrupts()?;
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
                    "encoder weights: {} of the encoder's {} tensors loaded from {} ({} unused: layer3, layer4, fc, batch counters, an smp decoder)",
                    r.loaded.len(),
                    r.total,
                    params
                        .encoder_weights
                        .as_ref()
                        .map(|w| w.display().to_string())
                        .unwrap_or_default(),
                    r.unused.len()
                );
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
