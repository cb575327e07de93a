//! `build_dataset` on the real KITTI object frames: layout, counts equal to the golden numpy
//! figures (see `kitti_golden.rs`), evocargo `.npy` files, resuming and `force`.

use std::path::PathBuf;

use projector::dataset::{build_dataset, DatasetOptions, FrameOutcome};
use projector::ProjectParams;

fn kitti_object() -> Option<PathBuf> {
    let p = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/kitti-object/training"
    ));
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: ../shared/data not found");
        None
    }
}

/// A drive with frames 000000 and 000004 only (velodyne, image_2, calib), to keep the test quick.
fn small_drive(base: &std::path::Path, dir: &std::path::Path) {
    for sub in ["velodyne", "image_2", "calib"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    for f in ["000000", "000004"] {
        std::fs::copy(
            base.join(format!("velodyne/{f}.bin")),
            dir.join(format!("velodyne/{f}.bin")),
        )
        .unwrap();
        std::fs::copy(
            base.join(format!("image_2/{f}.png")),
            dir.join(format!("image_2/{f}.png")),
        )
        .unwrap();
        std::fs::copy(
            base.join(format!("calib/{f}.txt")),
            dir.join(format!("calib/{f}.txt")),
        )
        .unwrap();
    }
}

#[test]
fn kitti_object_dataset_layout_counts_and_resume() {
    let Some(base) = kitti_object() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let drive = tmp.path().join("drive");
    small_drive(&base, &drive);
    let out = tmp.path().join("ds");
    let mut opts = DatasetOptions {
        drive: drive.clone(),
        labels: None,
        calib: drive.join("calib"),
        cameras: None,
        out: out.clone(),
        params: ProjectParams {
            occlusion: false,
            ..Default::default()
        },
        evocargo: true,
        val_every: 2,
        force: false,
        neighbours: None,
    };
    let none = |_: &str, _: &FrameOutcome| {};
    let s = build_dataset(&opts, &none).unwrap();
    assert_eq!((s.done, s.skipped, s.failed.len()), (2, 0, 0));
    let m = &s.manifest;
    // image_3 has no folder in this drive: only image_2 is chosen.
    assert_eq!(m.cameras, vec!["image_2".to_string()]);
    assert_eq!(m.samples.len(), 2);
    // Golden numpy values of kitti_golden.rs: (in_image, distinct pixels).
    let want = [
        ("000000", 1224, 370, 20259, 20209, "train"),
        ("000004", 1242, 375, 19044, 19034, "val"),
    ];
    for (rec, (f, w, h, pts, px, split)) in m.samples.iter().zip(want) {
        assert_eq!((rec.frame.as_str(), rec.width, rec.height), (f, w, h));
        assert_eq!(
            (
                rec.counts.kept,
                rec.counts.point_pixels,
                rec.counts.road_pixels
            ),
            (pts, px, 0)
        );
        assert_eq!(rec.split, split);
        for p in [&rec.image, &rec.road, &rec.points, &rec.overlay] {
            assert!(out.join(p).is_file(), "{p}");
        }
        assert!(rec.gt.is_none());
        let pm = image::open(out.join(&rec.points)).unwrap().to_luma8();
        assert_eq!(pm.as_raw().iter().filter(|&&v| v == 255).count(), px);
        assert_eq!(
            pm.as_raw().iter().filter(|&&v| v != 0 && v != 255).count(),
            0
        );
        // The image is copied byte for byte.
        assert_eq!(
            std::fs::read(out.join(&rec.image)).unwrap(),
            std::fs::read(drive.join(format!("image_2/{f}.png"))).unwrap()
        );
        // evocargo: .npy of (row, col) int64, one row per distinct pixel.
        let npy =
            std::fs::read(out.join(format!("seg_points_total/{split}/{f}_image_2.npy"))).unwrap();
        assert_eq!(npy.len(), 128 + px * 16);
        let first = (
            i64::from_le_bytes(npy[128..136].try_into().unwrap()),
            i64::from_le_bytes(npy[136..144].try_into().unwrap()),
        );
        assert_eq!(pm.get_pixel(first.1 as u32, first.0 as u32)[0], 255);
        let road = std::fs::read(out.join(format!("seg_points/{split}/{f}_image_2.npy"))).unwrap();
        assert_eq!(road.len(), 128);
        assert!(out
            .join(format!("images/{split}/{f}_image_2.jpg"))
            .is_file());
    }
    let on_disk: projector::dataset::Manifest =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(&on_disk, m);
    assert_eq!(m.totals.kept, 20259 + 19044);

    // Resume: nothing to do. Remove one output: that frame alone is redone.
    let s = build_dataset(&opts, &none).unwrap();
    assert_eq!((s.done, s.skipped), (0, 2));
    assert_eq!(&s.manifest, m);
    std::fs::remove_file(out.join("road/000004_image_2.png")).unwrap();
    let s = build_dataset(&opts, &none).unwrap();
    assert_eq!((s.done, s.skipped), (1, 1));
    opts.force = true;
    let s = build_dataset(&opts, &none).unwrap();
    assert_eq!((s.done, s.skipped), (2, 0));
    // No temporary files are left behind.
    for d in ["images", "road", "points", "overlay", "meta"] {
        for e in std::fs::read_dir(out.join(d)).unwrap() {
            let p = e.unwrap().path();
            assert!(!p.to_string_lossy().ends_with(".tmp"), "{}", p.display());
        }
    }
}

#[test]
fn kitti_road_gt_is_converted_magenta_to_255() {
    let Some(obj) = kitti_object() else { return };
    let road = obj.join("../../kitti-road/training");
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("drive");
    for sub in ["velodyne", "image_2", "calib", "gt_image_2"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
    }
    // The shared data has no KITTI road scan: a KITTI object scan stands in (only the layout and
    // the mask conversion are under test).
    std::fs::copy(
        obj.join("velodyne/000000.bin"),
        d.join("velodyne/um_000000.bin"),
    )
    .unwrap();
    std::fs::copy(
        road.join("image_2/um_000000.png"),
        d.join("image_2/um_000000.png"),
    )
    .unwrap();
    std::fs::copy(
        road.join("calib/um_000000.txt"),
        d.join("calib/um_000000.txt"),
    )
    .unwrap();
    for g in ["um_road_000000.png", "um_lane_000000.png"] {
        std::fs::copy(
            road.join("gt_image_2").join(g),
            d.join("gt_image_2").join(g),
        )
        .unwrap();
    }
    let out = tmp.path().join("ds");
    let opts = DatasetOptions {
        drive: d.clone(),
        labels: None,
        calib: d.join("calib"),
        cameras: Some(vec!["image_2".into()]),
        out: out.clone(),
        params: ProjectParams::default(),
        evocargo: true,
        val_every: 5,
        force: false,
        neighbours: None,
    };
    let s = build_dataset(&opts, &|_: &str, _: &FrameOutcome| {}).unwrap();
    assert!(s.failed.is_empty(), "{:?}", s.failed);
    let rec = &s.manifest.samples[0];
    assert_eq!(rec.gt.as_deref(), Some("gt/um_000000_image_2.png"));
    // Without labels no point is road, so none can agree.
    assert_eq!(rec.road_points_on_gt, Some(0));
    let gt = image::open(out.join("gt/um_000000_image_2.png"))
        .unwrap()
        .to_luma8();
    // numpy: (np.array(Image.open('um_road_000000.png').convert('RGB')) == [255, 0, 255]).all(-1).sum()
    assert_eq!(gt.as_raw().iter().filter(|&&v| v == 255).count(), 61316);
    // numpy: ... == [0, 0, 0]: KITTI's "don't care" pixels, void (128) in gt/.
    assert_eq!(gt.as_raw().iter().filter(|&&v| v == 128).count(), 5470);
    assert_eq!(
        gt.as_raw()
            .iter()
            .filter(|&&v| v != 0 && v != 128 && v != 255)
            .count(),
        0
    );
    // The paper's layout has no void: its masks hold road (255) and everything else (0).
    let sm = image::open(out.join("seg_masks/train/um_000000_image_2.png"))
        .unwrap()
        .to_luma8();
    let binary: Vec<u8> = gt
        .as_raw()
        .iter()
        .map(|&v| if v == 255 { 255 } else { 0 })
        .collect();
    assert_eq!(sm.as_raw(), &binary);
}

#[test]
fn every_calibrated_camera_with_an_image_folder_is_used() {
    let Some(base) = kitti_object() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("drive");
    for sub in ["velodyne", "image_2", "image_3"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
    }
    std::fs::copy(
        base.join("velodyne/000000.bin"),
        d.join("velodyne/000000.bin"),
    )
    .unwrap();
    // The sample has no right image: the left one stands in (same size, 1224 x 370).
    for cam in ["image_2", "image_3"] {
        std::fs::copy(
            base.join("image_2/000000.png"),
            d.join(cam).join("000000.png"),
        )
        .unwrap();
    }
    let opts = DatasetOptions {
        drive: d.clone(),
        labels: None,
        calib: base.join("calib/000000.txt"),
        cameras: None,
        out: tmp.path().join("ds"),
        params: ProjectParams {
            occlusion: false,
            ..Default::default()
        },
        evocargo: false,
        val_every: 5,
        force: false,
        neighbours: None,
    };
    let s = build_dataset(&opts, &|_: &str, _: &FrameOutcome| {}).unwrap();
    assert_eq!(
        s.manifest.cameras,
        vec!["image_2".to_string(), "image_3".to_string()]
    );
    let names: Vec<&str> = s.manifest.samples.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["000000_image_2", "000000_image_3"]);
    let (left, right) = (&s.manifest.samples[0].counts, &s.manifest.samples[1].counts);
    assert_eq!(left.kept, 20259);
    // P3 sits 0.54 m to the right of P2: a different, similar-sized set of points.
    assert!(right.kept > 15000 && right.kept != left.kept, "{right:?}");
}

