//! The temporal vote: labels that agree over time. After every scan of a window has been
//! labelled with its neighbours ([`super::Accumulator::label_window`]), each scan's points
//! are voted once more by the labels of the scans around it (itself and the K before and
//! after), in the drive's frame, so that a place keeps its label from one scan to the next.
//!
//! Each scan *splats* its labels (road, other ground, not ground) onto a lattice of
//! spacing `temporal_voxel_m` in the drive's frame: a point adds its trilinear weights to the
//! 8 lattice nodes around it, and a node's weights are scaled so that one scan weighs at most
//! 1 there (each scan one voter, however densely it saw the place). A point's vote is the
//! trilinear interpolation, at its position, of the nodes' weights summed over the window.
//! The rule:
//! - a point labelled not ground keeps its label;
//! - in a lattice column (`temporal_voxel_m` square in the drive's x, y) in which something
//!   stands in the scan (a not-ground point, or points of any label whose heights span more
//!   than one lattice spacing: within the labeller's `min_range_m` every point is unknown),
//!   no point becomes road: where a vehicle stands in this scan, other scans saw the road
//!   there, and their vote would turn the vehicle's lowest points to road. A road point
//!   there takes whichever of other ground and not ground outweighs road (the lowest points
//!   of a parked car, labelled not ground in the scans around); others keep their label;
//! - any other ground point takes whichever of road and other ground has more weight, its
//!   own label on a tie;
//! - an unknown point (nearer than the labeller's `preprocess.min_range_m`, or left out by
//!   it) takes the label with the most weight when the weights around it sum to at least
//!   `temporal_min_weight` (other scans saw the place from farther away).

use nalgebra::Isometry3;

use crate::classes::{NOT_GROUND, OTHER_GROUND, ROAD, UNKNOWN};
use crate::PointCloud;

use super::floor::floor_i64;
use super::radix::groups;
use super::vote::{slot, LABELS};

/// Bits per axis of a packed lattice node (nodes within 2^20 spacings of the drive's origin,
/// 314 km at 0.3 m; farther ones are clamped onto that range).
const AXIS_BITS: u32 = 21;
const AXIS_HALF: i64 = 1 << (AXIS_BITS - 1);

/// Counts of one temporal vote.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TemporalStats {
    /// Scans that voted (the scan itself among them).
    pub scans: usize,
    /// Ground and unknown points in a column where something stands in the scan (none of
    /// them becomes road).
    pub held: usize,
    /// Ground points whose label the vote changed.
    pub changed: usize,
    /// Unknown points the vote gave a label.
    pub unknown_labelled: usize,
}

fn pack(n: [i64; 3]) -> u64 {
    let axis = |v: i64| (v.clamp(-AXIS_HALF, AXIS_HALF - 1) + AXIS_HALF) as u64;
    (axis(n[0]) << (2 * AXIS_BITS)) | (axis(n[1]) << AXIS_BITS) | axis(n[2])
}

/// The points of a scan in the drive's frame, in lattice units: the pose as one 3 x 4
/// matrix, scaled by the lattice spacing.
struct ToLattice([[f64; 4]; 3]);

impl ToLattice {
    fn new(pose: &Isometry3<f64>, voxel: f64) -> Self {
        let m = pose.to_homogeneous() / voxel;
        Self(std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])))
    }

    #[inline]
    fn of(&self, scan: &PointCloud, i: usize) -> [f64; 3] {
        let [x, y, z] = scan.xyz(i).map(f64::from);
        self.0.map(|r| r[0] * x + r[1] * y + r[2] * z + r[3])
    }
}

/// The packed offset of corner `c` of a lattice cube: bit 2 of `c` steps x, bit 1 y, bit 0 z.
fn corner_offset(c: usize) -> u64 {
    (((c >> 2) & 1) as u64) << (2 * AXIS_BITS)
        | (((c >> 1) & 1) as u64) << AXIS_BITS
        | (c & 1) as u64
}

/// The trilinear weights of the 8 corners (order of [`corner_offset`]) of a point at `frac`
/// within its cube.
fn trilinear(frac: [f32; 3]) -> [f32; 8] {
    std::array::from_fn(|c| {
        let d = [(c >> 2) & 1, (c >> 1) & 1, c & 1];
        (0..3)
            .map(|a| if d[a] == 1 { frac[a] } else { 1.0 - frac[a] })
            .product()
    })
}

