//! Fused batch-norm training forward (statistics + normalisation in two passes) and backward
//! (one reduction pass, one elementwise pass), f32 NCHW, threaded over channels / planes.

use super::{slice_of, tensor_from, with_data, SyncPtr};
use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use rayon::prelude::*;
use std::sync::Arc;

/// Per-channel mean and biased variance of `x` `(n, c, hw)`, accumulated in f64.
fn stats(x: &[f32], n: usize, c: usize, hw: usize) -> (Vec<f32>, Vec<f32>) {
    let m = (n * hw) as f64;
    let per: Vec<(f32, f32)> = (0..c)
        .into_par_iter()
        .map(|ci| {
            let planes = (0..n).map(|ni| &x[(ni * c + ci) * hw..(ni * c + ci + 1) * hw]);
            let mut s = 0f64;
            for p in planes.clone() {
                s += p.iter().map(|&v| v as f64).sum::<f64>();
            }
            let mean = s / m;
            let mut q = 0f64;
            for p in planes {
                q += p
                    .iter()
                    .map(|&v| {
                        let d = v as f64 - mean;
                        d * d
                    })
                    .sum::<f64>();
            }
            (mean as f32, (q / m) as f32)
        })
        .collect();
    per.into_iter().unzip()
}

/// `y = (x - mean) * invstd * weight + bias` (then `max(y, 0)` when `relu`) with the
/// statistics fixed in the op: the batch's (`batch_stats`, training) or the running ones (eval;
/// the backward then has no batch-statistics terms).
struct BnOp {
    mean: Arc<Vec<f32>>,
    invstd: Arc<Vec<f32>>,
    batch_stats: bool,
    relu: bool,
}

