//! The whole labeller on constructed street scenes (seeded, x, y, z only): a road between
//! 12 cm curbs, sidewalks, a car standing on the road, a wall; flat and on a 4 % grade.

use autolabel::label::{LabelParams, Labeller};
use autolabel::PointCloud;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Clone, Copy, PartialEq, Debug)]
enum Truth {
    Road,
    Sidewalk,
    Roof,
    Wall,
}

const H: f32 = 1.73;

/// Ground height at (x, y) above the road plane at the sensor's foot: road for |y| < 4 m,
/// sidewalk 12 cm up beyond; `grade` rise over run along x.
fn ground(x: f32, y: f32, grade: f32) -> f32 {
    grade * x + if y.abs() >= 4.0 { 0.12 } else { 0.0 }
}

/// A ground return's `(x, y)`, uniform in range (2.8-40 m) and azimuth, so that the density
/// falls with range as a lidar's does; drawn again until `keep` accepts it.
fn ground_point(rng: &mut ChaCha8Rng, keep: impl Fn(f32, f32) -> bool) -> (f32, f32) {
    loop {
        let r: f32 = rng.gen_range(2.8..40.0);
        let a: f32 = rng.gen_range(0.0..std::f32::consts::TAU);
        let (px, py) = (r * a.cos(), r * a.sin());
        if keep(px, py) {
            return (px, py);
        }
    }
}

fn scene(seed: u64, grade: f32) -> (PointCloud, Vec<Truth>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x, mut y, mut z, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let car = |px: f32, py: f32| (9.0..13.0).contains(&px) && py.abs() < 0.9;
    while x.len() < 60_000 {
        let (px, py) = ground_point(&mut rng, |px, py| py.abs() <= 8.0 && !car(px, py));
        x.push(px);
        y.push(py);
        z.push(ground(px, py, grade) - H + rng.gen_range(-0.01..0.01));
        t.push(if py.abs() < 4.0 {
            Truth::Road
        } else {
            Truth::Sidewalk
        });
    }
    // The car's roof, 1.5 m above the road, and its sides from 0.3 m to 1.5 m.
    for _ in 0..3_000 {
        let (px, py) = (rng.gen_range(9.0..13.0), rng.gen_range(-0.9..0.9));
        x.push(px);
        y.push(py);
        z.push(ground(px, 0.0, grade) + 1.5 - H + rng.gen_range(-0.01..0.01));
        t.push(Truth::Roof);
    }
    for _ in 0..3_000 {
        let px = rng.gen_range(9.0..13.0);
        let py = if rng.gen_bool(0.5) { 0.9 } else { -0.9 };
        x.push(px);
        y.push(py);
        z.push(ground(px, 0.0, grade) - H + rng.gen_range(0.3..1.5));
        t.push(Truth::Roof);
    }
    // Walls behind the sidewalks, 3 m high.
    for _ in 0..6_000 {
        let px = rng.gen_range(-30.0..30.0);
        let py = if rng.gen_bool(0.5) { 8.2 } else { -8.2 };
        x.push(px);
        y.push(py);
        z.push(ground(px, py, grade) - H + rng.gen_range(0.0..3.0));
        t.push(Truth::Wall);
    }
    (PointCloud::from_xyz(x, y, z), t)
}

fn check(grade: f32, params: LabelParams) {
    let (cloud, truth) = scene(42, grade);
    let r = Labeller::new(params).unwrap().label(&cloud).unwrap();
    let frac = |want: Truth, ok: &dyn Fn(u16) -> bool| {
        let (mut n, mut k) = (0, 0);
        for (l, t) in r.labels.iter().zip(&truth) {
            if *t == want {
                n += 1;
                k += ok(*l) as usize;
            }
        }
        k as f64 / n as f64
    };
    let road = frac(Truth::Road, &|l| l == 40);
    let side = frac(Truth::Sidewalk, &|l| l == 49);
    let roof = frac(Truth::Roof, &|l| l == 99);
    // The wall's foot (its lowest `grow.point_above_m` = 15 cm of 3 m, 5 %, at the
    // sidewalk's height) is inseparable from the ground by height.
    let wall = frac(Truth::Wall, &|l| l == 99);
    assert!(road > 0.95, "grade {grade}: road as road {road:.3}");
    assert!(
        side > 0.95,
        "grade {grade}: sidewalk as other ground {side:.3}"
    );
    assert!(roof > 0.97, "grade {grade}: car as not ground {roof:.3}");
    assert!(wall > 0.9, "grade {grade}: wall as not ground {wall:.3}");
}

