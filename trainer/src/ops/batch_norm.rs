//! 2-D batch normalisation with torchvision's parameter names and PyTorch's semantics.

use candle_core::{DType, ModuleT, Result, Tensor, Var, D};
use candle_nn::{Init, VarBuilder};

/// Momentum of the running averages, as PyTorch's default: `r = (1 - m) r + m s`.
pub const BN_MOMENTUM: f64 = 0.1;
/// Added to the variance before the square root, as PyTorch's default.
pub const BN_EPS: f64 = 1e-5;

/// True for tensor names that are batch-norm buffers (running statistics), not trainable
/// parameters: the trainer keeps them out of the optimizer.
pub fn is_buffer(name: &str) -> bool {
    let last = name.rsplit('.').next().unwrap_or(name);
    matches!(last, "running_mean" | "running_var" | "num_batches_tracked")
}

/// Batch normalisation over `(n, c, h, w)` with an affine `weight`/`bias` and running statistics
/// `running_mean`/`running_var` (names as torchvision).
///
/// Training mode normalises with the batch statistics (biased variance) and updates the running
/// statistics in place (momentum [`BN_MOMENTUM`], unbiased variance), as PyTorch does.
///
/// **One value per channel** (`n * h * w == 1`, the pyramid's 1x1 bin at batch size 1): PyTorch
/// refuses this case and candle produces a NaN running variance. Here training mode then
/// normalises with the running statistics (as eval mode does) and leaves them unchanged, so the
/// output and gradients stay finite and the running statistics are not polluted.
#[derive(Debug, Clone)]
pub struct BatchNorm2d {
    weight: Tensor,
    bias: Tensor,
    running_mean: Var,
    running_var: Var,
    eps: f64,
    momentum: f64,
}

impl BatchNorm2d {
    /// Creates (or loads from `vb`) a batch norm over `c` channels: weight 1, bias 0, running
    /// mean 0, running variance 1 when new.
    pub fn new(vb: VarBuilder, c: usize) -> Result<Self> {
        if c == 0 {
            candle_core::bail!(
                "BatchNorm2d {}: channel count must be positive",
                vb.prefix()
            );
        }
        let weight = vb.get_with_hints(c, "weight", Init::Const(1.0))?;
        let bias = vb.get_with_hints(c, "bias", Init::Const(0.0))?;
        let running_mean = vb.get_with_hints(c, "running_mean", Init::Const(0.0))?;
        let running_var = vb.get_with_hints(c, "running_var", Init::Const(1.0))?;
        Ok(Self {
            weight,
            bias,
            running_mean: Var::from_tensor(&running_mean)?,
            running_var: Var::from_tensor(&running_var)?,
            eps: BN_EPS,
            momentum: BN_MOMENTUM,
        })
    }

    /// The scale `gamma` `(c)`.
    pub fn weight(&self) -> &Tensor {
        &self.weight
    }

    /// The shift `beta` `(c)`.
    pub fn bias(&self) -> &Tensor {
        &self.bias
    }

    /// The running mean `(c)`.
    pub fn running_mean(&self) -> &Tensor {
        self.running_mean.as_tensor()
    }

    /// The running (unbiased) variance `(c)`.
    pub fn running_var(&self) -> &Tensor {
        self.running_var.as_tensor()
    }

    fn check(&self, x: &Tensor) -> Result<(usize, usize, usize, usize)> {
        let (n, c, h, w) = x.dims4()?;
        let cc = self.weight.dim(0)?;
        if c != cc {
            candle_core::bail!("BatchNorm2d: input has {c} channels, the layer has {cc}");
        }
        if x.dtype() != DType::F32 && x.dtype() != DType::F64 {
            candle_core::bail!("BatchNorm2d: dtype {:?} not supported", x.dtype());
        }
        Ok((n, c, h, w))
    }

