//! Every parser on the real calibration files of `../shared/data`, against numpy.

mod common;
use common::*;

use nalgebra::{Matrix3x4, Matrix4, Vector4};

/// `P * M * [x; 1]` as (u, v, w).
fn pmx(p: &Matrix3x4<f64>, m: &Matrix4<f64>, x: [f64; 3]) -> (f64, f64, f64) {
    let h = p * (m * Vector4::new(x[0], x[1], x[2], 1.0));
    (h.x / h.z, h.y / h.z, h.z)
}

fn kitti_numbers(path: &std::path::Path, key: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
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

const PTS: [[f64; 3]; 3] = [[10.0, 1.0, -1.0], [20.0, -3.0, 0.5], [5.0, 2.0, -1.5]];

#[test]
fn odometry_sequence_00() {
    let Some(data) = data("odometry_sequence_00") else {
        return;
    };
    let path = data.join("semantickitti/sequences/00/calib.txt");
    let rig = calib::load(&path).unwrap();
    assert_eq!(
        calib::detect(&path).unwrap().0,
        calib::Format::KittiOdometry
    );
    assert_eq!(rig.names(), ["image_0", "image_1", "image_2", "image_3"]);
    let mut tr = Matrix4::identity();
    tr.fixed_view_mut::<3, 4>(0, 0)
        .copy_from(&Matrix3x4::from_row_slice(&kitti_numbers(&path, "Tr")));
    for (i, cam) in rig.cameras.iter().enumerate() {
        assert!(!cam.has_size() && cam.rect.is_none() && cam.distortion.is_none());
        let p = Matrix3x4::from_row_slice(&kitti_numbers(&path, &format!("P{i}")));
        for x in PTS {
            let (u, v, w) = pmx(&p, &tr, x);
            let pr = cam.project(x, 0.0).unwrap();
            close(pr.u, u, 1e-9, "u");
            close(pr.v, v, 1e-9, "v");
            close(pr.depth, w, 1e-12, "depth");
        }
    }
    // image_0 has P0 = K [I | 0]: its t_cam_lidar is Tr itself.
    assert!((rig.get("image_0").unwrap().t_cam_lidar - tr).abs().max() < 1e-15);
}

// numpy: P2 @ Tr @ [x;1] of sequence 00 scan 000000 in a 1241 x 376 image (the size of
// sequences 00-02), depth > 0, pixel floor(u + 0.5):  (points, pixels) = (19341, 19316).
#[test]
fn odometry_scan_count_matches_numpy() {
    let Some(data) = data("odometry_scan_count_matches_numpy") else {
        return;
    };
    let seq = data.join("semantickitti/sequences/00");
    let mut rig = calib::load(&seq).unwrap(); // a folder holding calib.txt
    rig.set_image_size("image_2", 1241, 376).unwrap();
    let pts = read_points(&seq.join("velodyne/000000.bin"), 4);
    assert_eq!(pts.len(), 124_668);
    assert_eq!(
        count_with_projector(rig.get("image_2").unwrap(), &pts),
        (19341, 19316)
    );
}

#[test]
fn object_and_road_files() {
    let Some(data) = data("object_and_road_files") else {
        return;
    };
    for rel in [
        "kitti-object/training/calib/000003.txt",
        "kitti-object/testing/calib/000005.txt",
        "kitti-road/training/calib/um_000000.txt",
        "kitti-road/testing/calib/um_000000.txt",
    ] {
        let path = data.join(rel);
        assert_eq!(
            calib::detect(&path).unwrap().0,
            calib::Format::KittiObject,
            "{rel}"
        );
        let rig = calib::load(&path).unwrap();
        assert_eq!(
            rig.names(),
            ["image_0", "image_1", "image_2", "image_3"],
            "{rel}"
        );
        let mut r0 = Matrix4::identity();
        r0.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&nalgebra::Matrix3::from_row_slice(&kitti_numbers(
                &path, "R0_rect",
            )));
        let mut tr = Matrix4::identity();
        tr.fixed_view_mut::<3, 4>(0, 0)
            .copy_from(&Matrix3x4::from_row_slice(&kitti_numbers(
                &path,
                "Tr_velo_to_cam",
            )));
        for (i, cam) in rig.cameras.iter().enumerate() {
            let p = Matrix3x4::from_row_slice(&kitti_numbers(&path, &format!("P{i}")));
            for x in PTS {
                let (u, v, w) = pmx(&p, &(r0 * tr), x);
                let pr = cam.project(x, 0.0).unwrap();
                close(pr.u, u, 1e-9, rel);
                close(pr.v, v, 1e-9, rel);
                close(pr.depth, w, 1e-12, rel);
            }
        }
    }
}

