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
//!
//! Roads are crowned: both halves fall away from the centre line (2 % is usual), and across
//! the lanes of a wide road the quadratic's `v^2` cannot follow the kink; the road beyond
//! the crown then lies centimetres off the fit, and the second growth (which follows no
//! rise relative to the surface without intensity) stops there. With `Profile::lateral_m`
//! the surface adds a piecewise-linear lateral profile, held concave (a cross-section never
//! rises towards its edges, where kerbs, sidewalks and verges stand), in place of `v^2`.
//!
//! Both profiles run along and across the vehicle's axis: with an estimated mount the fine
//! grid is rotated by the points' principal axis, so [`fit`] takes the grid's yaw and
//! [`Surface::height`] turns grid coordinates into the vehicle frame.

use super::roughness::CellStats;

/// A quadratic height field `z = c0 + c1 u + c2 v + c3 u^2 + c4 u v + c5 v^2` with
/// `u = x / scale`, `v = y / scale`, plus piecewise-linear profiles along x and along y.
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
    /// Lateral profile added too: heights (metres) at the knots
    /// `y = -LATERAL_HALF_M + k * lateral_step`, linearly interpolated along y (constant
    /// beyond the ends): a road's crown, where its two halves slope away from the centre
    /// line, which no quadratic follows across several lanes. Empty: none.
    pub lateral: Vec<f64>,
    /// Knot spacing of `lateral`, metres.
    pub lateral_step: f64,
    /// Cosine and sine of the grid's yaw: the surface is a function of the vehicle frame's
    /// `(x, y)` (x forward, along the road the vehicle drives), and [`Surface::height`]
    /// takes grid coordinates, which an estimated mount rotates by the points' principal
    /// axis (see [`super::preprocess::Levelled::yaw`]).
    pub yaw: [f64; 2],
}

/// Half-extent along x covered by the profile's knots, metres.
pub const PROFILE_HALF_M: f64 = 100.0;

/// Second-difference penalty of the lateral profile, times the mean cell weight.
const LATERAL_SMOOTH: f64 = 1.0;

/// Half-extent along y covered by the lateral profile's knots, metres (a road of four lanes
/// each way with shoulders and a median lies within it).
pub const LATERAL_HALF_M: f64 = 30.0;

/// The profile's hat-basis weights at `x`: `(k, w)` such that the profile is
/// `(1 - w) g[k] + w g[k + 1]` (`k + 1` clamped to the last knot).
#[inline]
fn hat(x: f64, half: f64, step: f64, n: usize) -> (usize, f64) {
    let t = ((x + half) / step).clamp(0.0, (n - 1) as f64);
    let k = (t.floor() as usize).min(n.saturating_sub(2));
    (k, t - k as f64)
}

/// A profile's height from its hat-basis knot and weight: `(1 - t) g[k] + t g[k + 1]`.
#[inline]
fn interp(g: &[f64], (k, t): (usize, f64)) -> f64 {
    (1.0 - t) * g[k] + t * g[k + 1]
}

/// Add `lam` times the squared second difference of the knots `at - 1, at, at + 1` to the
/// row-major `n x n` normal matrix `a` (a profile's bend at knot `at`).
/// A profile's height at `x` (knots `step` apart from `-half`, at least 2, linearly
/// interpolated, constant beyond its ends) and its slope there.
#[inline]
fn profile_at(g: &[f64], x: f64, half: f64, step: f64) -> (f64, f64) {
    let n = g.len();
    let at = hat(x, half, step, n);
    let inside = (0.0..(n - 1) as f64).contains(&((x + half) / step));
    let slope = if inside {
        (g[at.0 + 1] - g[at.0]) / step
    } else {
        0.0
    };
    (interp(g, at), slope)
}

fn add_bend(a: &mut [f64], n: usize, at: usize, lam: f64) {
    let idx = [at - 1, at, at + 1];
    let coef = [1.0, -2.0, 1.0];
    for (p, &ip) in idx.iter().enumerate() {
        for (q, &iq) in idx.iter().enumerate() {
            a[ip * n + iq] += lam * coef[p] * coef[q];
        }
    }
}