/// `a` (sorted, unique) united with `a + shift`, sorted and unique.
fn union_shifted(a: &[u64], shift: u64) -> Vec<u64> {
    let mut out = Vec::with_capacity(2 * a.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < a.len() {
        let x = a.get(i).copied().unwrap_or(u64::MAX);
        let y = a.get(j).map_or(u64::MAX, |v| v + shift);
        let m = x.min(y);
        i += usize::from(x == m);
        j += usize::from(y == m);
        out.push(m);
    }
    out
}

/// What the scan's own vote needs: each point's cube (index into `cubes`) and position in
/// it, each cube's 8 nodes (indices into the splat's nodes) and whether something stands in
/// its column.
#[derive(Debug, Clone, Default)]
struct Own {
    cube_of: Vec<u32>,
    frac: Vec<[f32; 3]>,
    corners: Vec<[u32; 8]>,
    held: Vec<bool>,
}

/// One scan's labels on the lattice: the nodes around its points (sorted) with the scan's
/// weight for road, other ground and not ground at each (summing to at most 1), and, when
/// asked for, what the scan's own vote needs.
#[derive(Debug, Clone, Default)]
pub struct Splat {
    nodes: Vec<u64>,
    weights: Vec<[f32; 3]>,
    own: Option<Own>,
}

/// A scan's points grouped by lattice cube (sorted by packed key: x, then y, then z).
struct Cubes {
    keys: Vec<u64>,
    /// Per cube, the label weights its points give each of its 8 corners.
    corner_weights: Vec<[[f32; 3]; 8]>,
    /// Per cube, its points' least and greatest height (lattice units) and whether one of
    /// them is not ground.
    z_span: Vec<(f64, f64, bool)>,
    cube_of: Vec<u32>,
    frac: Vec<[f32; 3]>,
}

impl Cubes {
    fn of(scan: &PointCloud, pose: &Isometry3<f64>, labels: &[u16], voxel: f64) -> Self {
        let n = scan.len();
        let mut frac = Vec::with_capacity(n);
        let mut z = Vec::with_capacity(n);
        let mut cube: Vec<[i64; 3]> = Vec::with_capacity(n);
        let to_lattice = ToLattice::new(pose, voxel);
        for i in 0..n {
            let u = to_lattice.of(scan, i);
            let b = u.map(floor_i64);
            frac.push([0, 1, 2].map(|a| (u[a] - b[a] as f64) as f32));
            z.push(u[2]);
            cube.push(b.map(|v| v.clamp(-AXIS_HALF, AXIS_HALF - 1)));
        }
        // Sorted by a key local to the scan (the cube offset from the scan's least cube per
        // axis, in one integer: the same x, y, z order as the packed key, in fewer bytes for
        // the radix sort to pass over).
        let lo = [0, 1, 2].map(|a| cube.iter().map(|c| c[a]).min().unwrap_or(0));
        let hi = [0, 1, 2].map(|a| cube.iter().map(|c| c[a]).max().unwrap_or(0));
        let ext = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as u64);
        let local = |c: &[i64; 3]| {
            let d = [0, 1, 2].map(|a| (c[a] - lo[a]) as u64);
            (d[0] * ext[1] + d[1]) * ext[2] + d[2]
        };
        let keys: Vec<u64> = cube.iter().map(local).collect();
        let (order, _) = groups(&keys);
        let mut c = Cubes {
            keys: Vec::new(),
            corner_weights: Vec::new(),
            z_span: Vec::new(),
            cube_of: vec![0; n],
            frac,
        };
        for &i in &order {
            let i = i as usize;
            let key = pack(cube[i]);
            if c.keys.last() != Some(&key) {
                c.keys.push(key);
                c.corner_weights.push([[0.0; 3]; 8]);
                c.z_span.push((f64::MAX, f64::MIN, false));
            }
            let k = c.keys.len() - 1;
            c.cube_of[i] = k as u32;
            if let Some(s) = slot(labels[i]) {
                for (cw, w) in c.corner_weights[k].iter_mut().zip(trilinear(c.frac[i])) {
                    cw[s] += w;
                }
            }
            let zs = &mut c.z_span[k];
            *zs = (
                zs.0.min(z[i]),
                zs.1.max(z[i]),
                zs.2 || labels[i] == NOT_GROUND,
            );
        }
        c
    }

    /// Whether something stands in each cube's column: a not-ground point, or heights that
    /// span more than one lattice spacing (cubes of a column are adjacent in key order).
    fn held(&self) -> Vec<bool> {
        let column = |k: u64| k >> AXIS_BITS;
        let mut held = vec![false; self.keys.len()];
        let mut start = 0;
        while start < self.keys.len() {
            let col = column(self.keys[start]);
            let end = (start..self.keys.len())
                .find(|&k| column(self.keys[k]) != col)
                .unwrap_or(self.keys.len());
            let span = &self.z_span[start..end];
            let lo = span.iter().map(|s| s.0).fold(f64::MAX, f64::min);
            let hi = span.iter().map(|s| s.1).fold(f64::MIN, f64::max);
            let h = hi - lo > 1.0 || span.iter().any(|s| s.2);
            held[start..end].iter_mut().for_each(|x| *x = h);
            start = end;
        }
        held
    }
}

