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
    /// The file does not provide every encoder tensor with the network's shape, or holds
    /// tensors the encoder has no place for (another architecture): nothing was loaded.
    #[error("{path}: {}; nothing loaded", .report.problems())]
    Incomplete {
        /// The file.
        path: PathBuf,
        /// What matching the file against the encoder found.
        report: Box<LoadReport>,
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

/// A tensor whose shape differs from the network's variable of that name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mismatch {
    /// The tensor's name in the file.
    pub name: String,
    /// Its shape in the file.
    pub found: Vec<usize>,
    /// The shape of the network's variable.
    pub expected: Vec<usize>,
}

/// What matching an encoder file against the network found (and, when it is complete, loaded).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LoadReport {
    /// Encoder variables of the network.
    pub total: usize,
    /// Tensors copied into the network (file names), sorted.
    pub loaded: Vec<String>,
    /// Encoder variables the file does not provide (network names without `encoder.`), sorted.
    pub missing: Vec<String>,
    /// Tensors of the file with another shape than the network's variable, sorted by name.
    pub mismatched: Vec<Mismatch>,
    /// Encoder tensors of the file that the network has no place for (file names), sorted:
    /// another architecture (resnet34's `layer1.2.*` offered to a resnet18).
    pub unexpected: Vec<String>,
    /// Tensors the network does not use, ignored (file names): torchvision's `layer3.*`,
    /// `layer4.*`, `fc.*` and `num_batches_tracked` at encoder depth 3, and the `decoder.*` and
    /// `segmentation_head.*` of a whole smp model.
    pub unused: Vec<String>,
}

impl LoadReport {
    /// Whether every encoder variable is provided with its shape and nothing is unexpected.
    pub fn is_complete(&self) -> bool {
        self.missing.is_empty() && self.mismatched.is_empty() && self.unexpected.is_empty()
    }

    /// What is wrong, naming the first tensor of each kind of problem.
    pub fn problems(&self) -> String {
        let matched = self.total - self.missing.len() - self.mismatched.len();
        let mut parts = vec![format!(
            "{matched} of the encoder's {} tensors match",
            self.total
        )];
        if let Some(m) = self.missing.first() {
            parts.push(format!("{} missing, the first `{m}`", self.missing.len()));
        }
        if let Some(m) = self.mismatched.first() {
            parts.push(format!(
                "{} with another shape, the first `{}` of shape {:?} (the network expects {:?})",
                self.mismatched.len(),
                m.name,
                m.found,
                m.expected
            ));
        }
        if let Some(u) = self.unexpected.first() {
            parts.push(format!(
                "{} the encoder has no place for, the first `{u}` (weights of another architecture?)",
                self.unexpected.len()
            ));
        }
        parts.join("; ")
    }
}

/// Whether a tensor of a torchvision ResNet or smp model file is one the network does not use.
fn is_unused(file_name: &str, net_name: &str) -> bool {
    file_name.starts_with("decoder.")
        || file_name.starts_with("segmentation_head.")
        || net_name.starts_with("layer3.")
        || net_name.starts_with("layer4.")
        || net_name.starts_with("fc.")
        || net_name.ends_with("num_batches_tracked")
}

/// Matches the file's tensors to the encoder variables of `data` (names without `encoder.`).
fn match_tensors(
    data: &std::collections::HashMap<String, Var>,
    tensors: &std::collections::HashMap<String, Tensor>,
) -> (LoadReport, Vec<(String, String)>) {
    let mut report = LoadReport {
        total: data.keys().filter(|k| k.starts_with("encoder.")).count(),
        ..LoadReport::default()
    };
    let mut names: Vec<&String> = tensors.keys().collect();
    names.sort();
    // (file name, network variable name) of every tensor to copy.
    let mut pairs: Vec<(String, String)> = Vec::new();
    let mut provided = std::collections::HashSet::new();
    for name in names {
        let net_name = name.strip_prefix("encoder.").unwrap_or(name);
        let full = format!("encoder.{net_name}");
        match data.get(&full) {
            Some(var) if provided.insert(full.clone()) => {
                let t = &tensors[name];
                if t.dims() == var.dims() {
                    pairs.push((name.clone(), full));
                } else {
                    report.mismatched.push(Mismatch {
                        name: name.clone(),
                        found: t.dims().to_vec(),
                        expected: var.dims().to_vec(),
                    });
                }
            }
            // The same variable twice (`conv1.weight` and `encoder.conv1.weight`).
            Some(_) => report.unexpected.push(name.clone()),
            None if is_unused(name, net_name) => report.unused.push(name.clone()),
            None => report.unexpected.push(name.clone()),
        }
    }
    let mut missing: Vec<String> = data
        .keys()
        .filter(|k| k.starts_with("encoder.") && !provided.contains(*k))
        .filter_map(|k| k.strip_prefix("encoder."))
        .map(str::to_string)
        .collect();
    missing.sort();
    report.missing = missing;
    (report, pairs)
}

/// Loads a ResNet encoder from safetensors into the variables `encoder.*` of `varmap`: tensors
/// named as torchvision's state dict (`conv1.weight`, `bn1.running_mean`,
/// `layer1.0.conv1.weight`, ...) or as smp's (`encoder.conv1.weight`, ...; a whole smp model's
/// decoder and head are ignored). All or nothing: unless the file provides every encoder
/// variable with its shape and no encoder tensor the network lacks, nothing is copied and the
/// error names the first missing, mismatched and unexpected tensor. Tensors of any float dtype
/// are converted.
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
    let (mut report, pairs) = match_tensors(&data, &tensors);
    if !report.is_complete() {
        return Err(WeightsError::Incomplete {
            path: path.to_path_buf(),
            report: Box::new(report),
        });
    }
    let c = |source| WeightsError::Candle {
        path: path.to_path_buf(),
        source,
    };
    for (name, full) in pairs {
        let var = &data[&full];
        let t = tensors[&name]
            .to_dtype(DType::F32)
            .and_then(|t| t.to_dtype(var.dtype()))
            .and_then(|t| t.to_device(var.device()))
            .map_err(c)?;
        var.set(&t).map_err(c)?;
        report.loaded.push(name);
    }
    Ok(report)
}
