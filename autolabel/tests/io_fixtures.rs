//! The readers on the small fixtures in `tests/data/` (written by `tests/data/make_fixtures.py`
//! byte by byte with Python's `struct`/numpy, independently of the Rust writers). The golden
//! values below are the ones that script wrote and printed.

use autolabel::classes::{class_of, ROAD};
use autolabel::io::{self, labels, FormatError, NonFinite, ReadOptions};
use std::path::PathBuf;

fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data")).join(rel)
}

fn close(a: f32, b: f64) -> bool {
    (a as f64 - b).abs() < 1e-6
}

/// Script output: crop points 2853, road 1242, median road z -1.7692251;
/// first [4.0027046, 5.5624795, 0.43974623, 0.18] label 80 (pole),
/// last [3.822563, -1.4451526, -1.7675444, 0.32] label 40.
#[test]
fn semantickitti_crop_fixture() {
    let scan = fixture("seq/velodyne/000000.bin");
    let c = io::read_cloud(&scan).unwrap();
    assert_eq!(c.len(), 2853);
    let l = labels::read_labels_for(fixture("seq/labels/000000.label"), &scan, c.len()).unwrap();
    assert_eq!(
        c.xyz(0),
        [
            4.002704620361328f64 as f32,
            5.562479496002197f64 as f32,
            0.439746230840683f64 as f32
        ]
    );
    assert_eq!(l[0], 80);
    assert_eq!(l[c.len() - 1], 40);
    let mut road: Vec<f32> = (0..c.len())
        .filter(|&i| class_of(l[i]) == ROAD)
        .map(|i| c.z[i])
        .collect();
    assert_eq!(road.len(), 1242);
    road.sort_by(f32::total_cmp);
    let median = (road[620] as f64 + road[621] as f64) / 2.0;
    assert!((median + 1.7692251).abs() < 1e-6, "{median}");
    let (lo, hi) = c.bounds().unwrap();
    assert!(lo[0] > 0.0 && hi[0] < 8.0 && lo[1] > -6.0 && hi[1] < 6.0);
}

/// pcl::PointXYZI with `_` padding (32-byte records): (1.5, -2.25, 0.125, 0.5),
/// (10, 0, -1.75, 0), (-3, 4, 2, 1).
#[test]
fn pcd_pcl_padded_binary() {
    let c = io::read_cloud(fixture("pcd/pcl_xyzi_binary.pcd")).unwrap();
    assert_eq!(c.x, vec![1.5, 10.0, -3.0]);
    assert_eq!(c.y, vec![-2.25, 0.0, 4.0]);
    assert_eq!(c.z, vec![0.125, -1.75, 2.0]);
    assert_eq!(c.intensity, Some(vec![0.5, 0.0, 1.0]));
    assert!(c.ring.is_none() && c.time.is_none());
}

/// ROS velodyne PointXYZIRT, ascii: rows (2, 0.5, -1.5, 12, 0, 0), (2.1, 0.55, -1.45, 40, 15,
/// 0.000125), (nan, nan, nan, 0, 31, 0.0999).
#[test]
fn pcd_ros_velodyne_ascii_with_nan() {
    let p = fixture("pcd/ros_velodyne_ascii.pcd");
    let c = io::read_cloud(&p).unwrap();
    assert_eq!(c.len(), 3);
    assert!(close(c.x[1], 2.1) && close(c.y[1], 0.55) && close(c.z[1], -1.45));
    assert!(c.x[2].is_nan());
    assert_eq!(c.intensity, Some(vec![12.0, 40.0, 0.0]));
    assert_eq!(c.ring, Some(vec![0, 15, 31]));
    assert_eq!(c.time, Some(vec![0.0, 0.000125, 0.0999]));
    let (d, r) = io::read_cloud_with(
        &p,
        &ReadOptions {
            non_finite: NonFinite::Drop,
        },
    )
    .unwrap();
    assert_eq!((d.len(), r.dropped), (2, 1));
}

