//! Road versus other ground: curbs, roughness and intensity bound the road.
//!
//! A cell is rough when its ground heights spread like a step or grass (standard deviation
//! above `roughness.max_std_m`, which a 5-25 cm step inside the cell gives); [`curb_cells`]
//! marks cells that differ from a neighbour along their ring (same radial cell, next sector)
//! or across rings by a curb-sized step (`curbs.min_step_m..=max_step_m`). The road is grown
//! ([`grow_road`]) from the smooth ground cells of the vehicle's own lane ([`super::seeds::seed_cells`])
//! over smooth cells whose height does not climb faster than a road does (`road.max_rise`,
//! `rise_tol_m`), and, when the cloud has intensity, whose mean intensity is not above the
//! seed road's by more than `roughness.max_intensity_sigma` robust spreads of a road cell's
//! mean ([`super::brightness`]).

use super::brightness::Brightness;
use super::params::{CurbParams, LabelParams, RaisedParams, RoughnessParams};
use super::region_grow::{centre_distance, neighbours};
use super::roughness::CellStats;
use super::smoothness::Smoothness;
use super::surface::Surface;
use super::track::Track;
use super::zones::FineGrid;
use std::collections::VecDeque;

/// Largest road slope between neighbouring cells, rise over run (camber, grades).
const ROAD_SLOPE: f32 = 0.03;
/// Off the vehicle's track the slope allowance grows over at most this centre distance,
/// metres (large far cells must not hide a curb in the allowance); along the track, where
/// the track's other side must rise alike, it runs over the whole step (a sparse sensor's
/// rings lie 2.5-3 m apart in a dip).
const SLOPE_RUN_M: f32 = 1.0;

/// Whether ground cell `c`'s own spread marks a curb or rough ground inside it.
#[inline]
pub fn is_rough(st: &CellStats, r: &RoughnessParams) -> bool {
    st.std_z > r.max_std_m
}

/// Steepest rise with range of a road cell's ground plane between two of its rings (a sparse
/// sensor's cell holds rings metres apart): the far half of a crowned road, whose camber
/// falls by up to [`ROAD_SLOPE`] while the frame is levelled on the vehicle's lane, tilted the
/// other way by as much. A kerb between two rings is steeper (10 cm over 1.5 m: 0.067).
/// Chosen on the tuning seeds, with the mount then refitted on a 1.25 m corridor
/// (`ROAD_SLOPE` alone: highway VLP-32C road recall 94.8 %, twice it 96.5 %, sidewalk labelled
/// road 3.4 % both).
const RING_GRADE: f32 = 2.0 * ROAD_SLOPE;

/// Whether ground cell `st` off the vehicle's track is rough ([`is_rough`]) for the road's
/// growth: where its raw spread comes from rings at different ranges on a road's grade or
/// camber (its plane's rise with range at most [`RING_GRADE`]), by its spread about that
/// plane instead.
///
/// `surface_grade` is the fitted road surface's own rise with range at the cell (0 without a
/// surface): on a graded road the cell's rings lie apart by that grade (a sag's far side,
/// a hill climbed), and only the plane's rise beyond it can be a kerb.
pub fn rough_off_track(st: &CellStats, r: &RoughnessParams, surface_grade: f32) -> bool {
    is_rough(st, r)
        && (st.res_z > r.max_std_m || !((st.grade_r - surface_grade).abs() <= RING_GRADE))
}

/// Whether each ground cell lies ahead of the vehicle or behind it, within 30 degrees of its
/// axis (the surface's frame): there the road's grade runs with range, while beside the
/// vehicle a rise with range is a verge's or a sidewalk's, rising away from the road as the
/// surface's lateral profile falls.
fn ahead_or_behind(sf: &Surface, centres: &[[f32; 2]], ground: &[bool]) -> Vec<bool> {
    let [c, s] = sf.yaw.map(|v| v as f32);
    centres
        .iter()
        .zip(ground)
        .map(|(&[gx, gy], &g)| g && along_axis(c * gx - s * gy, s * gx + c * gy))
        .collect()
}

/// Cells on the road's border whose height differs from a ground neighbour by a curb-sized
/// step (`min_step_m..=max_step_m`, plus the slope over the centre distance), where one of
/// the two is road: the curbs that bound the road.
pub fn curb_cells(
    grid: &FineGrid,
    centres: &[[f32; 2]],
    stats: &[CellStats],
    ground: &[bool],
    road: &[bool],
    c: &CurbParams,
    out: &mut Vec<bool>,
) {
    out.clear();
    out.resize(grid.n_cells(), false);
    let mut nb = [0usize; 8];
    for a in 0..grid.n_cells() {
        if !road[a] {
            continue;
        }
        let k = neighbours(grid, a, &mut nb);
        for &b in &nb[..k] {
            if !ground[b] || road[b] {
                continue;
            }
            let d = centre_distance(centres, a, b);
            let step = (stats[a].mean_z - stats[b].mean_z).abs() - ROAD_SLOPE * d;
            if step >= c.min_step_m && step <= c.max_step_m + ROAD_SLOPE * d {
                // The higher cell is the curb top; mark both sides so the road stops before it.
                out[a] = true;
                out[b] = true;
            }
        }
    }
}

/// Ground cells that stand more than `step_m` above a smooth ground cell within about
/// `radius_m` (a window of the polar grid: `radius_m` radially and along the arc): the tops
/// of curbs, sidewalks and islands next to a lower road, even where the curb between them is
/// lowered (a crossing's ramp leaves the sidewalk beside it above the road next to it).
/// Grades and camber change the height by less than `step_m` over `radius_m`.
pub fn raised_cells(
    grid: &FineGrid,
    stats: &[CellStats],
    ground: &[bool],
    r: &RoughnessParams,
    rp: &RaisedParams,
    out: &mut Vec<bool>,
) {
    let (radius_m, step_m) = (rp.radius_m, rp.step_m);
    let ns = grid.sectors as usize;
    let nr = grid.radial();
    let n = grid.n_cells();
    out.clear();
    out.resize(n, false);
    let base: Vec<f32> = (0..n)
        .map(|c| {
            if ground[c] && !is_rough(&stats[c], r) && stats[c].n_ground >= 4 {
                stats[c].mean_z
            } else {
                f32::INFINITY
            }
        })
        .collect();
    // Along the arc: per radial row, a window of +-k sectors.
    let dtheta = std::f32::consts::TAU / ns as f32;
    let mut arc = vec![f32::INFINITY; n];
    let mut window = std::collections::VecDeque::new();
    for ri in 0..nr {
        let k = ((radius_m / (grid.centre_range(ri) * dtheta)).floor() as usize).min(ns / 2);
        let row = &base[ri * ns..(ri + 1) * ns];
        if row.iter().all(|v| v.is_infinite()) {
            continue;
        }
        sliding_min_circular(row, k, &mut arc[ri * ns..(ri + 1) * ns], &mut window);
    }
    // Radially: rows whose centre range is within `radius_m`.
    let mut lo = 0usize;
    let mut hi = 0usize;
    for ri in 0..nr {
        let rc = grid.centre_range(ri);
        while grid.centre_range(lo) < rc - radius_m {
            lo += 1;
        }
        while hi + 1 < nr && grid.centre_range(hi + 1) <= rc + radius_m {
            hi += 1;
        }
        for s in 0..ns {
            let c = ri * ns + s;
            if !ground[c] {
                continue;
            }
            let mut m = f32::INFINITY;
            for rj in lo..=hi {
                m = m.min(arc[rj * ns + s]);
            }
            out[c] = stats[c].mean_z - m > step_m;
        }
    }
}

