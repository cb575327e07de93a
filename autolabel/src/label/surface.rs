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
//!
//! A quadratic dominated by the many near cells cannot follow a grade change a few metres
//! ahead (the road climbing out of a sag), and from the seed lane's flat plane the climb
//! starts above the fit and is discounted like a sidewalk. [`fit`] with a [`Profile`] (the
//! default, `surface.profile_m`) adds a piecewise-linear longitudinal profile and starts from
//! the profile of the lane strip's road cells, where no sidewalk lies.

use super::roughness::CellStats;

/// A quadratic height field `z = c0 + c1 u + c2 v + c3 u^2 + c4 u v + c5 v^2` with
/// `u = x / scale`, `v = y / scale`.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// Coefficients (metres).
    pub c: [f64; 6],
    /// Coordinate scale, metres.
    pub scale: f64,
    /// Longitudinal profile added to the quadratic: heights (metres) at the knots
    /// `x = -PROFILE_HALF_M + k * profile_step`, linearly interpolated along x (constant
    /// beyond the ends). Empty: no profile.
    pub profile: Vec<f64>,
    /// Knot spacing of `profile`, metres.
    pub profile_step: f64,
}

/// Half-extent along x covered by the profile's knots, metres.
pub const PROFILE_HALF_M: f64 = 100.0;

/// The profile's hat-basis weights at `x`: `(k, w)` such that the profile is
/// `(1 - w) g[k] + w g[k + 1]` (`k + 1` clamped to the last knot).
#[inline]
fn hat(x: f64, step: f64, n: usize) -> (usize, f64) {
    let t = ((x + PROFILE_HALF_M) / step).clamp(0.0, (n - 1) as f64);
    let k = (t.floor() as usize).min(n.saturating_sub(2));
    (k, t - k as f64)
}

impl Surface {
    /// Height of the surface at `(x, y)`, metres.
    #[inline]
    pub fn height(&self, x: f32, y: f32) -> f32 {
        let (u, v) = (x as f64 / self.scale, y as f64 / self.scale);
        let c = &self.c;
        let mut z = c[0] + c[1] * u + c[2] * v + c[3] * u * u + c[4] * u * v + c[5] * v * v;
        if self.profile.len() >= 2 {
            let (k, w) = hat(x as f64, self.profile_step, self.profile.len());
            z += (1.0 - w) * self.profile[k] + w * self.profile[k + 1];
        }
        z as f32
    }
}

/// The longitudinal profile of [`fit`]: knots every `step_m` metres along x (at least 1 m),
/// started from the road cells in the lane strip `|y| <= strip_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// Knot spacing, metres.
    pub step_m: f32,
    /// Half-width of the lane strip the start is fitted to, metres.
    pub strip_m: f32,
}

/// Dense solve of the `n x n` row-major system by Gaussian elimination with partial
/// pivoting (`None` if singular).
fn solve(mut a: Vec<f64>, mut b: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))?;
        if a[p * n + k].abs() < 1e-12 {
            return None;
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            b.swap(k, p);
        }
        for i in k + 1..n {
            let f = a[i * n + k] / a[k * n + k];
            if f == 0.0 {
                continue;
            }
            for j in k..n {
                a[i * n + j] -= f * a[k * n + j];
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = vec![0f64; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k * n + j] * x[j]).sum();
        x[k] = (b[k] - s) / a[k * n + k];
    }
    Some(x)
}

/// A cell's design row for [`solve_surface`]: the six quadratic terms, its profile knot
/// `k` with the interpolation weight `t` (`(1 - t)` on knot `k`, `t` on `k + 1`; unused
/// without a profile), its height.
#[derive(Clone, Copy)]
struct Row {
    q: [f64; 6],
    k: usize,
    t: f64,
    z: f64,
}

/// The knot layout of a surface: `nk` knots `step` metres apart (`nk = 0`: no profile,
/// else at least 2).
#[derive(Clone, Copy)]
struct Knots {
    nk: usize,
    step: f64,
}

impl Knots {
    const NONE: Knots = Knots { nk: 0, step: 0.0 };

    /// Knots every `step_m` metres (at least 1 m) over `[-PROFILE_HALF_M, PROFILE_HALF_M]`.
    fn every(step_m: f32) -> Self {
        let step = step_m.max(1.0) as f64;
        Knots {
            nk: ((2.0 * PROFILE_HALF_M / step).ceil() as usize + 1).max(2),
            step,
        }
    }
}

