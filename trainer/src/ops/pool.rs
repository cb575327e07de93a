//! Max pooling 3x3 / stride 2 / padding 1 (the ResNet stem) and adaptive average pooling
//! (the pyramid bins).

use candle_core::{DType, Result, Tensor};

/// Output size of a 3x3 stride-2 padding-1 window along a side of length `n`.
pub(crate) fn pool_out(n: usize) -> usize {
    (n + 2 - 3) / 2 + 1
}

/// Max pooling with a 3x3 window, stride 2, padding 1 (padding never wins, as PyTorch's
/// `-inf` padding). The gradient goes to the first maximum of each window in row-major window
/// order, as PyTorch's `max_pool2d` backward.
pub fn max_pool_3x3_s2_p1(x: &Tensor) -> Result<Tensor> {
    let (_n, _c, h, w) = x.dims4()?;
    if h == 0 || w == 0 {
        candle_core::bail!("max_pool_3x3_s2_p1: empty input {:?}", x.dims());
    }
    if super::use_fast(x.device()) {
        return super::cpu::max_pool(x);
    }
    max_pool_composed(x)
}

/// The composed reference: the nine shifted, stride-2 views of the `-inf`-padded input; each
/// output takes the first view that equals the window maximum (`where_cond`, so the gradient
/// reaches that element only).
pub(crate) fn max_pool_composed(x: &Tensor) -> Result<Tensor> {
    let (n, c, h, w) = x.dims4()?;
    let (oh, ow) = (pool_out(h), pool_out(w));
    // Pad to (2*oh + 2) x (2*ow + 2) so that every shift ky in 0..3 has 2*oh rows left.
    let (ph, pw) = (2 * oh + 2, 2 * ow + 2);
    let neg = |rows: usize, cols: usize| {
        Tensor::full(f32::NEG_INFINITY, (n, c, rows, cols), x.device())?.to_dtype(x.dtype())
    };
    let xp = Tensor::cat(&[&neg(h, 1)?, x, &neg(h, pw - w - 1)?], 3)?;
    let xp = Tensor::cat(&[&neg(1, pw)?, &xp, &neg(ph - h - 1, pw)?], 2)?;
    let mut views = Vec::with_capacity(9);
    for ky in 0..3 {
        let rows = xp
            .narrow(2, ky, 2 * oh)?
            .reshape((n, c, oh, 2, pw))?
            .narrow(3, 0, 1)?
            .squeeze(3)?;
        for kx in 0..3 {
            let v = rows
                .narrow(3, kx, 2 * ow)?
                .reshape((n, c, oh, ow, 2))?
                .narrow(4, 0, 1)?
                .squeeze(4)?
                .contiguous()?;
            views.push(v);
        }
    }
    let mut m = views[0].detach();
    for v in &views[1..] {
        m = m.maximum(&v.detach())?;
    }
    let zeros = m.zeros_like()?;
    let mut taken = zeros.to_dtype(DType::U8)?;
    let mut out = zeros.clone();
    for v in &views {
        let hit = v.detach().eq(&m)?;
        // first hit only: hit & !taken
        let sel = hit.to_dtype(DType::F32)?.gt(&taken.to_dtype(DType::F32)?)?;
        out = (out + sel.where_cond(v, &zeros)?)?;
        taken = taken.maximum(&hit)?;
    }
    Ok(out)
}

/// PyTorch's adaptive-average-pooling matrix `(out, n)`: row `i` averages input indices
/// `floor(i*n/out) .. ceil((i+1)*n/out)`.
pub(crate) fn adaptive_matrix(n: usize, out: usize) -> Vec<f64> {
    let mut m = vec![0f64; out * n];
    for i in 0..out {
        let (s, e) = adaptive_bin(n, out, i);
        let inv = 1.0 / (e - s) as f64;
        for j in s..e {
            m[i * n + j] = inv;
        }
    }
    m
}

/// Bin `i` of `out` over `n` inputs: `[floor(i*n/out), ceil((i+1)*n/out))`.
pub(crate) fn adaptive_bin(n: usize, out: usize, i: usize) -> (usize, usize) {
    (i * n / out, ((i + 1) * n).div_ceil(out))
}

/// Adaptive average pooling of `(n, c, h, w)` to `(n, c, out, out)` with PyTorch's bin rule
/// (bin `i` covers `[floor(i*H/out), ceil((i+1)*H/out))`, bins may overlap), computed as
/// `P_h x X x P_w^T` with averaging matrices so that the gradient is exact.
pub fn adaptive_avg_pool(x: &Tensor, out: usize) -> Result<Tensor> {
    let (_n, _c, h, w) = x.dims4()?;
    if out == 0 || h == 0 || w == 0 {
        candle_core::bail!(
            "adaptive_avg_pool: output size {out} and input {:?} must be non-empty",
            x.dims()
        );
    }
    if super::use_fast(x.device()) {
        return super::cpu::adaptive_avg_pool(x, out, out);
    }
    let ph =
        Tensor::from_vec(adaptive_matrix(h, out), (out, h), x.device())?.to_dtype(x.dtype())?;
    let pw =
        Tensor::from_vec(adaptive_matrix(w, out), (out, w), x.device())?.to_dtype(x.dtype())?;
    super::upsample::separable(x, &ph, &pw)
}
