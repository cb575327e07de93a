//! KITTI raw poses from OXTS records: a three-frame drive laid out from the repository's own
//! fixture scan, the real `calib_imu_to_velo.txt` of 2011_09_26, and three OXTS records.
//! Golden poses: `drives/tests/data/oxts/golden.py` (numpy, the development kit's
//! convertOxtsToPose as described in the KITTI raw paper; independent of this code).

use std::path::{Path, PathBuf};

use drives::OpenOptions;

/// `calib_imu_to_velo.txt` of the KITTI raw date 2011_09_26 (CC BY-NC-SA 3.0).
const IMU_TO_VELO: &str = "calib_time: 25-May-2012 16:47:16
R: 9.999976e-01 7.553071e-04 -2.035826e-03 -7.854027e-04 9.998898e-01 -1.482298e-02 2.024406e-03 1.482454e-02 9.998881e-01
T: -8.086759e-01 3.195559e-01 -7.997231e-01
";

/// lat lon alt roll pitch yaw of the three records (golden.py's `PACKETS`).
const PACKETS: [[f64; 6]; 3] = [
    [
        49.015003823272,
        8.4342971002335,
        116.43032836914,
        0.035752,
        0.00903,
        -2.1990,
    ],
    [
        49.015000460829,
        8.4342865487305,
        116.42968750000,
        0.036450,
        0.00902,
        -2.1985,
    ],
    [
        49.014996982054,
        8.4342756211730,
        116.42480468750,
        0.037203,
        0.00862,
        -2.1971,
    ],
];

/// golden.py's output: the lidar pose of frames 1 and 2 in frame 0's lidar frame, 3x4 row-major.
const GOLDEN: [[f64; 12]; 2] = [
    [
        0.999999874258,
        -0.000501482006,
        0.000000268728,
        0.755370753817,
        0.000501482089,
        0.999999634494,
        -0.000692473898,
        -0.403839183506,
        0.000000078532,
        0.000692474034,
        0.999999760243,
        0.015928265118,
    ],
    [
        0.999998105139,
        -0.001911519776,
        -0.000368525384,
        1.537381669506,
        0.001910990867,
        0.999997150984,
        -0.001430427955,
        -0.821684675524,
        0.000371258676,
        0.001429721179,
        0.999998909039,
        0.028500795426,
    ],
];

/// The drive folder, with scans, OXTS records (30 numbers each, as KITTI writes them) and the
/// IMU calibration in the date folder.
fn drive(tmp: &Path) -> PathBuf {
    let date = tmp.join("2011_09_26");
    let drive = date.join("2011_09_26_drive_0001_sync");
    let scan = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/seq/velodyne/000000.bin");
    for (i, p) in PACKETS.iter().enumerate() {
        let n = format!("{i:010}");
        drives::fixtures::copy(&scan, &drive.join(format!("velodyne_points/data/{n}.bin")));
        let mut line: Vec<String> = p.iter().map(|v| format!("{v}")).collect();
        line.extend(std::iter::repeat_n("0".to_string(), 24));
        let f = drive.join(format!("oxts/data/{n}.txt"));
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
        std::fs::write(f, line.join(" ") + "\n").unwrap();
    }
    std::fs::write(date.join("calib_imu_to_velo.txt"), IMU_TO_VELO).unwrap();
    drive
}

#[test]
fn kitti_raw_poses_from_oxts_match_numpy() {
    let tmp = tempfile::tempdir().unwrap();
    let path = drive(tmp.path());
    let d = drives::open(&path, &OpenOptions::default()).unwrap();
    let poses = d.poses().unwrap().expect("a drive with oxts/ has poses");
    assert_eq!(poses.len(), 3);
    assert!(poses[0].translation.vector.norm() < 1e-9);
    assert!(poses[0].rotation.angle() < 1e-9);
    for (pose, g) in poses[1..].iter().zip(GOLDEN) {
        let m = pose.to_homogeneous();
        for r in 0..3 {
            for c in 0..4 {
                let tol = if c == 3 { 1e-6 } else { 1e-9 };
                assert!(
                    (m[(r, c)] - g[r * 4 + c]).abs() < tol,
                    "({r}, {c}): {} vs numpy {}",
                    m[(r, c)],
                    g[r * 4 + c]
                );
            }
        }
    }
}

#[test]
fn missing_oxts_record_or_imu_calibration_names_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let path = drive(tmp.path());
    std::fs::remove_file(path.join("oxts/data/0000000002.txt")).unwrap();
    let d = drives::open(&path, &OpenOptions::default()).unwrap();
    let e = d.poses().unwrap_err().to_string();
    assert!(e.contains("0000000002.txt"), "{e}");

    std::fs::remove_file(tmp.path().join("2011_09_26/calib_imu_to_velo.txt")).unwrap();
    let d = drives::open(&path, &OpenOptions::default()).unwrap();
    let e = d.poses().unwrap_err().to_string();
    assert!(e.contains("calib_imu_to_velo.txt"), "{e}");
}

#[test]
fn drive_without_oxts_has_no_poses() {
    let tmp = tempfile::tempdir().unwrap();
    let path = drive(tmp.path());
    std::fs::remove_dir_all(path.join("oxts")).unwrap();
    let d = drives::open(&path, &OpenOptions::default()).unwrap();
    assert!(d.poses().unwrap().is_none());
}
