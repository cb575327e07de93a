//! Per-cell statistics of the ground candidates in the fine grid: the cell's ground height
//! (lowest candidate), the spread of the candidates near it (roughness: terrain and grass are
//! rough, asphalt is smooth, a curb inside the cell is a large spread), the mean intensity and
//! the height of everything else in the cell (obstacles).

/// Statistics of one fine cell.
#[derive(Debug, Clone, Copy)]
pub struct CellStats {
    /// Points of any kind in the cell.
    pub n_all: u32,
    /// Ground candidates in the cell.
    pub n_cand: u32,
    /// Lowest candidate height, metres (levelled frame).
    pub min_z: f32,
    /// Highest point of any kind, metres.
    pub max_all: f32,
    /// Candidates within the point band above `min_z`.
    pub n_ground: u32,
    /// Mean height of those, metres.
    pub mean_z: f32,
    /// Standard deviation of their heights, metres.
    pub std_z: f32,
    /// Mean intensity of those (0 without intensity).
    pub mean_i: f32,
    /// Mean horizontal range of those, metres (0: none): where in a large far cell its
    /// ground was seen ([`Self::ground_xy`]).
    pub mean_r: f32,
    /// Spread of those heights about a plane (height against azimuth and range), metres:
    /// the road's camber and grade across a wide far cell and offsets between its rings
    /// removed, the scatter of single returns (range noise, grass) kept. Unbiased (`n - 3`
    /// degrees of freedom). Where the points lie on one ring (one laser's cone, on which
    /// such a plane explains every height), about the line along the ring (`n - 2`); 0 for
    /// fewer than 3 points; with several sources, a plane per source, pooled.
    pub res_z: f32,
    /// Degrees of freedom behind `res_z` (its squared residuals are `res_z^2 * res_dof`).
    pub res_dof: u32,
    /// Sources (scans) with ground points in the cell: 1 for one scan, up to the window's
    /// scans in a gathered cloud (0 without ground points).
    pub n_scans: u32,
    /// Steepest rise with range of the cell's ground plane (`res_z`'s), over its sources,
    /// metres per metre; NaN where no source's points give one (a single ring, fewer than
    /// 4 points): what a grade or camber does between two rings at different ranges, where
    /// a kerb between them is a steeper step.
    pub grade_r: f32,
}

impl Default for CellStats {
    fn default() -> Self {
        Self {
            n_all: 0,
            n_cand: 0,
            min_z: f32::INFINITY,
            max_all: f32::NEG_INFINITY,
            n_ground: 0,
            mean_z: 0.0,
            std_z: 0.0,
            mean_i: 0.0,
            mean_r: 0.0,
            res_z: 0.0,
            res_dof: 0,
            n_scans: 0,
            grade_r: f32::NAN,
        }
    }
}

impl CellStats {
    /// Ground points per scan: the readings whose noise a cell's mean averages out. In a
    /// window the scans read a cell with the same beams, and a beam's offset (what the
    /// levelling leaves of it) is common to them all, so several scans' points judge the
    /// cell's brightness no better than one scan's.
    pub fn points_per_scan(&self) -> u32 {
        self.n_ground / self.n_scans.max(1)
    }

    /// Where the cell's ground lies (grid frame, metres): its centre `centre` moved along
    /// its azimuth to the mean range of its ground points; the centre itself without ground
    /// points. A sparse sensor's cells are metres long radially and one ring crosses each
    /// somewhere, so on a slope the cell's mean height belongs there, not at the centre.
    #[inline]
    pub fn ground_xy(&self, centre: [f32; 2]) -> [f32; 2] {
        let rc = (centre[0] * centre[0] + centre[1] * centre[1]).sqrt();
        if self.mean_r > 0.0 && rc > 0.0 {
            let k = self.mean_r / rc;
            [centre[0] * k, centre[1] * k]
        } else {
            centre
        }
    }
}

