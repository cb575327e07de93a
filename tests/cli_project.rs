//! `roadlabel project` through the real binary, on the real KITTI object frames copied into
//! temp dirs: the golden pixel counts, the dataset layout, bad frames reported by name while the
//! batch goes on, resuming.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn kitti_object() -> Option<PathBuf> {
    let p = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/kitti-object/training"
    ));
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: ../shared/data not found");
        None
    }
}

fn roadlabel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
        .args(args)
        .output()
        .expect("run roadlabel")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A drive holding the given frames of `kitti-object/training` (scan, image_2, calib).
fn drive(base: &Path, dir: &Path, frames: &[&str]) {
    for sub in ["velodyne", "image_2", "calib"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    for f in frames {
        for (sub, ext) in [("velodyne", "bin"), ("image_2", "png"), ("calib", "txt")] {
            std::fs::copy(
                base.join(format!("{sub}/{f}.{ext}")),
                dir.join(format!("{sub}/{f}.{ext}")),
            )
            .unwrap();
        }
    }
}

fn manifest(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap()
}

// The six (in-image points, distinct pixels) pairs of `projector/tests/kitti_golden.rs`, computed
// there with numpy (script in that file): P2 * R0_rect * Tr_velo_to_cam, depth > 0.1 m.
const GOLDEN: [(&str, u64, u64); 6] = [
    ("000000", 20259, 20209),
    ("000001", 18608, 18600),
    ("000002", 20181, 20164),
    ("000003", 18893, 18863),
    ("000004", 19044, 19034),
    ("000005", 19935, 19927),
];

#[test]
fn no_occlusion_no_labels_marks_exactly_the_numpy_pixels() {
    let Some(base) = kitti_object() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ds");
    let o = roadlabel(&[
        "project",
        "--drive",
        s(&base),
        "--calib",
        s(&base.join("calib")),
        "--no-occlusion",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = manifest(&out);
    let samples = m["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 6);
    for (rec, (f, pts, px)) in samples.iter().zip(GOLDEN) {
        assert_eq!(rec["name"], format!("{f}_image_2"));
        assert_eq!(rec["counts"]["kept"], pts, "{f}");
        assert_eq!(rec["counts"]["point_pixels"], px, "{f}");
        assert_eq!(rec["counts"]["road_pixels"], 0, "{f}");
    }
    for dir in ["images", "road", "points", "overlay"] {
        assert!(
            out.join(format!("{dir}/000005_image_2.png")).is_file(),
            "{dir}"
        );
    }
    assert_eq!(m["params"]["occlusion"], false);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("6 frames projected"), "{stdout}");
}

/// The image_2 camera of kitti-object/training/calib/000000.txt as a TOML rig with its image
/// size (1224 x 370), numbers from `calib/examples/rig.toml`.
const RIG_1224X370: &str = r#"
[[camera]]
name = "image_2"
width = 1224
height = 370
fx = 707.0493
fy = 707.0493
cx = 604.0814
cy = 180.5066
t_cam_lidar = [
    [-0.00159609942076306, -0.9999162467477257, -0.012840436309973332, 0.03809494613377218],
    [-0.005270645688933059, 0.012848695454066989, -0.9999035522454274, -0.061439069752791106],
    [0.999984790046273, -0.0015282672486530082, -0.0052907123281999745, -0.32756798283289784],
    [0.0, 0.0, 0.0, 1.0],
]
"#;

#[test]
fn image_size_differing_from_calibration_fails_that_frame_only() {
    let Some(base) = kitti_object() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("drive");
    // 000000 is 1224x370 like the rig; 000001 is 1242x375.
    drive(&base, &d, &["000000", "000001"]);
    let rig = tmp.path().join("rig.toml");
    std::fs::write(&rig, RIG_1224X370).unwrap();
    let out = tmp.path().join("ds");
    let o = roadlabel(&[
        "project",
        "--drive",
        s(&d),
        "--calib",
        s(&rig),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("frame 000001") && err.contains("1242x375") && err.contains("1224x370"),
        "{err}"
    );
    assert!(err.contains("1 of 2 frames failed"), "{err}");
    assert!(out.join("road/000000_image_2.png").is_file());
    assert!(!out.join("road/000001_image_2.png").exists());
    let m = manifest(&out);
    assert_eq!(m["samples"].as_array().unwrap().len(), 1);
    assert_eq!(m["failed"][0]["frame"], "000001");

    // A camera the calibration lacks: every frame fails, each named.
    let out2 = tmp.path().join("ds2");
    let o = roadlabel(&[
        "project",
        "--drive",
        s(&d),
        "--calib",
        s(&rig),
        "--cameras",
        "image_3",
        "--out",
        s(&out2),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    for f in ["000000", "000001"] {
        assert!(
            err.contains(&format!("frame {f}: calibration")) && err.contains("no camera `image_3`"),
            "{err}"
        );
    }
}

#[test]
fn label_count_mismatch_fails_that_frame_and_resume_skips_done_frames() {
    let Some(base) = kitti_object() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("drive");
    drive(&base, &d, &["000000", "000001"]);
    let labels = tmp.path().join("labels");
    std::fs::create_dir_all(&labels).unwrap();
    // 000000: ten labels for a 115,384-point scan. 000001: one road label (40) per point.
    std::fs::write(
        labels.join("000000.label"),
        [40u32; 10]
            .iter()
            .flat_map(|l| l.to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .unwrap();
    let n1 = std::fs::metadata(d.join("velodyne/000001.bin"))
        .unwrap()
        .len() as usize
        / 16;
    std::fs::write(
        labels.join("000001.label"),
        vec![40u32; n1]
            .iter()
            .flat_map(|l| l.to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .unwrap();
    let out = tmp.path().join("ds");
    let calib_dir = d.join("calib");
    let args = [
        "project",
        "--drive",
        s(&d),
        "--labels",
        s(&labels),
        "--calib",
        s(&calib_dir),
        "--out",
        s(&out),
    ];
    let o = roadlabel(&args);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("frame 000000") && err.contains("10") && err.contains("115384"),
        "{err}"
    );
    let m = manifest(&out);
    let rec = &m["samples"][0];
    assert_eq!(rec["frame"], "000001");
    // Every point is road: the road mask is the points mask, and as ground never fills the
    // occlusion z-buffer, no point is occluded.
    assert_eq!(rec["counts"]["road_pixels"], rec["counts"]["point_pixels"]);
    assert_eq!(rec["counts"]["occluded"].as_u64().unwrap(), 0);

    // Fix the labels: the second run skips 000001 and does 000000.
    let n0 = std::fs::metadata(d.join("velodyne/000000.bin"))
        .unwrap()
        .len() as usize
        / 16;
    std::fs::write(
        labels.join("000000.label"),
        vec![0u32; n0]
            .iter()
            .flat_map(|l| l.to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .unwrap();
    let o = roadlabel(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("1 frames projected, 1 skipped"), "{stdout}");
    let m = manifest(&out);
    // All of 000000 is unknown (0): both masks empty, every visible point counted as skipped.
    let rec = &m["samples"][0];
    assert_eq!(rec["frame"], "000000");
    assert_eq!(rec["counts"]["point_pixels"], 0);
    assert_eq!(rec["counts"]["kept"], 0);
    assert!(rec["counts"]["unknown_skipped"].as_u64().unwrap() > 15000);
}

/// `(kept road points on gt road, kept road points)` of a dataset made from `drive`.
fn gt_agreement(drive: &Path, out: &Path, extra: &[&str]) -> (u64, u64) {
    let labels = drive.join("labels");
    let mut args = vec![
        "project",
        "--drive",
        s(drive),
        "--labels",
        s(&labels),
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    let o = roadlabel(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = manifest(out);
    assert!(
        m["samples"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["gt"].is_string()),
        "gt_road/ not picked up"
    );
    let g = &m["gt_agreement"];
    (g[0].as_u64().unwrap(), g[1].as_u64().unwrap())
}

#[test]
fn occlusion_filter_drops_hidden_points_without_lowering_gt_road_agreement() {
    // The floor of issue 5: after the filter >= 98 % of the projected road points (ground-truth
    // classes 40 and 60 of the simulator) land on road pixels of the dense 2D mask, and the filter
    // never lowers that share. (Measured when written, while ground points still filled the
    // z-buffer: 3 frames, seed 7, vlp-32c, 640x192: 99.38 % without, 99.97 % with; the rise came
    // from far road dropped as hidden behind nearer road, which also removed most of the far
    // road on small images. Now ground does not occlude: 99.38 % both ways on this drive, whose
    // road points no object hides from the camera, while hidden non-road points are dropped.)
    let tmp = tempfile::tempdir().unwrap();
    let sim = tmp.path().join("sim");
    let o = roadlabel(&[
        "simulate",
        "--out",
        s(&sim),
        "--frames",
        "3",
        "--seed",
        "7",
        "--sensor",
        "vlp-32c",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let drive = sim.join("sequences/00");
    let (on0, all0) = gt_agreement(&drive, &tmp.path().join("off"), &["--no-occlusion"]);
    let (on1, all1) = gt_agreement(&drive, &tmp.path().join("on"), &[]);
    let (before, after) = (on0 as f64 / all0 as f64, on1 as f64 / all1 as f64);
    eprintln!(
        "road points on gt road: {:.2} % without occlusion filter, {:.2} % with",
        100.0 * before,
        100.0 * after
    );
    assert!(all1 > 1000 && all1 <= all0, "{all0} {all1}");
    assert!(after >= 0.98, "after {after}");
    assert!(after >= before, "before {before} after {after}");
    let occluded = |dir: &str| {
        manifest(&tmp.path().join(dir))["totals"]["occluded"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(occluded("off"), 0);
    assert!(occluded("on") > 100, "{}", occluded("on"));
}

#[test]
fn useless_projections_are_warned_about() {
    // A simulated drive projected with its own calibration gives no warning; with Tr's
    // translation moved 1000 km away no point falls in the image, and that is said.
    let tmp = tempfile::tempdir().unwrap();
    let sim = tmp.path().join("sim");
    let o = roadlabel(&[
        "simulate",
        "--out",
        s(&sim),
        "--frames",
        "1",
        "--seed",
        "3",
        "--image",
        "320x96",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let drive = sim.join("sequences/00");
    let project = |calib: &Path, out: &str| {
        roadlabel(&[
            "project",
            "--drive",
            s(&drive),
            "--labels",
            s(&drive.join("labels")),
            "--calib",
            s(calib),
            "--out",
            s(&tmp.path().join(out)),
        ])
    };
    let o = project(&drive.join("calib.txt"), "good");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let text = std::fs::read_to_string(drive.join("calib.txt")).unwrap();
    let far: String = text
        .lines()
        .map(|l| match l.strip_prefix("Tr: ") {
            Some(v) => {
                let mut x: Vec<String> = v.split_whitespace().map(String::from).collect();
                x[3] = "1e9".into();
                format!("Tr: {}", x.join(" "))
            }
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let bad = tmp.path().join("far.txt");
    std::fs::write(&bad, far + "\n").unwrap();
    let o = project(&bad, "far");
    let err = stderr(&o);
    assert!(err.contains("warning:") && err.contains("image"), "{err}");
    assert!(err.contains("look useless"), "{err}");
}
