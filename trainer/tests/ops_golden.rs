//! Layer ops against PyTorch golden values (forward and gradients), with both backends.
//!
//! The values in `ops_data/golden.rs` were generated once by `scripts/ops_golden.py` (PyTorch
//! 2.15 CPU, float64; the script is the comment of record and is reproduced in short here):
//!
//! ```python
//! fill(shape, a, s)[i] = sin(0.37 * i + a) * s        # every input, row-major
//! g[i] = cos(0.23 * i + 0.5)                          # loss = sum(y * g)
//! conv A: F.conv2d(fill((2,3,7,6)), fill((4,3,3,3), 0.7, 0.5), stride=2, padding=1)
//! conv B: same with stride=1, padding=2, dilation=2
//! bn: nn.BatchNorm2d(3), weight [1, .5, -2], bias [0, .3, -.1], train mode,
//!     x = fill((2,3,4,5)) * 2 + 0.5; also running_mean / running_var after the step
//! max pool: F.max_pool2d(fill((1,2,7,6), 0.3), 3, 2, 1)
//! bilinear: F.interpolate(fill((1,2,3,5), 0.2), size=(7,12)), and (1,2,5,4) -> (3,3),
//!     mode="bilinear", align_corners=False
//! adaptive: F.adaptive_avg_pool2d(fill((1,2,7,10), 0.4), o) for o in 1, 2, 3, 6
//! ```

#[rustfmt::skip]
#[path = "ops_data/golden.rs"]
#[allow(clippy::excessive_precision, clippy::approx_constant)]
mod golden;

use candle_core::{DType, Device, Module, ModuleT, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use golden::*;
use trainer::ops::{self, Backend};

const BACKENDS: [Backend; 2] = [Backend::Candle, Backend::Fast];

fn fill(shape: &[usize], a: f64, s: f64, dtype: DType) -> Tensor {
    let n: usize = shape.iter().product();
    let v: Vec<f64> = (0..n).map(|i| (0.37 * i as f64 + a).sin() * s).collect();
    Tensor::from_vec(v, shape, &Device::Cpu)
        .unwrap()
        .to_dtype(dtype)
        .unwrap()
}

fn gmat(shape: &[usize], dtype: DType) -> Tensor {
    let n: usize = shape.iter().product();
    let v: Vec<f64> = (0..n).map(|i| (0.23 * i as f64 + 0.5).cos()).collect();
    Tensor::from_vec(v, shape, &Device::Cpu)
        .unwrap()
        .to_dtype(dtype)
        .unwrap()
}

fn assert_close(what: &str, got: &Tensor, want: &[f64], tol: f64) {
    let got: Vec<f64> = got
        .to_dtype(DType::F64)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol * (1.0 + w.abs()),
            "{what}[{i}]: got {g}, want {w}"
        );
    }
}

fn tol(dtype: DType) -> f64 {
    if dtype == DType::F64 {
        1e-7
    } else {
        2e-5
    }
}

fn each(f: impl Fn(Backend, DType)) {
    for b in BACKENDS {
        for dt in [DType::F32, DType::F64] {
            ops::with_backend(b, || f(b, dt));
        }
    }
}

fn conv_case(stride: usize, padding: usize, dilation: usize, y: &[f64], dx: &[f64], dw: &[f64]) {
    each(|b, dt| {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, dt, &Device::Cpu);
        let conv = ops::Conv2d::new(vb, 3, 4, 3, stride, padding, dilation, false).unwrap();
        let w = fill(&[4, 3, 3, 3], 0.7, 0.5, dt);
        vm.data().lock().unwrap()["weight"].set(&w).unwrap();
        let x = Var::from_tensor(&fill(&[2, 3, 7, 6], 0.1, 1.0, dt)).unwrap();
        let out = conv.forward(x.as_tensor()).unwrap();
        let tag = format!("conv s{stride} p{padding} d{dilation} {b:?} {dt:?}");
        assert_close(&format!("{tag} y"), &out, y, tol(dt));
        let loss = (out.clone() * gmat(out.dims(), dt))
            .unwrap()
            .sum_all()
            .unwrap();
        let grads = loss.backward().unwrap();
        assert_close(&format!("{tag} dx"), grads.get(&x).unwrap(), dx, tol(dt));
        let wv = vm.data().lock().unwrap()["weight"].clone();
        assert_close(&format!("{tag} dw"), grads.get(&wv).unwrap(), dw, tol(dt));
    });
}

#[test]
fn conv2d_stride2_pad1_matches_pytorch() {
    conv_case(2, 1, 1, &CONV_A_Y, &CONV_A_DX, &CONV_A_DW);
}

#[test]
fn conv2d_dilation2_pad2_matches_pytorch() {
    conv_case(1, 2, 2, &CONV_B_Y, &CONV_B_DX, &CONV_B_DW);
}

