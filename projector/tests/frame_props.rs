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
