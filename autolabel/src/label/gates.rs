//! Gates a bin's fitted plane must pass to be ground: uprightness (normal angle), elevation
//! relative to the expected ground, flatness, and enough inliers.

use super::params::GateParams;
use super::plane::BinFit;
use serde::{Deserialize, Serialize};

/// The outcome of the gates for one bin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Gate {
    /// The plane is ground.
    Ground,
    /// Too few points or inliers for a plane.
    TooFew,
    /// The normal leans more than `max_tilt_deg`.
    Tilted,
    /// The plane lies too far above or below the expected ground.
    Elevated,
    /// The inliers spread too far along the normal.
    Rough,
}

/// Apply the gates to a fit whose bin centre lies at horizontal range `centre_r` (metres) and
/// azimuth `centre_az` (radians), in the levelled frame where the expected ground at the
/// bin's centre is `z = expected_z`.
pub fn check(
    fit: Option<&BinFit>,
    centre_r: f32,
    centre_az: f32,
    expected_z: f32,
    g: &GateParams,
) -> Gate {
    let Some(fit) = fit else { return Gate::TooFew };
    if fit.inliers < g.min_inliers {
        return Gate::TooFew;
    }
    if fit.plane.tilt_deg() > g.max_tilt_deg {
        return Gate::Tilted;
    }
    let (cx, cy) = (centre_r * centre_az.cos(), centre_r * centre_az.sin());
    let Some(z) = fit.plane.z_at(cx, cy) else {
        return Gate::Tilted;
    };
    if (z - expected_z).abs() > g.max_elevation_m + g.elevation_per_m * centre_r {
        return Gate::Elevated;
    }
    if fit.flatness_m > g.max_flatness_m {
        return Gate::Rough;
    }
    Gate::Ground
}

#[cfg(test)]
mod tests {
    use super::super::plane::Plane;
    use super::*;

    fn fit(normal: [f32; 3], z0: f32, flat: f32) -> BinFit {
        let l = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
        let n = normal.map(|v| v / l);
        BinFit {
            plane: Plane {
                normal: n,
                offset: -z0 * n[2],
            },
            inliers: 50,
            flatness_m: flat,
        }
    }

    #[test]
    fn each_gate_fires() {
        let g = GateParams::default();
        assert_eq!(
            check(Some(&fit([0.0, 0.0, 1.0], 0.05, 0.01)), 10.0, 0.0, 0.0, &g),
            Gate::Ground
        );
        // 0.7 / 1 is a 35 degree slope.
        assert_eq!(
            check(Some(&fit([0.7, 0.0, 1.0], 0.0, 0.01)), 10.0, 0.0, 0.0, &g),
            Gate::Tilted
        );
        // A car roof 1.5 m up at 5 m range: limit 0.4 + 0.03 * 5 = 0.55.
        assert_eq!(
            check(Some(&fit([0.0, 0.0, 1.0], 1.5, 0.01)), 5.0, 0.0, 0.0, &g),
            Gate::Elevated
        );
        assert_eq!(
            check(Some(&fit([0.0, 0.0, 1.0], 0.0, 0.2)), 5.0, 0.0, 0.0, &g),
            Gate::Rough
        );
        assert_eq!(check(None, 5.0, 0.0, 0.0, &g), Gate::TooFew);
        // A 10 degree slope is kept.
        // A 10 degree slope through the bin centre (5, 0) is kept: z = t (x - 5).
        let t = 10f32.to_radians().tan();
        let mut f = fit([-t, 0.0, 1.0], 0.0, 0.01);
        f.plane.offset = 5.0 * t * f.plane.normal[2];
        assert!(f.plane.z_at(5.0, 0.0).unwrap().abs() < 1e-5);
        assert_eq!(check(Some(&f), 5.0, 0.0, 0.0, &g), Gate::Ground);
    }
}
