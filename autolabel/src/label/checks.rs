//! Self-checks of a labelled scan: results that are implausible for the sensor carry named
//! [`Warning`]s (written to `stats/<frame>.json` and counted in `summary.json` by
//! `roadlabel label`), so a wrong mount or a useless channel never passes in silence.
//!
//! - the mount: estimated from every scan and compared with the given one
//!   ([`super::params::MountParams::check`]); between consecutive scans of a drive it must
//!   not jump ([`mount_jump`]);
//! - the intensity channel: constant, all zero or a handful of values carries no information
//!   ([`intensity_values`]), and the intensity cues are off for that scan;
//! - the result: the ground share of the considered points within
//!   `checks.min_ground_share..=max_ground_share`, and some road.

use super::mount::Mount;
use super::params::CheckParams;
use serde::{Deserialize, Serialize};

/// A named warning about one scan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "warning", rename_all = "snake_case")]
pub enum Warning {
    /// The mount estimated from the scan differs from the given one beyond the stated bounds;
    /// the estimate levelled the scan.
    MountDisagrees {
        /// Given height, metres.
        given_height_m: f32,
        /// Estimated height, metres.
        estimated_height_m: f32,
        /// Angle between the given and the estimated road normal, degrees.
        tilt_diff_deg: f32,
    },
    /// No plausible road plane was found to check the mount with; the given one was used.
    MountNotEstimated,
    /// The mount estimate changed between this scan and the previous one of the drive by
    /// more than `checks.max_mount_jump_m` / `max_mount_jump_deg`.
    MountJump {
        /// Height change, metres.
        height_diff_m: f32,
        /// Normal change, degrees.
        tilt_diff_deg: f32,
    },
    /// The intensity channel holds fewer distinct values than `checks.min_intensity_values`
    /// (constant, all zero, or a handful): the intensity cues were off for this scan.
    IntensityUninformative {
        /// Distinct values among the sampled points.
        distinct: u32,
    },
    /// Ground points per considered point below `checks.min_ground_share`.
    GroundShareLow {
        /// The share, 0..1.
        share: f32,
    },
    /// Ground points per considered point above `checks.max_ground_share`.
    GroundShareHigh {
        /// The share, 0..1.
        share: f32,
    },
    /// No point was labelled road.
    NoRoad,
    /// `--accumulate`: a neighbouring scan's ground lay apart from this scan's after the
    /// poses (a confident plane through their height differences moved some point within
    /// 40 m by more than 15 cm): the poses do not hold there, and the neighbour was left
    /// out (see `autolabel::accumulate::align`).
    NeighbourApart {
        /// The plane's largest shift within 40 m, metres.
        apart_m: f32,
    },
}

impl Warning {
    /// The warning's name, as written in JSON (its serde tag, `warning` field): one source
    /// for both.
    pub fn name(&self) -> String {
        serde_json::to_value(self)
            .ok()
            .and_then(|v| v["warning"].as_str().map(str::to_string))
            .unwrap_or_default()
    }
}

/// Distinct values of the intensity channel among up to 4096 points spread over the scan
/// (non-finite values ignored).
pub fn intensity_values(intensity: &[f32]) -> u32 {
    let step = (intensity.len() / 4096).max(1);
    let mut v: Vec<u32> = intensity
        .iter()
        .step_by(step)
        .filter(|x| x.is_finite())
        .map(|&x| if x == 0.0 { 0 } else { x.to_bits() })
        .collect();
    v.sort_unstable();
    v.dedup();
    v.len() as u32
}

/// Angle between the road normals (in the sensor frame) of two mounts, degrees.
pub fn tilt_between(a: &Mount, b: &Mount) -> f32 {
    // The levelling rotation maps the road normal to +z: the normal is its third row.
    let (ra, rb) = (a.rotation(), b.rotation());
    let dot: f32 = (0..3).map(|k| ra[2][k] * rb[2][k]).sum();
    dot.clamp(-1.0, 1.0).acos().to_degrees()
}

