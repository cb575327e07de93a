//! Hand-written CPU kernels (f32) behind the ops of [`crate::ops`], as candle custom ops with
//! their backward. Other dtypes use the composed reference ops.
//!
//! Workspaces (im2col tiles) are thread-local buffers reused across calls, so a training step
//! does not map and unmap fresh multi-megabyte buffers for every convolution.

mod bn;
mod conv;
mod pool;
mod upsample;

pub(crate) use bn::batch_norm;
pub(crate) use conv::conv2d;
pub(crate) use pool::{adaptive_avg_pool, max_pool, relu};
pub(crate) use upsample::upsample_bilinear;

use candle_core::{CpuStorage, DType, Layout, Result, Shape, Storage, Tensor};
use std::cell::RefCell;

/// A raw pointer that may cross rayon tasks; every use writes a region disjoint from the
/// regions of the other tasks.
#[derive(Clone, Copy)]
pub(crate) struct SyncPtr(pub *mut f32);
unsafe impl Send for SyncPtr {}
unsafe impl Sync for SyncPtr {}

impl SyncPtr {
    /// The pointer `i` elements further (a method, so closures capture the whole `SyncPtr`).
    #[inline]
    pub(crate) fn at(self, i: usize) -> *mut f32 {
        // SAFETY: callers stay within the allocation the pointer came from.
        unsafe { self.0.add(i) }
    }
}

thread_local! {
    static WORKSPACE: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's workspace grown to at least `len` elements (contents
/// unspecified). Taken out of the thread-local while in use, so a nested use (rayon work
/// stealing) gets its own buffer instead of a borrow panic.
pub(crate) fn with_workspace<R>(len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
    let mut buf = WORKSPACE.with(|w| std::mem::take(&mut *w.borrow_mut()));
    if buf.len() < len {
        buf.resize(len, 0.0);
    }
    let r = f(&mut buf[..len]);
    WORKSPACE.with(|w| {
        let mut slot = w.borrow_mut();
        if slot.len() < buf.len() {
            *slot = buf;
        }
    });
    r
}

/// Runs `f` on candle's own rayon pool, so the kernels and candle's ops share one set of
/// worker threads (instead of candle's pool and the global pool competing for the cores).
pub(crate) fn par<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    candle_core::utils::with_threadpool(f)
}

/// Number of threads of the rayon pool the kernels run on (call inside [`par`]).
pub(crate) fn threads() -> usize {
    rayon::current_num_threads().max(1)
}

/// The contiguous f32 data of a custom op's input.
pub(crate) fn slice_of<'a>(s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
    let data = match s {
        CpuStorage::F32(v) => v.as_slice(),
        _ => candle_core::bail!("ops::cpu: expected f32 storage, got another dtype"),
    };
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => candle_core::bail!("ops::cpu: input is not contiguous ({:?})", l.shape()),
    }
}

/// Runs `f` on the contiguous f32 data of `t` (made contiguous first if needed).
pub(crate) fn with_data<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> Result<R>) -> Result<R> {
    let t = t.contiguous()?;
    let (s, l) = t.storage_and_layout();
    match &*s {
        Storage::Cpu(cs) => f(slice_of(cs, l)?),
        _ => candle_core::bail!("ops::cpu: tensor is not on the CPU"),
    }
}

/// A CPU tensor from a vector, without copying.
pub(crate) fn tensor_from(v: Vec<f32>, shape: impl Into<Shape>) -> Result<Tensor> {
    Tensor::from_vec(v, shape, &candle_core::Device::Cpu)
}

/// A zero-initialised output buffer of `n` floats.
pub(crate) fn zeros(n: usize) -> Vec<f32> {
    vec![0f32; n]
}

/// True when `t` is an f32 tensor (the dtype the kernels handle).
pub(crate) fn is_f32(t: &Tensor) -> bool {
    t.dtype() == DType::F32
}
