//! Round trips and error messages of the point-cloud and label formats on small synthetic
//! clouds (no external data).

use autolabel::io::{self, kitti, labels, nuscenes, pcd, ply, FormatError, NonFinite, ReadOptions};
use autolabel::PointCloud;
use std::path::Path;

fn cloud(n: usize) -> PointCloud {
    let f = |k: f32| (0..n).map(|i| (i as f32) * k - 3.25).collect::<Vec<f32>>();
    let mut c = PointCloud::from_xyz(f(0.5), f(-1.25), f(0.0625));
    c.intensity = Some(f(0.01));
    c
}

#[test]
fn kitti_bin_roundtrip_and_layout() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.bin");
    let c = cloud(7);
    kitti::write_bin(&p, &c).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    assert_eq!(bytes.len(), 7 * 16);
    // Point 1 is (x, y, z, i) = (-2.75, -4.5, -3.1875, -3.24) as float32 LE.
    assert_eq!(&bytes[16..20], &(-2.75f32).to_le_bytes());
    assert_eq!(&bytes[20..24], &(-4.5f32).to_le_bytes());
    assert_eq!(kitti::read_bin(&p).unwrap(), c);
    assert_eq!(io::read_cloud(&p).unwrap(), c);
    assert!(!dir.path().join("a.bin.tmp").exists());
}

#[test]
fn kitti_writes_zero_intensity_when_absent() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.bin");
    let mut c = cloud(3);
    c.intensity = None;
    io::write_cloud(&p, &c, None).unwrap();
    let back = io::read_cloud(&p).unwrap();
    assert_eq!(back.intensity, Some(vec![0.0; 3]));
    assert_eq!(back.x, c.x);
}

#[test]
fn kitti_bad_size_names_file_and_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("odd.bin");
    std::fs::write(&p, vec![0u8; 1234]).unwrap();
    let e = io::read_cloud(&p).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(
            e,
            FormatError::BadSize {
                size: 1234,
                record: 16,
                ..
            }
        ),
        "{msg}"
    );
    assert!(
        msg.contains("odd.bin") && msg.contains("1234") && msg.contains("multiple of 16"),
        "{msg}"
    );
    let p = dir.path().join("odd.pcd.bin");
    std::fs::write(&p, vec![0u8; 48]).unwrap();
    let msg = io::read_cloud(&p).unwrap_err().to_string();
    assert!(
        msg.contains("odd.pcd.bin") && msg.contains("multiple of 20"),
        "{msg}"
    );
}

#[test]
fn empty_files_are_errors_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["e.bin", "e.pcd.bin", "e.ply", "e.pcd"] {
        let p = dir.path().join(name);
        std::fs::write(&p, b"").unwrap();
        let e = io::read_cloud(&p).unwrap_err();
        assert!(matches!(e, FormatError::Empty { .. }), "{name}: {e}");
        assert!(e.to_string().contains(name));
    }
    let p = dir.path().join("e.label");
    std::fs::write(&p, b"").unwrap();
    assert!(matches!(
        labels::read_labels(&p),
        Err(FormatError::Empty { .. })
    ));
}

#[test]
fn unknown_extension_and_missing_file() {
    let e = io::read_cloud("scan.xyz").unwrap_err();
    assert!(matches!(e, FormatError::UnknownExtension { .. }));
    let e = io::read_cloud("/nonexistent/dir/scan.bin").unwrap_err();
    assert!(matches!(e, FormatError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/dir/scan.bin"));
}

#[test]
fn nuscenes_roundtrip_keeps_ring() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.pcd.bin");
    let mut c = cloud(5);
    c.ring = Some(vec![0, 1, 31, 7, 65535]);
    nuscenes::write_pcd_bin(&p, &c).unwrap();
    assert_eq!(std::fs::metadata(&p).unwrap().len(), 100);
    assert_eq!(io::read_cloud(&p).unwrap(), c);
    // A ring of 2.5 is not a beam index.
    let mut bytes = std::fs::read(&p).unwrap();
    bytes[16..20].copy_from_slice(&2.5f32.to_le_bytes());
    let e = nuscenes::parse_pcd_bin(Path::new("x.pcd.bin"), &bytes).unwrap_err();
    assert!(e.to_string().contains("point 0: ring 2.5"), "{e}");
}

#[test]
fn labels_roundtrip_and_count_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let lp = dir.path().join("000000.label");
    let raw = vec![40, 40 | (3 << 16), 48, 0, 99];
    labels::write_labels(&lp, &raw).unwrap();
    assert_eq!(std::fs::read(&lp).unwrap()[4..8], [40, 0, 3, 0]);
    assert_eq!(labels::read_labels(&lp).unwrap(), raw);
    assert_eq!(labels::read_labels_for(&lp, "000000.bin", 5).unwrap(), raw);
    let e = labels::read_labels_for(&lp, "velodyne/000000.bin", 6).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(
        e,
        FormatError::CountMismatch {
            labels: 5,
            points: 6,
            ..
        }
    ));
    assert!(
        msg.contains("000000.label") && msg.contains("velodyne/000000.bin"),
        "{msg}"
    );
    assert!(
        msg.contains("5 labels") && msg.contains("6 points"),
        "{msg}"
    );
    std::fs::write(&lp, [1u8, 2, 3, 4, 5, 6]).unwrap();
    let msg = labels::read_labels(&lp).unwrap_err().to_string();
    assert!(msg.contains("size 6 bytes is not a multiple of 4"), "{msg}");
}

