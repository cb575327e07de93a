//! Properties of `project_frame` on arbitrary input: never panics, counts add up, masks agree
//! with the pixel list, and occlusion only ever removes points.

use autolabel::PointCloud;
use calib::Camera;
use nalgebra::{Matrix3, Matrix4};
use projector::{project_frame, DilateTarget, ProjectParams};
use proptest::prelude::*;

fn camera() -> Camera {
    #[rustfmt::skip]
    let t = Matrix4::new(
        0.0, -1.0, 0.0, 0.05,
        0.0, 0.0, -1.0, -0.1,
        1.0, 0.0, 0.0, -0.3,
        0.0, 0.0, 0.0, 1.0,
    );
    Camera::pinhole(
        "c",
        64,
        32,
        Matrix3::new(40.0, 0.0, 31.5, 0.0, 40.0, 15.5, 0.0, 0.0, 1.0),
        t,
    )
}

fn coord() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => -30.0f32..30.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(-1e30f32),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]
    #[test]
    fn counts_add_up(
        pts in prop::collection::vec((coord(), coord(), coord(), prop::sample::select(vec![0u32, 40, 60, 10, 70 | (3 << 16)])), 0..300),
        radius in 0u32..5,
        ratio in 0.01f64..0.9,
        dilate in 0u32..3,
        both in any::<bool>(),
    ) {
        let cloud = PointCloud::from_xyz(
            pts.iter().map(|p| p.0).collect(),
            pts.iter().map(|p| p.1).collect(),
            pts.iter().map(|p| p.2).collect(),
        );
        let labels: Vec<u32> = pts.iter().map(|p| p.3).collect();
        let cam = camera();
        let params = ProjectParams {
            occlusion_radius_px: radius,
            occlusion_depth_ratio: ratio,
            dilate_radius_px: dilate,
            dilate: if both { DilateTarget::Both } else { DilateTarget::Road },
            ..Default::default()
        };
        let m = project_frame(&cloud, Some(&labels), &cam, &params).unwrap();
        let c = m.counts;
        prop_assert!(c.in_image <= c.in_front && c.in_front <= c.points);
        prop_assert_eq!(c.kept + c.occluded + c.unknown_skipped, c.in_image);
        prop_assert_eq!(c.kept, m.pixels.len());
        prop_assert!(c.road_pixels <= c.point_pixels);
        for p in &m.pixels {
            prop_assert_eq!(m.points.get_pixel(p.col, p.row)[0], 255);
            prop_assert!(!p.road || m.road.get_pixel(p.col, p.row)[0] == 255);
            prop_assert!(p.class != Some(0));
        }
        // Every road pixel is also a points pixel.
        for (r, q) in m.road.as_raw().iter().zip(m.points.as_raw()) {
            prop_assert!(*r == 0 || *q == 255);
        }
        // The filter off keeps a superset of the points.
        let off = ProjectParams { occlusion: false, ..params };
        let all = project_frame(&cloud, Some(&labels), &cam, &off).unwrap();
        prop_assert_eq!(all.counts.in_image, c.in_image);
        prop_assert_eq!(all.counts.occluded, 0);
        let kept_all: std::collections::HashSet<u32> = all.pixels.iter().map(|p| p.index).collect();
        prop_assert!(m.pixels.iter().all(|p| kept_all.contains(&p.index)));
    }
}

#[test]
fn far_road_is_not_hidden_by_nearer_road_but_by_a_car() {
    // A flat road 1.7 m below a 64x32 camera (f = 40 px), two strips (y = 0 and y = 2 m)
    // sampled every 0.5 m from 5 to 40 m: nearer road lies a few rows below farther road,
    // within the z-buffer's 3-pixel neighbourhood. A car (class 10, 1 m tall) stands at
    // (12, 2) in front of the y = 2 strip.
    let (mut x, mut y, mut z, mut l) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for side in [0.0f32, 2.0] {
        for k in 0..=70 {
            x.push(5.0 + 0.5 * k as f32);
            y.push(side);
            z.push(-1.7);
            l.push(40u32);
        }
    }
    for k in 0..=10 {
        x.push(12.0);
        y.push(2.0);
        z.push(-1.7 + 0.1 * k as f32);
        l.push(10);
    }
    let cloud = PointCloud::from_xyz(x.clone(), y.clone(), z);
    let cam = camera();
    let kept = |m: &projector::FrameMasks, side: f32, lo: f32, hi: f32| {
        m.pixels
            .iter()
            .filter(|p| {
                let i = p.index as usize;
                p.road && y[i] == side && (lo..hi).contains(&x[i])
            })
            .count()
    };
    let default = project_frame(&cloud, Some(&l), &cam, &ProjectParams::default()).unwrap();
    let all_occlude = ProjectParams {
        ground_occludes: true,
        ..Default::default()
    };
    let old = project_frame(&cloud, Some(&l), &cam, &all_occlude).unwrap();
    // With the ground in the z-buffer the far road of the free strip is dropped as "occluded"
    // by nearer road; without it, kept.
    assert_eq!(kept(&old, 0.0, 25.0, 41.0), 0);
    assert!(
        kept(&default, 0.0, 25.0, 41.0) >= 20,
        "{}",
        kept(&default, 0.0, 25.0, 41.0)
    );
    // The road behind the car (more than 10 % farther than it) stays hidden either way.
    assert_eq!(kept(&default, 2.0, 13.5, 20.0), 0);
    assert_eq!(kept(&old, 2.0, 13.5, 20.0), 0);
    assert!(kept(&default, 0.0, 13.5, 20.0) > 0);
    // Without labels every point occludes (nothing is known to be ground).
    let unlabelled = project_frame(&cloud, None, &cam, &ProjectParams::default()).unwrap();
    assert_eq!(unlabelled.counts.occluded, old.counts.occluded);
}
