//! The seed road's smoothness, and the test that a ground cell is rougher than the road
//! (grass, soil: another surface) that bounds the road's growth where intensity cannot.
//!
//! A road cell's ground heights scatter by the sensor's range noise seen from above (and the
//! surface's texture); returns from grass scatter through the sward, so grass at road level
//! scatters more, range after range, while the road's scatter falls with range (grazing rays
//! put less of the range noise into height). A cell's scatter is its heights' spread about a
//! plane through the cell, height against azimuth and range
//! ([`super::roughness::CellStats::res_z`]), so that the camber and grade across a wide far
//! cell and the offsets between its rings do not count. The reference is the seed road's own scatter (the
//! median over its cells), so the test follows the sensor's noise instead of a fixed height;
//! beyond the seeds' range it falls as the grazing angle does (range noise `dr` puts about
//! `dr h / R` into the height of ground seen from height `h` at range `R`), never below
//! `roughness.min_std_m`: a lawn scatters by its sward at every range, the road less and less
//! (simulated HDL-64E, development seeds: the road's median scatter 5.7 mm within 10 m, 2.7 at
//! 10-20 m, 1.1 beyond 30 m; a 3 cm sward's 8-10 mm at every range).
//! Road cells' scatters vary about it: from cell to cell (patchy asphalt, cracks; the seed
//! cells' robust spread) and because a scatter estimated from `n` heights is itself uncertain
//! (relative standard error about `1 / sqrt(2 (n - 3))` for normal noise about a fitted
//! plane). A cell is judged rougher only when its scatter exceeds the road's median by
//! `sigma` deviations of the two added in quadrature (the pattern of
//! [`super::brightness::Brightness`]), and never below `floor_m`. A cell of too few points
//! to judge alone (sparse azimuth steps, far rings) is judged by its scatter pooled with its
//! ground neighbours'. Where the road has no intensity cue, beyond the seeds' range a cell is
//! also judged with its neighbourhood against a floor that falls with the grazing angle too
//! (`roughness.pooled_min_std_m`): a lawn mown to 2-3 cm scatters 6-7 mm, below the floor of
//! a cell's own test, which its own 3-5 points cannot tell from the road's noise.

use super::curbs::robust_stats;
use super::params::RoughnessParams;
use super::region_grow::neighbours;
use super::roughness::CellStats;
use super::zones::FineGrid;

/// The seed road's scatter of heights within a cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothness {
    /// Median scatter (`res_z`) of the seed cells' ground heights, metres.
    pub median_m: f32,
    /// Robust spread (1.4826 MAD) of the seed cells' scatters, metres.
    pub cell_sd_m: f32,
    /// Median horizontal range of the seed cells' ground, metres (0: the reference holds at
    /// every range).
    pub range_m: f32,
    /// Whether a cell beyond the seeds' range is also judged with its neighbourhood
    /// ([`Self::rougher`], `roughness.pooled_min_std_m`): where the road has no intensity
    /// cue and its own scatter falls with range ([`falls_with_range`]: the test's floor falls
    /// with the grazing angle).
    pub pooled: bool,
}

/// The share (in logarithm) of the grazing law's fall with range that the road's scatter
/// must show for [`falls_with_range`]. 0.25 (chosen on the simulated development seeds
/// 105-124 and the tuning seeds, without intensity, judged on the seed cells: 0.5 gave rural
/// VLP-32C on seeds 115-124 road F1 82.4, 0.25 89.0, no such test 90.9, but a road whose
/// heights scatter alike at every range, as the constructed scenes of
/// `tests/label_synthetic.rs`, lost half its cells without it).
const FALL_SHARE: f32 = 0.25;