fn with_nan() -> PointCloud {
    let mut c = cloud(6);
    c.x[2] = f32::NAN;
    c.z[4] = f32::INFINITY;
    c
}

#[test]
fn non_finite_keep_drop_reject() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("n.pcd");
    let c = with_nan();
    let l: Vec<u32> = (0..6).collect();
    io::write_cloud(&p, &c, Some(&l)).unwrap();

    let (k, r) = io::read_cloud_with(&p, &ReadOptions::default()).unwrap();
    assert_eq!((r.non_finite, r.dropped, k.len()), (2, 0, 6));
    assert!(k.x[2].is_nan() && k.z[4].is_infinite());

    let opts = ReadOptions {
        non_finite: NonFinite::Drop,
    };
    let (d, labels, r) = io::read_labelled_with(&p, &opts).unwrap();
    assert_eq!((r.non_finite, r.dropped, d.len()), (2, 2, 4));
    assert_eq!(labels, Some(vec![0, 1, 3, 5]));
    assert_eq!(d.x, vec![c.x[0], c.x[1], c.x[3], c.x[5]]);
    assert_eq!(
        d.intensity.as_ref().unwrap()[2],
        c.intensity.as_ref().unwrap()[3]
    );

    let opts = ReadOptions {
        non_finite: NonFinite::Reject,
    };
    let e = io::read_cloud_with(&p, &opts).unwrap_err();
    assert!(
        matches!(
            e,
            FormatError::NonFinite {
                index: 2,
                count: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("n.pcd") && e.to_string().contains("point 2"));
}

#[test]
fn read_options_default_and_serde() {
    let o: ReadOptions = serde_json::from_str("{}").unwrap();
    assert_eq!(o.non_finite, NonFinite::Keep);
    let o: ReadOptions = serde_json::from_str(r#"{"non_finite":"drop"}"#).unwrap();
    assert_eq!(o.non_finite, NonFinite::Drop);
}

#[test]
fn ply_roundtrip_with_labels_and_colours() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.ply");
    let mut c = cloud(4);
    c.ring = Some(vec![3, 2, 1, 0]);
    c.time = Some(vec![0.0, 0.025, 0.05, 0.075]);
    let l = vec![40, 48 | (2 << 16), 99, 0];
    io::write_cloud(&p, &c, Some(&l)).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.starts_with("ply\nformat binary_little_endian 1.0\n"));
    assert!(text.contains(
        "property int label\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
    ));
    // record: 3 float + intensity float + ring ushort + time float + label int + 3 uchar = 29 bytes
    let body = bytes.len() - (text.find("end_header\n").unwrap() + 11);
    assert_eq!(body, 4 * 29);
    // the first vertex is road (40): magenta 255,0,255 are its last three bytes.
    let first_end = bytes.len() - body + 29;
    assert_eq!(&bytes[first_end - 3..first_end], &[255, 0, 255]);
    let (back, labels) = ply::read_ply(&p).unwrap();
    assert_eq!(back, c);
    assert_eq!(labels, Some(l));
}

/// open3d's PLY reader keeps `int` vertex properties and drops `uint` ones (issue 15: our
/// `label` vanished in open3d), so the label is written as `int`; entries at or above 2^31
/// (instance ids of 32768 or more) travel as their bit pattern and read back unchanged.
#[test]
fn ply_label_is_an_int_that_open3d_keeps_and_reads_back_every_entry() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("big.ply");
    let c = cloud(3);
    let l = vec![40, 99 | (40000 << 16), u32::MAX];
    io::write_cloud(&p, &c, Some(&l)).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.contains("property int label\n"), "{text}");
    assert!(!text.contains("uint"), "{text}");
    let (_, back) = ply::read_ply(&p).unwrap();
    assert_eq!(back, Some(l));
}