impl Splat {
    /// Splat `labels` (one per point of `scan`, whose pose in the drive's frame is `pose`) on
    /// the lattice of spacing `voxel` metres; `own` keeps what the scan's own vote needs.
    pub fn new(
        scan: &PointCloud,
        pose: &Isometry3<f64>,
        labels: &[u16],
        voxel: f32,
        own: bool,
    ) -> Self {
        let c = Cubes::of(scan, pose, labels, f64::from(voxel));
        // The nodes: every cube's 8 corners, as three unions of shifted copies.
        let mut nodes = union_shifted(&c.keys, corner_offset(1));
        nodes = union_shifted(&nodes, corner_offset(2));
        nodes = union_shifted(&nodes, corner_offset(4));
        let mut corners = vec![[0u32; 8]; c.keys.len()];
        let mut weights = vec![[0f32; 3]; nodes.len()];
        // One forward walk over the nodes per corner (the cubes' corners `o` ascend with the
        // cubes): `o` indexes each cube's corners and weights alike.
        #[allow(clippy::needless_range_loop)]
        for o in 0..8 {
            let mut j = 0;
            for (k, &key) in c.keys.iter().enumerate() {
                let want = key + corner_offset(o);
                while nodes[j] < want {
                    j += 1;
                }
                corners[k][o] = j as u32;
                for (w, cw) in weights[j].iter_mut().zip(c.corner_weights[k][o]) {
                    *w += cw;
                }
            }
        }
        for v in &mut weights {
            let sum: f32 = v.iter().sum();
            if sum > 1.0 {
                v.iter_mut().for_each(|x| *x /= sum);
            }
        }
        let own = own.then(|| Own {
            held: c.held(),
            cube_of: c.cube_of,
            frac: c.frac,
            corners,
        });
        Splat {
            nodes,
            weights,
            own,
        }
    }

    /// The weights of `others` added to this splat's own, at this splat's nodes (a merge of
    /// the sorted node lists).
    fn summed(&self, others: &[&Splat]) -> Vec<[f32; 3]> {
        let mut total = self.weights.clone();
        for o in others {
            let mut j = 0;
            for (i, &key) in self.nodes.iter().enumerate() {
                while j < o.nodes.len() && o.nodes[j] < key {
                    j += 1;
                }
                if j < o.nodes.len() && o.nodes[j] == key {
                    for (t, w) in total[i].iter_mut().zip(o.weights[j]) {
                        *t += w;
                    }
                }
            }
        }
        total
    }
}

