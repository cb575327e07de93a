//! Scene families: each family's scans carry the ground-truth classes it promises, the mount
//! is drawn within its ranges, and the zero-intensity switch empties the channel.

use autolabel::classes;
use simulate::family::{MAX_TILT_DEG, MOUNT_HEIGHT_M};
use simulate::{lidar, Family, Scene, SceneParams, FAMILY_NAMES};

/// A scene of `family` for `seed`, one frame from a VLP-16 (quick to scan).
fn scene(family: &str, seed: u64) -> Scene {
    let mut p = Family::by_name(family).unwrap().params(seed).unwrap();
    p.frames = 1;
    p.lidar.sensor = "vlp-16".into();
    Scene::generate(&p).unwrap()
}

/// World position and class of every point of frame 0.
fn world_points(sc: &Scene) -> Vec<([f64; 3], u16)> {
    let s = lidar::scan(sc, 0);
    let pose = sc.lidar_pose(0);
    (0..s.cloud.len())
        .map(|k| {
            let q = s.cloud.xyz(k);
            let w = pose * nalgebra::Point3::new(q[0] as f64, q[1] as f64, q[2] as f64);
            ([w.x, w.y, w.z], classes::class_of(s.labels[k]))
        })
        .collect()
}

#[test]
fn every_family_draws_its_mount_within_range_and_round_trips_through_toml() {
    for name in FAMILY_NAMES {
        for seed in 0..12 {
            let p = Family::by_name(name).unwrap().params(seed).unwrap();
            assert_eq!(p.family.as_deref(), Some(name));
            let l = &p.lidar;
            assert!(
                (MOUNT_HEIGHT_M[0]..=MOUNT_HEIGHT_M[1]).contains(&l.mount_height),
                "{name} {seed}: mount {}",
                l.mount_height
            );
            let tilt = l.tilt_deg.hypot(l.roll_deg);
            assert!(tilt <= MAX_TILT_DEG + 1e-9, "{name} {seed}: tilt {tilt}");
            let back: SceneParams = toml::from_str(&p.to_toml().unwrap()).unwrap();
            assert_eq!(back, p, "{name} {seed}");
        }
    }
    let e = Family::by_name("suburb").unwrap_err().to_string();
    assert!(e.contains("suburb") && e.contains("highway"), "{e}");
}

#[test]
fn families_draw_different_mounts_per_seed() {
    let h: Vec<f64> = (0..6)
        .map(|s| Family::Urban.params(s).unwrap().lidar.mount_height)
        .collect();
    assert!(h.windows(2).any(|w| (w[0] - w[1]).abs() > 0.05), "{h:?}");
}

#[test]
fn highway_has_guard_rails_above_the_ground_and_no_sidewalk() {
    let sc = scene("highway", 3);
    let pts = world_points(&sc);
    assert!(pts.iter().all(|(_, c)| *c != classes::SIDEWALK));
    assert!(pts.iter().all(|(_, c)| *c != classes::PARKING));
    let rails: Vec<f64> = pts
        .iter()
        .filter(|(_, c)| *c == classes::FENCE)
        .map(|(w, _)| w[2] - sc.ground.height(w[0], w[1]))
        .collect();
    assert!(rails.len() > 50, "{} guard rail points", rails.len());
    let above = rails.iter().filter(|&&h| h > 0.2).count();
    assert!(above * 10 >= rails.len() * 9, "{above} of {}", rails.len());
    // Road points reach well beyond one lane: the carriageway is 2-3 lanes plus a shoulder.
    let widest = pts
        .iter()
        .filter(|(_, c)| *c == classes::ROAD)
        .map(|(w, _)| sc.ground.coord(w[0], w[1]).n.abs())
        .fold(0.0, f64::max);
    assert!(widest > 9.0, "road reaches {widest} m from the centreline");
}