#[test]
fn street_with_curbs_car_and_walls() {
    check(0.0, LabelParams::default());
}

#[test]
fn street_on_a_grade_with_estimated_mount() {
    let mut p = LabelParams::default();
    p.mount.estimate = true;
    check(0.04, p);
}

#[test]
fn grade_is_kept_as_ground_with_the_given_mount() {
    // Bins far ahead lie 1.6 m above the expected ground at 40 m; the ground is still ground.
    // (The road itself grows uphill at up to `road.max_rise`, 3 %: steeper grades need the
    // mount estimated, as above, or that raised.)
    let (cloud, truth) = scene(7, 0.04);
    let r = Labeller::new(LabelParams::default())
        .unwrap()
        .label(&cloud)
        .unwrap();
    let (mut n, mut k) = (0, 0);
    for (l, t) in r.labels.iter().zip(&truth) {
        if matches!(t, Truth::Road | Truth::Sidewalk) {
            n += 1;
            k += matches!(*l, 40 | 49) as usize;
        }
    }
    let f = k as f64 / n as f64;
    assert!(f > 0.98, "ground kept {f:.4}");
}

/// Far ground the road does not reach: a flat road out to 70 m with a 12 cm sidewalk beyond
/// |y| = 4 m. Near sidewalk is other ground (49); beyond `road.confident_range_m` (50 m) the
/// smooth sidewalk interior is unknown (0), as the road growth's reach is no evidence there,
/// but only up to `road.unknown_beyond_m` beyond the road's reach in its direction (far to
/// the side it is other ground); with the range raised it is other ground again.
#[test]
fn far_unreached_smooth_ground_is_unknown() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
    while x.len() < 80_000 {
        let r: f32 = rng.gen_range(2.8..70.0);
        let a: f32 = rng.gen_range(-0.6f32..0.6);
        let (px, py) = (r * a.cos(), r * a.sin());
        if py.abs() > 12.0 {
            continue;
        }
        x.push(px);
        y.push(py);
        z.push(ground(px, py, 0.0) - H + rng.gen_range(-0.005..0.005));
    }
    let cloud = PointCloud::from_xyz(x.clone(), y.clone(), z);
    let count = |labels: &[u16], lo: f32, hi: f32, class: u16| {
        (0..x.len())
            .filter(|&i| (lo..hi).contains(&x[i]) && y[i].abs() > 6.0 && labels[i] == class)
            .count()
    };
    let mut everywhere = LabelParams::default();
    everywhere.road.unknown_beyond_m = 1e9;
    let r = Labeller::new(everywhere).unwrap().label(&cloud).unwrap();
    let near_sidewalk = (0..x.len())
        .filter(|&i| (20.0..40.0).contains(&x[i]) && y[i].abs() > 6.0)
        .count();
    assert!(
        count(&r.labels, 20.0, 40.0, 49) * 10 >= near_sidewalk * 9,
        "near sidewalk not 49"
    );
    let far = (0..x.len())
        .filter(|&i| x[i] > 56.0 && y[i].abs() > 6.0)
        .count();
    assert!(far > 100);
    assert!(
        count(&r.labels, 56.0, 99.0, 0) * 10 >= far * 9,
        "far sidewalk not unknown"
    );
    // With the default reach: the sidewalk far to the side of the road's reach (|y| > 10 m at
    // x > 56 m: more than 20 m beyond the last road cell within 2 sectors) is other ground,
    // the one right beside the road's continuation (|y| < 7 m) still unknown.
    let r = Labeller::new(LabelParams::default())
        .unwrap()
        .label(&cloud)
        .unwrap();
    let side = |lo: f32, hi: f32, class: u16| {
        let pick = |i: &usize| x[*i] > 56.0 && (lo..hi).contains(&y[*i].abs());
        let n = (0..x.len()).filter(pick).count();
        let k = (0..x.len())
            .filter(pick)
            .filter(|&i| r.labels[i] == class)
            .count();
        (k, n)
    };
    let (k, n) = side(10.0, 13.0, 49);
    assert!(
        n > 50 && k * 10 >= n * 9,
        "far side sidewalk 49: {k} of {n}"
    );
    let (k, n) = side(6.0, 7.0, 0);
    assert!(
        n > 50 && k * 10 >= n * 9,
        "sidewalk beside the far road unknown: {k} of {n}"
    );
    let mut p = LabelParams::default();
    p.road.confident_range_m = 1e9;
    let r = Labeller::new(p).unwrap().label(&cloud).unwrap();
    assert!(
        count(&r.labels, 56.0, 99.0, 49) * 10 >= far * 9,
        "far sidewalk not 49 without the range"
    );
}

