//! The main road's centreline: straight pieces and circular curves sampled every
//! [`Route::DS`] metres, an elevation profile with grades, dips and speed ramps, and a grid
//! index for the nearest centreline point of any `(x, y)`.
//!
//! Road coordinates: `s` is the distance along the centreline from its start (metres), `n`
//! the signed lateral offset, positive to the left of the driving direction.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::params::RoadParams;

/// A dip (negative) or a speed ramp (positive) across the whole road.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bump {
    /// Start along the road, metres.
    pub s0: f64,
    /// Length, metres.
    pub length: f64,
    /// Height at the middle, metres (negative for a dip).
    pub height: f64,
}

/// A sampled centreline with its elevation profile and a nearest-point index.
#[derive(Debug, Clone)]
pub struct Route {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// Indices of the straight pieces, `(s_start, s_end)`, metres.
    pub straights: Vec<(f64, f64)>,
    /// Dips and ramps.
    pub bumps: Vec<Bump>,
    grid: Grid,
}

#[derive(Debug, Clone)]
struct Grid {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    nearest: Vec<u32>,
}

/// Where a point lies relative to the centreline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadCoord {
    /// Distance along the centreline, metres.
    pub s: f64,
    /// Signed lateral offset, positive to the left, metres.
    pub n: f64,
    /// Centreline elevation at `s` (grades, dips and ramps included), metres.
    pub z: f64,
}

/// An independent random stream `k` of a seed.
pub fn stream(seed: u64, k: u64) -> ChaCha8Rng {
    use rand::SeedableRng;
    ChaCha8Rng::seed_from_u64(crate::noise::key(seed, 0x5eed, k, 0))
}

impl Route {
    /// Sample spacing along the centreline, metres.
    pub const DS: f64 = 0.25;
    /// Lateral reach of the nearest-point index, metres (beyond it the coordinates are
    /// those of the nearest point of the index border).
    pub const REACH: f64 = 70.0;

    /// Build a route of at least `length` metres from the road parameters. Pieces, grades and
    /// bumps draw from their own random streams of `seed`, so a longer route starts exactly
    /// like a shorter one.
    pub fn generate(p: &RoadParams, length: f64, seed: u64) -> Route {
        let rng = &mut stream(seed, 1);
        // Curvature per sample: alternate straight pieces and curves.
        let mut curv: Vec<f64> = Vec::new();
        let mut straights = Vec::new();
        let mut heading = 0.0f64;
        let n_total = (length / Self::DS).ceil() as usize + 1;
        let mut straight_next = true;
        while curv.len() < n_total {
            if straight_next {
                let len = rng.gen_range(p.straight_length[0]..=p.straight_length[1]);
                let s0 = curv.len() as f64 * Self::DS;
                let k = (len / Self::DS).round() as usize;
                curv.extend(std::iter::repeat_n(0.0, k));
                straights.push((s0, s0 + k as f64 * Self::DS));
            } else {
                let r = rng.gen_range(p.min_radius..=p.max_radius);
                let turn = rng
                    .gen_range(15.0f64.min(p.max_turn_deg)..=p.max_turn_deg)
                    .to_radians();
                // Turn back toward the start direction once the heading passes +-0.5 rad, so the
                // heading stays within 0.5 rad + max_turn of it and the road never loops.
                let sign = if heading > 0.5 {
                    -1.0
                } else if heading < -0.5 || rng.gen_bool(0.5) {
                    1.0
                } else {
                    -1.0
                };
                let k = (turn * r / Self::DS).round() as usize;
                curv.extend(std::iter::repeat_n(sign / r, k));
                heading += sign * turn;
            }
            straight_next = !straight_next;
        }
        curv.truncate(n_total);
        let n = curv.len();
        let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
        let mut h = 0.0;
        for i in 1..n {
            let hm = h + 0.5 * curv[i - 1] * Self::DS;
            x[i] = x[i - 1] + Self::DS * hm.cos();
            y[i] = y[i - 1] + Self::DS * hm.sin();
            h += curv[i - 1] * Self::DS;
        }
        // Grade profile: knots every 80-200 m, linear transitions between grades.
        let rng = &mut stream(seed, 2);
        let mut knots = vec![(0.0, rng.gen_range(-p.max_grade..=p.max_grade))];
        while knots.last().map(|k| k.0).unwrap_or(0.0) < length {
            let s = knots.last().map(|k| k.0).unwrap_or(0.0) + rng.gen_range(80.0..200.0);
            knots.push((s, rng.gen_range(-p.max_grade..=p.max_grade)));
        }
        let grade_at = |s: f64| -> f64 {
            let i = knots.iter().rposition(|k| k.0 <= s).unwrap_or(0);
            let (s_k, g_prev) = knots[i];
            let g_next = knots.get(i + 1).map(|k| k.1).unwrap_or(g_prev);
            let s_next = knots.get(i + 1).map(|k| k.0).unwrap_or(f64::INFINITY);
            let tr = p.grade_transition.max(Self::DS);
            if s > s_next - tr {
                let f = ((s - (s_next - tr)) / tr).clamp(0.0, 1.0);
                g_prev + (g_next - g_prev) * f
            } else {
                let _ = s_k;
                g_prev
            }
        };
        // Bumps: a Poisson number of dips and speed ramps.
        let rng = &mut stream(seed, 3);
        let mut bumps = Vec::new();
        let expected = p.bumps_per_100m * length / 100.0;
        let mut t = 0.0;
        loop {
            t += -(1.0 - rng.gen::<f64>()).ln() / expected.max(1e-9) * length;
            if t >= length - 30.0 {
                break;
            }
            let b = if rng.gen_bool(0.5) {
                Bump {
                    s0: t,
                    length: rng.gen_range(8.0..20.0),
                    height: -rng.gen_range(0.1..0.3),
                }
            } else {
                Bump {
                    s0: t,
                    length: rng.gen_range(3.0..5.0),
                    height: rng.gen_range(0.06..0.1),
                }
            };
            bumps.push(b);
        }
        let mut z = vec![0.0; n];
        for i in 1..n {
            let s = (i as f64 - 0.5) * Self::DS;
            z[i] = z[i - 1] + grade_at(s) * Self::DS;
        }
        for b in &bumps {
            let i0 = (b.s0 / Self::DS).floor().max(0.0) as usize;
            let i1 = (((b.s0 + b.length) / Self::DS).ceil() as usize).min(n);
            for (i, zi) in z.iter_mut().enumerate().take(i1).skip(i0) {
                let f = (i as f64 * Self::DS - b.s0) / b.length;
                if (0.0..=1.0).contains(&f) {
                    *zi += b.height * 0.5 * (1.0 - (std::f64::consts::TAU * f).cos());
                }
            }
        }
        let grid = Grid::build(&x, &y, Self::REACH);
        Route {
            x,
            y,
            z,
            straights,
            bumps,
            grid,
        }
    }

