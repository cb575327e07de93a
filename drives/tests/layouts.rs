//! Every layout read from fixtures written here from the real samples of `../shared/data`
//! (skipped with a message when it is absent), with projected pixels checked against numpy.
//!
//! Golden pixels: `drives/tests/data/make_golden.py` (numpy only; run as its docstring says),
//! which also wrote the nuScenes v1.0 tables in `drives/tests/data/nuscenes/v1.0-mini/` from
//! the sample's `calib.json`. Each golden is `(point index, column, row)` with the point in
//! front of the camera, inside the image and more than 1e-3 px from a pixel border.

use std::path::{Path, PathBuf};

use drives::mcap::msgs::{self, CameraInfo, Header, Transform};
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

fn copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.parent().unwrap()).unwrap();
    std::fs::copy(from, to).unwrap();
}

/// A KITTI raw synced drive of the one real frame: `<tmp>/2011_09_26/2011_09_26_drive_0001_sync`.
fn kitti_raw_drive(d: &Path, tmp: &Path) -> PathBuf {
    let date = tmp.join("2011_09_26");
    for f in [
        "calib_cam_to_cam.txt",
        "calib_velo_to_cam.txt",
        "calib_imu_to_velo.txt",
    ] {
        copy(&d.join("kitti-raw/2011_09_26").join(f), &date.join(f));
    }
    let drive = date.join("2011_09_26_drive_0001_sync");
    let frame = d.join("kitti-raw/2011_09_26/frame");
    copy(
        &frame.join("velodyne_front_half.bin"),
        &drive.join("velodyne_points/data/0000000000.bin"),
    );
    copy(
        &frame.join("image_02.png"),
        &drive.join("image_02/data/0000000000.png"),
    );
    std::fs::write(
        drive.join("velodyne_points/timestamps.txt"),
        "2011-09-26 13:02:25.964389445\n",
    )
    .unwrap();
    drive
}

#[test]
fn kitti_raw_drive_lists_reads_and_projects_like_numpy() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let path = kitti_raw_drive(&d, tmp.path());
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
    let root = tmp.path().join("nuscenes");
    let tables = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nuscenes/v1.0-mini");
    for e in std::fs::read_dir(&tables).unwrap() {
        let p = e.unwrap().path();
        copy(&p, &root.join("v1.0-mini").join(p.file_name().unwrap()));
    }
    for e in std::fs::read_dir(d.join("nuscenes")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if let Some(ch) = name.split("__").nth(1) {
            copy(&p, &root.join("samples").join(ch).join(&name));
        }
    }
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

/// A bag holding the KITTI raw frame: two scans 0.1 s apart, one image 0.02 s after the first,
/// CameraInfo with K of P_rect_02, and tf_static base_link -> velodyne, base_link -> camera
/// (so the reader must chain them).
fn write_bag(d: &Path, bag: &Path) -> (autolabel::PointCloud, image::RgbImage) {
    let tmp = bag.parent().unwrap();
    let raw = drives::open(&kitti_raw_drive(d, tmp), &OpenOptions::default()).unwrap();
    let cloud = raw.read_scan(0).unwrap();
    let cam = raw.rig(0).unwrap().get("image_02").unwrap().clone();
    let img = image::open(d.join("kitti-raw/2011_09_26/frame/image_02.png"))
        .unwrap()
        .to_rgb8();
    let mut w =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(bag).unwrap())).unwrap();
    let mut chan = |topic: &str, schema: &str| {
        let s = w.add_schema(schema, "ros2msg", b"").unwrap();
        w.add_channel(s, topic, "cdr", &Default::default()).unwrap()
    };
    let (pc, im, ci, tf) = (
        chan("/velodyne_points", msgs::POINTCLOUD2),
        chan("/cam2/image_raw", msgs::IMAGE),
        chan("/cam2/camera_info", msgs::CAMERA_INFO),
        chan("/tf_static", msgs::TF_MESSAGE),
    );
    let t0: u64 = 1_317_042_145_964_389_445;
    let mut seq = 0;
    let mut put = |w: &mut mcap::Writer<_>, ch: u16, t: u64, data: &[u8]| {
        seq += 1;
        let h = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: seq,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&h, data).unwrap();
    };
    let hdr = |t: u64, f: &str| Header {
        stamp_ns: t,
        frame_id: f.into(),
    };
    // T_base_velo: 1.7 m up, yawed 10 degrees; T_base_cam = T_base_velo * T_cam_velo^-1.
    let base_velo = nalgebra::Isometry3::new(
        nalgebra::Vector3::new(0.3, 0.0, 1.7),
        nalgebra::Vector3::z() * 10f64.to_radians(),
    );
    let cam_velo = drives::poses::isometry(&cam.t_cam_lidar);
    let base_cam = base_velo * cam_velo.inverse();
    let tfm = |child: &str, iso: &nalgebra::Isometry3<f64>| {
        let q = iso.rotation.coords;
        Transform {
            parent: "base_link".into(),
            child: child.into(),
            translation: iso.translation.vector.into(),
            rotation_xyzw: [q.x, q.y, q.z, q.w],
        }
    };
    put(
        &mut w,
        tf,
        t0,
        &msgs::write_tf(&[tfm("velodyne", &base_velo), tfm("cam2_optical", &base_cam)]),
    );
    let k = cam.k;
    let info = CameraInfo {
        header: hdr(t0, "cam2_optical"),
        width: img.width(),
        height: img.height(),
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [
            k[(0, 0)],
            k[(0, 1)],
            k[(0, 2)],
            k[(1, 0)],
            k[(1, 1)],
            k[(1, 2)],
            k[(2, 0)],
            k[(2, 1)],
            k[(2, 2)],
        ],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            k[(0, 0)],
            0.0,
            k[(0, 2)],
            0.0,
            0.0,
            k[(1, 1)],
            k[(1, 2)],
            0.0,
            0.0,
            0.0,
            1.0,
            0.0,
        ],
    };
    put(&mut w, ci, t0, &msgs::write_camera_info(&info));
    put(
        &mut w,
        pc,
        t0,
        &msgs::write_pointcloud2(&hdr(t0, "velodyne"), &cloud),
    );
    put(
        &mut w,
        im,
        t0 + 20_000_000,
        &msgs::write_image(&hdr(t0 + 20_000_000, "cam2_optical"), &img),
    );
    put(
        &mut w,
        pc,
        t0 + 100_000_000,
        &msgs::write_pointcloud2(&hdr(t0 + 100_000_000, "velodyne"), &cloud),
    );
    w.finish().unwrap();
    (cloud, img)
}

