//! The road surface: a smooth height field fitted to the grown road's cells, from below.
//!
//! Sidewalks, verges and traffic islands stand a curb's height above the road next to them,
//! but a local growing rule can still walk onto them where a curb is lowered (crossings,
//! driveways) or where the road's own grade climbs to the sidewalk's height. The surface is a
//! quadratic `z = f(x, y)` in the levelled frame (it follows grades, camber and a dip or crest
//! over the scan's extent), fitted by iteratively reweighted least squares that trusts cells
//! below the current fit and discounts those above it (what stands above the road is not
//! road; the road is the lower envelope of the smooth ground next to it). The road is then
//! grown again, admitting only cells close to the surface.

use super::roughness::CellStats;

/// A quadratic height field `z = c0 + c1 u + c2 v + c3 u^2 + c4 u v + c5 v^2` with
/// `u = x / scale`, `v = y / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// Coefficients (metres).
    pub c: [f64; 6],
    /// Coordinate scale, metres.
    pub scale: f64,
}

impl Surface {
    /// Height of the surface at `(x, y)`, metres.
    #[inline]
    pub fn height(&self, x: f32, y: f32) -> f32 {
        let (u, v) = (x as f64 / self.scale, y as f64 / self.scale);
        let c = &self.c;
        (c[0] + c[1] * u + c[2] * v + c[3] * u * u + c[4] * u * v + c[5] * v * v) as f32
    }
}

/// Least-squares plane through the seed cells, as a [`Surface`] with no curvature.
fn seed_plane(
    centres: &[[f32; 2]],
    stats: &[CellStats],
    seeds: &[bool],
    scale: f64,
) -> Option<Surface> {
    let mut a = [[0f64; 6]; 6];
    let mut b = [0f64; 6];
    let mut n = 0;
    for c in (0..seeds.len()).filter(|&c| seeds[c]) {
        let [x, y] = centres[c];
        let w = (stats[c].n_ground as f64).sqrt();
        let f = [1.0, x as f64 / scale, y as f64 / scale];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += w * f[i] * f[j];
            }
            b[i] += w * f[i] * stats[c].mean_z as f64;
        }
        n += 1;
    }
    if n < 3 {
        return None;
    }
    // Curvature unknowns pinned to zero.
    for (i, row) in a.iter_mut().enumerate().skip(3) {
        row[i] = 1.0;
    }
    Some(Surface {
        c: solve6(a, b)?,
        scale,
    })
}

fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    for k in 0..6 {
        let p = (k..6).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
        if a[p][k].abs() < 1e-12 {
            return None;
        }
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..6 {
            let f = a[i][k] / a[k][k];
            for j in k..6 {
                a[i][j] -= f * a[k][j];
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = [0f64; 6];
    for k in (0..6).rev() {
        let s: f64 = (k + 1..6).map(|j| a[k][j] * x[j]).sum();
        x[k] = (b[k] - s) / a[k][k];
    }
    Some(x)
}

/// Fit the road surface to the cells with `road[c]` set (weights: square root of the ground
/// points per cell), starting from a plane through the `seeds` cells (the vehicle's own
/// lane, which is road). `above_m` is the residual above the current fit beyond which a
/// cell leaves the fit (weight 1e-3), `iterations` the reweighting rounds.
/// `None` with fewer than 12 road cells, fewer than 3 seeds or a singular system.
///
/// The start matters: a quadratic fitted to a road with raised sidewalks on both sides
/// bends up into them (a U across the street fits the mixture), and reweighting from there
/// never finds the road; from the seed lane's plane the sidewalks start a curb's height
/// above the fit and are discounted from the first round.
pub fn fit(
    centres: &[[f32; 2]],
    stats: &[CellStats],
    road: &[bool],
    seeds: &[bool],
    above_m: f32,
    iterations: u32,
) -> Option<Surface> {
    let cells: Vec<usize> = (0..road.len()).filter(|&c| road[c]).collect();
    if cells.len() < 12 {
        return None;
    }
    let scale = 20.0f64;
    let mut surf = Some(seed_plane(centres, stats, seeds, scale)?);
    for _ in 0..iterations.max(1) {
        let mut a = [[0f64; 6]; 6];
        let mut b = [0f64; 6];
        for &c in &cells {
            let [x, y] = centres[c];
            let z = stats[c].mean_z;
            let mut w = (stats[c].n_ground as f64).sqrt();
            if let Some(s) = &surf {
                let r = z - s.height(x, y);
                if r > above_m {
                    // Above the road: (almost) out of the fit.
                    w *= 1e-3;
                }
            }
            let (u, v) = (x as f64 / scale, y as f64 / scale);
            let f = [1.0, u, v, u * u, u * v, v * v];
            for i in 0..6 {
                let wf = w * f[i];
                for j in i..6 {
                    a[i][j] += wf * f[j];
                }
                b[i] += wf * z as f64;
            }
        }
        for i in 1..6 {
            for j in 0..i {
                a[i][j] = a[j][i];
            }
        }
        // A light ridge on the curvature terms (1 % of their own weight) keeps nearly
        // degenerate fits (a road seen along one line only) from bending wildly.
        for i in 3..6 {
            a[i][i] *= 1.01;
        }
        surf = Some(Surface {
            c: solve6(a, b)?,
            scale,
        });
    }
    surf
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(z: f32) -> CellStats {
        CellStats::level(z, 9, 0.005)
    }

    #[test]
    fn fit_recovers_a_graded_cambered_road_under_raised_sidewalks() {
        // Road: 2 % grade along x, parabolic camber across y (crown 5 cm above |y| = 4 m);
        // sidewalks for |y| in 4..7 m stand 12 cm above the road's edge and make up 3/7 of
        // the cells. The fit must follow the road, not the mixture.
        let road_z = |x: f32, y: f32| 0.02 * x - 0.05 * (y / 4.0).powi(2);
        let (mut cen, mut st, mut is_sw) = (Vec::new(), Vec::new(), Vec::new());
        for i in -30..=30 {
            for j in -14..=14 {
                let (x, y) = (i as f32, j as f32 * 0.5);
                let sw = y.abs() > 4.0;
                let z = if sw {
                    road_z(x, 4.0) + 0.12
                } else {
                    road_z(x, y)
                };
                cen.push([x, y]);
                st.push(cell(z));
                is_sw.push(sw);
            }
        }
        let all = vec![true; cen.len()];
        let seeds: Vec<bool> = cen
            .iter()
            .map(|&[x, y]| x.abs() < 6.0 && y.abs() < 2.0)
            .collect();
        let s = fit(&cen, &st, &all, &seeds, 0.04, 6).unwrap();
        for (k, &[x, y]) in cen.iter().enumerate() {
            if !is_sw[k] {
                let e = s.height(x, y) - road_z(x, y);
                assert!(e.abs() < 0.02, "road residual {e} at ({x}, {y})");
            } else {
                let r = st[k].mean_z - s.height(x, y);
                assert!(r > 0.07, "sidewalk {r} above at ({x}, {y})");
            }
        }
        // Plain least squares from a flat start (no seed plane, no reweighting) bends up into
        // the sidewalks: the road's edge sits 6 cm under it.
        let flat = vec![true; cen.len()];
        let ls = fit(&cen, &st, &all, &flat, 1e3, 1).unwrap();
        assert!(ls.height(0.0, 4.0) - road_z(0.0, 4.0) > 0.04);
        // Too few cells or seeds: no surface.
        assert!(fit(&cen[..5], &st[..5], &all[..5], &seeds[..5], 0.04, 6).is_none());
        assert!(fit(&cen, &st, &all, &vec![false; cen.len()], 0.04, 6).is_none());
    }
}
