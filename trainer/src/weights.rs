//! The network's variables: trainable parameters vs batch-norm buffers, seeded initialisation,
//! and loading a torchvision-named encoder from safetensors.

use crate::ops;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::VarMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Errors of loading weights.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a valid safetensors file.
    #[error("{path}: not a safetensors file: {msg}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// A tensor has a different shape than the network's variable of that name.
    #[error("{path}: tensor {name} has shape {found:?}, the network expects {expected:?}")]
    Shape {
        /// The file.
        path: PathBuf,
        /// The tensor name (as in the file).
        name: String,
        /// Shape in the file.
        found: Vec<usize>,
        /// Shape of the network's variable.
        expected: Vec<usize>,
    },
    /// A candle error while copying.
    #[error("{path}: {source}")]
    Candle {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: candle_core::Error,
    },
}

/// Variables with their names.
pub type NamedVars = Vec<(String, Var)>;

/// The variables of `varmap` sorted by name, split into trainable parameters (for the optimizer)
/// and buffers (batch-norm running statistics, which the optimizer must not see).
pub fn split_vars(varmap: &VarMap) -> (NamedVars, NamedVars) {
    let data = varmap.data().lock().unwrap_or_else(|e| e.into_inner());
    let sorted: BTreeMap<&String, &Var> = data.iter().collect();
    let mut params = Vec::new();
    let mut buffers = Vec::new();
    for (name, var) in sorted {
        if ops::is_buffer(name) {
            buffers.push((name.clone(), var.clone()));
        } else {
            params.push((name.clone(), var.clone()));
        }
    }
    (params, buffers)
}

/// Number of scalar trainable parameters.
pub fn count_params(varmap: &VarMap) -> usize {
    split_vars(varmap)
        .0
        .iter()
        .map(|(_, v)| v.elem_count())
        .sum()
}

fn name_hash(name: &str) -> u64 {
    // FNV-1a, so that each variable's stream depends on its name only (not on map order).
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Re-initialises every variable from a seed, so that a run is reproducible (candle's own
/// initialisers draw from an unseeded generator), with smp's and torchvision's schemes: encoder
/// convs Kaiming-normal with fan-out and ReLU gain (`std = sqrt(2 / (c_out k k))`, torchvision's
/// ResNet); decoder convs Kaiming-uniform with fan-in (`bound = sqrt(6 / (c_in k k))`, smp's
/// `initialize_decoder`); head convs Xavier-uniform (`bound = sqrt(6 / (fan_in + fan_out))`,
/// smp's `initialize_head`); 1-D `weight` (batch-norm scale) 1; every `bias` 0;
/// `running_mean` 0; `running_var` 1.
pub fn init_seeded(varmap: &VarMap, seed: u64) -> candle_core::Result<()> {
    let data = varmap.data().lock().unwrap_or_else(|e| e.into_inner());
    for (name, var) in data.iter() {
        let dims = var.dims().to_vec();
        let n = var.elem_count();
        let last = name.rsplit('.').next().unwrap_or(name);
        let values: Vec<f32> = if dims.len() == 4 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ name_hash(name));
            let rf = (dims[2] * dims[3]) as f64;
            let (fan_in, fan_out) = (dims[1] as f64 * rf, dims[0] as f64 * rf);
            if name.starts_with("encoder.") {
                let std = (2.0 / fan_out).sqrt();
                (0..n).map(|_| (normal(&mut rng) * std) as f32).collect()
            } else {
                let bound = if name.starts_with("segmentation_head.") {
                    (6.0 / (fan_in + fan_out)).sqrt()
                } else {
                    (6.0 / fan_in).sqrt()
                };
                (0..n)
                    .map(|_| rng.gen_range(-bound..bound) as f32)
                    .collect()
            }
        } else if last == "weight" || last == "running_var" {
            vec![1.0; n]
        } else {
            vec![0.0; n]
        };
        let t = Tensor::from_vec(values, dims, var.device())?.to_dtype(var.dtype())?;
        var.set(&t)?;
    }
    Ok(())
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller.
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// What loading an encoder file did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LoadReport {
    /// Tensors copied into the network (file names).
    pub loaded: Vec<String>,
    /// Encoder variables the file did not provide (network names without `encoder.`); they keep
    /// their initial values.
    pub missing: Vec<String>,
    /// Tensors of the file that the network has no place for (file names).
    pub unexpected: Vec<String>,
    /// Tensors of torchvision's ResNet the network does not use at encoder depth 3 (`layer3.*`,
    /// `layer4.*`, `fc.*`, `num_batches_tracked`): ignored, not an error.
    pub unused: Vec<String>,
}

/// Loads a torchvision-named ResNet state dict (safetensors: `conv1.weight`, `bn1.running_mean`,
/// `layer1.0.conv1.weight`, ...) into the variables `encoder.*` of `varmap`. Shapes must match;
/// tensors of any float dtype are converted.
pub fn load_encoder_weights(varmap: &VarMap, path: &Path) -> Result<LoadReport, WeightsError> {
    let bytes = std::fs::read(path).map_err(|source| WeightsError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let tensors = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu).map_err(|e| {
        WeightsError::Format {
            path: path.to_path_buf(),
            msg: e.to_string(),
        }
    })?;
    let data = varmap.data().lock().unwrap_or_else(|e| e.into_inner());
    let mut report = LoadReport::default();
    let mut names: Vec<&String> = tensors.keys().collect();
    names.sort();
    for name in names {
        let t = &tensors[name];
        let full = format!("encoder.{name}");
        match data.get(&full) {
            Some(var) => {
                if t.dims() != var.dims() {
                    return Err(WeightsError::Shape {
                        path: path.to_path_buf(),
                        name: name.clone(),
                        found: t.dims().to_vec(),
                        expected: var.dims().to_vec(),
                    });
                }
                let c = |source| WeightsError::Candle {
                    path: path.to_path_buf(),
                    source,
                };
                let t = t.to_dtype(DType::F32).and_then(|t| t.to_dtype(var.dtype()));
                let t = t.and_then(|t| t.to_device(var.device())).map_err(c)?;
                var.set(&t).map_err(c)?;
                report.loaded.push(name.clone());
            }
            None => {
                let unused = name.starts_with("layer3.")
                    || name.starts_with("layer4.")
                    || name.starts_with("fc.")
                    || name.ends_with("num_batches_tracked");
                if unused {
                    report.unused.push(name.clone());
                } else {
                    report.unexpected.push(name.clone());
                }
            }
        }
    }
    let mut missing: Vec<String> = data
        .keys()
        .filter_map(|k| k.strip_prefix("encoder."))
        .filter(|k| !tensors.contains_key(*k))
        .map(str::to_string)
        .collect();
    missing.sort();
    report.missing = missing;
    Ok(report)
}
