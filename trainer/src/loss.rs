//! The masked binary cross-entropy of "Lidar Annotation Is All You Need" (Sharafutdinov et al.,
//! 2023): the loss is evaluated only at pixels with mask `m = 1` (projected lidar points and the
//! random negatives for a sparse sample; every pixel for a dense 2D sample).
//!
//! Per pixel, with logit `x`, target `y` in {0, 1} and positive weight `p` (PyTorch's
//! `BCEWithLogitsLoss(pos_weight=p)`):
//!
//! `l = (1 - y) x + (1 + (p - 1) y) (log(1 + exp(-|x|)) + max(-x, 0))`,
//!
//! which for `p = 1` is the stable `max(x, 0) - x y + log(1 + exp(-|x|))` (finite for any logit;
//! candle_nn's `binary_cross_entropy_with_logit` overflows at logits of +-50).

use candle_core::{DType, Result, Tensor, D};
use serde::{Deserialize, Serialize};

/// How the per-pixel losses of a batch are combined into one number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Weighting {
    /// Each image's loss is its masked sum divided by its own mask count; the batch loss is the
    /// mean over the images that have at least one masked pixel. A dense 2D image (all pixels
    /// masked) then weighs as much as a sparse lidar image with a few thousand points, so dense
    /// images do not drown the sparse ones in a mixed batch. Default.
    #[default]
    PerImage,
    /// One pooled mean: the masked sum over the whole batch divided by the total mask count.
    /// In a mixed batch the dense images dominate (they have ~50-100x more masked pixels).
    Pooled,
}

/// Options of the masked loss.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LossParams {
    /// Weight of the positive (road) term, as PyTorch's `pos_weight` (unitless, > 0). Default 1.
    pub pos_weight: f64,
    /// How per-pixel losses are combined over a batch. Default `per-image`.
    pub weighting: Weighting,
}

impl Default for LossParams {
    fn default() -> Self {
        Self {
            pos_weight: 1.0,
            weighting: Weighting::PerImage,
        }
    }
}

/// Element-wise stable BCE-with-logits (no reduction), same shape as `logits`.
pub fn bce_with_logits_elementwise(
    logits: &Tensor,
    target: &Tensor,
    pos_weight: f64,
) -> Result<Tensor> {
    let x = logits;
    let y = target.to_dtype(x.dtype())?;
    // log(1 + exp(-|x|)) + max(-x, 0) = log(1 + exp(-x)), evaluated without overflow.
    let softplus_neg = ((x.abs()?.neg()?.exp()? + 1.0)?.log()? + x.neg()?.relu()?)?;
    let neg_term = (x * (1.0 - &y)?)?; // (1 - y) x
    if pos_weight == 1.0 {
        neg_term + softplus_neg
    } else {
        let w = ((&y * (pos_weight - 1.0))? + 1.0)?;
        neg_term + (w * softplus_neg)?
    }
}

/// The masked loss of a batch: `logits`, `target` and `mask` of the same shape `(b, ...)`
/// (typically `(b, 1, h, w)`); `target` and `mask` hold 0 or 1. Returns a scalar. Images without
/// any masked pixel contribute nothing; a batch with no masked pixel at all gives 0.
pub fn masked_bce_with_logits(
    logits: &Tensor,
    target: &Tensor,
    mask: &Tensor,
    params: &LossParams,
) -> Result<Tensor> {
    if logits.dims() != target.dims() || logits.dims() != mask.dims() {
        candle_core::bail!(
            "masked loss: logits {:?}, target {:?} and mask {:?} must have the same shape",
            logits.dims(),
            target.dims(),
            mask.dims()
        );
    }
    let b = logits.dim(0)?;
    let m = mask.to_dtype(logits.dtype())?;
    let l = (bce_with_logits_elementwise(logits, target, params.pos_weight)? * &m)?;
    let l = l.reshape((b, ()))?.sum(D::Minus1)?; // (b)
    let count = m.reshape((b, ()))?.sum(D::Minus1)?; // (b)
    match params.weighting {
        Weighting::Pooled => {
            let total = count.sum_all()?.to_dtype(DType::F64)?.to_scalar::<f64>()?;
            if total == 0.0 {
                return l.sum_all()?.affine(0.0, 0.0);
            }
            l.sum_all()? / total
        }
        Weighting::PerImage => {
            let counts: Vec<f64> = count.to_dtype(DType::F64)?.to_vec1()?;
            let used = counts.iter().filter(|&&c| c > 0.0).count();
            if used == 0 {
                return l.sum_all()?.affine(0.0, 0.0);
            }
            // 1 / (count * used) for images with points, 0 for the others.
            let inv: Vec<f64> = counts
                .iter()
                .map(|&c| {
                    if c > 0.0 {
                        1.0 / (c * used as f64)
                    } else {
                        0.0
                    }
                })
                .collect();
            let inv = Tensor::new(inv, logits.device())?.to_dtype(logits.dtype())?;
            (l * inv)?.sum_all()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn finite_for_huge_logits() {
        let x = Tensor::new(&[100f32, -100.0, 100.0, -100.0], &Device::Cpu).unwrap();
        let y = Tensor::new(&[1f32, 0.0, 0.0, 1.0], &Device::Cpu).unwrap();
        let l: Vec<f32> = bce_with_logits_elementwise(&x, &y, 1.0)
            .unwrap()
            .to_vec1()
            .unwrap();
        // Correct predictions cost ~exp(-100), wrong ones cost 100.
        assert!(l[0].abs() < 1e-6 && l[1].abs() < 1e-6, "{l:?}");
        assert!(
            (l[2] - 100.0).abs() < 1e-4 && (l[3] - 100.0).abs() < 1e-4,
            "{l:?}"
        );
    }

    #[test]
    fn empty_mask_gives_zero() {
        let x = Tensor::ones((2, 1, 2, 2), DType::F32, &Device::Cpu).unwrap();
        let z = x.zeros_like().unwrap();
        for weighting in [Weighting::PerImage, Weighting::Pooled] {
            let p = LossParams {
                pos_weight: 1.0,
                weighting,
            };
            let l = masked_bce_with_logits(&x, &z, &z, &p)
                .unwrap()
                .to_scalar::<f32>()
                .unwrap();
            assert_eq!(l, 0.0);
        }
    }
}
