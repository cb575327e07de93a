//! Bad input returns an `Err` whose message names the file, the key and what was expected.

use std::path::PathBuf;

use calib::CalibError;

const P: &str = "7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 0.000000000000e+00 0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00";
const TR: &str = "4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02 -7.210626507497e-03 8.081198471645e-03 -9.999413164504e-01 -5.403984729748e-02 9.999738645903e-01 4.859485810390e-04 -7.206933692422e-03 -2.921968648686e-01";

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn odometry(p2: &str, tr: &str) -> String {
    format!("P0: {P}\nP1: {P}\nP2: {p2}\nP3: {P}\nTr: {tr}\n")
}

fn err(path: &std::path::Path) -> (CalibError, String) {
    let e = calib::load(path).unwrap_err();
    let s = e.to_string();
    assert!(
        s.contains(&path.display().to_string()),
        "message must name the file: {s}"
    );
    (e, s)
}

#[test]
fn good_file_loads() {
    // The control for the tests below: the same text unbroken is accepted.
    let d = tempfile::tempdir().unwrap();
    let rig = calib::load(&write(&d, "calib.txt", &odometry(P, TR))).unwrap();
    assert_eq!(rig.cameras.len(), 4);
}

#[test]
fn missing_key() {
    let d = tempfile::tempdir().unwrap();
    let p = write(&d, "calib.txt", &format!("P0: {P}\nP2: {P}\n"));
    let (e, s) = err(&p);
    assert!(
        matches!(e, CalibError::MissingKey { ref key, .. } if key == "Tr"),
        "{s}"
    );
    assert!(s.ends_with("missing key `Tr`"), "{s}");
    // An object file without P2 (but with R0_rect) names P2.
    let r0 = "1 0 0 0 1 0 0 0 1";
    let p = write(
        &d,
        "000000.txt",
        &format!("P0: {P}\nR0_rect: {r0}\nTr_velo_to_cam: {TR}\n"),
    );
    let (_, s) = err(&p);
    assert!(s.ends_with("missing key `P2`"), "{s}");
    let p = write(&d, "o.txt", &format!("P2: {P}\nR0_rect: {r0}\n"));
    assert!(err(&p).1.ends_with("missing key `Tr_velo_to_cam`"));
}

#[test]
fn wrong_number_of_values() {
    let d = tempfile::tempdir().unwrap();
    let short: Vec<&str> = TR.split(' ').take(9).collect();
    let p = write(&d, "calib.txt", &odometry(P, &short.join(" ")));
    let (e, s) = err(&p);
    assert!(matches!(e, CalibError::WrongCount { found: 9, .. }), "{s}");
    assert!(
        s.ends_with("key `Tr`: expected 12 or 16 numbers, found 9"),
        "{s}"
    );
    let p = write(&d, "calib2.txt", &odometry("1 2 3", TR));
    assert!(err(&p)
        .1
        .ends_with("key `P2`: expected 12 or 16 numbers, found 3"));
}

#[test]
fn not_a_rotation() {
    let d = tempfile::tempdir().unwrap();
    // Rotation part scaled by 2 (det 8).
    let scaled = "2 0 0 0.1 0 2 0 0.2 0 0 2 0.3";
    let p = write(&d, "calib.txt", &odometry(P, scaled));
    let (e, s) = err(&p);
    assert!(
        matches!(e, CalibError::NotRotation { det, .. } if (det - 8.0).abs() < 1e-12),
        "{s}"
    );
    assert!(
        s.contains("`Tr`: rotation part is not a rotation (det 8"),
        "{s}"
    );
    // A mirror (det -1) is rejected too, and so is an all-zero matrix.
    let p = write(&d, "m.txt", &odometry(P, "-1 0 0 0 0 1 0 0 0 0 1 0"));
    assert!(matches!(err(&p).0, CalibError::NotRotation { .. }));
    let zero = "0 0 0 0 0 0 0 0 0 0 0 0";
    let p = write(&d, "z.txt", &odometry(P, zero));
    assert!(err(&p).1.contains("det 0"));
    // A KITTI-like matrix off by 1e-4 is accepted.
    let p = write(
        &d,
        "ok.txt",
        &odometry(P, "1.0001 0 0 0 0 0.9999 0 0 0 0 1 0"),
    );
    assert!(calib::load(&p).is_ok());
    // R0_rect is checked as well.
    let p = write(
        &d,
        "r.txt",
        &format!("P2: {P}\nR0_rect: 1 0 0 0 1 0 0 0 0\nTr_velo_to_cam: {TR}\n"),
    );
    assert!(err(&p)
        .1
        .contains("`R0_rect`: rotation part is not a rotation"));
}

