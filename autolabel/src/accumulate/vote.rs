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
    // One integer per kept point, `(x, y, z, position)` in 32 bits each (the cube indices
    // offset by their least value, so that they order as unsigned and differ in few bytes;
    // the position among the kept points, ascending as the index is): an integer radix
    // sort, several times faster than sorting tuples.
    let mut idx: Vec<u32> = Vec::with_capacity(xyz.len());
    let mut cube: Vec<Cube> = Vec::with_capacity(xyz.len());
    let mut least = [i32::MAX; 3];
    for i in (0..xyz.len()).filter(|&i| keep(i)) {
        let c = xyz[i].map(|v| floor_i32(v / voxel));
        for (m, &v) in least.iter_mut().zip(&c) {
            *m = (*m).min(v);
        }
        idx.push(i as u32);
        cube.push(c);
    }
    let off = |v: i32, a: usize| (i64::from(v) - i64::from(least[a])) as u32 as u128;
    let mut keyed: Vec<u128> = cube
        .iter()
        .enumerate()
        .map(|(k, c)| {
            (off(c[0], 0) << 96) | (off(c[1], 1) << 64) | (off(c[2], 2) << 32) | k as u128
        })
        .collect();
    super::radix::sort_upper_96(&mut keyed);
    let mut starts = Vec::new();
    let mut cubes = Vec::new();
    for k in 0..keyed.len() {
        if k == 0 || keyed[k - 1] >> 32 != keyed[k] >> 32 {
            starts.push(k);
            cubes.push(cube[keyed[k] as u32 as usize]);
        }
    }
    starts.push(keyed.len());
    let order = keyed.iter().map(|&v| idx[v as u32 as usize]).collect();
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
        let d2: Vec<f32> = xyz
            .iter()
            .map(|q| q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
            .collect();
        let far = |i: usize, r: f32| d2[i].is_finite() && d2[i] >= r * r;
        let reach = (p.min_range_m - p.vote_radius_m).max(0.0);
        let entry = |i: u32| slot(labels[i as usize]).is_some() && far(i as usize, reach);
        let query = |i: u32| (i as usize) < own && far(i as usize, p.min_range_m);
        let (order, starts, cubes) =
            voxel_groups(xyz, p.vote_voxel_m, |i| entry(i as u32) || query(i as u32));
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
        xyz.push([1e7, -1e7, 0.0]);
        let v = 0.25;
        let (order, starts, cubes) = voxel_groups(&xyz, v, |i| i % 7 != 0);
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