/// The warning for a mount that changed beyond the bounds between consecutive scans.
pub fn mount_jump(prev: &Mount, cur: &Mount, p: &CheckParams) -> Option<Warning> {
    let dh = (cur.height_m - prev.height_m).abs();
    let dt = tilt_between(prev, cur);
    (dh > p.max_mount_jump_m || dt > p.max_mount_jump_deg).then_some(Warning::MountJump {
        height_diff_m: dh,
        tilt_diff_deg: dt,
    })
}

/// The result's warnings: ground share out of bounds, no road. `considered` is the number
/// of points inside the range limits and outside the ego box.
pub fn result_warnings(
    ground: usize,
    road: usize,
    considered: usize,
    p: &CheckParams,
) -> Vec<Warning> {
    let mut w = Vec::new();
    let share = ground as f32 / considered.max(1) as f32;
    if share < p.min_ground_share {
        w.push(Warning::GroundShareLow { share });
    } else if share > p.max_ground_share {
        w.push(Warning::GroundShareHigh { share });
    }
    if road == 0 {
        w.push(Warning::NoRoad);
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mount(h: f32, roll: f32, pitch: f32) -> Mount {
        Mount {
            height_m: h,
            roll_deg: roll,
            pitch_deg: pitch,
            estimated: true,
        }
    }

    #[test]
    fn intensity_channels_with_a_handful_of_values_are_caught() {
        assert_eq!(intensity_values(&vec![0.0; 10_000]), 1);
        // -0.0 and 0.0 are the same value.
        assert_eq!(intensity_values(&[0.0, -0.0, 0.0]), 1);
        let few: Vec<f32> = (0..10_000).map(|i| (i % 5) as f32).collect();
        assert_eq!(intensity_values(&few), 5);
        let many: Vec<f32> = (0..10_000).map(|i| (i % 100) as f32 / 100.0).collect();
        assert!(intensity_values(&many) >= 16);
    }

    #[test]
    fn tilt_between_is_the_normals_angle() {
        // Pure roll of 3 degrees against level: 3 degrees (hand derivation: the normal turns
        // about x by the roll).
        assert!((tilt_between(&mount(1.7, 0.0, 0.0), &mount(1.7, 3.0, 0.0)) - 3.0).abs() < 1e-3);
        // Roll 3 and pitch 4 against level: acos(cos 3 cos 4) = 4.9985 degrees.
        let t = tilt_between(&mount(1.7, 0.0, 0.0), &mount(1.7, 3.0, 4.0));
        assert!((t - 4.9985).abs() < 2e-3, "{t}");
        let p = CheckParams::default();
        assert!(mount_jump(&mount(1.7, 0.0, 0.0), &mount(1.75, 1.0, 0.0), &p).is_none());
        assert!(mount_jump(&mount(1.7, 0.0, 0.0), &mount(1.85, 0.0, 0.0), &p).is_some());
        assert!(mount_jump(&mount(1.7, 0.0, 0.0), &mount(1.7, 0.0, 2.5), &p).is_some());
    }

    #[test]
    fn ground_share_and_road() {
        let p = CheckParams::default();
        assert_eq!(
            result_warnings(0, 0, 1000, &p),
            vec![Warning::GroundShareLow { share: 0.0 }, Warning::NoRoad]
        );
        assert!(result_warnings(500, 300, 1000, &p).is_empty());
        assert_eq!(result_warnings(990, 10, 1000, &p).len(), 1);
    }
}

#[cfg(test)]
mod name_tests {
    use super::*;

    #[test]
    fn names_are_the_json_tags() {
        assert_eq!(Warning::NoRoad.name(), "no_road");
        assert_eq!(
            Warning::NeighbourApart { apart_m: 0.2 }.name(),
            "neighbour_apart"
        );
        assert_eq!(Warning::MountNotEstimated.name(), "mount_not_estimated");
        let w = Warning::IntensityUninformative { distinct: 1 };
        assert_eq!(w.name(), "intensity_uninformative");
    }
}
