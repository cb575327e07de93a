//! The vote: every point of the scan (at least `min_range_m` from its sensor) takes the
//! label its nearest neighbours in the accumulated, labelled cloud agree on, each neighbour
//! weighed `1 - d / radius`. Both sides are grouped in cubes of side `vote_voxel_m`: one
//! entry per cube of the accumulated cloud (its centroid, its points' label counts), and the
//! scan's points of one cube are voted together from their centroid. The `vote_neighbours`
//! nearest entries within `vote_radius_m` are found by a sweep over the cube lattice
//! ([`super::lattice`]; the same neighbours as a k-d tree's k-nearest-within-radius query,
//! which `tests` check against kiddo's).

use crate::classes::{NOT_GROUND, OTHER_GROUND, ROAD};

use super::floor::floor_i32;
use super::lattice::{Cube, Lattice};
use super::params::AccumulateParams;

/// Counts of one vote.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VoteStats {
    /// Points of the scan voted on.
    pub voted: usize,
    /// Voted points whose neighbours disagreed (winner's share below `min_agreement`).
    pub disagreed: usize,
    /// Voted points whose label differs from their own in the accumulated labelling.
    pub changed: usize,
}

/// The points of `xyz` (those `keep` accepts) grouped by the cube of side `voxel` they fall
/// in: the point indices in group order, where each group starts (plus the end) and each
/// group's cube. Groups are in the lexicographic order of their cube's (x, y, z) index,
/// points within a group in index order.
pub fn voxel_groups(
    xyz: &[[f32; 3]],
    voxel: f32,
    keep: impl Fn(usize) -> bool,
) -> (Vec<u32>, Vec<usize>, Vec<Cube>) {
    let mut idx: Vec<u32> = Vec::with_capacity(xyz.len());
    let mut cube: Vec<Cube> = Vec::with_capacity(xyz.len());
    let (mut least, mut most) = ([i32::MAX; 3], [i32::MIN; 3]);
    for i in (0..xyz.len()).filter(|&i| keep(i)) {
        let c = xyz[i].map(|v| floor_i32(v / voxel));
        for a in 0..3 {
            least[a] = least[a].min(c[a]);
            most[a] = most[a].max(c[a]);
        }
        idx.push(i as u32);
        cube.push(c);
    }
    // One integer per kept point: its cube's place in the box of the kept cubes, x then y
    // then z (the lexicographic order), below 2^96.
    if cube.is_empty() {
        return (Vec::new(), vec![0], Vec::new());
    }
    let ext = [0, 1, 2].map(|a| (i64::from(most[a]) - i64::from(least[a]) + 1) as u128);
    let off = |c: &Cube, a: usize| (i64::from(c[a]) - i64::from(least[a])) as u128;
    let keys: Vec<u128> = cube
        .iter()
        .map(|c| (off(c, 0) * ext[1] + off(c, 1)) * ext[2] + off(c, 2))
        .collect();
    // Packed with the positions in a u64 where the box allows (always but for far outliers).
    let (order, starts) = super::radix::groups(&keys);
    let cubes = starts[..starts.len() - 1]
        .iter()
        .map(|&s| cube[order[s] as usize])
        .collect();
    let order = order.iter().map(|&k| idx[k as usize]).collect();
    (order, starts, cubes)
}

/// The mean of the points `group` (at least one), summed in the given order.
fn centroid(xyz: &[[f32; 3]], group: impl Iterator<Item = u32>) -> [f32; 3] {
    let mut c = [0.0f32; 3];
    let mut n = 0usize;
    for i in group {
        n += 1;
        for (a, v) in c.iter_mut().zip(xyz[i as usize]) {
            *a += v;
        }
    }
    c.map(|v| v / n as f32)
}

/// The index of a label among the three that vote (unknown does not).
pub(super) fn slot(l: u16) -> Option<usize> {
    match l {
        ROAD => Some(0),
        OTHER_GROUND => Some(1),
        NOT_GROUND => Some(2),
        _ => None,
    }
}

pub(super) const LABELS: [u16; 3] = [ROAD, OTHER_GROUND, NOT_GROUND];

/// The cubes of one vote, from one grouping of the cloud: the entries (the labelled points
/// that can be a neighbour of a voted point, at least `min_range_m - vote_radius_m` from the
/// sensor: each cube's centroid and label counts) and the queries (the scan's points at
/// least `min_range_m` from it: each cube's centroid and points), both in cube order.
#[derive(Default)]
struct VoteCubes {
    entries: Vec<Cube>,
    entry_centroids: Vec<[f32; 3]>,
    counts: Vec<[f32; 3]>,
    queries: Vec<Cube>,
    query_centroids: Vec<[f32; 3]>,
    /// The queries' points, cube by cube: `points[starts[q]..starts[q + 1]]`.
    points: Vec<u32>,
    starts: Vec<usize>,
}