#[cfg(test)]
impl CellStats {
    /// A test cell: `n` points, all ground candidates, at height `z` with spread `std_z`.
    pub(crate) fn level(z: f32, n: u32, std_z: f32) -> Self {
        Self {
            n_all: n,
            n_cand: n,
            min_z: z,
            max_all: z,
            n_ground: n,
            mean_z: z,
            std_z,
            mean_i: 0.0,
            mean_r: 0.0,
            res_z: std_z,
            res_dof: n.saturating_sub(3),
            n_scans: u32::from(n > 0),
            grade_r: 0.0,
        }
    }
}

/// Where the points of each source start (0 first, `len` last, ascending, no repeats): the
/// ranges `bounds[k]..bounds[k + 1]` cover every point once.
fn source_bounds(sources: &[usize], len: usize) -> Vec<usize> {
    let mut b: Vec<usize> = std::iter::once(0)
        .chain(sources.iter().map(|&s| s.min(len)))
        .chain(std::iter::once(len))
        .collect();
    b.sort_unstable();
    b.dedup();
    b
}

/// The part of each cell's sum of squares that its sources' own means explain
/// (`sum_k S_k^2 / n_k` over the sources `k`), accumulated one source at a time.
struct SourceMeans {
    sum: Vec<f32>,
    count: Vec<u32>,
    touched: Vec<u32>,
    explained: Vec<f32>,
}

impl SourceMeans {
    fn new(n_cells: usize) -> Self {
        Self {
            sum: vec![0.0; n_cells],
            count: vec![0; n_cells],
            touched: Vec::new(),
            explained: vec![0.0; n_cells],
        }
    }

    fn add(&mut self, c: usize, d: f32) {
        if self.count[c] == 0 {
            self.touched.push(c as u32);
        }
        self.count[c] += 1;
        self.sum[c] += d;
    }

    /// The current source is done: fold its means in.
    fn close(&mut self) {
        for &c in &self.touched {
            let c = c as usize;
            self.explained[c] += self.sum[c] * self.sum[c] / self.count[c] as f32;
            (self.sum[c], self.count[c]) = (0.0, 0);
        }
        self.touched.clear();
    }
}

/// The per-point columns [`cell_stats`] reads, in input order.
#[derive(Debug, Clone, Copy)]
pub struct CellInputs<'a> {
    /// Each point's fine cell (`u32::MAX`: none).
    pub cell: &'a [u32],
    /// Whether it is a ground candidate.
    pub cand: &'a [bool],
    /// Its levelled height, metres.
    pub z: &'a [f32],
    /// Its grid azimuth, radians.
    pub az: &'a [f32],
    /// Its horizontal range, metres.
    pub r: &'a [f32],
    /// Its intensity, where the intensity cues are used.
    pub intensity: Option<&'a [f32]>,
    /// Its elevation tangent in its own scan's sensor frame, where known: it tells the cells
    /// whose points lie on one ring ([`CellStats::res_z`]).
    pub elevation: Option<&'a [f32]>,
}

