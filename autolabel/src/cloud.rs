//! The point-cloud type shared by every stage.
//!
//! Structure of arrays: `x`, `y`, `z` are always present (metres, sensor frame: x forward,
//! y left, z up for the usual automotive lidars); `intensity`, `ring` and `time` are present
//! only when the source file carries them. Point order is the source's order, so a label file
//! (one entry per point) lines up with indices into these arrays.

/// A lidar scan as structure of arrays, in its source's point order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    /// x coordinate of each point, metres.
    pub x: Vec<f32>,
    /// y coordinate of each point, metres.
    pub y: Vec<f32>,
    /// z coordinate of each point, metres.
    pub z: Vec<f32>,
    /// Return intensity / reflectivity, in the source's own units (KITTI: 0..1; nuScenes: 0..255).
    pub intensity: Option<Vec<f32>>,
    /// Laser ring (beam index), when the source records it.
    pub ring: Option<Vec<u16>>,
    /// Per-point time offset within the sweep, seconds, when the source records it.
    pub time: Option<Vec<f32>>,
}

impl PointCloud {
    /// An empty cloud with no optional fields.
    pub fn new() -> Self {
        Self::default()
    }

    /// An xyz-only cloud from three equally long coordinate vectors.
    ///
    /// # Panics
    /// Never: vectors of different lengths are truncated to the shortest.
    pub fn from_xyz(mut x: Vec<f32>, mut y: Vec<f32>, mut z: Vec<f32>) -> Self {
        let n = x.len().min(y.len()).min(z.len());
        x.truncate(n);
        y.truncate(n);
        z.truncate(n);
        Self {
            x,
            y,
            z,
            ..Self::default()
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when the cloud holds no point.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The point `i` as `[x, y, z]`.
    #[inline]
    pub fn xyz(&self, i: usize) -> [f32; 3] {
        [self.x[i], self.y[i], self.z[i]]
    }

    /// All points as `[x, y, z]` triples (a copy; for k-d trees and the like).
    pub fn xyz_vec(&self) -> Vec<[f32; 3]> {
        (0..self.len()).map(|i| self.xyz(i)).collect()
    }

    /// Names of the fields this cloud holds, in a fixed order (`x y z [intensity] [ring] [time]`).
    pub fn field_names(&self) -> Vec<&'static str> {
        let mut f = vec!["x", "y", "z"];
        if self.intensity.is_some() {
            f.push("intensity");
        }
        if self.ring.is_some() {
            f.push("ring");
        }
        if self.time.is_some() {
            f.push("time");
        }
        f
    }

    /// Check that every present field has one value per point.
    pub fn is_consistent(&self) -> bool {
        let n = self.len();
        self.y.len() == n
            && self.z.len() == n
            && self.intensity.as_ref().is_none_or(|v| v.len() == n)
            && self.ring.as_ref().is_none_or(|v| v.len() == n)
            && self.time.as_ref().is_none_or(|v| v.len() == n)
    }

    /// A new cloud holding the points at `idx`, in that order, with every present field.
    pub fn select(&self, idx: &[usize]) -> PointCloud {
        let pick_f = |v: &Vec<f32>| idx.iter().map(|&i| v[i]).collect::<Vec<f32>>();
        PointCloud {
            x: pick_f(&self.x),
            y: pick_f(&self.y),
            z: pick_f(&self.z),
            intensity: self.intensity.as_ref().map(pick_f),
            ring: self
                .ring
                .as_ref()
                .map(|v| idx.iter().map(|&i| v[i]).collect()),
            time: self.time.as_ref().map(pick_f),
        }
    }

    /// Number of points with a NaN or infinite coordinate.
    pub fn count_non_finite(&self) -> usize {
        (0..self.len())
            .filter(|&i| !(self.x[i].is_finite() && self.y[i].is_finite() && self.z[i].is_finite()))
            .count()
    }

    /// Axis-aligned bounds `(min, max)` over the finite points, `None` when there is none.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        let mut any = false;
        for i in 0..self.len() {
            let p = self.xyz(i);
            if !p.iter().all(|c| c.is_finite()) {
                continue;
            }
            any = true;
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        any.then_some((lo, hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn select_keeps_order_and_fields() {
        let mut c = PointCloud::from_xyz(vec![0., 1., 2.], vec![3., 4., 5.], vec![6., 7., 8.]);
        c.intensity = Some(vec![0.1, 0.2, 0.3]);
        let s = c.select(&[2, 0]);
        assert_eq!(s.x, vec![2., 0.]);
        assert_eq!(s.z, vec![8., 6.]);
        assert_eq!(s.intensity, Some(vec![0.3, 0.1]));
        assert!(s.ring.is_none());
        assert_eq!(s.field_names(), vec!["x", "y", "z", "intensity"]);
    }

    #[test]
    fn bounds_skip_non_finite() {
        let c = PointCloud::from_xyz(
            vec![0., f32::NAN, 2.],
            vec![1., 1., -1.],
            vec![0., 0., f32::INFINITY],
        );
        assert_eq!(c.count_non_finite(), 2);
        let (lo, hi) = c.bounds().unwrap();
        assert_eq!(lo, [0., 1., 0.]);
        assert_eq!(hi, [0., 1., 0.]);
    }
}
