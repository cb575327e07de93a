//! Nearest neighbours within a radius among cube centroids, found by sweeping the cube
//! lattice: the entries (centroids of the cubes of a cloud, their cubes in lexicographic
//! order) and the queries (the same for another cloud, also in order) are walked together.
//! An entry within `radius` of a query lies at most `ceil(radius / side)` cubes from the
//! query's cube along each axis, so each query looks at a `(2 reach + 1)^2` block of
//! columns. The entries' distinct columns are listed once, in order; for each x offset the
//! block's columns are one contiguous run of that list and their entries one contiguous run
//! of the entries, whose ends only move forward as the queries advance (two cursors per x
//! offset). No tree is built, and no search descends one.

/// Cube index of a point: `floor(v / side)` per axis ([`super::floor::floor_i32`]).
pub type Cube = [i32; 3];

/// Entries sorted by cube (lexicographic), with their centroids.
pub struct Lattice<'a> {
    /// The entries' cubes, ascending.
    pub cubes: &'a [Cube],
    /// The entries' centroids, metres.
    pub centroids: &'a [[f32; 3]],
    /// Cubes along each axis an entry within the radius can lie from a query's cube.
    pub reach: i32,
}

/// An entry found for a query: its squared distance (m^2) and its index.
pub type Found = (f32, u32);

/// A column `(x, y)` as one integer (an i32 with its sign bit flipped orders as a u32): the
/// lattice's column order is the integers' order.
#[inline]
fn column(x: i32, y: i32) -> u64 {
    let f = |v: i32| u64::from(v as u32 ^ 0x8000_0000);
    (f(x) << 32) | f(y)
}

/// The entries' columns: each distinct `(x, y)` in order, where its entries start (plus
/// the end), and every entry's height index.
struct Columns {
    keys: Vec<u64>,
    starts: Vec<usize>,
    z: Vec<i32>,
}

impl Columns {
    fn of(cubes: &[Cube]) -> Self {
        let mut keys = Vec::new();
        let mut starts = Vec::new();
        for (j, c) in cubes.iter().enumerate() {
            let key = column(c[0], c[1]);
            if keys.last() != Some(&key) {
                keys.push(key);
                starts.push(j);
            }
        }
        starts.push(cubes.len());
        let z = cubes.iter().map(|c| c[2]).collect();
        Self { keys, starts, z }
    }
}

/// Insert `e` into `found` (ascending by distance, then index), keeping the `k` first
/// (every one for `k = 0`).
#[inline]
fn keep_nearest(found: &mut Vec<Found>, k: usize, e: Found) {
    let before = |a: &Found, b: &Found| a.0 < b.0 || (a.0 == b.0 && a.1 < b.1);
    if k > 0 && found.len() == k {
        if !before(&e, &found[k - 1]) {
            return;
        }
        found.pop();
    }
    found.push(e);
    let mut i = found.len() - 1;
    while i > 0 && before(&e, &found[i - 1]) {
        found[i] = found[i - 1];
        i -= 1;
    }
    found[i] = e;
}

