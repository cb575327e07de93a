//! `--encoder-weights`: torchvision state dicts and smp models load whole, and anything less
//! (another architecture, a missing or reshaped tensor) is refused naming the tensor, with
//! nothing loaded (issue 15: smp names or resnet34 weights for a resnet18 loaded 0 tensors and
//! training went on from random weights).
//!
//! The torchvision files are built from torchvision's ResNet definition
//! (`torchvision/models/resnet.py`: `conv1` 7x7/2 to 64, `bn1`, `layer1..4` of `BasicBlock`s
//! (two 3x3 convs) or `Bottleneck`s (1x1, 3x3, 1x1 with expansion 4) over 64, 128, 256, 512
//! planes, strides 1, 2, 2, 2, `downsample.0` 1x1 conv + `downsample.1` batch norm where the
//! stride or the width changes, `fc` 1000 classes; every batch norm has `weight`, `bias`,
//! `running_mean`, `running_var` and an int64 scalar `num_batches_tracked`), names and shapes as
//! its `state_dict()` lists them: 122 tensors for resnet18, the names and shapes a public
//! `torch.export` listing of torchvision's resnet18 shows as its 122 constants. resnet18 at
//! encoder depth 3 uses 50 of them (the count the issue found matching torchvision's names and
//! shapes).

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use std::collections::HashMap;
use trainer::pspnet::{Config, Encoder, PspNet};
use trainer::weights::{load_encoder_weights, WeightsError};

/// A torchvision ResNet's state dict: (name, shape, is `num_batches_tracked`). `layers` limits
/// it to the stem and the first `layers` stages (the rest cost file size, not coverage).
fn torchvision_resnet(
    blocks: [usize; 4],
    bottleneck: bool,
    layers: usize,
) -> Vec<(String, Vec<usize>)> {
    let mut out: Vec<(String, Vec<usize>)> = Vec::new();
    let bn = |out: &mut Vec<(String, Vec<usize>)>, p: &str, c: usize| {
        for k in ["weight", "bias", "running_mean", "running_var"] {
            out.push((format!("{p}.{k}"), vec![c]));
        }
        out.push((format!("{p}.num_batches_tracked"), vec![]));
    };
    out.push(("conv1.weight".into(), vec![64, 3, 7, 7]));
    bn(&mut out, "bn1", 64);
    let expansion = if bottleneck { 4 } else { 1 };
    let mut inplanes = 64;
    for (l, &n) in blocks.iter().enumerate().take(layers) {
        let planes = 64 << l;
        let stride = if l == 0 { 1 } else { 2 };
        for b in 0..n {
            let p = format!("layer{}.{b}", l + 1);
            if bottleneck {
                out.push((format!("{p}.conv1.weight"), vec![planes, inplanes, 1, 1]));
                bn(&mut out, &format!("{p}.bn1"), planes);
                out.push((format!("{p}.conv2.weight"), vec![planes, planes, 3, 3]));
                bn(&mut out, &format!("{p}.bn2"), planes);
                out.push((format!("{p}.conv3.weight"), vec![planes * 4, planes, 1, 1]));
                bn(&mut out, &format!("{p}.bn3"), planes * 4);
            } else {
                out.push((format!("{p}.conv1.weight"), vec![planes, inplanes, 3, 3]));
                bn(&mut out, &format!("{p}.bn1"), planes);
                out.push((format!("{p}.conv2.weight"), vec![planes, planes, 3, 3]));
                bn(&mut out, &format!("{p}.bn2"), planes);
            }
            if b == 0 && (stride != 1 || inplanes != planes * expansion) {
                out.push((
                    format!("{p}.downsample.0.weight"),
                    vec![planes * expansion, inplanes, 1, 1],
                ));
                bn(&mut out, &format!("{p}.downsample.1"), planes * expansion);
            }
            inplanes = planes * expansion;
        }
    }
    if layers == 4 {
        out.push(("fc.weight".into(), vec![1000, 512 * expansion]));
        out.push(("fc.bias".into(), vec![1000]));
    }
    out
}

const RESNET18: [usize; 4] = [2, 2, 2, 2];
const RESNET34: [usize; 4] = [3, 4, 6, 3];
const RESNET50: [usize; 4] = [3, 4, 6, 3];

/// Tensors for a layout: the k-th float tensor filled with `k / 1000 + 0.5` (so a copy can be
/// checked), `num_batches_tracked` an int64 scalar.
fn tensors(layout: &[(String, Vec<usize>)], prefix: &str) -> HashMap<String, Tensor> {
    let dev = Device::Cpu;
    layout
        .iter()
        .enumerate()
        .map(|(k, (name, shape))| {
            let t = if name.ends_with("num_batches_tracked") {
                Tensor::new(7i64, &dev).unwrap()
            } else {
                Tensor::full(k as f32 / 1000.0 + 0.5, shape.as_slice(), &dev).unwrap()
            };
            (format!("{prefix}{name}"), t)
        })
        .collect()
}

fn network(encoder: Encoder) -> VarMap {
    let vm = VarMap::new();
    let cfg = Config {
        encoder,
        psp_channels: 16,
        dropout: 0.0,
    };
    PspNet::new(
        VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu),
        &cfg,
        0,
    )
    .unwrap();
    vm
}

fn save(dir: &tempfile::TempDir, name: &str, t: &HashMap<String, Tensor>) -> std::path::PathBuf {
    let path = dir.path().join(name);
    candle_core::safetensors::save(t, &path).unwrap();
    path
}

fn mean_of(vm: &VarMap, name: &str) -> f32 {
    let data = vm.data().lock().unwrap();
    data[name]
        .as_tensor()
        .mean_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}

