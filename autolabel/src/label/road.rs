//! Stage 4, road cells: road = smooth ground connected to the vehicle's own lane, bounded by
//! curbs, rough ground and (with intensity) brighter surfaces ([`super::curbs`]); a road
//! surface fitted from below to that first growth ([`super::surface`]) then bounds a second
//! growth (grades, camber and grade changes followed at any range, empty cells between far
//! rings crossed, nothing more than `surface.above_m` above it, and where the raised-cell
//! test is on no cell raised above nearby smooth ground).

use super::brightness::Brightness;
use super::candidates::Candidates;
use super::curbs;
use super::grids::Grids;
use super::ground::GroundCells;
use super::lane_refit::{self, LaneStrip};
use super::params::LabelParams;
use super::preprocess::Levelled;
use super::region_grow;
use super::roughness::CellStats;
use super::seeds;
use super::smoothness::{self, Smoothness};
use super::surface::{self, Surface};
use super::track::Track;
use super::zones::FineGrid;

/// Cells radially shorter than this take no slope of the surface ([`RoadCells::slope`]): a
/// point lies at most this far from where its cell's ground was seen, less than 1.5 cm of
/// height on a 3 % grade, under `road.point_above_m`; metres.
const SLOPE_CELL_M: f32 = 0.5;

/// The road cells of one scan.
#[derive(Debug, Clone, Default)]
pub struct RoadCells {
    /// Seed cells (smooth ground of the vehicle's own lane).
    pub seeds: Vec<bool>,
    /// Cells grown as road.
    pub road: Vec<bool>,
    /// Cells next to a curb-sized step on the road's border.
    pub curb: Vec<bool>,
    /// Cells raised above nearby smooth ground (when the test is on).
    pub raised: Option<Vec<bool>>,
    /// Road height seen from each ground cell: its own (road cells) or its lowest road
    /// neighbour's (NaN: none), metres.
    pub road_h: Vec<f32>,
    /// With a surface, per ground cell off the road with a road neighbour: that neighbour's
    /// height (`road_h`) less the surface's height where the neighbour's ground was seen,
    /// metres (NaN for other cells and without a surface; see [`Self::road_height_at`]).
    pub edge_base: Vec<f32>,
    /// The fitted road surface, when there is one.
    pub surface: Option<Surface>,
    /// Per road cell, with a surface: where its ground was seen (grid frame, metres,
    /// [`CellStats::ground_xy`]) and the surface's rise over 1 m along the grid's x and y
    /// there (a far cell is metres long, and on a grade its points lie at heights along it;
    /// the surface's curvature across a cell is negligible). Other cells' entries are stale.
    pub slope: Vec<[f32; 4]>,
    /// What the seed road looks like: its intensity when intensity is used, its scatter of
    /// heights when the smoothness test is on.
    pub refs: curbs::RoadRefs,
}

/// The road surface fitted to the cells `road` (`surface.*` params; the profile's strip is
/// the seed strip), `None` where the fit has too few cells or no solution.
fn fit_surface(
    centres: &[[f32; 2]],
    stats: &[CellStats],
    road: &[bool],
    seeds: &[bool],
    grid_yaw: f32,
    p: &LabelParams,
) -> Option<Surface> {
    let sp = &p.surface;
    let profile = (sp.profile_m > 0.0).then_some(surface::Profile {
        step_m: sp.profile_m,
        strip_m: p.road.seed_lateral_m,
        lateral_m: sp.lateral_m,
    });
    surface::fit(
        centres,
        stats,
        road,
        seeds,
        sp.fit_above_m,
        sp.iterations,
        profile,
        grid_yaw,
    )
}

