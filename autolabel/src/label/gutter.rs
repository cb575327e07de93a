//! The road's edge where no curb stands: a gutter, found in the road's lateral profile.
//!
//! A road's cross-section falls from its crown (or its lane) to the gutter; a sidewalk behind
//! a lowered curb, or with none, rises from the gutter at its own cross slope. Heights alone
//! admit such a sidewalk (it rises no faster than a road's camber, and within the seed strip
//! of a narrow lane it is taken as seed), and without intensity nothing else tells it from
//! the road. Its mark is the kink: across the edge the cross slope rises by the camber plus
//! the sidewalk's slope (2 % + 1.5 % on the simulated streets), where the road's own profile
//! bends only the other way (convex, at the crown). The kink is tilt-free (a roll error adds
//! the same slope to both sides of it).
//!
//! The points labelled road, their heights taken above the road surface's grade along the
//! vehicle's axis, make lateral profiles of two kinds, binned by the lateral distance `u`
//! from the vehicle's axis:
//! - per slice of the vehicle frame (`gutter.slice_m` along x, within `gutter.reach_m`) and
//!   side, windows of `gutter.min_points` points;
//! - per beam (elevation slice of [`RING_TAN`] in the sensor frame) ahead of or behind the
//!   vehicle (within 60 degrees of its axis) and side, windows of `gutter.ring_min_points`:
//!   along one ring there are no offsets between rings, which a sparse sensor's slice mixes.
//!
//! At each hinge `u_h` (every 0.1 m from `gutter.from_m`) a line `h = a + s (u - u_h)` is
//! fitted to the profile's points within `gutter.window_m` inside the hinge and another to
//! those within it outside, each window holding its points count and points in
//! `gutter.min_cover` of its 5 cm bins. A hinge is a gutter where the outer slope exceeds
//! the inner by `gutter.kink` and the outer line stands `gutter.rise_m` above the inner
//! one's extension at the window's end. Of those, the one with the sharpest kink within
//! `SEARCH_M` of the innermost is taken, and there the inner slope must lie within
//! `gutter.max_slope` and the outer within `gutter.max_outer_slope` (a sidewalk's cross
//! slope is bounded); the profile's road points beyond it that stand more than
//! `gutter.keep_m` above the inner line's extension become other ground.
//!
//! Chosen on development seeds 105-109 (urban, every sensor, with and without intensity; the
//! point-level prototype `scripts/gutter_proto.py`), checked on 110-114 and the tuning seeds.

use crate::classes::{OTHER_GROUND, ROAD};

use super::params::GutterParams;
use super::preprocess::Levelled;
use super::surface::Surface;

/// Elevation slice of a ring profile, in elevation tangent in the sensor frame (0.1 degree at
/// the horizon, 0.08 at 25 degrees down; the densest presets' beams lie 0.17 degree apart: a
/// beam's points fall in one or two slices, no slice holds two beams).
const RING_TAN: f32 = 0.001_75;
/// Ring profiles are kept for beams down to this elevation tangent (31 degrees below the
/// horizon; the presets' lowest beams: 25 degrees).
const RING_MAX_TAN: f32 = 0.6;
/// Lateral bin of the profile, metres.
const BIN_M: f32 = 0.05;
/// Lateral reach of the profile, metres.
const MAX_U_M: f32 = 10.0;
/// Hinge step, metres.
const HINGE_M: f32 = 0.1;
/// Beyond the innermost gutter hinge, the sharpest kink is looked for this far, metres.
const SEARCH_M: f32 = 0.8;
/// The outermost hinge lies this far inside the profile's last point, metres (tried: a
/// whole window, so that a flat gutter strip before a curb keeps its road; tuning seeds
/// without intensity: sidewalk labelled road 3.7 -> 3.9 %, and on SemanticKITTI 00 frames
/// 3-5, which no floor scores, the strips' cuts did not go).
const OUTER_MARGIN_M: f32 = 0.3;

/// Sums of one lateral bin: count and the moments of `(u, h)`.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    n: f64,
    u: f64,
    h: f64,
    uu: f64,
    uh: f64,
}

impl Moments {
    #[inline]
    fn add(&mut self, u: f64, h: f64) {
        self.n += 1.0;
        self.u += u;
        self.h += h;
        self.uu += u * u;
        self.uh += u * h;
    }

