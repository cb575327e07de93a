//! Convolution (groups 1, f32, NCHW) as blocked im2col + GEMM over the `gemm` crate.
//!
//! - forward: per (image, band of output rows), gather an im2col tile `(c_in*k*k, T)` into a
//!   thread-local workspace and multiply `W (c_out, c_in*k*k)` by it straight into the output
//!   (1x1 stride-1 convolutions read the input in place, no gather);
//! - input gradient: per (image, input-channel group), `W^T x dY` tile by tile, scattered back
//!   with col2im (skipped when the input needs no gradient, e.g. the image);
//! - weight gradient: per (image, band), `dY x col^T` accumulated into per-task partial sums,
//!   reduced at the end.
//!
//! Tasks run on rayon with single-threaded GEMMs.

use super::{slice_of, threads, with_data, with_workspace, SyncPtr};
use candle_core::{CpuStorage, CustomOp2, Layout, Result, Shape, Tensor};
use gemm::Parallelism;
use rayon::prelude::*;

/// Target size (floats) of one im2col tile: 1 Mi floats = 4 MiB.
const TILE_FLOATS: usize = 1 << 20;

/// The shape parameters of one convolution.
#[derive(Debug, Clone, Copy)]
struct Geom {
    n: usize,
    c: usize,
    h: usize,
    w: usize,
    co: usize,
    k: usize,
    s: usize,
    p: usize,
    d: usize,
    oh: usize,
    ow: usize,
}

impl Geom {
    fn new(xd: &[usize], wd: &[usize], s: usize, p: usize, d: usize) -> Result<Self> {
        let (n, c, h, w) = (xd[0], xd[1], xd[2], xd[3]);
        let (co, k) = (wd[0], wd[2]);
        let eff = d * (k - 1) + 1;
        if wd[1] != c || wd[3] != k || h + 2 * p < eff || w + 2 * p < eff {
            candle_core::bail!("ops::cpu conv2d: input {xd:?} and weight {wd:?} do not fit");
        }
        Ok(Self {
            n,
            c,
            h,
            w,
            co,
            k,
            s,
            p,
            d,
            oh: (h + 2 * p - eff) / s + 1,
            ow: (w + 2 * p - eff) / s + 1,
        })
    }
    fn kk(&self) -> usize {
        self.c * self.k * self.k
    }
    fn pp(&self) -> usize {
        self.oh * self.ow
    }
    fn pointwise(&self) -> bool {
        self.k == 1 && self.s == 1 && self.p == 0
    }
    /// Output rows per tile so that a tile of `rows_k` im2col rows stays near `TILE_FLOATS`.
    fn band(&self, rows_k: usize) -> usize {
        (TILE_FLOATS / rows_k.max(1) / self.ow).clamp(1, self.oh)
    }
    /// Valid output columns `[lo, hi)` for kernel column `kx` (input column inside the image).
    fn ox_range(&self, kx: usize) -> (usize, usize, isize) {
        let off = (kx * self.d) as isize - self.p as isize;
        let lo = if off >= 0 {
            0
        } else {
            ((-off) as usize).div_ceil(self.s)
        };
        let last = self.w as isize - 1 - off;
        let hi = if last < 0 {
            0
        } else {
            (last as usize / self.s + 1).min(self.ow)
        };
        (lo.min(hi), hi, off)
    }
}

/// `dst = beta * lhs * rhs (+ dst when accumulate)`, single-threaded, strides in elements.
#[allow(clippy::too_many_arguments)]
#[inline]
unsafe fn mm(
    m: usize,
    n: usize,
    k: usize,
    dst: *mut f32,
    dst_rs: isize,
    dst_cs: isize,
    accumulate: bool,
    lhs: *const f32,
    lhs_rs: isize,
    lhs_cs: isize,
    rhs: *const f32,
    rhs_rs: isize,
    rhs_cs: isize,
) {
    gemm::gemm(
        m,
        n,
        k,
        dst,
        dst_cs,
        dst_rs,
        accumulate,
        lhs,
        lhs_cs,
        lhs_rs,
        rhs,
        rhs_cs,
        rhs_rs,
        1.0f32,
        1.0f32,
        false,
        false,
        false,
        Parallelism::None,
    )
}

