//! Edge cases of the layer ops: batch norm with one value per channel, buffer names, the ReLU
//! gradient at zero, max-pool ties, and bad input returning errors.

use candle_core::{DType, Device, Module, ModuleT, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use trainer::ops::{self, Backend};

#[test]
fn batch_norm_single_value_per_channel_keeps_running_stats_finite() {
    for b in [Backend::Candle, Backend::Fast] {
        ops::with_backend(b, || {
            let vm = VarMap::new();
            let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
            let bn = ops::BatchNorm2d::new(vb, 2).unwrap();
            // (1, 2, 1, 1): the pyramid's 1x1 bin at batch size 1.
            let x = Var::from_tensor(
                &Tensor::new(&[3.0f32, -1.0], &Device::Cpu)
                    .unwrap()
                    .reshape((1, 2, 1, 1))
                    .unwrap(),
            )
            .unwrap();
            let y = bn.forward_t(x.as_tensor(), true).unwrap();
            // Normalised with the (initial) running stats 0 / 1: y = x / sqrt(1 + 1e-5).
            let y: Vec<f32> = y.flatten_all().unwrap().to_vec1().unwrap();
            let s = 1.0 / (1.0f32 + 1e-5).sqrt();
            assert!(
                (y[0] - 3.0 * s).abs() < 1e-6 && (y[1] + s).abs() < 1e-6,
                "{b:?}: {y:?}"
            );
            let rm: Vec<f32> = bn.running_mean().to_vec1().unwrap();
            let rv: Vec<f32> = bn.running_var().to_vec1().unwrap();
            assert_eq!(rm, vec![0.0, 0.0], "{b:?}");
            assert_eq!(rv, vec![1.0, 1.0], "{b:?}");
            let g = bn
                .forward_t(x.as_tensor(), true)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            let dx: Vec<f32> = g.get(&x).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            assert!(
                dx.iter().all(|v| v.is_finite() && (v - s).abs() < 1e-6),
                "{b:?}: {dx:?}"
            );
        });
    }
}

#[test]
fn buffers_are_running_stats_only() {
    assert!(ops::is_buffer("layer1.0.bn1.running_mean"));
    assert!(ops::is_buffer("bn1.running_var"));
    assert!(ops::is_buffer("bn1.num_batches_tracked"));
    assert!(ops::is_buffer("running_var"));
    assert!(!ops::is_buffer("bn1.weight"));
    assert!(!ops::is_buffer("bn1.bias"));
    assert!(!ops::is_buffer("conv1.weight"));
    assert!(!ops::is_buffer("head.running_mean_proj.weight"));
}

#[test]
fn relu_gradient_is_zero_at_zero_like_pytorch() {
    for b in [Backend::Candle, Backend::Fast] {
        ops::with_backend(b, || {
            let x = Var::new(&[-1.0f32, 0.0, 2.0], &Device::Cpu).unwrap();
            let y = ops::relu(x.as_tensor()).unwrap();
            assert_eq!(y.to_vec1::<f32>().unwrap(), vec![0.0, 0.0, 2.0]);
            let g = y.sum_all().unwrap().backward().unwrap();
            assert_eq!(
                g.get(&x).unwrap().to_vec1::<f32>().unwrap(),
                vec![0.0, 0.0, 1.0],
                "{b:?}"
            );
        });
    }
}

#[test]
fn max_pool_tie_sends_the_gradient_to_the_first_maximum() {
    // All zeros (as after a ReLU): PyTorch's max_pool2d backward gives each window's gradient to
    // its first element in row-major order: for a 4x4 input with 3x3/s2/p1 windows the outputs
    // (0,0),(0,1),(1,0),(1,1) pick inputs (0,0),(0,1),(1,0),(1,1) (the window starts at -1,
    // padding is -inf, so the first real element is at the window's row/col max(0, 2i-1)).
    for b in [Backend::Candle, Backend::Fast] {
        ops::with_backend(b, || {
            let x = Var::zeros((1, 1, 4, 4), DType::F32, &Device::Cpu).unwrap();
            let y = ops::max_pool_3x3_s2_p1(x.as_tensor()).unwrap();
            assert_eq!(y.dims(), &[1, 1, 2, 2]);
            let g = y.sum_all().unwrap().backward().unwrap();
            let dx: Vec<f32> = g.get(&x).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            let mut want = vec![0.0f32; 16];
            for (r, c) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                want[r * 4 + c] = 1.0;
            }
            assert_eq!(dx, want, "{b:?}");
        });
    }
}