impl VoteCubes {
    fn of(xyz: &[[f32; 3]], labels: &[u16], own: usize, p: &AccumulateParams) -> Self {
        // Per point, once: whether it is an entry (bit 0) and a query (bit 1).
        let reach = (p.min_range_m - p.vote_radius_m).max(0.0);
        let (reach2, query2) = (reach * reach, p.min_range_m * p.min_range_m);
        let flags: Vec<u8> = xyz
            .iter()
            .zip(labels)
            .enumerate()
            .map(|(i, (q, &l))| {
                let d2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
                let entry = d2.is_finite() && d2 >= reach2 && slot(l).is_some();
                let query = i < own && d2.is_finite() && d2 >= query2;
                u8::from(entry) | u8::from(query) << 1
            })
            .collect();
        let entry = |i: u32| flags[i as usize] & 1 != 0;
        let query = |i: u32| flags[i as usize] & 2 != 0;
        let (order, starts, cubes) = voxel_groups(xyz, p.vote_voxel_m, |i| flags[i] != 0);
        let mut v = VoteCubes {
            starts: vec![0],
            ..Default::default()
        };
        for (w, cube) in starts.windows(2).zip(&cubes) {
            let g = &order[w[0]..w[1]];
            if g.iter().any(|&i| entry(i)) {
                let members = || g.iter().copied().filter(|&i| entry(i));
                let mut c = [0.0f32; 3];
                for i in members() {
                    if let Some(s) = slot(labels[i as usize]) {
                        c[s] += 1.0;
                    }
                }
                v.entries.push(*cube);
                v.entry_centroids.push(centroid(xyz, members()));
                v.counts.push(c);
            }
            let first = v.points.len();
            v.points.extend(g.iter().copied().filter(|&i| query(i)));
            if v.points.len() > first {
                v.queries.push(*cube);
                v.query_centroids
                    .push(centroid(xyz, v.points[first..].iter().copied()));
                v.starts.push(v.points.len());
            }
        }
        v
    }
}