impl RoadCells {
    /// Grow the road (reusing this value's buffers). `intensity` is the scan's intensity
    /// channel when the intensity cues are used for it.
    pub fn compute(
        &mut self,
        lev: &Levelled,
        cand: &Candidates,
        gc: &GroundCells,
        intensity: Option<&[f32]>,
        g: &Grids,
        p: &LabelParams,
    ) {
        let (stats, ground) = (&gc.stats, &gc.ground);
        // The road's growth and surface take each cell where its ground was seen
        // (`CellStats::ground_xy`): on a sparse sensor's metres-long cells the centre
        // lies up to a metre from the ring that crossed the cell, which on a 2 % cross slope
        // or a crown is 2 cm of height, more than the second growth's tolerance (simulated
        // tuning seeds: pooled road F1 90.7 -> 91.1, highway 97.4 -> 98.4). The seed strip
        // and the curbs keep the centres (with ground positions there too, a tilted copy of
        // a SemanticKITTI scan agreed with the original on only 97.9 % of its labels).
        let at: Vec<[f32; 2]> = stats
            .iter()
            .zip(&g.centres)
            .map(|(st, &c)| st.ground_xy(c))
            .collect();
        let centres = &at[..];
        self.seeds = seeds::seed_cells(&g.fine, &g.centres, stats, ground, p, lev.yaw);
        let strip = LaneStrip::new(centres, lev.yaw, p.road.seed_lateral_m);
        let refs = curbs::RoadRefs {
            brightness: intensity.and_then(|it| seed_intensity(lev, cand, gc, &self.seeds, it, p)),
            smoothness: seed_smoothness(gc, &self.seeds, &strip, p, intensity.is_none()),
        };
        self.refs = refs;
        let (half, reach) = (p.road.seed_core_m, p.road.track_reach_m);
        let track = Track::new(&g.fine, centres, lev.yaw, half, reach);
        let grow = |surface: Option<&Surface>, raised: Option<&[bool]>, road: &mut Vec<bool>| {
            curbs::grow_road(
                &g.fine,
                centres,
                stats,
                ground,
                &self.seeds,
                p,
                refs,
                surface,
                raised,
                &track,
                road,
            )
        };
        let mut road = std::mem::take(&mut self.road);
        grow(None, None, &mut road);
        let with_raised = intensity.is_none() || p.raised.with_intensity;
        self.raised = (p.raised.radius_m > 0.0 && with_raised).then(|| {
            let mut r = Vec::new();
            curbs::raised_cells(&g.fine, stats, ground, &p.roughness, &p.raised, &mut r);
            r
        });
        let fit = |road: &[bool]| fit_surface(centres, stats, road, &self.seeds, lev.yaw, p);
        self.surface = (p.surface.above_m > 0.0).then(|| fit(&road)).flatten();
        if let Some(sf) = &self.surface {
            let first = (p.surface.refits > 0).then(|| road.clone());
            let raised = self.raised.as_deref();
            grow(Some(sf), raised, &mut road);
            if let Some(first) = first {
                let regrow = |s: &Surface, road: &mut Vec<bool>| {
                    grow(Some(s), raised, road);
                };
                let refits = p.surface.refits;
                if let Some(s) = lane_refit::refit(&strip, first, &mut road, refits, fit, regrow) {
                    self.surface = Some(s);
                }
            }
        }
        self.road = road;
        curbs::curb_cells(
            &g.fine,
            &g.centres,
            stats,
            ground,
            &self.road,
            &p.curbs,
            &mut self.curb,
        );
        self.road_heights(gc, g, centres);
        self.surface_slopes(&g.fine, centres);
    }

    /// [`Self::slope`] of every road cell, where there is a surface; `at` is where each
    /// cell's ground was seen. A cell shorter radially than [`SLOPE_CELL_M`] takes none.
    fn surface_slopes(&mut self, grid: &FineGrid, at: &[[f32; 2]]) {
        let Some(sf) = &self.surface else {
            return;
        };
        self.slope.resize(at.len(), [0.0; 4]);
        let ns = grid.sectors as usize;
        for (c, (s, &road)) in self.slope.iter_mut().zip(&self.road).enumerate() {
            if road {
                let [x, y] = at[c];
                *s = if grid.cell_size(c / ns) < SLOPE_CELL_M {
                    [x, y, 0.0, 0.0]
                } else {
                    let h = sf.height(x, y);
                    [x, y, sf.height(x + 1.0, y) - h, sf.height(x, y + 1.0) - h]
                };
            }
        }
    }

    /// The road's height for a point at `at` (grid frame) of ground cell `c`, metres (NaN
    /// where `c` has none, [`Self::road_h`]), with a surface carried along it to the point:
    /// - a road cell's height moved by the surface's slope from where its ground was seen
    ///   ([`Self::slope`]; a far cell is metres long, and a window's scans put their rings at
    ///   different ranges in it: on a grade its points lie at heights along it);
    /// - a cell beside the road takes its road neighbour's height moved along the surface
    ///   from where that neighbour's ground was seen to the point: the road's cross slope
    ///   (its camber falling to the gutter) goes on under the road's edge, which crosses the
    ///   cell, while a sidewalk flush with the gutter does not fall with it.
    #[inline]
    pub fn road_height_at(&self, c: usize, at: [f32; 2]) -> f32 {
        let h = self.road_h[c];
        let Some(sf) = self.surface.as_ref().filter(|_| !h.is_nan()) else {
            return h;
        };
        if self.road[c] {
            let [x, y, dx, dy] = self.slope[c];
            return h + (at[0] - x) * dx + (at[1] - y) * dy;
        }
        self.edge_base[c] + sf.height(at[0], at[1])
    }

