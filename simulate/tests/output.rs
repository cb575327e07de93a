//! The written sequence: layout, determinism, calibration read back by `calib`, poses.

use std::path::Path;

use simulate::{write_sequence, SceneParams};

fn small(seed: u64) -> SceneParams {
    let mut p = SceneParams {
        seed,
        frames: 2,
        ..Default::default()
    };
    p.lidar.sensor = "vlp-16".into();
    p.lidar.azimuth_steps = Some(900);
    p.camera.width = 96;
    p.camera.height = 32;
    p
}

fn read_dir_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().display().to_string(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn same_seed_gives_byte_identical_outputs() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    write_sequence(&small(3), a.path(), &|| {}).unwrap();
    // Serial against parallel: the second run on one thread.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| write_sequence(&small(3), b.path(), &|| {}))
        .unwrap();
    write_sequence(&small(4), c.path(), &|| {}).unwrap();
    let (fa, fb, fc) = (
        read_dir_bytes(a.path()),
        read_dir_bytes(b.path()),
        read_dir_bytes(c.path()),
    );
    let names: Vec<&str> = fa.iter().map(|f| f.0.as_str()).collect();
    // 4 files per frame, calib.txt, poses.txt, times.txt, scene.toml, stats.json, poses/00.txt.
    assert_eq!(names.len(), 2 * 4 + 6, "{names:?}");
    assert!(!names.iter().any(|n| n.ends_with(".tmp")));
    assert_eq!(fa, fb, "same seed, different bytes");
    let differing = fa.iter().zip(&fc).filter(|(x, y)| x.1 != y.1).count();
    assert!(
        differing >= 8,
        "another seed changed only {differing} files"
    );
}

#[test]
fn a_longer_drive_starts_with_the_same_frames() {
    let mut p1 = small(6);
    p1.frames = 1;
    let mut p3 = small(6);
    p3.frames = 3;
    let s1 = simulate::Scene::generate(&p1).unwrap();
    let s3 = simulate::Scene::generate(&p3).unwrap();
    let cam = simulate::CameraModel::new(&s1.params.camera);
    let (f1, f3) = (
        simulate::simulate_frame(&s1, &cam, 0),
        simulate::simulate_frame(&s3, &cam, 0),
    );
    assert_eq!(f1.scan, f3.scan);
    assert_eq!(f1.rendered, f3.rendered);
    assert!(s3.ground.route.length() > s1.ground.route.length());
}

#[test]
fn layout_sizes_and_calibration_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let stats = write_sequence(&small(1), dir.path(), &|| {}).unwrap();
    let seq = dir.path().join("sequences/00");
    for (i, s) in stats.iter().enumerate() {
        let bin = std::fs::read(seq.join(format!("velodyne/{i:06}.bin"))).unwrap();
        let lab = std::fs::read(seq.join(format!("labels/{i:06}.label"))).unwrap();
        assert_eq!(bin.len(), 16 * s.points);
        assert_eq!(lab.len(), 4 * s.points);
        let img = image::open(seq.join(format!("image_2/{i:06}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (96, 32));
        let mask = image::open(seq.join(format!("gt_road/{i:06}.png")))
            .unwrap()
            .to_luma8();
        assert!(mask.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255));
        assert_eq!(
            mask.pixels().filter(|p| p.0[0] == 255).count(),
            s.road_pixels
        );
        assert!(s.road_pixels > 0 && s.road_points > 0);
    }
    // The scene file reproduces the run.
    let back = SceneParams::from_toml_file(&seq.join("scene.toml")).unwrap();
    assert_eq!(back, small(1).resolved().unwrap());
    // calib.txt: read by calib, image_2 projects exactly as the simulator's camera.
    let text = std::fs::read_to_string(seq.join("calib.txt")).unwrap();
    for k in ["P0: ", "P1: ", "P2: ", "P3: ", "Tr: "] {
        assert!(text.contains(k), "{k} missing from calib.txt");
    }
    let rig = calib::load(&seq.join("calib.txt")).unwrap();
    let cam2 = rig.camera("image_2").unwrap();
    let model = simulate::CameraModel::new(&back.camera);
    for p in [[10.0, 1.0, -1.5], [25.0, -4.0, 0.5], [6.0, 2.5, -1.7]] {
        let a = cam2.project(p, 0.1).unwrap();
        let b = model.camera.project(p, 0.1).unwrap();
        assert!(
            (a.u - b.u).abs() < 1e-6
                && (a.v - b.v).abs() < 1e-6
                && (a.depth - b.depth).abs() < 1e-9
        );
    }
    // poses.txt: one 3x4 per frame, the first the identity, then 0.8 m (8 m/s at 10 Hz) on.
    let poses: Vec<Vec<f64>> = std::fs::read_to_string(seq.join("poses.txt"))
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(poses.len(), 2);
    let id = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    assert!(poses[0].iter().zip(id).all(|(a, b)| (a - b).abs() < 1e-9));
    let step = (poses[1][3].powi(2) + poses[1][7].powi(2) + poses[1][11].powi(2)).sqrt();
    assert!((step - 0.8).abs() < 0.02, "frame step {step} m");
    // Camera 0 looks forward (z): the motion is mostly along z.
    assert!(poses[1][11] > 0.75);
}

/// KITTI odometry tools (kiss-icp's KITTI loader, the devkit) read `OUT/poses/00.txt` and
/// `OUT/sequences/00/times.txt` (issue 15: kiss-icp failed on a simulated drive without them).
#[test]
fn poses_and_times_sit_where_kitti_odometry_tools_look() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = small(1);
    p.frames = 3;
    write_sequence(&p, dir.path(), &|| {}).unwrap();
    let seq = dir.path().join("sequences/00");
    let kept = std::fs::read(seq.join("poses.txt")).unwrap();
    assert_eq!(
        std::fs::read(dir.path().join("poses/00.txt")).unwrap(),
        kept
    );
    // 10 Hz (the default ego frame rate): 0, 0.1, 0.2 s, written as C's `%e` prints them.
    let times = std::fs::read_to_string(seq.join("times.txt")).unwrap();
    assert_eq!(
        times, "0.000000e+00\n1.000000e-01\n2.000000e-01\n",
        "times.txt"
    );
}

#[test]
fn kitti_times_are_formatted_as_c_printf_e() {
    // Expected strings: Python's `["%e" % t for t in (0.0, 0.1036594, 12.5, 4540.7, 9.9999999)]`
    // (C's printf `%e`, the format of KITTI's times.txt).
    for (t, want) in [
        (0.0, "0.000000e+00"),
        (0.1036594, "1.036594e-01"),
        (12.5, "1.250000e+01"),
        (4540.7, "4.540700e+03"),
        (9.9999999, "1.000000e+01"),
    ] {
        assert_eq!(simulate::output::kitti_time(t), want, "{t}");
    }
}

#[test]
fn scans_read_back_with_autolabel() {
    let dir = tempfile::tempdir().unwrap();
    write_sequence(&small(2), dir.path(), &|| {}).unwrap();
    let seq = dir.path().join("sequences/00");
    let cloud = autolabel::io::kitti::read_bin(seq.join("velodyne/000000.bin")).unwrap();
    let labels = autolabel::io::labels::read_labels(seq.join("labels/000000.label")).unwrap();
    assert_eq!(cloud.len(), labels.len());
    let road = labels
        .iter()
        .filter(|&&l| autolabel::classes::class_of(l) == autolabel::classes::ROAD)
        .count();
    // VLP-16: half the beams point upward; road is still a few percent of the returns.
    assert!(
        road > cloud.len() / 20,
        "{road} road points of {}",
        cloud.len()
    );
}
