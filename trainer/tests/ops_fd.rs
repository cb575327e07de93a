//! Gradients of the layer ops against central finite differences.
//!
//! Composed backend in f64 (h = 1e-6) for every op, and the fast f32 kernels on the ops that are
//! linear in their input (conv, bilinear, adaptive pooling: the central difference is exact for
//! any step, so h = 0.5 avoids f32 cancellation) and piecewise linear (max pool, ReLU: inputs are
//! well separated from ties and kinks, h = 1e-2).

use candle_core::{DType, Device, ModuleT, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trainer::ops::{self, Backend};

fn randv(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect()
}

fn t(v: &[f64], shape: &[usize], dt: DType) -> Tensor {
    Tensor::from_slice(v, shape, &Device::Cpu)
        .unwrap()
        .to_dtype(dt)
        .unwrap()
}

/// Checks d/dinputs[k] of sum(f(inputs) * g) at a sample of indices, for every input k.
fn check(
    name: &str,
    dt: DType,
    h: f64,
    tol: f64,
    shapes: &[&[usize]],
    f: &dyn Fn(&[Tensor]) -> Tensor,
) {
    let vals: Vec<Vec<f64>> = shapes
        .iter()
        .enumerate()
        .map(|(k, s)| randv(s.iter().product(), 40 + k as u64))
        .collect();
    let vars: Vec<Var> = vals
        .iter()
        .zip(shapes)
        .map(|(v, s)| Var::from_tensor(&t(v, s, dt)).unwrap())
        .collect();
    let y = f(&vars
        .iter()
        .map(|v| v.as_tensor().clone())
        .collect::<Vec<_>>());
    let g = t(&randv(y.elem_count(), 99), y.dims(), dt);
    let loss = |ins: &[Tensor]| -> f64 {
        (f(ins) * &g)
            .unwrap()
            .sum_all()
            .unwrap()
            .to_dtype(DType::F64)
            .unwrap()
            .to_scalar::<f64>()
            .unwrap()
    };
    let grads = (&y * &g).unwrap().sum_all().unwrap().backward().unwrap();
    for (k, var) in vars.iter().enumerate() {
        let an: Vec<f64> = grads
            .get(var)
            .unwrap()
            .to_dtype(DType::F64)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        let n = vals[k].len();
        let mut rng = ChaCha8Rng::seed_from_u64(7 + k as u64);
        for _ in 0..12 {
            let i = rng.gen_range(0..n);
            let at = |d: f64| {
                let ins: Vec<Tensor> = vals
                    .iter()
                    .zip(shapes)
                    .enumerate()
                    .map(|(j, (v, s))| {
                        let mut v = v.clone();
                        if j == k {
                            v[i] += d;
                        }
                        t(&v, s, dt)
                    })
                    .collect();
                loss(&ins)
            };
            let num = (at(h) - at(-h)) / (2.0 * h);
            assert!(
                (num - an[i]).abs() <= tol * (1.0 + num.abs()),
                "{name} {dt:?}: d/input{k}[{i}] analytic {} numeric {num}",
                an[i]
            );
        }
    }
}

#[test]
fn composed_ops_match_finite_differences_f64() {
    ops::with_backend(Backend::Candle, || {
        let dt = DType::F64;
        check(
            "conv s2 p1",
            dt,
            1e-6,
            1e-6,
            &[&[2, 3, 9, 8], &[4, 3, 3, 3]],
            &|a| ops::conv2d(&a[0], &a[1], 2, 1, 1).unwrap(),
        );
        check(
            "conv d2",
            dt,
            1e-6,
            1e-6,
            &[&[1, 2, 9, 8], &[3, 2, 3, 3]],
            &|a| ops::conv2d(&a[0], &a[1], 1, 2, 2).unwrap(),
        );
        check("maxpool", dt, 1e-6, 1e-6, &[&[1, 2, 9, 7]], &|a| {
            ops::max_pool_3x3_s2_p1(&a[0]).unwrap()
        });
        check("bilinear", dt, 1e-6, 1e-6, &[&[1, 2, 4, 5]], &|a| {
            ops::upsample_bilinear(&a[0], 9, 7).unwrap()
        });
        check("adaptive 3", dt, 1e-6, 1e-6, &[&[1, 2, 7, 8]], &|a| {
            ops::adaptive_avg_pool(&a[0], 3).unwrap()
        });
        check("relu", dt, 1e-6, 1e-6, &[&[50]], &|a| {
            ops::relu(&a[0]).unwrap()
        });
        // Batch norm (train mode) w.r.t. x, weight, bias: a fresh layer per call, so every
        // evaluation uses batch statistics of its own input.
        check(
            "batch norm",
            dt,
            1e-6,
            1e-5,
            &[&[2, 3, 4, 3], &[3], &[3]],
            &|a| {
                let vm = VarMap::new();
                let bn = ops::BatchNorm2d::new(VarBuilder::from_varmap(&vm, dt, &Device::Cpu), 3)
                    .unwrap();
                // Scale x by the given weight and shift by bias around the normalisation:
                // d/dweight and d/dbias then exercise the affine part through the inputs.
                let c = (3, 1, 1);
                let y = bn.forward_t(&a[0], true).unwrap();
                y.broadcast_mul(&a[1].reshape(c).unwrap())
                    .unwrap()
                    .broadcast_add(&a[2].reshape(c).unwrap())
                    .unwrap()
            },
        );
    });
}

#[test]
fn fast_kernels_match_finite_differences_f32() {
    ops::with_backend(Backend::Fast, || {
        let dt = DType::F32;
        check(
            "fast conv s2 p3 k7",
            dt,
            0.5,
            2e-3,
            &[&[2, 3, 13, 11], &[4, 3, 7, 7]],
            &|a| ops::conv2d(&a[0], &a[1], 2, 3, 1).unwrap(),
        );
        check(
            "fast conv d2",
            dt,
            0.5,
            2e-3,
            &[&[2, 4, 9, 8], &[3, 4, 3, 3]],
            &|a| ops::conv2d(&a[0], &a[1], 1, 2, 2).unwrap(),
        );
        check(
            "fast conv 1x1",
            dt,
            0.5,
            2e-3,
            &[&[2, 4, 5, 6], &[3, 4, 1, 1]],
            &|a| ops::conv2d(&a[0], &a[1], 1, 0, 1).unwrap(),
        );
        check("fast bilinear", dt, 0.5, 2e-3, &[&[2, 2, 4, 5]], &|a| {
            ops::upsample_bilinear(&a[0], 11, 13).unwrap()
        });
        check("fast adaptive 6", dt, 0.5, 2e-3, &[&[1, 2, 7, 10]], &|a| {
            ops::adaptive_avg_pool(&a[0], 6).unwrap()
        });
    });
}

#[test]
fn fast_piecewise_linear_ops_match_finite_differences_f32() {
    // Inputs on a coarse lattice (multiples of 1/16, distinct, away from 0) so that a step of
    // 1e-2 crosses no tie or kink.
    ops::with_backend(Backend::Fast, || {
        let n = 2 * 9 * 7;
        let mut v: Vec<f64> = (0..n)
            .map(|i| ((i * 37) % n) as f64 / 16.0 - 4.03)
            .collect();
        v.rotate_left(5);
        let x = Var::from_tensor(&t(&v, &[1, 2, 9, 7], DType::F32)).unwrap();
        for (name, f) in [
            (
                "fast maxpool",
                ops::max_pool_3x3_s2_p1 as fn(&Tensor) -> candle_core::Result<Tensor>,
            ),
            ("fast relu", ops::relu),
        ] {
            let y = f(x.as_tensor()).unwrap();
            let g = t(&randv(y.elem_count(), 3), y.dims(), DType::F32);
            let an: Vec<f32> = (&y * &g)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap()
                .get(&x)
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1()
                .unwrap();
            for i in 0..n {
                let at = |d: f64| {
                    let mut w = v.clone();
                    w[i] += d;
                    (f(&t(&w, &[1, 2, 9, 7], DType::F32)).unwrap() * &g)
                        .unwrap()
                        .sum_all()
                        .unwrap()
                        .to_scalar::<f32>()
                        .unwrap() as f64
                };
                let num = (at(1e-2) - at(-1e-2)) / 2e-2;
                assert!(
                    (num - an[i] as f64).abs() < 1e-3,
                    "{name}[{i}]: analytic {} numeric {num}",
                    an[i]
                );
            }
        }
    });
}
