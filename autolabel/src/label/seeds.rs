//! The seed cells of the road: smooth ground of the vehicle's own lane (within
//! `road.seed_range_m` ahead/behind and `road.seed_lateral_m` sideways, vehicle frame;
//! farther ahead and behind while the strip holds fewer than `road.min_seed_points`).
//!
//! Tried and left out (simulated tuning seeds 100-102, 3-8 cm kerbs): a plane fitted to the
//! strip's core with the cells more than 2 cm off it dropped (real HDL-64E lanes are crowned
//! and pitched by several centimetres within the strip: SemanticKITTI road recall fell to
//! 80 %), and seeds grown from the core by bounded steps (no seeds at all on a VLP-16, whose
//! lowest ring meets the road beyond 6 m; sidewalk share unchanged).

use super::curbs::is_rough;
use super::params::LabelParams;
use super::roughness::CellStats;

/// The seed cells. `grid_yaw` (radians) is the azimuth of the grid's origin in the vehicle
/// frame.
pub fn seed_cells(
    centres: &[[f32; 2]],
    stats: &[CellStats],
    ground: &[bool],
    p: &LabelParams,
    grid_yaw: f32,
) -> Vec<bool> {
    let (c, r) = (&p.road, &p.roughness);
    let (sy, cy) = grid_yaw.sin_cos();
    let vehicle = |cell: usize| {
        let [gx, gy] = centres[cell];
        (cy * gx - sy * gy, sy * gx + cy * gy)
    };
    let strip = |range_m: f32| -> Vec<bool> {
        (0..centres.len())
            .map(|cell| {
                let (x, y) = vehicle(cell);
                ground[cell]
                    && x.abs() <= range_m
                    && y.abs() <= c.seed_lateral_m
                    && !is_rough(&stats[cell], r)
            })
            .collect()
    };
    // Farther (by half the range each time, up to `seed_max_range_m`) while the strip holds
    // fewer than `min_seed_points` ground points: a sparse sensor's first ring may meet the
    // road beyond the near range.
    let mut range_m = c.seed_range_m;
    loop {
        let seeds = strip(range_m);
        let points: u32 = (0..seeds.len())
            .filter(|&cell| seeds[cell])
            .map(|cell| stats[cell].n_ground)
            .sum();
        if points >= c.min_seed_points || range_m >= c.seed_max_range_m {
            return seeds;
        }
        range_m = (range_m * 1.5).min(c.seed_max_range_m);
    }
}