impl Surface {
    /// Height of the surface on the vehicle's axis, `x` metres along it (vehicle frame),
    /// metres: the road's grade and profile without its cross slope.
    pub fn along(&self, x: f32) -> f32 {
        self.at_vehicle(f64::from(x), 0.0) as f32
    }

    /// Height of the surface at `(x, y)`, metres.
    #[inline]
    pub fn height(&self, gx: f32, gy: f32) -> f32 {
        let (x, y) = vehicle(self.yaw, gx, gy);
        self.at_vehicle(x, y) as f32
    }

    /// Height of the surface at `(gx, gy)` and its rise with range there (its slope along the
    /// ray from the sensor; 0 at the sensor), metres and rise over run.
    pub fn height_and_rise(&self, gx: f32, gy: f32) -> (f32, f32) {
        let (x, y) = vehicle(self.yaw, gx, gy);
        let r = x.hypot(y);
        let (h, dx, dy) = self.with_slopes(x, y);
        let rise = if r > 0.0 { (dx * x + dy * y) / r } else { 0.0 };
        (h as f32, rise as f32)
    }

    /// Height at `(x, y)` in the vehicle frame, metres.
    #[inline]
    fn at_vehicle(&self, x: f64, y: f64) -> f64 {
        self.with_slopes(x, y).0
    }

    /// Height at `(x, y)` in the vehicle frame and its slopes along x and y there.
    #[inline]
    fn with_slopes(&self, x: f64, y: f64) -> (f64, f64, f64) {
        let (u, v, k) = (x / self.scale, y / self.scale, 1.0 / self.scale);
        let c = &self.c;
        let mut z = c[0] + c[1] * u + c[2] * v + c[3] * u * u + c[4] * u * v + c[5] * v * v;
        let mut dx = (c[1] + 2.0 * c[3] * u + c[4] * v) * k;
        let mut dy = (c[2] + c[4] * u + 2.0 * c[5] * v) * k;
        if self.profile.len() >= 2 {
            let (p, s) = profile_at(&self.profile, x, PROFILE_HALF_M, self.profile_step);
            z += p;
            dx += s;
        }
        if self.lateral.len() >= 2 {
            let (p, s) = profile_at(&self.lateral, y, LATERAL_HALF_M, self.lateral_step);
            z += p;
            dy += s;
        }
        (z, dx, dy)
    }

    /// A quadratic surface `c` of coordinate scale `scale` without profiles, in the vehicle
    /// frame (yaw 0): the tests' surfaces.
    #[cfg(test)]
    pub(crate) fn quadratic(c: [f64; 6], scale: f64) -> Self {
        Surface {
            c,
            scale,
            profile: Vec::new(),
            profile_step: 10.0,
            lateral: Vec::new(),
            lateral_step: 4.0,
            yaw: [1.0, 0.0],
        }
    }
}

/// Grid coordinates `(gx, gy)` in the vehicle frame, for a grid rotated by the yaw whose
/// cosine and sine are `yaw`.
#[inline]
fn vehicle(yaw: [f64; 2], gx: f32, gy: f32) -> (f64, f64) {
    let (c, s, gx, gy) = (yaw[0], yaw[1], gx as f64, gy as f64);
    (c * gx - s * gy, s * gx + c * gy)
}

/// The profiles of [`fit`]: knots every `step_m` metres along x (at least 1 m), started
/// from the road cells in the lane strip `|y| <= strip_m`, and, with `lateral_m > 0`, knots
/// every `lateral_m` metres along y (at least 0.5 m), fitted in the reweighting rounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// Knot spacing, metres.
    pub step_m: f32,
    /// Half-width of the lane strip the start is fitted to, metres.
    pub strip_m: f32,
    /// Knot spacing of the lateral profile, metres; 0: none.
    pub lateral_m: f32,
}

/// Solve the symmetric positive definite `n x n` row-major system (normal equations with
/// their penalties; only the lower triangle is read) by Cholesky factorisation, in place
/// (`None` if not positive definite: singular).
fn solve(mut a: Vec<f64>, b: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    factor(&mut a, n, 0..n)?;
    Some(substitute(&a, b, n))
}