// numpy (the `nuscenes/calib.json` convention: uvw = cam2img * (lidar2cam * [x y z 1])[:3]):
//
//     c = json.load(open(d + 'calib.json'))
//     pts = np.fromfile(d + c['lidar_points']['lidar_path'], dtype=np.float32).reshape(-1, 5)
//     X = np.hstack([pts[:, :3].astype(np.float64), np.ones((len(pts), 1))])
//     for name, v in c['images'].items():
//         y = (np.array(v['cam2img']) @ (np.array(v['lidar2cam']) @ X.T)[:3]).T
//         front = y[:, 2] > 0.1
//         c_ = np.floor(y[:, 0] / y[:, 2] + 0.5); r = np.floor(y[:, 1] / y[:, 2] + 0.5)
//         ins = front & (c_ >= 0) & (c_ < 1600) & (r >= 0) & (r < 900)
//         print(name, int(front.sum()), int(ins.sum()),
//               len(np.unique(r[ins].astype(np.int64) * 1600 + c_[ins].astype(np.int64))))
const NUSCENES: [(&str, usize, usize, usize); 6] = [
    ("CAM_FRONT", 12115, 3060, 3059),
    ("CAM_FRONT_RIGHT", 11967, 3079, 3079),
    ("CAM_FRONT_LEFT", 13260, 3701, 3699),
    ("CAM_BACK", 11741, 4825, 4825),
    ("CAM_BACK_LEFT", 13936, 4096, 4096),
    ("CAM_BACK_RIGHT", 12163, 3376, 3376),
];

