//! Moving vehicles: their own class, seeded, moving between frames by their speed, and no
//! change at all to a drive that does not ask for them.

use autolabel::classes;
use simulate::{lidar, Family, Scene};

fn highway(moving: f64) -> Scene {
    let mut p = Family::by_name("highway").unwrap().params(100).unwrap();
    p.frames = 6;
    p.lidar.sensor = "vlp-16".into();
    p.lidar.elevations_deg = None;
    p.lidar.azimuth_steps = Some(900);
    p.objects.moving_cars = moving;
    Scene::generate(&p).unwrap()
}

/// World-frame centroid of the points of class `class` and instance `inst` in frame `i`.
fn centroid(scene: &Scene, i: usize, inst: u16) -> Option<[f64; 3]> {
    let s = lidar::scan(scene, i);
    let pose = scene.lidar_pose(i);
    let (mut sum, mut n) = ([0.0; 3], 0usize);
    for (k, &l) in s.labels.iter().enumerate() {
        if classes::class_of(l) == classes::MOVING_CAR && (l >> 16) as u16 == inst {
            let p = s.cloud.xyz(k);
            let w = pose * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            for (a, b) in sum.iter_mut().zip([w.x, w.y, w.z]) {
                *a += b;
            }
            n += 1;
        }
    }
    (n >= 20).then(|| sum.map(|v| v / n as f64))
}

#[test]
fn moving_cars_have_their_class_and_move_by_their_speed() {
    let scene = highway(8.0);
    assert!(!scene.movers.is_empty());
    let s0 = lidar::scan(&scene, 0);
    let moving = s0
        .labels
        .iter()
        .filter(|&&l| classes::class_of(l) == classes::MOVING_CAR)
        .count();
    assert!(moving > 50, "only {moving} moving-car points in frame 0");
    // Each mover's body has driven |v| * 0.5 s of centreline between frames 0 and 5; its
    // lane lies up to 12 m off the centreline of a road of radius >= 400 m, which lengthens
    // or shortens its path by up to 3 %. The points of a mover seen in a frame lie around
    // its body.
    let body = |i: usize, inst: u16| {
        let sc = scene.at_frame(i);
        sc.objects
            .items
            .iter()
            .find(|o| o.class == classes::MOVING_CAR && o.instance == inst)
            .map(|o| o.pose.translation)
    };
    let mut checked = 0;
    for m in &scene.movers {
        assert!((6.0..=14.0).contains(&m.velocity.abs()));
        let (Some(a), Some(b)) = (body(0, m.instance), body(5, m.instance)) else {
            continue;
        };
        let d = ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt() as f64;
        let want = m.velocity.abs() * 5.0 / scene.params.ego.frame_rate;
        assert!(
            (d - want).abs() < 0.03 * want,
            "mover {} moved {d:.3} m, want {want:.3}",
            m.instance
        );
        if let Some(c) = centroid(&scene, 5, m.instance) {
            let off = ((c[0] - b.x as f64).powi(2) + (c[1] - b.y as f64).powi(2)).sqrt();
            assert!(
                off < 2.5,
                "mover {}: points {off:.2} m from its body",
                m.instance
            );
            checked += 1;
        }
    }
    assert!(checked >= 1, "no mover seen in frame 5");
    // Seeded: the same scene scans to the same points.
    assert_eq!(lidar::scan(&highway(8.0), 3), lidar::scan(&scene, 3));
}

#[test]
fn no_moving_cars_leaves_the_scene_as_it_was() {
    let scene = highway(0.0);
    assert!(scene.movers.is_empty());
    assert!(matches!(scene.at_frame(2), std::borrow::Cow::Borrowed(_)));
    let toml = scene.params.to_toml().unwrap();
    assert!(!toml.contains("moving"), "{toml}");
    // Static objects do not depend on the movers' draws.
    let with = highway(8.0);
    assert_eq!(with.objects.items.len(), scene.objects.items.len());
}
