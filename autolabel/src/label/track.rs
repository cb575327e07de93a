//! The vehicle's track: the fine cells within `road.seed_core_m` of the vehicle's axis (where
//! its wheels run) and within `road.track_reach_m` ahead or behind (default 15 m, the seed
//! strip's reach: farther, a road turning at a junction puts its kerb across the straight
//! track, where both of its sides rise alike), and each cell's mirror image across the axis.
//! Along the track the road growth follows the road's own dips and ramps (`road.lane_rise`,
//! [`super::curbs`]): a dip or a speed ramp spans the road's width, so the track's two sides
//! rise together, while a kerb that the track reaches (the vehicle close to it, or the road
//! curving away from the straight track) rises on one side alone.

use super::grids::ToVehicle;
use super::zones::FineGrid;

/// The track over the fine grid's cells.
#[derive(Debug, Clone, Default)]
pub struct Track {
    /// Whether each cell's centre lies within the track's half width of the axis.
    pub on: Vec<bool>,
    /// The cell at each track cell's centre mirrored across the axis (`u32::MAX`: off the
    /// track, or off the grid).
    pub mirror: Vec<u32>,
}

impl Track {
    /// The track of half width `half_m` and reach `reach_m` ahead and behind (metres) over
    /// `grid`, whose cell centres are `centres` (grid frame) and whose axes lie at `grid_yaw`
    /// (radians) from the vehicle's.
    pub fn new(
        grid: &FineGrid,
        centres: &[[f32; 2]],
        grid_yaw: f32,
        half_m: f32,
        reach_m: f32,
    ) -> Self {
        let to_vehicle = ToVehicle::new(grid_yaw);
        // The mirror is needed on the track only (a few hundred cells of the grid's tens of
        // thousands).
        let (on, mirror) = centres
            .iter()
            .map(|&c| {
                let (x, y) = to_vehicle.of(c);
                if y.abs() > half_m || x.abs() > reach_m {
                    return (false, u32::MAX);
                }
                let [gx, gy] = to_vehicle.to_grid(x, -y);
                (true, grid.cell_at(gx, gy))
            })
            .unzip();
        Self { on, mirror }
    }

    /// The mirror of cell `c`, if `c` is on the track and its mirror on the grid.
    pub fn mirror_of(&self, c: usize) -> Option<usize> {
        let m = self.mirror[c];
        (m != u32::MAX).then_some(m as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::label::grids::Grids;
    use crate::label::LabelParams;

    #[test]
    fn a_cells_mirror_lies_across_the_vehicles_axis() {
        let g = Grids::new(&LabelParams::default());
        let at = |x: f32, y: f32| g.fine.cell_at(x, y) as usize;
        // Grid aligned with the vehicle: the cell at (10, 0.6) mirrors to the one at
        // (10, -0.6); the track of half width 1 m and reach 15 m holds both, not the cells at
        // (10, 1.5) and (20, 0).
        let t = Track::new(&g.fine, &g.centres, 0.0, 1.0, 15.0);
        let (a, b) = (at(10.0, 0.6), at(10.0, -0.6));
        assert_eq!(t.mirror_of(a), Some(b));
        assert!(t.on[a] && t.on[b] && !t.on[at(10.0, 1.5)] && !t.on[at(20.0, 0.0)]);
        // A grid turned by 90 degrees: vehicle (x, y) lies at grid (y, -x) (the inverse of
        // ToVehicle::of), so vehicle (10, +-0.6) lie at grid (+-0.6, -10).
        let q = std::f32::consts::FRAC_PI_2;
        let t = Track::new(&g.fine, &g.centres, q, 1.0, 15.0);
        assert_eq!(t.mirror_of(at(0.6, -10.0)), Some(at(-0.6, -10.0)));
    }
}
