//! The labeller's self-checks on simulated scans (in memory, no files): a mount wrong by
//! +-0.5 m and an all-zero intensity channel are caught with a named warning, and the labels
//! stay within 1 road-F1 point of the correctly configured run.

use autolabel::label::{presets, LabelParams, LabelResult, Labeller, Scores, Warning};
use autolabel::PointCloud;

/// A simulated HDL-64E scan (frame 2 of a seeded drive) with its ground truth, and the
/// sensor's true height above the road.
fn scan(seed: u64) -> (PointCloud, Vec<u32>, f32) {
    let p = simulate::SceneParams {
        seed,
        frames: 3,
        ..Default::default()
    }
    .resolved()
    .unwrap();
    let scene = simulate::Scene::generate(&p).unwrap();
    let s = simulate::lidar::scan(&scene, 2);
    (s.cloud, s.labels, p.lidar.mount_height as f32)
}

fn label(p: &LabelParams, cloud: &PointCloud) -> LabelResult {
    Labeller::new(p.clone()).unwrap().label(cloud).unwrap()
}

fn road_f1(r: &LabelResult, gt: &[u32]) -> f64 {
    Scores::score(&r.labels, gt).unwrap().road.prf().f1
}

fn has(r: &LabelResult, name: &str) -> bool {
    r.warnings.iter().any(|w| w.name() == name)
}

/// The correctly configured params: the true height, no check.
fn configured(height_m: f32) -> LabelParams {
    let mut p = presets::hdl_64e();
    p.mount.height_m = height_m;
    p.mount.check = false;
    p
}

#[test]
fn a_mount_off_by_half_a_metre_is_caught_and_corrected() {
    for seed in [3, 4] {
        let (cloud, gt, h) = scan(seed);
        let good = label(&configured(h), &cloud);
        let f_good = road_f1(&good, &gt);
        assert!(good.warnings.is_empty(), "{:?}", good.warnings);
        for dh in [0.5f32, -0.5] {
            let mut p = presets::hdl_64e();
            p.mount.height_m = h + dh;
            let r = label(&p, &cloud);
            let f = road_f1(&r, &gt);
            eprintln!("seed {seed} mount off by {dh:+} m: road F1 {f:.2} (configured {f_good:.2}), warnings {:?}", r.warnings);
            assert!(
                has(&r, "mount_disagrees"),
                "seed {seed} dh {dh}: {:?}",
                r.warnings
            );
            assert!(r.mount.estimated);
            assert!(
                (r.mount.height_m - h).abs() < 0.1,
                "estimated {}",
                r.mount.height_m
            );
            assert!(
                (f - f_good).abs() <= 1.0,
                "seed {seed} dh {dh}: road F1 {f} vs {f_good}"
            );
            // Without the check the same wrong mount labels far worse (+0.5 m: no ground at all;
            // -0.5 m: road F1 82-84 on these seeds): the check matters.
            p.mount.check = false;
            let un = label(&p, &cloud);
            let g = |r: &LabelResult| Scores::score(&r.labels, &gt).unwrap().ground.prf().f1;
            let (fu, gu) = (road_f1(&un, &gt), g(&un));
            eprintln!(
                "  unchecked: road F1 {fu:.2}, ground F1 {gu:.2} (checked {:.2})",
                g(&r)
            );
            assert!(
                fu < f_good - 1.0 && gu < g(&r) - 2.0,
                "unchecked road {fu} ground {gu}"
            );
            // Even unchecked, a scan left with no ground is not passed in silence.
            if gu < 10.0 {
                assert!(has(&un, "ground_share_low"), "{:?}", un.warnings);
            }
        }
    }
}