/// Whether scatters seen at ranges (`(res_z, range)` pairs, at least 20) fall with range as
/// the grazing angle does: the median scatter of the farther half of the cells is below the
/// nearer half's by at least their median ranges' ratio to the power [`FALL_SHARE`] (range
/// noise `dr` puts `dr h / R` into height: the ratio itself; a noise in height, the same at
/// every range, does not fall).
pub fn falls_with_range(pairs: &mut [(f32, f32)]) -> bool {
    if pairs.len() < 20 {
        return false;
    }
    pairs.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (near, far) = pairs.split_at_mut(pairs.len() / 2);
    let median = |h: &mut [(f32, f32)], k: usize| {
        let mid = h.len() / 2;
        let key = |p: &(f32, f32)| if k == 0 { p.0 } else { p.1 };
        h.select_nth_unstable_by(mid, |a, b| key(a).total_cmp(&key(b)));
        key(&h[mid])
    };
    let (near_r, far_r) = (median(near, 1), median(far, 1));
    let (near_s, far_s) = (median(near, 0), median(far, 0));
    far_r > near_r && near_r > 0.0 && far_s <= near_s * (near_r / far_r).powf(FALL_SHARE)
}

/// Fewest ground points in a cell whose scatter counts (the reference's cells and judged ones).
pub const MIN_POINTS: u32 = 4;

impl Smoothness {
    /// From the seed cells' scatters (`res_z`) and ground ranges (`mean_r`); None with fewer
    /// cells of at least [`MIN_POINTS`] points than [`robust_stats`] needs (20).
    pub fn from_seeds<'a>(cells: impl Iterator<Item = &'a CellStats>) -> Option<Self> {
        let (mut v, mut r): (Vec<f32>, Vec<f32>) = cells
            .filter(|st| st.n_ground >= MIN_POINTS)
            .map(|st| (st.res_z, st.mean_r))
            .unzip();
        let (median_m, cell_sd_m) = robust_stats(&mut v)?;
        let (range_m, _) = robust_stats(&mut r)?;
        Some(Self {
            median_m,
            cell_sd_m,
            range_m,
            pooled: false,
        })
    }

    /// The largest scatter of `n` ground heights seen at horizontal range `range_m` that a
    /// road cell may have, metres. Beyond the seeds' range the seed road's bound falls as
    /// the grazing angle does, `seeds' range / range_m` (range noise `dr` puts `dr h / R`
    /// into the height of ground seen from height `h` at range `R`); never below `floor_m`.
    pub fn bound(&self, n: u32, range_m: f32, sigma: f32, floor_m: f32) -> f32 {
        let own = self.median_m / (2.0 * (n.max(4) - 3) as f32).sqrt();
        let sd = (self.cell_sd_m * self.cell_sd_m + own * own).sqrt();
        let grazing = if self.range_m > 0.0 && range_m > self.range_m {
            self.range_m / range_m
        } else {
            1.0
        };
        ((self.median_m + sigma * sd) * grazing).max(floor_m)
    }

    /// Whether a cell whose `n` ground heights seen at range `range_m` scatter by `res_z` is
    /// rougher than the road. Cells of fewer than [`MIN_POINTS`] points are never judged
    /// rougher.
    pub fn exceeds(&self, res_z: f32, n: u32, range_m: f32, sigma: f32, floor_m: f32) -> bool {
        n >= MIN_POINTS && res_z > self.bound(n, range_m, sigma, floor_m)
    }

    /// Whether cell `c` is rougher than the road, with `roughness.max_std_sigma` and
    /// `min_std_m`. A cell of fewer than [`MIN_POINTS`] ground points (sparse rings, far
    /// cells) is judged by its scatter pooled with its ground neighbours' (their squared
    /// residuals and degrees of freedom added): grass and road each cover many cells. With
    /// the neighbourhood's test on ([`Self::pooled`]), a cell beyond the seeds' range that
    /// scatters above [`Self::pooled_floor`] is rougher when its pooled scatter exceeds the
    /// bound with that floor.
    pub fn rougher(
        &self,
        stats: &[CellStats],
        ground: &[bool],
        grid: &FineGrid,
        c: usize,
        r: &RoughnessParams,
    ) -> bool {
        let st = &stats[c];
        let range_m = if st.mean_r > 0.0 {
            st.mean_r
        } else {
            grid.centre_range(c / grid.sectors as usize)
        };
        if st.n_ground >= MIN_POINTS {
            if self.exceeds(st.res_z, st.n_ground, range_m, r.max_std_sigma, r.min_std_m) {
                return true;
            }
            // Beyond the seeds' range, a cell that scatters above the falling floor is judged
            // with its neighbours too, their scatter pooled with its own.
            let floor_m = self.pooled_floor(range_m, r);
            if st.res_z <= floor_m {
                return false;
            }
            let (res, dof) = pooled(stats, ground, grid, c);
            return dof > 0 && self.exceeds(res, dof + 3, range_m, r.max_std_sigma, floor_m);
        }
        let (res, dof) = pooled(stats, ground, grid, c);
        dof > 0 && self.exceeds(res, dof + 3, range_m, r.max_std_sigma, r.min_std_m)
    }

    /// The floor of the neighbourhood's test at range `range_m`: `roughness.min_std_m` (the
    /// floor of a cell's own test) falling as the grazing angle beyond the seeds' range,
    /// never below `roughness.pooled_min_std_m`; infinite (no test) within the seeds' range,
    /// without [`Self::pooled`] or with `pooled_min_std_m` 0.
    fn pooled_floor(&self, range_m: f32, r: &RoughnessParams) -> f32 {
        if !self.pooled
            || r.pooled_min_std_m <= 0.0
            || self.range_m <= 0.0
            || range_m <= self.range_m
        {
            return f32::INFINITY;
        }
        (r.min_std_m * self.range_m / range_m).max(r.pooled_min_std_m)
    }
}

