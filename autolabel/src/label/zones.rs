//! The partition around the sensor, in the levelled frame.
//!
//! - Coarse bins (Patchwork's concentric zone model): zones of rings x sectors, where one
//!   plane is fitted per bin.
//! - The fine polar grid: `fine_sectors` azimuth sectors times radial cells whose size grows
//!   with range like the spacing of the sensor's rings on flat ground (`r^2 / h * dtheta`), so
//!   that a cell sees at least one ring. Region growing, curbs and roughness work on it.
//!
//! Points are grouped per bin / cell by a counting sort (no per-point allocation).

use super::params::LabelParams;

/// `atan2(y, x)` in `[0, 2 pi]` to about 1e-5 rad, branch-free (it vectorises) and several
/// times cheaper than `f32::atan2`. `(0, 0)` gives 0.
#[inline(always)]
pub fn azimuth(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI, TAU};
    let ax = x.abs();
    let ay = y.abs();
    let mx = ax.max(ay).max(f32::MIN_POSITIVE);
    let a = ax.min(ay) / mx;
    let s = a * a;
    // Minimax polynomial for atan on [0, 1] (max error ~1e-5 rad).
    let mut r = a
        * (0.999_977_26
            + s * (-0.332_623_47
                + s * (0.193_543_46 + s * (-0.116_432_87 + s * (0.052_653_32 - s * 0.011_721_2)))));
    r = if ay > ax { FRAC_PI_2 - r } else { r };
    r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 {
        TAU - r
    } else {
        r
    }
}

/// Points grouped by bin: `order[start[b]..start[b + 1]]` are the point indices of bin `b`.
#[derive(Debug, Clone, Default)]
pub struct Buckets {
    /// Start offsets into `order`, one per bin plus one.
    pub start: Vec<u32>,
    /// Point indices, grouped by bin, each group in input order.
    pub order: Vec<u32>,
}

impl Buckets {
    /// Group the points with `bin[i] < n_bins` by their bin (`u32::MAX` = no bin).
    pub fn build(bin: &[u32], n_bins: usize) -> Self {
        let mut start = vec![0u32; n_bins + 1];
        for &b in bin {
            if (b as usize) < n_bins {
                start[b as usize + 1] += 1;
            }
        }
        for k in 0..n_bins {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; start[n_bins] as usize];
        for (i, &b) in bin.iter().enumerate() {
            if (b as usize) < n_bins {
                let f = &mut fill[b as usize];
                order[*f as usize] = i as u32;
                *f += 1;
            }
        }
        Self { start, order }
    }