/// Gathers the im2col rows of channels `c0..c1` for output rows `oy0..oy1` of one image
/// (`x`: `(c, h, w)`) into `col` `((c1-c0)*k*k, (oy1-oy0)*ow)`.
fn im2col(g: &Geom, x: &[f32], c0: usize, c1: usize, oy0: usize, oy1: usize, col: &mut [f32]) {
    let t = (oy1 - oy0) * g.ow;
    let mut r = 0;
    for c in c0..c1 {
        let xc = &x[c * g.h * g.w..(c + 1) * g.h * g.w];
        for ky in 0..g.k {
            for kx in 0..g.k {
                let dst = &mut col[r * t..(r + 1) * t];
                r += 1;
                let (lo, hi, off) = g.ox_range(kx);
                for (j, oy) in (oy0..oy1).enumerate() {
                    let drow = &mut dst[j * g.ow..(j + 1) * g.ow];
                    let iy = (oy * g.s + ky * g.d) as isize - g.p as isize;
                    if iy < 0 || iy >= g.h as isize || lo >= hi {
                        drow.fill(0.0);
                        continue;
                    }
                    let xrow = &xc[iy as usize * g.w..(iy as usize + 1) * g.w];
                    drow[..lo].fill(0.0);
                    drow[hi..].fill(0.0);
                    if g.s == 1 {
                        let st = (lo as isize + off) as usize;
                        drow[lo..hi].copy_from_slice(&xrow[st..st + hi - lo]);
                    } else {
                        for (ox, v) in drow[lo..hi].iter_mut().enumerate() {
                            *v = xrow[(((ox + lo) * g.s) as isize + off) as usize];
                        }
                    }
                }
            }
        }
    }
}

/// Adds the im2col-shaped `col` back into `dx` (`(c, h, w)` of one image), the transpose of
/// [`im2col`].
fn col2im(g: &Geom, col: &[f32], c0: usize, c1: usize, oy0: usize, oy1: usize, dx: &mut [f32]) {
    let t = (oy1 - oy0) * g.ow;
    let mut r = 0;
    for c in c0..c1 {
        let dxc = &mut dx[c * g.h * g.w..(c + 1) * g.h * g.w];
        for ky in 0..g.k {
            for kx in 0..g.k {
                let src = &col[r * t..(r + 1) * t];
                r += 1;
                let (lo, hi, off) = g.ox_range(kx);
                if lo >= hi {
                    continue;
                }
                for (j, oy) in (oy0..oy1).enumerate() {
                    let iy = (oy * g.s + ky * g.d) as isize - g.p as isize;
                    if iy < 0 || iy >= g.h as isize {
                        continue;
                    }
                    let srow = &src[j * g.ow..(j + 1) * g.ow];
                    let drow = &mut dxc[iy as usize * g.w..(iy as usize + 1) * g.w];
                    if g.s == 1 {
                        let st = (lo as isize + off) as usize;
                        for (d, s) in drow[st..st + hi - lo].iter_mut().zip(&srow[lo..hi]) {
                            *d += *s;
                        }
                    } else {
                        for ox in lo..hi {
                            drow[((ox * g.s) as isize + off) as usize] += srow[ox];
                        }
                    }
                }
            }
        }
    }
}

/// Row bands `(image, oy0, oy1)` covering all outputs.
fn bands(g: &Geom, rows: usize) -> Vec<(usize, usize, usize)> {
    let mut v = Vec::new();
    for n in 0..g.n {
        let mut oy = 0;
        while oy < g.oh {
            let e = (oy + rows).min(g.oh);
            v.push((n, oy, e));
            oy = e;
        }
    }
    v
}

