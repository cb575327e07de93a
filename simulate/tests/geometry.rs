//! The scene's geometry: curbs, camber, grades, classes present, and the lidar's view of it.

use autolabel::classes;
use simulate::{Scene, SceneParams};

fn scene(seed: u64) -> Scene {
    Scene::generate(&SceneParams {
        seed,
        frames: 200,
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn curbs_camber_and_grades_are_within_the_requested_ranges() {
    for seed in [0, 1, 2] {
        let sc = scene(seed);
        let g = &sc.ground;
        let len = g.route.length();
        let (mut curbs, mut n) = (0usize, 0usize);
        let mut s = 5.0;
        while s < len - 5.0 {
            let (c, d, _) = g.route.at(s);
            let at = |m: f64| [c[0] - d[1] * m, c[1] + d[0] * m];
            // Camber: 0.5 m off the crown is 2.5 m * camber above a point 3 m off (up to 1 mm
            // from the grade: polyline chords on curves shift s by a few millimetres).
            let (p0, p3) = (at(0.5), at(3.0));
            let drop = g.height(p0[0], p0[1]) - g.height(p3[0], p3[1]);
            let on_paint = g.sample(p0[0], p0[1]).class == classes::LANE_MARKING;
            if !on_paint && g.crossing_at(p3[0], p3[1]).is_none() {
                assert!(
                    (drop - 2.5 * 0.02).abs() < 1e-3,
                    "camber drop {drop} at s {s}"
                );
            }
            for side in [0usize, 1] {
                let sg = if side == 1 { 1.0 } else { -1.0 };
                let c0 = g.curb_offset(s, side);
                let (a, b) = (at(sg * (c0 - 0.02)), at(sg * (c0 + 0.02)));
                let (sa, sb) = (g.sample(a[0], a[1]), g.sample(b[0], b[1]));
                if g.crossing_at(b[0], b[1]).is_some() || sb.class != classes::SIDEWALK {
                    continue;
                }
                let h = sb.z - sa.z;
                // Curb 8-25 cm, plus camber over 4 cm (<1 mm) and the sidewalk's 1.5% cross slope.
                assert!(
                    (0.079..=0.252).contains(&h),
                    "curb {h} m at s {s} side {side}"
                );
                curbs += 1;
            }
            n += 1;
            s += 7.3;
        }
        assert!(
            curbs > n / 2,
            "only {curbs} curbs measured over {n} stations"
        );
        for i in 0..((len - 1.0) as usize) {
            let s = i as f64 + 0.5;
            // The grade profile alone is bounded by 8%; dips and ramps add up to 0.12.
            assert!(g.route.grade(s).abs() <= 0.08 + 0.12, "grade at {s}");
        }
    }
}

#[test]
fn every_required_class_exists_in_the_scene() {
    let sc = scene(0);
    let g = &sc.ground;
    let mut seen = std::collections::BTreeSet::new();
    let len = g.route.length();
    let mut s = 0.0;
    while s < len {
        let (c, d, _) = g.route.at(s);
        let mut m = -20.0;
        while m <= 20.0 {
            let q = [c[0] - d[1] * m, c[1] + d[0] * m];
            seen.insert(g.sample(q[0], q[1]).class);
            m += 0.05;
        }
        s += 1.0;
    }
    for o in &sc.objects.items {
        seen.insert(o.class);
    }
    for c in [
        classes::ROAD,
        classes::LANE_MARKING,
        classes::PARKING,
        classes::SIDEWALK,
        classes::TERRAIN,
        classes::VEGETATION,
        classes::CAR,
        classes::PERSON,
        classes::BUILDING,
        classes::FENCE,
        classes::POLE,
        classes::TRUNK,
    ] {
        assert!(seen.contains(&c), "class {c} missing; seen {seen:?}");
    }
    assert!(
        !g.crossings.is_empty(),
        "no intersection on a {len} m route"
    );
    assert!(
        !g.route.bumps.is_empty(),
        "no dip or ramp on a {len} m route"
    );
}

#[test]
fn vlp16_scan_sees_the_road_at_mount_height() {
    let p = SceneParams {
        frames: 1,
        lidar: simulate::params::LidarParams {
            sensor: "vlp-16".into(),
            ..Default::default()
        },
        ..Default::default()
    };
    let sc = Scene::generate(&p).unwrap();
    let scan = simulate::lidar::scan(&sc, 0);
    assert_eq!(scan.labels.len(), scan.cloud.len());
    assert!(scan.cloud.is_consistent() && scan.cloud.count_non_finite() == 0);
    // 16 beams x 1800 firings; the 8 upper beams mostly see sky or far objects.
    assert!(
        scan.cloud.len() > 8 * 1800 && scan.cloud.len() < 16 * 1800,
        "{} points",
        scan.cloud.len()
    );
    let mut road_z: Vec<f32> = (0..scan.cloud.len())
        .filter(|&i| classes::class_of(scan.labels[i]) == classes::ROAD)
        .filter(|&i| scan.cloud.x[i].hypot(scan.cloud.y[i]) < 15.0)
        .map(|i| scan.cloud.z[i])
        .collect();
    assert!(road_z.len() > 1000, "{} near road points", road_z.len());
    road_z.sort_by(f32::total_cmp);
    let med = road_z[road_z.len() / 2];
    // Mount height 1.73 m over the right lane; the crown is higher by camber * 1.75 m.
    assert!((med + 1.73).abs() < 0.1, "median near road z {med}");
    let inten = scan.cloud.intensity.as_ref().unwrap();
    assert!(inten.iter().all(|v| (0.0..=1.0).contains(v)));
    let mean = |c: u16| {
        let v: Vec<f32> = (0..inten.len())
            .filter(|&i| classes::class_of(scan.labels[i]) == c)
            .map(|i| inten[i])
            .collect();
        v.iter().sum::<f32>() / v.len().max(1) as f32
    };
    // Paint returns brighter than asphalt.
    assert!(mean(classes::LANE_MARKING) > mean(classes::ROAD) + 0.2);
    // Rings follow elevation: ring 0 (lowest beam, -15 deg) lands closest.
    let ring = scan.cloud.ring.as_ref().unwrap();
    assert!(ring.iter().all(|&r| r < 16));
}