fn rows(
    centres: &[[f32; 2]],
    stats: &[CellStats],
    cells: &[usize],
    knots: Knots,
    scale: f64,
) -> Vec<Row> {
    cells
        .iter()
        .map(|&c| {
            let [x, y] = centres[c];
            let (u, v) = (x as f64 / scale, y as f64 / scale);
            let (k, t) = if knots.nk > 0 {
                hat(x as f64, knots.step, knots.nk)
            } else {
                (0, 0.0)
            };
            Row {
                q: [1.0, u, v, u * u, u * v, v * v],
                k,
                t,
                z: stats[c].mean_z as f64,
            }
        })
        .collect()
}

/// One weighted least-squares solve of the quadratic (plus the longitudinal profile when
/// `knots.nk > 0`) over the design `rows` with per-row weights `w` (0 leaves a row out).
/// `free` selects which of the six quadratic terms are fitted (the others are pinned to 0);
/// the free curvature terms carry a light ridge (1 % of their own weight), which keeps nearly
/// degenerate fits (a road seen along one line only) from bending wildly. The profile is
/// regularised by a second-difference penalty (`smooth` times the mean weight; it
/// extrapolates linearly where there are no cells) and a tiny ridge (it shares its constant
/// and slope with the quadratic). `None` with no weighted row or a singular system; callers
/// check that enough rows carry weight.
fn solve_surface(
    rows: &[Row],
    w: &[f64],
    free: [bool; 6],
    knots: Knots,
    scale: f64,
    smooth: f64,
) -> Option<Surface> {
    let nk = knots.nk;
    let n = 6 + nk;
    // Normal equations, flat row-major; the quadratic block (upper triangle), the quadratic x
    // profile block and the profile's tridiagonal band are accumulated separately.
    let mut a = vec![0f64; n * n];
    let mut b = vec![0f64; n];
    let mut qq = [[0f64; 6]; 6];
    let mut wsum = 0.0;
    let mut used = 0usize;
    for (r, &wi) in rows.iter().zip(w) {
        if wi <= 0.0 {
            continue;
        }
        let (h0, h1) = (1.0 - r.t, r.t);
        let (k0, k1) = (6 + r.k, 6 + r.k + 1);
        for i in 0..6 {
            let wq = wi * r.q[i];
            for (qij, &qj) in qq[i][i..].iter_mut().zip(&r.q[i..]) {
                *qij += wq * qj;
            }
            b[i] += wq * r.z;
            if nk > 0 {
                a[i * n + k0] += wq * h0;
                a[i * n + k1] += wq * h1;
            }
        }
        if nk > 0 {
            a[k0 * n + k0] += wi * h0 * h0;
            a[k0 * n + k1] += wi * h0 * h1;
            a[k1 * n + k1] += wi * h1 * h1;
            b[k0] += wi * h0 * r.z;
            b[k1] += wi * h1 * r.z;
        }
        wsum += wi;
        used += 1;
    }
    if used == 0 {
        return None;
    }
    for i in 0..6 {
        for j in i..6 {
            a[i * n + j] = qq[i][j];
        }
    }
    // Mirror the upper triangle (the profile band's lower half included).
    for i in 0..n {
        for j in 0..i {
            a[i * n + j] = a[j * n + i];
        }
    }
    if nk > 0 {
        let lam = smooth * wsum / used as f64;
        for k in 1..nk - 1 {
            let idx = [6 + k - 1, 6 + k, 6 + k + 1];
            let coef = [1.0, -2.0, 1.0];
            for (p, &ip) in idx.iter().enumerate() {
                for (q, &iq) in idx.iter().enumerate() {
                    a[ip * n + iq] += lam * coef[p] * coef[q];
                }
            }
        }
        for k in 0..nk {
            a[(6 + k) * n + 6 + k] += 1e-6 * lam.max(1e-9);
        }
    }
    for j in 0..6 {
        if !free[j] {
            for i in 0..n {
                a[i * n + j] = 0.0;
                a[j * n + i] = 0.0;
            }
            a[j * n + j] = 1.0;
            b[j] = 0.0;
        } else if j >= 3 {
            a[j * n + j] *= 1.01;
        }
    }
    let x = solve(a, b, n)?;
    let mut c = [0f64; 6];
    c.copy_from_slice(&x[..6]);
    Some(Surface {
        c,
        scale,
        profile: x[6..].to_vec(),
        profile_step: knots.step,
    })
}