/// The scatter of cell `c` pooled with its ground neighbours' (their squared residuals and
/// degrees of freedom added), and its degrees of freedom.
fn pooled(stats: &[CellStats], ground: &[bool], grid: &FineGrid, c: usize) -> (f32, u32) {
    let mut nb = [0usize; 8];
    let k = neighbours(grid, c, &mut nb);
    let (mut ssr, mut dof) = (0.0, 0u32);
    for &m in std::iter::once(&c).chain(&nb[..k]) {
        if ground[m] {
            let s = &stats[m];
            ssr += s.res_z * s.res_z * s.res_dof as f32;
            dof += s.res_dof;
        }
    }
    ((ssr / dof.max(1) as f32).sqrt(), dof)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seed road's reference without the neighbourhood's test: median scatter `median_m`,
    /// cells' spread `cell_sd_m`, seeds seen at `range_m`.
    fn road(median_m: f32, cell_sd_m: f32, range_m: f32) -> Smoothness {
        Smoothness {
            median_m,
            cell_sd_m,
            range_m,
            pooled: false,
        }
    }

    /// The reference of the two tests below: median scatter 5 mm, cells' spread 1.5 mm, seeds
    /// seen at 8 m.
    fn reference() -> Smoothness {
        road(0.005, 0.0015, 8.0)
    }

    /// The roughness params of the neighbourhood tests: one deviation, a cell's own floor of
    /// 8 mm, the neighbourhood's floor `pooled_min_std_m`.
    fn judged(pooled_min_std_m: f32) -> RoughnessParams {
        RoughnessParams {
            max_std_sigma: 1.0,
            min_std_m: 0.008,
            pooled_min_std_m,
            ..Default::default()
        }
    }

    /// Hand derivation: median scatter 0.005 m, cells' spread 0.0015 m, a cell of 11 points:
    /// its own error 0.005 / sqrt(2 * 8) = 0.00125 m, in quadrature with 0.0015: 0.0019526 m;
    /// with sigma 2 the bound is 0.005 + 2 * 0.0019526 = 0.0089051 m.
    #[test]
    fn the_bound_is_the_roads_scatter_plus_sigma_deviations_of_a_cells() {
        let s = reference();
        assert!((s.bound(11, 8.0, 2.0, 0.0) - 0.0089051).abs() < 1e-6);
        assert!(s.exceeds(0.0090, 11, 8.0, 2.0, 0.0));
        assert!(!s.exceeds(0.0088, 11, 8.0, 2.0, 0.0));
        // Nearer than the seeds: the same bound.
        assert_eq!(s.bound(11, 3.0, 2.0, 0.0), s.bound(11, 8.0, 2.0, 0.0));
        // Many points: the cells' spread alone, 0.005 + 2 * 0.0015 = 0.008 (to 1e-5).
        assert!((s.bound(1_000_000, 8.0, 2.0, 0.0) - 0.008).abs() < 1e-5);
        // The floor holds for a noise-free road.
        assert_eq!(s.bound(11, 8.0, 2.0, 0.02), 0.02);
        // Fewer than MIN_POINTS points: never judged.
        assert!(!s.exceeds(1.0, 3, 8.0, 2.0, 0.0));
    }

    /// Beyond the seeds' range the bound falls as the grazing angle: at twice their range
    /// 0.0089051 / 2 = 0.0044526 m, at 4 times 0.0022263 m, and never below the floor.
    /// Grass scattering 6 mm at 20 m is rougher than the road there; at the seeds' range it
    /// is not.
    #[test]
    fn beyond_the_seeds_the_bound_falls_with_the_grazing_angle() {
        let s = reference();
        assert!((s.bound(11, 16.0, 2.0, 0.0) - 0.0044526).abs() < 1e-6);
        assert!((s.bound(11, 32.0, 2.0, 0.0) - 0.0022263).abs() < 1e-6);
        assert_eq!(s.bound(11, 32.0, 2.0, 0.004), 0.004);
        assert!(s.exceeds(0.006, 11, 20.0, 2.0, 0.004));
        assert!(!s.exceeds(0.006, 11, 8.0, 2.0, 0.004));
        // Without a seeds' range the bound holds at every range.
        let flat = Smoothness { range_m: 0.0, ..s };
        assert_eq!(flat.bound(11, 32.0, 2.0, 0.0), s.bound(11, 8.0, 2.0, 0.0));
    }

    /// The default fine grid, its cell in sector 5 of radial row `row`, and that cell's 8
    /// neighbours.
    fn cell_with_neighbours(row: usize) -> (FineGrid, usize, [usize; 8]) {
        let grid = FineGrid::new(&super::super::params::LabelParams::default());
        let c = row * grid.sectors as usize + 5;
        let mut nb = [0usize; 8];
        assert_eq!(neighbours(&grid, c, &mut nb), 8);
        (grid, c, nb)
    }

    /// A cell of 2 points (no scatter of its own) next to 8 ground cells scattering 2 cm (3
    /// degrees of freedom each): pooled 2 cm over 24 degrees of freedom, above the floor of
    /// 8 mm that binds here (0.003 + sqrt(0.001^2 + (0.003 / sqrt(48))^2) = 0.0041 m below
    /// it); next to 3 mm neighbours it is not rougher; neighbours that are not ground do not
    /// count, and without them the cell is not judged.
    #[test]
    fn a_sparse_cell_is_judged_with_its_ground_neighbours() {
        let (grid, c, nb) = cell_with_neighbours(10);
        let (n, k) = (grid.n_cells(), nb.len());
        let (s, r) = (road(0.003, 0.001, 0.0), judged(0.004));
        let mut stats = vec![CellStats::default(); n];
        let mut ground = vec![false; n];
        stats[c].n_ground = 2;
        ground[c] = true;
        for &m in &nb[..k] {
            (stats[m].n_ground, stats[m].res_z, stats[m].res_dof) = (6, 0.02, 3);
            ground[m] = true;
        }
        assert!(s.rougher(&stats, &ground, &grid, c, &r));
        for &m in &nb[..k] {
            stats[m].res_z = 0.003;
        }
        assert!(!s.rougher(&stats, &ground, &grid, c, &r));
        for &m in &nb[..k] {
            (stats[m].res_z, ground[m]) = (0.02, false);
        }
        assert!(!s.rougher(&stats, &ground, &grid, c, &r));
    }

    /// A lawn mown short, at 20 m: each cell 5 points scattering 6.5 mm about its ring's
    /// line (3 degrees of freedom), below the 8 mm floor of a cell's own test. The seed road
    /// (median 4 mm, spread 1 mm, seen at 8 m): pooled over the cell and its 8 neighbours
    /// (27 degrees of freedom) the bound is (0.004 + sqrt(0.001^2 + (0.004 / sqrt(54))^2)) *
    /// 8 / 20 = 0.0021 m, below the floor max(0.008 * 8 / 20, 0.004) = 0.004 m, which binds:
    /// the lawn's 6.5 mm exceeds it. Without the test, or within the seeds' range, the cell
    /// is not rougher; nor is a road cell of 2 mm (below the floor) among lawn cells.
    #[test]
    fn beyond_the_seeds_a_short_lawn_is_judged_with_its_neighbourhood() {
        let (grid, c, nb) = cell_with_neighbours(20);
        let k = nb.len();
        let plain = road(0.004, 0.001, 8.0);
        let s = Smoothness {
            pooled: true,
            ..plain
        };
        let r = judged(0.004);
        assert!((s.pooled_floor(20.0, &r) - 0.004).abs() < 1e-9);
        assert!((s.bound(30, 20.0, 1.0, 0.0) - 0.0020552).abs() < 1e-6);
        let lawn = |range_m: f32| CellStats {
            n_ground: 5,
            res_z: 0.0065,
            res_dof: 3,
            mean_r: range_m,
            ..Default::default()
        };
        let n = grid.n_cells();
        let mut stats = vec![CellStats::default(); n];
        let ground = vec![true; n];
        for &m in std::iter::once(&c).chain(&nb[..k]) {
            stats[m] = lawn(20.0);
        }
        assert!(s.rougher(&stats, &ground, &grid, c, &r));
        assert!(!plain.rougher(&stats, &ground, &grid, c, &r));
        stats[c] = lawn(6.0);
        assert!(!s.rougher(&stats, &ground, &grid, c, &r));
        stats[c] = CellStats {
            res_z: 0.002,
            ..lawn(20.0)
        };
        assert!(!s.rougher(&stats, &ground, &grid, c, &r));
    }

    /// 40 seed cells at ranges 4, 4.25, ..., 13.75 m: the near half (4-8.75 m) has its
    /// median (the element at index 10 of 20) at 6.5 m, the far half at 11.5 m. Scatters
    /// `0.02 / R` (the grazing law): near 0.02 / 6.5 = 3.08 mm, far 0.02 / 11.5 = 1.74 mm,
    /// below 3.08 * (6.5 / 11.5)^0.25 = 2.67 mm: they fall. Scatters of 3 mm at every range
    /// do not; nor do scatters falling at a tenth of the law (far 3 * (6.5 / 11.5)^0.1 =
    /// 2.83 mm, above 3 * 0.867 = 2.60 mm). Fewer than 20 cells never do.
    #[test]
    fn the_seed_roads_scatter_falls_with_range_as_the_grazing_angle() {
        let ranges: Vec<f32> = (0..40).map(|i| 4.0 + 0.25 * i as f32).collect();
        let mut law: Vec<(f32, f32)> = ranges.iter().map(|&r| (0.02 / r, r)).collect();
        assert!(falls_with_range(&mut law));
        let mut flat: Vec<(f32, f32)> = ranges.iter().map(|&r| (0.003, r)).collect();
        assert!(!falls_with_range(&mut flat));
        let mut slow: Vec<(f32, f32)> = ranges
            .iter()
            .map(|&r| (0.003 * (6.5 / r).powf(0.1), r))
            .collect();
        assert!(!falls_with_range(&mut slow));
        assert!(!falls_with_range(&mut law[..19]));
    }

    /// The reference is the median and robust spread of the cells of at least MIN_POINTS
    /// points, and needs 20: scatters 0, 1, ..., 24 mm have median 12 mm and absolute
    /// deviations 0..12 mm (each twice but 0), median 6 mm, so spread 1.4826 * 6 mm; their
    /// ranges 4, 4.5, ..., 16 m have median 10 m (the sparse cell's 50 m does not count).
    #[test]
    fn the_reference_is_the_median_of_the_seed_cells() {
        let cell = |res_z: f32, n: u32, mean_r: f32| CellStats {
            res_z,
            mean_r,
            ..CellStats::level(0.0, n, 0.0)
        };
        let cells: Vec<CellStats> = (0..25)
            .map(|k| cell(0.001 * k as f32, 10, 4.0 + 0.5 * k as f32))
            .chain([cell(9.0, 2, 50.0)])
            .collect();
        let s = Smoothness::from_seeds(cells.iter()).unwrap();
        assert!((s.median_m - 0.012).abs() < 1e-7);
        assert!((s.cell_sd_m - 1.4826 * 0.006).abs() < 1e-6);
        assert!((s.range_m - 10.0).abs() < 1e-6);
        let few = vec![cell(0.01, 10, 5.0); 19];
        assert!(Smoothness::from_seeds(few.iter()).is_none());
    }
}