/// Files written before the change (`property uint label`, binary and ascii) read as before.
#[test]
fn ply_with_an_old_uint_label_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n\
property float y\nproperty float z\nproperty uint label\nend_header\n"
        .to_vec();
    for (xyz, l) in [
        ([1.0f32, 2.0, 3.0], 40u32),
        ([4.0, 5.0, 6.0], 3_000_000_000),
    ] {
        for v in xyz {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        bin.extend_from_slice(&l.to_le_bytes());
    }
    let p = dir.path().join("old.ply");
    std::fs::write(&p, &bin).unwrap();
    assert_eq!(ply::read_ply(&p).unwrap().1, Some(vec![40, 3_000_000_000]));
    let ascii = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
property float z\nproperty uint label\nend_header\n1 2 3 3000000000\n";
    let p = dir.path().join("old_ascii.ply");
    std::fs::write(&p, ascii).unwrap();
    assert_eq!(ply::read_ply(&p).unwrap().1, Some(vec![3_000_000_000]));
    // A negative `uint` is no label: refused, naming the vertex.
    let bad = ascii.replace("3000000000", "-1");
    std::fs::write(&p, bad).unwrap();
    let e = ply::read_ply(&p).unwrap_err().to_string();
    assert!(e.contains("vertex 0") && e.contains("old_ascii.ply"), "{e}");
}

#[test]
fn pcd_roundtrip_every_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = with_nan();
    c.ring = Some(vec![0, 1, 2, 3, 4, 63]);
    c.time = Some(vec![0.0, 1e-5, 2e-5, 3e-5, 4e-5, 0.1]);
    let l: Vec<u32> = vec![40, 44, 48, 49, 72, 70 | (9 << 16)];
    for (name, data) in [
        ("a.pcd", pcd::PcdData::Ascii),
        ("b.pcd", pcd::PcdData::Binary),
        ("c.pcd", pcd::PcdData::BinaryCompressed),
    ] {
        let p = dir.path().join(name);
        pcd::write_pcd_as(&p, &c, Some(&l), data).unwrap();
        let (back, labels) = pcd::read_pcd(&p).unwrap();
        assert_eq!(labels.as_deref(), Some(&l[..]), "{name}");
        assert_eq!(back.len(), c.len());
        for i in 0..c.len() {
            for (a, b) in back.xyz(i).iter().zip(c.xyz(i)) {
                assert!(
                    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                    "{name} point {i}"
                );
            }
        }
        assert_eq!(back.intensity, c.intensity, "{name}");
        assert_eq!(back.ring, c.ring, "{name}");
        assert_eq!(back.time, c.time, "{name}");
    }
}

#[test]
fn writers_refuse_inconsistent_input() {
    let dir = tempfile::tempdir().unwrap();
    let c = cloud(3);
    let e = io::write_cloud(dir.path().join("x.ply"), &c, Some(&[1, 2])).unwrap_err();
    assert!(e.to_string().contains("2 labels given for 3 points"), "{e}");
    let e = io::write_cloud(dir.path().join("x.bin"), &c, Some(&[1, 2, 3])).unwrap_err();
    assert!(e.to_string().contains("write_labels"), "{e}");
    let mut bad = cloud(3);
    bad.y.pop();
    assert!(io::write_cloud(dir.path().join("x.pcd"), &bad, None).is_err());
}

/// `ply-rs-bw`'s ascii grammar rejects `nan`; the reader's own ascii path takes the tokens PCL
/// (`nan`), numpy (`nan`, `inf`) and C printf (`-nan`) write, and skips list properties.
#[test]
fn ply_ascii_with_nan_inf_and_lists() {
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                property float z\nproperty list uchar int extra\nproperty float intensity\n\
                element face 1\nproperty list uchar int vertex_indices\nend_header\n\
                1 2 3 2 7 8 0.5\nnan -nan inf 0 0.25\n-1.5 1e3 -inf 1 4 1\n3 0 1 2\n";
    let (c, l) = ply::parse_ply(Path::new("n.ply"), text.as_bytes()).unwrap();
    assert!(l.is_none());
    assert_eq!(c.len(), 3);
    assert_eq!(c.xyz(0), [1.0, 2.0, 3.0]);
    assert!(c.x[1].is_nan() && c.y[1].is_nan() && c.z[1] == f32::INFINITY);
    assert_eq!(c.xyz(2)[..2], [-1.5, 1000.0]);
    assert_eq!(c.intensity, Some(vec![0.5, 0.25, 1.0]));
    let short = text.replace("0 0.25", "0");
    let e = ply::parse_ply(Path::new("n.ply"), short.as_bytes()).unwrap_err();
    assert!(
        e.to_string()
            .contains("data line 2 (element `vertex` 1): too few values"),
        "{e}"
    );
}

fn pcd_text(fields: &str, size: &str, ty: &str, count: &str, rows: &str) -> String {
    let n = rows.lines().count();
    format!(
        "# .PCD v0.7\nVERSION .7\nFIELDS {fields}\nSIZE {size}\nTYPE {ty}\nCOUNT {count}\n\
         WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n{rows}"
    )
}

