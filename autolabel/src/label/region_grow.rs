//! Region growing of the ground over the fine polar grid.
//!
//! Growth starts from confident ground cells near the vehicle and crosses to a neighbouring
//! cell (8-neighbourhood, sectors wrap around) when the cells' ground heights differ by at
//! most `max_step_m + max_slope * distance`. Empty cells (occlusion shadows) are crossed up to
//! `max_gap_cells` in a row, carrying the last ground height, and far out, where the rings lie
//! farther apart than the largest cell, up to `gap_rings` ring gaps. Flat tops not connected
//! to the vehicle's ground by small steps (car roofs, tables, wall tops) are therefore not
//! ground, and ground that a bin's gate rejected is recovered when it connects.

use super::params::GrowParams;
use super::roughness::CellStats;
use super::zones::FineGrid;
use std::collections::VecDeque;

/// The eight neighbours of cell `c` (sector index wraps around; radial does not).
#[inline]
pub fn neighbours(grid: &FineGrid, c: usize, out: &mut [usize; 8]) -> usize {
    let ns = grid.sectors as usize;
    let nr = grid.radial();
    let (ri, s) = (c / ns, c % ns);
    // The sectors on each side, wrapped without a division per neighbour.
    let left = if s == 0 { ns - 1 } else { s - 1 };
    let right = if s + 1 == ns { 0 } else { s + 1 };
    // Ring inside (left, same, right), own ring (left, right), ring outside (left, same,
    // right); the rings past the grid's first and last are left out.
    let mut k = 0;
    if ri > 0 {
        let b = (ri - 1) * ns;
        out[..3].copy_from_slice(&[b + left, b + s, b + right]);
        k = 3;
    }
    let b = ri * ns;
    out[k] = b + left;
    out[k + 1] = b + right;
    k += 2;
    if ri + 1 < nr {
        let b = (ri + 1) * ns;
        out[k..k + 3].copy_from_slice(&[b + left, b + s, b + right]);
        k += 3;
    }
    k
}

/// Horizontal distance between the centres of two cells, metres.
#[inline]
pub fn centre_distance(centres: &[[f32; 2]], a: usize, b: usize) -> f32 {
    let (p, q) = (centres[a], centres[b]);
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
}

/// Grow the ground; `ground[c]` is set for every reached cell that holds ground points.
/// Returns the number of seed cells.
pub fn grow_ground(
    grid: &FineGrid,
    centres: &[[f32; 2]],
    stats: &[CellStats],
    p: &GrowParams,
    ground: &mut Vec<bool>,
) -> usize {
    let n = grid.n_cells();
    ground.clear();
    ground.resize(n, false);
    // Best (fewest) gaps with which an empty cell was entered; u8::MAX = never.
    let mut gap_seen = vec![u8::MAX; n];
    let mut queue: VecDeque<(u32, u32, u8)> = VecDeque::new();
    let ns = grid.sectors as usize;
    let mut seeds = 0;
    // Seeds within `seed_range_m`, farther (up to `seed_max_range_m`) while they hold fewer
    // than `min_seed_points` ground points: a sparse sensor's first ring may meet the road
    // beyond the near range (a VLP-16 2 m up: 7.5 m).
    let mut seed_points = 0u32;
    for ri in 0..grid.radial() {
        let r = grid.edges[ri];
        if r > p.seed_max_range_m || (r > p.seed_range_m && seed_points >= p.min_seed_points) {
            break;
        }
        for s in 0..ns {
            let c = ri * ns + s;
            let st = &stats[c];
            if st.n_ground > 0 && st.mean_z.abs() <= p.seed_height_m {
                ground[c] = true;
                queue.push_back((c as u32, c as u32, 0));
                seeds += 1;
                seed_points += st.n_ground;
            }
        }
    }
    let mut nb = [0usize; 8];
    // Far rings lie several cells apart where the cells stop growing with the ring spacing
    // (`zones.max_cell_m`): an empty run is crossed there up to `gap_rings` ring gaps long.
    let allow = grid.gap_cells(p.max_gap_cells, p.gap_rings);
    while let Some((c, rf, gaps)) = queue.pop_front() {
        let (c, rf) = (c as usize, rf as usize);
        let ref_h = stats[rf].mean_z;
        let k = neighbours(grid, c, &mut nb);
        for &m in &nb[..k] {
            if ground[m] {
                continue;
            }
            let st = &stats[m];
            if st.n_ground > 0 {
                let d = centre_distance(centres, rf, m);
                if (st.mean_z - ref_h).abs() <= p.max_step_m + p.max_slope * d {
                    ground[m] = true;
                    queue.push_back((m as u32, m as u32, 0));
                }
            } else if st.n_all == 0 && gaps < allow[m / ns] && gaps + 1 < gap_seen[m] {
                gap_seen[m] = gaps + 1;
                queue.push_back((m as u32, rf as u32, gaps + 1));
            }
        }
    }
    seeds
}

#[cfg(test)]
mod tests {
    use super::super::params::LabelParams;
    use super::*;

    fn flat_stats(grid: &FineGrid) -> Vec<CellStats> {
        (0..grid.n_cells())
            .map(|_| CellStats::level(0.0, 5, 0.01))
            .collect()
    }

    fn centres(grid: &FineGrid) -> Vec<[f32; 2]> {
        (0..grid.n_cells())
            .map(|c| grid.centre_xy(c))
            .map(|(x, y)| [x, y])
            .collect()
    }