// numpy (golden2.py in the report): P_rect_02 @ R_rect_00 @ [R|T] of calib_velo_to_cam, and
// for the raw camera K_02 . distort(D_02) . ([R_02|T_02] @ [R|T] @ [x;1]):
//   raw image_02 [10, 1, -1]   540.5228872248709 250.01919713513007 9.71974003559687
//   raw image_02 [20, -3, 0.5] 721.3051684731835 158.29776538879227 19.73437341419685
//   raw image_02 [5, 2, -1.5]  314.8455356351179 402.05866088033554 4.714911806667408
//   raw image_02_raw [10, 1, -1]   606.0137632651575 325.3074004032417 9.72136974609848
//   raw image_02_raw [20, -3, 0.5] 846.3439043628726 208.21217786475887 19.725973659116697
//   raw image_02_raw [5, 2, -1.5]  336.0403336446203 497.78665715042007 4.718965610020745
//   velodyne_front_half.bin (57,093 points) in image_02 (1242 x 375): (18967, 18954)
// and in image_02_raw (1392 x 512), keeping r^2 = x^2 + y^2 <= s_max, the smallest positive
// root of 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 (np.roots): s_max = 1.4650074062952307,
// (points, pixels) = (22479, 22469); without that limit 4,719 more points (27198) would fold
// back into the image from outside the lens's field of view.
#[test]
fn kitti_raw_pair() {
    let Some(data) = data("kitti_raw_pair") else {
        return;
    };
    let dir = data.join("kitti-raw/2011_09_26");
    let rig = calib::load(&dir).unwrap();
    assert_eq!(
        rig,
        calib::load(&dir.join("calib_velo_to_cam.txt")).unwrap()
    );
    assert_eq!(rig, calib::load_kitti_raw(&dir).unwrap());
    let want_names = [
        "image_00",
        "image_01",
        "image_02",
        "image_03",
        "image_00_raw",
        "image_01_raw",
        "image_02_raw",
        "image_03_raw",
    ];
    assert_eq!(rig.names(), want_names);
    let rect = rig.get("image_02").unwrap();
    assert_eq!((rect.width, rect.height), (1242, 375));
    assert!(rect.distortion.is_none());
    let raw = rig.get("image_02_raw").unwrap();
    assert_eq!((raw.width, raw.height), (1392, 512));
    assert_eq!(raw.distortion.unwrap().k1, -3.691481e-01);
    let want_rect = [
        (540.5228872248709, 250.01919713513007, 9.71974003559687),
        (721.3051684731835, 158.29776538879227, 19.73437341419685),
        (314.8455356351179, 402.05866088033554, 4.714911806667408),
    ];
    let want_raw = [
        (606.0137632651575, 325.3074004032417, 9.72136974609848),
        (846.3439043628726, 208.21217786475887, 19.725973659116697),
        (336.0403336446203, 497.78665715042007, 4.718965610020745),
    ];
    for (i, x) in PTS.iter().enumerate() {
        for (cam, want) in [(rect, want_rect[i]), (raw, want_raw[i])] {
            let pr = cam.project(*x, 0.0).unwrap();
            close(pr.u, want.0, 1e-9, &cam.name);
            close(pr.v, want.1, 1e-9, &cam.name);
            close(pr.depth, want.2, 1e-12, &cam.name);
        }
    }
    let pts = read_points(&dir.join("frame/velodyne_front_half.bin"), 4);
    assert_eq!(pts.len(), 57_093);
    assert_eq!(count_with_projector(rect, &pts), (18967, 18954));
    close(
        raw.distortion.unwrap().max_radius2(),
        1.4650074062952307,
        1e-9,
        "s_max",
    );
    assert_eq!(count_in_image(raw, &pts), (22479, 22469));
    assert_eq!(count_with_projector(raw, &pts), (22479, 22469));
}

