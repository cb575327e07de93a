//! The accumulated cloud of one scan: its own points, then the static points of its
//! neighbouring scans brought into its frame by the drive's poses.

use nalgebra::{Isometry3, Matrix4};

use crate::PointCloud;

use super::align::{Alignment, Columns};
use super::free_space::RangeImage;
use super::params::AccumulateParams;

/// A scan's accumulated cloud.
#[derive(Debug, Clone)]
pub struct Gathered {
    /// The scan's points (first, in input order), then the neighbours' kept points.
    pub cloud: PointCloud,
    /// Points of the scan itself (the first `own` of `cloud`).
    pub own: usize,
    /// Where each scan's points start in `cloud` (the scan's own at 0, then each neighbour
    /// brought in), ascending: the labeller measures a cell's roughness within each scan.
    pub sources: Vec<usize>,
    /// Each point's elevation tangent (`z / hypot(x, y)`) in the sensor frame of the scan it
    /// came from: its beam, for the levelling of the intensity.
    pub elevation: Vec<f32>,
    /// Neighbour points left out as moving (in space the scan saw to be free).
    pub moving: usize,
    /// The plane `[a, b, c]` (`a + b x + c y`, metres) each neighbour was shifted down by
    /// (`accumulate.align_heights`; zeros where none was needed or found).
    pub shift_planes: Vec<[f32; 3]>,
    /// Neighbours left out because the poses put their ground apart from the scan's
    /// ([`Alignment::Apart`]): how far, metres.
    pub apart_m: Vec<f32>,
}

/// A neighbouring scan and the transform taking its points into the scan's frame.
pub type Neighbour<'a> = (&'a PointCloud, Isometry3<f64>);

