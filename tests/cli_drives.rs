//! `info`, `label` and `project` on drives of other layouts than KITTI odometry: a KITTI raw
//! synced drive laid out from the real frame of `../shared/data/kitti-raw` (skipped with a
//! message when it is absent), and `--layout` usage errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn shared() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: ../shared/data not found");
        None
    }
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
        .args(args)
        .output()
        .expect("run roadlabel")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `<tmp>/2011_09_26/2011_09_26_drive_0001_sync` with the real frame as frames 0 and 1.
fn kitti_raw(d: &Path, tmp: &Path) -> PathBuf {
    let date = tmp.join("2011_09_26");
    let drive = date.join("2011_09_26_drive_0001_sync");
    for sub in ["velodyne_points/data", "image_02/data"] {
        std::fs::create_dir_all(drive.join(sub)).unwrap();
    }
    let src = d.join("kitti-raw/2011_09_26");
    for f in ["calib_cam_to_cam.txt", "calib_velo_to_cam.txt"] {
        std::fs::copy(src.join(f), date.join(f)).unwrap();
    }
    for i in 0..2 {
        let n = format!("{i:010}");
        std::fs::copy(
            src.join("frame/velodyne_front_half.bin"),
            drive.join(format!("velodyne_points/data/{n}.bin")),
        )
        .unwrap();
        std::fs::copy(
            src.join("frame/image_02.png"),
            drive.join(format!("image_02/data/{n}.png")),
        )
        .unwrap();
    }
    drive
}

#[test]
fn info_label_and_project_read_a_kitti_raw_drive() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let drive = kitti_raw(&d, tmp.path());
    let p = drive.to_str().unwrap();
    let v: serde_json::Value = serde_json::from_str(&ok(&run(&["info", "--json", p]))).unwrap();
    assert_eq!(v["layout"], "kitti-raw");
    assert_eq!(v["frames"], 2);
    assert_eq!(v["first_frame"], "0000000000");
    let cams = v["cameras"].as_array().unwrap();
    let c2 = cams.iter().find(|c| c["name"] == "image_02").unwrap();
    assert_eq!(c2["frames_with_images"], 2);
    // P_rect_02 of calib_cam_to_cam.txt: fx 7.215377e+02.
    assert!((c2["fx"].as_f64().unwrap() - 721.5377).abs() < 1e-3);
    let text = ok(&run(&["info", p]));
    assert!(text.contains("layout kitti-raw, 2 frames"), "{text}");

    let lab = tmp.path().join("lab");
    let s = ok(&run(&["label", p, "--out", lab.to_str().unwrap()]));
    assert!(s.contains("labelled 2 frames"), "{s}");
    assert!(lab.join("labels/0000000001.label").is_file());

    let ds = tmp.path().join("ds");
    let labels = lab.join("labels");
    let s = ok(&run(&[
        "project",
        "--drive",
        p,
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        ds.to_str().unwrap(),
    ]));
    assert!(s.contains("2 frames projected"), "{s}");
    assert!(ds.join("road/0000000001_image_02.png").is_file());
}

#[test]
fn a_forced_layout_that_does_not_fit_is_an_error_and_a_bad_one_a_usage_error() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().to_str().unwrap();
    let o = run(&["info", "--layout", "kitti-raw", p]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("velodyne_points/data"), "{e}");
    let o = run(&["label", p, "--out", p, "--layout", "velodyne"]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["label", p, "--out", p, "--max-stamp-gap", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}
