//! trainer: the camera road segmenter of "Lidar Annotation Is All You Need" (Sharafutdinov et
//! al., 2023) in candle: a PSPNet with a ResNet encoder ([`pspnet`]), the masked BCE loss on
//! projected lidar labels ([`loss`]), the projector's dataset with augmentation ([`data`],
//! [`augment`]), training with checkpoints, exact resume ([`train`]) and a moving average of the weights
//! ([`ema`]), prediction and
//! evaluation ([`eval`]). Layer ops with correct gradients live in [`ops`].
//!
//! GPU: the `cuda` feature forwards to candle's CUDA backend; build it where the CUDA toolkit
//! (`nvcc`) is installed with `cargo build --release --features trainer/cuda` and pass
//! `--device cuda:0` to `roadlabel train` / `predict` / `eval`. It is not built in CI here.

pub mod atomic;
pub mod augment;
pub mod checkpoint;
pub mod data;
pub mod ema;
pub mod eval;
pub mod loss;
pub mod metrics;
pub mod ops;
pub mod optim;
pub mod plot;
pub mod pspnet;
pub mod run_folder;
pub mod synthetic;
pub mod train;
pub mod weights;