/// Bring the neighbours' points into the scan's frame (shifted onto its ground with
/// `align_heights`, see [`super::align`]; a neighbour whose ground lies apart is left out)
/// and keep those at least `min_range_m` from its
/// sensor that the free-space test does not call moving. Intensity is kept when every cloud
/// has it; ring and time are dropped (they belong to one scan).
pub fn gather(
    scan: &PointCloud,
    neighbours: &[Neighbour<'_>],
    image: &RangeImage,
    p: &AccumulateParams,
) -> Gathered {
    let with_intensity =
        scan.intensity.is_some() && neighbours.iter().all(|(c, _)| c.intensity.is_some());
    // Room for every neighbour point at once: growing the columns push by push copied the
    // window's points over and over.
    let most = scan.len() + neighbours.iter().map(|(c, _)| c.len()).sum::<usize>();
    let column = |v: &[f32]| {
        let mut c = Vec::with_capacity(most);
        c.extend_from_slice(v);
        c
    };
    let mut cloud = PointCloud::from_xyz(column(&scan.x), column(&scan.y), column(&scan.z));
    let mut inten = with_intensity.then(|| column(scan.intensity.as_deref().unwrap_or_default()));
    let min_r2 = p.min_range_m * p.min_range_m;
    let mut moving = 0;
    let mut shift_planes = Vec::with_capacity(neighbours.len());
    let mut apart_m = Vec::new();
    let own_columns = p.align_heights.then(|| {
        let mut c = Columns::new();
        (0..scan.len()).for_each(|i| c.add(scan.xyz(i)));
        c
    });
    let mut qs: Vec<[f32; 3]> = Vec::new();
    let mut sources = vec![0];
    let tangent = crate::label::beams::elevation_tangent;
    let mut elevation: Vec<f32> = Vec::with_capacity(most);
    elevation.extend(crate::label::beams::elevation_tangents(scan));
    for (nb, iso) in neighbours {
        let m: Matrix4<f32> = iso.to_homogeneous().cast::<f32>();
        // Each point transformed once, for the alignment's columns and for the cloud.
        qs.clear();
        qs.extend((0..nb.len()).map(|i| {
            let [x, y, z] = nb.xyz(i);
            [
                m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z + m[(0, 3)],
                m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z + m[(1, 3)],
                m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z + m[(2, 3)],
            ]
        }));
        let alignment = own_columns.as_ref().map_or(Alignment::Keep, |own| {
            let mut c = Columns::new();
            qs.iter().for_each(|&q| c.add(q));
            own.shift_to(&c)
        });
        let shift = match alignment {
            Alignment::Shift(p) => p,
            Alignment::Keep => [0.0; 3],
            Alignment::Apart(reach) => {
                apart_m.push(reach);
                continue;
            }
        };
        shift_planes.push(shift);
        sources.push(cloud.x.len());
        for (i, &q) in qs.iter().enumerate() {
            let mut q = q;
            q[2] -= shift[0] + shift[1] * q[0] + shift[2] * q[1];
            let r2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
            // Also drops non-finite points (NaN comparisons are false).
            if !(r2 >= min_r2 && r2.is_finite()) {
                continue;
            }
            if image.sees_beyond(q) {
                moving += 1;
                continue;
            }
            cloud.x.push(q[0]);
            cloud.y.push(q[1]);
            cloud.z.push(q[2]);
            elevation.push(tangent(nb.xyz(i)));
            if let (Some(v), Some(src)) = (inten.as_mut(), nb.intensity.as_ref()) {
                v.push(src[i]);
            }
        }
    }
    cloud.intensity = inten;
    Gathered {
        cloud,
        own: scan.len(),
        sources,
        elevation,
        moving,
        shift_planes,
        apart_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn neighbours_arrive_in_the_scan_frame_beyond_min_range() {
        // With min_range_m = 10: the neighbour was taken 2 m further along x, its point
        // (10, 0, -1.7) is the scan's (12, 0, -1.7); its point at 3 m is 5 m from the
        // scan's sensor: left out.
        let scan = PointCloud::from_xyz(vec![30.0], vec![0.0], vec![-1.7]);
        let nb = PointCloud::from_xyz(vec![10.0, 3.0], vec![0.0, 0.0], vec![-1.7, -1.7]);
        let iso =
            Isometry3::from_parts(Translation3::new(2.0, 0.0, 0.0), UnitQuaternion::identity());
        let p = AccumulateParams {
            min_range_m: 10.0,
            ..Default::default()
        };
        let im = RangeImage::new(&scan, &p, 1.73);
        let g = gather(&scan, &[(&nb, iso)], &im, &p);
        assert_eq!(g.own, 1);
        assert_eq!(g.cloud.len(), 2);
        assert!((g.cloud.x[1] - 12.0).abs() < 1e-5 && g.cloud.z[1] == -1.7);
        assert!(g.cloud.intensity.is_none());
        // Each point keeps its elevation in its own scan's frame (its beam): the
        // neighbour's point was seen at 10 m (-1.7 / 10), not at the 12 m it lies at in the
        // scan's frame (-1.7 / 12).
        assert_eq!(g.elevation.len(), 2);
        assert!((g.elevation[0] - (-1.7 / 30.0)).abs() < 1e-6);
        assert!(
            (g.elevation[1] - (-1.7 / 10.0)).abs() < 1e-6,
            "{:?}",
            g.elevation
        );
    }

    #[test]
    fn a_car_that_moved_away_is_left_out() {
        // The scan sees a wall at 40 m straight ahead; the neighbour saw a car 15 m ahead
        // of the scan's sensor, on the same line of sight: the scan saw through it.
        let mut wall = PointCloud::from_xyz(vec![], vec![], vec![]);
        for i in 0..40 {
            for k in 0..20 {
                wall.x.push(40.0);
                wall.y.push(-2.0 + 0.1 * i as f32);
                wall.z.push(-0.5 + 0.1 * k as f32);
            }
        }
        let car = PointCloud::from_xyz(vec![15.0, 15.0], vec![0.0, 0.3], vec![0.0, 0.2]);
        let p = AccumulateParams::default();
        let im = RangeImage::new(&wall, &p, 1.73);
        let g = gather(&wall, &[(&car, Isometry3::identity())], &im, &p);
        assert_eq!(g.moving, 2);
        assert_eq!(g.cloud.len(), wall.len());
    }

    #[test]
    fn a_neighbour_whose_ground_lies_30_cm_off_is_left_out_and_one_4_cm_off_is_shifted() {
        // Flat ground every 0.5 m out to 40 m; the neighbour is the same ground 30 cm higher
        // (a pose error), then 4 cm higher (within what the poses are trusted to).
        let flat = |dz: f32| {
            let mut c = PointCloud::from_xyz(vec![], vec![], vec![]);
            for i in -80..80 {
                for j in -80..80 {
                    c.x.push(i as f32 * 0.5 + 0.25);
                    c.y.push(j as f32 * 0.5 + 0.25);
                    c.z.push(-1.73 + dz);
                }
            }
            c
        };
        let scan = flat(0.0);
        let p = AccumulateParams::default();
        let im = RangeImage::new(&scan, &p, 1.73);
        let far = flat(0.3);
        let g = gather(&scan, &[(&far, Isometry3::identity())], &im, &p);
        assert_eq!(g.apart_m.len(), 1);
        assert!((g.apart_m[0] - 0.3).abs() < 1e-3, "{:?}", g.apart_m);
        assert!(g.shift_planes.is_empty());
        assert_eq!(g.cloud.len(), scan.len());
        let near = flat(0.04);
        let g = gather(&scan, &[(&near, Isometry3::identity())], &im, &p);
        assert!(g.apart_m.is_empty() && (g.shift_planes[0][0] - 0.04).abs() < 1e-3);
        assert!(g.cloud.len() > scan.len());
        let moved = g.cloud.z[scan.len()..].iter();
        assert!(
            moved.clone().all(|&z| (z + 1.73).abs() < 1e-3),
            "not shifted down"
        );
    }
}