impl Lattice<'_> {
    /// For every query `q` (cubes ascending, as the entries), call `f(q, found)` with its
    /// `k` nearest entries within `radius` (all of them when fewer; every one for `k = 0`),
    /// nearest first (equal distances by index).
    pub fn sweep(
        &self,
        queries: &[Cube],
        centroids: &[[f32; 3]],
        radius: f32,
        k: usize,
        mut f: impl FnMut(usize, &[Found]),
    ) {
        let cols = Columns::of(self.cubes);
        let n = cols.keys.len();
        let r = self.reach.max(0);
        // Per x offset, the columns (x + dx, y - r) ..= (x + dx, y + r) are one run of the
        // column list and their entries one run of the entries: two cursors per offset, the
        // run's first column and the one after its last, which only move forward as the
        // queries advance.
        let mut first = vec![0usize; (2 * r + 1) as usize];
        let mut past = vec![0usize; (2 * r + 1) as usize];
        let r2 = radius * radius;
        let mut found: Vec<Found> = Vec::new();
        for (qi, (qc, q)) in queries.iter().zip(centroids).enumerate() {
            let (y_lo, y_hi) = (qc[1].saturating_sub(r), qc[1].saturating_add(r));
            let (z_lo, z_hi) = (qc[2].saturating_sub(r), qc[2].saturating_add(r));
            found.clear();
            for ((dx, a), b) in (-r..=r).zip(first.iter_mut()).zip(past.iter_mut()) {
                let Some(x) = qc[0].checked_add(dx) else {
                    continue;
                };
                let (lo, hi) = (column(x, y_lo), column(x, y_hi));
                while *a < n && cols.keys[*a] < lo {
                    *a += 1;
                }
                *b = (*b).max(*a);
                while *b < n && cols.keys[*b] <= hi {
                    *b += 1;
                }
                for j in cols.starts[*a]..cols.starts[*b] {
                    let z = cols.z[j];
                    if z < z_lo || z > z_hi {
                        continue;
                    }
                    let e = self.centroids[j];
                    let d2 = (q[0] - e[0]) * (q[0] - e[0])
                        + (q[1] - e[1]) * (q[1] - e[1])
                        + (q[2] - e[2]) * (q[2] - e[2]);
                    if d2 <= r2 {
                        keep_nearest(&mut found, k, (d2, j as u32));
                    }
                }
            }
            f(qi, &found);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn cube(p: [f32; 3], side: f32) -> Cube {
        p.map(|v| (v / side).floor() as i32)
    }

    /// Seeded centroids: one random point per occupied cube, sorted by cube.
    fn cloud(seed: u64, n: usize, side: f32) -> (Vec<Cube>, Vec<[f32; 3]>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut v: Vec<(Cube, [f32; 3])> = (0..n)
            .map(|_| {
                let p = [
                    rng.gen_range(-4.0..4.0),
                    rng.gen_range(-4.0..4.0),
                    rng.gen_range(-1.0..1.0),
                ];
                (cube(p, side), p)
            })
            .collect();
        v.sort_by_key(|a| a.0);
        v.dedup_by(|a, b| a.0 == b.0);
        v.into_iter().unzip()
    }

    #[test]
    fn sweep_finds_the_k_nearest_within_the_radius_as_brute_force_does() {
        // Negative cubes included; radius 0.5 over 0.25 m cubes (reach 2) and 0.3 over 0.2
        // (reach 2, the radius not a multiple of the side); k binding and not.
        for (side, radius, k) in [(0.25f32, 0.5f32, 8usize), (0.2, 0.3, 3), (0.25, 0.5, 64)] {
            let (ec, ep) = cloud(1, 4000, side);
            let (qc, qp) = cloud(2, 1500, side);
            let lat = Lattice {
                cubes: &ec,
                centroids: &ep,
                reach: (radius / side).ceil() as i32,
            };
            let mut seen = 0;
            lat.sweep(&qc, &qp, radius, k, |qi, found| {
                let q = qp[qi];
                let mut want: Vec<(f32, u32)> = ep
                    .iter()
                    .enumerate()
                    .map(|(j, e)| ((0..3).map(|a| (q[a] - e[a]).powi(2)).sum(), j as u32))
                    .filter(|&(d2, _)| d2 <= radius * radius)
                    .collect();
                // Nearest first, equal distances by index: the same entries in the same order
                // (the distances computed alike, so equal to the bit).
                want.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                want.truncate(k);
                assert_eq!(found, &want[..], "query {qi}");
                seen += usize::from(!found.is_empty());
            });
            assert!(seen > 1000, "{seen} queries found neighbours");
        }
    }

    #[test]
    fn sweep_finds_what_a_kiddo_tree_finds() {
        // The vote's search before the sweep: kiddo's nearest_n_within on an immutable tree
        // of the entries. Same distances for every query (0.25 m cubes, 0.5 m, k = 8).
        use kiddo::{ImmutableKdTree, SquaredEuclidean};
        let (side, radius, k) = (0.25f32, 0.5f32, 8usize);
        let (ec, ep) = cloud(3, 6000, side);
        let (qc, qp) = cloud(4, 2000, side);
        let tree: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(&ep);
        let lat = Lattice {
            cubes: &ec,
            centroids: &ep,
            reach: 2,
        };
        let nk = std::num::NonZero::new(k).unwrap();
        lat.sweep(&qc, &qp, radius, k, |qi, found| {
            let mut want: Vec<f32> = tree
                .nearest_n_within::<SquaredEuclidean>(&qp[qi], radius * radius, nk, true)
                .iter()
                .map(|nb| nb.distance)
                .collect();
            let mut got: Vec<f32> = found.iter().map(|f| f.0).collect();
            got.sort_by(f32::total_cmp);
            want.sort_by(f32::total_cmp);
            assert_eq!(got.len(), want.len(), "query {qi}");
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-6, "query {qi}: {g} vs {w}");
            }
        });
    }
}
