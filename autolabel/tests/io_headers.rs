//! Headers whose counts disagree with each other or with the data are refused, naming the
//! file and the disagreement (they used to read the smaller count and drop the rest).

use autolabel::io::{pcd, ply};
use autolabel::PointCloud;
use std::path::Path;

fn cloud(n: usize) -> PointCloud {
    PointCloud::from_xyz(
        (0..n).map(|i| i as f32).collect(),
        (0..n).map(|i| 0.5 * i as f32).collect(),
        vec![-1.7; n],
    )
}

fn replace_once(bytes: &[u8], from: &str, to: &str) -> Vec<u8> {
    let at = bytes
        .windows(from.len())
        .position(|w| w == from.as_bytes())
        .expect("header text");
    [&bytes[..at], to.as_bytes(), &bytes[at + from.len()..]].concat()
}

#[test]
fn pcd_points_disagreeing_with_width_x_height() {
    let good = pcd::encode_pcd(&cloud(2000), None, pcd::PcdData::Binary);
    let path = Path::new("scan.pcd");
    assert_eq!(pcd::parse_pcd(path, &good).unwrap().0.len(), 2000);
    let bad = replace_once(&good, "POINTS 2000", "POINTS 1000");
    let e = pcd::parse_pcd(path, &bad).unwrap_err().to_string();
    assert!(
        e.contains("scan.pcd") && e.contains("POINTS 1000 disagrees"),
        "{e}"
    );
}

#[test]
fn ply_vertex_count_below_the_data() {
    let good = ply::encode_ply(&cloud(2000), None);
    let path = Path::new("scan.ply");
    assert_eq!(ply::parse_ply(path, &good).unwrap().0.len(), 2000);
    let bad = replace_once(&good, "element vertex 2000", "element vertex 1990");
    let e = ply::parse_ply(path, &bad).unwrap_err().to_string();
    assert!(
        e.contains("scan.ply") && e.contains("after the 1990 elements"),
        "{e}"
    );
    // The same in ascii: the data lines beyond the count are named.
    let ascii = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n7 8 9\n";
    let e = ply::parse_ply(path, ascii.as_bytes())
        .unwrap_err()
        .to_string();
    assert!(e.contains("data line 3") && e.contains("2 vertices"), "{e}");
    // A trailing newline after binary data is not a record: still read.
    let padded = [good.as_slice(), b"\n"].concat();
    assert_eq!(ply::parse_ply(path, &padded).unwrap().0.len(), 2000);
}
