//! The readers on the real frames in `../shared/data` (skipped with a message when absent).
//!
//! Golden values from numpy, independent of this crate:
//! ```python
//! import numpy as np
//! d = 'shared/data/semantickitti/sequences/00/'
//! p = np.fromfile(d + 'velodyne/000000.bin', dtype='<f4').reshape(-1, 4)
//! l = np.fromfile(d + 'labels/000000.label', dtype='<u4')
//! p.shape, (l & 0xffff == 40).sum(), np.median(p[(l & 0xffff) == 40, 2])
//! # (124668, 4), 34228, -1.8150144
//! p[0], p[-1]  # [52.897942, 0.022989739, 1.9979945, 0.08], [4.0923753, -1.5071962, -1.8955611, 0.]
//! n = np.fromfile('shared/data/nuscenes/...LIDAR_TOP__1532402927647951.pcd.bin', dtype='<f4').reshape(-1, 5)
//! n.shape, n[:, 4].min(), n[:, 4].max(), np.unique(n[:, 4]).size, n[:, 3].max(), n[0]
//! # (34688, 5), 0.0, 31.0, 32, 255.0, [-3.1243734, -0.43415368, -1.867192, 4.0, 0.0]
//! ```

// Literals are numpy's printed float32 digits.
#![allow(clippy::excessive_precision)]

use autolabel::classes::{class_of, ROAD};
use autolabel::io::{self, labels, pcd, FormatError};
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let d = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data"));
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipped: ../shared/data not found");
        None
    }
}

fn seq00(d: &std::path::Path) -> (PathBuf, PathBuf) {
    let s = d.join("semantickitti/sequences/00");
    (s.join("velodyne/000000.bin"), s.join("labels/000000.label"))
}

#[test]
fn semantickitti_000000_counts_and_road_height() {
    let Some(d) = data() else { return };
    let (scan, label) = seq00(&d);
    let c = io::read_cloud(&scan).unwrap();
    assert_eq!(c.len(), 124_668);
    assert_eq!(c.xyz(0), [52.897942, 0.022989739, 1.9979945]);
    assert_eq!(c.intensity.as_ref().unwrap()[0], 0.08);
    assert_eq!(c.xyz(c.len() - 1), [4.0923753, -1.5071962, -1.8955611]);
    let l = labels::read_labels_for(&label, &scan, c.len()).unwrap();
    let mut road_z: Vec<f32> = (0..c.len())
        .filter(|&i| class_of(l[i]) == ROAD)
        .map(|i| c.z[i])
        .collect();
    assert_eq!(road_z.len(), 34_228);
    road_z.sort_by(f32::total_cmp);
    let m = road_z.len() / 2;
    let median = (road_z[m - 1] as f64 + road_z[m] as f64) / 2.0;
    assert!(
        (median - (-1.8150144)).abs() < 1e-6,
        "median road z {median}"
    );
}

#[test]
fn semantickitti_label_count_mismatch_message() {
    let Some(d) = data() else { return };
    let s = d.join("semantickitti/sequences/00");
    let scan1 = s.join("velodyne/000001.bin");
    let n1 = io::read_cloud(&scan1).unwrap().len();
    assert_ne!(n1, 124_668);
    let e = labels::read_labels_for(s.join("labels/000000.label"), &scan1, n1).unwrap_err();
    assert!(matches!(
        e,
        FormatError::CountMismatch {
            labels: 124_668,
            ..
        }
    ));
    let msg = e.to_string();
    assert!(
        msg.contains("labels/000000.label") && msg.contains("velodyne/000001.bin"),
        "{msg}"
    );
    assert!(
        msg.contains("124668 labels") && msg.contains(&format!("{n1} points")),
        "{msg}"
    );
}

#[test]
fn semantickitti_bin_ply_bin_and_pcd_roundtrips() {
    let Some(d) = data() else { return };
    let (scan, label) = seq00(&d);
    let c = io::read_cloud(&scan).unwrap();
    let l = labels::read_labels(&label).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("000000.ply");
    io::write_cloud(&ply, &c, Some(&l)).unwrap();
    let (from_ply, ply_labels) = io::ply::read_ply(&ply).unwrap();
    assert_eq!(from_ply, c);
    assert_eq!(ply_labels.as_deref(), Some(&l[..]));
    let bin = dir.path().join("back.bin");
    io::write_cloud(&bin, &from_ply, None).unwrap();
    assert_eq!(std::fs::read(&bin).unwrap(), std::fs::read(&scan).unwrap());
    for (name, data) in [
        ("b.pcd", pcd::PcdData::Binary),
        ("c.pcd", pcd::PcdData::BinaryCompressed),
    ] {
        let p = dir.path().join(name);
        pcd::write_pcd_as(&p, &c, Some(&l), data).unwrap();
        let (back, bl) = pcd::read_pcd(&p).unwrap();
        assert_eq!(back, c, "{name}");
        assert_eq!(bl.as_deref(), Some(&l[..]), "{name}");
    }
}

#[test]
fn nuscenes_lidar_top_sweep() {
    let Some(d) = data() else { return };
    let p = d.join("nuscenes/n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin");
    let c = io::read_cloud(&p).unwrap();
    assert_eq!(c.len(), 34_688);
    assert_eq!(c.field_names(), vec!["x", "y", "z", "intensity", "ring"]);
    assert_eq!(c.xyz(0), [-3.1243734, -0.43415368, -1.867192]);
    let ring = c.ring.as_ref().unwrap();
    assert_eq!(
        (ring.iter().min(), ring.iter().max()),
        (Some(&0), Some(&31))
    );
    let mut seen = [false; 32];
    ring.iter().for_each(|&r| seen[r as usize] = true);
    assert!(seen.iter().all(|&s| s));
    let imax = c
        .intensity
        .as_ref()
        .unwrap()
        .iter()
        .copied()
        .fold(f32::MIN, f32::max);
    assert_eq!(imax, 255.0);
    assert_eq!(c.count_non_finite(), 0);
    // 34688 * 20 = 693760 bytes is also a multiple of 16, so only the name tells the formats
    // apart: `.pcd.bin` is matched before `.bin`.
    assert_eq!(io::Format::from_path(&p).unwrap(), io::Format::NuscenesBin);
}

/// Read times of the 124,668-point scan in every format (ignored by default; prints, so run
/// with `cargo test -p autolabel --test io_real -- --ignored --nocapture read_times`).
#[test]
#[ignore]
fn read_times() {
    let Some(d) = data() else { return };
    let (scan, label) = seq00(&d);
    let c = io::read_cloud(&scan).unwrap();
    let l = labels::read_labels(&label).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut files = vec![scan.clone()];
    for name in ["s.ply", "s.pcd"] {
        let p = dir.path().join(name);
        io::write_cloud(&p, &c, Some(&l)).unwrap();
        files.push(p);
    }
    for (name, data) in [
        ("a.pcd", pcd::PcdData::Ascii),
        ("c.pcd", pcd::PcdData::BinaryCompressed),
    ] {
        let p = dir.path().join(name);
        pcd::write_pcd_as(&p, &c, Some(&l), data).unwrap();
        files.push(p);
    }
    for p in files {
        let t = std::time::Instant::now();
        let reps = 5;
        for _ in 0..reps {
            assert_eq!(io::read_cloud(&p).unwrap().len(), c.len());
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
        let kb = std::fs::metadata(&p).unwrap().len() / 1024;
        eprintln!(
            "{}: {kb} KiB, {ms:.1} ms per read",
            p.file_name().unwrap().to_string_lossy()
        );
    }
}
