//! The lidar labels and the camera's road mask agree: with occlusion handled (a point counts
//! only if the camera sees it, i.e. the ray from the camera centre to the point meets nothing
//! before it), at least 98% of the lidar road points that project into the image land on road
//! pixels of the mask.

use autolabel::classes;
use nalgebra::Point3;
use simulate::{render, CameraModel, Scene, SceneParams, Surface};

/// `(road points seen by the camera, of which on road pixels, occluded road points)`.
fn agreement(scene: &Scene, cam: &CameraModel, frame: usize) -> (usize, usize, usize) {
    agreement_of(
        scene,
        cam,
        frame,
        &[classes::ROAD, classes::LANE_MARKING],
        255,
    )
}

/// The same for the points of `wanted` classes and the mask value `value`.
fn agreement_of(
    scene: &Scene,
    cam: &CameraModel,
    frame: usize,
    wanted: &[u16],
    value: u8,
) -> (usize, usize, usize) {
    let scan = simulate::lidar::scan(scene, frame);
    let mask = render::render(scene, cam, frame).road_mask;
    let world_from_lidar = scene.lidar_pose(frame);
    let c = world_from_lidar * cam.centre_in_lidar();
    let (mut seen, mut on_road, mut occluded) = (0, 0, 0);
    for k in 0..scan.cloud.len() {
        let class = classes::class_of(scan.labels[k]);
        if !wanted.contains(&class) {
            continue;
        }
        let p = scan.cloud.xyz(k).map(|v| v as f64);
        let Some(pr) = cam.camera.project(p, 0.1) else {
            continue;
        };
        let (col, row) = pr.pixel();
        if !cam.camera.contains_pixel(col, row) {
            continue;
        }
        let pw = world_from_lidar * Point3::new(p[0], p[1], p[2]);
        let v = pw - c;
        let l = v.norm();
        let d = v / l;
        // Objects block when hit 5 cm before the point; the ground 0.2 m + 2% of the distance
        // before it (range noise moves road points a few millimetres under the surface, which a
        // grazing camera ray meets a few centimetres early).
        let blocked = scene
            .cast([c.x, c.y, c.z], [d.x, d.y, d.z], 0.05, l, false)
            .is_some_and(|h| match h.surface {
                Surface::Object(_) => h.t < l - 0.05,
                Surface::Ground(_) => h.t < l - (0.2 + 0.02 * l),
            });
        if blocked {
            occluded += 1;
            continue;
        }
        seen += 1;
        if mask.get_pixel(col as u32, row as u32).0[0] == value {
            on_road += 1;
        }
    }
    (seen, on_road, occluded)
}

fn check(p: &SceneParams, frames: &[usize], min_seen: usize) {
    let scene = Scene::generate(p).unwrap();
    let cam = CameraModel::new(&scene.params.camera);
    let (mut seen, mut on_road, mut occ) = (0, 0, 0);
    for &f in frames {
        let (s, r, o) = agreement(&scene, &cam, f);
        seen += s;
        on_road += r;
        occ += o;
    }
    let share = on_road as f64 / seen.max(1) as f64;
    eprintln!(
        "seed {}: {on_road} of {seen} visible road points on road pixels ({:.2}%), {occ} occluded",
        p.seed,
        100.0 * share
    );
    assert!(
        seen >= min_seen,
        "only {seen} road points seen by the camera"
    );
    assert!(
        share >= 0.98,
        "{on_road} of {seen} visible road points on road pixels ({:.2}%), {occ} occluded",
        100.0 * share
    );
}

#[test]
fn lidar_road_points_land_on_road_pixels() {
    for seed in [0, 1] {
        let mut p = SceneParams {
            seed,
            frames: 40,
            ..Default::default()
        };
        p.lidar.azimuth_steps = Some(500);
        check(&p, &[0, 37], 2000);
    }
}

#[test]
fn parking_points_land_on_void_pixels() {
    // Parking bays are void (128) in the mask: not scored, like SemanticKITTI's parking.
    let mut p = SceneParams {
        seed: 3,
        frames: 10,
        ..Default::default()
    };
    p.road.parking_probability = 1.0;
    p.lidar.azimuth_steps = Some(500);
    let scene = Scene::generate(&p).unwrap();
    let cam = CameraModel::new(&scene.params.camera);
    let (mut seen, mut on) = (0, 0);
    for f in [0, 5, 9] {
        let (s, o, _) = agreement_of(&scene, &cam, f, &[classes::PARKING], 128);
        seen += s;
        on += o;
    }
    assert!(seen >= 100, "only {seen} parking points seen");
    assert!(
        on as f64 >= 0.95 * seen as f64,
        "{on} of {seen} parking points on void pixels"
    );
    let mask = render::render(&scene, &cam, 0).road_mask;
    assert!(mask.pixels().all(|p| [0, 128, 255].contains(&p.0[0])));
}

#[test]
fn lidar_road_points_land_on_road_pixels_with_distortion_and_tilt() {
    let mut p = SceneParams {
        seed: 5,
        frames: 1,
        ..Default::default()
    };
    p.lidar.sensor = "vlp-32c".into();
    p.lidar.azimuth_steps = Some(600);
    p.lidar.tilt_deg = 2.0;
    p.camera.distortion = Some(calib::Distortion {
        k1: -0.2,
        k2: 0.05,
        p1: 0.001,
        p2: -0.001,
        k3: 0.0,
    });
    p.camera.rotation_deg = [0.5, 3.0, -2.0];
    // A camera far from the lidar (1.2 m ahead, 0.5 m lower), so occlusions differ more.
    p.camera.position = [1.2, 0.4, -0.5];
    check(&p, &[0], 300);
}

/// Opt-in: full HDL-64E scans, 640x192 images, 3 seeds x 4 frames (about 10 s in a test build).
#[test]
#[ignore]
fn consistency_full_hdl64e_three_seeds() {
    for seed in [10, 11, 12] {
        let p = SceneParams {
            seed,
            frames: 60,
            ..Default::default()
        };
        check(&p, &[0, 19, 38, 57], 12000);
    }
}
