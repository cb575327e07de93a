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
use super::params::LabelParams;
use super::preprocess::Levelled;
use super::roughness::CellStats;
use super::zones::FineGrid;

/// `head` of a cell not looked at.
const SKIP: u32 = u32::MAX;
/// `head` of a looked-at cell without low points yet, and the end of a cell's list.
const END: u32 = u32::MAX - 1;

/// Scratch of [`wall_feet`], kept between scans.
#[derive(Debug, Default)]
pub struct Scratch {
    /// Per cell from the first looked-at ring: its first entry in `low` (or [`SKIP`],
    /// [`END`]).
    head: Vec<u32>,
    /// The low points: the point and the cell's next entry ([`END`]: none).
    low: Vec<(u32, u32)>,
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
    sc.head.clear();
    sc.head.extend((base..grid.n_cells()).map(|c| {
        let (s, ri) = (&stats[c], c / ns);
        let reaches = gap(ri, grid.edges[ri + 1]) >= w.min_gap_m;
        if reaches && ground[c] && s.max_all - s.min_z > p.grow.obstacle_height_m {
            END
        } else {
            SKIP
        }
    }));
    // Their points, and among them those that would be ground (within the obstacle band of
    // the cell's ground) linked per cell.
    let band = p.grow.obstacle_point_above_m;
    sc.low.clear();
    sc.members.clear();
    for (i, (&c, &r)) in lev.cell.iter().zip(&lev.r).enumerate() {
        let c = c as usize;
        if c < base || c >= grid.n_cells() || sc.head[c - base] == SKIP {
            continue;
        }
        if gap(c / ns, r) < w.min_gap_m {
            continue;
        }
        sc.members.push(i as u32);
        if cand.cand[i] && lev.z[i] - stats[c].min_z <= band {
            let h = &mut sc.head[c - base];
            sc.low.push((i as u32, *h));
            *h = (sc.low.len() - 1) as u32;
        }
    }
    // Every point of such a cell is tested as the return above each of its low points.
    let r2 = w.radius_m * w.radius_m;
    for &j in &sc.members {
        let j = j as usize;
        let (xj, yj, zj) = (lev.x[j], lev.y[j], lev.z[j]);
        let mut e = sc.head[lev.cell[j] as usize - base];
        while e < END {
            let (i, nx) = sc.low[e as usize];
            let k = i as usize;
            let rise = zj - lev.z[k];
            let (dx, dy) = (xj - lev.x[k], yj - lev.y[k]);
            let top = gap(lev.cell[k] as usize / ns, lev.r[k]);
            if rise >= w.min_rise_m && rise <= top && dx * dx + dy * dy <= r2 {
                out[k] = true;
            }
            e = nx;
        }
    }
}