/// A VLP-16-like scan (16 beams from -15 to +15 degrees, 0.2 degrees apart in azimuth,
/// sensor 1.8 m up) of flat ground with a wall across the road 30 m ahead (|y| < 10 m): the
/// -3 degree beam meets the wall 0.23 m above its foot (the -5 degree beam meets the ground
/// at 20.6 m, nothing lies between), the -1 degree beam 1.05 m higher still. Returns the
/// cloud and, per point, whether it is on the wall.
fn vlp16_wall() -> (PointCloud, Vec<bool>) {
    let (h, d) = (1.8f32, 30.0f32);
    let (mut x, mut y, mut z, mut wall) = (vec![], vec![], vec![], vec![]);
    for b in 0..16 {
        let el = (-15.0 + 2.0 * b as f32).to_radians();
        for a in 0..1800 {
            let az = (a as f32 * 0.2).to_radians();
            let (s, c) = az.sin_cos();
            // Along the ray: the ground (if it descends) and the wall plane x = d.
            let t_ground = if el < 0.0 {
                h / -el.tan()
            } else {
                f32::INFINITY
            };
            let t_wall = if c > 0.0 { d / c } else { f32::INFINITY };
            let on_wall = t_wall < t_ground && (t_wall * s).abs() < 10.0 && t_wall < 100.0;
            let t = if on_wall { t_wall } else { t_ground };
            if t > 100.0 {
                continue;
            }
            x.push(t * c);
            y.push(t * s);
            z.push(if on_wall { t * el.tan() } else { -h });
            wall.push(on_wall);
        }
    }
    (PointCloud::from_xyz(x, y, z), wall)
}

#[test]
fn a_walls_lowest_ring_above_its_foot_is_not_ground() {
    let (cloud, wall) = vlp16_wall();
    let share_ground = |p: &LabelParams| {
        let r = Labeller::new(p.clone()).unwrap().label(&cloud).unwrap();
        // The stats count the points the test left out (none when it is off).
        let counted = (r.stats.wall_points > 0) == (p.walls.gap_factor > 0.0);
        let on_wall = |i: &usize| wall[*i];
        let lowest: Vec<usize> = (0..cloud.len())
            .filter(on_wall)
            .filter(|&i| cloud.z[i] < -1.5)
            .collect();
        let ground = lowest
            .iter()
            .filter(|&&i| matches!(r.labels[i], 40 | 49))
            .count();
        let floor_ok = (0..cloud.len())
            .filter(|&i| !wall[i] && cloud.x[i].hypot(cloud.y[i]) < 25.0)
            .all(|i| matches!(r.labels[i], 40 | 49 | 0));
        (
            ground as f64 / lowest.len().max(1) as f64,
            lowest.len(),
            floor_ok && counted,
        )
    };
    let mut p = autolabel::label::presets::vlp_16();
    p.mount.check = false;
    p.mount.height_m = 1.8;
    let (with_test, n, floor_ok) = share_ground(&p);
    p.walls.gap_factor = 0.0;
    let (without, _, _) = share_ground(&p);
    eprintln!("wall's lowest ring ({n} points) labelled ground: {with_test:.2} with the test, {without:.2} without");
    assert!(n > 150, "{n}");
    assert!(
        without > 0.5,
        "the growth should reach the wall's lowest ring without the test: {without}"
    );
    assert!(with_test < 0.05, "{with_test}");
    assert!(
        floor_ok,
        "ground in front of the wall labelled not ground, or wall_points miscounted"
    );
}

