//! The ground's slope at a fine cell: a plane through the ground heights of the cell and its
//! ground neighbours (each where its ground was seen, [`CellStats::ground_xy`]). On a hillside
//! a large far cell's ground points lie along the slope, metres apart, and those up the slope
//! stand above the cell's lowest by more than a flat cell's band; carried along the slope from
//! where the cell's ground was seen, they are on the ground.

use super::region_grow::neighbours;
use super::roughness::CellStats;
use super::zones::FineGrid;

/// Fewest cells (the cell and its ground neighbours) that give a slope.
const MIN_CELLS: usize = 4;

/// The ground's rise (metres per metre along the grid's x and y) at cell `c`, from the
/// least-squares plane through the ground heights (`mean_z` at `ground_xy`) of `c` and its
/// ground neighbours; None with fewer than [`MIN_CELLS`] of them or when they lie on a line.
pub fn slope_at(
    stats: &[CellStats],
    ground: &[bool],
    grid: &FineGrid,
    centres: &[[f32; 2]],
    c: usize,
) -> Option<[f32; 2]> {
    let mut nb = [0usize; 8];
    let k = neighbours(grid, c, &mut nb);
    let mut pts = [[0f32; 3]; 9];
    let mut n = 0;
    for &m in std::iter::once(&c).chain(&nb[..k]) {
        if ground[m] && stats[m].n_ground > 0 {
            let [x, y] = stats[m].ground_xy(centres[m]);
            pts[n] = [x, y, stats[m].mean_z];
            n += 1;
        }
    }
    if n < MIN_CELLS {
        return None;
    }
    let pts = &pts[..n];
    let mean = |a: usize| pts.iter().map(|p| p[a]).sum::<f32>() / n as f32;
    let (mx, my, mz) = (mean(0), mean(1), mean(2));
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0f32, 0f32, 0f32, 0f32, 0f32);
    for p in pts {
        let (dx, dy, dz) = (p[0] - mx, p[1] - my, p[2] - mz);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
        sxz += dx * dz;
        syz += dy * dz;
    }
    let det = sxx * syy - sxy * sxy;
    // Collinear centres (relative to their spread): no plane.
    if !(det > 1e-3 * (sxx + syy) * (sxx + syy)) {
        return None;
    }
    Some([(syy * sxz - sxy * syz) / det, (sxx * syz - sxy * sxz) / det])
}

/// The rise a point up a hillside is allowed above its cell's lowest candidate: the slope's
/// ([`slope_at`], computed once per cell) from where the cell's ground was seen to the point,
/// at most `max_slope` per metre, never negative.
pub struct UpSlope<'a> {
    stats: &'a [CellStats],
    ground: &'a [bool],
    grid: &'a FineGrid,
    centres: &'a [[f32; 2]],
    max_slope: f32,
    /// Per cell: not yet computed (None), or its slope if it has one.
    slopes: Vec<Option<Option<[f32; 2]>>>,
}

impl<'a> UpSlope<'a> {
    /// Over the ground cells `ground` of `grid` (statistics `stats`, centres `centres`).
    pub fn new(
        stats: &'a [CellStats],
        ground: &'a [bool],
        grid: &'a FineGrid,
        centres: &'a [[f32; 2]],
        max_slope: f32,
    ) -> Self {
        let slopes = vec![None; grid.n_cells()];
        Self {
            stats,
            ground,
            grid,
            centres,
            max_slope,
            slopes,
        }
    }

    /// The rise allowed to a point of cell `c` at `at` (grid frame), metres.
    pub fn rise(&mut self, c: usize, at: [f32; 2]) -> f32 {
        let (stats, ground, grid, centres) = (self.stats, self.ground, self.grid, self.centres);
        let Some(s) =
            *self.slopes[c].get_or_insert_with(|| slope_at(stats, ground, grid, centres, c))
        else {
            return 0.0;
        };
        let [gx, gy] = self.stats[c].ground_xy(self.centres[c]);
        let (dx, dy) = (at[0] - gx, at[1] - gy);
        (s[0] * dx + s[1] * dy).clamp(0.0, self.max_slope * (dx * dx + dy * dy).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::label::grids::Grids;
    use crate::label::LabelParams;

    /// Ground cells on the plane z = 0.2 x - 0.1 y (each seen at its centre): the slope is
    /// (0.2, -0.1); with only two ground neighbours there is none.
    #[test]
    fn the_slope_is_the_plane_through_the_cell_and_its_ground_neighbours() {
        let g = Grids::new(&LabelParams::default());
        let n = g.fine.n_cells();
        let c = g.fine.cell_at(20.0, 3.0) as usize;
        let mut stats = vec![CellStats::default(); n];
        let mut ground = vec![false; n];
        let mut nb = [0usize; 8];
        let k = neighbours(&g.fine, c, &mut nb);
        for &m in std::iter::once(&c).chain(&nb[..k]) {
            let [x, y] = g.centres[m];
            stats[m] = CellStats::level(0.2 * x - 0.1 * y, 5, 0.0);
            ground[m] = true;
        }
        let s = slope_at(&stats, &ground, &g.fine, &g.centres, c).unwrap();
        assert!(
            (s[0] - 0.2).abs() < 1e-3 && (s[1] + 0.1).abs() < 1e-3,
            "{s:?}"
        );
        // A point 2 m along +x from the cell's centre (where its ground was seen) rises 0.4 m
        // with the slope: allowed in full with `max_slope` 0.3, capped at 0.15 * 2 = 0.3 m
        // with 0.15; 2 m along -x it falls: none. Without a slope, none.
        let [cx, cy] = g.centres[c];
        let mut up = UpSlope::new(&stats, &ground, &g.fine, &g.centres, 0.15);
        assert!((up.rise(c, [cx + 2.0, cy]) - 0.3).abs() < 1e-3);
        assert_eq!(up.rise(c, [cx - 2.0, cy]), 0.0);
        let mut up = UpSlope::new(&stats, &ground, &g.fine, &g.centres, 0.3);
        assert!((up.rise(c, [cx + 2.0, cy]) - 0.4).abs() < 1e-3);
        for &m in &nb[2..k] {
            ground[m] = false;
        }
        assert!(slope_at(&stats, &ground, &g.fine, &g.centres, c).is_none());
        assert_eq!(
            UpSlope::new(&stats, &ground, &g.fine, &g.centres, 0.3).rise(c, [cx + 2.0, cy]),
            0.0
        );
    }
}