#[test]
fn a_whole_torchvision_resnet18_loads_every_encoder_tensor() {
    let layout = torchvision_resnet(RESNET18, false, 4);
    assert_eq!(
        layout.len(),
        122,
        "torchvision resnet18's state dict has 122 entries"
    );
    let file = tensors(&layout, "");
    let dir = tempfile::tempdir().unwrap();
    let path = save(&dir, "resnet18.safetensors", &file);
    let vm = network(Encoder::Resnet18);
    let r = load_encoder_weights(&vm, &path).unwrap();
    assert_eq!((r.loaded.len(), r.total), (50, 50));
    assert!(r.missing.is_empty() && r.mismatched.is_empty() && r.unexpected.is_empty());
    // layer3, layer4, fc and the 20 batch counters are not used at depth 3.
    assert_eq!(r.unused.len(), 122 - 50);
    let k = layout
        .iter()
        .position(|(n, _)| n == "layer2.0.downsample.0.weight")
        .unwrap();
    let want = k as f32 / 1000.0 + 0.5;
    assert!((mean_of(&vm, "encoder.layer2.0.downsample.0.weight") - want).abs() < 1e-6);
}

#[test]
fn a_whole_smp_model_loads_by_its_encoder_prefix() {
    // smp's PSPNet state dict: the network's own tensor list (its names are smp's:
    // encoder.*, decoder.*, segmentation_head.*), here from another network's variables.
    let source = network(Encoder::Resnet18);
    let file: HashMap<String, Tensor> = {
        let data = source.data().lock().unwrap();
        data.iter()
            .enumerate()
            .map(|(k, (name, v))| {
                let t = (v.as_tensor().ones_like().unwrap() * (k as f64 + 1.0)).unwrap();
                (name.clone(), t)
            })
            .collect()
    };
    assert!(file.keys().any(|k| k.starts_with("decoder.")));
    assert!(file.keys().any(|k| k.starts_with("segmentation_head.")));
    let dir = tempfile::tempdir().unwrap();
    let path = save(&dir, "smp.safetensors", &file);
    let vm = network(Encoder::Resnet18);
    let r = load_encoder_weights(&vm, &path).unwrap();
    assert_eq!((r.loaded.len(), r.total), (50, 50));
    assert_eq!(r.unused.len(), file.len() - 50, "decoder and head ignored");
    let want = file["encoder.bn1.running_var"]
        .mean_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert_eq!(mean_of(&vm, "encoder.bn1.running_var"), want);
}

/// The error names the file, and nothing of the file reached the network.
fn refused(encoder: Encoder, file: &HashMap<String, Tensor>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = save(&dir, "weights.safetensors", file);
    let vm = network(encoder);
    let before = mean_of(&vm, "encoder.conv1.weight");
    let e = load_encoder_weights(&vm, &path).unwrap_err();
    assert!(matches!(e, WeightsError::Incomplete { .. }), "{e}");
    assert_eq!(
        mean_of(&vm, "encoder.conv1.weight"),
        before,
        "a refused file loaded"
    );
    let e = e.to_string();
    assert!(
        e.contains("weights.safetensors") && e.contains("nothing loaded"),
        "{e}"
    );
    e
}

#[test]
fn resnet34_weights_for_a_resnet18_are_refused_naming_the_extra_blocks() {
    let e = refused(
        Encoder::Resnet18,
        &tensors(&torchvision_resnet(RESNET34, false, 2), ""),
    );
    // resnet34's first two stages hold resnet18's 50 tensors (same shapes) and blocks
    // layer1.2, layer2.2 and layer2.3 more: 3 x 10 = 30 weights and batch-norm tensors.
    assert!(e.contains("50 of the encoder's 50 tensors match"), "{e}");
    assert!(
        e.contains("30 the encoder has no place for, the first `layer1.2.bn1.bias`"),
        "{e}"
    );
}

#[test]
fn resnet18_weights_for_a_resnet34_are_refused_naming_the_first_missing() {
    let e = refused(
        Encoder::Resnet34,
        &tensors(&torchvision_resnet(RESNET18, false, 2), ""),
    );
    // resnet34 at depth 3: 5 stem + 3 x 10 + (4 x 10 + 5) = 80 tensors; resnet18 gives 50.
    assert!(e.contains("50 of the encoder's 80 tensors match"), "{e}");
    assert!(
        e.contains("30 missing, the first `layer1.2.bn1.bias`"),
        "{e}"
    );
}

#[test]
fn resnet50_weights_for_a_resnet18_are_refused_naming_the_first_mismatch() {
    let e = refused(
        Encoder::Resnet18,
        &tensors(&torchvision_resnet(RESNET50, true, 2), ""),
    );
    // Bottleneck blocks: layer1.0.conv1 is 1x1 in resnet50, 3x3 in resnet18.
    assert!(
        e.contains("the first `layer1.0.conv1.weight` of shape [64, 64, 1, 1] (the network expects [64, 64, 3, 3])"),
        "{e}"
    );
}

#[test]
fn a_partial_file_is_refused_naming_the_first_missing_tensor() {
    // smp names, only the stem: the layers are missing.
    let layout = torchvision_resnet(RESNET18, false, 0);
    let e = refused(Encoder::Resnet18, &tensors(&layout, "encoder."));
    assert!(e.contains("5 of the encoder's 50 tensors match"), "{e}");
    assert!(
        e.contains("45 missing, the first `layer1.0.bn1.bias`"),
        "{e}"
    );
    // A file without any encoder name (a classifier's `model.` prefix) matches nothing.
    let e = refused(Encoder::Resnet18, &tensors(&layout, "model."));
    assert!(e.contains("0 of the encoder's 50 tensors match"), "{e}");
    assert!(e.contains("the first `model.bn1.bias`"), "{e}");
}
