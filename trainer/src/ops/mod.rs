//! Layer operations for the PSPNet trainer: convolution, batch norm, max pooling, adaptive
//! average pooling, bilinear upsampling and ReLU, with gradients that match PyTorch.
//!
//! candle 0.11.1 lacks or gets wrong several of these (see `/work/shared/STACK.md`): its
//! `max_pool2d` backward is scaled by 1/(k*k), `upsample_bilinear2d` has no backward, there is
//! no adaptive average pooling, and its batch norm turns the running variance into NaN when a
//! channel holds a single value per batch. Every op here has two implementations behind one API:
//!
//! - [`Backend::Candle`]: composed from candle's own differentiable tensor ops. This is the
//!   reference, and the only path on non-CPU devices.
//! - [`Backend::Fast`] (the default): hand-written CPU kernels as candle `CustomOp`s with their
//!   backward (conv as blocked GEMM over the `gemm` crate, fused batch norm, ...). On other
//!   devices the composed ops are used.
//!
//! The backend is a process-wide switch ([`set_backend`]) so that a test can run one training
//! step with each and compare.

mod act;
mod alloc;
mod batch_norm;
mod conv;
mod cpu;
mod pool;
mod upsample;

pub use act::relu;
pub use alloc::tune_allocator;
pub use batch_norm::{is_buffer, BatchNorm2d};
pub use conv::{conv2d, Conv2d};
pub use pool::{adaptive_avg_pool, max_pool_3x3_s2_p1};
pub use upsample::upsample_bilinear;

use std::cell::Cell;
use std::sync::atomic::{AtomicU8, Ordering};

/// Which implementation the ops of this module use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Composed from candle's differentiable ops (reference; any device).
    Candle,
    /// Hand-written CPU kernels (custom ops with backward); falls back to `Candle` off CPU.
    Fast,
}

static BACKEND: AtomicU8 = AtomicU8::new(1);

thread_local! {
    static OVERRIDE: Cell<Option<Backend>> = const { Cell::new(None) };
}

/// Selects the implementation used by every op of this module from now on (process-wide).
pub fn set_backend(b: Backend) {
    BACKEND.store(
        match b {
            Backend::Candle => 0,
            Backend::Fast => 1,
        },
        Ordering::SeqCst,
    );
}

/// The implementation in effect on this thread: a [`with_backend`] override, else the
/// process-wide choice of [`set_backend`] (default [`Backend::Fast`]).
pub fn backend() -> Backend {
    if let Some(b) = OVERRIDE.with(|o| o.get()) {
        return b;
    }
    match BACKEND.load(Ordering::SeqCst) {
        0 => Backend::Candle,
        _ => Backend::Fast,
    }
}

/// Runs `f` with backend `b` on the calling thread only (tests running in parallel use this
/// instead of the process-wide [`set_backend`]). The previous choice is restored afterwards.
pub fn with_backend<R>(b: Backend, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<Backend>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let prev = self.0;
            OVERRIDE.with(|o| o.set(prev));
        }
    }
    let _restore = Restore(OVERRIDE.with(|o| o.replace(Some(b))));
    f()
}

/// True when the fast CPU kernels should handle a tensor on `device`.
pub(crate) fn use_fast(device: &candle_core::Device) -> bool {
    backend() == Backend::Fast && device.is_cpu()
}
