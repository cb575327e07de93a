//! The lowest points of walls seen by sparse rings: where a sensor's rings meet the ground
//! far apart, a ring that meets a wall (a facade, a fence) but not its foot gives a cell its
//! lowest points, and the ground growth, which follows the ring along the wall in small
//! steps, takes them for ground. Such a point has the next ring's return right above it:
//! within `walls.radius_m` horizontally, higher by at least `walls.min_rise_m` and by at most
//! `walls.gap_factor` ring gaps (`range * ring spacing`, the spacing where the rings meet the
//! ground at that range: [`FineGrid::ring_spacing_rad`]). A point on the ground has nothing
//! there: the foliage over a sidewalk lies higher above it than one ring gap, and on flat
//! ground two returns at one spot differ by noise. Only cells holding an obstacle are
//! looked at, and only beyond the range where one ring gap reaches `walls.min_gap_m` (nearer,
//! the gap is the size of noise and kerbs).

use super::candidates::Candidates;
use super::params::{LabelParams, WallParams};
use super::preprocess::Levelled;
use super::roughness::CellStats;
use super::zones::FineGrid;

/// Scratch of [`wall_feet`], kept between scans.
#[derive(Debug, Default)]
pub struct Scratch {
    /// Per cell from the first looked-at ring: whether it is looked at.
    look: Vec<bool>,
    /// Per cell from the first looked-at ring (and one past the last): where its run of
    /// `low` starts.
    starts: Vec<u32>,
    /// The low points: (cell from the first looked-at ring, x, point), sorted by cell and
    /// x, so that a return above is looked for only among low points within `radius_m` in x.
    low: Vec<(u32, f32, u32)>,
    /// The points of looked-at cells.
    members: Vec<u32>,
}

/// Mark (`out[i]`) the points of ground cells that would be ground but are the lowest
/// points of a wall (the ring gaps from [`FineGrid::ring_spacing_rad`]).
#[allow(clippy::too_many_arguments)]
pub fn wall_feet(
    lev: &Levelled,
    cand: &Candidates,
    stats: &[CellStats],
    ground: &[bool],
    grid: &FineGrid,
    p: &LabelParams,
    sc: &mut Scratch,
    out: &mut Vec<bool>,
) {
    let w = &p.walls;
    out.clear();
    out.resize(lev.cell.len(), false);
    if w.gap_factor <= 0.0 {
        return;
    }
    // One ring gap at range `r` in radial cell `ri`, times `gap_factor`.
    let gap = |ri: usize, r: f32| w.gap_factor * r * grid.ring_spacing_rad[ri];
    let ns = grid.sectors as usize;
    // Nearer, a ring gap is below min_gap_m: the cells from ring `first` on.
    let first = (0..grid.radial()).find(|&ri| gap(ri, grid.edges[ri + 1]) >= w.min_gap_m);
    let Some(first) = first else {
        return;
    };
    let base = first * ns;
    // Cells to look at: ground, holding an obstacle, where a ring gap reaches min_gap_m.
    sc.look.clear();
    sc.look.extend((base..grid.n_cells()).map(|c| {
        let (s, ri) = (&stats[c], c / ns);
        let reaches = gap(ri, grid.edges[ri + 1]) >= w.min_gap_m;
        reaches && ground[c] && s.max_all - s.min_z > p.grow.obstacle_height_m
    }));
    // Their points, and among them those that would be ground (within the obstacle band of
    // the cell's ground), sorted per cell by x.
    let band = p.grow.obstacle_point_above_m;
    sc.low.clear();
    sc.members.clear();
    for (i, (&c, &r)) in lev.cell.iter().zip(&lev.r).enumerate() {
        let c = c as usize;
        if c < base || c >= grid.n_cells() || !sc.look[c - base] {
            continue;
        }
        if gap(c / ns, r) < w.min_gap_m {
            continue;
        }
        sc.members.push(i as u32);
        if cand.cand[i] && lev.z[i] - stats[c].min_z <= band {
            sc.low.push(((c - base) as u32, lev.x[i], i as u32));
        }
    }
    sc.low
        .sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    // Each cell's run of `low` starts where the cells before it end.
    sc.starts.clear();
    sc.starts.resize(sc.look.len() + 1, 0);
    for e in &sc.low {
        sc.starts[e.0 as usize + 1] += 1;
    }
    for c in 0..sc.look.len() {
        sc.starts[c + 1] += sc.starts[c];
    }
    mark_feet(lev, sc, base, &gap, ns, w, out);
}

/// Mark every low point of `sc` that has a return of its cell right above it: every point
/// of the cell is tested against the cell's low points within `radius_m` in x (the cell's
/// run of `low`, found by bisection). `gap(ri, r)` is the ring gap times `gap_factor`.
fn mark_feet(
    lev: &Levelled,
    sc: &Scratch,
    base: usize,
    gap: &impl Fn(usize, f32) -> f32,
    ns: usize,
    w: &WallParams,
    out: &mut [bool],
) {
    let (rad, r2) = (w.radius_m, w.radius_m * w.radius_m);
    for &j in &sc.members {
        let j = j as usize;
        let (xj, yj, zj) = (lev.x[j], lev.y[j], lev.z[j]);
        let c = lev.cell[j] as usize - base;
        let run = &sc.low[sc.starts[c] as usize..sc.starts[c + 1] as usize];
        let from = run.partition_point(|e| e.1 < xj - rad);
        for &(_, xk, i) in run[from..].iter().take_while(|e| e.1 <= xj + rad) {
            let k = i as usize;
            let rise = zj - lev.z[k];
            let (dx, dy) = (xj - xk, yj - lev.y[k]);
            let top = gap(lev.cell[k] as usize / ns, lev.r[k]);
            if rise >= w.min_rise_m && rise <= top && dx * dx + dy * dy <= r2 {
                out[k] = true;
            }
        }
    }
}