#[test]
fn an_all_zero_intensity_channel_turns_the_intensity_cues_off() {
    let (mut cloud, gt, h) = scan(5);
    let n = cloud.len();
    let mut off = configured(h);
    off.roughness.use_intensity = false;
    let want = label(&off, &cloud);
    cloud.intensity = Some(vec![0.0; n]);
    let r = label(&configured(h), &cloud);
    assert!(
        r.warnings
            .contains(&Warning::IntensityUninformative { distinct: 1 }),
        "{:?}",
        r.warnings
    );
    assert!(!r.stats.used_intensity);
    assert_eq!(r.labels, want.labels);
    // The cues forced on over the all-zero channel (what the check prevents), for the record.
    let mut forced = configured(h);
    forced.checks.min_intensity_values = 0;
    let bad = label(&forced, &cloud);
    assert!(bad.stats.used_intensity);
    eprintln!(
        "zero intensity: road F1 checked {:.2}, forced on {:.2}",
        road_f1(&r, &gt),
        road_f1(&bad, &gt)
    );
}

#[test]
fn a_scan_with_no_ground_carries_warnings() {
    // Points on a wall 10 m ahead only: no ground, no road.
    let n = 2000;
    let cloud = PointCloud::from_xyz(
        (0..n).map(|_| 10.0).collect(),
        (0..n).map(|i| (i % 40) as f32 * 0.2 - 4.0).collect(),
        (0..n).map(|i| (i / 40) as f32 * 0.05 - 1.0).collect(),
    );
    let r = label(&presets::hdl_64e(), &cloud);
    assert!(has(&r, "ground_share_low"), "{:?}", r.warnings);
    assert!(has(&r, "no_road"));
}

/// A scene of `family` for `seed` scanned by `sensor`, `frames` long, its intensity channel
/// all zero with `zero_intensity`.
fn family_scene(
    family: &str,
    seed: u64,
    sensor: &str,
    frames: usize,
    zero_intensity: bool,
) -> simulate::Scene {
    let mut sp = simulate::family::Family::by_name(family)
        .unwrap()
        .params(seed)
        .unwrap();
    sp.frames = frames;
    sp.lidar.sensor = sensor.into();
    sp.lidar.zero_intensity = zero_intensity;
    simulate::Scene::generate(&sp.resolved().unwrap()).unwrap()
}

/// A simulated VLP-32C (datasheet range 200 m) on a highway (family `highway`, tuning seed
/// 100): the share of its ground-truth ground beyond `from_m` that `p` labels ground (40 or
/// 49), and how many such points there are.
fn far_ground_share(p: &LabelParams, from_m: f32) -> (f64, usize) {
    let scene = family_scene("highway", 100, "vlp-32c", 3, false);
    let s = simulate::lidar::scan(&scene, 2);
    let r = label(p, &s.cloud);
    let ground = |l: u32| matches!(l & 0xFFFF, 40 | 44 | 48 | 49 | 60 | 72);
    let (mut n, mut hit) = (0usize, 0usize);
    for i in 0..s.cloud.len() {
        if ground(s.labels[i]) && s.cloud.x[i].hypot(s.cloud.y[i]) > from_m {
            n += 1;
            hit += usize::from(matches!(r.labels[i], 40 | 49));
        }
    }
    (hit as f64 / n.max(1) as f64, n)
}

#[test]
fn presets_label_ground_out_to_the_sensors_range() {
    // The VLP-32C preset labels out to 200 m; at 80 m (the zones' old end) every point
    // beyond is unknown, which a score counts as missed ground.
    let p = presets::vlp_32c();
    assert_eq!(p.preprocess.max_range_m, 200.0);
    let (share, n) = far_ground_share(&p, 85.0);
    eprintln!(
        "VLP-32C ground beyond 85 m labelled ground: {:.1} % of {n}",
        100.0 * share
    );
    assert!(
        n > 500,
        "the simulated scan should hold far ground, has {n} points"
    );
    assert!(share > 0.8, "far ground labelled ground: {share}");
    let mut short = p.clone();
    short.preprocess.max_range_m = 80.0;
    short.zones.zones.pop();
    assert_eq!(far_ground_share(&short, 85.0).0, 0.0);
}