fn forward(g: &Geom, x: &[f32], w: &[f32]) -> Vec<f32> {
    let (kk, pp, hw) = (g.kk(), g.pp(), g.h * g.w);
    let mut y = super::zeros(g.n * g.co * pp);
    let yp = SyncPtr(y.as_mut_ptr());
    let rows = g.band(kk);
    bands(g, rows).par_iter().for_each(|&(n, oy0, oy1)| {
        let t = (oy1 - oy0) * g.ow;
        let dst = yp.at(n * g.co * pp + oy0 * g.ow);
        let xn = &x[n * g.c * hw..(n + 1) * g.c * hw];
        // SAFETY: each band writes its own columns of its own image.
        unsafe {
            if g.pointwise() {
                let rhs = xn.as_ptr().add(oy0 * g.ow);
                mm(
                    g.co,
                    t,
                    kk,
                    dst,
                    pp as isize,
                    1,
                    false,
                    w.as_ptr(),
                    kk as isize,
                    1,
                    rhs,
                    pp as isize,
                    1,
                );
            } else {
                with_workspace(kk * t, |col| {
                    im2col(g, xn, 0, g.c, oy0, oy1, col);
                    mm(
                        g.co,
                        t,
                        kk,
                        dst,
                        pp as isize,
                        1,
                        false,
                        w.as_ptr(),
                        kk as isize,
                        1,
                        col.as_ptr(),
                        t as isize,
                        1,
                    );
                });
            }
        }
    });
    y
}

fn backward_input(g: &Geom, gy: &[f32], w: &[f32]) -> Vec<f32> {
    let (kk, pp, hw, kq) = (g.kk(), g.pp(), g.h * g.w, g.k * g.k);
    let mut dx = super::zeros(g.n * g.c * hw);
    let dxp = SyncPtr(dx.as_mut_ptr());
    // Input-channel groups: each task owns whole channels of one image, so col2im never races.
    let groups = (2 * threads()).div_ceil(g.n).clamp(1, g.c);
    let per = g.c.div_ceil(groups);
    let tasks: Vec<(usize, usize, usize)> = (0..g.n)
        .flat_map(|n| {
            (0..g.c)
                .step_by(per)
                .map(move |c0| (n, c0, (c0 + per).min(g.c)))
        })
        .collect();
    tasks.par_iter().for_each(|&(n, c0, c1)| {
        let gyn = &gy[n * g.co * pp..(n + 1) * g.co * pp];
        let lhs = w[c0 * kq..].as_ptr(); // W^T rows c0*k*k.., (kk, co) with strides (1, kk)
        let m = (c1 - c0) * kq;
        // SAFETY: the task owns channels c0..c1 of image n of dx.
        let dxn = unsafe { std::slice::from_raw_parts_mut(dxp.at(n * g.c * hw), g.c * hw) };
        if g.pointwise() {
            unsafe {
                mm(
                    m,
                    pp,
                    g.co,
                    dxn.as_mut_ptr().add(c0 * hw),
                    hw as isize,
                    1,
                    false,
                    lhs,
                    1,
                    kk as isize,
                    gyn.as_ptr(),
                    pp as isize,
                    1,
                );
            }
            return;
        }
        let rows = g.band(m);
        let mut oy0 = 0;
        while oy0 < g.oh {
            let oy1 = (oy0 + rows).min(g.oh);
            let t = (oy1 - oy0) * g.ow;
            with_workspace(m * t, |col| {
                unsafe {
                    mm(
                        m,
                        t,
                        g.co,
                        col.as_mut_ptr(),
                        t as isize,
                        1,
                        false,
                        lhs,
                        1,
                        kk as isize,
                        gyn.as_ptr().add(oy0 * g.ow),
                        pp as isize,
                        1,
                    );
                }
                col2im(g, col, c0, c1, oy0, oy1, dxn);
            });
            oy0 = oy1;
        }
    });
    dx
}

