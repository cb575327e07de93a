//! Height alignment: a neighbouring scan shifted vertically onto the scan's ground.
//!
//! A drive's poses register consecutive scans well horizontally, but their ground heights
//! still differ by a few centimetres (SemanticKITTI 00, frame 1 against frames 0, 2 and 3:
//! median -0.5, +2.1 and +4.3 cm over the columns both see), about the labeller's roughness
//! bound (`roughness.max_std_m`, 3 cm): rings of several scans in one cell look like grass,
//! and the accumulated labelling lost the far road (gt road at 30-40 m labelled road 57 %
//! scan by scan, 26 % accumulated). They differ in tilt too (frame 0 against frame 1: 0.3 cm
//! per metre across, 12 cm at 40 m). Per neighbour, the shift is a plane `a + b x + c y`
//! fitted to the differences of the lowest point per 1 m column between the neighbour (in
//! the scan's frame) and the scan, over the columns both see 8-40 m from the sensor whose
//! lowest point in the scan lies within 0.3 m of the scan's median column minimum there
//! (the ground), by least squares trimmed at 3 robust spreads (5 rounds): on those frames
//! the differences' spread falls from 1.5-3.5 cm about their median to 0.7-1.0 cm about
//! the plane.

use crate::label::curbs::robust_stats;

/// Column side, metres.
const COLUMN_M: f32 = 1.0;
/// Columns within this horizontal range of the sensor are compared, metres.
const OUTER_M: f32 = 40.0;
/// ... and beyond this one (the neighbours' points nearer than `min_range_m` are left out
/// anyway, but the overlap near the car is the densest), metres.
const INNER_M: f32 = 8.0;
/// A column is ground when its lowest point lies within this of the median, metres.
const GROUND_BAND_M: f32 = 0.3;
/// Fewest columns for a shift: a dense sensor's overlap holds many hundreds; a sparse
/// sensor's far rings give a few dozen to a few hundred, whose plane tilted by up to 9 cm at
/// 40 m between scans of exact poses (simulated VLP-16 tuning drives 100-104; with 50 the
/// accumulated labels there lost far road: recall beyond 30 m 53.7 -> 31.8 %).
const MIN_COLUMNS: usize = 300;
/// A plane is taken only when the kept columns lie this close to it (median absolute
/// residual), metres: scans whose ground the poses put apart by a shift and a tilt agree
/// to 7.5-9.7 mm about it (SemanticKITTI 00, pairs of frames 3-5, which no floor scores:
/// `scripts/align_scatter.py`), where columns that do not measure the same ground (a
/// sparse sensor's rings, kerbs, cars) scatter far more.
const MAX_SCATTER_M: f32 = 0.015;
/// ... and when it shifts no point within `OUTER_M` by more than this, metres: the poses
/// are trusted to this (the same pairs reach 7.2-9.7 cm); scans whose ground a confident
/// plane puts farther apart are not accumulated ([`Alignment::Apart`]).
const MAX_SHIFT_M: f32 = 0.15;
/// ... and only when it shifts some point within `OUTER_M` by at least this, metres: less
/// is the estimate's own noise, not a registration error (between scans of exact poses,
/// simulated tuning drives 100-104, it reaches up to 1.7 cm at 40 m, and the labelling
/// of the far road on sparse sensors follows such shifts).
const MIN_SHIFT_M: f32 = 0.03;
/// Fewest points a column holds in both clouds to be compared: the lowest of one or two
/// points depends on where they fall in the column (a 3 % camber spans 3 cm across it),
/// which on a sparse sensor's far rings tilted the fitted plane by centimetres at 40 m.
const MIN_POINTS: u16 = 4;

/// What [`Columns::shift_to`] found between a neighbour and the scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Alignment {
    /// Shift the neighbour down by this plane `[a, b, c]` (`a + b x + c y`, metres).
    Shift([f32; 3]),
    /// No shift: within the estimate's noise, or too little well-agreeing overlap to tell.
    Keep,
    /// A confident plane that moves some point within `OUTER_M` by more than
    /// `MAX_SHIFT_M` (this many metres): the poses put the two scans' ground apart, and
    /// the neighbour is left out.
    Apart(f32),
}

