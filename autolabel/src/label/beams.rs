//! The intensity channel levelled beam by beam: a multi-beam sensor's lasers do not read
//! alike (on KITTI object frame 000004 one HDL-64E beam returns 0.00 across the lane where
//! its neighbours return 0.2-0.3, and a real sensor's returns fall off with range), so a ring
//! that reads darker or brighter than the seed road crosses the whole road and bounds its
//! growth there as a brighter verge would.
//!
//! Each ground candidate's beam is known by its elevation in the sensor's own frame
//! (`z / hypot(x, y)`: a beam is a cone there, whatever the mount's tilt), in slices of
//! `beams.slice_deg`. Neighbouring beams meet the ground at nearly the same range, so at one
//! azimuth they mostly see the same surface. A slice with candidates in enough azimuth
//! sectors is compared with the nearest such slices at least `neighbour_deg` and at most
//! `max_neighbour_deg` below and above it (other beams): its offset is the median, over the
//! sectors, of its mean intensity less its neighbours' (a surface border crosses few
//! sectors), taken off every candidate of the slice. A slice with no such neighbour (a
//! VLP-16's beams, 2 degrees apart; a VLP-32C's lowest) is levelled on the vehicle's lane
//! instead, which every beam that meets the ground crosses ahead and behind
//! ([`Levelling::anchor_alone_on_lane`]). Tried and left out (docs/protocol.md):
//! offsets chained beam to beam (they drifted by +0.3 over 30 beams on KITTI object frame
//! 000004, a border's few sectors biasing each step's median the same way), slices merged
//! into runs, offsets solved against levelled neighbours.

use super::candidates::Candidates;
use super::params::BeamParams;
use super::preprocess::Levelled;
use crate::PointCloud;

/// Reusable buffers of the levelling.
#[derive(Debug, Clone, Default)]
pub struct Levelling {
    /// The levelled intensity of each point.
    pub intensity: Vec<f32>,
    /// The offset taken off each slice (lowest slice first), for inspection.
    pub offsets: Vec<f32>,
    /// Each ground candidate's index and slice.
    slice: Vec<(u32, u32)>,
    sum: Vec<f32>,
    count: Vec<u32>,
    diffs: Vec<f32>,
    /// Slices with candidates in enough sectors but no neighbouring beam within reach.
    alone: Vec<bool>,
    /// The lane strip's candidates: slice and intensity levelled so far.
    lane: Vec<(u32, f32)>,
}

/// A point's beam in the sensor frame: its elevation tangent `z / hypot(x, y)` (a beam is a
/// cone there, whatever the mount's tilt).
#[inline]
pub fn elevation_tangent([x, y, z]: [f32; 3]) -> f32 {
    z / (x * x + y * y).sqrt()
}

/// Every point's [`elevation_tangent`], in input order.
pub fn elevation_tangents(cloud: &PointCloud) -> impl Iterator<Item = f32> + '_ {
    (0..cloud.len()).map(|i| elevation_tangent(cloud.xyz(i)))
}

/// Slices beyond this many are not levelled (a slice width far below the beams' spacing).
const MAX_SLICES: usize = 4096;

impl Levelling {
    /// Level `intensity` (the scan's channel, one value per point) using the
    /// ground candidates `cand` of the levelled scan `lev`. `elevation` is each point's
    /// elevation tangent in the sensor frame of the scan it came from ([`elevation_tangents`]
    /// of a single scan; in a window gathered from several scans of one sensor, each
    /// point's own: their beams are the same).
    pub fn compute(
        &mut self,
        intensity: &[f32],
        lev: &Levelled,
        cand: &Candidates,
        p: &BeamParams,
        elevation: &[f32],
    ) {
        self.intensity.clear();
        self.intensity.extend_from_slice(intensity);
        self.offsets.clear();
        let Some(n_slices) = self.slices(lev, cand, p, elevation) else {
            return;
        };
        let sectors = p.sectors as usize;
        self.sum.clear();
        self.sum.resize(n_slices * sectors, 0.0);
        self.count.clear();
        self.count.resize(n_slices * sectors, 0);
        let per_rad = sectors as f32 / std::f32::consts::TAU;
        for &(i, s) in &self.slice {
            let a = ((lev.az[i as usize] * per_rad) as usize).min(sectors - 1);
            let k = s as usize * sectors + a;
            self.sum[k] += intensity[i as usize];
            self.count[k] += 1;
        }
        let reach = (p.neighbour_deg / p.slice_deg).round().max(1.0) as usize;
        let limit = (p.max_neighbour_deg / p.slice_deg).round() as usize;
        self.offsets_from_neighbours(n_slices, sectors, p.min_pairs as usize, reach, limit);
        if p.lane_half_m > 0.0 && self.alone.iter().any(|&a| a) {
            self.anchor_alone_on_lane(lev, intensity, p);
        }
        for &(i, s) in &self.slice {
            self.intensity[i as usize] -= self.offsets[s as usize];
        }
    }