    /// Length of the centreline, metres.
    pub fn length(&self) -> f64 {
        (self.x.len() - 1) as f64 * Self::DS
    }

    /// Centreline point, unit direction and elevation at `s` (clamped to the route).
    pub fn at(&self, s: f64) -> ([f64; 2], [f64; 2], f64) {
        let n = self.x.len();
        let f = (s / Self::DS).clamp(0.0, (n - 1) as f64);
        let i = (f.floor() as usize).min(n - 2);
        let t = f - i as f64;
        let (dx, dy) = (self.x[i + 1] - self.x[i], self.y[i + 1] - self.y[i]);
        let l = (dx * dx + dy * dy).sqrt();
        let p = [self.x[i] + t * dx, self.y[i] + t * dy];
        (
            p,
            [dx / l, dy / l],
            self.z[i] + t * (self.z[i + 1] - self.z[i]),
        )
    }

    /// Longitudinal grade `dz/ds` at `s`.
    pub fn grade(&self, s: f64) -> f64 {
        let n = self.x.len();
        let i = ((s / Self::DS).floor().max(0.0) as usize).min(n - 2);
        (self.z[i + 1] - self.z[i]) / Self::DS
    }

    /// Road coordinates of a point.
    #[inline]
    pub fn coord(&self, px: f64, py: f64) -> RoadCoord {
        let g = &self.grid;
        // `as usize` saturates negative values at 0, which is the clamp wanted here.
        let cx = (((px - g.x0) / g.cell) as usize).min(g.nx - 1);
        let cy = (((py - g.y0) / g.cell) as usize).min(g.ny - 1);
        let mut i = g.nearest[cy * g.nx + cx] as usize;
        let n = self.x.len();
        let d2 = |i: usize| {
            let (dx, dy) = (px - self.x[i], py - self.y[i]);
            dx * dx + dy * dy
        };
        let mut di = d2(i);
        while i + 1 < n {
            let dn = d2(i + 1);
            if dn < di {
                i += 1;
                di = dn;
            } else {
                break;
            }
        }
        while i > 0 {
            let dp = d2(i - 1);
            if dp < di {
                i -= 1;
                di = dp;
            } else {
                break;
            }
        }
        // Project on the better of the two segments around sample i.
        let seg = if i + 1 >= n {
            i - 1
        } else if i == 0 {
            0
        } else if d2(i - 1) < d2(i + 1) {
            i - 1
        } else {
            i
        };
        let (ax, ay) = (self.x[seg], self.y[seg]);
        let (dx, dy) = (
            (self.x[seg + 1] - ax) / Self::DS,
            (self.y[seg + 1] - ay) / Self::DS,
        );
        let (rx, ry) = (px - ax, py - ay);
        let along = (rx * dx + ry * dy).clamp(
            if seg == 0 { f64::NEG_INFINITY } else { 0.0 },
            if seg + 2 == n {
                f64::INFINITY
            } else {
                Self::DS
            },
        );
        let lat = dx * ry - dy * rx;
        let s = seg as f64 * Self::DS + along;
        let t = (along / Self::DS).clamp(0.0, 1.0);
        let z = self.z[seg] + t * (self.z[seg + 1] - self.z[seg]);
        RoadCoord { s, n: lat, z }
    }
}

