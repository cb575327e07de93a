//! Driveways: short sections of a road side where the curb is lowered to nearly flush
//! (entrances to lots and garages, kerb ramps), placed along each side at a Poisson rate.

use rand::Rng;

use crate::params::RoadParams;

/// Length of the ramp at each end of a driveway over which the curb goes from its height
/// to the driveway's, metres.
pub const RAMP: f64 = 0.5;

/// Length of a driveway's lowered section is drawn in this range, metres.
pub const LENGTH_M: [f64; 2] = [3.0, 7.0];

/// One driveway.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Driveway {
    /// Start along the road, metres.
    pub s0: f64,
    /// Length of the lowered section, metres.
    pub length: f64,
    /// Side of the road (0 right, 1 left).
    pub side: usize,
    /// Curb height in the lowered section, metres.
    pub height: f64,
}

/// Driveways along both sides of a route of `length` metres, at `p.driveways_per_100m` per
/// 100 m per side, each with a curb height drawn in `p.driveway_curb_height`, from stream 7 of
/// `seed`; sorted by start.
pub fn generate(p: &RoadParams, length: f64, seed: u64) -> Vec<Driveway> {
    let mut out = Vec::new();
    if p.driveways_per_100m <= 0.0 {
        return out;
    }
    let rng = &mut crate::route::stream(seed, 7);
    let mean_gap = 100.0 / p.driveways_per_100m;
    for side in 0..2 {
        let mut s = 0.0;
        loop {
            s += -(1.0 - rng.gen::<f64>()).ln() * mean_gap;
            let len = rng.gen_range(LENGTH_M[0]..=LENGTH_M[1]);
            let [lo, hi] = p.driveway_curb_height;
            let height = lo + rng.gen::<f64>() * (hi - lo);
            if s + len > length {
                break;
            }
            out.push(Driveway {
                s0: s,
                length: len,
                side,
                height,
            });
            s += len;
        }
    }
    out.sort_by(|a, b| a.s0.total_cmp(&b.s0));
    out
}

/// The curb height at `s` on `side` given the block's `curb`: lowered to the driveway's
/// height inside a driveway, blended linearly over [`RAMP`] at its ends (never raised).
#[inline]
pub fn curb_at(driveways: &[Driveway], s: f64, side: usize, curb: f64) -> f64 {
    // Driveways are sorted by start and at most LENGTH_M[1] long.
    let first = driveways.partition_point(|d| d.s0 + LENGTH_M[1] + RAMP < s);
    let mut c = curb;
    for d in &driveways[first..] {
        if d.s0 - RAMP > s {
            break;
        }
        if d.side != side {
            continue;
        }
        let inside = (s - (d.s0 - RAMP)).min(d.s0 + d.length + RAMP - s);
        if inside > 0.0 {
            let w = (inside / RAMP).min(1.0);
            c = c.min(curb + (d.height - curb) * w);
        }
    }
    c
}