#[test]
fn bad_shapes_are_errors_not_panics() {
    let dev = Device::Cpu;
    let x = Tensor::zeros((1, 3, 4, 4), DType::F32, &dev).unwrap();
    let w = Tensor::zeros((2, 4, 3, 3), DType::F32, &dev).unwrap();
    for b in [Backend::Candle, Backend::Fast] {
        ops::with_backend(b, || {
            assert!(ops::conv2d(&x, &w, 1, 1, 1).is_err());
            let w9 = Tensor::zeros((2, 3, 9, 9), DType::F32, &dev).unwrap();
            assert!(ops::conv2d(&x, &w9, 1, 0, 1).is_err());
            assert!(ops::upsample_bilinear(&x, 0, 4).is_err());
            assert!(ops::adaptive_avg_pool(&x, 0).is_err());
            let x3 = Tensor::zeros((3, 4, 4), DType::F32, &dev).unwrap();
            assert!(ops::max_pool_3x3_s2_p1(&x3).is_err());
        });
    }
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
    let bn = ops::BatchNorm2d::new(vb, 2).unwrap();
    assert!(bn.forward_t(&x, true).is_err());
}

#[test]
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn allocator_tuning_is_accepted_by_glibc() {
    // mallopt returns 1 per accepted setting; 32 MiB is glibc's largest mmap threshold.
    assert!(ops::tune_allocator());
    // Allocation above and below the threshold still works afterwards.
    for n in [1usize << 10, 16 << 20, 40 << 20] {
        let v = vec![1u8; n];
        assert_eq!(v.iter().map(|&b| b as usize).sum::<usize>(), n);
    }
}

#[test]
fn conv_folded_with_eval_batch_norm_matches_conv_then_batch_norm() {
    let dev = Device::Cpu;
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, &dev);
    let conv = ops::Conv2d::new(vb.pp("c"), 3, 4, 3, 2, 1, 1, true).unwrap();
    let bn = ops::BatchNorm2d::new(vb.pp("bn"), 4).unwrap();
    {
        let data = vm.data().lock().unwrap();
        let t = |v: &[f32]| Tensor::new(v, &dev).unwrap();
        data["bn.weight"].set(&t(&[1.5, -0.5, 2.0, 0.25])).unwrap();
        data["bn.bias"].set(&t(&[0.1, 0.2, -0.3, 0.0])).unwrap();
        data["bn.running_mean"]
            .set(&t(&[0.5, -1.0, 0.0, 2.0]))
            .unwrap();
        data["bn.running_var"]
            .set(&t(&[0.5, 2.0, 1.0, 4.0]))
            .unwrap();
    }
    let x = Tensor::arange(0f32, 2.0 * 3.0 * 7.0 * 6.0, &dev)
        .unwrap()
        .reshape((2, 3, 7, 6))
        .unwrap()
        .affine(0.01, -1.0)
        .unwrap();
    let want = bn.forward_t(&conv.forward(&x).unwrap(), false).unwrap();
    let got = conv.fold_batch_norm(&bn).unwrap().forward(&x).unwrap();
    let d = (want - got)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!(d < 1e-5, "max difference {d}");
    let bn3 = ops::BatchNorm2d::new(vb.pp("bn3"), 3).unwrap();
    assert!(conv.fold_batch_norm(&bn3).is_err());
}
