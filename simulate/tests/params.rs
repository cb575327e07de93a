//! Parameters: presets, resolution, validation and the TOML round trip.

use simulate::{LidarPreset, SceneParams, SimError, PRESET_NAMES};

#[test]
fn presets_have_published_beam_counts_and_fields() {
    // (name, beams, lowest, highest elevation in degrees) from the datasheets.
    let expect = [
        ("hdl-64e", 64, -24.9, 2.0),
        ("vlp-16", 16, -15.0, 15.0),
        ("vlp-32c", 32, -25.0, 15.0),
        ("os1-64", 64, -16.6, 16.6),
        ("os1-128", 128, -22.5, 22.5),
        ("rs-helios-32", 32, -55.0, 15.0),
        ("pandar64", 64, -24.897, 14.882),
        ("hdl-32e", 32, -30.67, 10.67),
    ];
    assert_eq!(PRESET_NAMES.len(), expect.len());
    for (name, beams, lo, hi) in expect {
        let p = LidarPreset::by_name(name).unwrap();
        assert_eq!(p.elevations_deg.len(), beams, "{name}");
        let min = p
            .elevations_deg
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let max = p
            .elevations_deg
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            (min - lo).abs() < 0.01 && (max - hi).abs() < 0.01,
            "{name}: [{min}, {max}]"
        );
        assert!(PRESET_NAMES.contains(&name));
    }
    // HDL-64E: 2083 firings per turn = 0.1728 degree azimuth steps; upper block 1/3 degree.
    let h = LidarPreset::by_name("hdl-64e").unwrap();
    assert!((360.0 / h.azimuth_steps as f64 - 0.1728).abs() < 1e-3);
    assert!((h.elevations_deg[0] - h.elevations_deg[1] - 1.0 / 3.0).abs() < 0.001);
}

#[test]
fn unknown_sensor_names_the_presets() {
    let p = SceneParams {
        lidar: simulate::params::LidarParams {
            sensor: "hdl-65".into(),
            ..Default::default()
        },
        ..Default::default()
    };
    let e = p.resolved().unwrap_err();
    assert!(matches!(e, SimError::UnknownSensor { .. }));
    let msg = e.to_string();
    assert!(
        msg.contains("hdl-65") && msg.contains("vlp-16") && msg.contains("pandar64"),
        "{msg}"
    );
}

#[test]
fn resolved_fills_kitti_intrinsics_scaled_to_the_image() {
    let p = SceneParams::default().resolved().unwrap();
    // KITTI seq 00 P2: fx = fy = 718.856, cx = 607.1928, cy = 185.2157 at 1241x376.
    // Scaled about pixel edges to 640x192 (hand computation):
    //   fx = 718.856 * 640 / 1241 = 370.72348; fy = 718.856 * 192 / 376 = 367.07540;
    //   cx = (607.1928 + 0.5) * 640 / 1241 - 0.5 = 312.89516; cy = (185.2157 + 0.5) * 192 / 376 - 0.5 = 94.33355.
    let [fx, fy, cx, cy] = p.camera.intrinsics.unwrap();
    for (a, b) in [
        (fx, 370.72348),
        (fy, 367.07540),
        (cx, 312.89516),
        (cy, 94.33355),
    ] {
        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
    }
    assert_eq!(p.lidar.azimuth_steps, Some(2083));
    assert_eq!(p.lidar.elevations_deg.as_ref().map(Vec::len), Some(64));
    assert_eq!(p.lidar.max_range, Some(120.0));
}

#[test]
fn toml_round_trip_and_partial_files() {
    let p = SceneParams {
        seed: 42,
        frames: 3,
        ..Default::default()
    }
    .resolved()
    .unwrap();
    let text = p.to_toml().unwrap();
    let back: SceneParams = toml::from_str(&text).unwrap();
    assert_eq!(back, p);
    // A file naming only what it overrides.
    let q: SceneParams =
        toml::from_str("seed = 7\n[road]\nmax_grade = 0.05\n[lidar]\nsensor = \"vlp-16\"\n")
            .unwrap();
    assert_eq!(q.seed, 7);
    assert_eq!(q.road.max_grade, 0.05);
    assert_eq!(q.road.lane_width, 3.5);
    assert_eq!(
        q.resolved().unwrap().lidar.elevations_deg.unwrap().len(),
        16
    );
}

#[test]
fn validation_rejects_out_of_range_values() {
    let mut p = SceneParams::default();
    p.road.max_grade = 0.1;
    let msg = p.resolved().unwrap_err().to_string();
    assert!(msg.contains("max_grade") && msg.contains("0.1"), "{msg}");
    let mut p = SceneParams::default();
    p.road.curb_height = [0.3, 0.1];
    assert!(p
        .resolved()
        .unwrap_err()
        .to_string()
        .contains("curb_height"));
    let mut p = SceneParams::default();
    p.camera.width = 2;
    assert!(p
        .resolved()
        .unwrap_err()
        .to_string()
        .contains("camera image"));
    let mut p = SceneParams::default();
    p.lidar.dropout = 1.5;
    assert!(p.resolved().unwrap_err().to_string().contains("dropout"));
}

#[test]
fn bad_scene_file_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("scene.toml");
    std::fs::write(&f, "seed = \"not a number\"\n").unwrap();
    let msg = SceneParams::from_toml_file(&f).unwrap_err().to_string();
    assert!(msg.contains("scene.toml"), "{msg}");
    let missing = dir.path().join("nope.toml");
    assert!(SceneParams::from_toml_file(&missing)
        .unwrap_err()
        .to_string()
        .contains("nope.toml"));
}

#[test]
fn a_misspelt_key_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key) in [
        ("[road]\ncurb_heigth = [0.1, 0.2]\n", "curb_heigth"),
        ("seeed = 3\n", "seeed"),
        ("[lidar]\nzero_intensty = true\n", "zero_intensty"),
        ("[[road.curb_kinds]]\nprobabilty = 0.5\n", "probabilty"),
    ] {
        let f = dir.path().join("scene.toml");
        std::fs::write(&f, text).unwrap();
        let e = SceneParams::from_toml_file(&f).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("scene.toml"), "{e}");
    }
}

#[test]
fn the_default_scene_file_names_none_of_the_family_parameters() {
    // The default drive's scene.toml is byte-identical to the one written before families
    // existed: every family parameter is left out at its default.
    let text = SceneParams::default()
        .resolved()
        .unwrap()
        .to_toml()
        .unwrap();
    for key in [
        "family",
        "lanes",
        "shoulder_width",
        "curb_kinds",
        "sidewalk_probability",
        "driveway",
        "surface",
        "guard_rail_offset",
        "lane =",
        "roll_deg",
        "zero_intensity",
    ] {
        assert!(!text.contains(key), "{key} in\n{text}");
    }
}

#[test]
fn family_parameters_are_validated() {
    let mut p = SceneParams::default();
    p.road.lanes = 0;
    assert!(p.resolved().unwrap_err().to_string().contains("road.lanes"));
    let mut p = SceneParams::default();
    p.ego.lane = 1;
    assert!(p.resolved().unwrap_err().to_string().contains("ego.lane"));
    let mut p = SceneParams::default();
    p.road.curb_kinds = vec![
        simulate::params::CurbKind {
            probability: 0.7,
            height: [0.0, 0.03],
        };
        2
    ];
    assert!(p.resolved().unwrap_err().to_string().contains("sum to"));
}