/// `out[s] = min(row[s - k ..= s + k])` on a circular row (indices wrap), in O(len + k)
/// with a monotone deque.
fn sliding_min_circular(
    row: &[f32],
    k: usize,
    out: &mut [f32],
    window: &mut std::collections::VecDeque<(usize, f32)>,
) {
    let n = row.len();
    if 2 * k + 1 >= n {
        let m = row.iter().copied().fold(f32::INFINITY, f32::min);
        out.iter_mut().for_each(|o| *o = m);
        return;
    }
    window.clear();
    // Position j of the extended row is row[(j + n - k) % n]; out[s] covers j in s..=s+2k.
    for j in 0..n + 2 * k {
        let v = row[(j + n - k) % n];
        while window.back().is_some_and(|&(_, b)| b >= v) {
            window.pop_back();
        }
        window.push_back((j, v));
        if j >= 2 * k {
            let s = j - 2 * k;
            while window.front().is_some_and(|&(i, _)| i < s) {
                window.pop_front();
            }
            out[s] = window.front().map_or(f32::INFINITY, |&(_, b)| b);
        }
    }
}

/// Median and robust spread (1.4826 x median absolute deviation) of `values`, or `None` for
/// fewer than 20 values. Medians of many points are stable under small changes of the seed
/// set, which a threshold derived from them needs.
pub fn robust_stats(values: &mut [f32]) -> Option<(f32, f32)> {
    if values.len() < 20 {
        return None;
    }
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let m = *m;
    values.iter_mut().for_each(|v| *v = (*v - m).abs());
    let (_, d, _) = values.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some((m, 1.4826 * *d))
}

/// What the seed road looks like, for the growth's bounds: its brightness (when intensity is
/// used) and its cells' scatter of heights (when the smoothness test is on).
#[derive(Debug, Clone, Copy, Default)]
pub struct RoadRefs {
    /// The seed road's intensity.
    pub brightness: Option<Brightness>,
    /// The seed road's scatter of heights within a cell.
    pub smoothness: Option<Smoothness>,
}

/// Grow the road over the ground cells; `road[c]` is set for road cells. Returns the number
/// of seed cells (`seeds`, from [`super::seeds::seed_cells`]). `refs` holds the seed road's
/// intensity ([`Brightness`]) when intensity is used and its scatter of heights
/// ([`Smoothness`]) when that test is on.
///
/// Breadth-first growth (8-neighbourhood) from the smooth ground cells of the vehicle's own
/// lane. Each road cell carries a reference road height that follows the road down at once
/// but up only at `max_rise` (rise over run, a road's grade or camber): a neighbour joins
/// when it is smooth, at most `rise_tol_m` above the reference and at most `min_step_m`
/// below it, and (with intensity) its mean intensity lies above the seed road's by at most
/// `max_intensity_sigma` robust deviations of a road cell's mean ([`Brightness`]), and its
/// heights scatter no more than the seed road's allow ([`Smoothness`]: grass). A curb
/// climbs faster than any road, so even a low one (or
/// a sidewalk that is flush with the gutter but does not keep falling with the camber) stops
/// the road, while grades and camber are followed. With a `surface`, heights are taken
/// relative to it, so its grades and camber are followed at any range, and empty cells are
/// crossed up to `road.max_gap_cells` in a row (far rings lie several cells apart). Along
/// the vehicle's own `track` (ring to ring, where its other side rises alike), the reference
/// follows up at `road.lane_rise`, not bounded by the surface, and a cell is rough by its
/// spread about its own plane: the road's dips and speed ramps, which span its width.
#[allow(clippy::too_many_arguments)]
pub fn grow_road(
    grid: &FineGrid,
    centres: &[[f32; 2]],
    stats: &[CellStats],
    ground: &[bool],
    seeds: &[bool],
    p: &LabelParams,
    refs: RoadRefs,
    surface: Option<&Surface>,
    raised: Option<&[bool]>,
    track: &Track,
    road: &mut Vec<bool>,
) -> usize {
    let n = grid.n_cells();
    road.clear();
    road.resize(n, false);
    let cells = Cells {
        grid,
        centres,
        stats,
        ground,
    };
    let bounds = Bounds::new(cells, p, refs, surface, raised, track);
    let mut ref_h = vec![0f32; n];
    let mut queue = VecDeque::new();
    for cell in 0..n {
        if seeds[cell] {
            road[cell] = true;
            ref_h[cell] = bounds.level(cell);
            queue.push_back((cell as u32, cell as u32, 0u8));
        }
    }
    let n_seeds = queue.len();
    let mut ref_i = vec![refs.brightness.map_or(0.0, |b| b.median); n];
    let mut lift = vec![0f32; n];
    let mut nb = [0usize; 8];
    // Empty cells (between far rings, in shadows) are crossed up to `max_gap_cells` in a
    // row, carrying the last road cell's references; `gap_seen` keeps the fewest gaps with
    // which an empty cell was entered.
    // Only the second growth (with a surface) crosses gaps: the first one only feeds the
    // surface fit, which the near road determines.
    let max_gap = if surface.is_some() {
        p.road.max_gap_cells.min(super::params::MAX_ROAD_GAP_CELLS) as u8
    } else {
        0
    };
    let mut gap_seen = vec![u8::MAX; if max_gap > 0 { n } else { 0 }];
    let mut bright = vec![false; if refs.brightness.is_some() { n } else { 0 }];
    while let Some((e, a, gaps)) = queue.pop_front() {
        let (e, a) = (e as usize, a as usize);
        let (gaps, marked) = (gaps & !ACROSS_MARKING, gaps & ACROSS_MARKING);
        let k = neighbours(grid, e, &mut nb);
        for &b in &nb[..k] {
            if road[b] {
                continue;
            }
            match bounds.step(e, a, b, (ref_h[a], ref_i[a], lift[a])) {
                Step::Stop => {}
                Step::Bright { cross: false } => bright[b] = true,
                Step::Bright { cross: true } => {
                    bright[b] = true;
                    let gap = (gaps, ACROSS_MARKING);
                    cross(b, a, gap, max_gap, &mut gap_seen, &mut queue);
                }
                Step::Cross => cross(b, a, (gaps, marked), max_gap, &mut gap_seen, &mut queue),
                // Beyond a marking, the road reads no brighter than where it was left.
                Step::Road { .. } if marked != 0 && stats[b].mean_i > ref_i[a] => {}
                Step::Road {
                    h_b,
                    dh,
                    d,
                    rise,
                    lift: l,
                } => {
                    road[b] = true;
                    let climb = (l - lift[a]).max(0.0);
                    lift[b] = l;
                    let follow = p.roughness.intensity_follow;
                    ref_i[b] = ref_i[a] + follow * (stats[b].mean_i - ref_i[a]);
                    ref_h[b] = if dh < 0.0 {
                        h_b
                    } else {
                        ref_h[a] + dh.min(rise * d + climb)
                    };
                    queue.push_back((b as u32, b as u32, 0));
                }
            }
        }
    }
    fill_markings(grid, &bright, p.road.marking_m, road);
    n_seeds
}