impl CustomOp3 for BnOp {
    fn name(&self) -> &'static str {
        "ops-batch-norm-train"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (x, w, b) = (slice_of(s1, l1)?, slice_of(s2, l2)?, slice_of(s3, l3)?);
        let (_n, c, h, wd) = l1.shape().dims4()?;
        let hw = h * wd;
        let mut y = super::zeros(x.len());
        super::par(|| {
            y.par_chunks_mut(hw).enumerate().for_each(|(plane, yp)| {
                let ci = plane % c;
                let a = self.invstd[ci] * w[ci];
                let sh = b[ci] - self.mean[ci] * a;
                let xs = &x[plane * hw..(plane + 1) * hw];
                if self.relu {
                    for (o, &v) in yp.iter_mut().zip(xs) {
                        *o = (v * a + sh).max(0.0);
                    }
                } else {
                    for (o, &v) in yp.iter_mut().zip(xs) {
                        *o = v * a + sh;
                    }
                }
            })
        });
        Ok((CpuStorage::F32(y), l1.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        b: &Tensor,
        y: &Tensor,
        gy: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        // With the fused ReLU the incoming gradient is first masked by y > 0 (y > 0 exactly
        // where the pre-activation is > 0, PyTorch's rule).
        let gy = if self.relu {
            relu_mask(y, gy)?
        } else {
            gy.clone()
        };
        let gy = &gy;
        let (n, c, h, wd) = x.dims4()?;
        let hw = h * wd;
        let m = (n * hw) as f64;
        let (mean, invstd) = (&self.mean, &self.invstd);
        let (dx, dw, db) = super::par(|| {
            with_data(x, |xd| {
                with_data(gy, |gd| {
                    with_data(w, |wv| {
                        // Pass 1: per channel sum(gy) and sum(gy * xhat).
                        let sums: Vec<(f64, f64)> = (0..c)
                            .into_par_iter()
                            .map(|ci| {
                                let (mu, is) = (mean[ci], invstd[ci]);
                                let (mut sg, mut sgx) = (0f64, 0f64);
                                for ni in 0..n {
                                    let r = (ni * c + ci) * hw..(ni * c + ci + 1) * hw;
                                    let (mut a, mut bq) = (0f32, 0f32);
                                    for (&g, &v) in gd[r.clone()].iter().zip(&xd[r]) {
                                        a += g;
                                        bq += g * (v - mu);
                                    }
                                    sg += a as f64;
                                    sgx += bq as f64 * is as f64;
                                }
                                (sg, sgx)
                            })
                            .collect();
                        let bs = self.batch_stats;
                        let cm = if bs { 1.0 } else { 0.0 };
                        let dx = if x.track_op() {
                            // Pass 2: dx = w*invstd * (gy - sg/m - xhat * sgx/m) with batch
                            // statistics, w*invstd * gy with fixed (running) ones.
                            let mut dx = super::zeros(xd.len());
                            let dp = SyncPtr(dx.as_mut_ptr());
                            (0..n * c).into_par_iter().for_each(|plane| {
                                let ci = plane % c;
                                let (mu, is) = (mean[ci], invstd[ci]);
                                let k = wv[ci] * is;
                                let mg = (cm * sums[ci].0 / m) as f32;
                                let mgx = (cm * sums[ci].1 / m) as f32;
                                // SAFETY: each task writes its own plane.
                                let out = unsafe {
                                    std::slice::from_raw_parts_mut(dp.at(plane * hw), hw)
                                };
                                let r = plane * hw..(plane + 1) * hw;
                                if bs {
                                    let (gs, xs) = (&gd[r.clone()], &xd[r]);
                                    for ((o, &g), &v) in out.iter_mut().zip(gs).zip(xs) {
                                        *o = k * (g - mg - (v - mu) * is * mgx);
                                    }
                                } else {
                                    for (o, &g) in out.iter_mut().zip(&gd[r]) {
                                        *o = k * g;
                                    }
                                }
                            });
                            Some(dx)
                        } else {
                            None
                        };
                        let dw: Vec<f32> = sums.iter().map(|s| s.1 as f32).collect();
                        let db: Vec<f32> = sums.iter().map(|s| s.0 as f32).collect();
                        Ok((dx, dw, db))
                    })
                })
            })
        })?;
        let dx = dx.map(|v| tensor_from(v, x.shape())).transpose()?;
        let dw = if w.track_op() {
            Some(tensor_from(dw, c)?)
        } else {
            None
        };
        let db = if b.track_op() {
            Some(tensor_from(db, c)?)
        } else {
            None
        };
        Ok((dx, dw, db))
    }
}

/// `gy * (y > 0)`.
fn relu_mask(y: &Tensor, gy: &Tensor) -> Result<Tensor> {
    let v = with_data(y, |yd| {
        with_data(gy, |gd| {
            let mut o = super::zeros(yd.len());
            super::par(|| {
                o.par_chunks_mut(1 << 16)
                    .zip(yd.par_chunks(1 << 16).zip(gd.par_chunks(1 << 16)))
                    .for_each(|(o, (yv, gv))| {
                        for ((o, &y), &g) in o.iter_mut().zip(yv).zip(gv) {
                            *o = if y > 0.0 { g } else { 0.0 };
                        }
                    })
            });
            Ok(o)
        })
    })?;
    tensor_from(v, y.shape())
}

/// Batch norm of f32 `x` `(n, c, h, w)`, optionally followed by ReLU. With `fixed = None` it
/// normalises with the batch statistics (training) and also returns the batch mean and biased
/// variance (both `(c)`, detached) for the running-statistics update; with
/// `Some((running_mean, running_var))` it normalises with those (eval) and returns them as given.
pub(crate) fn batch_norm(
    x: &Tensor,
    weight: &Tensor,
    bias: &Tensor,
    eps: f64,
    fixed: Option<(&Tensor, &Tensor)>,
    relu: bool,
) -> Result<(Tensor, Tensor, Tensor)> {
    let (n, c, h, w) = x.dims4()?;
    let x = x.contiguous()?;
    let (mean, var) = match fixed {
        None => with_data(&x, |xd| Ok(super::par(|| stats(xd, n, c, h * w))))?,
        Some((rm, rv)) => (
            rm.detach()
                .to_dtype(candle_core::DType::F32)?
                .to_vec1::<f32>()?,
            rv.detach()
                .to_dtype(candle_core::DType::F32)?
                .to_vec1::<f32>()?,
        ),
    };
    let invstd: Vec<f32> = var
        .iter()
        .map(|&v| (1.0 / (v as f64 + eps).sqrt()) as f32)
        .collect();
    let mean = Arc::new(mean);
    let op = BnOp {
        mean: mean.clone(),
        invstd: Arc::new(invstd),
        batch_stats: fixed.is_none(),
        relu,
    };
    let y = x.apply_op3(&weight.contiguous()?, &bias.contiguous()?, op)?;
    Ok((
        y,
        tensor_from(mean.as_ref().clone(), c)?,
        tensor_from(var, c)?,
    ))
}
