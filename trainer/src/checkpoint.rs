//! Checkpoints: one safetensors file with the network's variables (parameters and batch-norm
//! buffers, under their own names), the optimizer moments (`adam.m.*`, `adam.v.*`) and a JSON
//! metadata entry `roadlabel` ([`Meta`]: epoch, step, seeds and RNG positions, architecture,
//! which epoch is the best). Written atomically ([`crate::atomic`]); a file with a NaN or
//! infinite value is neither written nor loaded.

use crate::pspnet::Config;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::VarMap;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Read;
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
    /// A tensor holds NaN or infinite values.
    #[error("{path}: tensor {tensor} holds non-finite values ({nan} NaN, {inf} infinite)")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The tensor.
        tensor: String,
        /// Its NaN values.
        nan: usize,
        /// Its infinite values.
        inf: usize,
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
    /// The epoch (0-based) whose weights `best.safetensors` holds, the one `best_iou` was
    /// measured at (so that file's `epochs_done` is this plus 1). Absent in older files.
    #[serde(default)]
    pub best_epoch: Option<usize>,
}

/// Prefix of the optimizer's iterate in a checkpoint whose variables are the moving average.
pub const TRAIN_PREFIX: &str = "train.";

const META_KEY: &str = "roadlabel";

/// The bytes of a checkpoint file with the variables of `varmap`, the extra tensors (optimizer
/// state) and `meta`; refused (naming `path`, the file they are for, and the tensor) when a
/// tensor holds a NaN or infinite value.
pub fn encode(
    path: &Path,
    varmap: &VarMap,
    extra: &HashMap<String, Tensor>,
    meta: &Meta,
) -> Result<Vec<u8>, CheckpointError> {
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
    check_finite(path, all.iter().map(|(k, t)| (k.as_str(), t)))?;
    let json = serde_json::to_string(meta).map_err(|e| err(e.to_string()))?;
    let md = HashMap::from([(META_KEY.to_string(), json)]);
    safetensors::serialize(all, Some(md)).map_err(|e| err(format!("cannot encode: {e}")))
}

/// Writes checkpoint bytes ([`encode`]) to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), CheckpointError> {
    crate::atomic::write_atomic(path, bytes).map_err(|e| CheckpointError::Io {
        path: path.to_path_buf(),
        msg: format!("cannot write: {e}"),
    })
}

/// Writes `path` atomically with the variables of `varmap`, the extra tensors (optimizer
/// state) and `meta` ([`encode`], then [`write`]).
pub fn save(
    path: &Path,
    varmap: &VarMap,
    extra: &HashMap<String, Tensor>,
    meta: &Meta,
) -> Result<(), CheckpointError> {
    write(path, &encode(path, varmap, extra, meta)?)
}

/// The first tensor (in the order given) with a NaN or infinite value, as an error naming
/// `path` and the tensor with its counts. Tensors of integer types pass.
pub fn check_finite<'a>(
    path: &Path,
    tensors: impl IntoIterator<Item = (&'a str, &'a Tensor)>,
) -> Result<(), CheckpointError> {
    let content = |msg: String| CheckpointError::Content {
        path: path.to_path_buf(),
        msg,
    };
    for (name, t) in tensors {
        if !t.dtype().is_float() {
            continue;
        }
        // 0 x is 0 for every finite x and NaN otherwise, so the sum is 0 exactly when all
        // values are finite; the counts are only taken for the message.
        let sum = t
            .affine(0.0, 0.0)
            .and_then(|d| d.sum_all())
            .and_then(|s| s.to_dtype(DType::F64))
            .and_then(|s| s.to_scalar::<f64>())
            .map_err(|e| content(format!("{name}: {e}")))?;
        if sum == 0.0 {
            continue;
        }
        let v = t
            .flatten_all()
            .and_then(|f| f.to_dtype(DType::F64))
            .and_then(|f| f.to_vec1::<f64>())
            .map_err(|e| content(format!("{name}: {e}")))?;
        return Err(CheckpointError::NonFinite {
            path: path.to_path_buf(),
            tensor: name.to_string(),
            nan: v.iter().filter(|x| x.is_nan()).count(),
            inf: v.iter().filter(|x| x.is_infinite()).count(),
        });
    }
    Ok(())
}

/// Reads a checkpoint: all tensors (on the CPU) and its metadata. A file with a NaN or
/// infinite value is refused ([`CheckpointError::NonFinite`]).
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
    let mut names: Vec<&String> = tensors.keys().collect();
    names.sort();
    check_finite(path, names.into_iter().map(|k| (k.as_str(), &tensors[k])))?;
    Ok((tensors, meta))
}