/// Road cells stopped by their brightness alone (`bright`) that lie between road cells on
/// opposite sides, along their ring (the sectors on either side) or across the rings (the
/// cells inside and outside): a lane marking across the cell raises its mean intensity, and
/// a marking runs within the road, while another surface (a sidewalk, a verge) borders it
/// from one side. A run of such cells between road cells is filled when it spans at most
/// `marking_m` (a marking seen by several narrow cells); one cell always.
fn fill_markings(grid: &FineGrid, bright: &[bool], marking_m: f32, road: &mut [bool]) {
    let ns = grid.sectors as usize;
    let nr = grid.radial();
    let open = |c: usize| bright[c] && !road[c];
    let mut fill = Vec::new();
    for c in (0..bright.len()).filter(|&c| open(c)) {
        let (ri, s) = (c / ns, c % ns);
        // Along the ring: the run of such cells through `c`, up to the cells `marking_m`
        // spans, and whether road lies at both of its ends.
        let arc = grid.centre_range(ri) * std::f32::consts::TAU / ns as f32;
        let most = ((marking_m / arc) as usize).clamp(1, ns / 2);
        let end = |forward: bool| {
            (1..=most + 1).find_map(|k| {
                let n = ri * ns
                    + if forward {
                        (s + k) % ns
                    } else {
                        (s + ns - k) % ns
                    };
                (!open(n)).then_some((k, road[n]))
            })
        };
        let along = match (end(false), end(true)) {
            (Some((kl, true)), Some((kr, true))) => {
                let run = kl + kr - 1;
                run == 1 || run as f32 * arc <= marking_m
            }
            _ => false,
        };
        let across = ri > 0 && ri + 1 < nr && road[c - ns] && road[c + ns];
        if along || across {
            fill.push(c);
        }
    }
    for c in fill {
        road[c] = true;
    }
}

/// What the road growth does with a neighbour of a road cell.
enum Step {
    /// Not road, not crossed.
    Stop,
    /// Not road, and too bright alone (see [`fill_markings`]); crossed where it may be a
    /// lane marking (`road.marking_m`).
    Bright { cross: bool },
    /// Crossed without becoming road (an empty cell, a bright ring across the road).
    Cross,
    /// Road: its height relative to the surface `h_b`, its rise over the reference `dh`
    /// and its distance from the road cell `d`, metres, and the fastest rise the reference
    /// follows there (rise over run), and the climb over the surface followed to it
    /// ([`Bounds::climb_seen`]), metres.
    Road {
        h_b: f32,
        dh: f32,
        d: f32,
        rise: f32,
        lift: f32,
    },
}

/// The cells a growth runs over: the grid, where each cell's ground was seen, its
/// statistics and whether it is ground.
#[derive(Clone, Copy)]
struct Cells<'a> {
    grid: &'a FineGrid,
    centres: &'a [[f32; 2]],
    stats: &'a [CellStats],
    ground: &'a [bool],
}

/// The bounds of the road growth: curbs, roughness, scatter, brightness, raised cells and the
/// surface, with heights followed relative to the surface when there is one.
struct Bounds<'a> {
    cells: Cells<'a>,
    p: &'a LabelParams,
    refs: RoadRefs,
    surface: bool,
    raised: Option<&'a [bool]>,
    /// The surface's height at each ground cell (empty without a surface).
    sh: Vec<f32>,
    /// The surface's rise with range at each ground cell (empty without a surface).
    sg: Vec<f32>,
    /// Whether a climb over the surface that the cells' rings show is followed at each
    /// ground cell (empty: nowhere; see [`Bounds::climb_seen`]).
    climbs: Vec<bool>,
    /// Fastest rise followed, rise over run.
    max_rise: f32,
    /// The vehicle's own track (`road.lane_rise`).
    track: &'a Track,
}

impl<'a> Bounds<'a> {
    fn new(
        cells: Cells<'a>,
        p: &'a LabelParams,
        refs: RoadRefs,
        surface: Option<&Surface>,
        raised: Option<&'a [bool]>,
        track: &'a Track,
    ) -> Self {
        let Cells {
            grid,
            centres,
            ground,
            ..
        } = cells;
        // Heights are followed relative to the road surface when there is one (its grades
        // and camber are then not climbs, at any range), evaluated once per ground cell.
        let (sh, sg): (Vec<f32>, Vec<f32>) = match surface {
            Some(sf) => (0..grid.n_cells())
                .map(|c| {
                    if ground[c] {
                        sf.height_and_rise(centres[c][0], centres[c][1])
                    } else {
                        (0.0, 0.0)
                    }
                })
                .unzip(),
            None => (Vec::new(), Vec::new()),
        };
        // Relative to the fitted surface the road does not climb (its grades and camber are
        // the surface's): the rise followed there is the surface's own error, and none at
        // all where no intensity bounds the road (a low kerb's step, spread over two cells,
        // is otherwise climbed as a grade).
        let max_rise = match (surface, refs.brightness.is_some()) {
            (None, _) => p.road.max_rise,
            (Some(_), true) => p.surface.max_rise,
            (Some(_), false) => p.surface.max_rise_without_intensity,
        };
        Self {
            cells,
            p,
            refs,
            surface: surface.is_some(),
            raised,
            sh,
            sg,
            climbs: match surface {
                Some(sf) if refs.brightness.is_some() => ahead_or_behind(sf, centres, ground),
                _ => Vec::new(),
            },
            max_rise,
            track,
        }
    }

    /// Cell `c`'s ground height, relative to the surface when there is one, metres.
    fn level(&self, c: usize) -> f32 {
        let z = self.cells.stats[c].mean_z;
        if self.surface {
            z - self.sh[c]
        } else {
            z
        }
    }

    /// The rise with range over the surface's that the rings of both cells `a` and `b` show
    /// (each cell's plane through its rings, smooth about it), the lesser of the two, at most
    /// [`RING_GRADE`]; 0 where either shows none. The surface is fitted to the nearer road and
    /// extrapolates its grade: where the road climbs faster (a sag's far side), every ring
    /// of its cells rises alike, while a kerb or a raised verge tilts no cell on both sides of
    /// it. Followed only where intensity bounds the road too, as the rise over the surface is
    /// (`surface.max_rise_without_intensity`): a lowered kerb's step spread over two cells
    /// tilts both.
    fn climb_seen(&self, a: usize, b: usize) -> f32 {
        if !self.climbs.get(b).copied().unwrap_or(false) {
            return 0.0;
        }
        let (st, r) = (self.cells.stats, &self.p.roughness);
        let g = |c: usize| {
            let s = &st[c];
            if s.res_z <= r.max_std_m && s.grade_r.is_finite() {
                (s.grade_r - self.sg[c]).clamp(0.0, RING_GRADE)
            } else {
                0.0
            }
        };
        g(a).min(g(b))
    }

