//! PSPNet: Pyramid Scene Parsing Network (Zhao, Shi, Qi, Wang, Jia, CVPR 2017), in the
//! configuration of "Lidar Annotation Is All You Need" (segmentation_models_pytorch 0.3.2
//! `PSPNet(encoder_name="resnet34", encoder_depth=3, psp_out_channels=512, psp_dropout=0.2,
//! upsampling=8, classes=1)`).
//!
//! - Encoder: a torchvision ResNet (18/34 with BasicBlock, 50 with Bottleneck) cut after
//!   `layer2` (encoder depth 3: stem, `layer1`, `layer2`), output stride 8, no dilation.
//!   Parameter names are torchvision's under the prefix `encoder.` (`encoder.conv1.weight`,
//!   `encoder.layer1.0.bn1.running_mean`, `encoder.layer2.0.downsample.0.weight`, ...).
//! - Pyramid pooling on the encoder output (`C` channels): for bins 1, 2, 3, 6, adaptive average
//!   pooling, 1x1 conv to `C/4` channels + BN + ReLU (the 1x1 bin has no BN and a conv bias, as
//!   smp), bilinear upsampling back (align_corners true, as smp), concatenation with the input
//!   (`2C` channels), 1x1 conv to `psp_channels` + BN + ReLU, channel dropout (`Dropout2d`).
//! - Head: 3x3 conv to one logit, bilinear upsampling by 8 (`UpsamplingBilinear2d`, align
//!   corners true).
//!
//! Names of the decoder and head follow smp (`decoder.psp.blocks.0.pool.1.0.weight`,
//! `decoder.conv.0.weight`, `segmentation_head.0.weight`), so an smp checkpoint converted to
//! safetensors loads as it is.

use crate::ops::{self, BatchNorm2d, Conv2d};
use candle_core::{DType, Device, Module, ModuleT, Result, Tensor};
use candle_nn::VarBuilder;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};

/// The ResNet variant of the encoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Encoder {
    /// ResNet-18: BasicBlock, `layer1` 2 blocks, `layer2` 2 blocks; 128 output channels.
    Resnet18,
    /// ResNet-34: BasicBlock, `layer1` 3 blocks, `layer2` 4 blocks; 128 output channels (the paper's).
    #[default]
    Resnet34,
    /// ResNet-50: Bottleneck, `layer1` 3 blocks, `layer2` 4 blocks; 512 output channels.
    Resnet50,
}

impl Encoder {
    /// Parses `resnet18`, `resnet34` or `resnet50`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "resnet18" => Some(Self::Resnet18),
            "resnet34" => Some(Self::Resnet34),
            "resnet50" => Some(Self::Resnet50),
            _ => None,
        }
    }

    /// The name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Resnet18 => "resnet18",
            Self::Resnet34 => "resnet34",
            Self::Resnet50 => "resnet50",
        }
    }

    fn blocks(self) -> [usize; 2] {
        match self {
            Self::Resnet18 => [2, 2],
            Self::Resnet34 | Self::Resnet50 => [3, 4],
        }
    }

    fn bottleneck(self) -> bool {
        matches!(self, Self::Resnet50)
    }

    /// Channels of the encoder output (`layer2`).
    pub fn out_channels(self) -> usize {
        if self.bottleneck() {
            512
        } else {
            128
        }
    }
}

/// Architecture of the PSPNet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Config {
    /// ResNet encoder. Default `resnet34` (the paper's).
    pub encoder: Encoder,
    /// Output channels of the pyramid pooling module (count). Default 512.
    pub psp_channels: usize,
    /// Channel-dropout probability after the pyramid module (0..1). Default 0.2.
    pub dropout: f64,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            encoder: Encoder::Resnet34,
            psp_channels: 512,
            dropout: 0.2,
        }
    }
}

/// Downsampling of the whole network: input sizes must be multiples of this (pixels).
pub const STRIDE: usize = 8;