#[test]
fn not_a_number() {
    let d = tempfile::tempdir().unwrap();
    let bad = TR.replacen("-1.198459927713e-02", "-1.19845992x713e-02", 1);
    let p = write(&d, "calib.txt", &odometry(P, &bad));
    let (e, s) = err(&p);
    assert!(matches!(e, CalibError::NotANumber { .. }), "{s}");
    assert!(
        s.ends_with("key `Tr`: `-1.19845992x713e-02` is not a number"),
        "{s}"
    );
    let p = write(
        &d,
        "nan.txt",
        &odometry(&P.replacen("7.188560000000e+02", "nan", 1), TR),
    );
    assert!(err(&p).1.contains("`nan` is not a number"));
}

#[test]
fn empty_files() {
    let d = tempfile::tempdir().unwrap();
    for name in ["calib.txt", "calib.json", "rig.toml"] {
        let p = write(&d, name, "\n  \n");
        let (e, s) = err(&p);
        assert!(matches!(e, CalibError::Empty { .. }), "{name}: {s}");
        assert!(s.ends_with("file is empty"), "{s}");
    }
    let missing = d.path().join("nope.txt");
    assert!(matches!(
        calib::load(&missing).unwrap_err(),
        CalibError::Io { .. }
    ));
}

#[test]
fn raw_and_360_errors() {
    let d = tempfile::tempdir().unwrap();
    write(
        &d,
        "calib_cam_to_cam.txt",
        &format!("R_rect_00: 1 0 0 0 1 0 0 0 1\nP_rect_02: {P}\nS_rect_02: 1242 0\n"),
    );
    write(
        &d,
        "calib_velo_to_cam.txt",
        "R: 1 0 0 0 1 0 0 0 1\nT: 0 0\n",
    );
    let s = calib::load(d.path()).unwrap_err().to_string();
    assert!(
        s.contains("calib_velo_to_cam.txt`: key `T`: expected 3 numbers, found 2"),
        "{s}"
    );
    write(
        &d,
        "calib_velo_to_cam.txt",
        "R: 1 0 0 0 1 0 0 0 1\nT: 0 0 0\n",
    );
    let s = calib::load(d.path()).unwrap_err().to_string();
    assert!(
        s.contains("`S_rect_02`: image size must be two positive whole numbers"),
        "{s}"
    );

    let d = tempfile::tempdir().unwrap();
    write(
        &d,
        "perspective.txt",
        &format!("R_rect_00: 1 0 0 0 1 0 0 0 1\nP_rect_00: {P}\n"),
    );
    write(&d, "calib_cam_to_velo.txt", "1 0 0 0 0 1 0 0 0 0 1\n");
    let s = calib::load(d.path()).unwrap_err().to_string();
    assert!(
        s.contains(
            "calib_cam_to_velo.txt`: key `cam_to_velo`: expected 12 or 16 numbers, found 11"
        ),
        "{s}"
    );
    write(&d, "perspective.txt", &format!("P_rect_01: {P}\n"));
    write(&d, "calib_cam_to_velo.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
    let s = calib::load(d.path()).unwrap_err().to_string();
    assert!(s.ends_with("missing key `P_rect_00`"), "{s}");
}

#[test]
fn json_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = write(&d, "calib.json", "{\"images\": {\"CAM_FRONT\": {\"cam2img\": [[1, 0, 0], [0, 1, 0]], \"lidar2cam\": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}}}");
    let s = err(&p).1;
    assert!(
        s.contains("key `images.CAM_FRONT.cam2img`: expected 9, 12 or 16 numbers, found 6"),
        "{s}"
    );
    let p = write(&d, "c2.json", "{\"images\": {\"CAM_FRONT\": {\"cam2img\": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], \"lidar2cam\": [[1,0,0,0],[0,1,0,0],[0,0,0,0],[0,0,0,1]]}}}");
    assert!(err(&p)
        .1
        .contains("`images.CAM_FRONT.lidar2cam`: rotation part is not a rotation"));
    let p = write(&d, "c3.json", "{\"cams\": {}}");
    assert!(err(&p).1.ends_with("missing key `images`"));
    let p = write(&d, "c4.json", "{\"images\": ");
    assert!(matches!(err(&p).0, CalibError::Syntax { .. }));
}

