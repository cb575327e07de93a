//! The geometry a [`super::Labeller`] derives once from its params: the coarse zones of the
//! plane fits, the fine polar grid of the growth steps, and the lookups between them.

use super::params::LabelParams;
use super::zones::{CoarseZones, FineGrid};

/// The rotation from the grid's frame to the vehicle's (x ahead, y left), for a grid whose
/// axes lie `grid_yaw` radians from the vehicle's ([`super::preprocess::Levelled::yaw`]).
#[derive(Debug, Clone, Copy)]
pub struct ToVehicle {
    sin: f32,
    cos: f32,
}

impl ToVehicle {
    /// The rotation for a grid at `grid_yaw` (radians).
    pub fn new(grid_yaw: f32) -> Self {
        let (sin, cos) = grid_yaw.sin_cos();
        Self { sin, cos }
    }

    /// Grid coordinates in the vehicle frame: (along the axis, across it), metres.
    #[inline]
    pub fn of(&self, [gx, gy]: [f32; 2]) -> (f32, f32) {
        let (s, c) = (self.sin, self.cos);
        (c * gx - s * gy, s * gx + c * gy)
    }

    /// Vehicle-frame (levelled) coordinates `(x, y)` in the grid's frame, metres: the inverse
    /// of [`Self::of`].
    #[inline]
    pub fn to_grid(&self, x: f32, y: f32) -> [f32; 2] {
        let (s, c) = (self.sin, self.cos);
        [c * x + s * y, c * y - s * x]
    }
}

/// Coarse zones, fine grid and the lookups between them (built once per labeller).
#[derive(Debug, Clone)]
pub struct Grids {
    /// Coarse zones (one robust plane per bin).
    pub coarse: CoarseZones,
    /// Fine polar grid (cells sized to the sensor's ring spacing).
    pub fine: FineGrid,
    /// Horizontal centre (x, y) of each fine cell, metres, grid frame.
    pub centres: Vec<[f32; 2]>,
    /// Azimuth (radians) and range (metres) of each coarse bin centre.
    pub bin_centre: Vec<(f32, f32)>,
    /// For each coarse bin the bin one ring further in at the same azimuth (`u32::MAX` none).
    pub bin_inner: Vec<u32>,
    /// Coarse bin of each fine cell (the bin holding the cell's centre): a point's bin is
    /// its cell's, with no second search per point.
    pub cell_bin: Vec<u32>,
}

impl Grids {
    /// Build the grids of validated params.
    pub fn new(params: &LabelParams) -> Self {
        let coarse = CoarseZones::new(params);
        let fine = FineGrid::new(params);
        let centres = (0..fine.n_cells())
            .map(|c| fine.centre_xy(c))
            .map(|(x, y)| [x, y])
            .collect();
        let mut bin_centre = vec![(0.0, 0.0); coarse.n_bins];
        let mut bin_inner = vec![u32::MAX; coarse.n_bins];
        for k in 0..coarse.inner.len() {
            let w = (coarse.outer[k] - coarse.inner[k]) / coarse.rings[k] as f32;
            for ring in 0..coarse.rings[k] {
                for s in 0..coarse.sectors[k] {
                    let b = (coarse.offset[k] + ring * coarse.sectors[k] + s) as usize;
                    let az = (s as f32 + 0.5) * std::f32::consts::TAU / coarse.sectors[k] as f32;
                    let r = coarse.inner[k] + w * (ring as f32 + 0.5);
                    bin_centre[b] = (az, r);
                    let r_in = r - w;
                    if r_in > coarse.inner[0] {
                        bin_inner[b] = coarse.bin(r_in, az);
                    }
                }
            }
        }
        let ns = fine.sectors as usize;
        let cell_bin = (0..fine.n_cells())
            .map(|c| {
                let a = (c % ns) as f32 + 0.5;
                coarse.bin(
                    fine.centre_range(c / ns),
                    a * std::f32::consts::TAU / ns as f32,
                )
            })
            .collect();
        Self {
            coarse,
            fine,
            centres,
            bin_centre,
            bin_inner,
            cell_bin,
        }
    }
}
