//! The seed cells of the road: smooth ground of the vehicle's own lane (within
//! `road.seed_range_m` ahead/behind and `road.seed_lateral_m` sideways, vehicle frame;
//! farther ahead and behind while the strip holds fewer than `road.min_seed_points`, and
//! farther on one side alone while that side holds no cell) that is
//! connected to the ground under the vehicle's own footprint (`road.seed_core_m` sideways)
//! without a climb that no road makes: a strip 2 m to each side reaches over the curb of a
//! narrow lane, and a sidewalk or verge taken as seed was road however well the growth
//! stopped at curbs (on the simulated tuning seeds, 100-104, with `seed_lateral_m = 2` and
//! no core, 13.1 % of the sidewalk points were labelled road, most within 6 m of the car; a
//! strip of 1 m alone cut that to 2.7 % but left a sparse sensor's strip a single ring).
//!
//! Tried and left out (simulated tuning seeds 100-102, 3-8 cm kerbs): a plane fitted to the
//! strip's core with the cells more than 2 cm off it dropped (real HDL-64E lanes are crowned
//! and pitched by several centimetres within the strip: SemanticKITTI road recall fell to
//! 80 %), and seeds grown from the core by bounded steps (no seeds at all on a VLP-16, whose
//! lowest ring meets the road beyond 6 m; sidewalk share unchanged).

use super::curbs::is_rough;
use super::grids::ToVehicle;
use super::params::LabelParams;
use super::region_grow::{centre_distance, neighbours};
use super::roughness::CellStats;
use super::smoothness::Smoothness;
use super::zones::FineGrid;
use std::collections::VecDeque;

/// The seed cells. `grid_yaw` (radians) is the azimuth of the grid's origin in the vehicle
/// frame.
pub fn seed_cells(
    grid: &FineGrid,
    centres: &[[f32; 2]],
    stats: &[CellStats],
    ground: &[bool],
    p: &LabelParams,
    grid_yaw: f32,
) -> Vec<bool> {
    let (c, r) = (&p.road, &p.roughness);
    let to_vehicle = ToVehicle::new(grid_yaw);
    let vehicle = |cell: usize| to_vehicle.of(centres[cell]);
    // Ranges ahead (0) and behind (1) of the vehicle.
    let half = |cell: usize| (vehicle(cell).0 < 0.0) as usize;
    // A ground cell within the strip reaching `range_m` ahead and behind.
    let within = |cell: usize, range_m: [f32; 2]| {
        let (x, y) = vehicle(cell);
        ground[cell] && x.abs() <= range_m[half(cell)] && y.abs() <= c.seed_lateral_m
    };
    let strip = |range_m: [f32; 2]| -> Vec<bool> {
        (0..centres.len())
            .map(|cell| within(cell, range_m) && !is_rough(&stats[cell], r))
            .collect()
    };
    let core = |strip: Vec<bool>| {
        let half = core_halves(&strip, &vehicle, c.seed_core_m, c.seed_lateral_m);
        let in_core = |cell: usize| {
            let (x, y) = vehicle(cell);
            y.abs() <= half[(x < 0.0) as usize]
        };
        connected_to_core(grid, centres, stats, ground, strip, in_core, p)
    };
    // Farther (by half the range each time, up to `seed_max_range_m`) while the strip holds
    // fewer than `min_seed_points` ground points: a sparse sensor's first ring may meet the
    // road beyond the near range.
    let mut range_m = c.seed_range_m;
    let mut seeds = loop {
        let seeds = strip([range_m; 2]);
        let points: u32 = (0..seeds.len())
            .filter(|&cell| seeds[cell])
            .map(|cell| stats[cell].n_ground)
            .sum();
        if points >= c.min_seed_points || range_m >= c.seed_max_range_m {
            break seeds;
        }
        range_m = (range_m * 1.5).min(c.seed_max_range_m);
    };
    // A half of the strip holding fewer than half of `min_seed_points` ground points (none at
    // all, or a stray cell) reaches farther alone, by the same steps: a sparse or pitched
    // sensor's first ring may meet the road within the range on one side and beyond it on
    // the other (a VLP-16 pitched 3.3 degrees: about 5 m on one side, 6-8.5 m on the other;
    // a VLP-16 at the top of a steep descent: 10.4 m ahead), and seeds on one side only
    // leave the road beyond the vehicle's blind disc on the other unreached.
    let mut ranges = [range_m; 2];
    // The ground points a half of the strip holds within `range_m`, rough cells included
    // (rough ground seen there is no reason to reach farther).
    let seen = |h: usize, range_m: f32| -> u32 {
        (0..centres.len())
            .filter(|&cell| half(cell) == h && within(cell, [range_m; 2]))
            .map(|cell| stats[cell].n_ground)
            .sum()
    };
    for h in 0..2 {
        while ranges[h] < c.seed_max_range_m && 2 * seen(h, ranges[h]) < c.min_seed_points {
            ranges[h] = (ranges[h] * 1.5).min(c.seed_max_range_m);
            seeds = strip(ranges);
        }
    }
    core(seeds)
}