    fn minus(&self, o: &Moments) -> Moments {
        Moments {
            n: self.n - o.n,
            u: self.u - o.u,
            h: self.h - o.h,
            uu: self.uu - o.uu,
            uh: self.uh - o.uh,
        }
    }

    fn plus(&mut self, o: &Moments) {
        *self = Moments {
            n: self.n + o.n,
            u: self.u + o.u,
            h: self.h + o.h,
            uu: self.uu + o.uu,
            uh: self.uh + o.uh,
        };
    }

    /// The least-squares line `h = a + s (u - hinge)`: `[a, s]`, `None` where the points
    /// span no `u`.
    fn line(&self, hinge: f64) -> Option<[f64; 2]> {
        let n = self.n;
        let v = self.u - n * hinge;
        let vv = self.uu - 2.0 * hinge * self.u + n * hinge * hinge;
        let vh = self.uh - hinge * self.h;
        let d = n * vv - v * v;
        if !(d > 1e-12 * n * n) {
            return None;
        }
        let s = (n * vh - v * self.h) / d;
        Some([(self.h - s * v) / n, s])
    }
}

/// A gutter found in one side of one slice: the hinge and the inner line `[a, s]`.
#[derive(Debug, Clone, Copy)]
struct Cut {
    hinge: f32,
    inner: [f64; 2],
}

/// The gutter stage's buffers (kept between scans).
#[derive(Debug, Clone, Default)]
pub struct Gutters {
    bins: Vec<Moments>,
    cuts: Vec<Option<Cut>>,
    /// The road points in a profile: index, profile (index into `cuts`), lateral distance,
    /// height.
    road: Vec<(u32, u32, f32, f32)>,
    /// The surface's height on the vehicle's axis every `BIN_M` over the slices.
    along: Vec<f32>,
    /// Ring profiles: the profile of each (quadrant, beam slice), `u32::MAX` for none.
    rings: Vec<u32>,
    /// [`find`]'s prefix sums of one profile's bins and of its occupied bins.
    pre: Vec<Moments>,
    held: Vec<usize>,
}

/// Where a point falls: its profile (slice and side) and lateral distance, or `None`.
#[inline]
fn profile_of(x: f32, y: f32, p: &GutterParams, slices: usize) -> Option<(usize, f32)> {
    if !(x.abs() < p.reach_m) {
        return None;
    }
    let k = ((x + p.reach_m) / p.slice_m) as usize;
    let u = y.abs();
    (k < slices && u < MAX_U_M).then_some((2 * k + usize::from(y < 0.0), u))
}

impl Gutters {
    /// Find the gutters in the road points of `labels` (levelled frame `lev`), their heights
    /// taken above the road `surface` on the vehicle's axis (its grade: a slice's points lie
    /// at several x; tabulated every 5 cm), and relabel the road points beyond them other
    /// ground. Returns how many points it relabelled (0 with the stage off: `gutter.kink` 0).
    pub fn compute(
        &mut self,
        lev: &Levelled,
        surface: Option<&Surface>,
        elevation: Option<&[f32]>,
        labels: &mut [u16],
        p: &GutterParams,
    ) -> usize {
        if p.kink <= 0.0 {
            return 0;
        }
        let slices = (2.0 * p.reach_m / p.slice_m).ceil() as usize;
        let nb = (MAX_U_M / BIN_M) as usize;
        self.bins.clear();
        self.bins.resize(2 * slices * nb, Moments::default());
        let steps = (2.0 * p.reach_m / BIN_M).ceil() as usize + 1;
        self.along.clear();
        self.along.extend(
            (0..=steps).map(|j| surface.map_or(0.0, |s| s.along(-p.reach_m + j as f32 * BIN_M))),
        );
        let along = std::mem::take(&mut self.along);
        let grade = |x: f32| {
            let t = (x + p.reach_m) / BIN_M;
            let j = (t as usize).min(steps - 1);
            let w = t - j as f32;
            along[j] + w * (along[j + 1] - along[j])
        };
        self.road.clear();
        for (i, _) in labels.iter().enumerate().filter(|(_, &l)| l == ROAD) {
            if let Some((k, u)) = profile_of(lev.x[i], lev.y[i], p, slices) {
                let h = lev.z[i] - grade(lev.x[i]);
                let b = ((u / BIN_M) as usize).min(nb - 1);
                self.bins[k * nb + b].add(f64::from(u), f64::from(h));
                self.road.push((i as u32, k as u32, u, h));
            }
        }
        if let Some(e) = elevation {
            self.ring_profiles(lev, e, labels, &grade, p);
        }
        self.along = along;
        self.cuts.clear();
        let mut scratch = (
            std::mem::take(&mut self.pre),
            std::mem::take(&mut self.held),
        );
        for (k, bins) in self.bins.chunks_exact(nb).enumerate() {
            let least = if k < 2 * slices {
                p.min_points
            } else {
                p.ring_min_points
            };
            self.cuts.push(find(bins, p, least, &mut scratch));
        }
        (self.pre, self.held) = scratch;
        let mut moved = 0;
        for &(i, k, u, h) in &self.road {
            // A point in a slice's and a ring's profile: relabelled once.
            if labels[i as usize] != ROAD {
                continue;
            }
            let Some(c) = self.cuts[k as usize] else {
                continue;
            };
            let [a, s] = c.inner;
            let inner = a + s * f64::from(u - c.hinge);
            if u > c.hinge && f64::from(h) - inner > f64::from(p.keep_m) {
                labels[i as usize] = OTHER_GROUND;
                moved += 1;
            }
        }
        moved
    }