/// Compute the statistics of every cell from the points' columns `pts`; `band` is the
/// height above the cell's lowest candidate up to which candidates count as the cell's
/// ground (metres).
///
/// `sources` (empty for one scan) holds where each scan's points start in a cloud gathered
/// from several: `std_z` is then the ground's spread about each scan's own mean in the cell,
/// pooled over the scans. Offsets between the scans' rings in a cell (they lie at different
/// ranges, on a grade or camber) do not count; a rough surface, rough within every scan's
/// rings, does. The other statistics are over every point.
pub fn cell_stats(
    n_cells: usize,
    pts: &CellInputs<'_>,
    band: f32,
    sources: &[usize],
    out: &mut Vec<CellStats>,
) {
    let CellInputs {
        cell,
        cand,
        z,
        az,
        r,
        intensity,
        elevation,
    } = *pts;
    out.clear();
    out.resize(n_cells, CellStats::default());
    for ((&c, &is_cand), &z) in cell.iter().zip(cand).zip(z) {
        if c == u32::MAX {
            continue;
        }
        let s = &mut out[c as usize];
        s.n_all += 1;
        s.max_all = s.max_all.max(z);
        if is_cand {
            s.n_cand += 1;
            s.min_z = s.min_z.min(z);
        }
    }
    // Second pass, source by source: moments of the candidates in the band (sums kept in
    // the output fields).
    let bounds = source_bounds(sources, cell.len());
    let mut means = (bounds.len() > 2).then(|| SourceMeans::new(n_cells));
    let mut sq = vec![0f32; n_cells];
    let mut scatter = PlaneScatter::new(n_cells);
    for w in bounds.windows(2) {
        let range = w[0]..w[1];
        let points = cell[range.clone()].iter().zip(&cand[range.clone()]);
        for (i, ((&c, &is_cand), &z)) in range.clone().zip(points.zip(&z[range])) {
            if c == u32::MAX || !is_cand {
                continue;
            }
            let s = &mut out[c as usize];
            let d = z - s.min_z;
            if d <= band {
                s.n_ground += 1;
                s.mean_z += d;
                s.mean_r += r[i];
                sq[c as usize] += d * d;
                if let Some(it) = intensity {
                    s.mean_i += it[i];
                }
                if let Some(m) = means.as_mut() {
                    m.add(c as usize, d);
                }
                let e = elevation.map_or(f32::NAN, |e| e[i]);
                scatter.add(c as usize, az[i], r[i], d, e);
            }
        }
        if let Some(m) = means.as_mut() {
            m.close();
        }
        scatter.close();
    }
    for (c, (s, q)) in out.iter_mut().zip(sq).enumerate() {
        if s.n_ground > 0 {
            let n = s.n_ground as f32;
            let m = s.mean_z / n;
            s.std_z = match &means {
                Some(sm) => ((q - sm.explained[c]) / n).max(0.0).sqrt(),
                None => (q / n - m * m).max(0.0).sqrt(),
            };
            (s.res_z, s.res_dof) = (scatter.spread(c), scatter.dof[c]);
            s.grade_r = scatter.grade[c];
            s.n_scans = scatter.scans[c];
            s.mean_z = s.min_z + m;
            s.mean_i /= n;
            s.mean_r /= n;
        }
    }
}

/// The points of a cell (within one source) whose elevation tangents in the sensor frame
/// span at most this lie on one ring, one laser's cone. Measured on HDL-64E scans that no
/// floor scores (SemanticKITTI 00 frames 000003-000005, KITTI object training 000000-000005;
/// lasers recovered from the scan's order, ground points grouped by laser, 1.5 degrees of
/// azimuth and 1 m of range): one laser's points span at most 0.0010-0.0021 in 99 % of
/// groups; the recovered lasers' median tangents lie at least 0.0026 apart but for one or
/// two pairs per scan at 0.0004-0.0021 (the order yields 65-69 lasers: some are one laser
/// split in two; a real pair that close would count as one ring); the densest presets'
/// beams lie 0.0029 apart (Pandar64, 0.167 deg). A one-ring cell whose span exceeds this
/// keeps the plane, as before the rule. (`scripts/ring_spread.py` measures it.)
const RING_TANGENT: f32 = 0.002;

/// A cell's sums, within one source, for the plane of height against azimuth and range
/// (both relative to the cell's first point's, so that the sums keep their precision; set by
/// [`PlaneScatter::add`]).
#[derive(Debug, Clone, Copy, Default)]
struct ArcSums {
    k: u32,
    u0: f32,
    r0: f32,
    su: f32,
    sr: f32,
    sd: f32,
    suu: f32,
    srr: f32,
    sdd: f32,
    sur: f32,
    sud: f32,
    srd: f32,
    /// Least and greatest elevation tangent in the sensor frame (NaN: unknown).
    e_lo: f32,
    e_hi: f32,
}

impl ArcSums {
    /// Add a point at azimuth `az`, range `r` and height `d` above the cell's lowest
    /// candidate. Azimuths lie in `[0, 2 pi]` and no cell straddles 0, so the offsets need no
    /// wrapping.
    #[inline]
    fn add(&mut self, az: f32, r: f32, d: f32, e: f32) {
        self.k += 1;
        (self.e_lo, self.e_hi) = (self.e_lo.min(e), self.e_hi.max(e));
        let (u, r) = (az - self.u0, r - self.r0);
        self.su += u;
        self.sr += r;
        self.sd += d;
        self.suu += u * u;
        self.srr += r * r;
        self.sdd += d * d;
        self.sur += u * r;
        self.sud += u * d;
        self.srd += r * d;
    }

