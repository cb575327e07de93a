//! Training end to end on a tiny synthetic dataset (64x32 images, grey road on green/blue):
//! the loss falls and the validation IoU rises above a stated value within a bounded number of
//! steps; a resumed run ends with the same weights as an uninterrupted one; batch-norm buffers
//! stay out of the optimizer (encoder weights: `encoder_weights.rs`).

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use std::collections::HashMap;
use trainer::pspnet::{Config, Encoder, PspNet};
use trainer::train::{train, TrainParams};
use trainer::weights::split_vars;

fn tiny_params(epochs: usize) -> TrainParams {
    let data = trainer::data::DataParams {
        width: 64,
        height: 32,
        val_fraction: 0.2,
        ..Default::default()
    };
    TrainParams {
        epochs,
        batch: 4,
        model: Config {
            encoder: Encoder::Resnet18,
            psp_channels: 32,
            dropout: 0.2,
        },
        data,
        overlays: 1,
        warmup_epochs: 0.5,
        ..Default::default()
    }
}

/// A synthetic dataset of `frames` frames in a fresh temporary folder (kept alive by the
/// returned guard).
fn dataset(frames: usize, seed: u64) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, frames, seed).unwrap();
    (dir, data)
}

#[test]
fn loss_falls_and_iou_rises() {
    let (dir, data) = dataset(10, 11);
    let run = dir.path().join("run");
    let p = tiny_params(8); // 8 frames train (2 steps per epoch), 2 validate: 16 steps.
    let s = train(&data, &run, &p, false, &mut |_| {}).unwrap();
    let first = &s.epochs[0];
    let last = s.epochs.last().unwrap();
    let iou = last.val.unwrap().iou_mean;
    let ious: Vec<f64> = s.epochs.iter().map(|e| e.val.unwrap().iou_mean).collect();
    let losses: Vec<f64> = s.epochs.iter().map(|e| e.train_loss).collect();
    eprintln!("train loss per epoch {losses:.3?}; val IoU per epoch {ious:.3?}");
    assert!(
        last.train_loss < 0.6 * first.train_loss,
        "loss {} -> {}",
        first.train_loss,
        last.train_loss
    );
    assert!(iou > 0.7, "validation IoU after 16 steps: {iou}");
    for f in [
        "config.toml",
        "metrics.jsonl",
        "curves.svg",
        "last.safetensors",
        "best.safetensors",
    ] {
        assert!(run.join(f).exists(), "{f} missing");
    }
    assert_eq!(
        std::fs::read_to_string(run.join("metrics.jsonl"))
            .unwrap()
            .lines()
            .count(),
        8
    );
    assert!(std::fs::read_dir(run.join("overlays")).unwrap().count() >= 8);
    // The checkpoint predicts as well as the run reported.
    let model = trainer::eval::Model::load(&run.join("last.safetensors"), &Device::Cpu).unwrap();
    let ds = trainer::data::Dataset::open(&data).unwrap();
    let (_, val) = ds.split(0.2, p.seed);
    let ev = trainer::eval::evaluate_frames(
        &model.net,
        &ds,
        &val,
        (64, 32),
        &Device::Cpu,
        0.5,
        &mut |_, _, _, _| {},
    )
    .unwrap();
    assert!((ev.scores.iou_mean - iou).abs() < 1e-9);
}

fn tensors(path: &std::path::Path) -> HashMap<String, Tensor> {
    trainer::checkpoint::load(path).unwrap().0
}