#[test]
fn rural_terrain_is_flush_with_the_road_edge() {
    let sc = scene("rural", 5);
    let g = &sc.ground;
    let pts = world_points(&sc);
    assert!(pts.iter().all(|(_, c)| *c != classes::SIDEWALK));
    let mut near = 0;
    for (w, c) in &pts {
        let rc = g.coord(w[0], w[1]);
        let beyond = rc.n.abs() - g.half_width;
        if *c != classes::TERRAIN || !(0.0..0.5).contains(&beyond) {
            continue;
        }
        let (o, d, _) = g.route.at(rc.s);
        let m = rc.n.signum() * (g.half_width - 0.01);
        let edge = g.height(o[0] - d[1] * m, o[1] + d[0] * m);
        let dz = g.height(w[0], w[1]) - edge;
        assert!(
            dz.abs() < 0.05,
            "terrain {dz} m off the road edge at s {}",
            rc.s
        );
        near += 1;
    }
    assert!(
        near > 20,
        "{near} terrain points within 0.5 m of the road edge"
    );
}

/// Without range noise, every return from grass lies in the sward (drawn uniformly up to its
/// top: mean about half its height; the soil under a grazing ray's return is not the soil
/// where the ray would have met it, so a few centimetres of the terrain's roughness are
/// allowed), every return from the road on it.
#[test]
fn grass_returns_scatter_through_the_sward_and_road_returns_do_not() {
    let mut p = Family::by_name("rural").unwrap().params(5).unwrap();
    p.frames = 1;
    p.lidar.sensor = "vlp-16".into();
    p.lidar.range_noise = Some(0.0);
    let h = p.road.grass_height;
    assert!((0.02..=0.10).contains(&h), "drawn sward {h} m");
    let sc = Scene::generate(&p).unwrap();
    let slack = 2.0 * p.road.terrain_roughness;
    let (mut rise, mut n, mut outside) = (0.0, 0usize, 0usize);
    for (w, c) in world_points(&sc) {
        let dz = w[2] - sc.ground.height(w[0], w[1]);
        if c == classes::TERRAIN {
            outside += usize::from(!(-slack..=h + slack).contains(&dz));
            rise += dz;
            n += 1;
        } else if c == classes::ROAD {
            assert!(dz.abs() < 1e-3, "road return {dz} m off the road");
        }
    }
    assert!(n > 1000, "{n} grass returns");
    assert!(
        outside * 100 <= n,
        "{outside} of {n} grass returns outside the sward"
    );
    let mean = rise / n as f64;
    assert!(
        (mean - h / 2.0).abs() < 0.2 * h,
        "mean rise {mean} m, sward {h} m"
    );
}

/// A return from grass comes from a blade on the laser's ray, as every return does: each
/// point's elevation in the lidar frame is its laser's (a return lifted off its ray by the
/// blade's height, as an earlier model drew it, breaks this by up to a degree on a VLP-16's
/// low lasers; such points give a single ring's cell a scatter of heights that real sparse
/// rings never show).
#[test]
fn every_return_lies_on_its_lasers_ray() {
    let mut p = Family::by_name("rural").unwrap().params(5).unwrap();
    p.frames = 1;
    p.lidar.sensor = "vlp-16".into();
    let sc = Scene::generate(&p).unwrap();
    let mut el = sc.params.lidar.elevations_deg.clone().unwrap();
    el.sort_by(f64::total_cmp);
    let s = lidar::scan(&sc, 0);
    let ring = s.cloud.ring.as_ref().unwrap();
    let mut grass = 0;
    for k in 0..s.cloud.len() {
        let [x, y, z] = s.cloud.xyz(k).map(f64::from);
        let e = z.atan2(x.hypot(y)).to_degrees();
        let want = el[ring[k] as usize];
        assert!(
            (e - want).abs() < 1e-3,
            "point {k} ({}) at elevation {e} deg, its laser's {want}",
            classes::class_of(s.labels[k])
        );
        grass += usize::from(classes::class_of(s.labels[k]) == classes::TERRAIN);
    }
    assert!(grass > 1000, "{grass} grass returns");
}

#[test]
fn urban_has_sidewalks_behind_lowered_curbs() {
    let sc = scene("urban", 1);
    let g = &sc.ground;
    let pts = world_points(&sc);
    let lowered = pts
        .iter()
        .filter(|(w, c)| {
            let rc = g.coord(w[0], w[1]);
            *c == classes::SIDEWALK
                && g.crossing_at(w[0], w[1]).is_none()
                && g.side_at(rc.s, (rc.n > 0.0) as usize).0 < 0.03
        })
        .count();
    assert!(
        lowered > 20,
        "{lowered} sidewalk points behind curbs under 3 cm"
    );
    let low = (0..g.blocks.len())
        .flat_map(|k| g.blocks[k])
        .filter(|b| (0.03..0.08).contains(&b.curb))
        .count();
    assert!(low > 0, "no low curb (3-8 cm) in the layout");
}

