//! Parameter tuning against labelled frames: seeded random search, then local refinement
//! (coordinate steps that halve when nothing improves), maximising the mean of pooled road and ground F1 on the
//! training frames, with frames held out for validation. Frames are labelled in parallel.

use super::eval::Scores;
use super::params::{LabelError, LabelParams};
use super::Labeller;
use crate::PointCloud;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Options of a tuning run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TuneOptions {
    /// Random-search trials. Default 60.
    pub trials: u32,
    /// Local refinement rounds (each tries a step up and down on every parameter). Default 4.
    pub refine_rounds: u32,
    /// Seed of the search. Default 0.
    pub seed: u64,
    /// Every `holdout_every`-th frame (0-based index % holdout_every == holdout_every - 1) is
    /// held out for validation; 0 holds none out. Default 3.
    pub holdout_every: usize,
}

impl Default for TuneOptions {
    fn default() -> Self {
        Self {
            trials: 60,
            refine_rounds: 4,
            seed: 0,
            holdout_every: 3,
        }
    }
}

/// Scores of one parameter set on the training and the validation frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TunedScores {
    /// Pooled scores over the training frames.
    pub train: Scores,
    /// Pooled scores over the held-out frames (zero when none are held out).
    pub validation: Scores,
}

/// The outcome of tuning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneResult {
    /// The best parameters found (validated).
    pub params: LabelParams,
    /// Scores of the starting parameters.
    pub start: TunedScores,
    /// Scores of the tuned parameters.
    pub tuned: TunedScores,
    /// Parameter sets evaluated.
    pub evaluations: u32,
}

/// One searched parameter: a getter/setter on [`LabelParams`] and its search range.
struct Knob {
    get: fn(&LabelParams) -> f32,
    set: fn(&mut LabelParams, f32),
    lo: f32,
    hi: f32,
}

fn knobs(start: &LabelParams) -> Vec<Knob> {
    let h = start.mount.height_m;
    vec![
        Knob {
            get: |p| p.mount.height_m,
            set: |p, v| p.mount.height_m = v,
            lo: (h - 0.8).max(0.2),
            hi: h + 0.8,
        },
        Knob {
            get: |p| p.curbs.min_step_m,
            set: |p, v| p.curbs.min_step_m = v,
            lo: 0.02,
            hi: 0.12,
        },
        Knob {
            get: |p| p.road.max_rise,
            set: |p, v| p.road.max_rise = v,
            lo: 0.0,
            hi: 0.12,
        },
        Knob {
            get: |p| p.road.rise_tol_m,
            set: |p, v| p.road.rise_tol_m = v,
            lo: 0.005,
            hi: 0.08,
        },
        Knob {
            get: |p| p.roughness.max_std_m,
            set: |p, v| p.roughness.max_std_m = v,
            lo: 0.01,
            hi: 0.08,
        },
        Knob {
            get: |p| p.roughness.max_intensity_sigma,
            set: |p, v| p.roughness.max_intensity_sigma = v,
            lo: 0.3,
            hi: 3.0,
        },
        Knob {
            get: |p| p.roughness.max_std_sigma,
            set: |p, v| p.roughness.max_std_sigma = v,
            lo: 0.25,
            hi: 4.0,
        },
        Knob {
            get: |p| p.roughness.min_std_m,
            set: |p, v| p.roughness.min_std_m = v,
            lo: 0.002,
            hi: 0.02,
        },
        Knob {
            get: |p| p.grow.point_above_m,
            set: |p, v| p.grow.point_above_m = v,
            lo: 0.08,
            hi: 0.3,
        },
        Knob {
            get: |p| p.surface.above_m,
            set: |p, v| p.surface.above_m = v,
            lo: 0.04,
            hi: 0.15,
        },
        Knob {
            get: |p| p.raised.step_m,
            set: |p, v| p.raised.step_m = v,
            lo: 0.05,
            hi: 0.2,
        },
        Knob {
            get: |p| p.gates.max_elevation_m,
            set: |p, v| p.gates.max_elevation_m = v,
            lo: 0.2,
            hi: 1.0,
        },
    ]
}

/// Pooled scores of `params` over `frames` (an error when the params do not validate).
pub fn score_frames(
    params: &LabelParams,
    frames: &[(&PointCloud, &[u32])],
) -> Result<Scores, LabelError> {
    let lab = Labeller::new(params.clone())?;
    let per: Result<Vec<Scores>, LabelError> = frames
        .par_iter()
        .map(|(cloud, truth)| {
            let r = lab.label(cloud)?;
            Scores::score(&r.labels, truth).map_err(|e| LabelError::BadCloud(e.to_string()))
        })
        .collect();
    let mut pooled = Scores::default();
    for s in per? {
        pooled.merge(&s);
    }
    Ok(pooled)
}

/// Tune `start` on `frames` (scan, raw ground-truth labels).
pub fn tune(
    frames: &[(PointCloud, Vec<u32>)],
    start: &LabelParams,
    opt: &TuneOptions,
) -> Result<TuneResult, LabelError> {
    start.validate()?;
    let mut train: Vec<(&PointCloud, &[u32])> = Vec::new();
    let mut val: Vec<(&PointCloud, &[u32])> = Vec::new();
    for (i, (c, l)) in frames.iter().enumerate() {
        if opt.holdout_every > 0
            && frames.len() > 1
            && i % opt.holdout_every == opt.holdout_every - 1
        {
            val.push((c, l.as_slice()));
        } else {
            train.push((c, l.as_slice()));
        }
    }
    if train.is_empty() {
        return Err(LabelError::BadCloud(
            "no training frames left after holding out".into(),
        ));
    }
    let ks = knobs(start);
    let mut evals = 0u32;
    let mut eval = |p: &LabelParams| -> f64 {
        evals += 1;
        // Both scored results: road F1 alone lets a wrong mount height stand (the road is
        // grown relative to the ground it finds), which the ground F1 does not.
        score_frames(p, &train)
            .map(|s| 0.5 * (s.road.prf().f1 + s.ground.prf().f1))
            .unwrap_or(-1.0)
    };
    let mut best = start.clone();
    let mut best_f = eval(&best);
    let mut rng = ChaCha8Rng::seed_from_u64(opt.seed);
    for _ in 0..opt.trials {
        let mut p = start.clone();
        for k in &ks {
            (k.set)(&mut p, rng.gen_range(k.lo..=k.hi));
        }
        let f = eval(&p);
        if f > best_f {
            best_f = f;
            best = p;
        }
    }
    let mut step: Vec<f32> = ks.iter().map(|k| 0.1 * (k.hi - k.lo)).collect();
    for _ in 0..opt.refine_rounds {
        let mut improved = false;
        for (j, k) in ks.iter().enumerate() {
            for dir in [1.0f32, -1.0] {
                let mut p = best.clone();
                let v = ((k.get)(&best) + dir * step[j]).clamp(k.lo, k.hi);
                (k.set)(&mut p, v);
                let f = eval(&p);
                if f > best_f {
                    best_f = f;
                    best = p;
                    improved = true;
                    break;
                }
            }
        }
        if !improved {
            step.iter_mut().for_each(|s| *s *= 0.5);
        }
    }
    let both = |p: &LabelParams| -> Result<TunedScores, LabelError> {
        Ok(TunedScores {
            train: score_frames(p, &train)?,
            validation: if val.is_empty() {
                Scores::default()
            } else {
                score_frames(p, &val)?
            },
        })
    };
    Ok(TuneResult {
        start: both(start)?,
        tuned: both(&best)?,
        params: best,
        evaluations: evals,
    })
}
