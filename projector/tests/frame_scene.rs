//! `project_frame` on constructed scenes: occlusion (a near wall in front of a far road), label
//! handling, dilation and bad input.

use autolabel::PointCloud;
use calib::Camera;
use nalgebra::{Matrix3, Matrix4};
use projector::{project_frame, DilateTarget, ProjectError, ProjectParams};

/// A 640x192 camera at the lidar origin looking along lidar +x (camera x = -lidar y,
/// camera y = -lidar z, camera z = lidar x), f = 360 px.
fn camera() -> Camera {
    #[rustfmt::skip]
    let t = Matrix4::new(
        0.0, -1.0, 0.0, 0.0,
        0.0, 0.0, -1.0, 0.0,
        1.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 1.0,
    );
    Camera {
        name: "image_2".into(),
        width: 640,
        height: 192,
        k: Matrix3::new(360.0, 0.0, 319.5, 0.0, 360.0, 95.5, 0.0, 0.0, 1.0),
        distortion: None,
        rect: None,
        t_cam_lidar: t,
    }
}

const WALL_X: f32 = 10.0;
const WALL_HALF_WIDTH: f32 = 2.0;
const WALL_TOP: f32 = 1.0;
const ROAD_Z: f32 = -1.7;

/// Road points (class 40) on z = -1.7 for x in [4, 16), |y| < 8, every 0.1 m; a wall (class 50)
/// at x = 10, |y| <= 2, z from the road to +1 m, every 0.05 m.
fn scene() -> (PointCloud, Vec<u32>) {
    let (mut x, mut y, mut z, mut l) = (vec![], vec![], vec![], vec![]);
    // Up to 16 m only: a flat road seen from 1.7 m with f = 360 px drops a point at depth d
    // behind the road 3.5 px lower when 3.5 / (612 / d + 3.5) > 0.1, i.e. beyond about 19.4 m
    // (the self-occlusion of slanted surfaces documented in `frame`).
    for i in 0..120 {
        for j in 0..160 {
            x.push(4.0 + i as f32 * 0.1);
            y.push(-8.0 + j as f32 * 0.1);
            z.push(ROAD_Z);
            l.push(40);
        }
    }
    for j in 0..=80 {
        for k in 0..=54 {
            x.push(WALL_X);
            y.push(-WALL_HALF_WIDTH + j as f32 * 0.05);
            z.push(ROAD_Z + k as f32 * 0.05);
            l.push(50);
        }
    }
    (PointCloud::from_xyz(x, y, z), l)
}

/// Where the ray from the camera (lidar origin) to road point `(x, y)` crosses the wall plane.
fn crossing(x: f32, y: f32) -> (f32, f32) {
    let t = WALL_X / x;
    (y * t, ROAD_Z * t)
}

#[test]
fn near_wall_hides_the_far_road_behind_it() {
    let (cloud, labels) = scene();
    let cam = camera();
    let params = ProjectParams::default();
    let off = ProjectParams {
        occlusion: false,
        ..params.clone()
    };
    let with = project_frame(&cloud, Some(&labels), &cam, &params).unwrap();
    let without = project_frame(&cloud, Some(&labels), &cam, &off).unwrap();
    assert_eq!(without.counts.occluded, 0);
    assert_eq!(with.counts.in_image, without.counts.in_image);
    assert!(with.counts.occluded > 1000, "{:?}", with.counts);

    let kept: std::collections::HashSet<u32> = with.pixels.iter().map(|p| p.index).collect();
    let in_image: Vec<u32> = without.pixels.iter().map(|p| p.index).collect();
    let (mut must_drop, mut must_keep) = (0, 0);
    for &i in &in_image {
        let (x, y, _) = (
            cloud.x[i as usize],
            cloud.y[i as usize],
            cloud.z[i as usize],
        );
        if labels[i as usize] == 50 {
            assert!(kept.contains(&i), "wall point {i} dropped");
            continue;
        }
        let (cy, cz) = crossing(x, y);
        let hidden = x > 12.0 && cy.abs() < WALL_HALF_WIDTH - 0.15 && cz < WALL_TOP - 0.15;
        let clear = x < 9.5 || cy.abs() > WALL_HALF_WIDTH + 0.3;
        if hidden {
            must_drop += 1;
            assert!(
                !kept.contains(&i),
                "road point ({x}, {y}) behind the wall was kept"
            );
        } else if clear {
            must_keep += 1;
            assert!(
                kept.contains(&i),
                "visible road point ({x}, {y}) was dropped"
            );
        }
    }
    assert!(
        must_drop > 1000 && must_keep > 5000,
        "{must_drop} {must_keep}"
    );
    // Everything dropped is road behind (or just beside the edge of) the wall.
    assert_eq!(
        with.counts.occluded + with.counts.kept,
        with.counts.in_image
    );
    assert_eq!(
        with.counts.road_points,
        with.pixels.iter().filter(|p| p.road).count()
    );
}