/// Fit the road surface to the cells with `road[c]` set (weights: square root of the ground
/// points per cell) by iteratively reweighted least squares: `above_m` is the residual
/// above the current fit beyond which a cell leaves the fit (weight 1e-3), `iterations` the
/// reweighting rounds. `None` with fewer than 12 road cells (with ground points), no start (below) or a singular
/// system.
///
/// The start matters: a quadratic fitted to a road with raised sidewalks on both sides
/// bends up into them (a U across the street fits the mixture), and reweighting from there
/// never finds the road. Without a profile the start is the least-squares plane through the
/// `seeds` cells (the vehicle's own lane, which is road; at least 3 needed): the sidewalks
/// start a curb's height above it and are discounted from the first round.
///
/// With a `profile` (see [`Surface`]), for roads whose grade changes within the scan (a sag
/// or a crest a few metres ahead, which a quadratic dominated by the many near cells cannot
/// follow), the start is the profile of the road cells in the lane strip (no sidewalk lies
/// there; at least 12 cells needed), fitted with a cross slope and no curvature: the seed
/// plane, flat, would discount the road climbing out of a sag as if it were a sidewalk. It
/// falls back to the seed plane when the strip has too few cells.
pub fn fit(
    centres: &[[f32; 2]],
    stats: &[CellStats],
    road: &[bool],
    seeds: &[bool],
    above_m: f32,
    iterations: u32,
    profile: Option<Profile>,
) -> Option<Surface> {
    const MIN_CELLS: usize = 12;
    let scale = 20.0f64;
    let smooth = 1.0;
    let cells: Vec<usize> = (0..road.len())
        .filter(|&c| road[c] && stats[c].n_ground > 0)
        .collect();
    if cells.len() < MIN_CELLS {
        return None;
    }
    let knots = profile.map_or(Knots::NONE, |p| Knots::every(p.step_m));
    let weight = |c: usize| (stats[c].n_ground as f64).sqrt();
    let design = rows(centres, stats, &cells, knots, scale);
    let base: Vec<f64> = cells.iter().map(|&c| weight(c)).collect();
    let plane = [true, true, true, false, false, false];
    // Start: the lane strip's profile, with a cross slope and no curvature.
    let strip = profile.and_then(|p| {
        let w: Vec<f64> = cells
            .iter()
            .zip(&base)
            .map(|(&c, &w)| {
                if centres[c][1].abs() <= p.strip_m {
                    w
                } else {
                    0.0
                }
            })
            .collect();
        let n = w.iter().filter(|&&w| w > 0.0).count();
        (n >= MIN_CELLS)
            .then(|| solve_surface(&design, &w, plane, knots, scale, smooth))
            .flatten()
    });
    // Else the seed lane's plane.
    let mut surf = match strip {
        Some(s) => s,
        None => {
            let sc: Vec<usize> = (0..seeds.len()).filter(|&c| seeds[c]).collect();
            if sc.len() < 3 {
                return None;
            }
            let w: Vec<f64> = sc.iter().map(|&c| weight(c)).collect();
            solve_surface(
                &rows(centres, stats, &sc, Knots::NONE, scale),
                &w,
                plane,
                Knots::NONE,
                scale,
                smooth,
            )?
        }
    };
    for _ in 0..iterations.max(1) {
        // Residuals from the design rows (no division per cell).
        let g = &surf.profile;
        let w: Vec<f64> = design
            .iter()
            .zip(&base)
            .map(|(r, &w)| {
                let mut h: f64 = r.q.iter().zip(&surf.c).map(|(q, c)| q * c).sum();
                if !g.is_empty() {
                    h += (1.0 - r.t) * g[r.k] + r.t * g[r.k + 1];
                }
                if r.z - h > above_m as f64 {
                    // Above the road: (almost) out of the fit.
                    w * 1e-3
                } else {
                    w
                }
            })
            .collect();
        surf = solve_surface(&design, &w, [true; 6], knots, scale, smooth)?;
    }
    Some(surf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A street: road cells for `|y| <= 4` m at `road_z(x, y)`, sidewalks for `|y|` in
    /// 4..7 m standing 12 cm above the road's edge; cells every 1 m along x (`xs`) and 0.5 m
    /// across, 9 ground points each. Returns the centres, the stats, which cells are
    /// sidewalk, and the seed lane (`|x| < 6`, `|y| < 2`).
    struct Street {
        cen: Vec<[f32; 2]>,
        st: Vec<CellStats>,
        is_sw: Vec<bool>,
        seeds: Vec<bool>,
    }

    fn street(xs: std::ops::RangeInclusive<i32>, road_z: impl Fn(f32, f32) -> f32) -> Street {
        let mut s = Street {
            cen: Vec::new(),
            st: Vec::new(),
            is_sw: Vec::new(),
            seeds: Vec::new(),
        };
        for i in xs {
            for j in -14..=14 {
                let (x, y) = (i as f32, j as f32 * 0.5);
                let sw = y.abs() > 4.0;
                let z = if sw {
                    road_z(x, 4.0) + 0.12
                } else {
                    road_z(x, y)
                };
                s.cen.push([x, y]);
                s.st.push(CellStats::level(z, 9, 0.005));
                s.is_sw.push(sw);
                s.seeds.push(x.abs() < 6.0 && y.abs() < 2.0);
            }
        }
        s
    }

    #[test]
    fn profile_follows_a_road_climbing_out_of_a_sag_the_quadratic_does_not() {
        // Road flat up to x = 8 m, then into a 6 % climb through a 20 m vertical curve (the
        // simulator's sags: grade changes of up to 8 % over 30 m), camber 3 cm.
        let profile = |x: f32| {
            let t = (x - 8.0).clamp(0.0, 20.0);
            0.06 * t * t / 40.0 + 0.06 * (x - 28.0).max(0.0)
        };
        let road_z = |x: f32, y: f32| profile(x) - 0.03 * (y / 4.0).powi(2);
        let Street {
            cen,
            st,
            is_sw,
            seeds,
        } = street(-20..=50, road_z);
        let all = vec![true; cen.len()];
        let pr = |strip_m| {
            Some(Profile {
                step_m: 10.0,
                strip_m,
            })
        };
        let p = fit(&cen, &st, &all, &seeds, 0.07, 6, pr(2.0)).unwrap();
        assert_eq!(p.profile.len(), 21);
        for (k, &[x, y]) in cen.iter().enumerate() {
            if !is_sw[k] {
                let e = p.height(x, y) - road_z(x, y);
                // Within 3 cm: inside the admission margin (7 cm), so the second growth
                // keeps the road.
                assert!(e.abs() < 0.03, "road residual {e} at ({x}, {y})");
            } else if y.abs() <= 5.5 {
                // The sidewalk beside the curb, where a growth would leak onto it (its far
                // edge, where the fit extrapolates the camber, sits 6-7 cm under it).
                let r = st[k].mean_z - p.height(x, y);
                assert!(r > 0.07, "sidewalk only {r} above at ({x}, {y})");
            }
        }
        // The quadratic from the seed lane's plane discounts the climb like a sidewalk: at
        // 40 m the road lies far more than the 7 cm margin above it.
        let q = fit(&cen, &st, &all, &seeds, 0.07, 6, None).unwrap();
        assert!(q.profile.is_empty());
        assert!(road_z(40.0, 0.0) - q.height(40.0, 0.0) > 0.3);
        // Without lane-strip cells (none within 0.1 m of the axis), the start falls back to
        // the seed plane, and the result is still a surface with a profile.
        let f = fit(&cen, &st, &all, &seeds, 0.07, 6, pr(0.1)).unwrap();
        assert_eq!(f.profile.len(), 21);
        // Neither a strip nor seeds: no start, no surface.
        let none = vec![false; cen.len()];
        assert!(fit(&cen, &st, &all, &none, 0.07, 6, pr(0.1)).is_none());
        assert!(fit(&cen, &st, &all, &none, 0.07, 6, pr(2.0)).is_some());
    }

    #[test]
    fn fit_recovers_a_graded_cambered_road_under_raised_sidewalks() {
        // Road: 2 % grade along x, parabolic camber across y (crown 5 cm above |y| = 4 m);
        // the sidewalks make up 3/7 of the cells. The fit must follow the road, not the
        // mixture.
        let road_z = |x: f32, y: f32| 0.02 * x - 0.05 * (y / 4.0).powi(2);
        let Street {
            cen,
            st,
            is_sw,
            seeds,
        } = street(-30..=30, road_z);
        let all = vec![true; cen.len()];
        let s = fit(&cen, &st, &all, &seeds, 0.04, 6, None).unwrap();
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
        let ls = fit(&cen, &st, &all, &flat, 1e3, 1, None).unwrap();
        assert!(ls.height(0.0, 4.0) - road_z(0.0, 4.0) > 0.04);
        // Too few cells or seeds: no surface.
        assert!(fit(&cen[..5], &st[..5], &all[..5], &seeds[..5], 0.04, 6, None).is_none());
        let none = vec![false; cen.len()];
        assert!(fit(&cen, &st, &all, &none, 0.04, 6, None).is_none());
        // Road cells without ground points do not count towards the 12.
        let mut empty = st.clone();
        for e in empty.iter_mut().skip(5) {
            *e = CellStats::default();
        }
        assert!(fit(&cen, &empty, &all, &seeds, 0.04, 6, None).is_none());
    }
}