impl Grid {
    fn build(x: &[f64], y: &[f64], reach: f64) -> Grid {
        let cell = 2.0;
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for (&a, &b) in x.iter().zip(y) {
            x0 = x0.min(a);
            y0 = y0.min(b);
            x1 = x1.max(a);
            y1 = y1.max(b);
        }
        x0 -= reach;
        y0 -= reach;
        let nx = ((x1 + reach - x0) / cell).ceil() as usize + 1;
        let ny = ((y1 + reach - y0) / cell).ceil() as usize + 1;
        let mut best = vec![f64::INFINITY; nx * ny];
        let mut nearest = vec![0u32; nx * ny];
        let r = (reach / cell).ceil() as isize + 1;
        for i in 0..x.len() {
            let ci = ((x[i] - x0) / cell).floor() as isize;
            let cj = ((y[i] - y0) / cell).floor() as isize;
            for j in (cj - r).max(0)..(cj + r + 1).min(ny as isize) {
                for k in (ci - r).max(0)..(ci + r + 1).min(nx as isize) {
                    let cx = x0 + (k as f64 + 0.5) * cell;
                    let cy = y0 + (j as f64 + 0.5) * cell;
                    let d = (cx - x[i]).powi(2) + (cy - y[i]).powi(2);
                    let id = j as usize * nx + k as usize;
                    if d < best[id] {
                        best[id] = d;
                        nearest[id] = i as u32;
                    }
                }
            }
        }
        Grid {
            x0,
            y0,
            cell,
            nx,
            ny,
            nearest,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn coord_matches_brute_force_and_grade_is_bounded() {
        let p = RoadParams::default();
        let r = Route::generate(&p, 600.0, 5);
        assert!(r.length() >= 600.0);
        for i in 0..r.x.len() - 1 {
            let g = (r.z[i + 1] - r.z[i]) / Route::DS;
            // Grades up to 8%; dips and ramps add their own slope (height * pi / length):
            // at most 0.3 * pi / 8 = 0.118 and 0.1 * pi / 3 = 0.105.
            assert!(g.abs() <= 0.08 + 0.12 + 1e-9, "grade {g} at sample {i}");
        }
        let mut rng2 = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..2000 {
            let s = rng2.gen_range(0.0..r.length());
            let (c, d, _) = r.at(s);
            let n = rng2.gen_range(-25.0..25.0);
            let q = [c[0] - d[1] * n, c[1] + d[0] * n];
            let rc = r.coord(q[0], q[1]);
            // Brute force: distance to every segment of the polyline.
            let bd = (0..r.x.len() - 1)
                .map(|k| {
                    let (ax, ay) = (r.x[k], r.y[k]);
                    let (ex, ey) = (r.x[k + 1] - ax, r.y[k + 1] - ay);
                    let t = (((q[0] - ax) * ex + (q[1] - ay) * ey) / (ex * ex + ey * ey))
                        .clamp(0.0, 1.0);
                    ((ax + t * ex - q[0]).powi(2) + (ay + t * ey - q[1]).powi(2)).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                (rc.n.abs() - bd).abs() < 1e-6,
                "lateral {} vs distance to the polyline {bd}",
                rc.n
            );
            // Within the curve radius the nearest point is the one we started from, up to the
            // polyline's corners: next to a vertex the neighbouring chord can be nearer, which
            // moves s by at most |n| * DS / min_radius.
            let ds_max = n.abs() * Route::DS / p.min_radius + 1e-6;
            assert!(
                (rc.s - s).abs() < ds_max && (rc.n - n).abs() < 0.01,
                "{rc:?} vs s {s} n {n}"
            );
        }
    }
}
