//! Sensor mount: height above the road and tilt (roll, pitch), given or estimated from the scan.
//!
//! Convention: the levelled frame is `p_level = Ry(pitch) * Rx(roll) * p_sensor + (0, 0, height)`,
//! i.e. roll and pitch are the rotations (right-hand, about the sensor's x then the rotated y)
//! that make the road normal +z, and the levelled z is a height above the road plane.
//!
//! Estimation: RANSAC (seeded) over a subsample of the points within the estimation range
//! band, among planes at most `est_max_tilt_deg` from the sensor's z; the chosen height is the
//! lowest well-populated level along the RANSAC normal (the road, not a sidewalk or a car
//! park above it), then PCA over the points near that level refines the normal, and PCA over
//! those of them within `est_lane_half_m` of the sensor's x axis (the vehicle's lane and the
//! road beside it) refines it again: verges, ditches and banks tilt a plane fitted to the
//! whole band (rural development seeds 122 and 124: roll 1.2 degrees off the sensor's from
//! the whole band, 0.7-0.8 from the corridor).

use super::params::{MountParams, PreprocessParams};
use super::plane::{ransac, Moments, Plane};
use super::preprocess::keep;
use crate::PointCloud;
use serde::{Deserialize, Serialize};

/// A sensor mount.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mount {
    /// Sensor height above the road, metres.
    pub height_m: f32,
    /// Roll that levels the scan, degrees.
    pub roll_deg: f32,
    /// Pitch that levels the scan, degrees.
    pub pitch_deg: f32,
    /// True when estimated from the scan, false when taken from the params.
    pub estimated: bool,
}

impl Mount {
    /// The mount given by the params.
    pub fn given(p: &MountParams) -> Self {
        Self {
            height_m: p.height_m,
            roll_deg: p.roll_deg,
            pitch_deg: p.pitch_deg,
            estimated: false,
        }
    }

    /// The levelling rotation `Ry(pitch) * Rx(roll)`, row-major.
    pub fn rotation(&self) -> [[f32; 3]; 3] {
        let (sr, cr) = self.roll_deg.to_radians().sin_cos();
        let (sp, cp) = self.pitch_deg.to_radians().sin_cos();
        // Rx = [[1,0,0],[0,cr,-sr],[0,sr,cr]]; Ry = [[cp,0,sp],[0,1,0],[-sp,0,cp]].
        [
            [cp, sp * sr, sp * cr],
            [0.0, cr, -sr],
            [-sp, cp * sr, cp * cr],
        ]
    }

    /// The mount that levels a road plane given in the sensor frame (normal up).
    pub fn from_ground_plane(pl: &Plane) -> Self {
        let [nx, ny, nz] = pl.normal;
        let roll = ny.atan2(nz);
        let pitch = (-nx).atan2((ny * ny + nz * nz).sqrt());
        Self {
            height_m: pl.offset,
            roll_deg: roll.to_degrees(),
            pitch_deg: pitch.to_degrees(),
            estimated: true,
        }
    }
}

/// Points of a scan looked at by the estimation (every `len / BAND_POINTS`-th).
const BAND_POINTS: usize = 12_000;

/// Estimate the mount from the scan; `None` when no plausible road plane is found.
pub fn estimate(cloud: &PointCloud, pre: &PreprocessParams, p: &MountParams) -> Option<Mount> {
    let (r0, r1) = (
        p.est_min_range_m * p.est_min_range_m,
        p.est_max_range_m * p.est_max_range_m,
    );
    // Every `stride`-th point: a plane and a height histogram over the road band need a few
    // thousand points, not a whole scan's (an HDL-64E scan has about 40k in the band; 1 in 10 of its points are looked at).
    let stride = (cloud.len() / BAND_POINTS).max(1);
    let mut band: Vec<[f32; 3]> = Vec::with_capacity(cloud.len() / stride / 2 + 1);
    for i in (0..cloud.len()).step_by(stride) {
        let (x, y, z) = (cloud.x[i], cloud.y[i], cloud.z[i]);
        if !keep(pre, x, y, z) {
            continue;
        }
        let r2 = x * x + y * y;
        // Points above the sensor are never road.
        if r2 >= r0 && r2 <= r1 && z < 0.0 {
            band.push([x, y, z]);
        }
    }
    if band.len() < 50 {
        return None;
    }
    let step = (band.len() / 600).max(1);
    let sample: Vec<[f32; 3]> = band.iter().step_by(step).copied().collect();
    let (pl, _) = ransac(
        &sample,
        p.est_inlier_m,
        p.est_max_tilt_deg,
        p.est_iterations,
        p.seed,
    )?;
    // Heights along the RANSAC normal; the lowest level holding at least 15% of the largest
    // level's points (levels 4 cm apart, 5 m span) is the road.
    const BIN: f32 = 0.04;
    let mut hist = [0u32; 125];
    let h0 = pl.offset; // height of the sensor above the RANSAC plane
    for &q in &band {
        let d = pl.height(q) - pl.offset; // = n . q, the (negative) height of q below the sensor
        let k = ((d + h0 + 2.5) / BIN) as isize;
        if (0..125).contains(&k) {
            hist[k as usize] += 1;
        }
    }
    let smooth: Vec<u32> = (0..125usize)
        .map(|k| {
            hist[k.saturating_sub(1)..(k + 2).min(125)]
                .iter()
                .sum::<u32>()
        })
        .collect();
    let peak = *smooth.iter().max()?;
    let k = smooth.iter().position(|&c| c * 100 >= peak * 15)?;
    // The local maximum at or just above that level.
    let mut kk = k;
    while kk + 1 < 125 && smooth[kk + 1] >= smooth[kk] {
        kk += 1;
    }
    let level = (kk as f32 + 0.5) * BIN - 2.5 - h0; // n . q of the road
    let plane = Plane {
        normal: pl.normal,
        offset: -level,
    };
    let plane = refine(plane, &band, |_| true, p);
    // Then over the road around the vehicle alone, not the verges, ditches and banks beside
    // it, which tilt a plane through the whole band.
    let lane = |q: &[f32; 3]| q[1].abs() <= p.est_lane_half_m;
    let plane = if band
        .iter()
        .filter(|q| lane(q) && plane.height(**q).abs() < p.est_inlier_m)
        .count()
        >= MIN_LANE_POINTS
    {
        refine(plane, &band, lane, p)
    } else {
        plane
    };
    (plane.offset > 0.0).then(|| Mount::from_ground_plane(&plane))
}

