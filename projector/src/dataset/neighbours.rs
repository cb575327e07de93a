//! Neighbouring scans projected with each scan (`project --accumulate K`): the labelled ground
//! of the K scans before and after it, brought into its frame by the drive's lidar poses, so
//! that the image gets the far road those scans saw from nearer (a single scan's far rings lie
//! metres apart). Near the scan's sensor, where the scan alone is dense, the neighbours add
//! nothing but their own labelling's errors: only their points at least `min_range_m` from
//! it come along (as in the labelling of `label --accumulate`). Only ground points come along (road, lane marking, parking, sidewalk, other
//! ground, terrain: the static part of a scene); a car, a pedestrian or a wall seen at another
//! time would land where the image may show something else. What the scan itself sees in front
//! of that ground (its own vehicles, poles, walls) still hides it through the occlusion filter
//! ([`crate::project_frame`]).

use autolabel::classes::{class_of, is_ground};
use autolabel::PointCloud;
use nalgebra::{Isometry3, Point3};
use std::collections::HashMap;

/// The neighbouring scans of every frame and the drive's poses.
#[derive(Debug, Clone, PartialEq)]
pub struct Neighbours {
    /// Scans before and after each frame (K), at least 1.
    pub scans: usize,
    /// The lidar pose of each frame of the drive (frame 0 first), in one world frame; frames
    /// past the end have none and are left out as neighbours.
    pub poses: Vec<Isometry3<f64>>,
    /// Neighbours' points nearer than this to the scan's sensor are left out (the scan alone
    /// is dense there), metres; the labeller's `accumulate.min_range_m` (default 15).
    pub min_range_m: f32,
}

impl Neighbours {
    /// The neighbours of frame `i` among the drive's `n` frames, nearest first (before, then
    /// after), whether or not they have a pose: one without (or a frame `i` without) has no
    /// [`Neighbours::relative`] transform and is counted missing, not passed over.
    pub fn of(&self, i: usize, n: usize) -> Vec<usize> {
        let mut out = Vec::with_capacity(2 * self.scans);
        for d in 1..=self.scans {
            if let Some(j) = i.checked_sub(d) {
                out.push(j);
            }
            if i + d < n {
                out.push(i + d);
            }
        }
        out
    }

    /// The transform from frame `j`'s lidar into frame `i`'s; `None` when either has no pose.
    pub fn relative(&self, i: usize, j: usize) -> Option<Isometry3<f64>> {
        Some(self.poses.get(i)?.inverse() * self.poses.get(j)?)
    }
}

/// A scan's labelled ground as its neighbours take it along: the positions (its own frame)
/// and labels of its ground-class points.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ground {
    /// Positions, metres.
    pub xyz: Vec<[f32; 3]>,
    /// SemanticKITTI labels (instance ids kept).
    pub labels: Vec<u32>,
}

impl Ground {
    /// The ground-class points of `cloud` labelled `labels`.
    pub fn of(cloud: &PointCloud, labels: &[u32]) -> Self {
        let mut g = Self::default();
        for (i, &l) in labels.iter().enumerate().take(cloud.len()) {
            if is_ground(class_of(l)) {
                g.xyz.push(cloud.xyz(i));
                g.labels.push(l);
            }
        }
        g
    }
}

/// The ground of the scans that a run of frames takes along, each read once (`None`: its
/// scan or labels could not be read), by frame index.
pub type GroundCache = HashMap<usize, Option<Ground>>;

/// Append to `cloud` and `labels` (a scan and its labels) a neighbouring scan's `ground`,
/// moved by `to_scan` into the scan's frame, the points at least `min_range_m` from its
/// sensor; the cloud's optional fields are dropped (the projection reads positions only).
/// Returns the points added.
pub fn append_ground(
    cloud: &mut PointCloud,
    labels: &mut Vec<u32>,
    ground: &Ground,
    to_scan: &Isometry3<f64>,
    min_range_m: f32,
) -> usize {
    let min_r2 = f64::from(min_range_m) * f64::from(min_range_m);
    (cloud.intensity, cloud.ring, cloud.time) = (None, None, None);
    let before = labels.len();
    for (q, &l) in ground.xyz.iter().zip(&ground.labels) {
        let p = to_scan * Point3::new(q[0] as f64, q[1] as f64, q[2] as f64);
        let d2 = p.coords.norm_squared();
        if d2 < min_r2 || !d2.is_finite() {
            continue;
        }
        cloud.x.push(p.x as f32);
        cloud.y.push(p.y as f32);
        cloud.z.push(p.z as f32);
        labels.push(l);
    }
    labels.len() - before
}