#[test]
fn mcap_bag_reads_the_same_points_and_image_and_projects_like_numpy() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let bag = tmp.path().join("drive.mcap");
    let (cloud, img) = write_bag(&d, &bag);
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
    let raw = kitti_raw_drive(&d, tmp.path());
    let cloud = drives::read_scan(&raw.join("velodyne_points/data/0000000000.bin")).unwrap();
    let root = tmp.path().join("las");
    std::fs::create_dir_all(root.join("velodyne")).unwrap();
    copy(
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
/// make_golden.py: the calibration and poses lines written below, and the lidar position of
/// frame 1 in frame 0's lidar frame, `inv(P0 T) (P1 T)` with `T = cam_to_pose inv(cam_to_velo)`.
const C2V: &str = "0.0075337445526463135 0.014802486697248993 0.99986200999951302 0.27290342681154151 -0.99997146167539408 0.00072807324572306471 0.007523790233273776 -0.0019692658629497494 -0.00061660204650943276 -0.99989014418582978 0.014807551144296981 -0.072285900515428422";
const CAM_TO_POSE: &str = "0 0 1 1.5 -1 0 0 0 0 -1 0 1";
const POSE0: &str = "0.95533648912560598 -0.29552020666133955 0 100 0.29552020666133955 0.95533648912560598 0 200 0 0 1 5";
const POSE1: &str = "0.93937271284737889 -0.34289780745545134 0 102 0.34289780745545134 0.93937271284737889 0 201 0 0 1 5.0999999999999996";
const KITTI360_REL_POSE_1_T: [f64; 3] = [2.199463448497511, 0.44217727523096073, 0.132894064938041];

#[test]
fn kitti360_sequence_projects_like_numpy_and_has_poses() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("KITTI-360");
    let seq = "2013_05_28_drive_0000_sync";
    let raw = d.join("kitti-raw/2011_09_26");
    // The KITTI raw intrinsics file has the keys of KITTI-360's perspective.txt.
    copy(
        &raw.join("calib_cam_to_cam.txt"),
        &root.join("calibration/perspective.txt"),
    );
    std::fs::write(root.join("calibration/calib_cam_to_velo.txt"), C2V).unwrap();
    std::fs::write(
        root.join("calibration/calib_cam_to_pose.txt"),
        format!("image_00: {CAM_TO_POSE}\n"),
    )
    .unwrap();
    let vel = root.join("data_3d_raw").join(seq).join("velodyne_points");
    for i in 0..2 {
        copy(
            &raw.join("frame/velodyne_front_half.bin"),
            &vel.join(format!("data/000000000{i}.bin")),
        );
        copy(
            &raw.join("frame/image_02.png"),
            &root
                .join("data_2d_raw")
                .join(seq)
                .join(format!("image_00/data_rect/000000000{i}.png")),
        );
    }
    std::fs::write(
        vel.join("timestamps.txt"),
        "2013-05-28 08:46:02.906000000\n2013-05-28 08:46:03.010000000\n",
    )
    .unwrap();
    let poses = root.join("data_poses").join(seq);
    std::fs::create_dir_all(&poses).unwrap();
    std::fs::write(poses.join("poses.txt"), format!("0 {POSE0}\n1 {POSE1}\n")).unwrap();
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
    std::fs::write(poses.join("poses.txt"), format!("0 {POSE0}\n")).unwrap();
    let e = drives::open(&root, &OpenOptions::default())
        .unwrap()
        .poses()
        .unwrap_err()
        .to_string();
    assert!(e.contains("no pose of frame 1"), "{e}");
}
