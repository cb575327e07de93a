//! Checkpoints: one safetensors file with the network's variables (parameters and batch-norm
//! buffers, under their own names), the optimizer moments (`adam.m.*`, `adam.v.*`) and a JSON
//! metadata entry `roadlabel` ([`Meta`]: epoch, step, seeds and RNG positions, architecture).
//! Written atomically.

use crate::pspnet::Config;
use candle_core::{Device, Tensor, Var};
use candle_nn::VarMap;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Errors of checkpoint files.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading or writing failed.
    #[error("{path}: {msg}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// The file lacks a tensor the network needs, or has the wrong shape.
    #[error("{path}: {msg}")]
    Content {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
}

/// What a checkpoint records besides tensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Epochs completed.
    pub epochs_done: usize,
    /// Optimizer steps taken.
    pub step: u64,
    /// The run seed (shuffling, augmentation and negatives derive from it and the epoch).
    pub seed: u64,
    /// Position of the network's dropout stream.
    pub dropout_draws: u64,
    /// Best validation per-image-mean IoU so far (-1 when never validated).
    pub best_iou: f64,
    /// Architecture.
    pub model: Config,
    /// Network input width the model was trained at (pixels).
    pub width: u32,
    /// Network input height (pixels).
    pub height: u32,
    /// Whether the variables under their own names are the moving average of the weights
    /// ([`crate::ema`]), the ones to predict with; the optimizer's own iterate is then stored
    /// under `train.<name>` (for resuming). Absent in older files: false.
    #[serde(default)]
    pub ema: bool,
}

/// Prefix of the optimizer's iterate in a checkpoint whose variables are the moving average.
pub const TRAIN_PREFIX: &str = "train.";

const META_KEY: &str = "roadlabel";

/// Writes `path` atomically (`path.tmp`, then rename) with the variables of `varmap`, the extra
/// tensors (optimizer state) and `meta`.
pub fn save(
    path: &Path,
    varmap: &VarMap,
    extra: &HashMap<String, Tensor>,
    meta: &Meta,
) -> Result<(), CheckpointError> {
    let err = |msg: String| CheckpointError::Io {
        path: path.to_path_buf(),
        msg,
    };
    let mut all: Vec<(String, Tensor)> = {
        let data = varmap.data().lock().unwrap_or_else(|e| e.into_inner());
        data.iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
            .collect()
    };
    all.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
    all.sort_by(|a, b| a.0.cmp(&b.0));
    let json = serde_json::to_string(meta).map_err(|e| err(e.to_string()))?;
    let md = HashMap::from([(META_KEY.to_string(), json)]);
    let tmp = path.with_extension("safetensors.tmp");
    safetensors::serialize_to_file(all, Some(md), &tmp)
        .map_err(|e| err(format!("cannot write: {e}")))?;
    std::fs::rename(&tmp, path).map_err(|e| err(format!("cannot rename {}: {e}", tmp.display())))
}

/// Reads a checkpoint: all tensors (on the CPU) and its metadata.
pub fn load(path: &Path) -> Result<(HashMap<String, Tensor>, Meta), CheckpointError> {
    let io = |msg: String| CheckpointError::Io {
        path: path.to_path_buf(),
        msg,
    };
    let bytes = std::fs::read(path).map_err(|e| io(format!("cannot read: {e}")))?;
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes)
        .map_err(|e| io(format!("not a safetensors file: {e}")))?;
    let json = header
        .metadata()
        .as_ref()
        .and_then(|m| m.get(META_KEY))
        .ok_or_else(|| {
            io(format!(
                "no '{META_KEY}' metadata: not a roadlabel checkpoint"
            ))
        })?;
    let meta: Meta = serde_json::from_str(json).map_err(|e| io(format!("bad metadata: {e}")))?;
    let tensors = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu)
        .map_err(|e| io(e.to_string()))?;
    Ok((tensors, meta))
}

/// Copies the checkpoint's tensors into every variable of `varmap` (all must be present with
/// their shapes).
pub fn restore_vars(
    path: &Path,
    varmap: &VarMap,
    tensors: &HashMap<String, Tensor>,
) -> Result<(), CheckpointError> {
    restore_vars_prefixed(path, varmap, tensors, "")
}

/// As [`restore_vars`], reading variable `name` from the tensor `<prefix><name>`.
pub fn restore_vars_prefixed(
    path: &Path,
    varmap: &VarMap,
    tensors: &HashMap<String, Tensor>,
    prefix: &str,
) -> Result<(), CheckpointError> {
    let data = varmap.data().lock().unwrap_or_else(|e| e.into_inner());
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names {
        let var = &data[name];
        let key = format!("{prefix}{name}");
        let t = tensor_for(path, tensors, &key, var)?;
        var.set(&t).map_err(|e| CheckpointError::Content {
            path: path.to_path_buf(),
            msg: format!("{key}: {e}"),
        })?;
    }
    Ok(())
}

/// The checkpoint's tensor `key` (of the file `path`), checked against the shape of `var` and
/// converted to its dtype and device; an error naming the file and the tensor when it is
/// missing or shaped otherwise.
pub fn tensor_for(
    path: &Path,
    tensors: &HashMap<String, Tensor>,
    key: &str,
    var: &Var,
) -> Result<Tensor, CheckpointError> {
    let content = |msg: String| CheckpointError::Content {
        path: path.to_path_buf(),
        msg,
    };
    let t = tensors
        .get(key)
        .ok_or_else(|| content(format!("missing tensor {key}")))?;
    if t.dims() != var.dims() {
        return Err(content(format!(
            "tensor {key} has shape {:?}, the network expects {:?}",
            t.dims(),
            var.dims()
        )));
    }
    t.to_dtype(var.dtype())
        .and_then(|t| t.to_device(var.device()))
        .map_err(|e| content(format!("{key}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tensor_for_names_the_file_and_the_tensor() {
        let path = Path::new("/runs/a/last.safetensors");
        let var = Var::zeros((2, 3), candle_core::DType::F32, &Device::Cpu).unwrap();
        let tensors: HashMap<String, Tensor> = [
            (
                "ok".to_string(),
                Tensor::ones((2, 3), candle_core::DType::F64, &Device::Cpu).unwrap(),
            ),
            (
                "flat".to_string(),
                Tensor::ones(6, candle_core::DType::F32, &Device::Cpu).unwrap(),
            ),
        ]
        .into();
        let t = tensor_for(path, &tensors, "ok", &var).unwrap();
        assert_eq!(
            (t.dims(), t.dtype()),
            (&[2usize, 3][..], candle_core::DType::F32)
        );
        for (key, want) in [
            ("gone", "missing tensor gone"),
            ("flat", "tensor flat has shape [6]"),
        ] {
            let e = tensor_for(path, &tensors, key, &var)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("/runs/a/last.safetensors") && e.contains(want),
                "{e}"
            );
        }
    }
}
