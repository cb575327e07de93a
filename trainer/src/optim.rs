//! Adam (Kingma & Ba, 2015) as PyTorch's `torch.optim.Adam`, with a state that can be saved and
//! restored (candle's `AdamW` keeps its moments private), and the learning-rate schedule of the
//! reference (linear warm-up, then linear decay to a final fraction).

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Hyper-parameters of Adam.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AdamParams {
    /// Peak learning rate (per step, unitless). Default 1e-3.
    pub lr: f64,
    /// Decay of the first moment. Default 0.937 (the reference's, from YOLOv5).
    pub beta1: f64,
    /// Decay of the second moment. Default 0.999.
    pub beta2: f64,
    /// Added to the root of the second moment. Default 1e-8.
    pub eps: f64,
    /// L2 penalty added to the gradient (PyTorch Adam's `weight_decay`). Default 0.
    pub weight_decay: f64,
}

impl Default for AdamParams {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            beta1: 0.937,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
        }
    }
}

/// Adam over named variables.
#[derive(Debug)]
pub struct Adam {
    params: Vec<(String, Var)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    step: u64,
    /// Hyper-parameters; `lr` is changed by the schedule between steps.
    pub hp: AdamParams,
}

impl Adam {
    /// An optimizer over `params` (name, variable) with zero moments.
    pub fn new(params: Vec<(String, Var)>, hp: AdamParams) -> Result<Self> {
        let m = params
            .iter()
            .map(|(_, v)| v.as_tensor().zeros_like())
            .collect::<Result<Vec<_>>>()?;
        let v = m.clone();
        Ok(Self {
            params,
            m,
            v,
            step: 0,
            hp,
        })
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// One update from the gradients; variables without a gradient are left alone (their
    /// moments too).
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.step += 1;
        let t = self.step as i32;
        let hp = self.hp;
        let bc1 = 1.0 - hp.beta1.powi(t);
        let bc2 = 1.0 - hp.beta2.powi(t);
        for (i, (_, var)) in self.params.iter().enumerate() {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let mut g = g.clone();
            if hp.weight_decay != 0.0 {
                g = (g + (var.as_tensor() * hp.weight_decay)?)?;
            }
            let m = ((&self.m[i] * hp.beta1)? + (&g * (1.0 - hp.beta1))?)?;
            let v = ((&self.v[i] * hp.beta2)? + (g.sqr()? * (1.0 - hp.beta2))?)?;
            let denom = ((&v / bc2)?.sqrt()? + hp.eps)?;
            let upd = ((&m / bc1)? / denom)?;
            var.set(&(var.as_tensor() - (upd * hp.lr)?)?)?;
            self.m[i] = m;
            self.v[i] = v;
        }
        Ok(())
    }

    /// The state as named tensors (`adam.m.<name>`, `adam.v.<name>`) plus the step count.
    pub fn state(&self) -> (HashMap<String, Tensor>, u64) {
        let mut out = HashMap::new();
        for (i, (name, _)) in self.params.iter().enumerate() {
            out.insert(format!("adam.m.{name}"), self.m[i].clone());
            out.insert(format!("adam.v.{name}"), self.v[i].clone());
        }
        (out, self.step)
    }

    /// Restores a state saved by [`Adam::state`]; every parameter must be present with its shape.
    pub fn load_state(&mut self, tensors: &HashMap<String, Tensor>, step: u64) -> Result<()> {
        for (i, (name, var)) in self.params.iter().enumerate() {
            for (key, slot) in [("m", &mut self.m[i]), ("v", &mut self.v[i])] {
                let k = format!("adam.{key}.{name}");
                let t = tensors
                    .get(&k)
                    .ok_or_else(|| candle_core::Error::Msg(format!("optimizer state lacks {k}")))?;
                if t.dims() != var.dims() {
                    candle_core::bail!(
                        "optimizer state {k} has shape {:?}, expected {:?}",
                        t.dims(),
                        var.dims()
                    );
                }
                *slot = t.to_dtype(var.dtype())?.to_device(var.device())?;
            }
        }
        self.step = step;
        Ok(())
    }
}

/// Learning rate at `step` (0-based) of `total` steps: linear warm-up from 0 over
/// `warmup` steps to `lr` (the first step uses `lr / warmup`), then linear decay to
/// `lr * final_factor` at the last step.
pub fn lr_at(step: u64, total: u64, warmup: u64, lr: f64, final_factor: f64) -> f64 {
    if step < warmup {
        return lr * (step + 1) as f64 / warmup as f64;
    }
    let span = total.saturating_sub(warmup).max(1);
    let t = ((step - warmup) as f64 / span as f64).min(1.0);
    lr * (1.0 - t * (1.0 - final_factor))
}
