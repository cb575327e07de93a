//! Projection speed: one KITTI scan (frame 000001 of `kitti-object/training`, 120,268 points)
//! into `image_2` (1242 x 375), excluding all file I/O. The figure to read is the throughput in
//! points per second (criterion's `elem/s`), single thread. `PROJECTOR_BENCH_SCAN=path.bin`
//! (with `PROJECTOR_BENCH_CALIB=calib.txt`, image size 1242 x 375) benches another scan.
//! `encode_sample` times the PNG encoding of one sample's outputs for comparison.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use projector::{project_frame, ProjectParams};

fn bench(c: &mut Criterion) {
    let base = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/kitti-object/training"
    ));
    let scan = std::env::var_os("PROJECTOR_BENCH_SCAN")
        .map(PathBuf::from)
        .unwrap_or_else(|| base.join("velodyne/000001.bin"));
    let calib_path = std::env::var_os("PROJECTOR_BENCH_CALIB")
        .map(PathBuf::from)
        .unwrap_or_else(|| base.join("calib/000001.txt"));
    if !scan.is_file() || !calib_path.is_file() {
        eprintln!(
            "skipped: {} or {} not found",
            scan.display(),
            calib_path.display()
        );
        return;
    }
    let cloud = autolabel::read_cloud(&scan).expect("scan");
    let mut rig = calib::load(&calib_path).expect("calib");
    rig.set_image_size("image_2", 1242, 375).expect("image_2");
    let cam = rig.get("image_2").expect("image_2").clone();
    // Labels: every point road, so the road mask is filled as in a labelled run.
    let labels = vec![40u32; cloud.len()];
    let mut g = c.benchmark_group("project_frame");
    g.throughput(Throughput::Elements(cloud.len() as u64));
    for (name, occlusion) in [("occlusion_on", true), ("occlusion_off", false)] {
        let params = ProjectParams {
            occlusion,
            ..Default::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| project_frame(&cloud, Some(&labels), &cam, &params).unwrap())
        });
    }
    g.finish();

    // The outputs of one sample: road and points masks and the overlay as PNG (what a whole
    // `roadlabel project` run spends its time on), for the split projection vs encoding.
    let img_path = base.join("image_2/000001.png");
    if let Ok(img) = image::open(&img_path) {
        let img = img.to_rgb8();
        let params = ProjectParams::default();
        let masks = project_frame(&cloud, Some(&labels), &cam, &params).unwrap();
        let mut g = c.benchmark_group("encode_sample");
        g.sample_size(20);
        g.bench_function("road+points+overlay png", |b| {
            b.iter(|| {
                use projector::dataset::write::{overlay, png_gray, png_rgb};
                let a = png_gray(&masks.road).unwrap();
                let p = png_gray(&masks.points).unwrap();
                let o = png_rgb(&overlay(&img, &masks.road, &masks.points)).unwrap();
                a.len() + p.len() + o.len()
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