fn backward_weight(g: &Geom, x: &[f32], gy: &[f32]) -> Vec<f32> {
    let (kk, pp, hw) = (g.kk(), g.pp(), g.h * g.w);
    let rows = g.band(kk);
    let tasks = bands(g, rows);
    let chunk = tasks.len().div_ceil(threads()).max(1);
    let partials: Vec<Vec<f32>> = tasks
        .par_chunks(chunk)
        .map(|chunk| {
            let mut acc = super::zeros(g.co * kk);
            for &(n, oy0, oy1) in chunk {
                let t = (oy1 - oy0) * g.ow;
                let gyp = gy[n * g.co * pp + oy0 * g.ow..].as_ptr();
                let xn = &x[n * g.c * hw..(n + 1) * g.c * hw];
                unsafe {
                    if g.pointwise() {
                        let rhs = xn.as_ptr().add(oy0 * g.ow); // (t, kk) with strides (1, pp)
                        mm(
                            g.co,
                            kk,
                            t,
                            acc.as_mut_ptr(),
                            kk as isize,
                            1,
                            true,
                            gyp,
                            pp as isize,
                            1,
                            rhs,
                            1,
                            pp as isize,
                        );
                    } else {
                        with_workspace(kk * t, |col| {
                            im2col(g, xn, 0, g.c, oy0, oy1, col);
                            mm(
                                g.co,
                                kk,
                                t,
                                acc.as_mut_ptr(),
                                kk as isize,
                                1,
                                true,
                                gyp,
                                pp as isize,
                                1,
                                col.as_ptr(),
                                1,
                                t as isize,
                            );
                        });
                    }
                }
            }
            acc
        })
        .collect();
    let mut it = partials.into_iter();
    let mut dw = it.next().unwrap_or_else(|| super::zeros(g.co * kk));
    for p in it {
        for (a, b) in dw.iter_mut().zip(&p) {
            *a += *b;
        }
    }
    dw
}

/// The convolution as a candle custom op over `(x, w)`.
struct ConvOp {
    stride: usize,
    padding: usize,
    dilation: usize,
}

impl CustomOp2 for ConvOp {
    fn name(&self) -> &'static str {
        "ops-conv2d"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let g = Geom::new(
            l1.shape().dims(),
            l2.shape().dims(),
            self.stride,
            self.padding,
            self.dilation,
        )?;
        let (x, w) = (slice_of(s1, l1)?, slice_of(s2, l2)?);
        let y = super::par(|| forward(&g, x, w));
        Ok((CpuStorage::F32(y), Shape::from((g.n, g.co, g.oh, g.ow))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _y: &Tensor,
        gy: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let g = Geom::new(x.dims(), w.dims(), self.stride, self.padding, self.dilation)?;
        let dx = if x.track_op() {
            let v = with_data(gy, |gyd| {
                with_data(w, |wd| Ok(super::par(|| backward_input(&g, gyd, wd))))
            })?;
            Some(super::tensor_from(v, x.shape())?)
        } else {
            None
        };
        let dw = if w.track_op() {
            let v = with_data(gy, |gyd| {
                with_data(x, |xd| Ok(super::par(|| backward_weight(&g, xd, gyd))))
            })?;
            Some(super::tensor_from(v, w.shape())?)
        } else {
            None
        };
        Ok((dx, dw))
    }
}

/// Fast convolution of `x` `(n, c_in, h, w)` with `w` `(c_out, c_in, k, k)` (f32 on CPU; other
/// dtypes take the composed path).
pub(crate) fn conv2d(
    x: &Tensor,
    w: &Tensor,
    stride: usize,
    padding: usize,
    dilation: usize,
) -> Result<Tensor> {
    crate::ops::conv::conv_out_hw(x, w, stride, padding, dilation)?;
    if !super::is_f32(x) || !super::is_f32(w) {
        return crate::ops::conv::conv2d_composed(x, w, stride, padding, dilation);
    }
    x.contiguous()?.apply_op2(
        &w.contiguous()?,
        ConvOp {
            stride,
            padding,
            dilation,
        },
    )
}