    /// Sum of squared residuals about the least-squares plane and its degrees of freedom:
    /// about the line along the ring where the points lie on one laser's cone
    /// ([`RING_TANGENT`]), about a line where they lie on one line in azimuth and range;
    /// none for fewer than 3 points; with the plane's rise with range where a plane was
    /// fitted (NaN otherwise).
    fn residual(&self) -> (f32, u32, f32) {
        let k = self.k;
        if k < 3 {
            return (0.0, 0, f32::NAN);
        }
        let n = k as f32;
        let c = |a: f32, b: f32, ab: f32| ab - a * b / n;
        let vdd = c(self.sd, self.sd, self.sdd);
        let (vuu, vrr, vur) = (
            c(self.su, self.su, self.suu),
            c(self.sr, self.sr, self.srr),
            c(self.su, self.sr, self.sur),
        );
        let (vud, vrd) = (c(self.su, self.sd, self.sud), c(self.sr, self.sd, self.srd));
        let line = |v: f32, cov: f32| if v > 1e-12 { cov * cov / v } else { 0.0 };
        // The points of one laser lie on its cone, where height is a linear function of
        // range: a plane in azimuth and range would explain every height (a blade of grass
        // or a curb's top shortens the range as much as it raises the return). The scatter
        // of one ring is its heights' about the line along it.
        if self.e_hi - self.e_lo <= RING_TANGENT {
            return ((vdd - line(vuu, vud)).max(0.0), k - 2, f32::NAN);
        }
        let det = vuu * vrr - vur * vur;
        let (explained, params, grade) = if k > 3 && det > 1e-3 * vuu * vrr && det > 0.0 {
            let b = (vud * vrr - vrd * vur) / det;
            let g = (vrd * vuu - vud * vur) / det;
            (b * vud + g * vrd, 3, g)
        } else {
            (line(vuu, vud).max(line(vrr, vrd)), 2, f32::NAN)
        };
        ((vdd - explained).max(0.0), k - params, grade)
    }
}

/// Every cell's scatter about its plane, pooled over the sources: each source's points get a
/// plane of their own (rings of different scans lie at their own ranges and offsets), their
/// squared residuals and degrees of freedom add up.
struct PlaneScatter {
    sums: Vec<ArcSums>,
    touched: Vec<u32>,
    ssr: Vec<f32>,
    dof: Vec<u32>,
    /// Sources with points in each cell.
    scans: Vec<u32>,
    /// Steepest rise of a source's plane with range in each cell (NaN: none).
    grade: Vec<f32>,
}

impl PlaneScatter {
    fn new(n_cells: usize) -> Self {
        Self {
            sums: vec![ArcSums::default(); n_cells],
            touched: Vec::new(),
            ssr: vec![0.0; n_cells],
            dof: vec![0; n_cells],
            scans: vec![0; n_cells],
            grade: vec![f32::NAN; n_cells],
        }
    }

    #[inline]
    fn add(&mut self, c: usize, az: f32, r: f32, d: f32, e: f32) {
        let s = &mut self.sums[c];
        if s.k == 0 {
            self.touched.push(c as u32);
            (s.u0, s.r0, s.e_lo, s.e_hi) = (az, r, e, e);
        }
        s.add(az, r, d, e);
    }

    /// The current source is done: fold its residuals in.
    fn close(&mut self) {
        for &c in &self.touched {
            let c = c as usize;
            let (ssr, dof, grade) = self.sums[c].residual();
            if !grade.is_nan() && !(self.grade[c].abs() >= grade.abs()) {
                self.grade[c] = grade;
            }
            self.ssr[c] += ssr;
            self.dof[c] += dof;
            self.scans[c] += 1;
            self.sums[c] = ArcSums::default();
        }
        self.touched.clear();
    }