/// Organised 4 x 3 cloud, holes (NaN) at 1, 6, 11, binary_compressed (x = column * 0.5,
/// y = row, z = -1.5), `rgb` skipped.
#[test]
fn pcd_organised_binary_compressed() {
    let p = fixture("pcd/organised_nan_compressed.pcd");
    let bytes = std::fs::read(&p).unwrap();
    let h = io::pcd::parse_header(&p, &bytes).unwrap();
    assert_eq!(
        (h.width, h.height, h.points, h.data),
        (4, 3, 12, io::pcd::PcdData::BinaryCompressed)
    );
    let c = io::read_cloud(&p).unwrap();
    assert_eq!(c.len(), 12);
    assert_eq!(c.field_names(), vec!["x", "y", "z"]);
    for i in 0..12 {
        if [1, 6, 11].contains(&i) {
            assert!(
                c.x[i].is_nan() && c.y[i].is_nan() && c.z[i].is_nan(),
                "point {i}"
            );
        } else {
            assert_eq!(
                c.xyz(i),
                [(i % 4) as f32 * 0.5, (i / 4) as f32, -1.5],
                "point {i}"
            );
        }
    }
    let e = io::read_cloud_with(
        &p,
        &ReadOptions {
            non_finite: NonFinite::Reject,
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            FormatError::NonFinite {
                index: 1,
                count: 3,
                ..
            }
        ),
        "{e}"
    );
}

/// ouster-ros layout: intensity (F4) wins over reflectivity; t in ns (48828 ns = 4.8828e-5 s).
#[test]
fn pcd_ouster_binary() {
    let c = io::read_cloud(fixture("pcd/ouster_binary.pcd")).unwrap();
    assert_eq!(c.x, vec![4.0, 4.5]);
    assert!(close(c.y[1], -0.6) && close(c.z[1], 0.3));
    assert_eq!(c.intensity, Some(vec![150.0, 20.0]));
    assert_eq!(c.ring, Some(vec![3, 63]));
    let t = c.time.unwrap();
    assert_eq!(t[0], 0.0);
    // f32(4.8828e-5) = 4.882799839833751e-05 (Python struct round trip).
    assert_eq!(t[1] as f64, 4.882799839833751e-05);
}

/// Hesai / Autoware layout: intensity U1 (7, 200), absolute f64 `timestamp` 1532402927.5 and
/// 1532402927.5001 made relative (0 and, in f64 as Python computes it, 9.989738464355469e-05), ring U2 (5, 6); I1/I2 extras skipped.
#[test]
fn pcd_hesai_binary_timestamp_relative() {
    let c = io::read_cloud(fixture("pcd/hesai_binary.pcd")).unwrap();
    assert_eq!(c.xyz(1), [1.5, 2.5, 3.5]);
    assert_eq!(c.intensity, Some(vec![7.0, 200.0]));
    assert_eq!(c.ring, Some(vec![5, 6]));
    let t = c.time.unwrap();
    assert_eq!(t[0], 0.0);
    assert_eq!(t[1], 9.989738464355469e-05f64 as f32);
}

#[test]
fn pcd_unknown_type_names_the_field() {
    let e = io::read_cloud(fixture("pcd/bad_type.pcd")).unwrap_err();
    assert!(
        matches!(&e, FormatError::UnknownType { field, ty, .. } if field == "intensity" && ty == "X")
    );
    let msg = e.to_string();
    assert!(
        msg.contains("bad_type.pcd") && msg.contains("`intensity`") && msg.contains("TYPE X"),
        "{msg}"
    );
}

/// CloudCompare-style ascii PLY: scalar_Intensity and scalar_Label.
#[test]
fn ply_ascii_cloudcompare_names() {
    let (c, l) = io::ply::read_ply(fixture("ply/ascii_labels.ply")).unwrap();
    assert_eq!(c.x, vec![0.5, 2.0, -4.0]);
    assert_eq!(c.z, vec![-1.75, -1.8, 0.5]);
    assert_eq!(c.intensity, Some(vec![0.25, 0.75, 0.0]));
    assert_eq!(l, Some(vec![40, 48, 10]));
}

/// Big-endian PLY, double x y z, uchar colour (skipped), ushort ring, and a face element.
#[test]
fn ply_big_endian_double_with_faces() {
    let p = fixture("ply/big_endian_double.ply");
    let (c, l) = io::ply::read_ply(&p).unwrap();
    assert_eq!(c.x, vec![1.25, 3.0, 0.1]);
    assert_eq!(c.y, vec![-2.5, 4.0, 0.2]);
    assert_eq!(c.z, vec![0.0625, -5.0, 0.3]);
    assert_eq!(c.ring, Some(vec![7, 8, 9]));
    assert!(c.intensity.is_none() && l.is_none());
    // Cut inside the face list (past the size check, which counts only the list's length byte):
    // the crate's own end-of-file error becomes Truncated.
    let bytes = std::fs::read(&p).unwrap();
    let e = io::ply::parse_ply(&p, &bytes[..bytes.len() - 1]).unwrap_err();
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    // Cut inside the vertices: caught by the size check before parsing.
    let e = io::ply::parse_ply(&p, &bytes[..bytes.len() - 40]).unwrap_err();
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    assert!(e.to_string().contains("big_endian_double.ply"));
}