#[test]
fn offroad_is_gravel_and_terrain_without_road() {
    let sc = scene("offroad", 2);
    let pts = world_points(&sc);
    let n = |k: u16| pts.iter().filter(|(_, c)| *c == k).count();
    assert_eq!(n(classes::ROAD) + n(classes::LANE_MARKING), 0);
    assert!(
        n(classes::OTHER_GROUND) > 200,
        "{}",
        n(classes::OTHER_GROUND)
    );
    assert!(n(classes::TERRAIN) > 200, "{}", n(classes::TERRAIN));
}

#[test]
fn hills_reach_steep_grades() {
    let steepest = (0..3)
        .map(|seed| {
            let sc = scene("hills", seed);
            let r = &sc.ground.route;
            (0..(r.length() as usize))
                .map(|s| r.grade(s as f64).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    assert!(steepest > 0.06, "steepest grade {steepest}");
}

#[test]
fn zero_intensity_writes_only_zeros_and_keeps_the_geometry() {
    let mut p = Family::Rural.params(7).unwrap();
    p.frames = 1;
    p.lidar.sensor = "vlp-16".into();
    let a = lidar::scan(&Scene::generate(&p).unwrap(), 0);
    p.lidar.zero_intensity = true;
    let b = lidar::scan(&Scene::generate(&p).unwrap(), 0);
    let ia = a.cloud.intensity.as_ref().unwrap();
    let ib = b.cloud.intensity.as_ref().unwrap();
    assert!(ia.iter().any(|&v| v > 0.0));
    assert!(ib.iter().all(|&v| v == 0.0));
    assert_eq!((a.cloud.x, a.labels), (b.cloud.x, b.labels));
}

#[test]
fn every_matrix_sensor_scans_every_family() {
    for name in FAMILY_NAMES {
        for sensor in ["hdl-64e", "vlp-16", "vlp-32c", "os1-64"] {
            let mut p = Family::by_name(name).unwrap().params(11).unwrap();
            p.frames = 1;
            p.lidar.sensor = sensor.into();
            p.lidar.azimuth_steps = Some(360);
            let s = lidar::scan(&Scene::generate(&p).unwrap(), 0);
            let ground = s
                .labels
                .iter()
                .filter(|&&l| classes::is_ground(classes::class_of(l)))
                .count();
            assert!(ground > 500, "{name} {sensor}: {ground} ground points");
        }
    }
}

#[test]
fn urban_driveways_lower_the_curb_to_nearly_flush() {
    let sc = scene("urban", 4);
    let g = &sc.ground;
    assert!(!g.driveways.is_empty());
    let mut measured = 0;
    for d in &g.driveways {
        let s = d.s0 + 0.5 * d.length;
        let (curb, sidewalk, _) = g.side_at(s, d.side);
        if sidewalk < 0.5 || g.crossings.iter().any(|c| (c.s - s).abs() < 20.0) {
            continue;
        }
        let sg = if d.side == 1 { 1.0 } else { -1.0 };
        let c0 = g.curb_offset(s, d.side);
        let (o, dir, _) = g.route.at(s);
        let at = |m: f64| g.sample(o[0] - dir[1] * sg * m, o[1] + dir[0] * sg * m);
        let (road, walk) = (at(c0 - 0.02), at(c0 + 0.02));
        assert_eq!(walk.class, classes::SIDEWALK);
        assert!(curb <= 0.03 + 1e-9, "curb {curb} in a driveway");
        assert!(
            walk.z - road.z < 0.035,
            "step {} m at s {s}",
            walk.z - road.z
        );
        measured += 1;
    }
    assert!(measured > 3, "{measured} driveways measured");
}

/// The beams' gains: with `beam_gain_sd` 0 every ring reads the road alike (up to the noise),
/// with it on the rings' road readings spread by about the drawn spread (each beam's gain
/// `max(0, 1 + sd * N(0, 1))`), the same in every frame, and the geometry is unchanged.
#[test]
fn beam_gains_spread_the_rings_readings_and_keep_the_geometry() {
    let ring_road_means = |sd: f64, frame: usize| {
        let mut p = Family::Highway.params(7).unwrap();
        p.frames = 2;
        p.lidar.sensor = "vlp-16".into();
        p.lidar.beam_gain_sd = sd;
        let s = lidar::scan(&Scene::generate(&p).unwrap(), frame);
        let (it, ring) = (s.cloud.intensity.unwrap(), s.cloud.ring.unwrap());
        let mut sum = [(0.0f64, 0usize); 16];
        for ((&i, &r), &l) in it.iter().zip(&ring).zip(&s.labels) {
            if l & 0xFFFF == 40 {
                sum[r as usize].0 += i as f64;
                sum[r as usize].1 += 1;
            }
        }
        let m: Vec<f64> = sum
            .iter()
            .filter(|s| s.1 > 50)
            .map(|s| s.0 / s.1 as f64)
            .collect();
        (m, s.cloud.x)
    };
    // Each ring's gain as seen: its road reading over the same ring's without gains (the
    // incidence angle's trend from ring to ring divided out).
    let ratios = |g: &[f64], f: &[f64]| g.iter().zip(f).map(|(a, b)| a / b).collect::<Vec<_>>();
    let spread = |m: &[f64]| {
        let mean = m.iter().sum::<f64>() / m.len() as f64;
        (m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m.len() as f64).sqrt()
    };
    let (flat, xa) = ring_road_means(0.0, 0);
    let (gained, xb) = ring_road_means(0.3, 0);
    let (flat1, _) = ring_road_means(0.0, 1);
    let (gained1, _) = ring_road_means(0.3, 1);
    assert!(
        flat.len() >= 6 && flat.len() == gained.len(),
        "{flat:?} {gained:?}"
    );
    let (r0, r1) = (ratios(&gained, &flat), ratios(&gained1, &flat1));
    // Drawn with spread 0.3, the eight rings' gains spread by 0.13 here; none without.
    assert!(spread(&r0) > 0.08, "gains seen: {r0:?}");
    assert!(spread(&ratios(&flat, &flat)) < 1e-12);
    // The same gains in the next frame.
    for (a, b) in r0.iter().zip(&r1) {
        assert!((a - b).abs() < 0.05, "{r0:?} vs {r1:?}");
    }
    assert_eq!(xa, xb);
}

/// The beams' offsets: with `beam_offset_sd` each beam's readings are shifted by its own
/// offset before the clip to [0, 1], so that beams with a negative offset read the road
/// (reflectivity 0.2, about 0.11-0.2 here) as exactly 0, as real lasers read dark asphalt; the
/// geometry is unchanged, and without offsets no beam reads the road as 0.
#[test]
fn beam_offsets_clip_some_rings_road_readings_to_zero() {
    let rings = |sd: f64| {
        let mut p = Family::Highway.params(7).unwrap();
        p.frames = 1;
        p.lidar.sensor = "hdl-64e".into();
        p.lidar.beam_gain_sd = 0.0;
        p.lidar.beam_offset_sd = sd;
        let s = lidar::scan(&Scene::generate(&p).unwrap(), 0);
        let (it, ring) = (s.cloud.intensity.unwrap(), s.cloud.ring.unwrap());
        let mut n = [(0usize, 0usize); 64];
        for ((&i, &r), &l) in it.iter().zip(&ring).zip(&s.labels) {
            if l & 0xFFFF == 40 {
                n[r as usize].0 += 1;
                n[r as usize].1 += (i == 0.0) as usize;
            }
        }
        // Rings with road returns, and those reading more than half of them as 0.
        let seen: Vec<_> = n.iter().filter(|c| c.0 > 50).collect();
        let dark = seen.iter().filter(|c| 2 * c.1 > c.0).count();
        (seen.len(), dark, s.cloud.x)
    };
    let (seen, dark, xa) = rings(0.0);
    assert!(seen > 30, "{seen} rings see the road");
    assert_eq!(dark, 0);
    let (seen_b, dark_b, xb) = rings(0.15);
    assert_eq!(seen_b, seen);
    // A normal offset below about -0.2 (beyond 1.3 deviations of 0.15) darkens a ring: about
    // a tenth of them; at least two and at most half here.
    assert!(
        (2..=seen / 2).contains(&dark_b),
        "{dark_b} of {seen} rings read the road as 0"
    );
    assert_eq!(xa, xb);
}
