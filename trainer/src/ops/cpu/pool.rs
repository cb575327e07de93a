//! Max pooling 3x3/s2/p1, adaptive average pooling and ReLU as CPU custom ops (f32, NCHW),
//! threaded over `(image, channel)` planes.

use super::{slice_of, tensor_from, with_data};
use crate::ops::pool::{adaptive_bin, pool_out};
use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

/// Index (within the plane) of the first maximum of the 3x3 window of output `(oy, ox)`.
#[inline]
fn argmax3(p: &[f32], h: usize, w: usize, oy: usize, ox: usize) -> usize {
    let (y0, x0) = ((2 * oy).saturating_sub(1), (2 * ox).saturating_sub(1));
    let (y1, x1) = ((2 * oy + 2).min(h), (2 * ox + 2).min(w));
    let mut best = y0 * w + x0;
    let mut bv = p[best];
    for iy in y0..y1 {
        for ix in x0..x1 {
            let v = p[iy * w + ix];
            // strict `>`: the first maximum in row-major order wins, as PyTorch; NaN propagates
            if v > bv || (v.is_nan() && !bv.is_nan()) {
                bv = v;
                best = iy * w + ix;
            }
        }
    }
    best
}

struct MaxPoolOp;

impl CustomOp1 for MaxPoolOp {
    fn name(&self) -> &'static str {
        "ops-max-pool-3x3-s2-p1"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        super::par(|| {
            let x = slice_of(s, l)?;
            let (n, c, h, w) = l.shape().dims4()?;
            let (oh, ow) = (pool_out(h), pool_out(w));
            let mut y = super::zeros(n * c * oh * ow);
            y.par_chunks_mut(oh * ow).enumerate().for_each(|(pl, yp)| {
                let p = &x[pl * h * w..(pl + 1) * h * w];
                for oy in 0..oh {
                    for ox in 0..ow {
                        yp[oy * ow + ox] = p[argmax3(p, h, w, oy, ox)];
                    }
                }
            });
            Ok((CpuStorage::F32(y), Shape::from((n, c, oh, ow))))
        })
    }

    fn bwd(&self, x: &Tensor, _y: &Tensor, gy: &Tensor) -> Result<Option<Tensor>> {
        super::par(|| {
            let (n, c, h, w) = x.dims4()?;
            let (oh, ow) = (pool_out(h), pool_out(w));
            let dx = with_data(x, |xd| {
                with_data(gy, |gd| {
                    let mut dx = super::zeros(n * c * h * w);
                    dx.par_chunks_mut(h * w).enumerate().for_each(|(pl, dp)| {
                        let p = &xd[pl * h * w..(pl + 1) * h * w];
                        let g = &gd[pl * oh * ow..(pl + 1) * oh * ow];
                        for oy in 0..oh {
                            for ox in 0..ow {
                                dp[argmax3(p, h, w, oy, ox)] += g[oy * ow + ox];
                            }
                        }
                    });
                    Ok(dx)
                })
            })?;
            Ok(Some(tensor_from(dx, x.shape())?))
        })
    }
}

/// Fast 3x3/s2/p1 max pooling (f32 CPU; other dtypes take the composed path).
pub(crate) fn max_pool(x: &Tensor) -> Result<Tensor> {
    if !super::is_f32(x) {
        return crate::ops::pool::max_pool_composed(x);
    }
    x.contiguous()?.apply_op1(MaxPoolOp)
}

struct AdaptiveOp {
    oh: usize,
    ow: usize,
}

