//! Every layout read from fixtures written here from the real samples of `../shared/data`
//! (skipped with a message when it is absent), with projected pixels checked against numpy.
//!
//! Golden pixels: `drives/tests/data/make_golden.py` (numpy only; run as its docstring says),
//! which also wrote the nuScenes v1.0 tables in `drives/tests/data/nuscenes/v1.0-mini/` from
//! the sample's `calib.json`. Each golden is `(point index, column, row)` with the point in
//! front of the camera, inside the image and more than 1e-3 px from a pixel border.

use std::path::{Path, PathBuf};

use drives::{Drive, ImageData, Layout, OpenOptions, Source};

fn shared() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipped: ../shared/data not found");
        None
    }
}

/// make_golden.py: P_rect_02 @ R_rect_00 @ [R|T] of kitti-raw/2011_09_26 on
/// frame/velodyne_front_half.bin.
const KITTI_RAW_IMAGE_02: [(usize, i64, i64); 8] = [
    (0, 562, 152),
    (997, 242, 159),
    (5982, 834, 158),
    (6979, 412, 181),
    (10967, 940, 191),
    (11964, 780, 205),
    (12961, 653, 209),
    (13958, 481, 220),
];

/// make_golden.py: cam2img @ lidar2cam of nuscenes/calib.json (rebuilt from the tables'
/// quaternions) on the LIDAR_TOP scan.
/// Golden pixels of one camera.
type Golden = &'static [(usize, i64, i64)];

const NUSCENES: [(&str, Golden); 6] = [
    (
        "CAM_FRONT",
        &[
            (5982, 139, 253),
            (8973, 908, 791),
            (9970, 1148, 646),
            (10967, 1391, 513),
        ],
    ),
    (
        "CAM_FRONT_RIGHT",
        &[
            (11964, 288, 337),
            (14955, 1103, 834),
            (15952, 1307, 685),
            (16949, 1553, 536),
        ],
    ),
    (
        "CAM_FRONT_LEFT",
        &[
            (2991, 697, 701),
            (3988, 961, 564),
            (4985, 1217, 419),
            (5982, 1497, 251),
        ],
    ),
    ("CAM_BACK", &[(27916, 1162, 693), (28913, 1361, 585)]),
    ("CAM_BACK_LEFT", &[(33898, 971, 828)]),
    (
        "CAM_BACK_RIGHT",
        &[
            (16949, 230, 551),
            (18943, 710, 237),
            (20937, 1287, 871),
            (21934, 1529, 723),
        ],
    ),
];

/// Project the golden points of frame 0 with `camera` and compare pixels.
fn check_pixels(d: &dyn Drive, camera: &str, golden: &[(usize, i64, i64)]) {
    let cloud = d.read_scan(0).unwrap();
    let rig = d.rig(0).unwrap();
    let cam = rig.get(camera).unwrap();
    for &(i, col, row) in golden {
        let p = cloud.xyz(i);
        let pr = cam
            .project([p[0] as f64, p[1] as f64, p[2] as f64], 0.05)
            .unwrap_or_else(|| panic!("{camera}: point {i} not projected"));
        assert_eq!(
            pr.pixel(),
            (col, row),
            "{:?} {camera} point {i}",
            d.layout()
        );
    }
}

#[test]
fn kitti_raw_drive_lists_reads_and_projects_like_numpy() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let path = drives::fixtures::kitti_raw(&d, tmp.path(), 1);
    assert_eq!(drives::detect(&path), Some(Layout::KittiRaw));
    let drive = drives::open(&path, &OpenOptions::default()).unwrap();
    assert_eq!(drive.layout(), Layout::KittiRaw);
    assert_eq!(drive.cameras(), vec!["image_02".to_string()]);
    let f = &drive.frames()[0];
    assert_eq!(f.name, "0000000000");
    // date -u -d '2011-09-26 13:02:25' +%s -> 1317042145
    assert!((f.timestamp_s.unwrap() - (1_317_042_145.0 + 0.964_389_445)).abs() < 1e-5);
    let rig = drive.rig(0).unwrap();
    assert_eq!(
        (
            rig.get("image_02").unwrap().width,
            rig.get("image_02").unwrap().height
        ),
        (1242, 375)
    );
    check_pixels(drive.as_ref(), "image_02", &KITTI_RAW_IMAGE_02);
    assert!(drive.poses().unwrap().is_none());
}

