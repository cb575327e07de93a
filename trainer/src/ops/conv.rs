//! 2-D convolution (groups 1) with stride, padding and dilation.

use candle_core::{Module, Result, Tensor};
use candle_nn::{init, VarBuilder};

/// A 2-D convolution layer with a square kernel, weights `weight` `(c_out, c_in, k, k)` and an
/// optional `bias` `(c_out)`, named as in torchvision.
#[derive(Debug, Clone)]
pub struct Conv2d {
    weight: Tensor,
    bias: Option<Tensor>,
    stride: usize,
    padding: usize,
    dilation: usize,
}

impl Conv2d {
    /// Creates (or loads from `vb`) a convolution `c_in -> c_out` with a `kernel x kernel` window.
    ///
    /// New weights use Kaiming-normal initialisation with fan-out and ReLU gain, as torchvision's
    /// ResNet (`std = sqrt(2 / (c_out * k * k))`); a new bias is uniform in `+-1/sqrt(c_in*k*k)`
    /// as PyTorch's default.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        vb: VarBuilder,
        c_in: usize,
        c_out: usize,
        kernel: usize,
        stride: usize,
        padding: usize,
        dilation: usize,
        bias: bool,
    ) -> Result<Self> {
        if c_in == 0 || c_out == 0 || kernel == 0 || stride == 0 || dilation == 0 {
            candle_core::bail!(
                "Conv2d {}: c_in {c_in}, c_out {c_out}, kernel {kernel}, stride {stride} and \
                 dilation {dilation} must all be positive",
                vb.prefix()
            );
        }
        let w_init = init::Init::Kaiming {
            dist: init::NormalOrUniform::Normal,
            fan: init::FanInOut::FanOut,
            non_linearity: init::NonLinearity::ReLU,
        };
        let weight = vb.get_with_hints((c_out, c_in, kernel, kernel), "weight", w_init)?;
        let bias = if bias {
            let bound = 1.0 / ((c_in * kernel * kernel) as f64).sqrt();
            Some(vb.get_with_hints(
                c_out,
                "bias",
                init::Init::Uniform {
                    lo: -bound,
                    up: bound,
                },
            )?)
        } else {
            None
        };
        Ok(Self {
            weight,
            bias,
            stride,
            padding,
            dilation,
        })
    }

    /// The weight tensor `(c_out, c_in, k, k)`.
    pub fn weight(&self) -> &Tensor {
        &self.weight
    }

    /// The bias `(c_out)`, if any.
    pub fn bias(&self) -> Option<&Tensor> {
        self.bias.as_ref()
    }

    /// This convolution followed by `bn` in eval mode, folded into one convolution for
    /// inference: `w' = w * scale`, `b' = shift + scale * b` per output channel, with `bn`'s
    /// [`BatchNorm2d::eval_scale_shift`]. The result is detached (no gradient reaches this
    /// layer's or `bn`'s variables).
    pub fn fold_batch_norm(&self, bn: &super::BatchNorm2d) -> Result<Conv2d> {
        let co = self.weight.dim(0)?;
        if bn.weight().dim(0)? != co {
            candle_core::bail!(
                "Conv2d::fold_batch_norm: {co} output channels, batch norm has {}",
                bn.weight().dim(0)?
            );
        }
        let (scale, shift) = bn.eval_scale_shift()?;
        let (scale, shift) = (scale.detach(), shift.detach());
        let weight = self
            .weight
            .detach()
            .broadcast_mul(&scale.reshape((co, 1, 1, 1))?)?;
        let bias = match &self.bias {
            Some(b) => (shift + (b.detach() * &scale)?)?,
            None => shift,
        };
        Ok(Conv2d {
            weight,
            bias: Some(bias),
            stride: self.stride,
            padding: self.padding,
            dilation: self.dilation,
        })
    }
}

/// `conv2d(x, w)` for `x` `(n, c_in, h, w)` and `w` `(c_out, c_in, k, k)` without bias,
/// through the selected backend.
pub fn conv2d(
    x: &Tensor,
    w: &Tensor,
    stride: usize,
    padding: usize,
    dilation: usize,
) -> Result<Tensor> {
    if super::use_fast(x.device()) {
        return super::cpu::conv2d(x, w, stride, padding, dilation);
    }
    conv2d_composed(x, w, stride, padding, dilation)
}

/// The composed reference. candle 0.11.1's conv2d backward derives the transposed
/// convolution's output padding from the height only, so its input gradient has the wrong width
/// when `(w + 2p - d(k-1) - 1) % stride` differs from the height's: zero-pad explicitly and crop
/// the rows/columns that no output reads, then convolve with padding 0 (exact fit, no output
/// padding needed).
pub(crate) fn conv2d_composed(
    x: &Tensor,
    w: &Tensor,
    stride: usize,
    padding: usize,
    dilation: usize,
) -> Result<Tensor> {
    let (oh, ow) = conv_out_hw(x, w, stride, padding, dilation)?;
    let k = w.dim(2)?;
    let span = |o: usize| (o - 1) * stride + dilation * (k - 1) + 1;
    let xp = if padding > 0 {
        x.pad_with_zeros(2, padding, padding)?
            .pad_with_zeros(3, padding, padding)?
    } else {
        x.clone()
    };
    let xp = xp.narrow(2, 0, span(oh))?.narrow(3, 0, span(ow))?;
    xp.conv2d(w, 0, stride, dilation, 1)
}

/// Output height and width of a convolution, with the shape checks.
pub(crate) fn conv_out_hw(
    x: &Tensor,
    w: &Tensor,
    stride: usize,
    padding: usize,
    dilation: usize,
) -> Result<(usize, usize)> {
    let (_n, c_in, h, wd) = x.dims4()?;
    let (_c_out, c_in_w, kh, kw) = w.dims4()?;
    if c_in != c_in_w || kh != kw {
        candle_core::bail!(
            "conv2d: input {:?} and weight {:?} do not match (channels, square kernel)",
            x.dims(),
            w.dims()
        );
    }
    if stride == 0 || dilation == 0 {
        candle_core::bail!("conv2d: stride {stride} and dilation {dilation} must be positive");
    }
    let eff = dilation * (kh - 1) + 1;
    if h + 2 * padding < eff || wd + 2 * padding < eff {
        candle_core::bail!(
            "conv2d: input {:?} with padding {padding} is smaller than the dilated kernel {eff}",
            x.dims()
        );
    }
    Ok((
        (h + 2 * padding - eff) / stride + 1,
        (wd + 2 * padding - eff) / stride + 1,
    ))
}

impl Module for Conv2d {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let y = conv2d(x, &self.weight, self.stride, self.padding, self.dilation)?;
        match &self.bias {
            Some(b) => y.broadcast_add(&b.reshape((1, b.dim(0)?, 1, 1))?),
            None => Ok(y),
        }
    }
}