/// Largest absolute difference between two tensors.
fn max_diff(a: &Tensor, b: &Tensor) -> f32 {
    (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}

#[test]
fn resume_equals_uninterrupted() {
    let (dir, data) = dataset(6, 5);
    let p2 = tiny_params(2);
    let a = dir.path().join("a");
    train(&data, &a, &p2, false, &mut |_| {}).unwrap();
    // One epoch, then resume to two.
    let b = dir.path().join("b");
    train(&data, &b, &tiny_params(1), false, &mut |_| {}).unwrap();
    // Starting again without --resume is refused.
    let e = train(&data, &b, &tiny_params(1), false, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("--resume"), "{e}");
    train(&data, &b, &p2, true, &mut |_| {}).unwrap();
    let (ta, tb) = (
        tensors(&a.join("last.safetensors")),
        tensors(&b.join("last.safetensors")),
    );
    assert_eq!(ta.len(), tb.len());
    let worst = ta
        .iter()
        .map(|(k, va)| max_diff(va, &tb[k]))
        .fold(0f32, f32::max);
    assert!(worst < 1e-5, "max weight difference {worst}");
    let (_, ma) = trainer::checkpoint::load(&a.join("last.safetensors")).unwrap();
    let (_, mb) = trainer::checkpoint::load(&b.join("last.safetensors")).unwrap();
    assert_eq!(
        (ma.step, ma.dropout_draws, ma.epochs_done),
        (mb.step, mb.dropout_draws, mb.epochs_done)
    );
    assert_eq!(
        std::fs::read_to_string(b.join("metrics.jsonl"))
            .unwrap()
            .lines()
            .count(),
        2
    );
}

#[test]
fn resume_with_the_average_switched_on_or_off_keeps_the_iterate() {
    // The optimizer's iterate does not depend on the average: a run resumed with the average
    // switched on, or off, ends at the iterate of a run without it throughout. Resuming must
    // take the iterate from `train.<name>` when the checkpoint holds the average, from the
    // names when it does not.
    let (dir, data) = dataset(6, 5);
    let off = |epochs| TrainParams {
        ema_decay: 0.0,
        ..tiny_params(epochs)
    };
    let a = dir.path().join("a");
    train(&data, &a, &off(2), false, &mut |_| {}).unwrap();
    let ta = tensors(&a.join("last.safetensors"));
    // Off for one epoch, then on.
    let b = dir.path().join("b");
    train(&data, &b, &off(1), false, &mut |_| {}).unwrap();
    train(&data, &b, &tiny_params(2), true, &mut |_| {}).unwrap();
    let (tb, mb) = trainer::checkpoint::load(&b.join("last.safetensors")).unwrap();
    assert!(mb.ema);
    // On for one epoch, then off.
    let c = dir.path().join("c");
    train(&data, &c, &tiny_params(1), false, &mut |_| {}).unwrap();
    train(&data, &c, &off(2), true, &mut |_| {}).unwrap();
    let (tc, mc) = trainer::checkpoint::load(&c.join("last.safetensors")).unwrap();
    assert!(!mc.ema);
    let (mut worst_b, mut worst_c, mut avg_moved) = (0f32, 0f32, 0f32);
    for (k, va) in ta.iter().filter(|(k, _)| !k.starts_with("adam.")) {
        worst_b = worst_b.max(max_diff(va, &tb[&format!("train.{k}")]));
        worst_c = worst_c.max(max_diff(va, &tc[k]));
        avg_moved = avg_moved.max(max_diff(va, &tb[k]));
    }
    assert!(
        worst_b < 1e-5,
        "iterate after switching on differs by {worst_b}"
    );
    assert!(
        worst_c < 1e-5,
        "iterate after switching off differs by {worst_c}"
    );
    // The average restarted at the resumed weights and trails the iterate.
    assert!(avg_moved > 0.0);
}

#[test]
fn checkpoint_holds_the_moving_average_and_the_iterate() {
    let (dir, data) = dataset(6, 5);
    // With the average on, the file's variables are the average (what Model::load predicts
    // with) and `train.<name>` the optimizer's iterate: after 2 steps they differ.
    let a = dir.path().join("a");
    train(&data, &a, &tiny_params(1), false, &mut |_| {}).unwrap();
    let (ta, ma) = trainer::checkpoint::load(&a.join("last.safetensors")).unwrap();
    assert!(ma.ema);
    let name = "encoder.layer1.0.conv1.weight";
    let (avg, it) = (&ta[name], &ta[&format!("train.{name}")]);
    let diff = (avg - it).unwrap().abs().unwrap().sum_all().unwrap();
    assert!(diff.to_scalar::<f32>().unwrap() > 0.0);
    // Off: only the iterate, under its own name.
    let b = dir.path().join("b");
    let p = TrainParams {
        ema_decay: 0.0,
        ..tiny_params(1)
    };
    train(&data, &b, &p, false, &mut |_| {}).unwrap();
    let (tb, mb) = trainer::checkpoint::load(&b.join("last.safetensors")).unwrap();
    assert!(!mb.ema);
    assert!(!tb.keys().any(|k| k.starts_with("train.")));
    // Same seed and data: the run without the average ends at the first run's iterate.
    let worst = max_diff(&tb[name], it);
    assert!(worst < 1e-6, "iterate differs by {worst}");
    // ema_decay outside [0, 1) is refused.
    let bad = TrainParams {
        ema_decay: 1.0,
        ..tiny_params(1)
    };
    let e = train(&data, &dir.path().join("c"), &bad, false, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("ema_decay"), "{e}");
}

#[test]
fn batch_norm_buffers_stay_out_of_the_optimizer() {
    let vm = VarMap::new();
    let cfg = Config {
        encoder: Encoder::Resnet34,
        psp_channels: 512,
        dropout: 0.2,
    };
    let _net = PspNet::new(
        VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu),
        &cfg,
        0,
    )
    .unwrap();
    let (params, buffers) = split_vars(&vm);
    assert!(params.iter().all(|(n, _)| !n.contains("running_")));
    assert!(buffers
        .iter()
        .all(|(n, _)| n.ends_with("running_mean") || n.ends_with("running_var")));
    // ResNet-34 to layer2: stem BN + 3 blocks x 2 BN + 4 blocks x 2 BN + 1 downsample BN = 16,
    // pyramid 3 BN (the 1x1 bin has none), decoder 1 BN: 20 BN layers, 2 buffers each.
    assert_eq!(buffers.len(), 40);
    // Parameters as smp's PSPNet(resnet34, depth 3) without layer3/4: counted with torch,
    // sum(p.numel() for n, p in net.named_parameters() if "layer3" not in n and "layer4" not in n)
    let n: usize = params.iter().map(|(_, v)| v.elem_count()).sum();
    assert_eq!(n, SMP_RESNET34_DEPTH3_PARAMS);
}

/// `smp.PSPNet("resnet34", encoder_depth=3, psp_out_channels=512, classes=1)` trainable
/// parameters outside `encoder.layer3`/`encoder.layer4` (torch 2.15, smp 0.3.2).
const SMP_RESNET34_DEPTH3_PARAMS: usize = 1_501_217;
