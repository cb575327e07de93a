//! Golden tests of the model pieces against PyTorch 2.15 (CPU, float64), smp 0.3.2 and
//! torchvision 0.29. The values come from `trainer/tests/golden/model_golden.py`, whose relevant
//! parts are repeated above each test. Inputs and parameters are formulas both sides compute:
//!
//! ```python
//! fill(shape, k)[i] = sin(0.7 i + 1.3 k + 0.5)          # flat index i
//! checksum(t) = sum_i t.flat[i] * cos(0.11 i)
//! # k-th trainable parameter in sorted-name order:
//! #   4-D weight: fill * sqrt(3 / fan_in); 1-D weight: 1 + 0.1 fill; 1-D bias: 0.1 fill
//! ```
//! Backward passes use the loss `checksum(out)`, so every gradient is checked through a
//! projection onto a fixed direction.

use candle_core::{DType, Device, ModuleT, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use trainer::loss::{masked_bce_with_logits, LossParams, Weighting};
use trainer::optim::{Adam, AdamParams};
use trainer::pspnet::{Config, Encoder, PspNet, PyramidPooling, ResBlock};
use trainer::weights::split_vars;

fn fill(n: usize, k: usize) -> Vec<f64> {
    (0..n)
        .map(|i| (0.7 * i as f64 + 1.3 * k as f64 + 0.5).sin())
        .collect()
}

fn tensor(v: Vec<f64>, shape: &[usize]) -> Tensor {
    Tensor::from_vec(
        v.into_iter().map(|x| x as f32).collect::<Vec<f32>>(),
        shape,
        &Device::Cpu,
    )
    .unwrap()
}

fn checksum(t: &Tensor) -> f64 {
    let v: Vec<f32> = t.flatten_all().unwrap().to_vec1().unwrap();
    v.iter()
        .enumerate()
        .map(|(i, &x)| x as f64 * (0.11 * i as f64).cos())
        .sum()
}

fn cos_weights(n: usize, shape: &[usize]) -> Tensor {
    tensor((0..n).map(|i| (0.11 * i as f64).cos()).collect(), shape)
}

/// `sum(out * cos(0.11 i))`, the scalar every backward test differentiates.
fn projection(out: &Tensor) -> Tensor {
    let w = cos_weights(out.elem_count(), out.dims());
    (out * w).unwrap().sum_all().unwrap()
}

fn set_params(vm: &VarMap) {
    for (k, (name, var)) in split_vars(vm).0.iter().enumerate() {
        let dims = var.dims().to_vec();
        let n = var.elem_count();
        let f = fill(n, k);
        let v: Vec<f64> = if dims.len() == 4 {
            let fan_in = (dims[1] * dims[2] * dims[3]) as f64;
            f.iter().map(|x| x * (3.0 / fan_in).sqrt()).collect()
        } else if name.ends_with("weight") {
            f.iter().map(|x| 1.0 + 0.1 * x).collect()
        } else {
            f.iter().map(|x| 0.1 * x).collect()
        };
        var.set(&tensor(v, &dims)).unwrap();
    }
}

fn var_of(vm: &VarMap, name: &str) -> Var {
    vm.data()
        .lock()
        .unwrap()
        .get(name)
        .unwrap_or_else(|| panic!("no var {name}"))
        .clone()
}

#[track_caller]
fn close(got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs().max(1.0),
        "got {got}, want {want} (rel tol {rel})"
    );
}