    /// Cell `c`'s unbiased scatter, metres (0 without degrees of freedom).
    fn spread(&self, c: usize) -> f32 {
        match self.dof[c] {
            0 => 0.0,
            d => (self.ssr[c] / d as f32).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The points' columns without intensity or elevations.
    fn inputs<'a>(
        cell: &'a [u32],
        cand: &'a [bool],
        z: &'a [f32],
        az: &'a [f32],
        r: &'a [f32],
    ) -> CellInputs<'a> {
        CellInputs {
            cell,
            cand,
            z,
            az,
            r,
            intensity: None,
            elevation: None,
        }
    }

    /// One ring over grass: six returns of one laser (elevation tangent -0.1, sensor 1.8 m
    /// up), heights 0 to 5 cm, each at the range where the laser's cone reaches that height
    /// (18 m at 0, 17.5 m at 5 cm). A plane in azimuth and range explains every height; told
    /// the points' elevations the cell's scatter is about the line along the ring:
    /// 0.023523 m (numpy: least squares of the heights on azimuth, sqrt(SSR / 4)).
    #[test]
    fn one_rings_scatter_is_taken_along_the_ring() {
        let cell = vec![0u32; 6];
        let z = vec![0.0, 0.04, 0.01, 0.05, 0.0, 0.03];
        let az: Vec<f32> = (0..6).map(|i| 0.01 * i as f32).collect();
        let rr: Vec<f32> = z.iter().map(|&h: &f32| (h - 1.8) / -0.1).collect();
        let e = vec![-0.1f32; 6];
        let cand = vec![true; 6];
        let mut out = Vec::new();
        let band = 0.2;
        cell_stats(
            1,
            &CellInputs {
                elevation: Some(&e),
                ..inputs(&cell, &cand, &z, &az, &rr)
            },
            band,
            &[],
            &mut out,
        );
        assert!((out[0].res_z - 0.023523).abs() < 1e-4, "{:?}", out[0]);
        assert_eq!(out[0].res_dof, 4);
        // Without the elevations the plane hides the grass.
        cell_stats(1, &inputs(&cell, &cand, &z, &az, &rr), band, &[], &mut out);
        assert!(out[0].res_z < 1e-3, "{:?}", out[0]);
        // Two lasers' points (tangents 0.01 apart) are not one ring: the plane again.
        let two: Vec<f32> = (0..6).map(|i| -0.1 + 0.01 * (i % 2) as f32).collect();
        cell_stats(
            1,
            &CellInputs {
                elevation: Some(&two),
                ..inputs(&cell, &cand, &z, &az, &rr)
            },
            band,
            &[],
            &mut out,
        );
        assert!(out[0].res_z < 1e-3, "{:?}", out[0]);
    }

    /// Two rings of four points each, 1.5 m apart in range (10 m and 11.5 m), each flat, the
    /// far one 4.5 cm higher, azimuths 0, 0.01, 0.02, 0.03 rad: the plane rises 0.045 / 1.5
    /// = 0.03 per metre of range and explains every height (hand derivation); one ring alone
    /// gives no grade.
    #[test]
    fn a_cells_grade_is_its_planes_rise_with_range() {
        let cell = vec![0u32; 8];
        let cand = vec![true; 8];
        let z: Vec<f32> = (0..8).map(|i| if i < 4 { 0.0 } else { 0.045 }).collect();
        let az: Vec<f32> = (0..8).map(|i| 0.01 * (i % 4) as f32).collect();
        let rr: Vec<f32> = (0..8).map(|i| if i < 4 { 10.0 } else { 11.5 }).collect();
        let mut out = Vec::new();
        cell_stats(1, &inputs(&cell, &cand, &z, &az, &rr), 0.2, &[], &mut out);
        assert!((out[0].grade_r - 0.03).abs() < 1e-4, "{:?}", out[0]);
        assert!(out[0].res_z < 1e-3 && out[0].std_z > 0.02, "{:?}", out[0]);
        let c4 = &cell[..4];
        cell_stats(
            1,
            &inputs(c4, &cand[..4], &z[..4], &az[..4], &rr[..4]),
            0.2,
            &[],
            &mut out,
        );
        assert!(out[0].grade_r.is_nan(), "{:?}", out[0]);
    }