/// The labels of the scan's `own` points (the first of `xyz`), voted in the accumulated
/// cloud `xyz` labelled `labels`; a point whose neighbours disagree gets `fallback[i]`, a
/// point nearer than `min_range_m` (no neighbour scan reaches there) keeps its own label.
pub fn vote(
    xyz: &[[f32; 3]],
    labels: &[u16],
    own: usize,
    fallback: &[u16],
    p: &AccumulateParams,
) -> (Vec<u16>, VoteStats) {
    let v = VoteCubes::of(xyz, labels, own, p);
    let mut out = labels[..own].to_vec();
    let mut st = VoteStats::default();
    if v.entries.is_empty() {
        return (out, st);
    }
    let lattice = Lattice {
        cubes: &v.entries,
        centroids: &v.entry_centroids,
        reach: (p.vote_radius_m / p.vote_voxel_m).ceil() as i32,
    };
    let k = p.vote_neighbours.max(1);
    lattice.sweep(
        &v.queries,
        &v.query_centroids,
        p.vote_radius_m,
        k,
        |q, found| {
            let group = &v.points[v.starts[q]..v.starts[q + 1]];
            let mut wt = [0.0f32; 3];
            for &(d2, e) in found {
                let f = 1.0 - d2.sqrt() / p.vote_radius_m;
                for (a, n) in wt.iter_mut().zip(v.counts[e as usize]) {
                    *a += f * n;
                }
            }
            let total: f32 = wt.iter().sum();
            if total <= 0.0 {
                return;
            }
            let (best, wb) =
                (0..3)
                    .map(|s| (s, wt[s]))
                    .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
            let agreed = wb >= p.min_agreement * total;
            for &i in group {
                let i = i as usize;
                st.voted += 1;
                let new = if agreed {
                    LABELS[best]
                } else {
                    st.disagreed += 1;
                    fallback[i]
                };
                if new != out[i] {
                    st.changed += 1;
                }
                out[i] = new;
            }
        },
    );
    (out, st)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classes::UNKNOWN;
    use std::collections::HashMap;

    type Cubes = HashMap<[i32; 3], Vec<usize>>;

    /// Points grouped by cube, formed here with a hash map (the code under test sorts).
    fn cubes(xyz: &[[f32; 3]], idx: impl Iterator<Item = usize>, v: f32) -> Cubes {
        let mut m = Cubes::new();
        for i in idx {
            m.entry(xyz[i].map(|c| (c / v).floor() as i32))
                .or_default()
                .push(i);
        }
        m
    }

    fn mean(xyz: &[[f32; 3]], g: &[usize]) -> [f32; 3] {
        let mut c = [0.0f32; 3];
        for &i in g {
            for a in 0..3 {
                c[a] += xyz[i][a];
            }
        }
        c.map(|v| v / g.len() as f32)
    }

    #[test]
    fn voxel_groups_match_a_tuple_sort() {
        // Groups and order equal those of sorting (cube, index) tuples, negative cubes and
        // cubes far apart included.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut xyz: Vec<[f32; 3]> = (0..5000)
            .map(|_| {
                [
                    rng.gen_range(-10.0..10.0),
                    rng.gen_range(-10.0..10.0),
                    rng.gen_range(-1.0..1.0),
                ]
            })
            .collect();
        let v = 0.25;
        // Without the outlier the cubes' box packs in a u64 key; with it, in a u128.
        check_groups(&xyz, v);
        xyz.push([1e7, -1e7, 0.0]);
        check_groups(&xyz, v);
        assert_eq!(voxel_groups(&xyz, v, |_| false), (vec![], vec![0], vec![]));
    }

    fn check_groups(xyz: &[[f32; 3]], v: f32) {
        let (order, starts, cubes) = voxel_groups(xyz, v, |i| i % 7 != 0);
        let mut keyed: Vec<([i32; 3], u32)> = (0..xyz.len())
            .filter(|i| i % 7 != 0)
            .map(|i| (xyz[i].map(|c| (c / v).floor() as i32), i as u32))
            .collect();
        keyed.sort_unstable();
        assert_eq!(order, keyed.iter().map(|k| k.1).collect::<Vec<_>>());
        let want: Vec<usize> = (0..keyed.len())
            .filter(|&k| k == 0 || keyed[k - 1].0 != keyed[k].0)
            .chain([keyed.len()])
            .collect();
        assert_eq!(starts, want);
        let want_cubes: Vec<[i32; 3]> =
            want[..want.len() - 1].iter().map(|&k| keyed[k].0).collect();
        assert_eq!(cubes, want_cubes);
    }

    #[test]
    fn vote_matches_brute_force() {
        // A seeded cloud of 3000 points in a 6 m x 6 m x 1 m block 20 m ahead, labels in
        // stripes with noise: every voted label equals a brute-force vote over all cubes.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 3000;
        let xyz: Vec<[f32; 3]> = (0..n)
            .map(|_| {
                [
                    rng.gen_range(20.0..26.0),
                    rng.gen_range(-3.0..3.0),
                    rng.gen_range(-2.0..-1.0),
                ]
            })
            .collect();
        let labels: Vec<u16> = xyz
            .iter()
            .map(|q| {
                if rng.gen::<f32>() < 0.15 {
                    [ROAD, OTHER_GROUND, NOT_GROUND, UNKNOWN][rng.gen_range(0..4)]
                } else if q[1] < 0.0 {
                    ROAD
                } else {
                    OTHER_GROUND
                }
            })
            .collect();
        let own = 1000;
        let fallback = vec![UNKNOWN; own];
        let p = AccumulateParams::default();
        let (out, st) = vote(&xyz, &labels, own, &fallback, &p);
        let all = cubes(
            &xyz,
            (0..n).filter(|&i| labels[i] != UNKNOWN),
            p.vote_voxel_m,
        );
        let entries: Vec<([f32; 3], [f32; 3])> = all
            .values()
            .map(|g| {
                let mut c = [0.0; 3];
                for &i in g {
                    c[slot(labels[i]).unwrap()] += 1.0;
                }
                (mean(&xyz, g), c)
            })
            .collect();
        let mut voted = 0;
        for g in cubes(&xyz, 0..own, p.vote_voxel_m).values() {
            let q = mean(&xyz, g);
            let mut d: Vec<(f32, usize)> = entries
                .iter()
                .enumerate()
                .map(|(j, e)| {
                    (
                        (0..3).map(|a| (e.0[a] - q[a]).powi(2)).sum::<f32>().sqrt(),
                        j,
                    )
                })
                .filter(|&(e, _)| e <= p.vote_radius_m)
                .collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0));
            d.truncate(p.vote_neighbours);
            let mut w = [0.0f32; 3];
            for (e, j) in d {
                for (ws, es) in w.iter_mut().zip(entries[j].1) {
                    *ws += (1.0 - e / p.vote_radius_m) * es;
                }
            }
            let total: f32 = w.iter().sum();
            let best = (0..3).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap();
            for &i in g {
                if total <= 0.0 {
                    assert_eq!(out[i], labels[i], "point {i}");
                    continue;
                }
                voted += 1;
                let want = if w[best] >= p.min_agreement * total {
                    LABELS[best]
                } else {
                    UNKNOWN
                };
                assert_eq!(out[i], want, "point {i}");
            }
        }
        assert_eq!(st.voted, voted);
        assert!(
            st.voted > 900 && st.disagreed > 0 && st.changed > 0,
            "{st:?}"
        );
    }

    #[test]
    fn near_points_keep_their_own_label() {
        let xyz = [[3.0, 0.0, -1.7], [3.1, 0.0, -1.7], [3.2, 0.0, -1.7]];
        let labels = [ROAD, OTHER_GROUND, OTHER_GROUND];
        let (out, st) = vote(&xyz, &labels, 1, &[UNKNOWN], &AccumulateParams::default());
        assert_eq!(out, vec![ROAD]);
        assert_eq!(st.voted, 0);
    }
}