    /// Whether the step from cell `e` to cell `b`, whose reference is road cell `a`, follows
    /// the road's own rise along the vehicle's track: `e` and `b` on it, in the same sector
    /// (the next ring), and the track's other side rising with it (the mirrors of `a` and `b`
    /// across the axis, ground, differ in height as `a` and `b` do, within
    /// `road.rise_tol_m`): a dip or a ramp spans the road, a kerb beside the track does not.
    fn along_track(&self, e: usize, a: usize, b: usize) -> bool {
        let (t, ns) = (self.track, self.cells.grid.sectors as usize);
        if self.p.road.lane_rise <= 0.0 || b % ns != e % ns || !t.on[b] || !t.on[e] {
            return false;
        }
        let (Some(ma), Some(mb)) = (t.mirror_of(a), t.mirror_of(b)) else {
            return false;
        };
        let seen = |c: usize| self.cells.ground[c] && self.cells.stats[c].n_ground > 0;
        if !(seen(ma) && seen(mb)) {
            return false;
        }
        let rise = self.level(b) - self.level(a);
        let mirrored = self.level(mb) - self.level(ma);
        (rise - mirrored).abs() <= self.p.road.rise_tol_m
    }

    /// Neighbour `b` of road cell `e`, whose references (height `ref_h`, intensity
    /// `ref_i`, the climb over the surface followed to it `lift`) come from road cell `a`.
    fn step(&self, e: usize, a: usize, b: usize, refs: (f32, f32, f32)) -> Step {
        let (ref_h, ref_i, lift) = refs;
        let (p, c, r) = (self.p, &self.p.road, &self.p.roughness);
        let Cells {
            grid,
            centres,
            stats,
            ground,
        } = self.cells;
        let st = &stats[b];
        if st.n_all == 0 {
            return Step::Cross;
        }
        if !ground[b] {
            return Step::Stop;
        }
        // Along the track, ring to ring, the road's own dips and ramps are followed, and a
        // cell there is rough by its heights' spread about its own plane: a sparse sensor's
        // cell holds two rings metres apart, which a dip's climb puts centimetres apart in
        // height (smooth rings, a large raw spread); the track's other side rising alike
        // tells the climb from a kerb between the rings.
        let along = self.along_track(e, a, b);
        let rough = if along {
            st.res_z > r.max_std_m
        } else {
            rough_off_track(st, r, self.sg.get(b).copied().unwrap_or(0.0))
        };
        if rough
            || self
                .refs
                .smoothness
                .is_some_and(|sm| sm.rougher(stats, ground, grid, b, r))
        {
            return Step::Stop;
        }
        let d = centre_distance(centres, a, b);
        let h_b = self.level(b);
        let dh = h_b - ref_h;
        let max_rise = if along { c.lane_rise } else { self.max_rise };
        let run = if along { d } else { d.min(SLOPE_RUN_M) };
        // A climb the rings show is the road's own, in the step and above the surface: its
        // rise with range over the step's run in range (a fall inwards).
        let g = self.climb_seen(a, b);
        let ring = |c: usize| grid.centre_range(c / grid.sectors as usize);
        let climb = if g > 0.0 {
            g * (ring(b) - ring(a))
        } else {
            0.0
        };
        let lift = (lift + climb).max(0.0);
        if dh > c.rise_tol_m + max_rise * run + climb.max(0.0)
            || -dh > p.curbs.min_step_m + max_rise * run - climb.min(0.0)
        {
            return Step::Stop;
        }
        if self.raised.is_some_and(|r| r[b]) {
            return Step::Stop;
        }
        if self.surface && !along && (h_b - lift > p.surface.above_m || -h_b > p.surface.below_m) {
            return Step::Stop;
        }
        let brighter = (self.refs.brightness)
            .is_some_and(|br| br.cell_brighter(ref_i, st, r.max_intensity_sigma));
        if brighter {
            if c.cross_bright_rings && ring_across_road(grid, centres, e, b) {
                return Step::Cross;
            }
            return Step::Bright {
                cross: d <= c.marking_m,
            };
        }
        Step::Road {
            h_b,
            dh,
            d,
            rise: max_rise,
            lift,
        }
    }
}

/// Enter cell `b` without making it road, carrying road cell `a`'s references (the growth's
/// crossing of empty cells and bright rings), when it is reached by fewer than `max_gap`
/// crossed cells in a row and by fewer than any earlier path (`gap_seen`). `gaps` holds the
/// crossed cells in a row and `marked` [`ACROSS_MARKING`] where one of them was a marking.
fn cross(
    b: usize,
    a: usize,
    (gaps, marked): (u8, u8),
    max_gap: u8,
    gap_seen: &mut [u8],
    queue: &mut VecDeque<(u32, u32, u8)>,
) {
    if gaps < max_gap && gaps + 1 < gap_seen[b] {
        gap_seen[b] = gaps + 1;
        queue.push_back((b as u32, a as u32, (gaps + 1) | marked));
    }
}

/// The bit of a queued cell's gap count set where its path crossed a bright cell that may be a
/// lane marking (`road.marking_m`).
const ACROSS_MARKING: u8 = 0x80;

/// tan(30 degrees): the cone about the vehicle's axis in which rings run across the road.
const ACROSS_TAN: f32 = 0.577_35;

/// Whether the step from cell `e` to cell `b` crosses a ring where rings run across the road:
/// radially (the same sector, the next ring) and within 30 degrees of the axis, ahead or
/// behind. Beside the vehicle rings run along the road, as the borders of its verges do, so
/// a brighter ring met there is a border (`road.cross_bright_rings`).
fn ring_across_road(grid: &FineGrid, centres: &[[f32; 2]], e: usize, b: usize) -> bool {
    let ns = grid.sectors as usize;
    let [x, y] = centres[b];
    b % ns == e % ns && along_axis(x, y)
}

/// Whether `(x, y)` lies ahead of the vehicle or behind it within 30 degrees of its axis.
#[inline]
fn along_axis(x: f32, y: f32) -> bool {
    y.abs() <= x.abs() * ACROSS_TAN
}

#[cfg(test)]
mod tests {
    use super::super::params::LabelParams;
    use super::super::seeds::seed_cells;
    use super::*;

    /// The default parameters, their fine grid and its cell centres.
    struct Fixture {
        p: LabelParams,
        grid: FineGrid,
        cen: Vec<[f32; 2]>,
        /// The vehicle's track (`road.seed_core_m` of its axis).
        track: Track,
    }

    impl Fixture {
        fn new() -> Self {
            Self::with(LabelParams::default())
        }

