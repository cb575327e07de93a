//! The seed road's brightness, and the test that a ground cell is brighter than the road
//! (another surface: grass, terrain, paving) that bounds the road's growth.
//!
//! A cell is judged by the mean intensity of its ground points, so the tolerance is the
//! spread that a road cell's mean has, not the spread of single returns: the seed cells'
//! means vary by `cell_sd` (the surface's own patchiness and their points' noise), and a cell
//! of `n` points adds its own noise, `point_sd / sqrt(n)`. Real asphalt is patchy (SemanticKITTI
//! 00: the seed cells' means spread nearly as much as single returns), so there the bound is
//! about what it was; a uniform surface's cell means are steadier than its returns, and a
//! brighter verge whose returns overlap the road's is still told apart cell by cell. With
//! fewer seed cells than a robust spread needs, the points' spread stands for the cells'.

use super::curbs::robust_stats;
use super::roughness::CellStats;

/// The seed road's intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brightness {
    /// Median intensity of the seed road's ground points.
    pub median: f32,
    /// Robust spread (1.4826 MAD) of those points' intensities.
    pub point_sd: f32,
    /// Robust spread of the seed cells' mean intensities (None: too few seed cells).
    pub cell_sd: Option<f32>,
}

impl Brightness {
    /// From the intensities of the seed road's ground points and the mean intensities of its
    /// cells (both reordered); None with too few points for a robust spread.
    pub fn from_seeds(points: &mut [f32], cell_means: &mut [f32]) -> Option<Self> {
        let (median, point_sd) = robust_stats(points)?;
        let cell_sd = robust_stats(cell_means).map(|(_, s)| s);
        Some(Self {
            median,
            point_sd,
            cell_sd,
        })
    }

    /// How far above the road a cell's mean of `n` points may lie, in units of `sigma`
    /// robust deviations of such a mean.
    pub fn tolerance(&self, n: u32, sigma: f32) -> f32 {
        let sd = match self.cell_sd {
            Some(c) => (c * c + self.point_sd * self.point_sd / n.max(1) as f32).sqrt(),
            None => self.point_sd,
        };
        sigma * sd.max(1e-6)
    }

    /// Whether a cell's mean intensity `mean_i` over `n` points lies above `reference` (the
    /// road's intensity where the cell is entered from) by more than the tolerance.
    pub fn brighter(&self, reference: f32, mean_i: f32, n: u32, sigma: f32) -> bool {
        mean_i - reference > self.tolerance(n, sigma)
    }

    /// Whether cell `st`'s mean reading is brighter than `reference` by more than `sigma`
    /// spreads of a cell's mean, judged by its ground points per scan
    /// ([`CellStats::points_per_scan`]: in a window a beam's offset is common to its scans).
    pub fn cell_brighter(&self, reference: f32, st: &CellStats, sigma: f32) -> bool {
        self.brighter(reference, st.mean_i, st.points_per_scan(), sigma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand derivation: cell spread 0.03, point spread 0.04, a cell of 4 points: the mean's
    /// spread is sqrt(0.03^2 + 0.04^2 / 4) = sqrt(0.0009 + 0.0004) = 0.036056.
    #[test]
    fn the_tolerance_is_the_spread_of_a_cells_mean() {
        let b = Brightness {
            median: 0.2,
            point_sd: 0.04,
            cell_sd: Some(0.03),
        };
        assert!((b.tolerance(4, 1.0) - 0.036056).abs() < 1e-5);
        assert!((b.tolerance(4, 2.0) - 0.072111).abs() < 1e-5);
        // One point: the point's own noise on top of the cells' spread.
        assert!((b.tolerance(1, 1.0) - 0.05).abs() < 1e-6);
        assert!(b.brighter(0.2, 0.2 + 0.037, 4, 1.0));
        assert!(!b.brighter(0.2, 0.2 + 0.035, 4, 1.0));
        let few = Brightness { cell_sd: None, ..b };
        assert_eq!(few.tolerance(4, 1.0), 0.04);
    }

    /// Returns of two surfaces that overlap (road 0.13, verge 0.19, noise 0.03 each) are not
    /// told apart by single returns within 2 deviations, but a verge cell's mean of 20 points is
    /// (the seed cells' means spread by the noise over sqrt(20): 0.0067).
    #[test]
    fn a_uniform_roads_cells_bound_a_brighter_verge() {
        let noise = |k: usize| ((k as f32 * 0.618_034).fract() - 0.5) * 0.03 * 12f32.sqrt();
        let mut points: Vec<f32> = (0..400).map(|k| 0.13 + noise(k)).collect();
        let mut cells: Vec<f32> = points
            .chunks(20)
            .map(|c| c.iter().sum::<f32>() / 20.0)
            .collect();
        let b = Brightness::from_seeds(&mut points, &mut cells).unwrap();
        assert!(b.point_sd > 0.02 && b.point_sd < 0.04, "{b:?}");
        let c = b.cell_sd.unwrap();
        assert!(c < 0.012, "{b:?}");
        assert!(b.brighter(b.median, 0.19, 20, 2.0));
        assert!(!b.brighter(b.median, 0.13, 20, 2.0));
        // Judged by the points' spread alone, the verge would pass at two deviations.
        assert!(0.19 - b.median < 2.0 * b.point_sd);
    }
}
