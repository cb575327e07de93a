//! Nearest neighbours within a radius among cube centroids, found by sweeping the cube
//! lattice: the entries (centroids of the cubes of a cloud, their cubes in lexicographic
//! order) and the queries (the same for another cloud, also in order) are walked together.
//! An entry within `radius` of a query lies at most `ceil(radius / side)` cubes from the
//! query's cube along each axis, so each query looks at a `(2 reach + 1)^2` block of
//! columns; in each column the entries within reach in height are one contiguous run of the
//! sorted entries, and the run's start only moves forward as the queries advance (one
//! cursor per column offset). No tree is built, and no search descends one.

/// Cube index of a point: `floor(v / side)` per axis (`floor_i32` of [`super::vote`]).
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

/// A cube as one integer, `(x, y, z)` in 32 bits each from bit 32 up (an i32 with its sign
/// bit flipped orders as a u32): the lattice's order is the integers' order.
#[inline]
fn pack(c: &Cube) -> u128 {
    let f = |v: i32| (v as u32 ^ 0x8000_0000) as u128;
    (f(c[0]) << 96) | (f(c[1]) << 64) | (f(c[2]) << 32)
}

impl Lattice<'_> {
    /// For every query `q` (cubes ascending, as the entries), call `f(q, found)` with its
    /// `k` nearest entries within `radius` (all of them when fewer), in no particular order.
    pub fn sweep(
        &self,
        queries: &[Cube],
        centroids: &[[f32; 3]],
        radius: f32,
        k: usize,
        mut f: impl FnMut(usize, &[Found]),
    ) {
        let keys: Vec<u128> = self.cubes.iter().map(pack).collect();
        let n = keys.len();
        let r = self.reach.max(0);
        let side = (2 * r + 1) as usize;
        let mut cursor = vec![0usize; side * side];
        let r2 = radius * radius;
        let mut found: Vec<Found> = Vec::new();
        for (qi, (qc, q)) in queries.iter().zip(centroids).enumerate() {
            let qk = pack(qc);
            let (a, b, c) = ((qk >> 96) as u32, (qk >> 64) as u32, (qk >> 32) as u32);
            let (z_lo, z_hi) = (c.saturating_sub(r as u32), c.saturating_add(r as u32));
            found.clear();
            for (ci, cur) in cursor.iter_mut().enumerate() {
                let dx = (ci / side) as i32 - r;
                let dy = (ci % side) as i32 - r;
                let (Some(x), Some(y)) = (a.checked_add_signed(dx), b.checked_add_signed(dy))
                else {
                    continue;
                };
                let column = ((x as u128) << 32) | y as u128;
                let start = (column << 64) | ((z_lo as u128) << 32);
                while *cur < n && keys[*cur] < start {
                    *cur += 1;
                }
                for (j, &key) in keys.iter().enumerate().skip(*cur) {
                    if key >> 64 != column || (key >> 32) as u32 > z_hi {
                        break;
                    }
                    let e = self.centroids[j];
                    let d2 = (q[0] - e[0]) * (q[0] - e[0])
                        + (q[1] - e[1]) * (q[1] - e[1])
                        + (q[2] - e[2]) * (q[2] - e[2]);
                    if d2 <= r2 {
                        found.push((d2, j as u32));
                    }
                }
            }
            if found.len() > k && k > 0 {
                found.select_nth_unstable_by(k - 1, |u, v| u.0.total_cmp(&v.0));
                found.truncate(k);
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
                want.sort_by(|a, b| a.0.total_cmp(&b.0));
                want.truncate(k);
                let mut got = found.to_vec();
                got.sort_by(|a, b| a.0.total_cmp(&b.0));
                assert_eq!(got.len(), want.len(), "query {qi}");
                for (g, w) in got.iter().zip(&want) {
                    assert!((g.0 - w.0).abs() < 1e-6, "query {qi}: {g:?} vs {w:?}");
                }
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
