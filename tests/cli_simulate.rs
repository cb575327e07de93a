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
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("'hdl-65'") && err.contains("--sensor") && err.contains("vlp-16"),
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

#[test]
fn simulate_family_records_its_draws_and_the_overrides() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hw");
    let o = bin()
        .args([
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--family",
            "highway",
            "--seed",
            "4",
            "--frames",
            "1",
            "--sensor",
            "vlp-16",
            "--image",
            "32x16",
            "--mount-height",
            "1.3",
            "--tilt-deg",
            "-2.5",
            "--zero-intensity",
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("family highway"));
    let seq = out.join("sequences/00");
    let scene = std::fs::read_to_string(seq.join("scene.toml")).unwrap();
    for line in [
        "family = \"highway\"",
        "mount_height = 1.3\n",
        "tilt_deg = -2.5\n",
        "zero_intensity = true",
        "guard_rail_offset",
    ] {
        assert!(scene.contains(line), "{line} missing from\n{scene}");
    }
    assert!(
        !scene.contains("roll_deg"),
        "--tilt-deg sets the roll to 0\n{scene}"
    );
    let bin_bytes = std::fs::read(seq.join("velodyne/000000.bin")).unwrap();
    let intensities: Vec<f32> = bin_bytes
        .chunks_exact(16)
        .map(|c| f32::from_le_bytes([c[12], c[13], c[14], c[15]]))
        .collect();
    assert!(!intensities.is_empty() && intensities.iter().all(|&v| v == 0.0));
}

#[test]
fn simulate_unknown_family_is_a_usage_error_listing_the_families() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = bin()
        .args([
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--family",
            "suburb",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("suburb") && err.contains("highway") && err.contains("offroad"),
        "{err}"
    );
    let o = bin()
        .args([
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--family",
            "urban",
            "--scene",
            "scene.toml",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