/// Bilinear resize with `align_corners = true` (as smp's PSP blocks and
/// `nn.UpsamplingBilinear2d`), as two interpolation matrices: `M_h x M_w^T`. Exact and
/// differentiable through `broadcast_matmul`.
pub fn resize_bilinear_align_corners(x: &Tensor, out_h: usize, out_w: usize) -> Result<Tensor> {
    let (_, _, h, w) = x.dims4()?;
    if h == out_h && w == out_w {
        return Ok(x.clone());
    }
    let mh = interp_matrix(h, out_h, x.device(), x.dtype())?; // (out_h, h)
    let mw = interp_matrix(w, out_w, x.device(), x.dtype())?.t()?; // (w, out_w)
    let y = x.broadcast_matmul(&mw)?; // (n, c, h, out_w)
    mh.broadcast_matmul(&y)
}

/// `(out, inp)` matrix of align-corners bilinear weights.
fn interp_matrix(inp: usize, out: usize, dev: &Device, dt: DType) -> Result<Tensor> {
    let mut m = vec![0f32; out * inp];
    for i in 0..out {
        let src = if out > 1 {
            i as f64 * (inp as f64 - 1.0) / (out as f64 - 1.0)
        } else {
            0.0
        };
        let i0 = (src.floor() as usize).min(inp - 1);
        let i1 = (i0 + 1).min(inp - 1);
        let f = (src - i0 as f64) as f32;
        m[i * inp + i0] += 1.0 - f;
        m[i * inp + i1] += f;
    }
    Tensor::from_vec(m, (out, inp), dev)?.to_dtype(dt)
}

/// A convolution followed by batch norm (the torchvision `convN`/`bnN` pairs).
#[derive(Debug, Clone)]
struct ConvBn {
    conv: Conv2d,
    bn: BatchNorm2d,
}

impl ConvBn {
    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        self.bn.forward_t(&self.conv.forward(x)?, train)
    }
}

#[allow(clippy::too_many_arguments)]
fn conv_bn(
    vb: &VarBuilder,
    conv: &str,
    bn: &str,
    c_in: usize,
    c_out: usize,
    k: usize,
    stride: usize,
    pad: usize,
) -> Result<ConvBn> {
    Ok(ConvBn {
        conv: Conv2d::new(vb.pp(conv), c_in, c_out, k, stride, pad, 1, false)?,
        bn: BatchNorm2d::new(vb.pp(bn), c_out)?,
    })
}

/// A ResNet residual block: BasicBlock (two 3x3) or Bottleneck (1x1, 3x3 with the stride, 1x1
/// with expansion 4), with an optional 1x1-conv + BN `downsample` shortcut.
#[derive(Debug, Clone)]
pub struct ResBlock {
    convs: Vec<ConvBn>,
    downsample: Option<ConvBn>,
}

impl ResBlock {
    /// torchvision's `BasicBlock(c_in, planes, stride)` under `vb` (e.g. `layer1.0`).
    pub fn basic(vb: VarBuilder, c_in: usize, planes: usize, stride: usize) -> Result<Self> {
        let convs = vec![
            conv_bn(&vb, "conv1", "bn1", c_in, planes, 3, stride, 1)?,
            conv_bn(&vb, "conv2", "bn2", planes, planes, 3, 1, 1)?,
        ];
        let downsample = if stride != 1 || c_in != planes {
            Some(conv_bn(
                &vb,
                "downsample.0",
                "downsample.1",
                c_in,
                planes,
                1,
                stride,
                0,
            )?)
        } else {
            None
        };
        Ok(Self { convs, downsample })
    }

    /// torchvision's `Bottleneck(c_in, planes, stride)` (output `4 * planes` channels).
    pub fn bottleneck(vb: VarBuilder, c_in: usize, planes: usize, stride: usize) -> Result<Self> {
        let out = planes * 4;
        let convs = vec![
            conv_bn(&vb, "conv1", "bn1", c_in, planes, 1, 1, 0)?,
            conv_bn(&vb, "conv2", "bn2", planes, planes, 3, stride, 1)?,
            conv_bn(&vb, "conv3", "bn3", planes, out, 1, 1, 0)?,
        ];
        let downsample = if stride != 1 || c_in != out {
            Some(conv_bn(
                &vb,
                "downsample.0",
                "downsample.1",
                c_in,
                out,
                1,
                stride,
                0,
            )?)
        } else {
            None
        };
        Ok(Self { convs, downsample })
    }
}