    /// The ring profiles: the road points of each beam (elevation slice of `RING_TAN` in
    /// elevation tangent, sensor frame, `e` each point's tangent) ahead of or behind the
    /// vehicle (within 60 degrees of its axis), per side, binned by lateral distance after
    /// the slices' profiles in `bins`, their points added to `road`.
    fn ring_profiles(
        &mut self,
        lev: &Levelled,
        e: &[f32],
        labels: &[u16],
        grade: &impl Fn(f32) -> f32,
        p: &GutterParams,
    ) {
        let nb = (MAX_U_M / BIN_M) as usize;
        let tan60 = 3f32.sqrt();
        let per_quadrant = (RING_MAX_TAN / RING_TAN) as usize;
        self.rings.clear();
        self.rings.resize(4 * per_quadrant, u32::MAX);
        for (i, _) in labels.iter().enumerate().filter(|(_, &l)| l == ROAD) {
            let (x, y) = (lev.x[i], lev.y[i]);
            let u = y.abs();
            let slice = (-e[i] / RING_TAN) as usize;
            // Also drops non-finite points (NaN comparisons are false).
            let inside = u < MAX_U_M && x.abs() < p.reach_m;
            if !(e[i] < 0.0 && slice < per_quadrant && u <= x.abs() * tan60 && inside) {
                continue;
            }
            let quadrant = 2 * usize::from(x > 0.0) + usize::from(y < 0.0);
            let slot = &mut self.rings[quadrant * per_quadrant + slice];
            if *slot == u32::MAX {
                *slot = (self.bins.len() / nb) as u32;
                self.bins.resize(self.bins.len() + nb, Moments::default());
            }
            let k = *slot as usize;
            let h = lev.z[i] - grade(x);
            let b = ((u / BIN_M) as usize).min(nb - 1);
            self.bins[k * nb + b].add(f64::from(u), f64::from(h));
            self.road.push((i as u32, k as u32, u, h));
        }
    }
}