/// Rural VLP-16 scans without intensity (family `rural`, tuning seed 101, frames 0-1): grass
/// flush with the road, its returns on their lasers' rays. Each ring of a VLP-16 crosses a
/// cell alone, and about a plane in azimuth and range one ring's heights never scatter (a
/// blade's height shortens the range as much as it raises the return); along the ring they
/// do, and the road stops at the grass. Told no elevations (NaN: no cell is known to lie on
/// one ring) the labeller keeps the plane, as before the rule. Measured: terrain labelled
/// road 54.3 % -> 1.4 % of 20,237 points, road F1 47.4 -> 86.1 (tuning seeds 100-104: the
/// terrain share falls on each, 5.4-54.3 % -> 0.7-3.5 %).
#[test]
fn grass_on_one_ring_is_told_from_the_road_along_the_ring() {
    let scene = family_scene("rural", 101, "vlp-16", 2, true);
    let lab = Labeller::new(presets::preset("vlp-16").unwrap()).unwrap();
    let (mut grass, mut as_road, mut blind_as_road) = (0usize, 0usize, 0usize);
    let (mut f1, mut blind_f1) = (0.0, 0.0);
    for frame in 0..2 {
        let s = simulate::lidar::scan(&scene, frame);
        let along = lab.label(&s.cloud).unwrap();
        let unknown = vec![f32::NAN; s.cloud.len()];
        let blind = lab.label_sources(&s.cloud, &[], Some(&unknown)).unwrap();
        for i in 0..s.cloud.len() {
            if s.labels[i] & 0xFFFF == 72 {
                grass += 1;
                as_road += usize::from(along.labels[i] == 40);
                blind_as_road += usize::from(blind.labels[i] == 40);
            }
        }
        f1 += road_f1(&along, &s.labels) / 2.0;
        blind_f1 += road_f1(&blind, &s.labels) / 2.0;
    }
    let share = |k: usize| 100.0 * k as f64 / grass as f64;
    eprintln!(
        "terrain labelled road {:.1} % -> {:.1} % of {grass}, road F1 {blind_f1:.1} -> {f1:.1}",
        share(blind_as_road),
        share(as_road)
    );
    assert!(grass > 5000, "{grass} grass returns");
    assert!(share(as_road) < 5.0 && share(blind_as_road) > 25.0);
    assert!(f1 > blind_f1 + 20.0, "road F1 {blind_f1:.1} -> {f1:.1}");
}

#[test]
fn a_low_sensors_ground_beside_the_vehicle_is_labelled() {
    // Hills, VLP-32C, tuning seed 101: the sensor 1.25 m up meets the road at 2.4-2.8 m, inside
    // the 2.7 m range cut. Beside the ego box the ground is kept (`preprocess.near_ground_m`);
    // with it off those returns were all unknown.
    let scene = family_scene("hills", 101, "vlp-32c", 1, false);
    let s = simulate::lidar::scan(&scene, 0);
    let mut p = presets::preset("vlp-32c").unwrap();
    let on = label(&p, &s.cloud);
    p.preprocess.near_ground_m = 0.0;
    let off = label(&p, &s.cloud);
    let near_road: Vec<usize> = (0..s.cloud.len())
        .filter(|&i| {
            let [x, y, _] = s.cloud.xyz(i);
            let gt = s.labels[i] & 0xFFFF;
            (x * x + y * y).sqrt() < 2.7 && (gt == 40 || gt == 60)
        })
        .collect();
    let as_road = |r: &LabelResult| near_road.iter().filter(|&&i| r.labels[i] == 40).count();
    let ground = |r: &LabelResult| {
        let g = |l: u16| l == 40 || l == 49;
        near_road.iter().filter(|&&i| g(r.labels[i])).count()
    };
    eprintln!(
        "road within 2.7 m: {} points, road {} -> {}, ground {} -> {}",
        near_road.len(),
        as_road(&off),
        as_road(&on),
        ground(&off),
        ground(&on)
    );
    assert!(
        near_road.len() > 300,
        "{} near road points",
        near_road.len()
    );
    assert_eq!(ground(&off), 0);
    assert!(
        ground(&on) * 10 >= near_road.len() * 6,
        "ground {}",
        ground(&on)
    );
    assert!(
        as_road(&on) * 10 >= near_road.len() * 4,
        "road {}",
        as_road(&on)
    );
}
