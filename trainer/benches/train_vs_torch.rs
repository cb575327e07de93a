//! The candle side of `scripts/bench_train_vs_torch.sh`: one measurement per process (so that
//! the peak resident memory belongs to that measurement alone), printed as machine-readable
//! lines.
//!
//! ```text
//! cargo bench -p trainer --bench train_vs_torch -- MODE [--encoder resnet18|resnet34]
//!     [--batch 4] [--height 256] [--width 512] [--iters 3] [--backend fast|candle]
//! MODE: train   full train step (forward, masked BCE, backward, Adam) of trainer::pspnet
//!       eval    eval forward
//!       layers  per-layer forward / backward times and GFLOP/s of the network's convolutions
//!       matmul  the f32 matmul ceiling (2048^3 through candle's gemm)
//! ```
//!
//! Output: `time <what> <encoder> <median seconds>`, `peak_rss_mib <what> <encoder> <MiB>`,
//! `layer <name> fwd_ms <t> bwd_ms <t> fwd_gflops <g> bwd_gflops <g>`, `matmul_gflops <g>`.
//! Threads: set `RAYON_NUM_THREADS` (the script uses 2). The allocator is tuned with
//! [`trainer::ops::tune_allocator`] unless `NO_TUNE_ALLOCATOR` is set.