// ```python
// b, h, w = 3, 4, 5
// x = fill((b, 1, h, w), 0) * 6.0; x.view(-1)[3] = 60.0; x.view(-1)[7] = -60.0
// y = (cos(1.9 i) > 0); m = (sin(2.3 i) > 0.3); m[1] = 1 (dense); m[2] = 0 except (1,1), (2,3), (3,0)
// l = F.binary_cross_entropy_with_logits(x, y, reduction="none", pos_weight=pw) * m
// per_image = (l.sum((1, 2, 3)) / m.sum((1, 2, 3))).mean(); pooled = l.sum() / m.sum()
// per_image.backward(); checksum(x.grad)
// ```
#[test]
fn masked_loss_mixed_batch_matches_torch() {
    let (b, h, w) = (3, 4, 5);
    let n = b * h * w;
    let mut xv: Vec<f64> = fill(n, 0).iter().map(|v| v * 6.0).collect();
    xv[3] = 60.0;
    xv[7] = -60.0;
    let yv: Vec<f64> = (0..n)
        .map(|i| ((1.9 * i as f64).cos() > 0.0) as u8 as f64)
        .collect();
    let mut mv: Vec<f64> = (0..n)
        .map(|i| ((2.3 * i as f64).sin() > 0.3) as u8 as f64)
        .collect();
    for i in 0..h * w {
        mv[h * w + i] = 1.0;
        mv[2 * h * w + i] = 0.0;
    }
    for (r, c) in [(1, 1), (2, 3), (3, 0)] {
        mv[2 * h * w + r * w + c] = 1.0;
    }
    let shape = [b, 1, h, w];
    let y = tensor(yv, &shape);
    let m = tensor(mv, &shape);
    let golden = [
        (
            1.0,
            2.3359876847628236,
            1.9228348520184442,
            0.09325713848855106,
        ),
        (
            2.5,
            3.6638206721899214,
            3.1773244781997656,
            0.016662703097524767,
        ),
    ];
    for (pw, per_image, pooled, grad) in golden {
        let x = Var::from_tensor(&tensor(xv.clone(), &shape)).unwrap();
        let p = LossParams {
            pos_weight: pw,
            weighting: Weighting::PerImage,
        };
        let l = masked_bce_with_logits(x.as_tensor(), &y, &m, &p).unwrap();
        close(l.to_scalar::<f32>().unwrap() as f64, per_image, 1e-5);
        let g = l.backward().unwrap();
        close(checksum(g.get(x.as_tensor()).unwrap()), grad, 1e-4);
        let p = LossParams {
            pos_weight: pw,
            weighting: Weighting::Pooled,
        };
        let l = masked_bce_with_logits(x.as_tensor(), &y, &m, &p).unwrap();
        close(l.to_scalar::<f32>().unwrap() as f64, pooled, 1e-5);
    }
}

// ```python
// from segmentation_models_pytorch.decoders.pspnet.decoder import PSPModule
// ppm = PSPModule(8, sizes=(1, 2, 3, 6)).train(); set_params(ppm)
// xin = fill((2, 8, 7, 10), 100).requires_grad_(True); out = ppm(xin); checksum(out).backward()
// ```
#[test]
fn pyramid_pooling_matches_smp() {
    let vm = VarMap::new();
    let ppm =
        PyramidPooling::new(VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu), 8).unwrap();
    set_params(&vm);
    let x = Var::from_tensor(&tensor(fill(2 * 8 * 7 * 10, 100), &[2, 8, 7, 10])).unwrap();
    let out = ppm.forward_t(x.as_tensor(), true).unwrap();
    assert_eq!(out.dims(), &[2, 16, 7, 10]);
    close(checksum(&out), -7.5686645490539055, 1e-4);
    close(
        out.sqr()
            .unwrap()
            .sum_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap() as f64,
        864.7920632350207,
        1e-4,
    );
    let g = projection(&out).backward().unwrap();
    close(
        checksum(g.get(x.as_tensor()).unwrap()),
        -135.73506634423035,
        1e-4,
    );
    let w1 = var_of(&vm, "blocks.1.pool.1.0.weight");
    close(
        checksum(g.get(w1.as_tensor()).unwrap()),
        1.3453053206128551,
        1e-4,
    );
    let b0 = var_of(&vm, "blocks.0.pool.1.0.bias");
    close(
        checksum(g.get(b0.as_tensor()).unwrap()),
        11.82092881287826,
        1e-4,
    );
    // Running mean of the 6x6 bin's BN after one training forward (absolute tolerance).
    let rm = var_of(&vm, "blocks.3.pool.1.1.running_mean");
    assert!((checksum(rm.as_tensor()) - 7.988798390793408e-05).abs() < 1e-5);
}

