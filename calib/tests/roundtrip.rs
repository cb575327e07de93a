//! Writers against readers: KITTI odometry `calib.txt` and the TOML rig.

mod common;
use common::*;

use nalgebra::{Matrix3, Matrix3x4, Matrix4};

fn numbers(text: &str, key: &str) -> Vec<f64> {
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("{key}:")))
        .unwrap();
    line.split_once(':')
        .unwrap()
        .1
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

#[test]
fn odometry_writer_reproduces_kitti_file_byte_for_byte() {
    let Some(data) = data("odometry_writer_reproduces_kitti_file_byte_for_byte") else {
        return;
    };
    let src = data.join("semantickitti/sequences/00/calib.txt");
    let text = std::fs::read_to_string(&src).unwrap();
    let p = ["P0", "P1", "P2", "P3"].map(|k| Matrix3x4::from_row_slice(&numbers(&text, k)));
    let mut tr = Matrix4::identity();
    tr.fixed_view_mut::<3, 4>(0, 0)
        .copy_from(&Matrix3x4::from_row_slice(&numbers(&text, "Tr")));
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("calib.txt");
    calib::kitti::write_odometry(&out, &p, &tr).unwrap();
    assert_eq!(std::fs::read_to_string(&out).unwrap(), text);
    assert!(!d.path().join("calib.txt.tmp").exists());
    assert_eq!(calib::load(&out).unwrap(), calib::load(&src).unwrap());
}

#[test]
fn odometry_writer_round_trip() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("calib.txt");
    let k = Matrix3::new(512.25, 0.0, 639.5, 0.0, 511.75, 191.5, 0.0, 0.0, 1.0);
    let r = calib::geometry::mount_rotation_deg(0.5, 7.0, -1.25);
    let tr = calib::geometry::from_rt(&r, &nalgebra::Vector3::new(0.01, -1.6, 0.3));
    calib::kitti::write_odometry_single(&out, &k, &tr).unwrap();
    let rig = calib::load(&out).unwrap();
    assert_eq!(calib::detect(&out).unwrap().0, calib::Format::KittiOdometry);
    let cam = rig.get("image_2").unwrap();
    // 13 significant digits are written.
    assert!((cam.k - k).abs().max() < 1e-9, "{}", cam.k - k);
    assert!((cam.t_cam_lidar - tr).abs().max() < 1e-12);
    // A stereo set: P1 with a baseline b gives t_cam_lidar = [I | (b, 0, 0)] * Tr.
    let mut p = [Matrix3x4::zeros(); 4];
    for (i, b) in [0.0, -0.54, 0.06, -0.47].iter().enumerate() {
        p[i].fixed_view_mut::<3, 3>(0, 0).copy_from(&k);
        p[i].set_column(3, &(k * nalgebra::Vector3::new(*b, 0.0, 0.0)));
    }
    calib::kitti::write_odometry(&out, &p, &tr).unwrap();
    let rig = calib::load(&out).unwrap();
    let shift = calib::geometry::from_rt(
        &Matrix3::identity(),
        &nalgebra::Vector3::new(-0.54, 0.0, 0.0),
    );
    assert!(
        (rig.get("image_1").unwrap().t_cam_lidar - shift * tr)
            .abs()
            .max()
            < 1e-12
    );
    // A non-rigid Tr is refused and nothing is written.
    let bad = d.path().join("bad.txt");
    assert!(calib::kitti::write_odometry_single(&bad, &k, &(tr * 2.0)).is_err());
    assert!(!bad.exists());
}

#[test]
fn toml_round_trip_of_every_real_rig() {
    let mut rigs = vec![calib::load(&fixtures().join("kitti360")).unwrap()];
    if let Some(data) = data("toml_round_trip_of_every_real_rig") {
        for rel in [
            "semantickitti/sequences/00/calib.txt",
            "kitti-object/training/calib/000000.txt",
            "kitti-raw/2011_09_26",
            "nuscenes/calib.json",
        ] {
            rigs.push(calib::load(&data.join(rel)).unwrap());
        }
    }
    // A camera with skew, rectification and distortion.
    let mut c = calib::Camera::pinhole(
        "skewed",
        640,
        480,
        Matrix3::new(500.0, 0.5, 319.5, 0.0, 499.0, 239.5, 0.0, 0.0, 1.0),
        Matrix4::identity(),
    );
    c.rect = Some(calib::geometry::rotation_from_rpy_deg(0.3, -0.2, 0.1));
    c.distortion = Some(calib::Distortion {
        k1: -0.3,
        k2: 0.1,
        p1: 1e-3,
        p2: -2e-4,
        k3: 0.0,
    });
    rigs.push(calib::Rig { cameras: vec![c] });
    let d = tempfile::tempdir().unwrap();
    for (i, rig) in rigs.iter().enumerate() {
        let out = d.path().join(format!("rig{i}.toml"));
        calib::rig_toml::write(&out, rig).unwrap();
        assert_eq!(
            &calib::load(&out).unwrap(),
            rig,
            "{}",
            calib::rig_toml::to_string(rig)
        );
    }
}

#[test]
fn example_rig_matches_the_kitti_file_it_was_written_from() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/rig.toml");
    let rig = calib::load(path.as_ref()).unwrap();
    assert_eq!(rig.names(), ["image_2", "sim_front"]);
    let sim = rig.get("sim_front").unwrap();
    assert_eq!((sim.width, sim.height), (1024, 512));
    assert_eq!(sim.distortion.unwrap().k3, 0.0);
    // Mounted at (0.3, 0, -0.13) in the lidar frame: that is its centre.
    let c = sim.centre_in_lidar().unwrap();
    assert!(
        (c - nalgebra::Vector3::new(0.3, 0.0, -0.13)).norm() < 1e-12,
        "{c}"
    );
    let Some(data) = data("example_rig_matches_the_kitti_file_it_was_written_from") else {
        return;
    };
    let kitti = calib::load(&data.join("kitti-object/training/calib/000000.txt")).unwrap();
    let (a, b) = (rig.get("image_2").unwrap(), kitti.get("image_2").unwrap());
    assert_eq!(a.k, b.k);
    assert!((a.t_cam_lidar - b.t_cam_lidar).abs().max() < 1e-15);
}