/// Columns `cols` of the Cholesky factor `a = L L^T` of the row-major `n x n` matrix `a`,
/// written over its lower triangle; the columns before them must be factored already
/// (column `j` reads the original entries of column `j` only, and `L`'s columns before
/// it: columns factored once serve every matrix that differs only in later columns).
/// `None` at a pivot too small for its diagonal: a singular system.
fn factor(a: &mut [f64], n: usize, cols: std::ops::Range<usize>) -> Option<()> {
    for j in cols {
        let row_j = &mut a[j * n..(j + 1) * n];
        let d = row_j[j] - row_j[..j].iter().map(|v| v * v).sum::<f64>();
        // Relative to the diagonal's own size: a pivot this small is a singular system.
        if d <= 1e-12 * row_j[j].abs().max(1e-300) {
            return None;
        }
        row_j[j] = d.sqrt();
        for i in j + 1..n {
            let (upto_i, from_i) = a.split_at_mut(i * n);
            let (lj, li) = (&upto_i[j * n..j * n + j + 1], &mut from_i[..j + 1]);
            let v = li[j]
                - li[..j]
                    .iter()
                    .zip(&lj[..j])
                    .map(|(p, q)| p * q)
                    .sum::<f64>();
            li[j] = v / lj[j];
        }
    }
    Some(())
}