    #[test]
    fn spread_within_sources_ignores_offsets_between_them_not_roughness() {
        // Cell 0: scan A's four points at 0, scan B's four at 5 cm (two flat rings): spread
        // 2.5 cm over all, 0 within each scan. Cell 1: in both scans half at 0, half at 6
        // cm (rough within each): 3 cm either way (hand-derived population deviations).
        let cell = vec![0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 1, 1, 1, 1];
        let z = vec![
            0.0, 0.0, 0.0, 0.0, 0.0, 0.06, 0.0, 0.06, // scan A
            0.05, 0.05, 0.05, 0.05, 0.0, 0.06, 0.0, 0.06, // scan B
        ];
        let cand = vec![true; 16];
        let az = vec![0.0; 16];
        let rr = vec![10.0; 16];
        let mut out = Vec::new();
        cell_stats(2, &inputs(&cell, &cand, &z, &az, &rr), 0.2, &[], &mut out);
        assert!((out[0].std_z - 0.025).abs() < 1e-4);
        assert!((out[1].std_z - 0.03).abs() < 1e-4);
        let mut pooled = Vec::new();
        cell_stats(
            2,
            &inputs(&cell, &cand, &z, &az, &rr),
            0.2,
            &[0, 8],
            &mut pooled,
        );
        assert!(pooled[0].std_z < 1e-3, "offset rings: {}", pooled[0].std_z);
        // Each cell is read by both scans, four points each: four points per scan (alone,
        // one scan of eight).
        assert_eq!((pooled[0].n_scans, pooled[0].points_per_scan()), (2, 4));
        assert_eq!((out[0].n_scans, out[0].points_per_scan()), (1, 8));
        // The scatter about each source's own plane (here a point: one azimuth and range)
        // pools the same way: 0 for the offset rings; for the rough cell each source's
        // squared residuals 4 * 0.03^2 over 4 - 2 degrees of freedom, pooled
        // sqrt(0.0072 / 4) = 0.042426 (hand-derived).
        assert!(pooled[0].res_z < 1e-3, "offset rings: {:?}", pooled[0]);
        assert!((pooled[1].res_z - 0.042426).abs() < 1e-4, "{:?}", pooled[1]);
        let rough = pooled[1].std_z;
        assert!((rough - 0.03).abs() < 1e-4, "rough: {rough}");
        // The other statistics are over every point.
        assert!((pooled[0].mean_z - 0.025).abs() < 1e-4);
        assert_eq!((pooled[0].n_ground, pooled[1].n_ground), (8, 8));
    }

    #[test]
    fn scatter_about_the_arc_ignores_a_tilt_across_the_cell() {
        use std::f32::consts::TAU;
        // Cell 0: heights rising along the arc (a cambered road across a wide cell): spread
        // sqrt(0.0002) = 0.014142 m (population), scatter about the line 0. Cell 1: zigzag
        // 0, 2, 0, 2 cm at azimuths 0..0.03: centred u = -1.5, -0.5, 0.5, 1.5, d = -1, 1,
        // -1, 1 (cm); SSR = 4 - 2^2 / 5 = 3.2 cm^2 over n - 2 = 2: 1.264911 cm. Cell 2: a line
        // in the last sector, up to an azimuth of 2 pi: scatter 0. (Hand derivations.)
        let cell = vec![0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2];
        let az = vec![
            0.0,
            0.01,
            0.02,
            0.03,
            0.04,
            0.0,
            0.01,
            0.02,
            0.03,
            TAU - 0.015,
            TAU - 0.01,
            TAU - 0.005,
            TAU,
        ];
        let z = vec![
            0.0, 0.01, 0.02, 0.03, 0.04, 0.0, 0.02, 0.0, 0.02, 0.0, 0.01, 0.02, 0.03,
        ];
        let cand = vec![true; 13];
        let rr = vec![10.0; 13];
        let mut out = Vec::new();
        cell_stats(3, &inputs(&cell, &cand, &z, &az, &rr), 0.2, &[], &mut out);
        assert!((out[0].std_z - 0.014142).abs() < 1e-5, "{:?}", out[0]);
        assert!(out[0].res_z < 1e-4, "{:?}", out[0]);
        assert!((out[1].res_z - 0.012649).abs() < 1e-5, "{:?}", out[1]);
        assert!(out[2].res_z < 2e-4, "{:?}", out[2]);
        // Two rings of a cell on a grade, 1 cm apart in height at 10 and 10.3 m: a step
        // between rings, no scatter about the plane (about the arc alone it would be 0.5 cm).
        let cell = vec![0; 8];
        let az = vec![0.0, 0.01, 0.02, 0.03, 0.0, 0.01, 0.02, 0.03];
        let rr = vec![10.0, 10.0, 10.0, 10.0, 10.3, 10.3, 10.3, 10.3];
        let z = vec![0.0, 0.0, 0.0, 0.0, 0.01, 0.01, 0.01, 0.01];
        cell_stats(
            1,
            &inputs(&cell, &[true; 8], &z, &az, &rr),
            0.2,
            &[],
            &mut out,
        );
        assert!((out[0].std_z - 0.005).abs() < 1e-5, "{:?}", out[0]);
        assert!(out[0].res_z < 1e-4, "{:?}", out[0]);
    }

