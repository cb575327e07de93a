//! `info`, `label`, `project` and `run` on drives of other layouts than KITTI odometry, laid
//! out by `drives::fixtures` from the real samples of `../shared/data` (skipped with a message
//! when it is absent), and `--layout` usage errors.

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

#[test]
fn info_label_and_project_read_a_kitti_raw_drive() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let drive = drives::fixtures::kitti_raw(&d, tmp.path(), 2);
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

/// `run` on one drive: label, project and train (one epoch, tiny) end to end.
fn run_end_to_end(drive: &Path, out: &Path, sensor: &str) -> String {
    let o = run(&[
        "run",
        drive.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--sensor",
        sensor,
        "--epochs",
        "1",
        "--size",
        "320x96",
        "--encoder",
        "resnet18",
    ]);
    let s = ok(&o);
    assert!(s.contains("projected-only training"), "{s}");
    assert!(out.join("train/last.safetensors").is_file(), "{s}");
    s
}

/// Number of files in `dir`.
fn files(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |r| r.count())
}

#[test]
fn run_goes_end_to_end_on_every_layout_with_cameras() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let raw = drives::fixtures::kitti_raw(&d, &t.join("raw"), 2);
    let k360 = drives::fixtures::kitti360(&d, &t.join("k360"));
    let nus = drives::fixtures::nuscenes(&d, &t.join("nus"));
    let bag = t.join("bag/drive.mcap");
    std::fs::create_dir_all(bag.parent().unwrap()).unwrap();
    drives::fixtures::mcap_bag(&d, &bag);
    // (drive, sensor, frames labelled, samples projected: frames x cameras with an image)
    for (drive, sensor, frames, samples) in [
        (&raw, "hdl-64e", 2, 2),
        (&k360, "hdl-64e", 2, 2),
        (&nus, "hdl-32e", 1, 6),
        (&bag, "hdl-64e", 2, 1),
    ] {
        let out = t.join("runs").join(drive.file_name().unwrap());
        let s = run_end_to_end(drive, &out, sensor);
        assert_eq!(
            files(&out.join("labels/labels")),
            frames,
            "{}: {s}",
            drive.display()
        );
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("dataset/manifest.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(
            m["samples"].as_array().unwrap().len(),
            samples,
            "{}: {s}",
            drive.display()
        );
    }
}

#[test]
fn run_goes_end_to_end_on_the_python_written_bag() {
    // drives/tests/data/mcap_python: 500 points drawn uniformly in a box (no real ground), a
    // 64x48 image matched to frame 0 only.
    let bag =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("drives/tests/data/mcap_python/python.mcap");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run(&[
        "run",
        bag.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--epochs",
        "1",
        "--size",
        "64x32",
        "--encoder",
        "resnet18",
    ]);
    let s = ok(&o);
    assert!(s.contains("projected 1 samples"), "{s}");
    assert!(out.join("train/last.safetensors").is_file());
    assert_eq!(files(&out.join("labels/labels")), 2);
}

#[test]
fn a_bag_whose_images_match_no_scan_projects_nothing_and_says_so() {
    // The Python bag's image is 0.02 s after the first scan: a 0.01 s tolerance matches none.
    let bag =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("drives/tests/data/mcap_python/python.mcap");
    let tmp = tempfile::tempdir().unwrap();
    let o = run(&[
        "project",
        "--drive",
        bag.to_str().unwrap(),
        "--max-stamp-gap",
        "0.01",
        "--out",
        tmp.path().join("ds").to_str().unwrap(),
    ]);
    let s = ok(&o);
    assert!(s.contains("0 samples"), "{s}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no sample written") && err.contains("--max-stamp-gap"),
        "{err}"
    );
}

#[test]
fn run_labels_every_good_frame_goes_on_with_them_and_a_rerun_labels_only_the_bad_one() {
    // A simulated drive of 3 frames whose frame 1 is cut to 10 bytes: run's label stage (the
    // library loop `roadlabel label` uses) labels frames 0 and 2 and names 000001.bin; the run
    // projects and trains on the others, records no stage as done and exits 1. With the scan
    // restored, a rerun labels only frame 1, trains from scratch and exits 0.
    let tmp = tempfile::tempdir().unwrap();
    let sim = tmp.path().join("sim");
    ok(&run(&[
        "simulate",
        "--out",
        sim.to_str().unwrap(),
        "--frames",
        "3",
        "--sensor",
        "vlp-16",
        "--image",
        "64x24",
    ]));
    let seq = sim.join("sequences/00");
    let scan = seq.join("velodyne/000001.bin");
    let good = std::fs::read(&scan).unwrap();
    std::fs::write(&scan, [0u8; 10]).unwrap();
    let out = tmp.path().join("r");
    let args = [
        "run",
        seq.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--sensor",
        "vlp-16",
        "--epochs",
        "1",
        "--size",
        "64x32",
    ];
    let o = run(&args);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("000001.bin") && err.contains("1 of 3 frames failed to label"),
        "{err}"
    );
    assert!(out.join("labels/labels/000000.label").is_file());
    assert!(out.join("labels/labels/000002.label").is_file());
    assert!(
        out.join("labels/stats/000002.json").is_file(),
        "label's stats"
    );
    assert!(
        out.join("train/last.safetensors").is_file(),
        "trained on the others"
    );
    let json = |p: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(p)).unwrap()).unwrap()
    };
    let stages = json("stages.json");
    assert_eq!(stages["partial"], true, "{stages}");
    assert_eq!(stages["done"].as_array().unwrap().len(), 0, "{stages}");
    let m = json("dataset/manifest.json");
    assert_eq!(m["failed"][0]["frame"], "000001", "{m}");

    std::fs::write(&scan, good).unwrap();
    let o = run(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("redone from scratch"), "{err}");
    let summary = json("labels/summary.json");
    assert_eq!(summary["labelled"], 1, "{summary}");
    assert_eq!(summary["skipped_done"], 2, "{summary}");
    assert_eq!(summary["frames_with_labels"], 3, "{summary}");
    let stages = json("stages.json");
    assert!(stages.get("partial").is_none(), "{stages}");
    assert_eq!(
        json("dataset/manifest.json")["failed"]
            .as_array()
            .unwrap()
            .len(),
        0
    );
}