#[cfg(test)]
mod tests {
    use super::*;
    use autolabel::classes::{NOT_GROUND, OTHER_GROUND, ROAD, UNKNOWN};
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn cloud(pts: &[[f32; 3]]) -> PointCloud {
        PointCloud {
            x: pts.iter().map(|p| p[0]).collect(),
            y: pts.iter().map(|p| p[1]).collect(),
            z: pts.iter().map(|p| p[2]).collect(),
            intensity: Some(vec![0.5; pts.len()]),
            ..Default::default()
        }
    }

    #[test]
    fn neighbours_stop_at_the_drive_and_its_poses() {
        let nb = Neighbours {
            scans: 2,
            poses: vec![Isometry3::identity(); 5],
            min_range_m: 15.0,
        };
        assert_eq!(nb.of(0, 5), vec![1, 2]);
        assert_eq!(nb.of(2, 5), vec![1, 3, 0, 4]);
        assert_eq!(nb.of(4, 5), vec![3, 2]);
        // Seven frames, poses for five: frames 5 and 6 are neighbours without a transform
        // (counted missing), and a frame past the poses has none to any neighbour.
        assert_eq!(nb.of(4, 7), vec![3, 5, 2, 6]);
        assert!(nb.relative(4, 3).is_some());
        assert!(nb.relative(4, 5).is_none() && nb.relative(5, 4).is_none());
    }

    #[test]
    fn ground_of_a_neighbour_lands_where_the_poses_put_it() {
        // The scan's vehicle at the origin of the world; the neighbour 10 m ahead (x), turned
        // 90 degrees left. A point 5 m ahead of the neighbour (its x) lies 5 m to the left of
        // it in the world (world y), so at (10, 5) in the scan's frame; heights unchanged.
        let poses = vec![
            Isometry3::identity(),
            Isometry3::from_parts(
                Translation3::new(10.0, 0.0, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
            ),
        ];
        let nb = Neighbours {
            scans: 1,
            poses,
            min_range_m: 9.0,
        };
        let to_scan = nb.relative(0, 1).unwrap();
        let mut scan = cloud(&[[3.0, 0.0, -1.7]]);
        let mut labels = vec![ROAD as u32];
        let other = cloud(&[
            [5.0, 0.0, -1.7],
            [6.0, 1.0, -0.5],
            [7.0, 0.0, -1.6],
            [8.0, 0.0, -1.7],
            [0.0, 9.0, -1.7],
        ]);
        // Road with an instance id in the high bits, a car, other ground, unknown; and road
        // beside the neighbour that lands at (1, 0), 2.0 m from the scan's sensor: nearer than
        // min_range_m (9 m; the first point lands 11.3 m away), left out.
        let other_labels = [
            (7 << 16) | ROAD as u32,
            NOT_GROUND as u32,
            OTHER_GROUND as u32,
            UNKNOWN as u32,
            ROAD as u32,
        ];
        let ground = Ground::of(&other, &other_labels);
        assert_eq!(
            ground.labels.len(),
            3,
            "road, other ground and road: {ground:?}"
        );
        let added = append_ground(&mut scan, &mut labels, &ground, &to_scan, nb.min_range_m);
        assert_eq!(added, 2);
        assert_eq!(
            labels,
            vec![ROAD as u32, (7 << 16) | ROAD as u32, OTHER_GROUND as u32]
        );
        let got: Vec<[f32; 3]> = (0..scan.len())
            .map(|i| [scan.x[i], scan.y[i], scan.z[i]])
            .collect();
        let want = [[3.0, 0.0, -1.7], [10.0, 5.0, -1.7], [10.0, 7.0, -1.6]];
        for (g, w) in got.iter().zip(&want) {
            for a in 0..3 {
                assert!((g[a] - w[a]).abs() < 1e-5, "{got:?}");
            }
        }
        assert!(scan.is_consistent() && scan.intensity.is_none());
    }
}
