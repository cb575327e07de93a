//! Exponential moving average (EMA) of the network's variables, the weights a run is
//! validated, checkpointed and predicted with.
//!
//! After optimizer step `t` (1-based), every variable `w` (parameters and batch-norm running
//! statistics alike) updates its average `a <- d_t a + (1 - d_t) w` with
//! `d_t = min(decay, (1 + t) / (10 + t))`: the warm-up keeps the first steps from being
//! dominated by the random initialisation (the average starts at the initial weights). On small
//! batches the last iterate of Adam moves by 1-3 points of validation IoU from one epoch to the
//! next; the average smooths that out.
//!
//! [`Ema::swap`] exchanges the averages with the variables' values (twice restores them), so
//! the one network evaluates either.

use candle_core::{Result, Tensor, Var};

/// Decay of step `t` (1-based): `min(decay, (1 + t) / (10 + t))`.
pub fn decay_at(decay: f64, t: u64) -> f64 {
    decay.min((1.0 + t as f64) / (10.0 + t as f64))
}

/// The running averages of a set of variables.
pub struct Ema {
    vars: Vec<(String, Var)>,
    avg: Vec<Tensor>,
    decay: f64,
    swapped: bool,
}

impl Ema {
    /// Averages over `vars` (name, variable), starting at their current values.
    pub fn new(vars: Vec<(String, Var)>, decay: f64) -> Result<Self> {
        let avg = vars
            .iter()
            .map(|(_, v)| v.as_tensor().copy())
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            vars,
            avg,
            decay,
            swapped: false,
        })
    }

    /// The averages with their variables' names.
    pub fn named(&self) -> impl Iterator<Item = (&str, &Tensor)> {
        self.vars
            .iter()
            .zip(&self.avg)
            .map(|((n, _), a)| (n.as_str(), a))
    }

    /// Folds in the variables' current values after optimizer step `t` (1-based).
    pub fn update(&mut self, t: u64) -> Result<()> {
        if self.swapped {
            candle_core::bail!("EMA update while the averages are swapped in");
        }
        let d = decay_at(self.decay, t);
        for ((_, var), a) in self.vars.iter().zip(self.avg.iter_mut()) {
            *a = (a.affine(d, 0.0)? + var.as_tensor().affine(1.0 - d, 0.0)?)?;
        }
        Ok(())
    }

    /// Exchanges the averages with the variables' values: after one call the variables hold
    /// the averages, after a second the training values again.
    pub fn swap(&mut self) -> Result<()> {
        for ((_, var), a) in self.vars.iter().zip(self.avg.iter_mut()) {
            // A deep copy: `set` writes into the variable's own storage, which a shallow clone
            // would share.
            let cur = var.as_tensor().copy()?;
            var.set(a)?;
            *a = cur;
        }
        self.swapped = !self.swapped;
        Ok(())
    }

    /// Whether the variables hold the averages now.
    pub fn is_swapped(&self) -> bool {
        self.swapped
    }

    /// Replaces the averages with `get(name, var)` for every variable (a checkpoint's, read
    /// and checked by the caller: [`crate::checkpoint::tensor_for`]).
    pub fn load<E>(
        &mut self,
        get: impl Fn(&str, &Var) -> std::result::Result<Tensor, E>,
    ) -> std::result::Result<(), E> {
        for ((name, var), a) in self.vars.iter().zip(self.avg.iter_mut()) {
            *a = get(name, var)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn var(v: &[f32]) -> Var {
        Var::from_tensor(&Tensor::new(v, &Device::Cpu).unwrap()).unwrap()
    }

    fn vals(t: &Tensor) -> Vec<f32> {
        t.to_vec1::<f32>().unwrap()
    }

    #[test]
    fn decay_warms_up_then_caps() {
        // (1 + t) / (10 + t): t = 1 -> 2/11, t = 90 -> 91/100.
        assert!((decay_at(0.99, 1) - 2.0 / 11.0).abs() < 1e-12);
        assert!((decay_at(0.99, 90) - 0.91).abs() < 1e-12);
        assert_eq!(decay_at(0.99, 10_000), 0.99);
        assert_eq!(decay_at(0.0, 5), 0.0);
    }

    #[test]
    fn average_follows_the_recursion_by_hand() {
        let w = var(&[1.0, -2.0]);
        let mut ema = Ema::new(vec![("w".into(), w.clone())], 0.5).unwrap();
        // Step 1: d = min(0.5, 2/11) = 2/11; w moves to (3, 0).
        w.set(&Tensor::new(&[3.0f32, 0.0], &Device::Cpu).unwrap())
            .unwrap();
        ema.update(1).unwrap();
        let d1 = 2.0 / 11.0;
        let a1 = [d1 * 1.0 + (1.0 - d1) * 3.0, d1 * -2.0];
        // Step 2: d = min(0.5, 3/12) = 0.25; w moves to (5, 4).
        w.set(&Tensor::new(&[5.0f32, 4.0], &Device::Cpu).unwrap())
            .unwrap();
        ema.update(2).unwrap();
        let want = [0.25 * a1[0] + 0.75 * 5.0, 0.25 * a1[1] + 0.75 * 4.0];
        let got = vals(ema.named().next().unwrap().1);
        for (g, w) in got.iter().zip(want) {
            assert!((*g as f64 - w).abs() < 1e-6, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn swap_twice_restores_and_does_not_alias() {
        let w = var(&[1.0, 2.0]);
        let mut ema = Ema::new(vec![("w".into(), w.clone())], 0.9).unwrap();
        w.set(&Tensor::new(&[10.0f32, 20.0], &Device::Cpu).unwrap())
            .unwrap();
        ema.update(100).unwrap(); // d = 0.9: average (1.9, 3.8)
        ema.swap().unwrap();
        assert!(ema.is_swapped());
        let held = vals(w.as_tensor());
        assert!((held[0] - 1.9).abs() < 1e-5 && (held[1] - 3.8).abs() < 1e-5);
        assert!(ema.update(101).is_err(), "no update while swapped");
        ema.swap().unwrap();
        assert_eq!(vals(w.as_tensor()), vec![10.0, 20.0]);
        let a = vals(ema.named().next().unwrap().1);
        assert!((a[0] - 1.9).abs() < 1e-5 && (a[1] - 3.8).abs() < 1e-5);
    }
}