/// A valley floor: flat out to 15 m ahead and behind, then rising at 12 % (3 m up at 40 m,
/// twice what the elevation gate allows there relative to the sensor's foot: 0.4 + 0.03 x
/// 40 = 1.6 m). Each coarse bin's ground is expected at its inner neighbour's height, so the
/// rise is followed ring by ring and every fitted bin passes the gates. With the expectation
/// fixed at the sensor's foot 42 of the 132 fitted bins were `Elevated` (measured before the
/// change). (The ground growth still loses part of the rise beyond 20 m, 89 % of the ground
/// kept either way: a limit of the cell growth, not of the gates.)
#[test]
fn a_rise_beyond_the_flat_allowance_is_followed_bin_by_bin() {
    let (mut cloud, _) = scene(7, 0.0);
    for (x, z) in cloud.x.iter().zip(cloud.z.iter_mut()) {
        *z += 0.12 * (x.abs() - 15.0).max(0.0);
    }
    let r = Labeller::new(LabelParams::default())
        .unwrap()
        .label(&cloud)
        .unwrap();
    let s = &r.stats;
    assert!(s.bins_fitted > 100, "{s:?}");
    assert_eq!(s.bins_ground, s.bins_fitted, "{s:?}");
}

/// A road (|y| < 4 m) between hillsides rising at 15 % from its edges (up to 3.9 m at
/// |y| = 30 m), x, y, z only, uniform in range to 40 m. A far fine cell spans metres along
/// the slope, so its points up the slope stand tens of centimetres above its lowest; each is
/// allowed the slope's rise to it from where the cell's ground was seen (the plane through
/// the cell's and its neighbours' ground heights). Hillside points labelled ground: 99.6 %
/// (84.0 % with the flat band of `grow.point_above_m` alone, measured with the allowance
/// zeroed); the road all ground either way.
#[test]
fn a_hillside_beside_the_road_is_ground_along_its_slope() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
    while x.len() < 60_000 {
        let (px, py) = ground_point(&mut rng, |_, py| py.abs() <= 30.0);
        x.push(px);
        y.push(py);
        z.push(0.15 * (py.abs() - 4.0).max(0.0) - H + rng.gen_range(-0.01..0.01));
    }
    let hill: Vec<bool> = y.iter().map(|v| v.abs() >= 4.5).collect();
    let cloud = PointCloud::from_xyz(x, y, z);
    let r = Labeller::new(LabelParams::default())
        .unwrap()
        .label(&cloud)
        .unwrap();
    let share = |want: bool| {
        let (n, k) = (r.labels.iter().zip(&hill))
            .filter(|(_, &h)| h == want)
            .fold((0, 0), |(n, k), (&l, _)| {
                (n + 1, k + matches!(l, 40 | 49) as usize)
            });
        k as f64 / n as f64
    };
    assert!(share(true) > 0.95, "hillside ground {}", share(true));
    assert!(share(false) > 0.99, "road ground {}", share(false));
}

/// A road (|y| < 4 m, returns within +-5 mm of the plane) between grass verges flush with it
/// (returns anywhere in an 8 cm sward centred on the same plane), x, y, z only: the verges
/// are ground but not road, told apart by their scatter alone. `(labels, is_grass)`.
fn road_between_flush_grass(params: LabelParams) -> (Vec<u16>, Vec<bool>) {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut x, mut y, mut z, mut grass) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    while x.len() < 60_000 {
        let (px, py) = ground_point(&mut rng, |_, py| py.abs() <= 12.0);
        let g = py.abs() >= 4.0;
        x.push(px);
        y.push(py);
        z.push(
            -H + if g {
                rng.gen_range(-0.04..0.04)
            } else {
                rng.gen_range(-0.005..0.005)
            },
        );
        grass.push(g);
    }
    let cloud = PointCloud::from_xyz(x, y, z);
    let r = Labeller::new(params).unwrap().label(&cloud).unwrap();
    (r.labels, grass)
}

/// The share of the points that `want` accepts labelled road (40).
fn road_share(labels: &[u16], want: impl Fn(usize) -> bool) -> f64 {
    let (n, k) = (0..labels.len())
        .filter(|&i| want(i))
        .fold((0, 0), |(n, k), i| (n + 1, k + (labels[i] == 40) as usize));
    k as f64 / n as f64
}

/// Shares of the grass labelled road and of the road labelled road.
fn grass_and_road_as_road(labels: &[u16], grass: &[bool]) -> (f64, f64) {
    (
        road_share(labels, |i| grass[i]),
        road_share(labels, |i| !grass[i]),
    )
}