    #[test]
    fn roof_is_not_ground_but_slope_is() {
        let p = LabelParams::default();
        let grid = FineGrid::new(&p);
        let cen = centres(&grid);
        let mut st = flat_stats(&grid);
        // A 10 % ramp going up with range in sectors 100..140, and a car roof (1.5 m) 12 m ahead.
        let ns = grid.sectors as usize;
        for c in 0..grid.n_cells() {
            let (ri, s) = (c / ns, c % ns);
            let r = grid.centre_range(ri);
            if (100..140).contains(&s) && r > 10.0 {
                st[c].mean_z = 0.1 * (r - 10.0);
            }
            let (x, y) = (cen[c][0], cen[c][1]);
            if (11.0..15.0).contains(&x) && y.abs() < 0.9 {
                st[c].mean_z = 1.5;
            }
        }
        let mut g = Vec::new();
        grow_ground(&grid, &cen, &st, &p.grow, &mut g);
        let roof = grid.cell(13.0, 0.0) as usize;
        assert!(!g[roof], "roof grown");
        let ramp_far = grid.cell(40.0, 120.5f32.to_radians()) as usize;
        assert!(st[ramp_far].mean_z > 2.9);
        assert!(g[ramp_far], "ramp not grown");
    }

    #[test]
    fn far_rings_a_ring_gap_apart_are_crossed() {
        // Flat ground seen only on rings far out (the VLP-32C preset, out to 200 m): from the
        // first radial cell whose ring gap (`FineGrid::ring_gap_m`, r^2 / h * ring spacing)
        // spans at least 5 cells, one cell in every 5 holds ground and the 4 between are
        // empty: a run longer than `max_gap_cells` (3) and shorter than a ring gap.
        let p = super::super::presets::preset("vlp-32c").unwrap();
        let grid = FineGrid::new(&p);
        let cen = centres(&grid);
        let ns = grid.sectors as usize;
        let gap_cells = |ri: usize| grid.ring_gap_m[ri] / grid.cell_size(ri);
        let first = (0..grid.radial()).find(|&ri| gap_cells(ri) >= 5.0).unwrap();
        let run = 4;
        let far = first + 2 * (run + 1);
        assert!(
            far < grid.radial(),
            "grid ends at {} m",
            grid.edges[grid.radial()]
        );
        let mut st = flat_stats(&grid);
        for c in 0..grid.n_cells() {
            let ri = c / ns;
            if ri >= first && (ri - first) % (run + 1) != 0 {
                st[c] = CellStats::default();
            }
        }
        let far_ring = far * ns + 7;
        assert!(st[far_ring].n_ground > 0);
        let mut g = Vec::new();
        grow_ground(&grid, &cen, &st, &p.grow, &mut g);
        assert!(
            g[far_ring],
            "a ring beyond empty runs of {run} cells not reached"
        );
        let cells_only = GrowParams {
            gap_rings: 0.0,
            ..p.grow.clone()
        };
        grow_ground(&grid, &cen, &st, &cells_only, &mut g);
        assert!(!g[far_ring], "reached without the ring gap");
    }

    #[test]
    fn neighbour_queries_match_brute_force() {
        // The growth's neighbour query (8-neighbourhood of the polar grid) against a brute
        // force search over every cell centre: each cell whose centre lies within the
        // smaller of this cell's radial size and arc width is a grid neighbour, and no grid
        // neighbour lies farther than the cells' diagonal allows.
        let p = LabelParams::default();
        let grid = FineGrid::new(&p);
        let cen = centres(&grid);
        let ns = grid.sectors as usize;
        let dtheta = std::f32::consts::TAU / ns as f32;
        let mut nb = [0usize; 8];
        let mut checked = 0;
        for c in (0..grid.n_cells()).step_by(97) {
            let ri = c / ns;
            let k = neighbours(&grid, c, &mut nb);
            let found = &nb[..k];
            let r = grid.centre_range(ri);
            let radial = grid
                .cell_size(ri)
                .min(if ri > 0 {
                    grid.cell_size(ri - 1)
                } else {
                    f32::INFINITY
                })
                .min(if ri + 1 < grid.radial() {
                    grid.cell_size(ri + 1)
                } else {
                    f32::INFINITY
                });
            let near = radial.min((r - grid.cell_size(ri)) * dtheta) * 0.999;
            for m in 0..grid.n_cells() {
                if m == c {
                    continue;
                }
                let d = centre_distance(&cen, c, m);
                if d < near {
                    assert!(
                        found.contains(&m),
                        "cell {m} at {d} m of {c} not a neighbour"
                    );
                }
            }
            let (r_lo, r_hi) = (
                grid.edges[ri.saturating_sub(1)],
                grid.edges[(ri + 2).min(grid.radial())],
            );
            let far = (r_hi - r_lo) + 2.0 * r_hi * dtheta;
            for &m in found {
                let d = centre_distance(&cen, c, m);
                assert!(d <= far, "neighbour {m} at {d} m of {c} (bound {far})");
            }
            checked += 1;
        }
        assert!(checked > 100);
    }

    #[test]
    fn neighbours_wrap_sectors() {
        let p = LabelParams::default();
        let grid = FineGrid::new(&p);
        let ns = grid.sectors as usize;
        let mut nb = [0; 8];
        let k = neighbours(&grid, 0, &mut nb);
        assert_eq!(k, 5);
        assert!(nb[..k].contains(&(ns - 1)));
        assert!(nb[..k].contains(&(ns + ns - 1)));
    }
}