        /// The fixture for labeller parameters `p` (a sensor's preset).
        fn with(p: LabelParams) -> Self {
            let grid = FineGrid::new(&p);
            let cen = (0..grid.n_cells())
                .map(|c| grid.centre_xy(c))
                .map(|(x, y)| [x, y])
                .collect::<Vec<_>>();
            let (half, reach) = (p.road.seed_core_m, p.road.track_reach_m);
            let track = Track::new(&grid, &cen, 0.0, half, reach);
            Self {
                p,
                grid,
                cen,
                track,
            }
        }

        /// Each cell's statistics from its centre range, its radial size and its centre.
        fn stats(&self, f: impl Fn(f32, f32, [f32; 2]) -> CellStats) -> Vec<CellStats> {
            let ns = self.grid.sectors as usize;
            let g = &self.grid;
            self.cen
                .iter()
                .enumerate()
                .map(|(c, &xy)| f(g.centre_range(c / ns), g.cell_size(c / ns), xy))
                .collect()
        }

        /// A street 12 m wide (ground within 6 m of the axis), its seeds among the cells
        /// `st`, and a seed road reading 0.2 (points' spread 0.02, cells' 0.01).
        fn bright_street(&self, st: &[CellStats]) -> (Vec<bool>, Vec<bool>, RoadRefs) {
            let ground: Vec<bool> = self.cen.iter().map(|&[_, y]| y.abs() < 6.0).collect();
            let seeds = seed_cells(&self.grid, &self.cen, st, &ground, &self.p, 0.0);
            let refs = RoadRefs {
                brightness: Some(Brightness {
                    median: 0.2,
                    point_sd: 0.02,
                    cell_sd: Some(0.01),
                }),
                smoothness: None,
            };
            (ground, seeds, refs)
        }

        /// [`grow_road`] without intensity, with the default roughness params.
        fn grow(
            &self,
            st: &[CellStats],
            ground: &[bool],
            seeds: &[bool],
            p: &LabelParams,
            surface: Option<&Surface>,
            raised: Option<&[bool]>,
        ) -> Vec<bool> {
            let refs = RoadRefs::default();
            self.grow_with(st, ground, seeds, p, refs, surface, raised)
        }

        /// [`grow_road`] with the seed road's references `refs`.
        #[allow(clippy::too_many_arguments)]
        fn grow_with(
            &self,
            st: &[CellStats],
            ground: &[bool],
            seeds: &[bool],
            p: &LabelParams,
            refs: RoadRefs,
            surface: Option<&Surface>,
            raised: Option<&[bool]>,
        ) -> Vec<bool> {
            let mut road = Vec::new();
            let (g, c, t) = (&self.grid, &self.cen, &self.track);
            grow_road(
                g, c, st, ground, seeds, p, refs, surface, raised, t, &mut road,
            );
            road
        }

        /// The road surface fitted to the first growth from `seeds` (no surface, no raised
        /// cells).
        fn first_surface(
            &self,
            st: &[CellStats],
            ground: &[bool],
            seeds: &[bool],
            p: &LabelParams,
            refs: RoadRefs,
        ) -> Surface {
            let first = self.grow_with(st, ground, seeds, p, refs, None, None);
            super::super::surface::fit(&self.cen, st, &first, seeds, 0.07, 6, None, 0.0).unwrap()
        }

        /// Road cells whose centre `keep` accepts.
        fn count(&self, road: &[bool], keep: impl Fn([f32; 2]) -> bool) -> usize {
            (0..self.grid.n_cells())
                .filter(|&c| road[c] && keep(self.cen[c]))
                .count()
        }
    }

    #[test]
    fn sidewalk_beside_a_lowered_curb_is_raised_and_the_road_is_not() {
        // Road (|y| < 4 m, 2 % camber falling to the edges), a 12 cm sidewalk beyond y = 4 m,
        // except a crossing's ramp at x in 9..11 m where the curb is lowered to road level
        // and rises to the sidewalk over 1 m (y in 4..5 m).
        let f = Fixture::new();
        let (p, grid, cen) = (&f.p, &f.grid, &f.cen);
        let z_at = |x: f32, y: f32| {
            let edge = -0.02 * 4.0;
            if y <= 4.0 {
                -0.02 * y.abs()
            } else if (9.0..11.0).contains(&x) && y < 5.0 {
                edge + 0.12 * (y - 4.0)
            } else {
                edge + 0.12
            }
        };
        let st: Vec<CellStats> = cen
            .iter()
            .map(|&[x, y]| {
                let z = z_at(x, y);
                CellStats::level(z, 10, 0.005)
            })
            .collect();
        let ground = vec![true; grid.n_cells()];
        let mut raised = Vec::new();
        let rp = RaisedParams {
            radius_m: 1.2,
            step_m: 0.09,
            with_intensity: false,
        };
        raised_cells(grid, &st, &ground, &p.roughness, &rp, &mut raised);
        let at = |x: f32, y: f32| grid.cell_at(x, y) as usize;
        // Sidewalk right behind the ramp (y = 5.3 m) and beside it: raised.
        assert!(raised[at(10.0, 5.3)]);
        assert!(raised[at(12.0, 4.6)]);
        // The road, crown and edge, is never raised.
        for (c, &[x, y]) in cen.iter().enumerate() {
            if y.abs() < 3.9 && x.abs() < 30.0 && x.abs() > 3.0 {
                assert!(!raised[c], "road cell at ({x}, {y}) raised");
            }
        }
        // Grown with the test, the road does not cross the ramp onto the sidewalk.
        let seeds = seed_cells(grid, cen, &st, &ground, p, 0.0);
        let road = f.grow(&st, &ground, &seeds, p, None, Some(&raised));
        for (c, &[x, y]) in cen.iter().enumerate() {
            if y > 5.2 {
                assert!(!road[c], "sidewalk cell at ({x}, {y}) is road");
            }
        }
        assert!(road[at(10.0, 3.5)]);
    }

    /// Whether `x` (metres ahead) lies in the dip of the dip tests: 4-12 m.
    fn in_dip(x: f32) -> bool {
        (4.0..12.0).contains(&x)
    }

    /// The dip tests' road height at `x`: a cosine 0.2 m deep over 4-12 m (its climb out
    /// rises 7.9 % at the steepest), flat elsewhere, metres.
    fn dip(x: f32) -> f32 {
        if in_dip(x) {
            -0.1 * (1.0 - (std::f32::consts::TAU * (x - 4.0) / 8.0).cos())
        } else {
            0.0
        }
    }

    /// The road beyond the dip tests' dip: 14-30 m ahead, within 3.5 m of the axis.
    fn beyond_dip([x, y]: [f32; 2]) -> bool {
        (14.0..30.0).contains(&x) && y.abs() < 3.5
    }

