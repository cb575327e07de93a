//! Stage 3, ground cells: per fine cell the ground height, spread and intensity of its
//! candidates ([`super::roughness`]), then the ground grown over the cells from confident
//! ground near the vehicle ([`super::region_grow`]).

use super::candidates::Candidates;
use super::grids::Grids;
use super::params::LabelParams;
use super::preprocess::Levelled;
use super::region_grow;
use super::roughness::{self, CellStats};

/// The ground cells of one scan.
#[derive(Debug, Clone, Default)]
pub struct GroundCells {
    /// Statistics of each fine cell.
    pub stats: Vec<CellStats>,
    /// Cells grown as ground.
    pub ground: Vec<bool>,
}

impl GroundCells {
    /// Cell statistics and ground growth (reusing this value's buffers). `intensity` is the
    /// scan's intensity channel when the intensity cues are used for it, `elevation` each
    /// point's elevation tangent in its own scan's sensor frame where known.
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        &mut self,
        lev: &Levelled,
        cand: &Candidates,
        intensity: Option<&[f32]>,
        elevation: Option<&[f32]>,
        sources: &[usize],
        g: &Grids,
        p: &LabelParams,
    ) {
        let pts = roughness::CellInputs {
            cell: &lev.cell,
            cand: &cand.cand,
            z: &lev.z,
            az: &lev.az,
            r: &lev.r,
            intensity,
            elevation,
        };
        let band = p.grow.point_above_m;
        roughness::cell_stats(g.fine.n_cells(), &pts, band, sources, &mut self.stats);
        region_grow::grow_ground(&g.fine, &g.centres, &self.stats, &p.grow, &mut self.ground);
    }
}
