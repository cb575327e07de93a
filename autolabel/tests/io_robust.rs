//! No parser panics, on any input: every truncation of valid files of each format, byte
//! flips in them, arbitrary bytes, and hostile headers (huge counts with no data).
//! Sized to run in about a second.

use autolabel::io::{kitti, labels, nuscenes, pcd, ply, FormatError};
use autolabel::PointCloud;
use proptest::prelude::*;
use std::path::Path;

type Parser = fn(&Path, &[u8]) -> Result<usize, FormatError>;

fn parsers() -> Vec<(&'static str, Parser)> {
    vec![
        ("kitti", |p, b| kitti::parse_bin(p, b).map(|c| c.len())),
        ("nuscenes", |p, b| {
            nuscenes::parse_pcd_bin(p, b).map(|c| c.len())
        }),
        ("labels", |p, b| labels::parse_labels(p, b).map(|l| l.len())),
        ("ply", |p, b| ply::parse_ply(p, b).map(|(c, _)| c.len())),
        ("pcd", |p, b| pcd::parse_pcd(p, b).map(|(c, _)| c.len())),
    ]
}

fn sample(n: usize) -> (PointCloud, Vec<u32>) {
    let f = |k: f32, o: f32| {
        (0..n)
            .map(|i| (i as f32 * k + o).sin() * 20.0)
            .collect::<Vec<f32>>()
    };
    let mut c = PointCloud::from_xyz(f(0.7, 0.1), f(1.3, 0.2), f(0.3, 0.3));
    c.intensity = Some(f(0.9, 0.4));
    c.ring = Some((0..n).map(|i| (i % 64) as u16).collect());
    c.time = Some((0..n).map(|i| i as f32 * 1e-4).collect());
    c.x[n / 2] = f32::NAN;
    let l = (0..n as u32).map(|i| ((i % 7) * 10) | (i << 16)).collect();
    (c, l)
}

/// Valid files of every format and encoding: (name, parser index, bytes, is binary with a
/// declared length, so that every strict prefix must be an error).
fn valid_files() -> Vec<(&'static str, usize, Vec<u8>, bool)> {
    let (c, l) = sample(12);
    let mut ply_ascii = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nproperty uint label\nend_header\n",
        c.len()
    );
    for (i, li) in l.iter().enumerate().take(c.len()) {
        ply_ascii += &format!("{} {} {} {}\n", c.x[i], c.y[i], c.z[i], li);
    }
    let mut nus = c.clone();
    nus.x[6] = 1.0;
    vec![
        ("kitti", 0, kitti::encode_bin(&c), false),
        ("nuscenes", 1, nuscenes::encode_pcd_bin(&nus), false),
        ("labels", 2, labels::encode_labels(&l), false),
        ("ply binary", 3, ply::encode_ply(&c, Some(&l)), true),
        ("ply ascii", 3, ply_ascii.into_bytes(), false),
        (
            "pcd binary",
            4,
            pcd::encode_pcd(&c, Some(&l), pcd::PcdData::Binary),
            true,
        ),
        (
            "pcd compressed",
            4,
            pcd::encode_pcd(&c, Some(&l), pcd::PcdData::BinaryCompressed),
            true,
        ),
        (
            "pcd ascii",
            4,
            pcd::encode_pcd(&c, Some(&l), pcd::PcdData::Ascii),
            false,
        ),
    ]
}

#[test]
fn every_truncation_is_handled() {
    let parsers = parsers();
    let p = Path::new("t");
    for (name, k, bytes, strict) in valid_files() {
        assert_eq!(parsers[k].1(p, &bytes).unwrap(), 12, "{name} full file");
        for cut in 0..bytes.len() {
            let r = parsers[k].1(p, &bytes[..cut]);
            if strict {
                assert!(
                    r.is_err(),
                    "{name}: prefix of {cut} of {} bytes parsed",
                    bytes.len()
                );
            }
            if name == "kitti" {
                assert_eq!(r.is_ok(), cut % 16 == 0, "{name} cut {cut}");
            }
        }
    }
}

#[test]
fn truncated_pcd_binary_is_truncated_error_naming_file() {
    let (c, l) = sample(12);
    let b = pcd::encode_pcd(&c, Some(&l), pcd::PcdData::Binary);
    let e = pcd::parse_pcd(Path::new("cut.pcd"), &b[..b.len() - 3]).unwrap_err();
    assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("cut.pcd") && msg.contains("12 points of 26 bytes need 312 bytes"),
        "{msg}"
    );
    let b = pcd::encode_pcd(&c, None, pcd::PcdData::Ascii);
    let text = String::from_utf8(b).unwrap();
    let cut: String = text
        .lines()
        .take(text.lines().count() - 2)
        .map(|l| format!("{l}\n"))
        .collect();
    let e = pcd::parse_pcd(Path::new("cut.pcd"), cut.as_bytes()).unwrap_err();
    assert!(
        e.to_string()
            .contains("declares 12 points, the ascii data has 10 lines"),
        "{e}"
    );
}

#[test]
fn hostile_headers_fail_fast() {
    let p = Path::new("h");
    let cases: [&[u8]; 7] = [
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0",
        b"ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nelement pad 1000000000000\nend_header\n",
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 4000000000\nDATA ascii\n1 2 3\n",
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 18446744073709551615\nDATA binary\n",
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 357913941\nDATA binary_compressed\n\x01\0\0\0\xfc\xff\xff\xff\x00",
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 18446744073709551615\nPOINTS 9\nDATA binary\n",
    ];
    for (i, b) in cases.iter().enumerate() {
        let r = if b.starts_with(b"ply") {
            ply::parse_ply(p, b).map(|_| ())
        } else {
            pcd::parse_pcd(p, b).map(|_| ())
        };
        assert!(r.is_err(), "case {i} parsed");
    }
    // A well-formed header declaring 0 points is an empty cloud, not an error.
    let (c, _) = pcd::parse_pcd(
        p,
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nDATA binary\n",
    )
    .unwrap();
    assert!(c.is_empty());
    let (c, _) = ply::parse_ply(p, b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n").unwrap();
    assert!(c.is_empty());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        for (_, parse) in parsers() {
            let _ = parse(Path::new("a"), &bytes);
        }
    }

    #[test]
    fn garbage_after_valid_headers_never_panics(
        which in 0usize..3,
        tail in proptest::collection::vec(any::<u8>(), 0..200),
    ) {
        let heads: [&[u8]; 3] = [
            b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty float y\nproperty float z\nproperty list uchar int idx\nproperty ushort ring\nend_header\n",
            b"FIELDS x y z ring label _\nSIZE 4 8 4 2 4 1\nTYPE F F F U U U\nCOUNT 1 1 1 1 1 3\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA binary_compressed\n",
            b"FIELDS x y z t\nSIZE 4 4 4 4\nTYPE F F F U\nPOINTS 2\nDATA ascii\n",
        ];
        let mut b = heads[which].to_vec();
        b.extend_from_slice(&tail);
        let _ = if which == 0 { ply::parse_ply(Path::new("g"), &b).map(|_| ()) } else { pcd::parse_pcd(Path::new("g"), &b).map(|_| ()) };
    }

    #[test]
    fn byte_flips_in_valid_files_never_panic(
        file in 0usize..8,
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
    ) {
        let files = valid_files();
        let (_, k, mut bytes, _) = files[file].clone();
        for (at, v) in flips {
            let i = at.index(bytes.len());
            bytes[i] = v;
        }
        let _ = parsers()[k].1(Path::new("f"), &bytes);
    }
}