    /// The point indices of bin `b`.
    #[inline]
    pub fn get(&self, b: usize) -> &[u32] {
        &self.order[self.start[b] as usize..self.start[b + 1] as usize]
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// True when there are no bins.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The coarse concentric zones.
#[derive(Debug, Clone)]
pub struct CoarseZones {
    /// Inner radius of each zone, metres.
    pub inner: Vec<f32>,
    /// Outer radius of each zone, metres.
    pub outer: Vec<f32>,
    /// Rings per zone.
    pub rings: Vec<u32>,
    /// Sectors per zone.
    pub sectors: Vec<u32>,
    /// First bin id of each zone.
    pub offset: Vec<u32>,
    /// Total number of bins.
    pub n_bins: usize,
}

impl CoarseZones {
    /// The zones of validated params.
    pub fn new(p: &LabelParams) -> Self {
        let mut inner = Vec::new();
        let mut outer = Vec::new();
        let mut rings = Vec::new();
        let mut sectors = Vec::new();
        let mut offset = Vec::new();
        let mut r = p.zones.anchor_m(p.preprocess.min_range_m);
        let mut n = 0u32;
        for z in &p.zones.zones {
            inner.push(r);
            outer.push(z.outer_m);
            rings.push(z.rings);
            sectors.push(z.sectors);
            offset.push(n);
            n += z.rings * z.sectors;
            r = z.outer_m;
        }
        Self {
            inner,
            outer,
            rings,
            sectors,
            offset,
            n_bins: n as usize,
        }
    }

    /// Bin of a point at horizontal range `r` and azimuth `az` (radians in [0, 2 pi)), or
    /// `u32::MAX` outside every zone.
    #[inline]
    pub fn bin(&self, r: f32, az: f32) -> u32 {
        for k in 0..self.inner.len() {
            if r < self.outer[k] {
                // Nearer than the first zone's inner radius: its first ring.
                if r < self.inner[k] && k > 0 {
                    return u32::MAX;
                }
                let ring = (((r - self.inner[k]) / (self.outer[k] - self.inner[k]))
                    * self.rings[k] as f32) as u32;
                let ring = ring.min(self.rings[k] - 1);
                let sec = ((az * (1.0 / std::f32::consts::TAU)) * self.sectors[k] as f32) as u32;
                let sec = sec.min(self.sectors[k] - 1);
                return self.offset[k] + ring * self.sectors[k] + sec;
            }
        }
        u32::MAX
    }

    /// Centre range of bin `b`, metres.
    pub fn centre_range(&self, b: usize) -> f32 {
        let k = self
            .offset
            .iter()
            .rposition(|&o| o as usize <= b)
            .unwrap_or(0);
        let ring = (b as u32 - self.offset[k]) / self.sectors[k];
        let w = (self.outer[k] - self.inner[k]) / self.rings[k] as f32;
        self.inner[k] + w * (ring as f32 + 0.5)
    }
}

/// The angular gap, degrees, between the two beams (elevations sorted ascending, degrees)
/// around elevation `el` (the gap of the lowest two below the lowest beam, of the highest two
/// above the highest); `None` with fewer than two beams.
pub fn ring_spacing_at(beams: &[f32], el: f32) -> Option<f32> {
    if beams.len() < 2 {
        return None;
    }
    let k = beams.partition_point(|&b| b < el).clamp(1, beams.len() - 1);
    Some(beams[k] - beams[k - 1])
}

/// The angular gap between the sensor's rings where they meet flat ground at range `r`
/// (metres), degrees: from the beam table (`beams` sorted ascending) where there is one, else
/// `zones.ring_spacing_deg`.
fn ring_spacing_on_ground(p: &LabelParams, beams: &[f32], r: f32) -> f32 {
    let h = p.mount.height_m.max(0.1);
    ring_spacing_at(beams, -(h / r).atan().to_degrees()).unwrap_or(p.zones.ring_spacing_deg)
}

/// The beam table's elevations, ascending, degrees (empty without one).
fn sorted_beams(p: &LabelParams) -> Vec<f32> {
    let mut beams = p.zones.beam_elevations_deg.clone();
    beams.sort_by(|a, b| a.total_cmp(b));
    beams
}

/// The fine polar grid.
#[derive(Debug, Clone)]
pub struct FineGrid {
    /// Radial cell edges, metres (`edges.len() - 1` radial cells).
    pub edges: Vec<f32>,
    /// Per radial cell, the gap between the sensor's rings where they meet flat ground at its
    /// centre range, radians (see `zones.beam_elevations_deg`).
    pub ring_spacing_rad: Vec<f32>,
    /// Per radial cell, the distance between consecutive rings on flat ground at its middle
    /// range (`r^2 / mount height * ring_spacing_rad`), metres.
    pub ring_gap_m: Vec<f32>,
    /// Azimuth sectors.
    pub sectors: u32,
    /// Range lookup: `lut[(r - r0) / lut_step]` = radial cell.
    lut: Vec<u16>,
    r0: f32,
    lut_step: f32,
}

impl FineGrid {
    /// Radial edges of the fine cells for these params.
    pub fn radial_edges(p: &LabelParams) -> Vec<f32> {
        let z = &p.zones;
        let h = p.mount.height_m.max(0.1);
        let beams = sorted_beams(p);
        // Inward from the anchor to the nearest kept point in the smallest cells (the range
        // cut, or the ego box's side where ground beside it is kept), then outward.
        let (cut, anchor) = (
            p.preprocess.nearest_m(),
            z.anchor_m(p.preprocess.min_range_m),
        );
        let inward = ((anchor - cut) / z.min_cell_m).ceil() as usize;
        let mut edges: Vec<f32> = (1..=inward.min(4096))
            .rev()
            .map(|k| (anchor - k as f32 * z.min_cell_m).max(cut))
            .collect();
        edges.push(anchor);
        let mut r = anchor;
        while r < p.preprocess.max_range_m && edges.len() <= 4097 {
            let spacing = ring_spacing_on_ground(p, &beams, r);
            let dtheta = spacing.to_radians() * z.ring_factor;
            let dr = (r * r / h * dtheta).clamp(z.min_cell_m, z.max_cell_m);
            r += dr;
            edges.push(r.min(p.preprocess.max_range_m));
        }
        edges
    }

    /// The grid of validated params.
    pub fn new(p: &LabelParams) -> Self {
        let edges = Self::radial_edges(p);
        let beams = sorted_beams(p);
        let ring_spacing_rad: Vec<f32> = edges
            .windows(2)
            .map(|e| ring_spacing_on_ground(p, &beams, 0.5 * (e[0] + e[1])).to_radians())
            .collect();
        let h = p.mount.height_m.max(0.1);
        let ring_gap_m = edges
            .windows(2)
            .zip(&ring_spacing_rad)
            .map(|(e, &a)| (0.5 * (e[0] + e[1])).powi(2) / h * a)
            .collect();
        let r0 = edges[0];
        let lut_step = 0.02f32;
        let last = *edges.last().unwrap_or(&r0);
        let n = ((last - r0) / lut_step).ceil() as usize + 1;
        let mut lut = vec![0u16; n];
        let mut k = 0usize;
        for (i, v) in lut.iter_mut().enumerate() {
            let r = r0 + (i as f32 + 0.5) * lut_step;
            while k + 2 < edges.len() && r >= edges[k + 1] {
                k += 1;
            }
            *v = k as u16;
        }
        Self {
            edges,
            ring_spacing_rad,
            ring_gap_m,
            sectors: p.zones.fine_sectors,
            lut,
            r0,
            lut_step,
        }
    }

    /// Number of radial cells.
    pub fn radial(&self) -> usize {
        self.edges.len() - 1
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.radial() * self.sectors as usize
    }

    /// Cell of the point `(x, y)` (grid frame, metres), or `u32::MAX` outside the grid.
    #[inline]
    pub fn cell_at(&self, x: f32, y: f32) -> u32 {
        self.cell(x.hypot(y), y.atan2(x).rem_euclid(std::f32::consts::TAU))
    }

    /// Cell of a point at range `r` and azimuth `az`, or `u32::MAX` outside the grid.
    #[inline]
    pub fn cell(&self, r: f32, az: f32) -> u32 {
        let i = ((r - self.r0) / self.lut_step) as isize;
        if i < 0 || i as usize >= self.lut.len() || r < self.r0 {
            return u32::MAX;
        }
        let ri = self.lut[i as usize] as u32;
        let s = ((az * (1.0 / std::f32::consts::TAU)) * self.sectors as f32) as u32;
        ri * self.sectors + s.min(self.sectors - 1)
    }

    /// Centre range of radial cell `ri`, metres.
    #[inline]
    pub fn centre_range(&self, ri: usize) -> f32 {
        0.5 * (self.edges[ri] + self.edges[ri + 1])
    }

    /// Radial size of radial cell `ri`, metres.
    #[inline]
    pub fn cell_size(&self, ri: usize) -> f32 {
        self.edges[ri + 1] - self.edges[ri]
    }

    /// Per radial cell, the empty cells a growth crosses in a row: `cells`, or where more,
    /// those that `rings` ring gaps span (far out a sensor's rings lie several of the largest
    /// cells apart), at most 254.
    pub fn gap_cells(&self, cells: u32, rings: f32) -> Vec<u8> {
        let least = cells.min(254) as u8;
        (0..self.radial())
            .map(|ri| {
                let span = (rings * self.ring_gap_m[ri] / self.cell_size(ri)).ceil();
                (span.clamp(0.0, 254.0) as u8).max(least)
            })
            .collect()
    }

    /// Centre `(x, y)` of cell `c` in the levelled frame, metres.
    pub fn centre_xy(&self, c: usize) -> (f32, f32) {
        let ri = c / self.sectors as usize;
        let s = c % self.sectors as usize;
        let r = self.centre_range(ri);
        let a = (s as f32 + 0.5) * std::f32::consts::TAU / self.sectors as f32;
        (r * a.cos(), r * a.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_spacing_follows_the_beam_table() {
        let beams = [-25.0, -15.639, -11.31, -8.843, -7.254];
        // Below, between and above the beams (hand values: differences of the table).
        assert_eq!(ring_spacing_at(&beams, -30.0), Some(9.361));
        assert!((ring_spacing_at(&beams, -10.0).unwrap() - 2.467).abs() < 1e-4);
        assert!((ring_spacing_at(&beams, -1.0).unwrap() - 1.589).abs() < 1e-4);
        assert_eq!(ring_spacing_at(&[1.0], 0.0), None);
    }

    #[test]
    fn azimuth_matches_atan2() {
        let mut worst = 0f32;
        for i in 0..3600 {
            let a = i as f32 * 0.1f32.to_radians() + 0.0001;
            let (y, x) = (a.sin() * 7.0, a.cos() * 7.0);
            let want = y.atan2(x).rem_euclid(std::f32::consts::TAU);
            let d = (azimuth(y, x) - want).abs();
            let d = d.min(std::f32::consts::TAU - d);
            worst = worst.max(d);
        }
        assert!(worst < 2e-4, "worst {worst}");
    }

    #[test]
    fn buckets_group_in_input_order() {
        let b = Buckets::build(&[2, 0, 2, u32::MAX, 1, 0], 3);
        assert_eq!(b.get(0), &[1, 5]);
        assert_eq!(b.get(1), &[4]);
        assert_eq!(b.get(2), &[0, 2]);
    }

    #[test]
    fn fine_cells_cover_ranges_and_grow() {
        let p = LabelParams::default();
        let g = FineGrid::new(&p);
        for w in g.edges.windows(2) {
            assert!(w[1] > w[0]);
        }
        assert!(g.cell_size(g.radial() - 1) > g.cell_size(0));
        // A point at 10 m lands in the radial cell whose edges bracket it.
        let c = g.cell(10.0, 0.5) as usize;
        let ri = c / g.sectors as usize;
        assert!(
            g.edges[ri] <= 10.0 && 10.0 < g.edges[ri + 1],
            "{} {}",
            g.edges[ri],
            g.edges[ri + 1]
        );
        let z = CoarseZones::new(&p);
        assert_eq!(z.n_bins, 16 * 2 + 32 * 4 + 54 * 4 + 32 * 4);
        // Nearer than the zones' inner radius: the first ring (the range cut is the
        // preprocessing's); beyond the last zone: none.
        assert_eq!(z.bin(1.0, 0.0), 0);
        assert_eq!(z.bin(2.8, 0.0), 0);
        assert_eq!(z.bin(130.0, 0.0), u32::MAX);
        assert!((z.centre_range(0) - (2.7 + (12.3625 - 2.7) / 4.0)).abs() < 1e-4);
    }

    /// A range cut below `zones.inner_m` moves no cell edge and no bin beyond it: the fine
    /// grid goes on inward from 2.7 m in 0.2 m cells to the cut (1.1 m: 2.5, 2.3, ... 1.3,
    /// and a last 0.2 m cell from 1.1), and points between the cut and 2.7 m fall in the
    /// first zone's first ring.
    #[test]
    fn a_nearer_range_cut_keeps_the_cells_and_zones_beyond_the_anchor() {
        // Cells inward of the cut for the ground beside the ego box aside (see below).
        let mut base = LabelParams::default();
        base.preprocess.near_ground_m = 0.0;
        let mut near = base.clone();
        near.preprocess.min_range_m = 1.1;
        let (a, b) = (FineGrid::radial_edges(&base), FineGrid::radial_edges(&near));
        let k = b.len() - a.len();
        assert_eq!(k, 8, "{:?}", &b[..10]);
        assert_eq!(&b[k..], &a[..]);
        for (i, e) in b[..k].iter().enumerate() {
            let want = 1.1 + 0.2 * i as f32;
            assert!((e - want).abs() < 1e-4, "edge {i}: {e} vs {want}");
        }
        let (za, zb) = (CoarseZones::new(&base), CoarseZones::new(&near));
        for r in [2.7f32, 5.0, 12.0, 30.0, 79.0] {
            for az in [0.1f32, 2.0, 5.0] {
                assert_eq!(za.bin(r, az), zb.bin(r, az), "{r} {az}");
            }
        }
        assert_eq!(zb.bin(1.5, 0.1), zb.bin(2.8, 0.1));
        // A cut beyond the anchor lays everything out from the cut, as before.
        let mut far = base.clone();
        far.preprocess.min_range_m = 3.0;
        assert_eq!(FineGrid::radial_edges(&far)[0], 3.0);
        assert_eq!(CoarseZones::new(&far).inner[0], 3.0);
        // With the ground beside the ego box kept, the cells go on inward to the box's side,
        // the rest unchanged.
        let kept = FineGrid::radial_edges(&LabelParams::default());
        assert!((kept[0] - 1.2).abs() < 1e-6, "{:?}", &kept[..8]);
        assert_eq!(&kept[kept.len() - a.len()..], &a[..]);
    }
}