/// Fewest points near the plane within `est_lane_half_m` of the axis for their own fit.
const MIN_LANE_POINTS: usize = 100;

/// `plane` refitted three times (PCA) to the points of `band` that `take` accepts within
/// `est_inlier_m` of it, while the fit stays within `est_max_tilt_deg`.
fn refine(
    mut plane: Plane,
    band: &[[f32; 3]],
    take: impl Fn(&[f32; 3]) -> bool,
    p: &MountParams,
) -> Plane {
    for _ in 0..3 {
        let mut m = Moments::default();
        for q in band {
            if take(q) && plane.height(*q).abs() < p.est_inlier_m {
                m.add(*q);
            }
        }
        match m.fit() {
            Some((fit, _)) if fit.tilt_deg() <= p.est_max_tilt_deg => plane = fit,
            _ => break,
        }
    }
    plane
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A level road 5 m wide under a sensor 1.7 m up, and beyond it on both sides terrain on
    /// one cross slope of 3 % (an embankment falling to the left, a bank rising to the right:
    /// heights -1.7 - 0.03 (|y| - 2.5) sign(y)), points every 0.2 m.
    fn lane_in_a_cross_slope() -> PointCloud {
        let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
        for i in -100..=100 {
            for j in -60..=60 {
                let (px, py) = (0.2 * i as f32, 0.2 * j as f32);
                let off = (py.abs() - 2.5).max(0.0) * py.signum();
                x.push(px);
                y.push(py);
                z.push(-1.7 - 0.03 * off);
            }
        }
        PointCloud::from_xyz(x, y, z)
    }

    #[test]
    fn the_mount_is_the_road_around_the_vehicle_not_the_terrain_beside_it() {
        let pre = PreprocessParams::default();
        let p = MountParams::default();
        let m = estimate(&lane_in_a_cross_slope(), &pre, &p).unwrap();
        assert!(m.roll_deg.abs() < 0.05 && m.pitch_deg.abs() < 0.05, "{m:?}");
        assert!((m.height_m - 1.7).abs() < 0.005, "{m:?}");
        // Without the road's own fit the plane through the whole band leans towards the
        // terrain's slope (atan 0.03 = 1.72 degrees at most).
        let band = MountParams {
            est_lane_half_m: 0.0,
            ..p
        };
        let m = estimate(&lane_in_a_cross_slope(), &pre, &band).unwrap();
        assert!(m.roll_deg.abs() > 0.5, "{m:?}");
    }

    #[test]
    fn rotation_levels_its_own_plane() {
        let pl = Plane {
            normal: [0.08, -0.05, (1.0f32 - 0.0064 - 0.0025).sqrt()],
            offset: 1.8,
        };
        let m = Mount::from_ground_plane(&pl);
        let r = m.rotation();
        let n = pl.normal;
        let rn = [0, 1, 2].map(|i| r[i][0] * n[0] + r[i][1] * n[1] + r[i][2] * n[2]);
        assert!(
            rn[0].abs() < 1e-5 && rn[1].abs() < 1e-5 && (rn[2] - 1.0).abs() < 1e-5,
            "{rn:?}"
        );
    }
}