    /// Whether cell `c` is raised above nearby smooth ground (false with the test off).
    pub fn is_raised(&self, c: usize) -> bool {
        self.raised.as_ref().is_some_and(|r| r[c])
    }

    /// Whether ground cell `c` is brighter than the seed road by more than the road growth's
    /// intensity bound (another surface: terrain, paving); false without intensity.
    pub fn brighter_than_road(&self, gc: &GroundCells, c: usize, p: &LabelParams) -> bool {
        let st = &gc.stats[c];
        (self.refs.brightness)
            .is_some_and(|b| b.cell_brighter(b.median, st, p.roughness.max_intensity_sigma))
    }

    /// Whether ground cell `c`'s heights scatter more than the seed road's allow (grass,
    /// soil); false when the smoothness test is off or has no reference.
    pub fn rougher_than_road(
        &self,
        gc: &GroundCells,
        c: usize,
        g: &Grids,
        p: &LabelParams,
    ) -> bool {
        self.refs
            .smoothness
            .is_some_and(|s| s.rougher(&gc.stats, &gc.ground, &g.fine, c, &p.roughness))
    }

    /// Road height seen from each cell: its own (road cells) or its lowest road neighbour's,
    /// and with a surface the latter's [`Self::edge_base`] (`at`: where each cell's ground
    /// was seen).
    fn road_heights(&mut self, gc: &GroundCells, g: &Grids, at: &[[f32; 2]]) {
        let n = g.fine.n_cells();
        self.road_h.clear();
        self.road_h.resize(n, f32::NAN);
        self.edge_base.clear();
        self.edge_base.resize(n, f32::NAN);
        let mut nb = [0usize; 8];
        for c in 0..n {
            if !gc.ground[c] {
                continue;
            }
            if self.road[c] {
                self.road_h[c] = gc.stats[c].mean_z;
                continue;
            }
            let k = region_grow::neighbours(&g.fine, c, &mut nb);
            let lowest = nb[..k]
                .iter()
                .copied()
                .filter(|&m| self.road[m])
                .min_by(|&a, &b| gc.stats[a].mean_z.total_cmp(&gc.stats[b].mean_z));
            if let Some(m) = lowest {
                let h = gc.stats[m].mean_z;
                self.road_h[c] = h;
                if let Some(sf) = &self.surface {
                    self.edge_base[c] = h - sf.height(at[m][0], at[m][1]);
                }
            }
        }
    }
}

/// The seed road's smoothness (None when the smoothness test is off); where the road has
/// no intensity cue (`no_intensity`), with the neighbourhood's test beyond the seeds' range
/// ([`Smoothness::rougher`]): then the height's scatter alone bounds the road against a
/// short lawn at its level. The test needs the road's scatter to fall with range, judged on
/// the ground cells of the vehicle's lane strip (`strip`) at every range: a sparse sensor's
/// seeds lie on one or two rings, at one range; where the strip leaves the road for rougher
/// ground far out, its far half scatters more and the test stays off.
fn seed_smoothness(
    gc: &GroundCells,
    seeds: &[bool],
    strip: &LaneStrip,
    p: &LabelParams,
    no_intensity: bool,
) -> Option<Smoothness> {
    let r = &p.roughness;
    if r.max_std_sigma <= 0.0 {
        return None;
    }
    let seed_cells = gc.stats.iter().zip(seeds).filter(|(_, &s)| s);
    let s = Smoothness::from_seeds(seed_cells.map(|(st, _)| st))?;
    if !no_intensity || r.pooled_min_std_m <= 0.0 {
        return Some(s);
    }
    let mut lane: Vec<(f32, f32)> = (0..gc.stats.len())
        .filter(|&c| strip.contains(c) && gc.ground[c])
        .map(|c| &gc.stats[c])
        .filter(|st| st.n_ground >= smoothness::MIN_POINTS)
        .map(|st| (st.res_z, st.mean_r))
        .collect();
    let pooled = smoothness::falls_with_range(&mut lane);
    Some(Smoothness { pooled, ..s })
}