/// The core's half-width ahead of the vehicle and behind it, metres: `core_m`, or where
/// that half of the strip has no cell within it (the lane behind hidden by a following car,
/// about as wide as the vehicle), the nearest cells to the axis there: out to a quarter of
/// `core_m` beyond the nearest cell's offset, at most `lateral_m` (simulated tuning drives
/// of `scripts/accumulate_floors.py`, urban VLP-16: road recall 78.3 -> 80.2 %).
fn core_halves(
    strip: &[bool],
    vehicle: &impl Fn(usize) -> (f32, f32),
    core_m: f32,
    lateral_m: f32,
) -> [f32; 2] {
    let mut nearest = [f32::INFINITY; 2];
    for cell in (0..strip.len()).filter(|&c| strip[c]) {
        let (x, y) = vehicle(cell);
        let h = &mut nearest[(x < 0.0) as usize];
        *h = h.min(y.abs());
    }
    nearest.map(|d| {
        if d <= core_m {
            core_m
        } else {
            (d + 0.25 * core_m).min(lateral_m)
        }
    })
}

/// The cells of `strip` reached from its cells that `in_core` accepts, breadth first over
/// neighbouring strip cells, by the road growth's bound on heights: each reached cell
/// carries a reference height that follows the ground down at once (by at most
/// `curbs.min_step_m` a step) but up only at `road.max_rise`, and a neighbour joins when it
/// lies at most `road.rise_tol_m` above it (plus the rise over the cells' distance) and its
/// heights scatter no more than the core's allow ([`Smoothness`], when that test is on: a
/// grass verge flush with the lane). The strip's cells are taken along each ring from the
/// core's: no empty cell is crossed.
/// All of `strip` when `road.seed_core_m` is at least `road.seed_lateral_m`.
fn connected_to_core(
    grid: &FineGrid,
    centres: &[[f32; 2]],
    stats: &[CellStats],
    ground: &[bool],
    strip: Vec<bool>,
    in_core: impl Fn(usize) -> bool,
    p: &LabelParams,
) -> Vec<bool> {
    let c = &p.road;
    if c.seed_core_m >= c.seed_lateral_m {
        return strip;
    }
    let smooth = (p.roughness.max_std_sigma > 0.0)
        .then(|| {
            let core = (0..strip.len()).filter(|&cell| strip[cell] && in_core(cell));
            Smoothness::from_seeds(core.map(|cell| &stats[cell]))
        })
        .flatten();
    let rough =
        |b: usize| smooth.is_some_and(|sm| sm.rougher(stats, ground, grid, b, &p.roughness));
    let mut seeds = vec![false; strip.len()];
    let mut ref_h = vec![0f32; strip.len()];
    let mut queue = VecDeque::new();
    for cell in (0..strip.len()).filter(|&cell| strip[cell] && in_core(cell)) {
        seeds[cell] = true;
        ref_h[cell] = stats[cell].mean_z;
        queue.push_back(cell);
    }
    let mut nb = [0usize; 8];
    while let Some(a) = queue.pop_front() {
        let k = neighbours(grid, a, &mut nb);
        for &b in &nb[..k] {
            if seeds[b] || !strip[b] || rough(b) {
                continue;
            }
            let rise = c.max_rise * centre_distance(centres, a, b);
            let dh = stats[b].mean_z - ref_h[a];
            if dh > c.rise_tol_m + rise || -dh > p.curbs.min_step_m + rise {
                continue;
            }
            seeds[b] = true;
            ref_h[b] = if dh < 0.0 {
                stats[b].mean_z
            } else {
                ref_h[a] + dh.min(rise)
            };
            queue.push_back(b);
        }
    }
    seeds
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fine grid's cell centres, metres.
    fn centres(grid: &FineGrid) -> Vec<[f32; 2]> {
        (0..grid.n_cells())
            .map(|c| grid.centre_xy(c))
            .map(|(x, y)| [x, y])
            .collect()
    }

    /// A lane for |y| < 1.4 m with a 2 % cross slope falling to the right (y < 0), a
    /// sidewalk behind a curb of `curb_m` on the right (y < -1.4 m) and, on the left
    /// (y > 1.4 m), a grass verge flush with the lane whose heights scatter by `verge_sd_m`
    /// (the lane's by 3 mm). Every cell holds 10 ground points. Returns the seeds and the
    /// cells' centres.
    fn seeds_of(p: &LabelParams, curb_m: f32, verge_sd_m: f32) -> (Vec<bool>, Vec<[f32; 2]>) {
        let grid = FineGrid::new(p);
        let cen = centres(&grid);
        let st: Vec<CellStats> = cen
            .iter()
            .map(|&[_, y]| {
                let lane = 0.02 * y;
                if y < -1.4 {
                    CellStats::level(0.02 * -1.4 + curb_m, 10, 0.003)
                } else if y > 1.4 {
                    CellStats::level(0.02 * 1.4, 10, verge_sd_m)
                } else {
                    CellStats::level(lane, 10, 0.003)
                }
            })
            .collect();
        let ground = vec![true; st.len()];
        (seed_cells(&grid, &cen, &st, &ground, p, 0.0), cen)
    }

    /// Seeds on the sidewalk (y < -1.4 m), on the verge (y > 1.4 m) and in the lane.
    fn count(seeds: &[bool], cen: &[[f32; 2]]) -> (usize, usize, usize) {
        let n = |f: &dyn Fn(f32) -> bool| {
            (0..seeds.len())
                .filter(|&c| seeds[c] && f(cen[c][1]))
                .count()
        };
        (n(&|y| y < -1.4), n(&|y| y > 1.4), n(&|y| y.abs() <= 1.4))
    }

    #[test]
    fn seeds_stop_at_a_curb_and_at_a_rougher_verge_within_the_strip() {
        // Hand-built: the strip (|y| <= 2 m) reaches 0.6 m over the curb and onto the verge;
        // the core (|y| <= 1 m) is lane only. A curb of 4 cm (a low one) rises more than
        // `rise_tol_m` (1.5 cm) plus 3 % of a cell's width; the verge's 2 cm scatter is
        // above the lane's 3 mm by far more than the smoothness bound allows.
        let p = LabelParams::default();
        assert!(p.road.seed_lateral_m > 1.4 && p.road.seed_core_m < 1.4);
        let (seeds, cen) = seeds_of(&p, 0.04, 0.02);
        let (sidewalk, verge, lane) = count(&seeds, &cen);
        assert_eq!((sidewalk, verge), (0, 0), "seeds beyond the lane");
        // Every lane cell of the strip is a seed (connected along its ring to the core).
        let mut whole = p.clone();
        whole.road.seed_core_m = whole.road.seed_lateral_m;
        let (all, cen_all) = seeds_of(&whole, 0.04, 0.02);
        let (sw_all, verge_all, lane_all) = count(&all, &cen_all);
        assert_eq!(lane, lane_all);
        assert!(lane > 100);
        // Without the core (the whole strip as seeds), the sidewalk and verge are seeds.
        assert!(sw_all > 0 && verge_all > 0, "{sw_all} {verge_all}");
    }

    /// The default parameters, their fine grid and its centres, and a flat lane: every cell
    /// 10 ground points at height 0 scattering 3 mm.
    fn flat_lane() -> (LabelParams, FineGrid, Vec<[f32; 2]>, Vec<CellStats>) {
        let p = LabelParams::default();
        let grid = FineGrid::new(&p);
        let cen = centres(&grid);
        let st = vec![CellStats::level(0.0, 10, 0.003); cen.len()];
        (p, grid, cen, st)
    }

    /// A flat lane seen behind the vehicle from 4 m and ahead only from 8 m (the first ring
    /// of a sensor pitched forward): behind, the strip within `seed_range_m` (6 m) holds
    /// enough points, and the half ahead, empty within it, reaches farther alone: seeds lie
    /// on both sides of the vehicle. Without that, none lies ahead.
    #[test]
    fn an_empty_half_of_the_strip_reaches_farther_alone() {
        let (p, grid, cen, st) = flat_lane();
        let seen = |&[x, _]: &[f32; 2]| if x >= 0.0 { x >= 8.0 } else { x <= -4.0 };
        let ground: Vec<bool> = cen.iter().map(seen).collect();
        let seeds = seed_cells(&grid, &cen, &st, &ground, &p, 0.0);
        let ahead = (0..cen.len())
            .filter(|&c| seeds[c] && cen[c][0] > 0.0)
            .count();
        let behind = (0..cen.len())
            .filter(|&c| seeds[c] && cen[c][0] < 0.0)
            .count();
        assert!(ahead > 0 && behind > 0, "ahead {ahead}, behind {behind}");
        // The strip within the range alone has cells behind only (the test can fail).
        let within = (0..cen.len())
            .filter(|&c| {
                ground[c] && cen[c][0].abs() <= p.road.seed_range_m && cen[c][1].abs() <= 2.0
            })
            .all(|c| cen[c][0] < 0.0);
        assert!(within);
    }

    /// As above, with one cell seen ahead within the range (a stray return near the
    /// vehicle, 10 points against `road.min_seed_points` 100): it does not keep the half from
    /// reaching the road's first ring farther ahead.
    #[test]
    fn a_half_of_the_strip_holding_a_stray_cell_reaches_farther_alone() {
        let (p, grid, cen, st) = flat_lane();
        let stray = (0..cen.len())
            .filter(|&c| (3.0..5.0).contains(&cen[c][0]) && cen[c][1].abs() < 0.5)
            .min_by(|&a, &b| cen[a][0].total_cmp(&cen[b][0]))
            .unwrap();
        let seen = |c: usize| {
            let x = cen[c][0];
            c == stray || if x >= 0.0 { x >= 8.0 } else { x <= -4.0 }
        };
        let ground: Vec<bool> = (0..cen.len()).map(seen).collect();
        let seeds = seed_cells(&grid, &cen, &st, &ground, &p, 0.0);
        let far_ahead = (0..cen.len())
            .filter(|&c| seeds[c] && cen[c][0] >= 8.0)
            .count();
        assert!(far_ahead > 0, "far ahead {far_ahead}");
    }

    #[test]
    fn a_cross_slope_and_a_smooth_verge_flush_with_the_lane_are_followed() {
        // No curb and a verge as smooth as the lane: nothing stops the seeds, so the strip's
        // cells beyond 1.4 m are seeds as they were before the core.
        let p = LabelParams::default();
        let (seeds, cen) = seeds_of(&p, 0.0, 0.003);
        let (sidewalk, verge, lane) = count(&seeds, &cen);
        assert!(
            sidewalk > 0 && verge > 0 && lane > 100,
            "{sidewalk} {verge} {lane}"
        );
    }

    #[test]
    fn a_lane_hidden_behind_the_vehicle_widens_the_core_there() {
        // The lane's cells within 1.2 m of the axis behind the vehicle (x < 0) are hidden (the
        // shadow of a following car); the lane beside them, 1.2-1.6 m out, is seen, with a
        // curb and sidewalk beyond. Behind, the core widens to the nearest cells seen (out
        // to 1.2 + 0.25 m), so the lane cells seen there are seeds and the sidewalk still is
        // not. With no widening, no cell behind would be.
        let p = LabelParams::default();
        let grid = FineGrid::new(&p);
        let cen = centres(&grid);
        let hidden = |x: f32, y: f32| x < 0.0 && y.abs() < 1.2;
        let st: Vec<CellStats> = cen
            .iter()
            .map(|&[x, y]| {
                if hidden(x, y) {
                    CellStats::default()
                } else if y < -1.6 {
                    CellStats::level(0.02 * -1.6 + 0.1, 10, 0.003)
                } else {
                    CellStats::level(0.02 * y.min(1.6), 10, 0.003)
                }
            })
            .collect();
        let ground: Vec<bool> = st.iter().map(|s| s.n_ground > 0).collect();
        let seeds = seed_cells(&grid, &cen, &st, &ground, &p, 0.0);
        let behind_lane = (0..seeds.len())
            .filter(|&c| {
                let [x, y] = cen[c];
                x < 0.0 && x >= -p.road.seed_range_m && y.abs() <= 1.6 && ground[c]
            })
            .collect::<Vec<_>>();
        assert!(!behind_lane.is_empty());
        assert!(
            behind_lane.iter().all(|&c| seeds[c]),
            "lane behind not seeded"
        );
        let sidewalk = (0..seeds.len())
            .filter(|&c| seeds[c] && cen[c][1] < -1.6)
            .count();
        assert_eq!(sidewalk, 0);
    }
}