    #[test]
    fn the_growth_follows_a_dip_across_the_road_and_not_a_kerb_beside_it() {
        // A flat road (|y| < 4 m) with the dip ([`dip`]: its climb within the track's reach)
        // and sidewalks 12 cm up beyond |y| = 4 m that follow the dip. The first growth follows the dip along the
        // vehicle's track and reaches the road beyond it; with `road.lane_rise` 0 it stops at
        // the climb. No sidewalk cell is road either way.
        let f = Fixture::new();
        let (p, grid, cen) = (&f.p, &f.grid, &f.cen);
        let st = f.stats(|_, _, [x, y]| {
            let kerb = if y.abs() > 4.0 { 0.12 } else { 0.0 };
            CellStats::level(dip(x) + kerb, 10, 0.005)
        });
        let ground: Vec<bool> = cen.iter().map(|&[_, y]| y.abs() < 7.0).collect();
        let seeds = seed_cells(grid, cen, &st, &ground, p, 0.0);
        let beyond = |road: &[bool]| f.count(road, beyond_dip);
        let sidewalk = |road: &[bool]| f.count(road, |[_, y]| y.abs() > 4.2);
        let road = f.grow(&st, &ground, &seeds, p, None, None);
        let all = f.count(&vec![true; grid.n_cells()], beyond_dip);
        assert!(
            beyond(&road) * 10 >= all * 9,
            "beyond the dip {} of {all}",
            beyond(&road)
        );
        assert_eq!(sidewalk(&road), 0);
        let mut flat_only = p.clone();
        flat_only.road.lane_rise = 0.0;
        let road = f.grow(&st, &ground, &seeds, &flat_only, None, None);
        assert_eq!(beyond(&road), 0);
        assert_eq!(sidewalk(&road), 0);
    }

    #[test]
    fn along_the_track_a_deep_dips_climb_is_followed_from_ring_to_ring() {
        // The dip 0.3 m deep (1.5 x [`dip`], the simulated roads' deepest: its climb rises
        // 11.8 % at the steepest) on the VLP-32C preset's fine grid, whose cells there are
        // 2.5-2.9 m deep (a sparse sensor's rings): consecutive cells along the track lie
        // about 2.7 m apart and up to 25 cm apart in height. The rise allowed along the
        // track runs over the whole step, so the growth reaches the road beyond the dip
        // (with the run capped at 1 m, as off the track, it stopped at the climb: 0 of the
        // cells beyond; measured before the change).
        let f = Fixture::with(super::super::presets::preset("vlp-32c").unwrap());
        let (p, cen) = (&f.p, &f.cen);
        let st = f.stats(|_, _, [x, _]| CellStats::level(1.5 * dip(x), 10, 0.005));
        let ground: Vec<bool> = cen.iter().map(|&[_, y]| y.abs() < 7.0).collect();
        let seeds = seed_cells(&f.grid, cen, &st, &ground, p, 0.0);
        let all = f.count(&vec![true; f.grid.n_cells()], beyond_dip);
        let road = f.grow(&st, &ground, &seeds, p, None, None);
        let beyond = f.count(&road, beyond_dip);
        assert!(beyond * 10 >= all * 9, "beyond the dip {beyond} of {all}");
    }

    /// Off the track a cell's raw spread above `roughness.max_std_m` (3 cm) is rough unless
    /// its smooth rings lie on a road's grade: two rings 3 m apart, 9 cm apart in height (a
    /// camber of 3 %, raw spread 4.5 cm) are not rough; 10 cm apart over 1.5 m (a kerb, 6.7
    /// %) are; so is a cell of one ring (no grade) and one rough about its plane.
    #[test]
    fn off_the_track_smooth_rings_on_a_camber_are_not_rough_a_kerb_between_them_is() {
        let r = RoughnessParams::default();
        let cell = |grade_r: f32, res_z: f32| CellStats {
            grade_r,
            res_z,
            ..CellStats::level(0.0, 12, 0.045)
        };
        assert!(!rough_off_track(&cell(0.03, 0.003), &r, 0.0));
        assert!(rough_off_track(&cell(0.1 / 1.5, 0.003), &r, 0.0));
        assert!(rough_off_track(&cell(-0.1 / 1.5, 0.003), &r, 0.0));
        assert!(rough_off_track(&cell(f32::NAN, 0.003), &r, 0.0));
        assert!(rough_off_track(&cell(0.03, 0.035), &r, 0.0));
        // A raw spread within the bound is never rough.
        assert!(!rough_off_track(&CellStats::level(0.0, 12, 0.02), &r, 0.0));
        // Rings 10 % apart with range are a kerb's step on a level road and the road's own
        // grade where the surface climbs at 8 % (0.02 beyond it).
        assert!(rough_off_track(&cell(0.10, 0.003), &r, 0.0));
        assert!(!rough_off_track(&cell(0.10, 0.003), &r, 0.08));
    }

    #[test]
    fn along_the_track_two_smooth_rings_on_a_dips_climb_are_not_rough() {
        // The dip of the test above seen by a sparse sensor: every cell of the dip holds two
        // rings a few centimetres apart in height (raw spread 4 cm, above
        // `roughness.max_std_m`), each smooth (0.3 cm about the cell's plane). Along the
        // track the growth crosses the dip and reaches the road beyond it; judged by the raw
        // spread it stops at the dip.
        let f = Fixture::new();
        let (p, grid, cen) = (&f.p, &f.grid, &f.cen);
        let st = f.stats(|_, _, [x, _]| {
            let mut s = CellStats::level(dip(x), 10, 0.005);
            if in_dip(x) {
                (s.std_z, s.res_z) = (0.04, 0.003);
            }
            s
        });
        let ground: Vec<bool> = cen.iter().map(|&[_, y]| y.abs() < 7.0).collect();
        let seeds = seed_cells(grid, cen, &st, &ground, p, 0.0);
        let all = f.count(&vec![true; grid.n_cells()], beyond_dip);
        let road = f.grow(&st, &ground, &seeds, p, None, None);
        let beyond = f.count(&road, beyond_dip);
        assert!(beyond * 10 >= all * 9, "beyond the dip {beyond} of {all}");
        let st_raw: Vec<CellStats> = st
            .iter()
            .map(|s| CellStats {
                res_z: s.std_z,
                ..*s
            })
            .collect();
        let road = f.grow(&st_raw, &ground, &seeds, p, None, None);
        assert_eq!(f.count(&road, beyond_dip), 0);
    }

    #[test]
    fn the_track_follows_no_rise_that_its_other_side_lacks() {
        // A flat road whose right edge runs into the vehicle's track: beyond x = 6 m the
        // ground at y in -1.0..-0.6 m (inside the 1 m track) climbs at 8 % (a ramp, a
        // sidewalk the straight track meets on a curve), while its mirror across the axis
        // stays flat. The rise is the track's one side alone, so the growth follows it at
        // `road.max_rise` only and stops within the ramp. (Measured with the mirror test
        // off: 17 of the 17 ramp cells at 9-15 m road.)
        let f = Fixture::new();
        let (p, cen) = (&f.p, &f.cen);
        let on_ramp = |x: f32, y: f32| x > 6.0 && (-1.0..-0.6).contains(&y);
        let st = f.stats(|_, _, [x, y]| {
            let z = if on_ramp(x, y) { 0.08 * (x - 6.0) } else { 0.0 };
            CellStats::level(z, 10, 0.005)
        });
        let ground: Vec<bool> = cen.iter().map(|&[_, y]| y.abs() < 6.0).collect();
        let seeds = seed_cells(&f.grid, cen, &st, &ground, p, 0.0);
        let ramp = |[x, y]: [f32; 2]| on_ramp(x, y) && (9.0..15.0).contains(&x);
        let cells = f.count(&vec![true; f.grid.n_cells()], ramp);
        let road = f.grow(&st, &ground, &seeds, p, None, None);
        assert!(cells >= 5, "{cells} ramp cells");
        assert_eq!(f.count(&road, ramp), 0, "ramp cells that are road");
        // The flat road beside it along the track is followed.
        assert!(f.count(&road, |[x, y]| (9.0..15.0).contains(&x) && y.abs() < 0.5) > 0);
    }

