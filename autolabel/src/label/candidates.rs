//! Stage 2, ground candidates: per coarse bin a robust plane (lowest-point seeds, RANSAC,
//! PCA) gated on uprightness, elevation and flatness ([`super::gates`]); points near the
//! bin's plane (or the nearest inner accepted plane) are ground candidates, points far below
//! it are below-ground noise.

use super::gates::{self, Gate};
use super::grids::Grids;
use super::params::LabelParams;
use super::plane::{fit_ground_plane, FitSettings, Plane};
use super::preprocess::Levelled;
use super::zones::Buckets;
use serde::{Deserialize, Serialize};

/// One coarse bin's plane, as exposed in the results.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BinPlane {
    /// Bin id (zones inner to outer, ring-major, then sector).
    pub bin: u32,
    /// The plane in the **levelled** frame (see [`super::mount`]): `normal` up,
    /// `normal . p + offset` is the height of `p` above it.
    pub plane: Plane,
    /// Inliers of the fit.
    pub inliers: u32,
    /// Standard deviation of the inliers along the normal, metres.
    pub flatness_m: f32,
    /// Outcome of the gates.
    pub gate: Gate,
}

/// The candidates of one scan.
#[derive(Debug, Clone, Default)]
pub struct Candidates {
    /// Per point: near its bin's ground plane (a ground candidate).
    pub cand: Vec<bool>,
    /// Per point: more than `grow.point_below_m` below it (noise, unknown).
    pub below: Vec<bool>,
    /// Planes of the coarse bins that had points.
    pub planes: Vec<BinPlane>,
    /// Coarse bins whose plane passed the gates.
    pub bins_ground: usize,
}

impl Candidates {
    /// Fit and gate every bin's plane and mark the candidates (reusing this value's buffers).
    pub fn compute(&mut self, lev: &Levelled, g: &Grids, p: &LabelParams) {
        let n = lev.x.len();
        let buckets = Buckets::build(&lev.bin, g.coarse.n_bins);
        self.planes.clear();
        self.bins_ground = 0;
        self.cand.clear();
        self.cand.resize(n, false);
        self.below.clear();
        self.below.resize(n, false);
        let cand_above = p.grow.point_above_m + p.curbs.max_step_m;
        let mut bin_plane: Vec<Plane> = vec![Plane::horizontal(0.0); g.coarse.n_bins];
        // The ground's height at each bin's centre: its accepted plane's, else the one
        // expected there, which is the inner bin's (a grade is followed ring by ring).
        let mut ground_z = vec![0f32; g.coarse.n_bins];
        let mut pts: Vec<[f32; 3]> = Vec::new();
        let (mut scratch, mut seeds) = (Vec::new(), Vec::new());
        for b in 0..g.coarse.n_bins {
            let idx = buckets.get(b);
            let (az, rc) = g.bin_centre[b];
            let inner = g.bin_inner[b];
            // Until its own plane is accepted, a bin takes its inner neighbour's plane and
            // ground height (the sensor's foot for the innermost ring).
            let (expected_z, inherited) = match inner {
                u32::MAX => (0.0, Plane::horizontal(0.0)),
                i => (ground_z[i as usize], bin_plane[i as usize]),
            };
            ground_z[b] = expected_z;
            bin_plane[b] = inherited;
            if idx.is_empty() {
                continue;
            }
            pts.clear();
            pts.extend(
                idx.iter()
                    .map(|&i| [lev.x[i as usize], lev.y[i as usize], lev.z[i as usize]]),
            );
            let settings = settings(p, b, rc, expected_z);
            let fit = fit_ground_plane(&pts, &settings, &mut scratch, &mut seeds);
            let a = az + lev.yaw;
            let gate = gates::check(fit.as_ref(), rc, a, expected_z, &p.gates);
            if let Some(f) = fit {
                if gate == Gate::Ground {
                    bin_plane[b] = f.plane;
                    ground_z[b] = f
                        .plane
                        .z_at(rc * a.cos(), rc * a.sin())
                        .unwrap_or(expected_z);
                    self.bins_ground += 1;
                }
                self.planes.push(BinPlane {
                    bin: b as u32,
                    plane: f.plane,
                    inliers: f.inliers,
                    flatness_m: f.flatness_m,
                    gate,
                });
            }
            let pl = bin_plane[b];
            for (&i, &q) in idx.iter().zip(&pts) {
                let h = pl.height(q);
                if h < -p.grow.point_below_m {
                    self.below[i as usize] = true;
                } else if h <= cand_above {
                    self.cand[i as usize] = true;
                }
            }
        }
    }
}

/// The plane fit's settings for bin `b` centred at range `rc` (metres), where the ground is
/// expected at height `expected_z` (metres).
fn settings(p: &LabelParams, b: usize, rc: f32, expected_z: f32) -> FitSettings {
    FitSettings {
        lowest_points: p.plane.lowest_points as usize,
        seed_margin_m: p.plane.seed_margin_m,
        floor_z: expected_z - (p.plane.below_ground_m + p.gates.elevation_per_m * rc),
        inlier_m: p.plane.inlier_m,
        ransac_iterations: p.plane.ransac_iterations,
        pca_iterations: p.plane.pca_iterations,
        max_tilt_deg: p.gates.max_tilt_deg,
        seed: p.plane.seed ^ (b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    }
}