use candle_core::{DType, Device, ModuleT, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;
use trainer::loss::{masked_bce_with_logits, LossParams};
use trainer::ops::{self, Backend};
use trainer::optim::{Adam, AdamParams};
use trainer::pspnet::{Config, Encoder, PspNet};

struct Args {
    mode: String,
    encoder: Encoder,
    batch: usize,
    height: usize,
    width: usize,
    iters: usize,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        mode: String::new(),
        encoder: Encoder::Resnet18,
        batch: 4,
        height: 256,
        width: 512,
        iters: 3,
    };
    let mut it = std::env::args().skip(1).filter(|s| s != "--bench");
    while let Some(s) = it.next() {
        let mut val = || it.next().ok_or(format!("{s} needs a value"));
        match s.as_str() {
            "--encoder" => {
                let v = val()?;
                a.encoder = Encoder::parse(&v).ok_or(format!("unknown encoder {v}"))?
            }
            "--batch" => a.batch = val()?.parse().map_err(|e| format!("--batch: {e}"))?,
            "--height" => a.height = val()?.parse().map_err(|e| format!("--height: {e}"))?,
            "--width" => a.width = val()?.parse().map_err(|e| format!("--width: {e}"))?,
            "--iters" => a.iters = val()?.parse().map_err(|e| format!("--iters: {e}"))?,
            "--backend" => match val()?.as_str() {
                "fast" => ops::set_backend(Backend::Fast),
                "candle" => ops::set_backend(Backend::Candle),
                v => return Err(format!("unknown backend {v}")),
            },
            m if !m.starts_with('-') && a.mode.is_empty() => a.mode = m.to_string(),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if a.mode.is_empty() {
        return Err("usage: train_vs_torch train|eval|layers|matmul [options]".into());
    }
    Ok(a)
}

fn randn(shape: &[usize], seed: u64) -> candle_core::Result<Tensor> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n: usize = shape.iter().product();
    let v: Vec<f32> = (0..n).map(|_| rng.gen_range(-1.0f32..1.0)).collect();
    Tensor::from_vec(v, shape, &Device::Cpu)
}

/// Peak resident set size of this process (MiB), from `/proc/self/status` `VmHWM`.
fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn net_and_input(a: &Args) -> candle_core::Result<(VarMap, PspNet, Tensor, Tensor, Tensor)> {
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
    let cfg = Config {
        encoder: a.encoder,
        ..Config::default()
    };
    let net = PspNet::new(vb, &cfg, 7)?;
    let x = randn(&[a.batch, 3, a.height, a.width], 1)?;
    let u = randn(&[a.batch, 1, a.height, a.width], 2)?;
    let target = u.ge(0.0)?.to_dtype(DType::F32)?;
    // Sparse lidar-like mask: 5% of the pixels.
    let mask = u.abs()?.lt(0.05)?.to_dtype(DType::F32)?;
    Ok((vm, net, x, target, mask))
}

fn train(a: &Args) -> candle_core::Result<()> {
    let (vm, net, x, target, mask) = net_and_input(a)?;
    let params: Vec<(String, Var)> = {
        let data = vm.data().lock().unwrap();
        let mut v: Vec<_> = data
            .iter()
            .filter(|(n, _)| !ops::is_buffer(n))
            .map(|(n, v)| (n.clone(), v.clone()))
            .collect();
        v.sort_by(|p, q| p.0.cmp(&q.0));
        v
    };
    let mut adam = Adam::new(params, AdamParams::default())?;
    let lp = LossParams::default();
    let mut times = Vec::new();
    for i in 0..a.iters + 1 {
        let t0 = Instant::now();
        let logits = net.forward_t(&x, true)?;
        let loss = masked_bce_with_logits(&logits, &target, &mask, &lp)?;
        let grads = loss.backward()?;
        adam.step(&grads)?;
        let l = loss.to_scalar::<f32>()?;
        drop(grads);
        if i > 0 {
            times.push(t0.elapsed().as_secs_f64());
        }
        if !l.is_finite() {
            candle_core::bail!("loss is not finite at step {i}");
        }
    }
    let e = a.encoder.name();
    println!("time train_step {e} {:.4}", median(times));
    println!("peak_rss_mib train_step {e} {:.1}", peak_rss_mib());
    Ok(())
}

fn eval(a: &Args) -> candle_core::Result<()> {
    let (_vm, net, x, _, _) = net_and_input(a)?;
    let mut times = Vec::new();
    for i in 0..a.iters + 1 {
        let t0 = Instant::now();
        let y = net.forward_t(&x, false)?.detach();
        let _ = y.sum_all()?.to_scalar::<f32>()?;
        if i > 0 {
            times.push(t0.elapsed().as_secs_f64());
        }
    }
    let e = a.encoder.name();
    println!("time eval_forward {e} {:.4}", median(times));
    println!("peak_rss_mib eval_forward {e} {:.1}", peak_rss_mib());
    Ok(())
}

/// One convolution shape: (name, c_in, c_out, k, stride, pad, h_in, w_in, input needs grad).
type ConvShape = (
    &'static str,
    usize,
    usize,
    usize,
    usize,
    usize,
    usize,
    usize,
    bool,
);

/// The distinct convolutions of the PSPNet at the bench's input size.
fn conv_layers(a: &Args) -> Vec<ConvShape> {
    let (h, w) = (a.height, a.width);
    vec![
        ("stem_7x7s2", 3, 64, 7, 2, 3, h, w, false),
        ("layer1_3x3", 64, 64, 3, 1, 1, h / 4, w / 4, true),
        ("layer2_3x3s2", 64, 128, 3, 2, 1, h / 4, w / 4, true),
        ("layer2_down_1x1s2", 64, 128, 1, 2, 0, h / 4, w / 4, true),
        ("layer2_3x3", 128, 128, 3, 1, 1, h / 8, w / 8, true),
        ("decoder_1x1", 256, 512, 1, 1, 0, h / 8, w / 8, true),
        ("head_3x3", 512, 1, 3, 1, 1, h / 8, w / 8, true),
    ]
}

fn layers(a: &Args) -> candle_core::Result<()> {
    let n = a.batch;
    for (name, ci, co, k, s, p, h, w, needs) in conv_layers(a) {
        let x = randn(&[n, ci, h, w], 3)?;
        let x = if needs {
            Var::from_tensor(&x)?.as_tensor().clone()
        } else {
            x
        };
        let wt = Var::from_tensor(&(randn(&[co, ci, k, k], 4)? * 0.05)?)?;
        let oh = (h + 2 * p - k) / s + 1;
        let ow = (w + 2 * p - k) / s + 1;
        let g = randn(&[n, co, oh, ow], 5)?;
        let flops = 2.0 * (n * co * oh * ow * ci * k * k) as f64;
        let (mut tf, mut tb) = (Vec::new(), Vec::new());
        for i in 0..a.iters + 1 {
            let t0 = Instant::now();
            let y = ops::conv2d(&x, wt.as_tensor(), s, p, 1)?;
            let t1 = Instant::now();
            let grads = (y * &g)?.sum_all()?.backward()?;
            let t2 = Instant::now();
            drop(grads);
            if i > 0 {
                tf.push((t1 - t0).as_secs_f64());
                tb.push((t2 - t1).as_secs_f64());
            }
        }
        let (f, b) = (median(tf), median(tb));
        // backward = dW (+ dX when the input needs a gradient); the product with g and the sum
        // are included in the backward time (small next to the convolution).
        let bflops = flops * if needs { 2.0 } else { 1.0 };
        println!(
            "layer {name} fwd_ms {:.2} bwd_ms {:.2} fwd_gflops {:.1} bwd_gflops {:.1}",
            f * 1e3,
            b * 1e3,
            flops / f / 1e9,
            bflops / b / 1e9
        );
    }
    // Batch norm (train) forward + backward at layer1's shape.
    let x = Var::from_tensor(&randn(&[n, 64, a.height / 4, a.width / 4], 6)?)?;
    let vm = VarMap::new();
    let bn = ops::BatchNorm2d::new(VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu), 64)?;
    let g = randn(x.dims(), 7)?;
    let (mut tf, mut tb) = (Vec::new(), Vec::new());
    for i in 0..a.iters + 1 {
        let t0 = Instant::now();
        let y = bn.forward_t(x.as_tensor(), true)?;
        let t1 = Instant::now();
        let grads = (y * &g)?.sum_all()?.backward()?;
        let t2 = Instant::now();
        drop(grads);
        if i > 0 {
            tf.push((t1 - t0).as_secs_f64());
            tb.push((t2 - t1).as_secs_f64());
        }
    }
    println!(
        "layer bn_layer1 fwd_ms {:.2} bwd_ms {:.2} fwd_gflops 0 bwd_gflops 0",
        median(tf) * 1e3,
        median(tb) * 1e3
    );
    Ok(())
}

fn matmul(a: &Args) -> candle_core::Result<()> {
    let m = 2048;
    let x = randn(&[m, m], 1)?;
    let y = randn(&[m, m], 2)?;
    let mut t = Vec::new();
    for i in 0..a.iters + 1 {
        let t0 = Instant::now();
        let z = x.matmul(&y)?;
        drop(z);
        if i > 0 {
            t.push(t0.elapsed().as_secs_f64());
        }
    }
    println!(
        "matmul_gflops {:.1}",
        2.0 * (m * m * m) as f64 / median(t) / 1e9
    );
    Ok(())
}

fn main() {
    if std::env::var_os("NO_TUNE_ALLOCATOR").is_none() {
        ops::tune_allocator();
    }
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let r = match a.mode.as_str() {
        "train" => train(&a),
        "eval" => eval(&a),
        "layers" => layers(&a),
        "matmul" => matmul(&a),
        m => {
            eprintln!("unknown mode {m}");
            std::process::exit(2);
        }
    };
    if let Err(e) = r {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