#[test]
fn grass_flush_with_the_road_is_not_road_by_its_scatter() {
    let (labels, grass) = road_between_flush_grass(LabelParams::default());
    let (grass_road, road_road) = grass_and_road_as_road(&labels, &grass);
    // (Measured: 0.127, cells that straddle the road's edge and the road lent 0.5 m beyond
    // it; without the test 0.791.)
    assert!(grass_road < 0.2, "grass as road {grass_road:.3}");
    assert!(road_road > 0.95, "road as road {road_road:.3}");
    let ground = labels
        .iter()
        .zip(&grass)
        .filter(|(l, &g)| g && (**l == 40 || **l == 49))
        .count() as f64
        / grass.iter().filter(|&&g| g).count() as f64;
    assert!(ground > 0.9, "grass as ground {ground:.3}");
    // Without the smoothness test, the same verges are road: the cell spread's fixed bound
    // (roughness.max_std_m, 3 cm) lets an 8 cm sward (2.3 cm) through.
    let mut off = LabelParams::default();
    off.roughness.max_std_sigma = 0.0;
    let (labels, grass) = road_between_flush_grass(off);
    let (grass_road, _) = grass_and_road_as_road(&labels, &grass);
    assert!(
        grass_road > 0.5,
        "without the test, grass as road {grass_road:.3}"
    );
}

/// A street (road |y| < 4 m, sidewalks 12 cm up beyond, 8 m wide each) whose road climbs
/// out of a sag ahead: flat to 8 m, then up 0.44 m over the next 12 m (a cosine ramp, 5.8 %
/// at its steepest), flat again beyond; intensity 0.10 on the road and 0.30 on the
/// sidewalks (+-0.02). `(cloud, is_road, is_sidewalk)`.
fn street_out_of_a_sag() -> (PointCloud, Vec<bool>, Vec<bool>) {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let rise = |x: f32| {
        let t = ((x - 8.0) / 12.0).clamp(0.0, 1.0);
        0.44 * 0.5 * (1.0 - (std::f32::consts::PI * t).cos())
    };
    let (mut x, mut y, mut z, mut it) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut road, mut side) = (Vec::new(), Vec::new());
    while x.len() < 60_000 {
        let (px, py) = ground_point(&mut rng, |_, py| py.abs() <= 12.0);
        let on_road = py.abs() < 4.0;
        x.push(px);
        y.push(py);
        z.push(rise(px) + if on_road { 0.0 } else { 0.12 } - H + rng.gen_range(-0.005..0.005));
        it.push(if on_road { 0.10 } else { 0.30 } + rng.gen_range(-0.02..0.02));
        road.push(on_road);
        side.push(!on_road);
    }
    let mut cloud = PointCloud::from_xyz(x, y, z);
    cloud.intensity = Some(it);
    (cloud, road, side)
}

/// The road beyond the sag's climb is road only with the surface refitted along the lane
/// (`surface.refits`): fitted to the first growth alone, the surface runs on flat and the
/// climb leaves its tolerance. The sidewalks stay other ground either way. (Measured: road
/// at 14-30 m labelled road 66.0 % without the refits, 97.8 % with them; the growth without
/// them stops within the climb, at 0.40-0.46 m of climb it reaches 65-66 %, at 0.48 m 0.8
/// % against 96.6 % with them; beyond 0.5 m the refits too reach only 53-60 %.) The
/// vehicle's track reaches 15 m here (its default): reaching 30 m it follows the climb
/// itself (the next test).
#[test]
fn a_road_climbing_out_of_a_sag_is_followed_by_the_lane_refit() {
    let (cloud, road, side) = street_out_of_a_sag();
    let shares = |refits: u32| {
        let mut p = LabelParams::default();
        p.surface.refits = refits;
        p.road.track_reach_m = 15.0;
        let labels = Labeller::new(p).unwrap().label(&cloud).unwrap().labels;
        let climb = |i: usize| road[i] && (14.0..30.0).contains(&cloud.x[i]);
        (road_share(&labels, climb), road_share(&labels, |i| side[i]))
    };
    let (off_climb, off_side) = shares(0);
    let (on_climb, on_side) = shares(3);
    assert!(on_climb > 0.9, "climb as road with refits {on_climb:.3}");
    assert!(off_climb < 0.8, "climb as road without {off_climb:.3}");
    assert!(off_side < 0.02, "sidewalk as road without {off_side:.3}");
    assert!(on_side < 0.02, "sidewalk as road {on_side:.3}");
}

