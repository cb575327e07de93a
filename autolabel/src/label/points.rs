//! Stage 5, per-point labels: ground near its cell's ground height (not a wall's lowest
//! points, [`super::walls`]); road when within
//! `road.point_above_m` of the road height of its cell (moved along the road surface's slope
//! to the point, in cells at least 0.5 m long) or of a road neighbour (carried along the
//! surface from where the neighbour's ground was seen to the point); smooth far ground
//! the road did not reach (beyond `road.confident_range_m`) and not brighter than the road
//! unknown, other ground otherwise.

use super::candidates::Candidates;
use super::curbs;
use super::grids::{Grids, ToVehicle};
use super::ground::GroundCells;
use super::ground_slope;
use super::params::LabelParams;
use super::preprocess::Levelled;
use super::region_grow::neighbours;
use super::road::RoadCells;
use super::roughness::CellStats;
use super::zones::FineGrid;
use crate::classes::{NOT_GROUND, OTHER_GROUND, ROAD, UNKNOWN};

/// Counts of the labels of one scan.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Points labelled road (40).
    pub road: usize,
    /// Points labelled other ground (49).
    pub other_ground: usize,
    /// Points labelled not ground (99).
    pub not_ground: usize,
    /// Points labelled unknown (0).
    pub unknown: usize,
}

impl Counts {
    /// Count `labels`.
    pub fn of(labels: &[u16]) -> Self {
        let mut c = Self::default();
        for &l in labels {
            match l {
                ROAD => c.road += 1,
                OTHER_GROUND => c.other_ground += 1,
                NOT_GROUND => c.not_ground += 1,
                _ => c.unknown += 1,
            }
        }
        c
    }
}

/// One SemanticKITTI class id per point, input order.
pub fn assign(
    lev: &Levelled,
    cand: &Candidates,
    gc: &GroundCells,
    rc: &RoadCells,
    walls: &[bool],
    g: &Grids,
    p: &LabelParams,
) -> Vec<u16> {
    let (stats, ground) = (&gc.stats, &gc.ground);
    // Far ground the road did not reach, yet smooth, not raised, not a curb and not brighter
    // than the road: at that range the growth (sparse rings, shadows, a surface fitted
    // nearer) is no evidence that it is not road, so it is unknown rather than other ground
    // (the trainer ignores unknown points; other ground would teach the far road as not
    // road). Brighter ground is another surface at any range, and so is ground farther than
    // `road.unknown_beyond_m` beyond where the road reached in its direction (terrain beside
    // the road, not the road's continuation).
    let far2 = p.road.confident_range_m * p.road.confident_range_m;
    let reach = road_reach(rc, g);
    let ns = g.fine.sectors as usize;
    let unsure_cell = |c: usize| {
        let [x, y] = g.centres[c];
        x * x + y * y > far2
            && g.fine.centre_range(c / ns) <= reach[c % ns] + p.road.unknown_beyond_m
            && !rc.road[c]
            && !rc.curb[c]
            && !curbs::is_rough(&stats[c], &p.roughness)
            && !rc.is_raised(c)
            && !rc.brighter_than_road(gc, c, p)
            && !rc.rougher_than_road(gc, c, g, p)
    };
    // A point of a ground cell next to the road takes the road's height (the road's edge
    // crosses cells), but only within `road.edge_reach_m` of a road cell: a large far cell
    // is not road across its whole extent because its neighbour is.
    let reach_m = p.road.edge_reach_m;
    let near_road = |i: usize, c: usize| {
        if reach_m <= 0.0 {
            return true;
        }
        let mut nb = [0usize; 8];
        let k = neighbours(&g.fine, c, &mut nb);
        nb[..k]
            .iter()
            .any(|&m| rc.road[m] && distance_to_cell(&g.fine, c, m, lev.r[i], lev.az[i]) <= reach_m)
    };
    // Per cell, computed once at its first point: 0 not yet, 1 no, 2 yes.
    let mut unsure_memo = vec![0u8; g.fine.n_cells()];
    let mut unsure = |c: usize| {
        if unsure_memo[c] == 0 {
            unsure_memo[c] = 1 + unsure_cell(c) as u8;
        }
        unsure_memo[c] == 2
    };
    // On a hillside a large cell's points up the slope are allowed the slope's rise.
    let mut hill = ground_slope::UpSlope::new(stats, ground, &g.fine, &g.centres, p.grow.max_slope);
    let to_grid = ToVehicle::new(lev.yaw);
    let mut up_slope = |i: usize, c: usize| hill.rise(c, to_grid.to_grid(lev.x[i], lev.y[i]));
    // On a grade a large cell's points lie at heights along it, and beside the road the road's
    // cross slope goes on under its edge: a point is judged against the road's height carried
    // along the surface to it ([`RoadCells::road_height_at`]).
    let to_vehicle = ToVehicle::new(lev.yaw);
    let mut labels = vec![UNKNOWN; lev.cell.len()];
    let points = lev
        .cell
        .iter()
        .zip(cand.below.iter().zip(walls))
        .zip(cand.cand.iter().zip(&lev.z));
    for (i, (label, ((&c, (&below, &wall)), (&is_cand, &z)))) in
        labels.iter_mut().zip(points).enumerate()
    {
        if c == u32::MAX || below {
            continue;
        }
        let c = c as usize;
        let is_ground = is_cand && !wall && ground[c] && {
            let s = &stats[c];
            let (d, band) = (z - s.min_z, ground_band_m(s, p));
            d <= band || (!obstacle(s, p) && d <= band + up_slope(i, c))
        };
        *label = if !is_ground {
            NOT_GROUND
        } else if z - rc.road_height_at(c, to_vehicle.to_grid(lev.x[i], lev.y[i]))
            <= p.road.point_above_m
            && (rc.road[c] || near_road(i, c))
        {
            ROAD
        } else if unsure(c) {
            UNKNOWN
        } else {
            OTHER_GROUND
        };
    }
    labels
}

