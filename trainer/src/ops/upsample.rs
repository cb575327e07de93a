//! Bilinear upsampling (and downsampling) with `align_corners = false`.

use candle_core::{Result, Tensor};

/// PyTorch's bilinear interpolation matrix `(out, n)` for `align_corners = false` and an output
/// size given (scale `n / out`): the source coordinate of output `i` is
/// `max((i + 0.5) * n / out - 0.5, 0)`, `i0 = floor(src)`, `i1 = min(i0 + 1, n - 1)`,
/// weights `1 - l` and `l` with `l = src - i0`.
pub(crate) fn bilinear_matrix(n: usize, out: usize) -> Vec<f64> {
    let mut m = vec![0f64; out * n];
    let scale = n as f64 / out as f64;
    for i in 0..out {
        let (i0, i1, l) = bilinear_tap(n, scale, i);
        m[i * n + i0] += 1.0 - l;
        m[i * n + i1] += l;
    }
    m
}

/// Source taps of output `i` (PyTorch's `area_pixel_compute_source_index`).
pub(crate) fn bilinear_tap(n: usize, scale: f64, i: usize) -> (usize, usize, f64) {
    let src = ((i as f64 + 0.5) * scale - 0.5).max(0.0);
    let i0 = (src as usize).min(n - 1);
    let i1 = if i0 + 1 < n { i0 + 1 } else { i0 };
    let l = if i1 == i0 { 0.0 } else { src - i0 as f64 };
    (i0, i1, l)
}

/// `M_h x X x M_w^T` for `x` `(n, c, h, w)`, `mh` `(oh, h)`, `mw` `(ow, w)`.
pub(crate) fn separable(x: &Tensor, mh: &Tensor, mw: &Tensor) -> Result<Tensor> {
    let y = x.broadcast_matmul(&mw.t()?)?; // (n, c, h, ow)
    mh.broadcast_matmul(&y) // (n, c, oh, ow)
}

/// Bilinear resize of `(n, c, h, w)` to `(n, c, out_h, out_w)`, `align_corners = false`, as
/// PyTorch's `F.interpolate(x, size=(out_h, out_w), mode="bilinear")`, including the clamping of
/// negative source coordinates. The gradient is exact (interpolation matrices).
pub fn upsample_bilinear(x: &Tensor, out_h: usize, out_w: usize) -> Result<Tensor> {
    let (_n, _c, h, w) = x.dims4()?;
    if out_h == 0 || out_w == 0 || h == 0 || w == 0 {
        candle_core::bail!(
            "upsample_bilinear: output {out_h}x{out_w} and input {:?} must be non-empty",
            x.dims()
        );
    }
    if super::use_fast(x.device()) {
        return super::cpu::upsample_bilinear(x, out_h, out_w);
    }
    upsample_composed(x, out_h, out_w)
}

/// The composed reference: interpolation matrices `M_h x X x M_w^T`.
pub(crate) fn upsample_composed(x: &Tensor, out_h: usize, out_w: usize) -> Result<Tensor> {
    let (_n, _c, h, w) = x.dims4()?;
    let mh =
        Tensor::from_vec(bilinear_matrix(h, out_h), (out_h, h), x.device())?.to_dtype(x.dtype())?;
    let mw =
        Tensor::from_vec(bilinear_matrix(w, out_w), (out_w, w), x.device())?.to_dtype(x.dtype())?;
    separable(x, &mh, &mw)
}