/// Reads only the metadata of a checkpoint (its header), not its tensors.
pub fn read_meta(path: &Path) -> Result<Meta, CheckpointError> {
    let io = |msg: String| CheckpointError::Io {
        path: path.to_path_buf(),
        msg,
    };
    let mut f = std::fs::File::open(path).map_err(|e| io(format!("cannot read: {e}")))?;
    let mut n = [0u8; 8];
    f.read_exact(&mut n)
        .map_err(|e| io(format!("not a safetensors file: {e}")))?;
    let n = u64::from_le_bytes(n);
    let len = f.metadata().map_err(|e| io(e.to_string()))?.len();
    if n > len.saturating_sub(8) || n > 100_000_000 {
        return Err(io(format!(
            "not a safetensors file: header of {n} bytes in a file of {len}"
        )));
    }
    let mut header = vec![0u8; n as usize];
    f.read_exact(&mut header)
        .map_err(|e| io(format!("cannot read the header: {e}")))?;
    let header: HashMap<String, serde_json::Value> =
        serde_json::from_slice(&header).map_err(|e| io(format!("bad header: {e}")))?;
    let json = header
        .get("__metadata__")
        .and_then(|m| m.get(META_KEY))
        .and_then(|j| j.as_str())
        .ok_or_else(|| {
            io(format!(
                "no '{META_KEY}' metadata: not a roadlabel checkpoint"
            ))
        })?;
    serde_json::from_str(json).map_err(|e| io(format!("bad metadata: {e}")))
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

    fn meta() -> Meta {
        Meta {
            epochs_done: 3,
            step: 12,
            seed: 7,
            dropout_draws: 5,
            best_iou: 0.5,
            model: Config::default(),
            width: 64,
            height: 32,
            ema: false,
            best_epoch: Some(1),
        }
    }

    #[test]
    fn non_finite_tensors_are_neither_written_nor_loaded() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("last.safetensors");
        let vm = VarMap::new();
        let good = Tensor::new(&[1f32, 2.0, 3.0], &Device::Cpu).unwrap();
        let bad = Tensor::new(&[1f32, f32::NAN, f32::INFINITY, f32::NAN], &Device::Cpu).unwrap();
        vm.data()
            .lock()
            .unwrap()
            .insert("a.weight".into(), Var::from_tensor(&good).unwrap());
        // Written and read back, metadata alone as well.
        save(&path, &vm, &HashMap::new(), &meta()).unwrap();
        let (t, m) = load(&path).unwrap();
        assert_eq!(m, meta());
        assert_eq!(read_meta(&path).unwrap(), meta());
        assert_eq!(t["a.weight"].to_vec1::<f32>().unwrap(), vec![1.0, 2.0, 3.0]);
        // A NaN among the optimizer state: not written, the file on disk stays.
        let extra = HashMap::from([("adam.m.a.weight".to_string(), bad.clone())]);
        let e = save(&path, &vm, &extra, &meta()).unwrap_err().to_string();
        assert!(
            e.contains("last.safetensors")
                && e.contains("adam.m.a.weight")
                && e.contains("2 NaN, 1 infinite"),
            "{e}"
        );
        assert!(load(&path).is_ok());
        let inf = Tensor::new(&[0f32, f32::NEG_INFINITY], &Device::Cpu).unwrap();
        let e = check_finite(&path, [("good", &good), ("inf", &inf)]).unwrap_err();
        assert!(
            e.to_string()
                .contains("tensor inf holds non-finite values (0 NaN, 1 infinite)"),
            "{e}"
        );
        // A file holding one (written by another tool): not loaded.
        let json = serde_json::to_string(&meta()).unwrap();
        let bytes = safetensors::serialize(
            [("a.weight", &good), ("b.bias", &bad)],
            Some(HashMap::from([(META_KEY.to_string(), json)])),
        )
        .unwrap();
        let nan = dir.path().join("nan.safetensors");
        std::fs::write(&nan, bytes).unwrap();
        let e = load(&nan).unwrap_err().to_string();
        assert!(
            e.contains("nan.safetensors")
                && e.contains("tensor b.bias")
                && e.contains("non-finite"),
            "{e}"
        );
        // A truncated file: the header names its size.
        std::fs::write(&nan, &std::fs::read(&path).unwrap()[..20]).unwrap();
        assert!(read_meta(&nan)
            .unwrap_err()
            .to_string()
            .contains("nan.safetensors"));
    }
}