    /// Each ground candidate with its slice (only the candidates' intensities reach the
    /// cues) and the number of slices; None when the candidates span no elevations or too
    /// many slices.
    fn slices(
        &mut self,
        lev: &Levelled,
        cand: &Candidates,
        p: &BeamParams,
        elevation: &[f32],
    ) -> Option<usize> {
        let w = p.slice_deg.to_radians().tan();
        // Each candidate's elevation tangent (its bits in the pair's second half for now).
        self.slice.clear();
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let flags = cand.cand.iter().zip(&lev.cell);
        for (i, ((&c, &cell), &v)) in flags.zip(elevation).enumerate() {
            if c && cell != u32::MAX && v.is_finite() {
                (lo, hi) = (lo.min(v), hi.max(v));
                self.slice.push((i as u32, v.to_bits()));
            }
        }
        if hi < lo || w <= 0.0 {
            return None;
        }
        let n = ((hi - lo) / w) as usize + 1;
        if n > MAX_SLICES {
            return None;
        }
        let inv = 1.0 / w;
        for e in &mut self.slice {
            let v = (f32::from_bits(e.1) - lo) * inv;
            e.1 = (v as u32).min(n as u32 - 1);
        }
        Some(n)
    }

    /// The offsets: each slice whose candidates fill at least `min_pairs` sectors gets the
    /// median, over the sectors where it and a neighbour saw candidates, of its mean less the
    /// mean of its neighbours' there: the nearest such slices from `reach` to `limit` slices
    /// below and above (other beams; the slices in between may be the same beam); 0 with
    /// fewer such sectors. Against neighbours on both sides a smooth fall-off with range is
    /// no offset, and no offset is chained from another. Known limits: a beam next to an odd
    /// one moves by half the odd one's offset, and beams that alternate swap their levels
    /// (docs/protocol.md, with the medians of more neighbours and later passes tried).
    fn offsets_from_neighbours(
        &mut self,
        n_slices: usize,
        sectors: usize,
        min_pairs: usize,
        reach: usize,
        limit: usize,
    ) {
        let min_pairs = min_pairs.max(1);
        self.offsets.clear();
        self.offsets.resize(n_slices, 0.0);
        self.alone.clear();
        self.alone.resize(n_slices, false);
        let (sum, count) = (&self.sum, &self.count);
        let row = |s: usize| s * sectors..(s + 1) * sectors;
        let filled: Vec<bool> = (0..n_slices)
            .map(|s| count[row(s)].iter().filter(|&&c| c > 0).count() >= min_pairs)
            .collect();
        let mean = |s: usize, a: usize| {
            let k = s * sectors + a;
            (count[k] > 0).then(|| sum[k] / count[k] as f32)
        };
        for s in (0..n_slices).filter(|&s| filled[s]) {
            let below = s
                .checked_sub(reach)
                .and_then(|hi| (s.saturating_sub(limit)..=hi).rev().find(|&q| filled[q]));
            let above = (s + reach..=(s + limit).min(n_slices - 1)).find(|&q| filled[q]);
            if below.is_none() && above.is_none() {
                self.alone[s] = true;
                continue;
            }
            self.diffs.clear();
            for a in 0..sectors {
                let Some(own) = mean(s, a) else { continue };
                let around = match (
                    below.and_then(|q| mean(q, a)),
                    above.and_then(|q| mean(q, a)),
                ) {
                    (Some(x), Some(y)) => 0.5 * (x + y),
                    (Some(x), None) | (None, Some(x)) => x,
                    (None, None) => continue,
                };
                self.diffs.push(own - around);
            }
            if self.diffs.len() >= min_pairs {
                self.offsets[s] = median(&mut self.diffs);
            }
        }
    }

