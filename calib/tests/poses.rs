//! `Poses` on the real SemanticKITTI sequence 00 poses, against numpy.

mod common;

use calib::Poses;

/// The lidar pose of frame 1 in lidar frame 0, the top 3x4 rows, computed by numpy
/// (`/work/main/.venv-bench/bin/python`) from the shared files:
///
/// ```python
/// import numpy as np
/// d = '../shared/data/semantickitti/sequences/00/'
/// P = np.loadtxt(d + 'poses.txt').reshape(-1, 3, 4)
/// Tr = [np.array(l.split(':')[1].split(), float) for l in open(d + 'calib.txt') if l.startswith('Tr:')][0]
/// Tr = np.vstack([Tr.reshape(3, 4), [0, 0, 0, 1]])
/// H = lambda p: np.vstack([p, [0, 0, 0, 1]])
/// L = [np.linalg.inv(Tr) @ H(p) @ Tr for p in P]
/// print(np.linalg.inv(L[0]) @ L[1])
/// ```
const FRAME1: [[f64; 4]; 3] = [
    [
        9.9999719197e-01,
        -2.0606753400e-03,
        -1.1728602723e-03,
        8.5876789691e-01,
    ],
    [
        2.0612767212e-03,
        9.9999781969e-01,
        5.1183951595e-04,
        4.6516454130e-02,
    ],
    [
        1.1718024084e-03,
        -5.1425463020e-04,
        9.9999918834e-01,
        2.2240400603e-02,
    ],
];

#[test]
fn semantickitti_frame1_lidar_pose_matches_numpy() {
    let Some(d) = common::data("semantickitti_frame1_lidar_pose_matches_numpy") else {
        return;
    };
    let seq = d.join("semantickitti/sequences/00");
    let p = Poses::read_kitti(&seq.join("poses.txt"), &seq.join("calib.txt")).unwrap();
    assert_eq!(p.len(), 6);
    let m = p.get(1).unwrap().to_homogeneous();
    for (r, row) in FRAME1.iter().enumerate() {
        for (c, &want) in row.iter().enumerate() {
            // numpy printed 11 significant digits; the rotation is re-orthonormalised.
            assert!(
                (m[(r, c)] - want).abs() < 1e-7,
                "({r}, {c}): {} vs {want}",
                m[(r, c)]
            );
        }
    }
    assert!(p.get(0).unwrap().to_homogeneous().is_identity(1e-12));
    // Found from the sequence folder and from its velodyne/ folder alike.
    let found = Poses::find(&seq.join("velodyne")).unwrap().unwrap();
    assert_eq!(found.lidar, p.lidar);
    let m = p.get(6).unwrap_err().to_string();
    assert!(m.contains("poses.txt") && m.contains("frame 6"), "{m}");
}

#[test]
fn poses_without_calib_are_an_error_naming_calib() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("poses.txt"), "1 0 0 0 0 1 0 0 0 0 1 0\n").unwrap();
    let m = Poses::find(dir.path()).unwrap().unwrap_err().to_string();
    assert!(m.contains("calib.txt") && m.contains("Tr"), "{m}");
    let empty = tempfile::tempdir().unwrap();
    assert!(Poses::find(empty.path()).is_none());
}