/// What the vote of `v` (road, other ground, not ground weights) gives a point labelled
/// `own`, `held` when something stands in its column in its scan (no point becomes road
/// there); `None`: its own.
fn decide(own: u16, v: [f32; 3], held: bool, min_weight: f32) -> Option<u16> {
    let best = (0..3).fold(0, |b, k| if v[k] > v[b] { k } else { b });
    match own {
        ROAD if held => (best != 0 && v[best] > v[0]).then_some(LABELS[best]),
        ROAD | OTHER_GROUND if !held => {
            let (r, g) = (v[0], v[1]);
            let win = if r >= g { ROAD } else { OTHER_GROUND };
            let own_w = if own == ROAD { r } else { g };
            (win != own && v[slot(win)?] > own_w).then_some(win)
        }
        UNKNOWN if !held && v.iter().sum::<f32>() >= min_weight => Some(LABELS[best]),
        _ => None,
    }
}

/// The temporal vote on a scan: `labels` (the scan's labels in its window's labelling, the
/// ones `own` was splatted from), `own` its splat (made with `own = true`; a splat without
/// gives the labels unchanged), `others` the splats of the scans around it; `min_weight` is
/// `temporal_min_weight`. The rule is in the module docs.
pub fn vote(
    labels: &[u16],
    own: &Splat,
    others: &[&Splat],
    min_weight: f32,
) -> (Vec<u16>, TemporalStats) {
    let mut out = labels.to_vec();
    let mut st = TemporalStats {
        scans: 1 + others.len(),
        ..Default::default()
    };
    let Some(o) = &own.own else {
        return (out, st);
    };
    let total = own.summed(others);
    for (i, l) in out.iter_mut().enumerate() {
        if *l == NOT_GROUND || slot(*l).is_none() && *l != UNKNOWN {
            continue;
        }
        let cube = o.cube_of[i] as usize;
        let held = o.held[cube];
        st.held += usize::from(held);
        let mut v = [0f32; 3];
        for (&node, w) in o.corners[cube].iter().zip(trilinear(o.frac[i])) {
            let t = total[node as usize];
            (0..3).for_each(|k| v[k] += w * t[k]);
        }
        if let Some(new) = decide(*l, v, held, min_weight) {
            if *l == UNKNOWN {
                st.unknown_labelled += 1;
            } else {
                st.changed += 1;
            }
            *l = new;
        }
    }
    (out, st)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(pts: &[[f32; 3]]) -> PointCloud {
        let mut c = PointCloud::default();
        for p in pts {
            c.x.push(p[0]);
            c.y.push(p[1]);
            c.z.push(p[2]);
        }
        c
    }

    #[test]
    fn corner_weights_are_trilinear_and_sum_to_one() {
        // Hand derivation: at (0.25, 0.5, 0.75) of a unit cube, the corner (1, 0, 1) weighs
        // 0.25 * 0.5 * 0.75 = 0.09375 and (0, 1, 0) weighs 0.75 * 0.5 * 0.25 = 0.09375;
        // (0, 0, 0) 0.75 * 0.5 * 0.25 too.
        let w = trilinear([0.25, 0.5, 0.75]);
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert!((w[0b101] - 0.09375).abs() < 1e-6, "{w:?}");
        assert!((w[0b010] - 0.09375).abs() < 1e-6, "{w:?}");
        assert!((w[0] - 0.09375).abs() < 1e-6, "{w:?}");
        assert_eq!(pack([3, -2, 0]) + corner_offset(0b111), pack([4, -1, 1]));
        assert_eq!(union_shifted(&[1, 3, 10], 2), vec![1, 3, 5, 10, 12]);
    }

    #[test]
    fn one_scan_weighs_at_most_one_at_a_node() {
        // 50 road points at one place (1.1, 1.2, 0.1) on a 0.5 m lattice: lattice position
        // (2.2, 2.4, 0.2); each of the 8 nodes gets 50 x its trilinear weight, scaled down
        // to 1 where that exceeds 1; one point alone keeps its trilinear weights.
        let id = Isometry3::identity();
        let many = Splat::new(&cloud(&[[1.1, 1.2, 0.1]; 50]), &id, &[ROAD; 50], 0.5, false);
        assert_eq!(many.nodes.len(), 8);
        for w in &many.weights {
            assert!(w[0] <= 1.0 + 1e-6 && w[1] == 0.0 && w[2] == 0.0, "{w:?}");
        }
        // Fractions (0.2, 0.4, 0.2): the node (3, 3, 1) weighs 0.2 * 0.4 * 0.2 = 0.016, times
        // 50 = 0.8; the next least, 0.2 * 0.6 * 0.2 = 0.024, times 50 is over 1: all others 1.
        for (k, w) in many.nodes.iter().zip(&many.weights) {
            let want = if *k == pack([3, 3, 1]) { 0.8 } else { 1.0 };
            assert!((w[0] - want).abs() < 1e-5, "{w:?}");
        }
        let one = Splat::new(&cloud(&[[1.1, 1.2, 0.1]]), &id, &[ROAD], 0.5, false);
        let sum: f32 = one.weights.iter().map(|w| w[0]).sum();
        assert!((sum - 1.0).abs() < 1e-5);
        // The node (2, 2, 0) weighs 0.8 * 0.6 * 0.8 = 0.384.
        let i = one.nodes.binary_search(&pack([2, 2, 0])).unwrap();
        assert!(
            (one.weights[i][0] - 0.384).abs() < 1e-5,
            "{:?}",
            one.weights[i]
        );
    }

    #[test]
    fn a_scan_outvoted_by_its_neighbours_takes_their_label_unless_held() {
        // A 2 x 2 m patch of ground at z = 0 on a 0.1 m grid, labelled other ground in the
        // scan and road in two neighbours: the scan's points become road; where a
        // not-ground point of the scan stands over the patch, its column keeps other ground;
        // the scan's unknown points take road.
        let mut pts = Vec::new();
        for a in 0..20 {
            for b in 0..20 {
                pts.push([a as f32 * 0.1 + 0.05, b as f32 * 0.1 + 0.05, 0.0]);
            }
        }
        let n = pts.len();
        let mut own_labels = vec![OTHER_GROUND; n];
        own_labels[0] = UNKNOWN;
        pts.push([1.01, 1.01, 0.5]);
        own_labels.push(NOT_GROUND);
        let scan = cloud(&pts);
        let flat = cloud(&pts[..n]);
        let id = Isometry3::identity();
        let own = Splat::new(&scan, &id, &own_labels, 0.3, true);
        let nb = Splat::new(&flat, &id, &vec![ROAD; n], 0.3, false);
        let (out, st) = vote(&own_labels, &own, &[&nb, &nb], 0.5);
        assert_eq!(out[n], NOT_GROUND);
        assert_eq!(out[0], ROAD);
        // The not-ground point's column is x, y in [0.9, 1.2): points 0.95, 1.05, 1.15
        // (grid steps 9 .. 11) keep other ground.
        for (i, &l) in out.iter().enumerate().take(n).skip(1) {
            let held = (9..12).contains(&(i / 20)) && (9..12).contains(&(i % 20));
            assert_eq!(l, if held { OTHER_GROUND } else { ROAD }, "point {i}");
        }
        assert_eq!((st.scans, st.held, st.unknown_labelled), (3, 9, 1));
        assert_eq!(st.changed, n - 1 - 9);
    }

    #[test]
    fn a_tie_keeps_the_own_label_and_sparse_unknowns_stay_unknown() {
        assert_eq!(decide(ROAD, [0.5, 0.5, 0.0], false, 0.5), None);
        assert_eq!(
            decide(ROAD, [0.4, 0.6, 0.0], false, 0.5),
            Some(OTHER_GROUND)
        );
        // Held: road may only give way (to not ground too), other ground and unknown stay.
        assert_eq!(decide(ROAD, [0.5, 0.2, 0.6], true, 0.5), Some(NOT_GROUND));
        assert_eq!(decide(ROAD, [0.7, 0.2, 0.6], true, 0.5), None);
        assert_eq!(decide(OTHER_GROUND, [2.0, 0.0, 0.0], true, 0.5), None);
        // Not ground is no choice for a ground point.
        assert_eq!(
            decide(OTHER_GROUND, [0.1, 0.0, 3.0], false, 0.5),
            Some(ROAD)
        );
        assert_eq!(decide(UNKNOWN, [0.1, 0.1, 0.1], false, 0.5), None);
        assert_eq!(
            decide(UNKNOWN, [0.1, 0.1, 0.4], false, 0.5),
            Some(NOT_GROUND)
        );
        assert_eq!(decide(NOT_GROUND, [3.0, 0.0, 0.0], false, 0.5), None);
    }
}