#[test]
fn pcd_field_names_types_and_header_errors() {
    let p = Path::new("h.pcd");
    // `i` is intensity when there is no `intensity`; `reflectivity` only as the last resort.
    let t = pcd_text("x y z i", "4 4 4 4", "F F F F", "1 1 1 1", "1 2 3 0.5\n");
    assert_eq!(
        pcd::parse_pcd(p, t.as_bytes()).unwrap().0.intensity,
        Some(vec![0.5])
    );
    let t = pcd_text(
        "x y z reflectivity",
        "4 4 4 2",
        "F F F U",
        "1 1 1 1",
        "1 2 3 9\n",
    );
    assert_eq!(
        pcd::parse_pcd(p, t.as_bytes()).unwrap().0.intensity,
        Some(vec![9.0])
    );
    // A COUNT > 1 field is skipped, even with a known name; its values still take their place.
    let t = pcd_text(
        "intensity x y z",
        "4 4 4 4",
        "F F F F",
        "2 1 1 1",
        "7 8 1 2 3\n",
    );
    let c = pcd::parse_pcd(p, t.as_bytes()).unwrap().0;
    assert_eq!((c.xyz(0), c.intensity), ([1.0, 2.0, 3.0], None));
    // x given with COUNT 3 is not an x field.
    let t = pcd_text("x y z", "4 4 4", "F F F", "3 1 1", "1 1 1 2 3\n");
    let e = pcd::parse_pcd(p, t.as_bytes()).unwrap_err();
    assert!(
        matches!(e, FormatError::MissingField { field: "x", .. }),
        "{e}"
    );
    // F2 is not a type; neither is U3.
    for (size, ty) in [("4 4 4 2", "F F F F"), ("4 4 4 3", "F F F U")] {
        let t = pcd_text("x y z w", size, ty, "1 1 1 1", "1 2 3 4\n");
        let e = pcd::parse_pcd(p, t.as_bytes()).unwrap_err();
        assert!(
            matches!(&e, FormatError::UnknownType { field, .. } if field == "w"),
            "{e}"
        );
    }
    // Header lines that disagree, and a DATA kind that does not exist.
    let t = pcd_text("x y z", "4 4", "F F F", "1 1 1", "1 2 3\n");
    let e = pcd::parse_pcd(p, t.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("3 FIELDS but 2 SIZE"), "{e}");
    let t =
        pcd_text("x y z", "4 4 4", "F F F", "1 1 1", "1 2 3\n").replace("DATA ascii", "DATA zip");
    let e = pcd::parse_pcd(p, t.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("DATA `zip`"), "{e}");
    // Ascii values that are not numbers name the line and the point.
    let t = pcd_text("x y z", "4 4 4", "F F F", "1 1 1", "1 2 3\n1 two 3\n");
    let e = pcd::parse_pcd(p, t.as_bytes()).unwrap_err();
    assert!(
        e.to_string().contains("(point 1): `two` is not a number"),
        "{e}"
    );
    // Integer fields of every size and signedness.
    let t = pcd_text(
        "x y z ring label",
        "1 2 4 1 8",
        "I I I U U",
        "1 1 1 1 1",
        "-128 -32768 7 255 4294967295\n",
    );
    let (c, l) = pcd::parse_pcd(p, t.as_bytes()).unwrap();
    assert_eq!(
        (c.xyz(0), c.ring, l),
        (
            [-128.0, -32768.0, 7.0],
            Some(vec![255]),
            Some(vec![u32::MAX])
        )
    );
}

#[test]
fn pcd_binary_integer_and_double_fields() {
    // x I2, y I4, z I8, intensity U8, ring F8 (holding an integer), time F8; little endian.
    let mut b = "FIELDS x y z intensity ring time\nSIZE 2 4 8 8 8 8\nTYPE I I I U F F\n\
                 COUNT 1 1 1 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n"
        .as_bytes()
        .to_vec();
    b.extend_from_slice(&(-300i16).to_le_bytes());
    b.extend_from_slice(&(-70000i32).to_le_bytes());
    b.extend_from_slice(&(-5i64).to_le_bytes());
    b.extend_from_slice(&(1u64 << 40).to_le_bytes());
    b.extend_from_slice(&12.0f64.to_le_bytes());
    b.extend_from_slice(&0.25f64.to_le_bytes());
    let (c, _) = pcd::parse_pcd(Path::new("i.pcd"), &b).unwrap();
    assert_eq!(c.xyz(0), [-300.0, -70000.0, -5.0]);
    assert_eq!(c.intensity, Some(vec![(1u64 << 40) as f32]));
    assert_eq!((c.ring, c.time), (Some(vec![12]), Some(vec![0.25])));
}