impl CustomOp1 for AdaptiveOp {
    fn name(&self) -> &'static str {
        "ops-adaptive-avg-pool"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        super::par(|| {
            let x = slice_of(s, l)?;
            let (n, c, h, w) = l.shape().dims4()?;
            let (oh, ow) = (self.oh, self.ow);
            let mut y = super::zeros(n * c * oh * ow);
            y.par_chunks_mut(oh * ow).enumerate().for_each(|(pl, yp)| {
                let p = &x[pl * h * w..(pl + 1) * h * w];
                for i in 0..oh {
                    let (y0, y1) = adaptive_bin(h, oh, i);
                    for j in 0..ow {
                        let (x0, x1) = adaptive_bin(w, ow, j);
                        let mut s = 0f32;
                        for iy in y0..y1 {
                            s += p[iy * w + x0..iy * w + x1].iter().sum::<f32>();
                        }
                        yp[i * ow + j] = s / ((y1 - y0) * (x1 - x0)) as f32;
                    }
                }
            });
            Ok((CpuStorage::F32(y), Shape::from((n, c, oh, ow))))
        })
    }

    fn bwd(&self, x: &Tensor, _y: &Tensor, gy: &Tensor) -> Result<Option<Tensor>> {
        super::par(|| {
            let (n, c, h, w) = x.dims4()?;
            let (oh, ow) = (self.oh, self.ow);
            let dx = with_data(gy, |gd| {
                let mut dx = super::zeros(n * c * h * w);
                dx.par_chunks_mut(h * w).enumerate().for_each(|(pl, dp)| {
                    let g = &gd[pl * oh * ow..(pl + 1) * oh * ow];
                    for i in 0..oh {
                        let (y0, y1) = adaptive_bin(h, oh, i);
                        for j in 0..ow {
                            let (x0, x1) = adaptive_bin(w, ow, j);
                            let v = g[i * ow + j] / ((y1 - y0) * (x1 - x0)) as f32;
                            for iy in y0..y1 {
                                for d in &mut dp[iy * w + x0..iy * w + x1] {
                                    *d += v;
                                }
                            }
                        }
                    }
                });
                Ok(dx)
            })?;
            Ok(Some(tensor_from(dx, x.shape())?))
        })
    }
}

/// Fast adaptive average pooling to `(oh, ow)` (f32 CPU; other dtypes composed).
pub(crate) fn adaptive_avg_pool(x: &Tensor, oh: usize, ow: usize) -> Result<Tensor> {
    if !super::is_f32(x) {
        return composed_adaptive(x, oh, ow);
    }
    x.contiguous()?.apply_op1(AdaptiveOp { oh, ow })
}

fn composed_adaptive(x: &Tensor, oh: usize, ow: usize) -> Result<Tensor> {
    let (_n, _c, h, w) = x.dims4()?;
    let ph = Tensor::from_vec(
        crate::ops::pool::adaptive_matrix(h, oh),
        (oh, h),
        x.device(),
    )?
    .to_dtype(x.dtype())?;
    let pw = Tensor::from_vec(
        crate::ops::pool::adaptive_matrix(w, ow),
        (ow, w),
        x.device(),
    )?
    .to_dtype(x.dtype())?;
    crate::ops::upsample::separable(x, &ph, &pw)
}

struct ReluOp;

impl CustomOp1 for ReluOp {
    fn name(&self) -> &'static str {
        "ops-relu"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        super::par(|| {
            let x = slice_of(s, l)?;
            let mut y = super::zeros(x.len());
            y.par_chunks_mut(1 << 16)
                .zip(x.par_chunks(1 << 16))
                .for_each(|(o, i)| {
                    for (o, &v) in o.iter_mut().zip(i) {
                        *o = if v > 0.0 { v } else { 0.0 };
                    }
                });
            Ok((CpuStorage::F32(y), l.shape().clone()))
        })
    }

    fn bwd(&self, x: &Tensor, y: &Tensor, gy: &Tensor) -> Result<Option<Tensor>> {
        super::par(|| {
            // y > 0 exactly where x > 0, so the output decides the mask (PyTorch: 0 at x == 0).
            let dx = with_data(y, |yd| {
                with_data(gy, |gd| {
                    let mut dx = super::zeros(yd.len());
                    dx.par_chunks_mut(1 << 16)
                        .zip(yd.par_chunks(1 << 16).zip(gd.par_chunks(1 << 16)))
                        .for_each(|(o, (yv, gv))| {
                            for ((o, &y), &g) in o.iter_mut().zip(yv).zip(gv) {
                                *o = if y > 0.0 { g } else { 0.0 };
                            }
                        });
                    Ok(dx)
                })
            })?;
            Ok(Some(tensor_from(dx, x.shape())?))
        })
    }
}

/// Fast ReLU (f32 CPU; other dtypes composed).
pub(crate) fn relu(x: &Tensor) -> Result<Tensor> {
    if !super::is_f32(x) {
        return crate::ops::act::relu_composed(x);
    }
    x.contiguous()?.apply_op1(ReluOp)
}