impl ModuleT for ResBlock {
    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        let mut y = x.clone();
        let last = self.convs.len() - 1;
        for (i, c) in self.convs.iter().enumerate() {
            y = c.forward_t(&y, train)?;
            if i != last {
                y = ops::relu(&y)?;
            }
        }
        let shortcut = match &self.downsample {
            Some(d) => d.forward_t(x, train)?,
            None => x.clone(),
        };
        ops::relu(&(y + shortcut)?)
    }
}

/// The ResNet encoder up to `layer2` (output stride 8).
#[derive(Debug, Clone)]
pub struct ResNetEncoder {
    stem: ConvBn,
    layers: Vec<Vec<ResBlock>>,
}

impl ResNetEncoder {
    /// Builds the encoder under `vb` with torchvision names (`conv1`, `bn1`, `layer1.0...`).
    pub fn new(vb: VarBuilder, encoder: Encoder) -> Result<Self> {
        let stem = conv_bn(&vb, "conv1", "bn1", 3, 64, 7, 2, 3)?;
        let mut c_in = 64;
        let mut layers = Vec::new();
        for (li, (&n, planes)) in encoder.blocks().iter().zip([64usize, 128]).enumerate() {
            let lvb = vb.pp(format!("layer{}", li + 1));
            let mut blocks = Vec::new();
            for bi in 0..n {
                let stride = if li > 0 && bi == 0 { 2 } else { 1 };
                let b = if encoder.bottleneck() {
                    let b = ResBlock::bottleneck(lvb.pp(bi.to_string()), c_in, planes, stride)?;
                    c_in = planes * 4;
                    b
                } else {
                    let b = ResBlock::basic(lvb.pp(bi.to_string()), c_in, planes, stride)?;
                    c_in = planes;
                    b
                };
                blocks.push(b);
            }
            layers.push(blocks);
        }
        Ok(Self { stem, layers })
    }
}

impl ModuleT for ResNetEncoder {
    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        let mut y = ops::relu(&self.stem.forward_t(x, train)?)?;
        y = ops::max_pool_3x3_s2_p1(&y)?;
        for layer in &self.layers {
            for b in layer {
                y = b.forward_t(&y, train)?;
            }
        }
        Ok(y)
    }
}

/// The pyramid pooling module (smp's `PSPModule`): bins 1, 2, 3, 6 concatenated with the input.
#[derive(Debug, Clone)]
pub struct PyramidPooling {
    blocks: Vec<(usize, Conv2d, Option<BatchNorm2d>)>,
}

/// The pyramid's bin counts per side.
pub const BINS: [usize; 4] = [1, 2, 3, 6];

impl PyramidPooling {
    /// Builds the module for `c` input channels under `vb` (`blocks.{i}.pool.1.{0,1}`).
    pub fn new(vb: VarBuilder, c: usize) -> Result<Self> {
        let out = c / BINS.len();
        let mut blocks = Vec::new();
        for (i, &bins) in BINS.iter().enumerate() {
            let bvb = vb.pp(format!("blocks.{i}.pool.1"));
            let use_bn = bins != 1;
            let conv = Conv2d::new(bvb.pp("0"), c, out, 1, 1, 0, 1, !use_bn)?;
            let bn = if use_bn {
                Some(BatchNorm2d::new(bvb.pp("1"), out)?)
            } else {
                None
            };
            blocks.push((bins, conv, bn));
        }
        Ok(Self { blocks })
    }
}

impl ModuleT for PyramidPooling {
    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        let (_, _, h, w) = x.dims4()?;
        let mut xs = Vec::with_capacity(self.blocks.len() + 1);
        for (bins, conv, bn) in &self.blocks {
            let mut y = conv.forward(&ops::adaptive_avg_pool(x, *bins)?)?;
            if let Some(bn) = bn {
                y = bn.forward_t(&y, train)?;
            }
            y = ops::relu(&y)?;
            xs.push(resize_bilinear_align_corners(&y, h, w)?);
        }
        xs.push(x.clone());
        Tensor::cat(&xs, 1)
    }
}