#[test]
fn nuscenes_sample_into_six_cameras_equals_numpy() {
    let Some(obj) = kitti_object() else { return };
    let nu = obj.join("../../nuscenes");
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("drive");
    std::fs::create_dir_all(d.join("velodyne")).unwrap();
    for e in std::fs::read_dir(&nu).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".pcd.bin") {
            std::fs::copy(&p, d.join("velodyne/sample.pcd.bin")).unwrap();
        } else if let Some((_, cam)) = name.strip_suffix(".jpg").and_then(|n| n.split_once("__")) {
            let cam = cam.split("__").next().unwrap();
            std::fs::create_dir_all(d.join(cam)).unwrap();
            std::fs::copy(&p, d.join(cam).join("sample.jpg")).unwrap();
        }
    }
    let opts = DatasetOptions {
        drive: d.clone(),
        labels: None,
        calib: nu.join("calib.json"),
        cameras: None,
        out: tmp.path().join("ds"),
        params: ProjectParams {
            occlusion: false,
            ..Default::default()
        },
        evocargo: false,
        val_every: 5,
        force: false,
        neighbours: None,
    };
    let s = build_dataset(&opts, &|_: &str, _: &FrameOutcome| {}).unwrap();
    assert!(s.failed.is_empty(), "{:?}", s.failed);
    assert_eq!(s.manifest.samples.len(), 6);
    for (cam, in_front, in_image, pixels) in NUSCENES {
        let r = s.manifest.samples.iter().find(|r| r.camera == cam).unwrap();
        assert_eq!((r.width, r.height), (1600, 900));
        assert_eq!(
            (r.counts.points, r.counts.in_front),
            (34688, in_front),
            "{cam}"
        );
        assert_eq!(
            (r.counts.in_image, r.counts.point_pixels),
            (in_image, pixels),
            "{cam}"
        );
        // JPEG inputs are stored as PNG.
        let img = image::open(tmp.path().join("ds").join(&r.image)).unwrap();
        assert_eq!((img.width(), img.height()), (1600, 900));
    }
}
