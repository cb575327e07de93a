//! ReLU.

use candle_core::{Result, Tensor};

/// Rectified linear unit, `max(x, 0)`, with PyTorch's gradient: 1 where `x > 0`, 0 elsewhere
/// (also at `x == 0`, where candle's own `relu` backward gives 1).
pub fn relu(x: &Tensor) -> Result<Tensor> {
    if super::use_fast(x.device()) {
        return super::cpu::relu(x);
    }
    relu_composed(x)
}

/// The composed reference: `where(x > 0, x, 0)`.
pub(crate) fn relu_composed(x: &Tensor) -> Result<Tensor> {
    let zeros = x.zeros_like()?;
    x.gt(&zeros)?.where_cond(x, &zeros)
}