/// The lowest point of each 1 m column within `OUTER_M` of the sensor.
#[derive(Debug, Clone)]
pub struct Columns {
    min: Vec<f32>,
    count: Vec<u16>,
    side: usize,
}

impl Columns {
    /// Empty columns.
    pub fn new() -> Self {
        let side = (2.0 * OUTER_M / COLUMN_M) as usize;
        Self {
            min: vec![f32::INFINITY; side * side],
            count: vec![0; side * side],
            side,
        }
    }

    #[inline]
    fn index(&self, x: f32, y: f32) -> Option<usize> {
        let r2 = x * x + y * y;
        if !(INNER_M * INNER_M..OUTER_M * OUTER_M).contains(&r2) {
            return None;
        }
        let i = ((x + OUTER_M) / COLUMN_M) as usize;
        let j = ((y + OUTER_M) / COLUMN_M) as usize;
        (i < self.side && j < self.side).then_some(i * self.side + j)
    }

    /// Add a point.
    #[inline]
    pub fn add(&mut self, p: [f32; 3]) {
        if let Some(k) = self.index(p[0], p[1]) {
            self.count[k] = self.count[k].saturating_add(1);
            if p[2] < self.min[k] {
                self.min[k] = p[2];
            }
        }
    }

    /// The centre (x, y) of column `k`, metres.
    fn centre(&self, k: usize) -> (f32, f32) {
        let (i, j) = (k / self.side, k % self.side);
        (
            (i as f32 + 0.5) * COLUMN_M - OUTER_M,
            (j as f32 + 0.5) * COLUMN_M - OUTER_M,
        )
    }

    /// How to bring `other` onto this cloud's ground: a plane fitted to the differences
    /// `other - self` over the columns both hold whose minimum here lies within
    /// `GROUND_BAND_M` of this cloud's median column minimum, each holding `MIN_POINTS`
    /// points in both. [`Alignment::Keep`] with fewer than `MIN_COLUMNS` such columns, a
    /// degenerate spread of them, a scatter above `MAX_SCATTER_M` or a shift below
    /// `MIN_SHIFT_M`.
    pub fn shift_to(&self, other: &Columns) -> Alignment {
        let mut own: Vec<f32> = self.min.iter().copied().filter(|v| v.is_finite()).collect();
        let Some((ground, _)) = (own.len() >= MIN_COLUMNS)
            .then(|| robust_stats(&mut own))
            .flatten()
        else {
            return Alignment::Keep;
        };
        let d: Vec<(f32, f32, f32)> = (0..self.min.len())
            .filter(|&k| {
                let (a, b) = (self.min[k], other.min[k]);
                self.count[k].min(other.count[k]) >= MIN_POINTS
                    && a.is_finite()
                    && b.is_finite()
                    && (a - ground).abs() <= GROUND_BAND_M
            })
            .map(|k| {
                let (x, y) = self.centre(k);
                (x, y, other.min[k] - self.min[k])
            })
            .collect();
        let Some((p, scatter)) = trimmed_plane(&d) else {
            return Alignment::Keep;
        };
        let reach = p[0].abs() + OUTER_M * (p[1] * p[1] + p[2] * p[2]).sqrt();
        if scatter > MAX_SCATTER_M || reach < MIN_SHIFT_M {
            Alignment::Keep
        } else if reach > MAX_SHIFT_M {
            Alignment::Apart(reach)
        } else {
            Alignment::Shift(p)
        }
    }
}