/// `x` with `L L^T x = b`, `L` the factor [`factor`] left in `a`'s lower triangle.
fn substitute(a: &[f64], mut b: Vec<f64>, n: usize) -> Vec<f64> {
    // L y = b, then L^T x = y.
    for i in 0..n {
        let row = &a[i * n..i * n + i];
        let s: f64 = row.iter().zip(&b[..i]).map(|(l, y)| l * y).sum();
        b[i] = (b[i] - s) / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    b
}

/// A cell's design row for [`solve_surface`]: the six quadratic terms, its knot and
/// interpolation weight on the x profile and on the y profile (`(1 - t)` on knot `k`, `t`
/// on `k + 1`; unused where the basis has no such profile), its height.
#[derive(Clone, Copy)]
struct Row {
    q: [f64; 6],
    x: (usize, f64),
    y: (usize, f64),
    z: f64,
}

/// The knot layout of one profile: `nk` knots `step` metres apart over `[-half, half]`
/// (`nk = 0`: no profile, else at least 2).
#[derive(Clone, Copy)]
struct Knots {
    nk: usize,
    step: f64,
    half: f64,
}

impl Knots {
    const NONE: Knots = Knots {
        nk: 0,
        step: 0.0,
        half: 0.0,
    };

    /// Knots every `step_m` metres (at least `min_step`) over `[-half, half]`.
    fn every(step_m: f32, min_step: f64, half: f64) -> Self {
        let step = (step_m as f64).max(min_step);
        Knots {
            nk: ((2.0 * half / step).ceil() as usize + 1).max(2),
            step,
            half,
        }
    }

    /// The hat-basis knot and weight at `t` (`(0, 0)` without knots).
    fn at(&self, t: f64) -> (usize, f64) {
        if self.nk > 0 {
            hat(t, self.half, self.step, self.nk)
        } else {
            (0, 0.0)
        }
    }
}

/// The surface's basis: the quadratic's six terms, then the x profile's knots, then the y
/// profile's.
#[derive(Clone, Copy)]
struct Basis {
    x: Knots,
    y: Knots,
}

impl Basis {
    const QUADRATIC: Basis = Basis {
        x: Knots::NONE,
        y: Knots::NONE,
    };

    fn len(&self) -> usize {
        6 + self.x.nk + self.y.nk
    }

    /// The row's non-zero basis values, in increasing column order.
    fn entries(&self, r: &Row) -> ([(usize, f64); 10], usize) {
        let mut e = [(0usize, 0f64); 10];
        for (i, &q) in r.q.iter().enumerate() {
            e[i] = (i, q);
        }
        let mut m = 6;
        for (kn, (k, t), off) in [(self.x, r.x, 6), (self.y, r.y, 6 + self.x.nk)] {
            if kn.nk > 0 {
                e[m] = (off + k, 1.0 - t);
                e[m + 1] = (off + k + 1, t);
                m += 2;
            }
        }
        (e, m)
    }
}

fn rows(
    centres: &[[f32; 2]],
    stats: &[CellStats],
    cells: &[usize],
    basis: Basis,
    frame: ([f64; 2], f64),
) -> Vec<Row> {
    let (yaw, scale) = frame;
    cells
        .iter()
        .map(|&c| {
            let [gx, gy] = centres[c];
            let (x, y) = vehicle(yaw, gx, gy);
            let (u, v) = (x / scale, y / scale);
            Row {
                q: [1.0, u, v, u * u, u * v, v * v],
                x: basis.x.at(x),
                y: basis.y.at(y),
                z: stats[c].mean_z as f64,
            }
        })
        .collect()
}

/// The height `surf` gives a design row (no division per cell).
fn predict(surf: &Surface, r: &Row) -> f64 {
    let mut h: f64 = r.q.iter().zip(&surf.c).map(|(q, c)| q * c).sum();
    for (g, at) in [(&surf.profile, r.x), (&surf.lateral, r.y)] {
        if !g.is_empty() {
            h += interp(g, at);
        }
    }
    h
}

/// Solve the normal equations `a x = b` with the lateral profile (the y knots of `basis`)
/// held concave: a road's cross-section is crowned (falls away from its centre line) or
/// slopes one way, but never rises towards its edges, where kerbs, sidewalks and verges
/// stand above it; a profile free to bend up would follow them. Active set: every knot
/// whose second difference comes out positive (a bend up) is held straight by a stiff
/// penalty, and the system solved again, until no knot bends up (at most `nk` rounds).
fn solve_concave(
    a: Vec<f64>,
    b: Vec<f64>,
    n: usize,
    basis: Basis,
    mean_w: f64,
) -> Option<Vec<f64>> {
    let (nk, off) = (basis.y.nk, 6 + basis.x.nk);
    if nk < 3 {
        return solve(a, b, n);
    }
    let stiff = 1e4 * mean_w.max(1e-9);
    let mut held = vec![false; nk];
    // The penalties touch the lateral block only (rows and columns from `off`): the
    // factor's columns before it are the same in every round, factored once.
    let mut lead = a;
    factor(&mut lead, n, 0..off)?;
    for _ in 0..nk {
        let mut a2 = lead.clone();
        for k in (1..nk - 1).filter(|&k| held[k]) {
            add_bend(&mut a2, n, off + k, stiff);
        }
        factor(&mut a2, n, off..n)?;
        let x = substitute(&a2, b.clone(), n);
        let g = &x[off..off + nk];
        let mut more = false;
        for k in 1..nk - 1 {
            if !held[k] && g[k - 1] - 2.0 * g[k] + g[k + 1] > 1e-4 {
                held[k] = true;
                more = true;
            }
        }
        if !more {
            return Some(x);
        }
    }
    None
}

/// Weighted normal equations `a x = b` of design rows over a basis (flat row-major, upper
/// triangle accumulated, mirrored when solved), with the weights' sum and the number of
/// weighted rows. Rows are added with any weight, also a negative one that takes back part
/// of an earlier addition (the reweighting rounds change only the rows that moved).
#[derive(Clone)]
struct Normal {
    n: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    wsum: f64,
    used: usize,
}

impl Normal {
    fn new(n: usize) -> Self {
        Normal {
            n,
            a: vec![0f64; n * n],
            b: vec![0f64; n],
            wsum: 0.0,
            used: 0,
        }
    }

    /// Add `w` times row `r`'s outer product (its non-zero basis values only: the
    /// quadratic's six columns, then each profile's two neighbouring knots; every product
    /// as `(w * v_i) * v_j`).
    fn add(&mut self, basis: Basis, r: &Row, w: f64) {
        let (e, m) = basis.entries(r);
        let n = self.n;
        let knots = &e[6..m];
        let q = &r.q;
        for i in 0..6 {
            let wv = w * q[i];
            self.b[i] += wv * r.z;
            let row = &mut self.a[i * n..(i + 1) * n];
            for (a, &v) in row[i..6].iter_mut().zip(&q[i..]) {
                *a += wv * v;
            }
            for &(j, v) in knots {
                row[j] += wv * v;
            }
        }
        for (p, &(i, vi)) in knots.iter().enumerate() {
            let wv = w * vi;
            self.b[i] += wv * r.z;
            let row = &mut self.a[i * n..(i + 1) * n];
            for &(j, v) in &knots[p..] {
                row[j] += wv * v;
            }
        }
        self.wsum += w;
    }

    /// The normal equations of `rows` with per-row weights `w` (0 leaves a row out).
    fn of(rows: &[Row], w: &[f64], basis: Basis) -> Self {
        let mut ne = Normal::new(basis.len());
        for (r, &wi) in rows.iter().zip(w) {
            if wi > 0.0 {
                ne.add(basis, r, wi);
                ne.used += 1;
            }
        }
        ne
    }
}

/// One weighted least-squares solve of the quadratic (plus the profiles of `basis`) over the
/// design `rows` with per-row weights `w` (0 leaves a row out); see [`solve_normal`].
fn solve_surface(
    rows: &[Row],
    w: &[f64],
    free: [bool; 6],
    basis: Basis,
    frame: ([f64; 2], f64),
    smooth: [f64; 2],
) -> Option<Surface> {
    solve_normal(Normal::of(rows, w, basis), free, basis, frame, smooth)
}

/// Solve accumulated normal equations. `free` selects which of the
/// six quadratic terms are fitted (the others are pinned to 0); the free curvature terms
/// carry a light ridge (1 % of their own weight), which keeps nearly degenerate fits (a road
/// seen along one line only) from bending wildly. Each profile is regularised by a
/// second-difference penalty (`smooth[0]` for x, `smooth[1]` for y, times the mean weight;
/// it extrapolates linearly where there are no cells) and a tiny ridge (it shares its
/// constant and slope with the quadratic). `None` with no weighted row or a singular system;
/// callers check that enough rows carry weight.
fn solve_normal(
    ne: Normal,
    free: [bool; 6],
    basis: Basis,
    frame: ([f64; 2], f64),
    smooth: [f64; 2],
) -> Option<Surface> {
    let Normal {
        n,
        mut a,
        mut b,
        wsum,
        used,
    } = ne;
    if used == 0 {
        return None;
    }
    for i in 0..n {
        for j in 0..i {
            a[i * n + j] = a[j * n + i];
        }
    }
    for (kn, off, sm) in [
        (basis.x, 6, smooth[0]),
        (basis.y, 6 + basis.x.nk, smooth[1]),
    ] {
        if kn.nk == 0 {
            continue;
        }
        let lam = sm * wsum / used as f64;
        for k in 1..kn.nk - 1 {
            add_bend(&mut a, n, off + k, lam);
        }
        for k in 0..kn.nk {
            a[(off + k) * n + off + k] += 1e-6 * lam.max(1e-9);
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
    let x = solve_concave(a, b, n, basis, wsum / used as f64)?;
    let mut c = [0f64; 6];
    c.copy_from_slice(&x[..6]);
    let nx = 6 + basis.x.nk;
    Some(Surface {
        c,
        scale: frame.1,
        profile: x[6..nx].to_vec(),
        profile_step: basis.x.step,
        lateral: x[nx..].to_vec(),
        lateral_step: basis.y.step,
        yaw: frame.0,
    })
}

/// The reweighting rounds of [`fit`]: the design rows of the road cells, their base weights
/// and the basis, frame and smoothing they are solved with.
struct Reweighting<'a> {
    design: &'a [Row],
    base: &'a [f64],
    basis: Basis,
    frame: ([f64; 2], f64),
    smooth: [f64; 2],
}

impl Reweighting<'_> {
    /// From the start `surf`, `iterations` rounds (at most) in which a cell farther than
    /// `above_m` above the current fit leaves the next.
    fn rounds(&self, mut surf: Surface, above_m: f32, iterations: u32) -> Option<Surface> {
        // With a lateral profile the cross-section's curvature is the profile's (held concave),
        // not the quadratic's `v^2`, which could bend up into the sidewalks.
        let free = [true, true, true, true, true, self.basis.y.nk == 0];
        // Each round a cell farther than `above_m` above the current fit is (almost) out of the
        // next (its weight times 1e-3). The rounds' normal equations differ only in the cells
        // that crossed the bound: they are updated, not accumulated again; a round in which no
        // cell crosses would solve the same system again, so the fit has converged.
        const OUT: f64 = 1e-3;
        let mut ne = Normal::of(self.design, self.base, self.basis);
        let mut out = vec![false; self.design.len()];
        for round in 0..iterations.max(1) {
            let mut moved = false;
            for ((r, &w), o) in self.design.iter().zip(self.base).zip(out.iter_mut()) {
                let above = r.z - predict(&surf, r) > above_m as f64;
                if above != *o {
                    ne.add(
                        self.basis,
                        r,
                        if above {
                            -(1.0 - OUT) * w
                        } else {
                            (1.0 - OUT) * w
                        },
                    );
                    *o = above;
                    moved = true;
                }
            }
            if round > 0 && !moved {
                break;
            }
            surf = solve_normal(ne.clone(), free, self.basis, self.frame, self.smooth)?;
        }
        Some(surf)
    }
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
/// falls back to the seed plane when the strip has too few cells. The start has no lateral
/// profile (the lane strip says nothing of the other lanes); the reweighting rounds fit it.
///
/// `grid_yaw` is the azimuth of the grid's axes in the vehicle frame (radians,
/// [`super::preprocess::Levelled::yaw`]): the lane strip and the profiles are taken in the
/// vehicle frame.
#[allow(clippy::too_many_arguments)]
pub fn fit(
    centres: &[[f32; 2]],
    stats: &[CellStats],
    road: &[bool],
    seeds: &[bool],
    above_m: f32,
    iterations: u32,
    profile: Option<Profile>,
    grid_yaw: f32,
) -> Option<Surface> {
    const MIN_CELLS: usize = 12;
    let (sy, cy) = (grid_yaw as f64).sin_cos();
    let frame = ([cy, sy], 20.0f64);
    let smooth = [1.0, LATERAL_SMOOTH];
    let cells: Vec<usize> = (0..road.len())
        .filter(|&c| road[c] && stats[c].n_ground > 0)
        .collect();
    if cells.len() < MIN_CELLS {
        return None;
    }
    let basis = Basis {
        x: profile.map_or(Knots::NONE, |p| Knots::every(p.step_m, 1.0, PROFILE_HALF_M)),
        y: profile
            .filter(|p| p.lateral_m > 0.0)
            .map_or(Knots::NONE, |p| {
                Knots::every(p.lateral_m, 0.5, LATERAL_HALF_M)
            }),
    };
    // The start has no lateral profile: the lane strip says nothing about the other lanes.
    let start_basis = Basis {
        y: Knots::NONE,
        ..basis
    };
    let weight = |c: usize| (stats[c].n_ground as f64).sqrt();
    let design = rows(centres, stats, &cells, basis, frame);
    let base: Vec<f64> = cells.iter().map(|&c| weight(c)).collect();
    let plane = [true, true, true, false, false, false];
    // Start: the lane strip's profile, with a cross slope and no curvature.
    let strip = profile.and_then(|p| {
        let w: Vec<f64> = cells
            .iter()
            .zip(&base)
            .map(|(&c, &w)| {
                let [gx, gy] = centres[c];
                if vehicle(frame.0, gx, gy).1.abs() <= p.strip_m as f64 {
                    w
                } else {
                    0.0
                }
            })
            .collect();
        let n = w.iter().filter(|&&w| w > 0.0).count();
        (n >= MIN_CELLS)
            .then(|| solve_surface(&design, &w, plane, start_basis, frame, smooth))
            .flatten()
    });
    // Else the seed lane's plane.
    let surf = match strip {
        Some(s) => s,
        None => {
            let sc: Vec<usize> = (0..seeds.len()).filter(|&c| seeds[c]).collect();
            if sc.len() < 3 {
                return None;
            }
            let w: Vec<f64> = sc.iter().map(|&c| weight(c)).collect();
            let q = Basis::QUADRATIC;
            solve_surface(
                &rows(centres, stats, &sc, q, frame),
                &w,
                plane,
                q,
                frame,
                smooth,
            )?
        }
    };
    Reweighting {
        design: &design,
        base: &base,
        basis,
        frame,
        smooth,
    }
    .rounds(surf, above_m, iterations)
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
                lateral_m: 0.0,
            })
        };
        let p = fit(&cen, &st, &all, &seeds, 0.07, 6, pr(2.0), 0.0).unwrap();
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
        let q = fit(&cen, &st, &all, &seeds, 0.07, 6, None, 0.0).unwrap();
        assert!(q.profile.is_empty());
        assert!(road_z(40.0, 0.0) - q.height(40.0, 0.0) > 0.3);
        // Without lane-strip cells (none within 0.1 m of the axis), the start falls back to
        // the seed plane, and the result is still a surface with a profile.
        let f = fit(&cen, &st, &all, &seeds, 0.07, 6, pr(0.1), 0.0).unwrap();
        assert_eq!(f.profile.len(), 21);
        // Neither a strip nor seeds: no start, no surface.
        let none = vec![false; cen.len()];
        assert!(fit(&cen, &st, &all, &none, 0.07, 6, pr(0.1), 0.0).is_none());
        assert!(fit(&cen, &st, &all, &none, 0.07, 6, pr(2.0), 0.0).is_some());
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
        let s = fit(&cen, &st, &all, &seeds, 0.04, 6, None, 0.0).unwrap();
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
        let ls = fit(&cen, &st, &all, &flat, 1e3, 1, None, 0.0).unwrap();
        assert!(ls.height(0.0, 4.0) - road_z(0.0, 4.0) > 0.04);
        // Too few cells or seeds: no surface.
        assert!(fit(
            &cen[..5],
            &st[..5],
            &all[..5],
            &seeds[..5],
            0.04,
            6,
            None,
            0.0
        )
        .is_none());
        let none = vec![false; cen.len()];
        assert!(fit(&cen, &st, &all, &none, 0.04, 6, None, 0.0).is_none());
        // Road cells without ground points do not count towards the 12.
        let mut empty = st.clone();
        for e in empty.iter_mut().skip(5) {
            *e = CellStats::default();
        }
        assert!(fit(&cen, &empty, &all, &seeds, 0.04, 6, None, 0.0).is_none());
    }

    /// A crowned road of three lanes each way, |y| <= 10.5 m, crown at y = 1.5 m (2 %
    /// cross-fall on both sides), 1 % grade; sidewalks 5 cm above the road's edge for
    /// 10.5 < |y| <= 13.5 m. Cells every 1 m along x and 0.5 m across, given in a grid
    /// frame rotated by `yaw` from the vehicle frame (grid = R(-yaw) vehicle).
    /// Returns the street (grid-frame centres) and the cells' vehicle-frame centres.
    fn crowned(yaw: f32) -> (Street, Vec<[f32; 2]>) {
        let road_z = |x: f32, y: f32| 0.01 * x - 0.02 * (y - 1.5).abs();
        let (sy, cy) = yaw.sin_cos();
        let mut s = Street {
            cen: Vec::new(),
            st: Vec::new(),
            is_sw: Vec::new(),
            seeds: Vec::new(),
        };
        let mut veh = Vec::new();
        for i in -25..=40 {
            for j in -27..=27 {
                let (x, y) = (i as f32, j as f32 * 0.5);
                let side = y.abs() > 10.5;
                let z = if side {
                    road_z(x, 10.5f32.copysign(y)) + 0.05
                } else {
                    road_z(x, y)
                };
                s.cen.push([cy * x + sy * y, -sy * x + cy * y]);
                veh.push([x, y]);
                s.st.push(CellStats::level(z, 9, 0.005));
                s.is_sw.push(side);
                s.seeds.push(x.abs() < 6.0 && y.abs() < 2.0);
            }
        }
        (s, veh)
    }

    #[test]
    fn a_concave_lateral_profile_follows_a_crowned_road_and_not_its_sidewalks() {
        let road_z = |x: f32, y: f32| 0.01 * x - 0.02 * (y - 1.5).abs();
        let (
            Street {
                cen,
                st,
                is_sw,
                seeds,
            },
            _,
        ) = crowned(0.0);
        let all = vec![true; cen.len()];
        let pr = |lateral_m| {
            Some(Profile {
                step_m: 10.0,
                strip_m: 2.0,
                lateral_m,
            })
        };
        let s = fit(&cen, &st, &all, &seeds, 0.03, 6, pr(4.0), 0.0).unwrap();
        assert_eq!(s.lateral.len(), 16);
        let mut worst = 0f32;
        for (k, &[x, y]) in cen.iter().enumerate() {
            if is_sw[k] {
                // The 5 cm kerb's sidewalk stays above the fit: a profile that could bend up
                // would follow it (they are a tenth of the cells).
                let r = st[k].mean_z - s.height(x, y);
                assert!(r > 0.04, "sidewalk only {r} above at ({x}, {y})");
            } else {
                worst = worst.max((s.height(x, y) - road_z(x, y)).abs());
            }
        }
        // The kink between knots costs at most a centimetre or so.
        assert!(worst < 0.015, "road residual {worst}");
        // The quadratic (no lateral profile) misses the far lanes by more than the second
        // growth's 1.5 cm rise tolerance.
        let q = fit(&cen, &st, &all, &seeds, 0.07, 6, pr(0.0), 0.0).unwrap();
        assert!(q.lateral.is_empty());
        let qworst = cen
            .iter()
            .zip(&is_sw)
            .filter(|(_, &sw)| !sw)
            .map(|(&[x, y], _)| (q.height(x, y) - road_z(x, y)).abs())
            .fold(0f32, f32::max);
        assert!(qworst > 0.03, "quadratic residual only {qworst}");
    }

    #[test]
    fn the_rise_with_range_is_the_slope_along_the_ray() {
        // Hand derivation: z = x / 20 (c1 = 1 at scale 20) rises 0.05 per metre along x: on
        // the ray along x 0.05, across it 0, at 45 degrees 0.05 cos 45 = 0.035355. A profile
        // knot step of 10 m from -100 m with knots 0.1 m apart in height adds 0.01 per metre
        // along x between them; beyond the last knot (x > 100) nothing.
        let mut sf = Surface::quadratic([0.0, 1.0, 0.0, 0.0, 0.0, 0.0], 20.0);
        let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
        let (h, r) = sf.height_and_rise(10.0, 0.0);
        assert!(close(h, 0.5) && close(r, 0.05), "{h} {r}");
        assert!(close(sf.height_and_rise(0.0, 10.0).1, 0.0));
        assert!(close(sf.height_and_rise(10.0, 10.0).1, 0.035_355));
        sf.profile = (0..21).map(|k| 0.1 * k as f64).collect();
        let (h, r) = sf.height_and_rise(15.0, 0.0);
        assert!(close(h, 0.75 + 1.15) && close(r, 0.06), "{h} {r}");
        assert!(close(sf.height_and_rise(120.0, 0.0).1, 0.05));
    }

    #[test]
    fn the_surface_is_fitted_in_the_vehicle_frame_whatever_the_grid_yaw() {
        // An estimated mount rotates the grid by the points' principal axis; the profiles
        // run along and across the vehicle's axis all the same.
        let pr = Some(Profile {
            step_m: 10.0,
            strip_m: 2.0,
            lateral_m: 4.0,
        });
        let (s0, veh) = crowned(0.0);
        let (st, seeds) = (&s0.st, &s0.seeds);
        let all = vec![true; st.len()];
        let yaw = 1.2f32;
        let cen = crowned(yaw).0.cen;
        let s0 = fit(&s0.cen, st, &all, seeds, 0.07, 6, pr, 0.0).unwrap();
        let s = fit(&cen, st, &all, seeds, 0.07, 6, pr, yaw).unwrap();
        for (k, &[x, y]) in veh.iter().enumerate() {
            let [gx, gy] = cen[k];
            let d = (s.height(gx, gy) - s0.height(x, y)).abs();
            assert!(d < 1e-4, "{d} at ({x}, {y})");
        }
        // Taken as a vehicle frame, the rotated grid's strip and profiles miss the road.
        let wrong = fit(&cen, st, &all, seeds, 0.07, 6, pr, 0.0).unwrap();
        let off = veh
            .iter()
            .zip(&cen)
            .map(|(&[x, y], &[gx, gy])| (wrong.height(gx, gy) - s0.height(x, y)).abs())
            .fold(0f32, f32::max);
        assert!(off > 0.03, "{off}");
    }
}
