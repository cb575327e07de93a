//! `roadlabel simulate` end to end: the real binary on a tiny drive, and its errors.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
}

#[test]
fn simulate_writes_a_kitti_sequence() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let o = bin()
        .args([
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "2",
            "--sensor",
            "vlp-16",
            "--image",
            "64x24",
            "--seed",
            "9",
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("wrote 2 frames (vlp-16, 64x24)"),
        "{stdout}"
    );
    let seq = out.join("sequences/00");
    for sub in [
        "velodyne/000000.bin",
        "velodyne/000001.bin",
        "labels/000001.label",
        "image_2/000001.png",
        "gt_road/000000.png",
    ] {
        assert!(seq.join(sub).is_file(), "{sub} missing");
    }
    let bin_len = std::fs::metadata(seq.join("velodyne/000000.bin"))
        .unwrap()
        .len();
    let lab_len = std::fs::metadata(seq.join("labels/000000.label"))
        .unwrap()
        .len();
    assert_eq!(bin_len, 4 * lab_len);
    let scene = std::fs::read_to_string(seq.join("scene.toml")).unwrap();
    assert!(
        scene.contains("seed = 9")
            && scene.contains("sensor = \"vlp-16\"")
            && scene.contains("width = 64"),
        "{scene}"
    );

    // Re-running from the recorded scene file gives the same scan; flags still override.
    let out2 = dir.path().join("again");
    let o = bin()
        .args([
            "simulate",
            "--out",
            out2.to_str().unwrap(),
            "--scene",
            seq.join("scene.toml").to_str().unwrap(),
            "--frames",
            "1",
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let a = std::fs::read(seq.join("velodyne/000000.bin")).unwrap();
    let b = std::fs::read(out2.join("sequences/00/velodyne/000000.bin")).unwrap();
    assert_eq!(a, b);
    assert!(!out2.join("sequences/00/velodyne/000001.bin").exists());
}

#[test]
fn simulate_rejects_bad_input_with_clear_messages() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = bin()
        .args([
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "1",
            "--sensor",
            "hdl-65",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("unknown lidar preset `hdl-65`") && err.contains("vlp-16"),
        "{err}"
    );
    let o = bin()
        .args([
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--image",
            "640by192",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("must be WxH"));
    let o = bin()
        .args([
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--scene",
            "/nonexistent/scene.toml",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/scene.toml"));
}