/// How far above a ground cell's lowest candidate its points are ground, metres: in a cell
/// that also holds something tall (a wall, a car's side, a trunk) only the points close to
/// its ground; in a rough cell with nothing tall (grass, gravel) a band widened by the cell's
/// own spread (its lowest point lies below the surface the rest forms).
fn ground_band_m(s: &CellStats, p: &LabelParams) -> f32 {
    if obstacle(s, p) {
        p.grow.obstacle_point_above_m
    } else if curbs::is_rough(s, &p.roughness) {
        p.grow.point_above_m + p.grow.rough_spread_factor * s.std_z
    } else {
        p.grow.point_above_m
    }
}

/// Whether a cell holds something tall (`grow.obstacle_height_m` above its ground).
fn obstacle(s: &CellStats, p: &LabelParams) -> bool {
    s.max_all - s.min_z > p.grow.obstacle_height_m
}

/// Horizontal distance from a point at range `r`, grid azimuth `az` in cell `c` to its
/// neighbour cell `m` (metres): past the ring edge they share radially, along the arc past the
/// sector edge they share, combined for a diagonal neighbour.
fn distance_to_cell(grid: &FineGrid, c: usize, m: usize, r: f32, az: f32) -> f32 {
    let ns = grid.sectors as usize;
    let (ri, s) = (c / ns, c % ns);
    let (rj, t) = (m / ns, m % ns);
    let dr = match rj.cmp(&ri) {
        std::cmp::Ordering::Less => r - grid.edges[ri],
        std::cmp::Ordering::Greater => grid.edges[ri + 1] - r,
        std::cmp::Ordering::Equal => 0.0,
    }
    .max(0.0);
    let da = if t == s {
        0.0
    } else {
        let w = std::f32::consts::TAU / ns as f32;
        let prev = if s == 0 { ns - 1 } else { s - 1 };
        let edge = if t == prev {
            s as f32 * w
        } else {
            (s + 1) as f32 * w
        };
        let a = az.rem_euclid(std::f32::consts::TAU);
        // The sector's own extent is at most `w`: clamp what float rounding puts past it.
        r * (a - edge).abs().min(w)
    };
    (dr * dr + da * da).sqrt()
}

/// Per fine sector the farthest range of a road cell in it or the two sectors on each side,
/// metres (0 where there is none).
fn road_reach(rc: &RoadCells, g: &Grids) -> Vec<f32> {
    let ns = g.fine.sectors as usize;
    let mut far = vec![0f32; ns];
    for (c, _) in rc.road.iter().enumerate().filter(|(_, &r)| r) {
        let r = g.fine.centre_range(c / ns);
        far[c % ns] = far[c % ns].max(r);
    }
    (0..ns)
        .map(|s| {
            (0..5)
                .map(|k| far[(s + ns + k - 2) % ns])
                .fold(0f32, f32::max)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_to_a_neighbour_cell_is_radial_arc_or_both() {
        let p = LabelParams::default();
        let grid = FineGrid::new(&p);
        let ns = grid.sectors as usize;
        let w = std::f32::consts::TAU / ns as f32;
        // A radial row well inside the grid, sector 10.
        let ri = grid.radial() / 2;
        let c = ri * ns + 10;
        let (lo, hi) = (grid.edges[ri], grid.edges[ri + 1]);
        let r = lo + 0.25 * (hi - lo);
        let az = (10.0 + 0.5) * w;
        // The inner neighbour: the distance past the inner ring edge.
        let d = distance_to_cell(&grid, c, (ri - 1) * ns + 10, r, az);
        assert!((d - (r - lo)).abs() < 1e-5, "{d}");
        // The outer neighbour: to the outer edge.
        let d = distance_to_cell(&grid, c, (ri + 1) * ns + 10, r, az);
        assert!((d - (hi - r)).abs() < 1e-4, "{d}");
        // The next sector: half a sector of arc at range r.
        let d = distance_to_cell(&grid, c, ri * ns + 11, r, az);
        assert!((d - r * 0.5 * w).abs() < 1e-4, "{d}");
        // Diagonal: both, combined.
        let d = distance_to_cell(&grid, c, (ri - 1) * ns + 9, r, az);
        let want = ((r - lo).powi(2) + (r * 0.5 * w).powi(2)).sqrt();
        assert!((d - want).abs() < 1e-4, "{d} vs {want}");
        // Sector 0's previous sector wraps to the last one.
        let c0 = ri * ns;
        let d = distance_to_cell(&grid, c0, ri * ns + ns - 1, r, 0.25 * w);
        assert!((d - r * 0.25 * w).abs() < 1e-4, "{d}");
    }
}