    #[test]
    fn source_bounds_cover_every_point_once() {
        assert_eq!(source_bounds(&[], 5), vec![0, 5]);
        assert_eq!(source_bounds(&[0, 3], 5), vec![0, 3, 5]);
        // Unordered, repeated or past the end: still one range per point.
        assert_eq!(source_bounds(&[3, 0, 3, 9], 5), vec![0, 3, 5]);
    }

    #[test]
    fn smooth_and_stepped_cells() {
        // Cell 0: flat at 0 with +-1 cm; cell 1: half at 0, half 12 cm up (a curb inside).
        let cell = vec![0, 0, 0, 0, 1, 1, 1, 1, 0];
        let z = vec![0.0, 0.01, -0.01, 0.0, 0.0, 0.0, 0.12, 0.12, 1.5];
        let cand = vec![true, true, true, true, true, true, true, true, false];
        let az = vec![0.0; 9];
        let rr = vec![10.0; 9];
        let mut out = Vec::new();
        cell_stats(2, &inputs(&cell, &cand, &z, &az, &rr), 0.2, &[], &mut out);
        assert_eq!(out[0].n_all, 5);
        assert_eq!(out[0].n_ground, 4);
        assert!((out[0].min_z + 0.01).abs() < 1e-6);
        assert!((out[0].mean_z - 0.0).abs() < 1e-6);
        // Heights 0, .01, -.01, 0: population std = sqrt(0.0002/4) = 0.00707.
        assert!((out[0].std_z - 0.00707).abs() < 1e-4);
        assert!((out[0].max_all - 1.5).abs() < 1e-6);
        // Half 0, half 0.12: std 0.06.
        assert!((out[1].std_z - 0.06).abs() < 1e-4);
    }

    #[test]
    fn a_cells_ground_lies_at_its_ground_points_mean_range() {
        // Cell 0 with ground points at 20.0, 20.4 and 21.2 m (mean 20.533) and a point 1 m
        // above them at 23 m (not in the band, not counted); cell 1 with no ground point.
        let cell = vec![0, 0, 0, 0, 1];
        let z = vec![0.0, 0.01, 0.0, 1.0, 0.5];
        let cand = vec![true, true, true, true, false];
        let az = vec![0.0; 5];
        let rr = vec![20.0, 20.4, 21.2, 23.0, 30.0];
        let mut out = Vec::new();
        cell_stats(2, &inputs(&cell, &cand, &z, &az, &rr), 0.2, &[], &mut out);
        assert!((out[0].mean_r - 20.533_333).abs() < 1e-4, "{:?}", out[0]);
        assert_eq!(out[1].mean_r, 0.0);
        // A centre at 22 m on the azimuth of (3, 4) moves along it to 20.533 m: (3, 4) *
        // 20.533 / 5; without ground the centre stays.
        let centre = [3.0 * 22.0 / 5.0, 4.0 * 22.0 / 5.0];
        let [x, y] = out[0].ground_xy(centre);
        assert!(
            (x - 3.0 * 20.533_333 / 5.0).abs() < 1e-4 && (y - 4.0 * 20.533_333 / 5.0).abs() < 1e-4
        );
        assert_eq!(out[1].ground_xy(centre), centre);
    }
}