#[test]
fn toml_errors() {
    let d = tempfile::tempdir().unwrap();
    let base = "[[camera]]\nname = \"c\"\nwidth = 10\nheight = 5\nfx = 10.0\nfy = 10.0\ncx = 4.5\ncy = 2.0\n";
    let ok = format!("{base}rotation = {{ yaw = 0.0 }}\nposition = [0.0, 0.0, 0.0]\n");
    assert!(calib::load(&write(&d, "ok.toml", &ok)).is_ok());
    let s = err(&write(
        &d,
        "a.toml",
        &format!("{base}t_cam_lidar = [1.0, 0.0]\n"),
    ))
    .1;
    assert!(
        s.contains("key `camera[c].t_cam_lidar`: expected 16 numbers, found 2"),
        "{s}"
    );
    let s = err(&write(
        &d,
        "b.toml",
        &format!("{base}rotation = [1, 0, 0, 0, 1, 0, 0, 0, 5]\ntranslation = [0, 0, 0]\n"),
    ))
    .1;
    assert!(s.contains("rotation part is not a rotation (det 5"), "{s}");
    let s = err(&write(
        &d,
        "c.toml",
        &format!("{base}rotation = {{ yaw = 0.0 }}\ntranslaton = [0.0, 0.0, 0.0]\n"),
    ))
    .1;
    assert!(s.contains("translaton"), "an unknown key is named: {s}");
    let s = err(&write(
        &d,
        "d.toml",
        &format!("{base}rotation = {{ yaw = 0.0 }}\n"),
    ))
    .1;
    assert!(s.contains("one of `translation` and `position`"), "{s}");
    let s = err(&write(&d, "e.toml", &format!("{ok}{ok}"))).1;
    assert!(s.contains("camera `c` listed twice"), "{s}");
    let s = err(&write(
        &d,
        "f.toml",
        "[[camera]]\nname = \"c\"\nfx = 1.0\nt_cam_lidar = [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n",
    ))
    .1;
    assert!(s.contains("give either all of `fx fy cx cy` or `k`"), "{s}");
}

#[test]
fn unknown_format() {
    let d = tempfile::tempdir().unwrap();
    let p = write(&d, "x.txt", "foo: 1 2 3\n");
    assert!(matches!(err(&p).0, CalibError::UnknownFormat { .. }));
    let s = calib::load(d.path()).unwrap_err().to_string();
    assert!(s.contains("unknown calibration format"), "{s}");
}

#[test]
fn odometry_variants_give_the_same_rig() {
    // `Tr` as 4x4, `Tr_velo_to_cam` instead of `Tr`, and P as 4x4 all read like the plain form.
    let d = tempfile::tempdir().unwrap();
    let plain = calib::load(&write(&d, "a.txt", &odometry(P, TR))).unwrap();
    let tr16 = format!("{TR} 0 0 0 1");
    let p16 = format!("{P} 0 0 0 1");
    assert_eq!(
        calib::load(&write(&d, "b.txt", &odometry(P, &tr16))).unwrap(),
        plain
    );
    let velo = format!("P0: {P}\nP1: {P}\nP2: {P}\nP3: {P}\nTr_velo_to_cam: {TR}\n");
    assert_eq!(calib::load(&write(&d, "c.txt", &velo)).unwrap(), plain);
    assert_eq!(
        calib::load(&write(&d, "d.txt", &odometry(&p16, TR))).unwrap(),
        plain
    );
    // A 4x4 whose last row is not 0 0 0 1 is refused.
    let s = err(&write(&d, "e.txt", &odometry(P, &format!("{TR} 0 0 1 1")))).1;
    assert!(
        s.contains("`Tr`: last row of the 4x4 must be `0 0 0 1`"),
        "{s}"
    );
    // The odometry reader on an object file (R0_rect present) is the object reader's job:
    // `load` picks it, and R0_rect = I gives the odometry result.
    let obj = format!(
        "P0: {P}\nP1: {P}\nP2: {P}\nP3: {P}\nR0_rect: 1 0 0 0 1 0 0 0 1\nTr_velo_to_cam: {TR}\n"
    );
    let f = write(&d, "f.txt", &obj);
    assert_eq!(calib::detect(&f).unwrap().0, calib::Format::KittiObject);
    assert_eq!(calib::load(&f).unwrap(), plain);
}

#[test]
fn a_key_given_twice_is_refused() {
    // A second `P2:` line used to be ignored silently (the first one won).
    let d = tempfile::tempdir().unwrap();
    let text = odometry(P, TR) + &format!("P2: {P}\n");
    let (_, s) = err(&write(&d, "calib.txt", &text));
    assert!(s.contains("`P2` is given a second time"), "{s}");
}