    /// The beams no neighbour can level (none within `max_neighbour_deg`: a VLP-16's, 2
    /// degrees apart, and a VLP-32C's lowest) are anchored on the vehicle's lane instead:
    /// every beam that meets the ground crosses the lane strip ahead and behind
    /// (`|y| <= lane_half_m` within `lane_max_range_m`), which is road on any drive, so such a
    /// slice with `lane_min_points` candidates there gets the median of their intensities
    /// less the median of all lane candidates (levelled so far) as its offset. Beams with
    /// neighbours are not touched (an HDL-64E's: where a laser's elevation in the sensor frame
    /// varies by more than a slice, a slice's lane points belong to other lasers; docs/protocol.md).
    fn anchor_alone_on_lane(&mut self, lev: &Levelled, intensity: &[f32], p: &BeamParams) {
        self.lane.clear();
        let r2 = p.lane_max_range_m * p.lane_max_range_m;
        for &(i, s) in &self.slice {
            let (x, y) = (lev.x[i as usize], lev.y[i as usize]);
            if y.abs() <= p.lane_half_m && x * x + y * y <= r2 {
                self.lane
                    .push((s, intensity[i as usize] - self.offsets[s as usize]));
            }
        }
        let min = (p.lane_min_points as usize).max(1);
        if self.lane.len() < min {
            return;
        }
        self.diffs.clear();
        self.diffs.extend(self.lane.iter().map(|e| e.1));
        let level = median(&mut self.diffs);
        self.lane
            .sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        for run in self.lane.chunk_by(|a, b| a.0 == b.0) {
            let s = run[0].0 as usize;
            if self.alone[s] && run.len() >= min {
                self.offsets[s] += run[run.len() / 2].1 - level;
            }
        }
    }
}

