//! Bilinear resize (align_corners false) as a CPU custom op (f32, NCHW), threaded over planes.

use super::{slice_of, tensor_from, with_data};
use crate::ops::upsample::bilinear_tap;
use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

/// Taps `(i0, i1, w0, w1)` of every output index along one axis.
fn taps(n: usize, out: usize) -> Vec<(usize, usize, f32, f32)> {
    let scale = n as f64 / out as f64;
    (0..out)
        .map(|i| {
            let (i0, i1, l) = bilinear_tap(n, scale, i);
            (i0, i1, (1.0 - l) as f32, l as f32)
        })
        .collect()
}

struct BilinearOp {
    oh: usize,
    ow: usize,
}

impl CustomOp1 for BilinearOp {
    fn name(&self) -> &'static str {
        "ops-upsample-bilinear"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        super::par(|| {
            let x = slice_of(s, l)?;
            let (n, c, h, w) = l.shape().dims4()?;
            let (oh, ow) = (self.oh, self.ow);
            let (th, tw) = (taps(h, oh), taps(w, ow));
            let mut y = super::zeros(n * c * oh * ow);
            y.par_chunks_mut(oh * ow).enumerate().for_each(|(pl, yp)| {
                let p = &x[pl * h * w..(pl + 1) * h * w];
                for (oy, &(y0, y1, a0, a1)) in th.iter().enumerate() {
                    let (r0, r1) = (&p[y0 * w..(y0 + 1) * w], &p[y1 * w..(y1 + 1) * w]);
                    let out = &mut yp[oy * ow..(oy + 1) * ow];
                    for (o, &(x0, x1, b0, b1)) in out.iter_mut().zip(&tw) {
                        *o = a0 * (b0 * r0[x0] + b1 * r0[x1]) + a1 * (b0 * r1[x0] + b1 * r1[x1]);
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
            let (th, tw) = (taps(h, oh), taps(w, ow));
            let dx = with_data(gy, |gd| {
                let mut dx = super::zeros(n * c * h * w);
                dx.par_chunks_mut(h * w).enumerate().for_each(|(pl, dp)| {
                    let g = &gd[pl * oh * ow..(pl + 1) * oh * ow];
                    let mut row = vec![0f32; w];
                    for (oy, &(y0, y1, a0, a1)) in th.iter().enumerate() {
                        // Transpose along x into one input-width row, then along y.
                        row.fill(0.0);
                        for (&gv, &(x0, x1, b0, b1)) in g[oy * ow..(oy + 1) * ow].iter().zip(&tw) {
                            row[x0] += b0 * gv;
                            row[x1] += b1 * gv;
                        }
                        for (d, &r) in dp[y0 * w..(y0 + 1) * w].iter_mut().zip(&row) {
                            *d += a0 * r;
                        }
                        for (d, &r) in dp[y1 * w..(y1 + 1) * w].iter_mut().zip(&row) {
                            *d += a1 * r;
                        }
                    }
                });
                Ok(dx)
            })?;
            Ok(Some(tensor_from(dx, x.shape())?))
        })
    }
}

/// Fast bilinear resize (f32 CPU; other dtypes take the composed path).
pub(crate) fn upsample_bilinear(x: &Tensor, oh: usize, ow: usize) -> Result<Tensor> {
    if !super::is_f32(x) {
        return crate::ops::upsample::upsample_composed(x, oh, ow);
    }
    x.contiguous()?.apply_op1(BilinearOp { oh, ow })
}