// numpy: K = cam2img, X = lidar2cam @ [x;1], depth X[2] > 0, inside 1600 x 900, of the
// 34,688-point LIDAR_TOP sweep: (points, pixels) per camera.
#[test]
fn nuscenes_json() {
    let Some(data) = data("nuscenes_json") else {
        return;
    };
    let dir = data.join("nuscenes");
    let rig = calib::load(&dir.join("calib.json")).unwrap();
    let want = [
        ("CAM_FRONT", 3060, 3059),
        ("CAM_FRONT_RIGHT", 3079, 3079),
        ("CAM_FRONT_LEFT", 3701, 3699),
        ("CAM_BACK", 4825, 4825),
        ("CAM_BACK_LEFT", 4096, 4096),
        ("CAM_BACK_RIGHT", 3376, 3376),
    ];
    assert_eq!(rig.names(), want.map(|w| w.0));
    let lidar = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().ends_with(".pcd.bin"))
        .unwrap();
    let pts = read_points(&lidar, 5);
    assert_eq!(pts.len(), 34_688);
    for (name, n, px) in want {
        let cam = rig.get(name).unwrap();
        assert_eq!((cam.width, cam.height), (1600, 900));
        assert_eq!(count_in_image(cam, &pts), (n, px), "{name}");
        assert_eq!(count_with_projector(cam, &pts), (n, px), "{name}");
    }
}

// The mmdetection3d KITTI JSON: CAM2 with cam2img = P2 (4x4) and lidar2cam = R0_rect * Tr;
// its projection must equal the KITTI text calib of the same frame (um_000000 / 000008 share
// the 2011_09_26 calibration).
#[test]
fn mmdet3d_kitti_json() {
    let Some(data) = data("mmdet3d_kitti_json") else {
        return;
    };
    let rig = calib::load(&data.join("kitti-object/reduced/000008_calib.json")).unwrap();
    assert_eq!(rig.names(), ["CAM2"]);
    let cam = rig.get("CAM2").unwrap();
    assert_eq!((cam.width, cam.height), (1242, 375));
    let text = calib::load(&data.join("kitti-road/training/calib/um_000000.txt")).unwrap();
    let other = text.get("image_2").unwrap();
    for x in PTS {
        let (a, b) = (cam.project(x, 0.0).unwrap(), other.project(x, 0.0).unwrap());
        // The JSON holds float32-rounded matrices: agreement to ~1e-4 px.
        close(a.u, b.u, 1e-3, "u");
        close(a.v, b.v, 1e-3, "v");
    }
}

// numpy, fixture tests/data/calib/kitti360 (values of the published KITTI-360 calibration):
// P_rect_0x @ R_rect_00 @ inv(cam_to_velo) @ [x;1] -> u, v, w:
//   P_rect_00 [10, 1, -1]   664.4215502211639 237.64316739514953 9.25418557944785
//   P_rect_01 [10, 1, -1]   628.9436864824955 237.64316739514953 9.25418557944785
//   P_rect_00 [20, -3, 0.5] 802.859018246743 167.78688391301972 18.89092480490914
//   P_rect_01 [20, -3, 0.5] 785.4793114091676 167.78688391301972 18.89092480490914
//   P_rect_00 [5, 2, -1.5]  491.0763032940674 357.0944972206382 4.369198641402319
//   P_rect_01 [5, 2, -1.5]  415.93237829856196 357.0944972206382 4.369198641402319
#[test]
fn kitti360_fixture() {
    let dir = fixtures().join("kitti360");
    let rig = calib::load(&dir).unwrap();
    assert_eq!(rig, calib::load(&dir.join("perspective.txt")).unwrap());
    assert_eq!(rig, calib::load_kitti360(&dir).unwrap());
    assert_eq!(rig.names(), ["image_00", "image_01"]);
    let want = [
        [
            (664.4215502211639, 237.64316739514953, 9.25418557944785),
            (628.9436864824955, 237.64316739514953, 9.25418557944785),
        ],
        [
            (802.859018246743, 167.78688391301972, 18.89092480490914),
            (785.4793114091676, 167.78688391301972, 18.89092480490914),
        ],
        [
            (491.0763032940674, 357.0944972206382, 4.369198641402319),
            (415.93237829856196, 357.0944972206382, 4.369198641402319),
        ],
    ];
    for (i, x) in PTS.iter().enumerate() {
        for (j, cam) in rig.cameras.iter().enumerate() {
            assert_eq!((cam.width, cam.height), (1408, 376));
            let pr = cam.project(*x, 0.0).unwrap();
            close(pr.u, want[i][j].0, 1e-9, &cam.name);
            close(pr.v, want[i][j].1, 1e-9, &cam.name);
            close(pr.depth, want[i][j].2, 1e-12, &cam.name);
        }
    }
}