    /// Eval-mode normalisation with the running statistics (differentiable in x, weight, bias).
    fn forward_eval(&self, x: &Tensor) -> Result<Tensor> {
        let c = self.weight.dim(0)?;
        let (scale, shift) = self.eval_scale_shift()?;
        x.broadcast_mul(&scale.reshape((1, c, 1, 1))?)?
            .broadcast_add(&shift.reshape((1, c, 1, 1))?)
    }

    /// Composed training forward; returns the output plus the batch mean and biased variance.
    fn forward_train_composed(&self, x: &Tensor) -> Result<(Tensor, Tensor, Tensor)> {
        let (n, c, h, w) = x.dims4()?;
        let m = (n * h * w) as f64;
        let xt = x.transpose(0, 1)?.reshape((c, n * h * w))?;
        let mean = (xt.sum_keepdim(D::Minus1)? / m)?;
        let xc = xt.broadcast_sub(&mean)?;
        let var = (xc.sqr()?.sum_keepdim(D::Minus1)? / m)?;
        let xhat = xc.broadcast_div(&(&var + self.eps)?.sqrt()?)?;
        let y = xhat
            .broadcast_mul(&self.weight.reshape((c, 1))?)?
            .broadcast_add(&self.bias.reshape((c, 1))?)?;
        let y = y.reshape((c, n, h, w))?.transpose(0, 1)?.contiguous()?;
        Ok((y, mean.flatten_all()?, var.flatten_all()?))
    }

    /// Updates the running statistics from a batch mean and biased variance over `m` values.
    pub(crate) fn update_running(&self, mean: &Tensor, var: &Tensor, m: usize) -> Result<()> {
        let mom = self.momentum;
        let unbiased = (var.detach() * (m as f64 / (m as f64 - 1.0)))?;
        let rm = ((self.running_mean.as_tensor() * (1.0 - mom))? + (mean.detach() * mom)?)?;
        let rv = ((self.running_var.as_tensor() * (1.0 - mom))? + (unbiased * mom)?)?;
        self.running_mean.set(&rm)?;
        self.running_var.set(&rv)
    }
}

impl BatchNorm2d {
    /// `relu(self.forward_t(x, train))` in one pass (fast backend: one fused kernel forward and
    /// backward instead of two, and one tensor less kept for the backward).
    pub fn forward_relu_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        self.forward_impl(x, train, true)
    }

    /// The per-channel `(scale, shift)` of eval mode, `y = x * scale + shift`:
    /// `scale = weight / sqrt(running_var + eps)`, `shift = bias - running_mean * scale`
    /// (detached from the running statistics, differentiable in weight and bias).
    pub fn eval_scale_shift(&self) -> Result<(Tensor, Tensor)> {
        let rm = self.running_mean.as_tensor().detach();
        let rv = self.running_var.as_tensor().detach();
        let scale = (self.weight.clone() / (rv + self.eps)?.sqrt()?)?;
        let shift = (&self.bias - (&rm * &scale)?)?;
        Ok((scale, shift))
    }

    fn forward_impl(&self, x: &Tensor, train: bool, relu: bool) -> Result<Tensor> {
        let (n, _c, h, w) = self.check(x)?;
        let batch_stats = train && n * h * w > 1;
        if super::use_fast(x.device()) && x.dtype() == DType::F32 {
            let (rm, rv) = (self.running_mean.as_tensor(), self.running_var.as_tensor());
            let stats = if batch_stats { None } else { Some((rm, rv)) };
            let (y, mean, var) =
                super::cpu::batch_norm(x, &self.weight, &self.bias, self.eps, stats, relu)?;
            if batch_stats {
                self.update_running(&mean, &var, n * h * w)?;
            }
            return Ok(y);
        }
        let y = if batch_stats {
            let (y, mean, var) = self.forward_train_composed(x)?;
            self.update_running(&mean, &var, n * h * w)?;
            y
        } else {
            self.forward_eval(x)?
        };
        if relu {
            super::act::relu_composed(&y)
        } else {
            Ok(y)
        }
    }
}

impl ModuleT for BatchNorm2d {
    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        self.forward_impl(x, train, false)
    }
}