/// The whole network: image `(n, 3, h, w)` (ImageNet-normalised, `h` and `w` multiples of
/// [`STRIDE`]) to road logits `(n, 1, h, w)`.
#[derive(Debug)]
pub struct PspNet {
    cfg: Config,
    encoder: ResNetEncoder,
    psp: PyramidPooling,
    conv: ConvBn,
    head: Conv2d,
    /// Counter of the seeded channel-dropout stream (part of the checkpointed RNG state).
    dropout_draws: AtomicU64,
    dropout_seed: u64,
}

impl PspNet {
    /// Builds the network under `vb` (names `encoder.*`, `decoder.*`, `segmentation_head.*`).
    /// `seed` drives the channel-dropout masks.
    pub fn new(vb: VarBuilder, cfg: &Config, seed: u64) -> Result<Self> {
        let c = cfg.encoder.out_channels();
        let encoder = ResNetEncoder::new(vb.pp("encoder"), cfg.encoder)?;
        let dvb = vb.pp("decoder");
        let psp = PyramidPooling::new(dvb.pp("psp"), c)?;
        let conv = conv_bn(&dvb, "conv.0", "conv.1", 2 * c, cfg.psp_channels, 1, 1, 0)?;
        let head = Conv2d::new(
            vb.pp("segmentation_head.0"),
            cfg.psp_channels,
            1,
            3,
            1,
            1,
            1,
            true,
        )?;
        Ok(Self {
            cfg: cfg.clone(),
            encoder,
            psp,
            conv,
            head,
            dropout_draws: AtomicU64::new(0),
            dropout_seed: seed,
        })
    }

    /// The architecture.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Number of dropout masks drawn so far (restore with [`PspNet::set_dropout_draws`] to
    /// continue the same random stream after a resume).
    pub fn dropout_draws(&self) -> u64 {
        self.dropout_draws.load(Ordering::SeqCst)
    }

    /// Sets the dropout stream position.
    pub fn set_dropout_draws(&self, n: u64) {
        self.dropout_draws.store(n, Ordering::SeqCst)
    }

    /// PyTorch's `Dropout2d`: zeroes whole channels with probability `p`, scales the others by
    /// `1 / (1 - p)`; masks from a ChaCha stream seeded by (seed, draw index).
    fn dropout2d(&self, x: &Tensor) -> Result<Tensor> {
        let p = self.cfg.dropout;
        if p <= 0.0 {
            return Ok(x.clone());
        }
        let (n, c, _, _) = x.dims4()?;
        let draw = self.dropout_draws.fetch_add(1, Ordering::SeqCst);
        let mut rng = ChaCha8Rng::seed_from_u64(self.dropout_seed ^ 0x9E37_79B9_7F4A_7C15);
        rng.set_stream(draw);
        let scale = if p < 1.0 { 1.0 / (1.0 - p) } else { 0.0 };
        let m: Vec<f32> = (0..n * c)
            .map(|_| {
                if rng.gen::<f64>() < p {
                    0.0
                } else {
                    scale as f32
                }
            })
            .collect();
        let m = Tensor::from_vec(m, (n, c, 1, 1), x.device())?.to_dtype(x.dtype())?;
        x.broadcast_mul(&m)
    }
}

impl ModuleT for PspNet {
    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        let (_, c, h, w) = x.dims4()?;
        if c != 3 || h % STRIDE != 0 || w % STRIDE != 0 || h == 0 || w == 0 {
            candle_core::bail!(
                "PSPNet: input {:?} must be (n, 3, h, w) with h and w positive multiples of {STRIDE}",
                x.dims()
            );
        }
        let f = self.encoder.forward_t(x, train)?;
        let y = self.psp.forward_t(&f, train)?;
        let mut y = ops::relu(&self.conv.forward_t(&y, train)?)?;
        if train {
            y = self.dropout2d(&y)?;
        }
        let y = self.head.forward(&y)?;
        resize_bilinear_align_corners(&y, h, w)
    }
}
