//! The fast CPU kernels against the composed candle reference (in f64) on shapes large enough
//! to exercise tiling, channel groups, strides, dilations and 1x1 paths; and a fixed-seed
//! training step giving the same parameters with both backends.

use candle_core::{DType, Device, Module, ModuleT, Tensor, Var};
use candle_nn::{Optimizer, VarBuilder, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trainer::ops::{self, Backend};

fn randn(shape: &[usize], seed: u64) -> Tensor {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n: usize = shape.iter().product();
    let v: Vec<f32> = (0..n).map(|_| rng.gen_range(-1.0f32..1.0)).collect();
    Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
}

fn max_rel_err(a: &Tensor, b: &Tensor) -> f64 {
    let a: Vec<f64> = a
        .to_dtype(DType::F64)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    let b: Vec<f64> = b
        .to_dtype(DType::F64)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0f64, |m, v| m.max(v.abs())).max(1e-12);
    a.iter()
        .zip(&b)
        .fold(0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

/// Runs `f(x, w)` -> y with loss sum(y * g); returns (y, dx, dw) in f64.
fn run_conv(
    b: Backend,
    dt: DType,
    x: &Tensor,
    w: &Tensor,
    g: &Tensor,
    cfg: (usize, usize, usize),
) -> (Tensor, Tensor, Tensor) {
    ops::with_backend(b, || {
        let xv = Var::from_tensor(&x.to_dtype(dt).unwrap()).unwrap();
        let wv = Var::from_tensor(&w.to_dtype(dt).unwrap()).unwrap();
        let y = ops::conv2d(xv.as_tensor(), wv.as_tensor(), cfg.0, cfg.1, cfg.2).unwrap();
        let loss = (&y * g.to_dtype(dt).unwrap()).unwrap().sum_all().unwrap();
        let gr = loss.backward().unwrap();
        (
            y,
            gr.get(&xv).unwrap().clone(),
            gr.get(&wv).unwrap().clone(),
        )
    })
}

#[test]
fn fast_conv_matches_reference_over_configurations() {
    // (n, c_in, h, w, c_out, k, stride, padding, dilation)
    let cases = [
        (1, 64, 70, 66, 8, 3, 1, 1, 1), // several row bands per image (tiling), channel groups
        (2, 3, 37, 45, 16, 7, 2, 3, 1), // the ResNet stem, odd sizes
        (2, 16, 20, 18, 12, 1, 1, 0, 1), // 1x1 in place
        (2, 16, 21, 18, 12, 1, 2, 0, 1), // 1x1 stride 2 (downsample)
        (2, 8, 19, 23, 8, 3, 1, 2, 2),  // dilation 2
        (1, 8, 19, 23, 8, 3, 1, 4, 4),  // dilation 4
        (3, 5, 9, 11, 7, 3, 2, 1, 1),   // stride 2, odd width
    ];
    for (i, &(n, c, h, wd, co, k, s, p, d)) in cases.iter().enumerate() {
        let x = randn(&[n, c, h, wd], 10 + i as u64);
        let w = randn(&[co, c, k, k], 20 + i as u64);
        let oh = (h + 2 * p - d * (k - 1) - 1) / s + 1;
        let ow = (wd + 2 * p - d * (k - 1) - 1) / s + 1;
        let g = randn(&[n, co, oh, ow], 30 + i as u64);
        let (y0, dx0, dw0) = run_conv(Backend::Candle, DType::F64, &x, &w, &g, (s, p, d));
        let (y1, dx1, dw1) = run_conv(Backend::Fast, DType::F32, &x, &w, &g, (s, p, d));
        assert_eq!(y1.dims(), &[n, co, oh, ow], "case {i}");
        for (what, a, b) in [("y", &y1, &y0), ("dx", &dx1, &dx0), ("dw", &dw1, &dw0)] {
            let e = max_rel_err(a, b);
            assert!(e < 1e-5, "case {i} {what}: max rel err {e}");
        }
    }
}

#[test]
fn fast_conv_skips_the_input_gradient_of_a_constant_input() {
    let x = randn(&[1, 3, 8, 8], 1);
    let w = Var::from_tensor(&randn(&[4, 3, 3, 3], 2)).unwrap();
    let y = ops::with_backend(Backend::Fast, || ops::conv2d(&x, w.as_tensor(), 1, 1, 1)).unwrap();
    let g = y.sum_all().unwrap().backward().unwrap();
    assert!(g.get(&x).is_none());
    assert!(g.get(&w).is_some());
}

fn run1(
    b: Backend,
    dt: DType,
    x: &Tensor,
    f: &dyn Fn(&Tensor) -> Tensor,
    seed: u64,
) -> (Tensor, Tensor) {
    ops::with_backend(b, || {
        let xv = Var::from_tensor(&x.to_dtype(dt).unwrap()).unwrap();
        let y = f(xv.as_tensor());
        let g = randn(y.dims(), seed).to_dtype(dt).unwrap();
        let gr = (&y * g).unwrap().sum_all().unwrap().backward().unwrap();
        (y, gr.get(&xv).unwrap().clone())
    })
}

#[test]
fn fast_pooling_upsampling_relu_match_reference() {
    let x = randn(&[2, 3, 33, 50], 5);
    type Op = Box<dyn Fn(&Tensor) -> Tensor>;
    let fs: Vec<(&str, Op)> = vec![
        ("maxpool", Box::new(|t| ops::max_pool_3x3_s2_p1(t).unwrap())),
        (
            "up x8",
            Box::new(|t| ops::upsample_bilinear(t, 264, 400).unwrap()),
        ),
        (
            "resize 17x9",
            Box::new(|t| ops::upsample_bilinear(t, 17, 9).unwrap()),
        ),
        (
            "adaptive 1",
            Box::new(|t| ops::adaptive_avg_pool(t, 1).unwrap()),
        ),
        (
            "adaptive 3",
            Box::new(|t| ops::adaptive_avg_pool(t, 3).unwrap()),
        ),
        (
            "adaptive 6",
            Box::new(|t| ops::adaptive_avg_pool(t, 6).unwrap()),
        ),
        ("relu", Box::new(|t| ops::relu(t).unwrap())),
    ];
    for (name, f) in &fs {
        let (y0, dx0) = run1(Backend::Candle, DType::F64, &x, f.as_ref(), 7);
        let (y1, dx1) = run1(Backend::Fast, DType::F32, &x, f.as_ref(), 7);
        for (what, a, b) in [("y", &y1, &y0), ("dx", &dx1, &dx0)] {
            let e = max_rel_err(a, b);
            assert!(e < 1e-5, "{name} {what}: max rel err {e}");
        }
    }
}

#[test]
fn fast_batch_norm_matches_reference() {
    let x = (randn(&[3, 5, 13, 17], 8) * 3.0)
        .unwrap()
        .affine(1.0, 2.0)
        .unwrap();
    let mut out = Vec::new();
    for (b, dt) in [(Backend::Candle, DType::F64), (Backend::Fast, DType::F32)] {
        out.push(ops::with_backend(b, || {
            let vm = VarMap::new();
            let vb = VarBuilder::from_varmap(&vm, dt, &Device::Cpu);
            let bn = ops::BatchNorm2d::new(vb, 5).unwrap();
            let data = vm.data().lock().unwrap();
            data["weight"]
                .set(&randn(&[5], 1).to_dtype(dt).unwrap())
                .unwrap();
            data["bias"]
                .set(&randn(&[5], 2).to_dtype(dt).unwrap())
                .unwrap();
            let xv = Var::from_tensor(&x.to_dtype(dt).unwrap()).unwrap();
            let y = bn.forward_t(xv.as_tensor(), true).unwrap();
            let g = randn(y.dims(), 3).to_dtype(dt).unwrap();
            let gr = (&y * g).unwrap().sum_all().unwrap().backward().unwrap();
            vec![
                y,
                gr.get(&xv).unwrap().clone(),
                gr.get(&data["weight"]).unwrap().clone(),
                gr.get(&data["bias"]).unwrap().clone(),
                bn.running_mean().clone(),
                bn.running_var().clone(),
            ]
        }));
    }
    for (i, what) in ["y", "dx", "dw", "db", "running_mean", "running_var"]
        .iter()
        .enumerate()
    {
        let e = max_rel_err(&out[1][i], &out[0][i]);
        assert!(e < 2e-5, "{what}: max rel err {e}");
    }
}

/// A small PSPNet-like network from the ops: stem conv-bn-relu-maxpool, a dilated 3x3 block
/// with a 1x1 shortcut, a two-bin pyramid, bilinear x4 upsampling to one logit per pixel.
struct Net {
    stem: ops::Conv2d,
    bn0: ops::BatchNorm2d,
    c1: ops::Conv2d,
    bn1: ops::BatchNorm2d,
    short: ops::Conv2d,
    ppm: ops::Conv2d,
    bnp: ops::BatchNorm2d,
    head: ops::Conv2d,
}

impl Net {
    fn new(vb: VarBuilder) -> Net {
        Net {
            stem: ops::Conv2d::new(vb.pp("stem"), 3, 8, 7, 2, 3, 1, false).unwrap(),
            bn0: ops::BatchNorm2d::new(vb.pp("bn0"), 8).unwrap(),
            c1: ops::Conv2d::new(vb.pp("c1"), 8, 16, 3, 1, 2, 2, false).unwrap(),
            bn1: ops::BatchNorm2d::new(vb.pp("bn1"), 16).unwrap(),
            short: ops::Conv2d::new(vb.pp("short"), 8, 16, 1, 1, 0, 1, false).unwrap(),
            ppm: ops::Conv2d::new(vb.pp("ppm"), 16, 4, 1, 1, 0, 1, false).unwrap(),
            bnp: ops::BatchNorm2d::new(vb.pp("bnp"), 4).unwrap(),
            head: ops::Conv2d::new(vb.pp("head"), 24, 1, 3, 1, 1, 1, true).unwrap(),
        }
    }
    fn forward(&self, x: &Tensor) -> Tensor {
        let (_, _, h, w) = x.dims4().unwrap();
        let t = ops::relu(
            &self
                .bn0
                .forward_t(&self.stem.forward(x).unwrap(), true)
                .unwrap(),
        )
        .unwrap();
        let t = ops::max_pool_3x3_s2_p1(&t).unwrap();
        let (_, _, fh, fw) = t.dims4().unwrap();
        let b = self
            .bn1
            .forward_t(&self.c1.forward(&t).unwrap(), true)
            .unwrap();
        let f = ops::relu(&(b + self.short.forward(&t).unwrap()).unwrap()).unwrap();
        let mut parts = vec![f.clone()];
        for bins in [1, 2] {
            let p = ops::adaptive_avg_pool(&f, bins).unwrap();
            let p = ops::relu(
                &self
                    .bnp
                    .forward_t(&self.ppm.forward(&p).unwrap(), true)
                    .unwrap(),
            )
            .unwrap();
            parts.push(ops::upsample_bilinear(&p, fh, fw).unwrap());
        }
        let cat = Tensor::cat(&parts, 1).unwrap();
        ops::upsample_bilinear(&self.head.forward(&cat).unwrap(), h, w).unwrap()
    }
}

/// Parameters (and buffers) by name before and after three Adam steps.
type Snapshot = Vec<(String, Vec<f32>)>;

fn snapshot(vm: &VarMap, names: &[String]) -> Snapshot {
    let data = vm.data().lock().unwrap();
    names
        .iter()
        .map(|n| {
            (
                n.clone(),
                data[n].flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            )
        })
        .collect()
}

fn train_steps(b: Backend) -> (Snapshot, Snapshot) {
    ops::with_backend(b, || {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let net = Net::new(vb);
        // Deterministic parameters (candle's own init is not seedable on the CPU).
        let mut names: Vec<String> = vm.data().lock().unwrap().keys().cloned().collect();
        names.sort();
        for (i, name) in names.iter().enumerate() {
            let v = vm.data().lock().unwrap()[name].clone();
            if ops::is_buffer(name) {
                continue;
            }
            let fan: usize = v.dims().iter().skip(1).product::<usize>().max(1);
            let init = (randn(v.dims(), 100 + i as u64) * (1.5 / (fan as f64).sqrt())).unwrap();
            let init = if name.ends_with("bn0.weight")
                || name.ends_with("bn1.weight")
                || name.ends_with("bnp.weight")
            {
                (init * 0.1).unwrap().affine(1.0, 1.0).unwrap()
            } else {
                init
            };
            v.set(&init).unwrap();
        }
        let params: Vec<Var> = {
            let data = vm.data().lock().unwrap();
            names
                .iter()
                .filter(|n| !ops::is_buffer(n))
                .map(|n| data[n].clone())
                .collect()
        };
        let before = snapshot(&vm, &names);
        let mut opt = candle_nn::AdamW::new(
            params,
            candle_nn::ParamsAdamW {
                lr: 1e-2,
                beta1: 0.937,
                beta2: 0.999,
                eps: 1e-8,
                weight_decay: 0.0,
            },
        )
        .unwrap();
        let x = randn(&[2, 3, 40, 56], 1);
        let target = randn(&[2, 1, 40, 56], 2)
            .ge(0.0)
            .unwrap()
            .to_dtype(DType::F32)
            .unwrap();
        for _ in 0..3 {
            let z = net.forward(&x);
            // BCE with logits, stable form: relu(z) - z*y + log(1 + exp(-|z|)).
            let loss = ((z.relu().unwrap() - (&z * &target).unwrap()).unwrap()
                + z.abs()
                    .unwrap()
                    .neg()
                    .unwrap()
                    .exp()
                    .unwrap()
                    .affine(1.0, 1.0)
                    .unwrap()
                    .log()
                    .unwrap())
            .unwrap()
            .mean_all()
            .unwrap();
            opt.backward_step(&loss).unwrap();
        }
        (before, snapshot(&vm, &names))
    })
}

#[test]
fn training_steps_agree_between_backends() {
    let (init, a) = train_steps(Backend::Candle);
    let (_, b) = train_steps(Backend::Fast);
    for (((na, va), (_, vb)), (_, v0)) in a.iter().zip(&b).zip(&init) {
        let scale = va.iter().fold(0f32, |m, v| m.max(v.abs())).max(1e-6);
        let err = va
            .iter()
            .zip(vb)
            .fold(0f32, |m, (x, y)| m.max((x - y).abs()))
            / scale;
        assert!(
            err < 1e-3,
            "{na}: relative difference {err} after 3 Adam steps"
        );
        // Every parameter and running statistic moved, far more than the backends differ.
        let moved = va
            .iter()
            .zip(v0)
            .fold(0f32, |m, (x, y)| m.max((x - y).abs()))
            / scale;
        assert!(
            moved > 1e-2 && moved > 20.0 * err,
            "{na}: moved {moved}, differs {err}"
        );
    }
}

#[test]
fn fused_batch_norm_relu_and_eval_mode_match_reference() {
    // (train, relu): training and eval normalisation, with and without the fused ReLU.
    for (train, relu) in [(true, true), (false, false), (false, true)] {
        let x = (randn(&[2, 4, 9, 11], 11) * 2.0)
            .unwrap()
            .affine(1.0, 0.3)
            .unwrap();
        let mut out = Vec::new();
        for (b, dt) in [(Backend::Candle, DType::F64), (Backend::Fast, DType::F32)] {
            out.push(ops::with_backend(b, || {
                let vm = VarMap::new();
                let vb = VarBuilder::from_varmap(&vm, dt, &Device::Cpu);
                let bn = ops::BatchNorm2d::new(vb, 4).unwrap();
                let data = vm.data().lock().unwrap();
                data["weight"]
                    .set(&randn(&[4], 12).to_dtype(dt).unwrap())
                    .unwrap();
                data["bias"]
                    .set(&randn(&[4], 13).to_dtype(dt).unwrap())
                    .unwrap();
                data["running_mean"]
                    .set(&randn(&[4], 14).to_dtype(dt).unwrap())
                    .unwrap();
                data["running_var"]
                    .set(
                        &randn(&[4], 15)
                            .abs()
                            .unwrap()
                            .affine(1.0, 0.5)
                            .unwrap()
                            .to_dtype(dt)
                            .unwrap(),
                    )
                    .unwrap();
                let xv = Var::from_tensor(&x.to_dtype(dt).unwrap()).unwrap();
                let y = if relu {
                    bn.forward_relu_t(xv.as_tensor(), train).unwrap()
                } else {
                    bn.forward_t(xv.as_tensor(), train).unwrap()
                };
                let g = randn(y.dims(), 16).to_dtype(dt).unwrap();
                let gr = (&y * g).unwrap().sum_all().unwrap().backward().unwrap();
                vec![
                    y,
                    gr.get(&xv).unwrap().clone(),
                    gr.get(&data["weight"]).unwrap().clone(),
                    gr.get(&data["bias"]).unwrap().clone(),
                    bn.running_mean().clone(),
                ]
            }));
        }
        for (i, what) in ["y", "dx", "dw", "db", "running_mean"].iter().enumerate() {
            let e = max_rel_err(&out[1][i], &out[0][i]);
            assert!(
                e < 2e-5,
                "train {train} relu {relu} {what}: max rel err {e}"
            );
        }
        if relu {
            let zeros = out[1][0].flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert!(zeros.contains(&0.0) && zeros.iter().all(|&v| v >= 0.0));
        }
    }
}