/// The median of `v` (not empty; reordered).
fn median(v: &mut [f32]) -> f32 {
    let m = v.len() / 2;
    let (_, x, _) = v.select_nth_unstable_by(m, f32::total_cmp);
    *x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::label::grids::Grids;
    use crate::label::mount::Mount;
    use crate::label::presets;

    /// Flat ground seen by 53 beams 0.42 degrees apart (-24 to -2.2 degrees) from 1.73 m up,
    /// 720 returns each, intensity `f(beam, range)`; the levelled intensity of each beam
    /// (mean over its points).
    fn levelled(f: impl Fn(usize, f32) -> f32) -> Vec<f32> {
        levelled_beams(53, 0.42, f, true)
    }

    /// As [`levelled`], the scan seen from 6 m further back (every point 6 m further along
    /// x, as a neighbour's points lie in a window's frame) and levelled by `elevation` of
    /// each point in its own scan's frame when `own` (else by the cloud's).
    fn levelled_moved(f: impl Fn(usize, f32) -> f32, own: bool) -> Vec<f32> {
        levelled_with(53, 0.42, f, true, 6.0, own)
    }

    /// As [`levelled`], with `n` beams `spacing` degrees apart from -24 degrees up.
    fn levelled_beams(
        n: usize,
        spacing: f32,
        f: impl Fn(usize, f32) -> f32,
        lane: bool,
    ) -> Vec<f32> {
        levelled_with(n, spacing, f, lane, 0.0, false)
    }

    fn levelled_with(
        n: usize,
        spacing: f32,
        f: impl Fn(usize, f32) -> f32,
        lane: bool,
        shift_x: f32,
        own: bool,
    ) -> Vec<f32> {
        let mut p = presets::preset("hdl-64e").unwrap();
        if !lane {
            p.beams.lane_half_m = 0.0;
        }
        let (mut x, mut y, mut z, mut it, mut beam) = (vec![], vec![], vec![], vec![], vec![]);
        for b in 0..n {
            let el = (-24.0f32 + spacing * b as f32).to_radians();
            let r = 1.73 / -el.tan();
            for k in 0..720 {
                let a = (k as f32 + 0.5) * std::f32::consts::TAU / 720.0;
                x.push(r * a.cos());
                y.push(r * a.sin());
                z.push(-1.73);
                it.push(f(b, r));
                beam.push(b);
            }
        }
        let unmoved = PointCloud::from_xyz(x.clone(), y.clone(), z.clone());
        let x = x.iter().map(|v| v + shift_x).collect();
        let cloud = PointCloud::from_xyz(x, y, z);
        let by = if own { &unmoved } else { &cloud };
        let elevation: Vec<f32> = elevation_tangents(by).collect();
        let g = Grids::new(&p);
        let mut lev = Levelled::default();
        lev.compute(&cloud, &p.preprocess, &Mount::given(&p.mount), &g);
        let mut cand = Candidates::default();
        cand.compute(&lev, &g, &p);
        let mut l = Levelling::default();
        l.compute(&it, &lev, &cand, &p.beams, &elevation);
        let mut sum = vec![(0.0f32, 0u32); n];
        for (i, &b) in beam.iter().enumerate() {
            sum[b].0 += l.intensity[i];
            sum[b].1 += 1;
        }
        sum.iter().map(|&(s, n)| s / n as f32).collect()
    }

    /// A beam that reads 0.2 darker and one 0.25 brighter than the rest (0.2) are levelled
    /// to their neighbours; the beams next to them move by half their offset (hand
    /// derivation: 0.2 - (0.2 + 0.0) / 2 = +0.1 next to the dark one, 0.2 - (0.2 + 0.45) / 2
    /// = -0.125 next to the bright one), the others keep their reading.
    #[test]
    fn a_dark_and_a_bright_beam_are_levelled_to_their_neighbours() {
        let m = levelled(|b, _| match b {
            10 => 0.0,
            15 => 0.45,
            _ => 0.2,
        });
        for (b, v) in m.iter().enumerate() {
            let want = match b {
                9 | 11 => 0.2 - 0.1,
                14 | 16 => 0.2 + 0.125,
                _ => 0.2,
            };
            assert!((v - want).abs() < 1e-4, "beam {b}: {v}, want {want}");
        }
        // Without levelling the beams differ (the test can fail).
        let raw = [0.0f32, 0.45];
        assert!(raw.iter().all(|r| (r - 0.2).abs() > 0.1));
    }

    /// Points seen from elsewhere (a neighbour's in a window) are levelled by their beams
    /// when each point's elevation in its own scan's frame is given: the dark beam reads
    /// about its neighbours' 0.2 again (0.17 here, they 0.11: the first test's levelling,
    /// within the candidates and sectors the moved cloud has); by the window's own
    /// elevations its points are spread over other slices and it keeps its 0.0.
    #[test]
    fn a_moved_scan_is_levelled_by_its_own_elevations() {
        let f = |b: usize, _: f32| if b == 10 { 0.0 } else { 0.2 };
        let own = levelled_moved(f, true);
        let window = levelled_moved(f, false);
        assert!((own[10] - 0.2).abs() < 0.04, "{:?}", &own[8..13]);
        assert!(window[10] < 0.15, "{:?}", &window[8..13]);
    }

    /// A fall-off of 0.005 per metre of range is smooth from beam to beam: within 30 m no
    /// beam is moved by more than 0.005 (the second difference of the range between beams,
    /// hand-derived: under 1 m there).
    #[test]
    fn a_smooth_fall_off_with_range_is_no_offset() {
        let f = |r: f32| 0.4 - 0.005 * r;
        let m = levelled(|_, r| f(r));
        assert_eq!(m.len(), 53);
        for (b, &mb) in m.iter().enumerate() {
            let el = (-24.0f32 + 0.42 * b as f32).to_radians();
            let r = 1.73 / -el.tan();
            if r < 30.0 {
                assert!(
                    (mb - f(r)).abs() < 0.005,
                    "beam {b} at {r} m: {mb} vs {}",
                    f(r)
                );
            }
        }
    }

    /// Beams 2 degrees apart (a VLP-16's) are farther apart than `beams.max_neighbour_deg`:
    /// no beam has a neighbour, and without the lane anchor a dark one keeps its reading;
    /// with it (the default) the dark beam, which crosses the lane strip 6 m ahead and
    /// behind, is levelled there (hand derivation: the lane's median reading is the other
    /// beams' 0.2, the dark beam's 0.0, so its offset is -0.2 and it reads 0.2), the others
    /// keep theirs.
    #[test]
    fn beams_farther_apart_than_the_bound_are_levelled_on_the_lane_only() {
        let f = |b: usize, _: f32| if b == 4 { 0.0 } else { 0.2 };
        let m = levelled_beams(10, 2.0, f, false);
        for (b, v) in m.iter().enumerate() {
            assert!((v - f(b, 0.0)).abs() < 1e-4, "beam {b}: {v}");
        }
        let m = levelled_beams(10, 2.0, f, true);
        for (b, v) in m.iter().enumerate() {
            assert!((v - 0.2).abs() < 1e-4, "beam {b}: {v}");
        }
        // 0.9 degrees apart they are levelled by their neighbours (the same beam reaches its
        // neighbours' 0.2).
        let m = levelled_beams(20, 0.9, f, false);
        assert!((m[4] - 0.2).abs() < 1e-4, "{m:?}");
    }
}