/// Along the vehicle's track reaching 30 m (`road.track_reach_m`) the growth follows the
/// sag's climb by itself, ring to ring, where the track's other side rises alike: with no
/// surface refits the road at 14-30 m is road, and the sidewalks are not. (Measured: 99.8
/// %; with the track ending at 15 m, the default, 66.0 %, as in the test above.)
#[test]
fn the_vehicles_track_follows_a_climb_out_of_a_sag_beyond_the_seed_strip() {
    let (cloud, road, side) = street_out_of_a_sag();
    let shares = |reach_m: f32| {
        let mut p = LabelParams::default();
        p.surface.refits = 0;
        p.road.track_reach_m = reach_m;
        let labels = Labeller::new(p).unwrap().label(&cloud).unwrap().labels;
        let climb = |i: usize| road[i] && (14.0..30.0).contains(&cloud.x[i]);
        (road_share(&labels, climb), road_share(&labels, |i| side[i]))
    };
    let (near_climb, _) = shares(15.0);
    let (far_climb, far_side) = shares(30.0);
    assert!(
        far_climb > 0.95,
        "climb as road with the track to 30 m {far_climb:.3}"
    );
    assert!(
        near_climb < 0.8,
        "climb as road with the track to 15 m {near_climb:.3}"
    );
    assert!(far_side < 0.02, "sidewalk as road {far_side:.3}");
}

/// A rural road (|y| < 3.5 m, x, y, z only) whose heights scatter as a lidar's range noise
/// puts into them (uniform, 4 mm standard deviation at 6 m falling as `6 / r`), with a lawn
/// mown to 2.5 cm at its level beside it (a return anywhere in the sward: 7.2 mm at every
/// range). `(cloud, is_road)`.
fn road_beside_a_short_lawn() -> (PointCloud, Vec<bool>) {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (mut x, mut y, mut z, mut road) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    while x.len() < 60_000 {
        let (px, py) = ground_point(&mut rng, |_, py| py.abs() <= 12.0);
        let r = px.hypot(py);
        let on_road = py.abs() < 3.5;
        let h = if on_road {
            let half = 0.004 * 3f32.sqrt() * 6.0 / r;
            rng.gen_range(-half..half)
        } else {
            rng.gen_range(0.0..0.025)
        };
        x.push(px);
        y.push(py);
        z.push(h - H);
        road.push(on_road);
    }
    (PointCloud::from_xyz(x, y, z), road)
}

/// Without intensity, beyond the seeds the lawn is told from the road by its scatter pooled
/// over a neighbourhood (`roughness.pooled_min_std_m`): the lawn's 7.2 mm lies below a cell's
/// own floor (8 mm), so with the test off most of the lawn beyond 15 m is road; with it, little
/// is, and the road there stays road. (Measured: lawn beyond 15 m labelled road 3.5 % with
/// the test, 99.2 % without; road beyond 15 m 99.9 % and 100 %.)
#[test]
fn a_short_lawn_beside_the_road_is_not_road_without_intensity() {
    let (cloud, road) = road_beside_a_short_lawn();
    let shares = |pooled_m: f32| {
        let mut p = LabelParams::default();
        p.roughness.pooled_min_std_m = pooled_m;
        let labels = Labeller::new(p).unwrap().label(&cloud).unwrap().labels;
        let far = |i: usize| cloud.x[i].hypot(cloud.y[i]) > 15.0;
        (
            road_share(&labels, |i| far(i) && !road[i]),
            road_share(&labels, |i| far(i) && road[i]),
        )
    };
    let (lawn_on, road_on) = shares(LabelParams::default().roughness.pooled_min_std_m);
    let (lawn_off, _) = shares(0.0);
    assert!(
        lawn_off > 0.3,
        "lawn as road without the test {lawn_off:.3}"
    );
    assert!(lawn_on < 0.1, "lawn as road with the test {lawn_on:.3}");
    assert!(road_on > 0.9, "road as road with the test {road_on:.3}");
}