    #[test]
    fn road_growth_crosses_empty_rings_on_a_graded_road() {
        // A straight road (|y| < 4 m) on a 4 % grade, seen only on rings every 9 m beyond
        // 20 m (cells in between empty, as far lidar rings leave them): with the road surface
        // and gap crossing, the growth reaches the far rings; with no gaps allowed, it stops.
        let f = Fixture::new();
        let (p, grid, cen) = (&f.p, &f.grid, &f.cen);
        let st = f.stats(|r, size, [x, _]| {
            let seen = r < 20.0 || (r % 9.0) < size;
            CellStats::level(0.04 * x, if seen { 10 } else { 0 }, 0.005)
        });
        let ground: Vec<bool> = st
            .iter()
            .zip(cen)
            .map(|(s, &[_, y])| s.n_all > 0 && y.abs() < 4.0)
            .collect();
        let seeds = seed_cells(grid, cen, &st, &ground, p, 0.0);
        let sf = f.first_surface(&st, &ground, &seeds, p, RoadRefs::default());
        let far = |road: &[bool]| f.count(road, |[x, y]| x > 30.0 && y.abs() < 2.0);
        let mut road = f.grow(&st, &ground, &seeds, p, Some(&sf), None);
        assert!(far(&road) > 20, "far road cells {}", far(&road));
        let mut no_gaps = p.clone();
        no_gaps.road.max_gap_cells = 0;
        road = f.grow(&st, &ground, &seeds, &no_gaps, Some(&sf), None);
        assert_eq!(far(&road), 0);
    }

    /// A road (|y| < 4 m, intensity 0.2) level to 10 m ahead and climbing at 5 % beyond (a
    /// sag's far side) over a surface level at 0 (as a fit to the near road extrapolates it),
    /// its cells holding rings at different ranges (a raw spread of 4 cm, 3 mm about their
    /// plane, which rises with range as the road does), and sidewalks beside it (4 < |y| <
    /// 6 m) 12 cm above it, climbing with it. With intensity the growth follows the climb off
    /// the vehicle's track too (1.5 < |y| < 3.5 m, beyond 18 m, where the road stands 40-75
    /// cm above the surface); without, it stops at the surface's bound there. The sidewalks
    /// are road in neither.
    #[test]
    fn a_climb_the_rings_show_is_followed_above_the_surface_and_a_kerb_is_not() {
        let f = Fixture::new();
        let (p, grid, cen) = (&f.p, &f.grid, &f.cen);
        let road_z = |x: f32| 0.05 * (x - 10.0).max(0.0);
        let st = f.stats(|r, _, [x, y]| {
            let z = road_z(x) + if y.abs() > 4.0 { 0.12 } else { 0.0 };
            let climbing = x > 10.0;
            CellStats {
                mean_i: 0.2,
                grade_r: if climbing { 0.05 * x / r } else { 0.0 },
                res_z: 0.003,
                ..CellStats::level(z, 12, if climbing { 0.04 } else { 0.003 })
            }
        });
        let ground: Vec<bool> = cen.iter().map(|&[_, y]| y.abs() < 6.0).collect();
        let seeds = seed_cells(grid, cen, &st, &ground, p, 0.0);
        let (_, _, refs) = f.bright_street(&st);
        let level = Surface::quadratic([0.0; 6], 20.0);
        let off_track =
            |road: &[bool]| f.count(road, |[x, y]| x > 18.0 && (1.5..3.5).contains(&y.abs()));
        let sidewalk = |road: &[bool]| f.count(road, |[_, y]| y.abs() > 4.0);
        let with = f.grow_with(&st, &ground, &seeds, p, refs, Some(&level), None);
        let without = f.grow(&st, &ground, &seeds, p, Some(&level), None);
        assert!(off_track(&with) > 20, "with intensity {}", off_track(&with));
        assert_eq!(off_track(&without), 0);
        assert_eq!((sidewalk(&with), sidewalk(&without)), (0, 0));
    }

    /// A flat road (|y| < 4 m, intensity 0.2) with a flush verge beside it (4 < y < 6 m,
    /// 0.5) and one ring at 15 m that reads 0.5 all round (a beam's gain): the second growth
    /// crosses the ring ahead and reaches the road beyond it, and never enters the verge;
    /// with `road.cross_bright_rings` off the ring stops it.
    #[test]
    fn a_bright_ring_across_the_road_is_crossed_and_a_bright_verge_is_not() {
        let f = Fixture::new();
        let p = &f.p;
        let st = f.stats(|r, size, [_, y]| {
            let mut s = CellStats::level(0.0, 10, 0.005);
            let ring = (15.0..15.0 + size).contains(&r);
            s.mean_i = if ring || y > 4.0 { 0.5 } else { 0.2 };
            s
        });
        let (ground, seeds, refs) = f.bright_street(&st);
        let grow = |p: &LabelParams, sf: &Surface| {
            f.grow_with(&st, &ground, &seeds, p, refs, Some(sf), None)
        };
        let sf = f.first_surface(&st, &ground, &seeds, p, refs);
        let beyond = |road: &[bool]| f.count(road, |[x, y]| x > 17.0 && y.abs() < 2.0);
        let verge = |road: &[bool]| f.count(road, |[_, y]| y > 4.0);
        let road = grow(p, &sf);
        assert!(
            beyond(&road) > 20,
            "road beyond the ring: {}",
            beyond(&road)
        );
        assert_eq!(verge(&road), 0);
        let mut off = p.clone();
        off.road.cross_bright_rings = false;
        let road = grow(&off, &sf);
        assert_eq!(beyond(&road), 0);
        assert_eq!(verge(&road), 0);
    }