#[test]
fn nuscenes_tables_give_per_sample_calibration_like_numpy() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let root = drives::fixtures::nuscenes(&d, tmp.path());
    assert_eq!(drives::detect(&root), Some(Layout::Nuscenes));
    let drive = drives::open(&root, &OpenOptions::default()).unwrap();
    let names: Vec<String> = NUSCENES.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(drive.cameras(), names);
    let f = &drive.frames()[0];
    assert_eq!(
        f.name,
        "n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951"
    );
    assert_eq!(f.images.len(), 6);
    assert!(f.images.iter().all(|(_, s)| s.file().is_file()));
    assert_eq!(drive.read_scan(0).unwrap().len(), 34_688);
    for (cam, golden) in NUSCENES {
        check_pixels(drive.as_ref(), cam, golden);
    }
    let poses = drive.poses().unwrap().unwrap();
    assert_eq!(poses.len(), 1);
    assert!(poses[0].translation.vector.norm() < 1e-9);
}

#[test]
fn mcap_bag_reads_the_same_points_and_image_and_projects_like_numpy() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let bag = tmp.path().join("drive.mcap");
    let (cloud, img) = drives::fixtures::mcap_bag(&d, &bag);
    assert_eq!(drives::detect(&bag), Some(Layout::Mcap));
    let drive = drives::open(&bag, &OpenOptions::default()).unwrap();
    assert_eq!(drive.cameras(), vec!["cam2".to_string()]);
    assert_eq!(drive.frames().len(), 2);
    let got = drive.read_scan(0).unwrap();
    assert_eq!(
        (&got.x, &got.y, &got.z, &got.intensity),
        (&cloud.x, &cloud.y, &cloud.z, &cloud.intensity)
    );
    // Frame 0: the image 0.02 s later is within the 0.05 s default; frame 1 is 0.08 s from it.
    assert!(matches!(
        drive.frames()[0].image("cam2"),
        Some(Source::Message { .. })
    ));
    assert!(drive.frames()[1].image("cam2").is_none());
    match drive.image(0, "cam2").unwrap() {
        ImageData::Pixels(p) => assert!(p == img, "image pixels differ"),
        other => panic!("{other:?}"),
    }
    check_pixels(drive.as_ref(), "cam2", &KITTI_RAW_IMAGE_02);
    // A wider tolerance gives frame 1 the image too.
    let mut o = OpenOptions::default();
    o.mcap.max_gap_s = 0.1;
    assert!(drives::open(&bag, &o).unwrap().frames()[1]
        .image("cam2")
        .is_some());
    // A topic that is not there is named in the error.
    o.mcap.lidar_topic = Some("/points".into());
    let e = drives::open(&bag, &o).err().unwrap().to_string();
    assert!(
        e.contains("/points") && e.contains("/velodyne_points"),
        "{e}"
    );
}