#[test]
fn batch_norm_train_matches_pytorch_incl_running_stats() {
    each(|b, dt| {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, dt, &Device::Cpu);
        let bn = ops::BatchNorm2d::new(vb, 3).unwrap();
        {
            let data = vm.data().lock().unwrap();
            let t = |v: &[f64]| Tensor::new(v, &Device::Cpu).unwrap().to_dtype(dt).unwrap();
            data["weight"].set(&t(&[1.0, 0.5, -2.0])).unwrap();
            data["bias"].set(&t(&[0.0, 0.3, -0.1])).unwrap();
        }
        let x0 = ((fill(&[2, 3, 4, 5], 0.1, 1.0, dt) * 2.0).unwrap() + 0.5).unwrap();
        let x = Var::from_tensor(&x0).unwrap();
        let out = bn.forward_t(x.as_tensor(), true).unwrap();
        let tag = format!("bn {b:?} {dt:?}");
        assert_close(&format!("{tag} y"), &out, &BN_Y, tol(dt));
        let loss = (out.clone() * gmat(out.dims(), dt))
            .unwrap()
            .sum_all()
            .unwrap();
        let grads = loss.backward().unwrap();
        assert_close(
            &format!("{tag} dx"),
            grads.get(&x).unwrap(),
            &BN_DX,
            tol(dt),
        );
        let data = vm.data().lock().unwrap();
        assert_close(
            &format!("{tag} dw"),
            grads.get(&data["weight"]).unwrap(),
            &BN_DW,
            tol(dt),
        );
        assert_close(
            &format!("{tag} db"),
            grads.get(&data["bias"]).unwrap(),
            &BN_DB,
            tol(dt),
        );
        assert_close(&format!("{tag} rm"), bn.running_mean(), &BN_RM, tol(dt));
        assert_close(&format!("{tag} rv"), bn.running_var(), &BN_RV, tol(dt));
        assert!(
            grads.get(&data["running_mean"]).is_none(),
            "{tag}: running mean got a gradient"
        );
    });
}

#[test]
fn max_pool_matches_pytorch() {
    each(|b, dt| {
        let x = Var::from_tensor(&fill(&[1, 2, 7, 6], 0.3, 1.0, dt)).unwrap();
        let out = ops::max_pool_3x3_s2_p1(x.as_tensor()).unwrap();
        assert_eq!(out.dims(), &[1, 2, 4, 3]);
        let tag = format!("maxpool {b:?} {dt:?}");
        assert_close(&format!("{tag} y"), &out, &MP_Y, tol(dt));
        let loss = (out.clone() * gmat(out.dims(), dt))
            .unwrap()
            .sum_all()
            .unwrap();
        let grads = loss.backward().unwrap();
        assert_close(
            &format!("{tag} dx"),
            grads.get(&x).unwrap(),
            &MP_DX,
            tol(dt),
        );
    });
}

fn bilinear_case(ins: [usize; 2], outs: [usize; 2], y: &[f64], dx: &[f64]) {
    each(|b, dt| {
        let x = Var::from_tensor(&fill(&[1, 2, ins[0], ins[1]], 0.2, 1.0, dt)).unwrap();
        let out = ops::upsample_bilinear(x.as_tensor(), outs[0], outs[1]).unwrap();
        assert_eq!(out.dims(), &[1, 2, outs[0], outs[1]]);
        let tag = format!("bilinear {ins:?}->{outs:?} {b:?} {dt:?}");
        assert_close(&format!("{tag} y"), &out, y, tol(dt));
        let loss = (out.clone() * gmat(out.dims(), dt))
            .unwrap()
            .sum_all()
            .unwrap();
        let grads = loss.backward().unwrap();
        assert_close(&format!("{tag} dx"), grads.get(&x).unwrap(), dx, tol(dt));
    });
}

#[test]
fn bilinear_upsampling_matches_pytorch() {
    bilinear_case([3, 5], [7, 12], &BI_UP_Y, &BI_UP_DX);
}

#[test]
fn bilinear_downsampling_matches_pytorch() {
    bilinear_case([5, 4], [3, 3], &BI_DOWN_Y, &BI_DOWN_DX);
}

#[test]
fn adaptive_avg_pool_bins_match_pytorch() {
    let cases: [(usize, &[f64], &[f64]); 4] = [
        (1, &AP1_Y, &AP1_DX),
        (2, &AP2_Y, &AP2_DX),
        (3, &AP3_Y, &AP3_DX),
        (6, &AP6_Y, &AP6_DX),
    ];
    for (o, y, dx) in cases {
        each(|b, dt| {
            let x = Var::from_tensor(&fill(&[1, 2, 7, 10], 0.4, 1.0, dt)).unwrap();
            let out = ops::adaptive_avg_pool(x.as_tensor(), o).unwrap();
            assert_eq!(out.dims(), &[1, 2, o, o]);
            let tag = format!("adaptive {o} {b:?} {dt:?}");
            assert_close(&format!("{tag} y"), &out, y, tol(dt));
            let loss = (out.clone() * gmat(out.dims(), dt))
                .unwrap()
                .sum_all()
                .unwrap();
            let grads = loss.backward().unwrap();
            assert_close(&format!("{tag} dx"), grads.get(&x).unwrap(), dx, tol(dt));
        });
    }
}