// ```python
// from torchvision.models.resnet import BasicBlock, Bottleneck
// BasicBlock(4, 8, 2, nn.Sequential(nn.Conv2d(4, 8, 1, 2, bias=False), nn.BatchNorm2d(8))), x (2, 4, 9, 9)
// Bottleneck(8, 4, 2, nn.Sequential(nn.Conv2d(8, 16, 1, 2, bias=False), nn.BatchNorm2d(16))), x (2, 8, 9, 9)
// blk.train(); set_params(blk); xin = fill(shape, 200); out = blk(xin); checksum(out).backward()
// ```
#[test]
fn resnet_blocks_match_torchvision() {
    // (kind, c_in, golden: out, grad_x, grad_conv1, grad_bn1_w, grad_down, running_var1)
    let cases = [
        (
            "basic",
            4usize,
            [2usize, 8, 5, 5],
            [
                3.2254054865766713,
                -1.2996163045452933,
                1.8283054902309233,
                -0.06508083510699045,
                -4.963434504905189,
                6.968100332119813,
            ],
        ),
        (
            "bottleneck",
            8,
            [2, 16, 5, 5],
            [
                22.546977656860896,
                -3.3342886398908482,
                27.45216511110164,
                -0.44846754494794094,
                57.56553583563498,
                3.706186120953097,
            ],
        ),
    ];
    for (kind, c_in, shape, gold) in cases {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let blk = if kind == "basic" {
            ResBlock::basic(vb, 4, 8, 2)
        } else {
            ResBlock::bottleneck(vb, 8, 4, 2)
        }
        .unwrap();
        set_params(&vm);
        let x = Var::from_tensor(&tensor(fill(2 * c_in * 81, 200), &[2, c_in, 9, 9])).unwrap();
        let out = blk.forward_t(x.as_tensor(), true).unwrap();
        assert_eq!(out.dims(), &shape, "{kind}");
        close(checksum(&out), gold[0], 1e-4);
        let g = projection(&out).backward().unwrap();
        close(checksum(g.get(x.as_tensor()).unwrap()), gold[1], 1e-4);
        for (name, want) in [
            ("conv1.weight", gold[2]),
            ("bn1.weight", gold[3]),
            ("downsample.0.weight", gold[4]),
        ] {
            let v = var_of(&vm, name);
            close(checksum(g.get(v.as_tensor()).unwrap()), want, 2e-4);
        }
        close(
            checksum(var_of(&vm, "bn1.running_var").as_tensor()),
            gold[5],
            1e-4,
        );
    }
}

// ```python
// p = torch.nn.Parameter(fill((6,), 300))
// opt = torch.optim.Adam([p], lr=1e-3, betas=(0.937, 0.999), eps=1e-8)
// for t in range(3): p.grad = torch.cos(torch.arange(6.0) + t) * (t + 1); opt.step()
// ```
#[test]
fn adam_matches_torch() {
    let p = Var::from_tensor(&tensor(fill(6, 300), &[6])).unwrap();
    let mut adam = Adam::new(vec![("p".into(), p.clone())], AdamParams::default()).unwrap();
    for t in 0..3 {
        // A loss whose gradient wrt p is g_t: sum(p * g_t).
        let g = tensor(
            (0..6)
                .map(|i| (i as f64 + t as f64).cos() * (t + 1) as f64)
                .collect(),
            &[6],
        );
        let grads = (p.as_tensor() * g)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        adam.step(&grads).unwrap();
    }
    let want = [
        0.8068313556320675,
        0.9973128067666892,
        0.7194839585999842,
        0.10132867079392731,
        -0.5649424318690339,
        -0.9665149928617897,
    ];
    let got: Vec<f32> = p.as_tensor().to_vec1().unwrap();
    for (g, w) in got.iter().zip(want) {
        assert!((*g as f64 - w).abs() < 2e-6, "{got:?} vs {want:?}");
    }
}

// ```python
// net = smp.PSPNet(encoder_name="resnet18", encoder_depth=3, psp_out_channels=16, psp_dropout=0.0,
//                  upsampling=8, encoder_weights=None, classes=1)
// set_params(net, skip=("encoder.layer3", "encoder.layer4", "encoder.fc"))
// xin = fill((2, 3, 32, 48), 400); net.eval(): checksum(net(xin))
// net.train(): out = net(xin); checksum(out).backward()
// ```
#[test]
fn whole_pspnet_matches_smp() {
    let vm = VarMap::new();
    let cfg = Config {
        encoder: Encoder::Resnet18,
        psp_channels: 16,
        dropout: 0.0,
    };
    let net = PspNet::new(
        VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu),
        &cfg,
        0,
    )
    .unwrap();
    set_params(&vm);
    let x = tensor(fill(2 * 3 * 32 * 48, 400), &[2, 3, 32, 48]);
    let out = net.forward_t(&x, false).unwrap();
    assert_eq!(out.dims(), &[2, 1, 32, 48]);
    close(checksum(&out), 48661.03732389078, 1e-4);
    let out = net.forward_t(&x, true).unwrap();
    close(checksum(&out), 31.841428982210374, 1e-3);
    let g = projection(&out).backward().unwrap();
    close(
        checksum(
            g.get(var_of(&vm, "encoder.conv1.weight").as_tensor())
                .unwrap(),
        ),
        2921.4469799206136,
        1e-3,
    );
    close(
        checksum(
            g.get(var_of(&vm, "segmentation_head.0.weight").as_tensor())
                .unwrap(),
        ),
        -11.93195964315666,
        1e-3,
    );
}
