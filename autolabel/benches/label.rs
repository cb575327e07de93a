//! Time of `Labeller::label` on one real scan, single thread (what a frame costs once the
//! labeller is built and warm; file reading excluded). Default: SemanticKITTI seq 00 frame
//! 000000 (124,668 points, HDL-64E) from `../shared/data`; set `AUTOLABEL_BENCH_SCAN` to a
//! KITTI `.bin` to time another scan. The whole-tool comparison with Patchwork++ is
//! `scripts/bench_ground.sh`.

use autolabel::label::{LabelParams, Labeller};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let path = std::env::var("AUTOLABEL_BENCH_SCAN").unwrap_or_else(|_| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../shared/data/semantickitti/sequences/00/velodyne/000000.bin"
        )
        .to_string()
    });
    let Ok(cloud) = autolabel::io::kitti::read_bin(&path) else {
        eprintln!("skipped: {path} not found");
        return;
    };
    let lab = Labeller::new(LabelParams::default()).unwrap();
    c.bench_function(&format!("label {} points", cloud.len()), |b| {
        b.iter(|| lab.label(&cloud).unwrap())
    });
    let mut xyz = cloud.clone();
    xyz.intensity = None;
    c.bench_function(&format!("label {} points, xyz only", cloud.len()), |b| {
        b.iter(|| lab.label(&xyz).unwrap())
    });
    let mut p = LabelParams::default();
    p.mount.estimate = true;
    let est = Labeller::new(p).unwrap();
    c.bench_function(
        &format!("label {} points, mount estimated", cloud.len()),
        |b| b.iter(|| est.label(&cloud).unwrap()),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