/// Least-squares plane `z = a + b x + c y` through `pts`, refitted 5 times without the
/// points farther from it than 3 robust spreads (1.4826 x median absolute residual), and
/// the median absolute residual of the points it was fitted to.
fn trimmed_plane(pts: &[(f32, f32, f32)]) -> Option<([f32; 3], f32)> {
    let mut keep = vec![true; pts.len()];
    let mut plane = None;
    for _ in 0..5 {
        let n = keep.iter().filter(|&&k| k).count();
        if n < MIN_COLUMNS {
            return plane;
        }
        let mut a = [[0f64; 3]; 3];
        let mut r = [0f64; 3];
        for (&(x, y, z), _) in pts.iter().zip(&keep).filter(|(_, &k)| k) {
            let v = [1.0, x as f64, y as f64];
            for i in 0..3 {
                for j in 0..3 {
                    a[i][j] += v[i] * v[j];
                }
                r[i] += v[i] * z as f64;
            }
        }
        let p = solve3(a, r)?;
        let res: Vec<f32> = pts
            .iter()
            .map(|&(x, y, z)| z - (p[0] + p[1] * x + p[2] * y))
            .collect();
        let mut abs: Vec<f32> = res
            .iter()
            .zip(&keep)
            .filter(|(_, &k)| k)
            .map(|(r, _)| r.abs())
            .collect();
        let mid = abs.len() / 2;
        let mad = *abs.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
        let bound = 3.0 * 1.4826 * mad.max(1e-4);
        keep = res.iter().map(|r| r.abs() <= bound).collect();
        plane = Some((p, mad));
    }
    plane
}

/// Solve the 3 x 3 system by Cramer's rule (`None` when singular).
fn solve3(a: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f32; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    if d.abs() < 1e-9 {
        return None;
    }
    let mut out = [0f32; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let mut m = a;
        for row in 0..3 {
            m[row][c] = r[row];
        }
        *o = (det(m) / d) as f32;
    }
    Some(out)
}

impl Default for Columns {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ground(z: impl Fn(f32, f32) -> f32) -> Columns {
        let mut c = Columns::new();
        for i in -80..80 {
            for j in -80..80 {
                let (x, y) = (i as f32 * 0.5 + 0.25, j as f32 * 0.5 + 0.25);
                c.add([x, y, z(x, y)]);
            }
        }
        c
    }

    #[test]
    fn a_neighbour_4_cm_high_and_tilted_is_brought_onto_the_ground_whatever_stands_on_it() {
        // A graded road (1 %), the neighbour 4 cm higher and rolled by 0.11 degrees (0.2 cm
        // per metre across); the scan sees a wall of columns 2 m high (not ground) that the
        // neighbour does not (left out), and the neighbour a car 1 m high in 6 columns the
        // scan sees as ground (trimmed).
        let road = |x: f32, _y: f32| -1.73 + 0.01 * x;
        let mut scan = ground(road);
        for j in 0..40 {
            scan.add([20.5, j as f32 * 0.5 - 10.0, 0.5]);
        }
        let mut nb = ground(|x, y| road(x, y) + 0.04 + 0.002 * y);
        for k in 0..6 {
            let (x, y) = (12.5 + k as f32, 3.5);
            let at = nb.index(x, y).unwrap();
            nb.min[at] = road(x, y) + 1.0;
        }
        let Alignment::Shift(p) = scan.shift_to(&nb) else {
            panic!("no shift");
        };
        // Within 2 mm: the lowest of a column's 4 points sits where the grade and the roll
        // put it, a millimetre apart between the two clouds.
        assert!(
            (p[0] - 0.04).abs() < 2e-3 && p[1].abs() < 1e-4 && (p[2] - 0.002).abs() < 1e-4,
            "{p:?}"
        );
        // Exact poses: no shift (below the estimate's noise); 25 cm apart: the poses do not
        // hold, the neighbour is apart.
        assert_eq!(scan.shift_to(&ground(road)), Alignment::Keep);
        let Alignment::Apart(reach) = scan.shift_to(&ground(|x, y| road(x, y) + 0.25)) else {
            panic!("not apart");
        };
        assert!((reach - 0.25).abs() < 2e-3, "{reach}");
        // Too little overlap: no shift.
        let mut far = Columns::new();
        far.add([30.0, 0.0, -1.7]);
        assert_eq!(scan.shift_to(&far), Alignment::Keep);
        // Columns of fewer than 4 points (a sparse sensor's far ring) are not compared.
        let sparse = ground(|x, y| road(x, y) + 0.04);
        let mut thin = Columns::new();
        for (k, &z) in sparse.min.iter().enumerate() {
            if z.is_finite() {
                let (x, y) = sparse.centre(k);
                thin.add([x, y, z]);
            }
        }
        assert_eq!(scan.shift_to(&thin), Alignment::Keep);
        assert_eq!(Columns::new().shift_to(&nb), Alignment::Keep);
    }
}