/// The gutter of one profile (its lateral bins), if any, with windows of `min_points`
/// points; `scratch` holds the prefix sums.
fn find(
    bins: &[Moments],
    p: &GutterParams,
    min_points: usize,
    scratch: &mut (Vec<Moments>, Vec<usize>),
) -> Option<Cut> {
    // Two windows of `min_points` each, or none.
    if bins.iter().map(|b| b.n).sum::<f64>() < 2.0 * min_points as f64 {
        return None;
    }
    let last = (0..bins.len()).rev().find(|&b| bins[b].n > 0.0)?;
    // Prefix sums: `pre[b]` holds bins `0..b`, `held[b]` how many of them hold a point.
    let (pre, held) = scratch;
    (pre.clear(), held.clear());
    let (mut acc, mut occupied) = (Moments::default(), 0);
    pre.push(acc);
    held.push(occupied);
    for b in bins {
        acc.plus(b);
        occupied += usize::from(b.n > 0.0);
        pre.push(acc);
        held.push(occupied);
    }
    let bin_of = |u: f32| ((u / BIN_M).round() as usize).min(bins.len());
    // The window `[lo, hi)` in bins: its moments and whether its points are enough and
    // cover enough of it.
    let window = |lo: usize, hi: usize| {
        let m = pre[hi].minus(&pre[lo]);
        let cover = (held[hi] - held[lo]) as f32 / (hi - lo).max(1) as f32;
        (m, cover >= p.min_cover && m.n >= min_points as f64)
    };
    let outermost = (last + 1) as f32 * BIN_M - OUTER_MARGIN_M;
    let w = bin_of(p.window_m);
    let mut best: Option<(f64, f64, Cut)> = None;
    let mut first: Option<f32> = None;
    let mut k = 0;
    loop {
        let hinge = p.from_m + k as f32 * HINGE_M;
        k += 1;
        if hinge > outermost || first.is_some_and(|f| hinge > f + SEARCH_M) {
            break;
        }
        let hb = bin_of(hinge);
        let (inner, ok_in) = window(hb.saturating_sub(w), hb);
        let (outer, ok_out) = window(hb, (hb + w).min(bins.len()));
        if !(ok_in && ok_out) {
            continue;
        }
        let h = f64::from(hinge);
        let (Some(c1), Some(c2)) = (inner.line(h), outer.line(h)) else {
            continue;
        };
        let kink = c2[1] - c1[1];
        let wm = f64::from(p.window_m);
        let rise = (c2[0] + c2[1] * wm) - (c1[0] + c1[1] * wm);
        if kink >= f64::from(p.kink) && rise >= f64::from(p.rise_m) {
            first.get_or_insert(hinge);
            if best.is_none_or(|(b, _, _)| kink > b) {
                best = Some((kink, c2[1], Cut { hinge, inner: c1 }));
            }
        }
    }
    // The slopes are judged at the sharpest kink: a hinge short of it fits the outer window
    // across both surfaces, whose mean slope says nothing of the outer one's.
    let (_, outer, cut) = best?;
    (cut.inner[1].abs() <= f64::from(p.max_slope) && outer.abs() <= f64::from(p.max_outer_slope))
        .then_some(cut)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_through_exact_points_is_recovered() {
        // h = 0.1 - 0.03 (u - 2): least squares through points on the line is exact (hand
        // derivation); a single u has no line.
        let mut m = Moments::default();
        (0..7).for_each(|j| {
            let u = 1.0 + 0.3 * j as f64;
            m.add(u, 0.1 - 0.03 * (u - 2.0));
        });
        let [a, s] = m.line(2.0).unwrap();
        assert!((a - 0.1).abs() < 1e-9 && (s + 0.03).abs() < 1e-9, "{a} {s}");
        let mut one = Moments::default();
        (0..3).for_each(|_| one.add(1.5, 0.2));
        assert!(one.line(1.0).is_none());
    }

    /// The test street's height at (x, y): a crowned carriageway falling 2 % each way from
    /// the axis to |y| = 1.8 m; on the right (y < -1.8) a sidewalk flush with the gutter
    /// rising 1.5 %; on the left the carriageway falling on (no edge); a 3 % grade along x.
    fn street_height(x: f32, y: f32) -> f32 {
        let cross = if y < -1.8 {
            -0.036 + 0.015 * (-y - 1.8)
        } else {
            -0.02 * y.abs()
        };
        cross + 0.03 * x
    }

    /// A street every 0.1 m along x (-10..10 m) and 0.05 m across (to y = -4 on the right,
    /// 5 on the left), all labelled road, heights [`street_height`].
    fn street() -> (Levelled, Vec<u16>) {
        let mut lev = Levelled::default();
        for i in 0..200 {
            for j in 0..180 {
                let (x, y) = (
                    -10.0 + 0.1 * i as f32 + 0.05,
                    -4.0 + 0.05 * j as f32 + 0.025,
                );
                lev.x.push(x);
                lev.y.push(y);
                lev.z.push(street_height(x, y));
            }
        }
        let n = lev.x.len();
        (lev, vec![ROAD; n])
    }

    /// The street's surface: its 3 % grade along x, flat across.
    fn grade() -> Surface {
        Surface::quadratic([0.0, 0.03, 0.0, 0.0, 0.0, 0.0], 1.0)
    }

    #[test]
    fn a_flush_sidewalk_beyond_the_gutter_becomes_other_ground_and_the_road_stays() {
        // The grade is taken out by the surface's height along the axis (without it a
        // slice's first points lie 1.5 cm below its mean on this grade, within `keep_m` of
        // the road's line); the kink at the gutter is 3.5 %, the carriageway's crown bends
        // the other way.
        let (lev, mut labels) = street();
        let p = GutterParams::default();
        let moved = Gutters::default().compute(&lev, Some(&grade()), None, &mut labels, &p);
        let side = |k: usize| lev.y[k] < -1.8;
        let sidewalk = (0..labels.len()).filter(|&k| side(k)).count();
        let relabelled: Vec<usize> = (0..labels.len())
            .filter(|&k| labels[k] == OTHER_GROUND)
            .collect();
        assert_eq!(moved, relabelled.len());
        assert!(
            relabelled.iter().all(|&k| side(k)),
            "road beyond no gutter relabelled"
        );
        // The hinge lies on the 0.1 m steps, and within `keep_m` (5 mm) of the road's line
        // past it the sidewalk stays road (5 mm / 3.5 % = 0.14 m): beyond 0.3 m of the
        // gutter every sidewalk point is relabelled.
        let far = (0..labels.len()).filter(|&k| lev.y[k] < -2.1).count();
        let far_moved = relabelled.iter().filter(|&&k| lev.y[k] < -2.1).count();
        assert_eq!(
            far_moved, far,
            "sidewalk beyond 0.3 m of the gutter left road"
        );
        assert!(moved < sidewalk);
        // Off, nothing moves.
        let (lev, mut labels) = street();
        let off = GutterParams {
            kink: 0.0,
            ..Default::default()
        };
        assert_eq!(
            Gutters::default().compute(&lev, Some(&grade()), None, &mut labels, &off),
            0
        );
    }

    #[test]
    fn a_sparse_sensors_rings_find_the_gutter_the_slices_cannot() {
        // The street of `street()` seen by four rings (radius 6, 8, 10, 12 m, a return every
        // 0.2 degrees within 60 degrees of the axis, ahead and behind, sensor 1.7 m up): a
        // slice's window holds a few dozen points of one or two rings, under `min_points`,
        // while each ring alone crosses the sidewalk with a return every 2-4 cm.
        let (mut lev, mut e) = (Levelled::default(), Vec::new());
        for r in [6.0f32, 8.0, 10.0, 12.0] {
            for k in -300..=300 {
                for ahead in [1.0f32, -1.0] {
                    let az = (k as f32 * 0.2).to_radians();
                    let (x, y) = (ahead * r * az.cos(), r * az.sin());
                    if !(-4.0..5.0).contains(&y) {
                        continue;
                    }
                    lev.x.push(x);
                    lev.y.push(y);
                    lev.z.push(street_height(x, y));
                    e.push(-1.7 / r);
                }
            }
        }
        let p = GutterParams::default();
        let run = |elevation: Option<&[f32]>| {
            let mut labels = vec![ROAD; lev.x.len()];
            let moved =
                Gutters::default().compute(&lev, Some(&grade()), elevation, &mut labels, &p);
            let wrong = (0..labels.len()).filter(|&k| labels[k] != ROAD && lev.y[k] >= -1.8);
            let far = (0..labels.len()).filter(|&k| lev.y[k] < -2.1);
            let far_cut = far.clone().filter(|&k| labels[k] != ROAD).count();
            (moved, wrong.count(), far_cut, far.count())
        };
        assert_eq!(run(None).0, 0, "slices found a gutter in sparse rings");
        let (moved, wrong, far_cut, far) = run(Some(&e));
        assert_eq!(wrong, 0, "road before the gutter relabelled");
        assert!(
            moved > 0 && far_cut == far,
            "{far_cut} of {far} sidewalk points beyond 0.3 m"
        );
    }

    #[test]
    fn a_road_rising_steeply_to_its_curb_is_not_a_sidewalk() {
        // The right side rises 7 % beyond the gutter (a street's own cross-section rising
        // to its curb): steeper than `max_outer_slope`, so it stays road (a hinge short of
        // the gutter sees a gentler mean slope outside; the slope is judged at the sharpest
        // kink).
        let (mut lev, mut labels) = street();
        for k in 0..lev.z.len() {
            if lev.y[k] < -1.8 {
                lev.z[k] = -0.036 + 0.07 * (-lev.y[k] - 1.8) + 0.03 * lev.x[k];
            }
        }
        let p = GutterParams::default();
        let moved = Gutters::default().compute(&lev, Some(&grade()), None, &mut labels, &p);
        assert_eq!(moved, 0);
    }
}