    #[test]
    fn a_marking_along_the_road_is_road_and_a_bright_verge_is_not() {
        // A lane marking: one sector of cells, 10-30 m ahead at about 3 degrees left
        // (y 0.5-1.6 m), reads 0.5 against the road's 0.2, as does a verge beyond y = 4 m.
        // The growth goes round the marking's ends; the marking's cells, between road cells
        // along their rings, are road (before `fill_markings` they were other ground), the
        // verge's, bordered by road from one side, are not.
        let f = Fixture::new();
        let (p, grid, cen) = (&f.p, &f.grid, &f.cen);
        let ns = grid.sectors as usize;
        let at = |c: usize| cen[c];
        let sector = (0..ns)
            .min_by_key(|&s| ((at(s)[1].atan2(at(s)[0]) - 0.05).abs() * 1e6) as i64)
            .unwrap();
        let marking = |c: usize| {
            let [x, _] = at(c);
            c % ns == sector && (10.0..30.0).contains(&x)
        };
        let st: Vec<CellStats> = (0..grid.n_cells())
            .map(|c| {
                let mut s = CellStats::level(0.0, 10, 0.005);
                s.mean_i = if marking(c) || at(c)[1] > 4.0 {
                    0.5
                } else {
                    0.2
                };
                s
            })
            .collect();
        let (ground, seeds, refs) = f.bright_street(&st);
        let sf = f.first_surface(&st, &ground, &seeds, p, refs);
        let road = f.grow_with(&st, &ground, &seeds, p, refs, Some(&sf), None);
        let cells: Vec<usize> = (0..grid.n_cells()).filter(|&c| marking(c)).collect();
        let as_road = cells.iter().filter(|&&c| road[c]).count();
        assert!(cells.len() >= 10, "{} marking cells", cells.len());
        assert_eq!(as_road, cells.len(), "marking cells that are road");
        assert_eq!(
            f.count(&road, |[_, y]| y > 4.0),
            0,
            "verge cells that are road"
        );
    }

    /// An edge line along the whole road (y 4.3-4.6 m, reading 0.5 against the asphalt's
    /// 0.2) with a paved strip beyond it (y 4.6-5.2 m, 0.2, x 0-7 m) and a bright verge
    /// beyond (0.5): beside the vehicle the growth crosses the line (`road.marking_m`) and the strip
    /// is road, the verge is not; with `marking_m` 0 the line bounds the road there (the strip
    /// is other ground).
    #[test]
    fn the_road_beyond_an_edge_line_is_reached_and_a_verge_beyond_it_is_not() {
        let f = Fixture::new();
        let (grid, cen) = (&f.grid, &f.cen);
        let st: Vec<CellStats> = (0..grid.n_cells())
            .map(|c| {
                let [x, y] = cen[c];
                let mut s = CellStats::level(0.0, 10, 0.005);
                let paved = (4.6..5.2).contains(&y) && (0.0..7.0).contains(&x);
                let bright = (4.3..4.6).contains(&y) || (y >= 4.6 && !paved);
                s.mean_i = if bright { 0.5 } else { 0.2 };
                s
            })
            .collect();
        let (ground, seeds, refs) = f.bright_street(&st);
        // The strip lies beside the vehicle (x below 7 m, where the verge meets the line):
        // ahead, within 30 degrees of the axis, bright rings are crossed anyway
        // (`road.cross_bright_rings`).
        let strip = |[x, y]: [f32; 2]| (4.7..5.1).contains(&y) && (3.0..6.5).contains(&x);
        let verge = |[_, y]: [f32; 2]| y > 5.3;
        let cells = (0..grid.n_cells()).filter(|&c| strip(cen[c])).count();
        let grown = |p: &LabelParams| {
            let sf = f.first_surface(&st, &ground, &seeds, p, refs);
            f.grow_with(&st, &ground, &seeds, p, refs, Some(&sf), None)
        };
        let road = grown(&f.p);
        assert!(cells >= 20, "{cells} strip cells");
        let reached = f.count(&road, strip);
        assert!(
            reached * 10 >= cells * 9,
            "{reached} of {cells} strip cells are road"
        );
        assert_eq!(f.count(&road, verge), 0, "verge cells that are road");
        let mut off = f.p.clone();
        off.road.marking_m = 0.0;
        let road = grown(&off);
        assert_eq!(
            f.count(&road, strip),
            0,
            "strip cells that are road without crossing"
        );
        assert_eq!(
            f.count(&road, verge),
            0,
            "verge cells that are road without crossing"
        );
    }

    /// Rings are crossed only radially and within 30 degrees of the axis: ahead and behind
    /// yes, beside the vehicle (where rings run along the road) and along a ring no.
    #[test]
    fn bright_rings_are_crossed_only_across_the_road() {
        let f = Fixture::new();
        let (grid, cen) = (&f.grid, &f.cen);
        let at = |x: f32, y: f32| grid.cell_at(x, y) as usize;
        let ns = grid.sectors as usize;
        for (x, y, want) in [
            (15.0, 0.5, true),
            (-15.0, -2.0, true),
            (12.0, 6.0, true),   // 26.6 degrees off the axis
            (10.0, 6.5, false),  // 33 degrees
            (0.5, 6.0, false),   // beside the vehicle
            (-1.0, -8.0, false), // beside, behind
        ] {
            let e = at(x, y);
            assert_eq!(
                ring_across_road(grid, cen, e, e + ns),
                want,
                "({x}, {y}) radially"
            );
            let along = e - e % ns + (e + 1) % ns;
            assert!(
                !ring_across_road(grid, cen, e, along),
                "({x}, {y}) along the ring"
            );
        }
    }

    #[test]
    fn sliding_min_matches_brute_force() {
        let row: Vec<f32> = (0..37).map(|i| ((i * 7919) % 23) as f32 - 11.0).collect();
        let mut w = std::collections::VecDeque::new();
        for k in [0usize, 1, 3, 10, 18, 40] {
            let mut out = vec![0f32; row.len()];
            sliding_min_circular(&row, k, &mut out, &mut w);
            for s in 0..row.len() {
                let n = row.len() as isize;
                let want = (-(k as isize)..=k as isize)
                    .map(|d| row[(s as isize + d).rem_euclid(n) as usize])
                    .fold(f32::INFINITY, f32::min);
                assert_eq!(out[s], want, "k {k} s {s}");
            }
        }
    }

    #[test]
    fn curb_bounds_the_road_at_its_place() {
        // Flat road for |y| < 4 m, a 12 cm curb at y = 4 m, sidewalk beyond.
        let f = Fixture::new();
        let (p, grid, cen) = (&f.p, &f.grid, &f.cen);
        let st: Vec<CellStats> = cen
            .iter()
            .map(|&[_, y]| CellStats::level(if y > 4.0 { 0.12 } else { 0.0 }, 10, 0.01))
            .collect();
        let ground = vec![true; grid.n_cells()];
        let seeds = seed_cells(grid, cen, &st, &ground, p, 0.0);
        let road = f.grow(&st, &ground, &seeds, p, None, None);
        for (c, &[x, y]) in cen.iter().enumerate() {
            if y > 4.0 {
                assert!(!road[c], "sidewalk cell at ({x}, {y}) is road");
            }
        }
        // Road reaches the curb: cells just inside it, 10 m ahead, are road.
        let c = grid.cell((10.0f32 * 10.0 + 3.8 * 3.8).sqrt(), (3.8f32).atan2(10.0)) as usize;
        assert!(road[c]);
        let mut curbs = Vec::new();
        curb_cells(grid, cen, &st, &ground, &road, &p.curbs, &mut curbs);
        // Every curb cell lies near y = 4 m.
        let n_curb = curbs.iter().filter(|&&b| b).count();
        assert!(n_curb > 50);
        for (c, &b) in curbs.iter().enumerate() {
            if b {
                let y = cen[c][1];
                assert!((y - 4.0).abs() < 2.5, "curb cell at y = {y}");
            }
        }
    }
}
