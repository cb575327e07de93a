//! Projection speed: one KITTI scan (`kitti-object/training/velodyne/000000.bin`, 115,384
//! points) through `image_2`, by `Projector::pixel` (composed once per frame) and by
//! `Camera::project` per point. Falls back to a synthetic 120k-point cloud when
//! `../shared/data` is absent; `CALIB_BENCH_REPEAT=n` projects the scan n times per iteration.
//!
//! The figure is the time to project one whole scan (all points, including those behind the
//! camera, which are rejected after the depth row).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn cloud() -> (calib::Camera, Vec<[f32; 3]>) {
    let data = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data"));
    let dir = data.join("kitti-object/training");
    let repeat: usize = std::env::var("CALIB_BENCH_REPEAT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    if let (Ok(mut rig), Ok(bytes)) = (
        calib::load(&dir.join("calib/000000.txt")),
        std::fs::read(dir.join("velodyne/000000.bin")),
    ) {
        rig.set_image_size("image_2", 1224, 370).unwrap();
        let f: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let pts: Vec<[f32; 3]> = f.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect();
        let pts = pts
            .iter()
            .cycle()
            .take(pts.len() * repeat)
            .copied()
            .collect();
        return (rig.get("image_2").unwrap().clone(), pts);
    }
    let k = nalgebra::Matrix3::new(700.0, 0.0, 600.0, 0.0, 700.0, 180.0, 0.0, 0.0, 1.0);
    let t = nalgebra::Matrix4::new(
        0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    );
    let cam = calib::Camera::pinhole("c", 1224, 370, k, t);
    let pts = (0..120_000 * repeat)
        .map(|i| {
            let a = i as f32 * 0.001;
            [
                30.0 * a.cos(),
                30.0 * a.sin(),
                -1.7 + (i % 64) as f32 * 0.05,
            ]
        })
        .collect();
    (cam, pts)
}

fn bench(c: &mut Criterion) {
    let (cam, pts) = cloud();
    let mut g = c.benchmark_group("project_scan");
    g.throughput(Throughput::Elements(pts.len() as u64));
    g.bench_function("projector_pixel", |b| {
        b.iter(|| {
            let proj = cam.projector();
            pts.iter().filter_map(|p| proj.pixel(*p)).count()
        })
    });
    g.bench_function("camera_project", |b| {
        b.iter(|| {
            pts.iter()
                .filter_map(|p| cam.project([p[0] as f64, p[1] as f64, p[2] as f64], 0.0))
                .filter(|pr| {
                    let (c, r) = pr.pixel();
                    cam.contains_pixel(c, r)
                })
                .count()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