/// The seed road's intensity: its ground points' intensities and its cells' means.
fn seed_intensity(
    lev: &Levelled,
    cand: &Candidates,
    gc: &GroundCells,
    seeds: &[bool],
    it: &[f32],
    p: &LabelParams,
) -> Option<Brightness> {
    let mut v: Vec<f32> = lev
        .cell
        .iter()
        .zip(&cand.cand)
        .zip(lev.z.iter().zip(it))
        .filter(|&((&c, &is_cand), (&z, _))| {
            c != u32::MAX
                && is_cand
                && seeds[c as usize]
                && z - gc.stats[c as usize].min_z <= p.grow.point_above_m
        })
        .map(|(_, (_, &i))| i)
        .collect();
    let mut cells: Vec<f32> = (0..seeds.len())
        .filter(|&c| seeds[c] && gc.stats[c].n_ground > 0)
        .map(|c| gc.stats[c].mean_i)
        .collect();
    Brightness::from_seeds(&mut v, &mut cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the labeller's grid: road cell `m` at (10, 0.2) and its neighbour along the ring `c`
    /// (one sector to the left), every ground cell's height on the plane surface
    /// `z = gx x + gy y` (yaw 0, scale 1), each cell's ground seen at its centre; `m` the only
    /// road cell. The road heights as `compute` sets them (`road_heights`), `m` and `c`.
    fn beside(gx: f64, gy: f64, surface: bool) -> (RoadCells, usize, usize) {
        let g = Grids::new(&LabelParams::default());
        let sf = Surface::quadratic([0.0, gx, gy, 0.0, 0.0, 0.0], 1.0);
        let m = g.fine.cell_at(10.0, 0.2) as usize;
        let ns = g.fine.sectors as usize;
        let c = m - m % ns + (m % ns + 1) % ns;
        let n = g.fine.n_cells();
        let gc = GroundCells {
            stats: (0..n)
                .map(|k| {
                    let [x, y] = g.centres[k];
                    CellStats::level(sf.height(x, y), 10, 0.003)
                })
                .collect(),
            ground: vec![true; n],
        };
        let mut rc = RoadCells {
            road: (0..n).map(|k| k == m).collect(),
            surface: surface.then_some(sf),
            ..Default::default()
        };
        rc.road_heights(&gc, &g, &g.centres);
        rc.surface_slopes(&g.fine, &g.centres);
        (rc, m, c)
    }

    #[test]
    fn a_point_beside_the_road_is_judged_against_the_road_surface_carried_to_it() {
        // A 4 % grade: a point of the cell beside the road 1 m ahead of where the road cell's
        // ground was seen lies on the road 4 cm above that cell (which the flat rule took: the
        // point stood 4 cm above it, beyond `road.point_above_m`).
        let (rc, m, c) = beside(0.04, 0.0, true);
        let [xm, ym, _, _] = rc.slope[m];
        assert_eq!(
            rc.road_h[c], rc.road_h[m],
            "the road cell is the neighbour's"
        );
        let got = rc.road_height_at(c, [xm + 1.0, ym + 0.2]);
        assert!((got - (rc.road_h[m] + 0.04)).abs() < 1e-4, "{got}");
        // A camber falling 3 % away from the road cell: 1 m beyond where its ground was seen
        // the road lies 3 cm lower, and a point flush with the road cell stands 3 cm above it.
        let (rc, m, c) = beside(0.0, -0.03, true);
        let [xm, ym, _, _] = rc.slope[m];
        let got = rc.road_height_at(c, [xm, ym + 1.0]);
        assert!((got - (rc.road_h[m] - 0.03)).abs() < 1e-4, "{got}");
        // Without a surface the flat height of the road neighbour, as before; a cell with no
        // road neighbour has none.
        let (rc, m, c) = beside(0.04, 0.0, false);
        assert_eq!(rc.road_height_at(c, [11.0, 0.4]), rc.road_h[m]);
        let far = (0..rc.road.len()).find(|&k| k != m && k != c && rc.road_h[k].is_nan());
        assert!(far.is_some_and(|k| rc.road_height_at(k, [30.0, 0.0]).is_nan()));
    }
}