#[test]
fn unknown_points_go_to_neither_mask_and_other_classes_only_to_points() {
    // Three points straight ahead at different pixels: road, unknown, car; plus a lane marking.
    let cloud = PointCloud::from_xyz(
        vec![10.0, 10.0, 10.0, 10.0],
        vec![0.0, 1.0, 2.0, -1.0],
        vec![-1.0; 4],
    );
    let labels = [40u32, 0, 10 | (7 << 16), 60];
    let cam = camera();
    let p = ProjectParams {
        occlusion: false,
        ..Default::default()
    };
    let m = project_frame(&cloud, Some(&labels), &cam, &p).unwrap();
    assert_eq!(m.counts.in_image, 4);
    assert_eq!(m.counts.unknown_skipped, 1);
    assert_eq!(m.counts.kept, 3);
    assert_eq!(m.counts.road_points, 2);
    assert_eq!((m.counts.road_pixels, m.counts.point_pixels), (2, 3));
    // Point 0: (x=10, y=0, z=-1) -> u = 319.5, v = 95.5 + 36 = 131.5 -> pixel (320, 132).
    assert_eq!(m.road.get_pixel(320, 132)[0], 255);
    assert_eq!(m.points.get_pixel(320, 132)[0], 255);
    // Point 1 (unknown): u = 319.5 - 36 = 283.5 -> col 284: in no mask.
    assert_eq!(m.points.get_pixel(284, 132)[0], 0);
    // Point 2 (car, instance bits set): col 248, points only.
    assert_eq!(
        (
            m.points.get_pixel(248, 132)[0],
            m.road.get_pixel(248, 132)[0]
        ),
        (255, 0)
    );
    assert_eq!(
        m.pixels.iter().find(|q| q.index == 2).unwrap().class,
        Some(10)
    );

    let no_lane = ProjectParams {
        lane_marking_is_road: false,
        ..p.clone()
    };
    assert_eq!(
        project_frame(&cloud, Some(&labels), &cam, &no_lane)
            .unwrap()
            .counts
            .road_points,
        1
    );
    // Without labels: everything in the points mask, nothing road.
    let m = project_frame(&cloud, None, &cam, &p).unwrap();
    assert_eq!(
        (m.counts.kept, m.counts.road_pixels, m.counts.point_pixels),
        (4, 0, 4)
    );
}

#[test]
fn dilation_grows_road_disks_but_not_over_other_points() {
    // Road at (320, 132); a car point 2 px to its left: u = 319.5 - 1.5 = 318 -> col 318.
    let cloud = PointCloud::from_xyz(vec![10.0, 10.0], vec![0.0, 1.5 / 36.0], vec![-1.0; 2]);
    let labels = [40u32, 10];
    let cam = camera();
    let p = ProjectParams {
        occlusion: false,
        dilate_radius_px: 2,
        ..Default::default()
    };
    let m = project_frame(&cloud, Some(&labels), &cam, &p).unwrap();
    // Disk of radius 2 = 13 pixels, one of which (the car's pixel) is left out of the road.
    assert_eq!(m.counts.road_pixels, 12);
    assert_eq!(m.road.get_pixel(318, 132)[0], 0);
    assert_eq!(m.counts.point_pixels, 13);
    let both = ProjectParams {
        dilate: DilateTarget::Both,
        ..p
    };
    let m = project_frame(&cloud, Some(&labels), &cam, &both).unwrap();
    // The car's disk adds the pixels of its own disk outside the road disk: two 13-pixel disks 2
    // apart share 5 pixels (hand count), so 21 point pixels.
    assert_eq!((m.counts.road_pixels, m.counts.point_pixels), (12, 21));
}

#[test]
fn bad_input_is_an_error() {
    let cloud = PointCloud::from_xyz(vec![10.0; 3], vec![0.0; 3], vec![0.0; 3]);
    let cam = camera();
    let p = ProjectParams::default();
    match project_frame(&cloud, Some(&[40, 40]), &cam, &p) {
        Err(ProjectError::LabelCount {
            labels: 2,
            points: 3,
        }) => {}
        other => panic!("{other:?}"),
    }
    let mut nosize = cam.clone();
    nosize.width = 0;
    nosize.height = 0;
    let e = project_frame(&cloud, None, &nosize, &p).unwrap_err();
    assert!(e.to_string().contains("image_2"), "{e}");
    let bad = ProjectParams {
        occlusion_depth_ratio: 0.0,
        ..p
    };
    assert!(project_frame(&cloud, None, &cam, &bad).is_err());
}