#[test]
fn las_scans_with_kitti_raw_calibration_project_like_numpy() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let raw = drives::fixtures::kitti_raw(&d, tmp.path(), 1);
    let cloud = drives::read_scan(&raw.join("velodyne_points/data/0000000000.bin")).unwrap();
    let root = tmp.path().join("las");
    std::fs::create_dir_all(root.join("velodyne")).unwrap();
    drives::fixtures::copy(
        &raw.join("image_02/data/0000000000.png"),
        &root.join("image_02/000000.png"),
    );
    let mut b = las::Builder::from((1, 4));
    let t = las::Transform {
        scale: 1e-6,
        offset: 0.0,
    };
    b.transforms = las::Vector { x: t, y: t, z: t };
    let mut w =
        las::Writer::from_path(root.join("velodyne/000000.las"), b.into_header().unwrap()).unwrap();
    for i in 0..cloud.len() {
        let p = cloud.xyz(i);
        let it = cloud.intensity.as_ref().unwrap()[i];
        w.write_point(las::Point {
            x: p[0] as f64,
            y: p[1] as f64,
            z: p[2] as f64,
            intensity: (it * u16::MAX as f32).round() as u16,
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
    drop(w);
    let o = OpenOptions {
        calib: Some(tmp.path().join("2011_09_26")),
        ..Default::default()
    };
    let drive = drives::open(&root, &o).unwrap();
    assert_eq!(drive.layout(), Layout::Las);
    assert_eq!(drive.cameras(), vec!["image_02".to_string()]);
    let got = drive.read_scan(0).unwrap();
    assert_eq!(got.len(), cloud.len());
    let err = (0..got.len())
        .map(|i| (got.x[i] - cloud.x[i]).abs())
        .fold(0.0, f32::max);
    assert!(err < 1e-5, "{err}");
    check_pixels(drive.as_ref(), "image_02", &KITTI_RAW_IMAGE_02);
}

#[test]
fn georeferenced_las_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("utm.las");
    let mut b = las::Builder::from((1, 4));
    let t = |offset| las::Transform {
        scale: 0.01,
        offset,
    };
    b.transforms = las::Vector {
        x: t(500_000.0),
        y: t(5_400_000.0),
        z: t(0.0),
    };
    let mut w = las::Writer::from_path(&p, b.into_header().unwrap()).unwrap();
    w.write_point(las::Point {
        x: 500_000.0,
        y: 5_400_000.0,
        z: 100.0,
        ..Default::default()
    })
    .unwrap();
    w.close().unwrap();
    drop(w);
    let e = drives::read_scan(&p).unwrap_err().to_string();
    assert!(e.contains("georeferenced") && e.contains("utm.las"), "{e}");
}

#[test]
fn unknown_folders_and_misused_calibration_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let e = drives::open(tmp.path(), &OpenOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("not a drive of any known layout"), "{e}");
    std::fs::write(tmp.path().join("x.mcap"), b"not a bag").unwrap();
    let o = OpenOptions {
        calib: Some(tmp.path().into()),
        ..Default::default()
    };
    let e = drives::open(&tmp.path().join("x.mcap"), &o)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("--calib does not apply"), "{e}");
    let e = drives::open(&tmp.path().join("x.mcap"), &OpenOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("x.mcap"), "{e}");
}

/// make_golden.py: P_rect_00 @ R_rect_00 @ inv(cam_to_velo) on the KITTI raw frame.
const KITTI360_IMAGE_00: [(usize, i64, i64); 8] = [
    (0, 561, 152),
    (997, 241, 159),
    (5982, 830, 158),
    (6979, 409, 181),
    (10967, 937, 191),
    (11964, 779, 205),
    (12961, 651, 209),
    (13958, 479, 220),
];
/// make_golden.py: the lidar position of frame 1 in frame 0's lidar frame, `inv(P0 T) (P1 T)`
/// with `T = cam_to_pose inv(cam_to_velo)`, from the lines of `drives::fixtures`.
const KITTI360_REL_POSE_1_T: [f64; 3] = [2.199463448497511, 0.44217727523096073, 0.132894064938041];

#[test]
fn kitti360_sequence_projects_like_numpy_and_has_poses() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let root = drives::fixtures::kitti360(&d, tmp.path());
    let seq = drives::fixtures::KITTI360_SEQUENCE;
    let poses = root.join("data_poses").join(seq);
    for path in [root.clone(), root.join("data_3d_raw").join(seq)] {
        assert_eq!(drives::detect(&path), Some(Layout::Kitti360));
        let drive = drives::open(&path, &OpenOptions::default()).unwrap();
        assert_eq!(drive.cameras(), vec!["image_00".to_string()]);
        assert_eq!(drive.frames().len(), 2);
        let dt = drive.frames()[1].timestamp_s.unwrap() - drive.frames()[0].timestamp_s.unwrap();
        assert!((dt - 0.104).abs() < 1e-6, "{dt}");
        check_pixels(drive.as_ref(), "image_00", &KITTI360_IMAGE_00);
        let p = drive.poses().unwrap().unwrap();
        let t = p[1].translation.vector;
        // 1e-6 m: the pose is an isometry, its rotation re-orthonormalised from KITTI's
        // 9 printed numbers (numpy uses them as they are; they differ by about 1e-7 m here).
        for k in 0..3 {
            assert!((t[k] - KITTI360_REL_POSE_1_T[k]).abs() < 1e-6, "{t:?}");
        }
    }
    // A frame without a pose line is named.
    std::fs::write(
        poses.join("poses.txt"),
        format!("0 {}\n", drives::fixtures::KITTI360_POSES[0]),
    )
    .unwrap();
    let e = drives::open(&root, &OpenOptions::default())
        .unwrap()
        .poses()
        .unwrap_err()
        .to_string();
    assert!(e.contains("no pose of frame 1"), "{e}");
}
