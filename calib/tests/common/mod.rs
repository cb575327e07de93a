//! Helpers shared by the integration tests (the crate must not depend on `autolabel`).
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/data`, or `None` (after printing a skip line) when it is absent.
pub fn data(test: &str) -> Option<PathBuf> {
    let d = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data"));
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipped {test}: ../shared/data not found");
        None
    }
}

/// The fixtures folder `tests/data/calib` at the repository root.
pub fn fixtures() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/calib"))
}

/// The x, y, z of a little-endian float32 point file with `stride` floats per point.
pub fn read_points(path: &std::path::Path, stride: usize) -> Vec<[f32; 3]> {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(bytes.len() % (4 * stride), 0, "{}", path.display());
    let f: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    f.chunks_exact(stride).map(|p| [p[0], p[1], p[2]]).collect()
}

/// (points inside the image with depth > 0, distinct pixels they hit) through `Camera::project`.
pub fn count_in_image(cam: &calib::Camera, pts: &[[f32; 3]]) -> (usize, usize) {
    let mut pixels = std::collections::HashSet::new();
    let mut n = 0;
    for p in pts {
        let Some(pr) = cam.project([p[0] as f64, p[1] as f64, p[2] as f64], 0.0) else {
            continue;
        };
        let (c, r) = pr.pixel();
        if cam.contains_pixel(c, r) {
            n += 1;
            pixels.insert((c, r));
        }
    }
    (n, pixels.len())
}

/// The same count through `Camera::projector` and `Projector::pixel`.
pub fn count_with_projector(cam: &calib::Camera, pts: &[[f32; 3]]) -> (usize, usize) {
    let proj = cam.projector();
    let mut pixels = std::collections::HashSet::new();
    let mut n = 0;
    for p in pts {
        if let Some(px) = proj.pixel(*p) {
            n += 1;
            pixels.insert(px);
        }
    }
    (n, pixels.len())
}

/// Assert that `a` and `b` agree to `tol`.
pub fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}
