//! Realism check: points per scan, points inside the camera image and the share of road
//! points, for simulated HDL-64E frames next to the real KITTI frames in `../shared/data`.
//! Prints a Markdown table.
//!
//! `cargo run --release -p simulate --example realism -- [FRAMES] [SEEDS]`

use autolabel::classes;
use simulate::{CameraModel, Scene, SceneParams};

fn in_image(cam: &calib::Camera, cloud: &autolabel::PointCloud) -> usize {
    (0..cloud.len())
        .filter(|&i| {
            let p = cloud.xyz(i).map(|v| v as f64);
            cam.project(p, 0.1).is_some_and(|q| {
                let (c, r) = q.pixel();
                cam.contains_pixel(c, r)
            })
        })
        .count()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(5);
    let seeds: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(3);
    let data = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data"));
    println!("| source | frames | points / scan | in image | road share (40) | road + marking (40, 60) |");
    println!("|---|---|---|---|---|---|");
    if data.is_dir() {
        // SemanticKITTI sequence 00: scans 000000-000005, labels 000000-000002, calib P2/Tr,
        // images 1241x376.
        let seq = data.join("semantickitti/sequences/00");
        let mut rig = calib::load(&seq.join("calib.txt"))?;
        rig.set_image_size("image_2", 1241, 376)?;
        let cam = rig.camera("image_2").ok_or("no image_2")?.clone();
        let (mut pts, mut img, mut road, mut roadm) = (vec![], vec![], vec![], vec![]);
        for i in 0..6 {
            let c = autolabel::io::kitti::read_bin(seq.join(format!("velodyne/{i:06}.bin")))?;
            pts.push(c.len() as f64);
            img.push(in_image(&cam, &c) as f64);
            let lp = seq.join(format!("labels/{i:06}.label"));
            if lp.is_file() {
                let l = autolabel::io::labels::read_labels(&lp)?;
                let n = |ids: &[u16]| {
                    l.iter()
                        .filter(|&&x| ids.contains(&classes::class_of(x)))
                        .count() as f64
                };
                road.push(n(&[classes::ROAD]) / l.len() as f64);
                roadm.push(n(&[classes::ROAD, classes::LANE_MARKING]) / l.len() as f64);
            }
        }
        println!(
            "| KITTI odometry seq 00 (real) | 6 (labels: 3) | {:.0} | {:.0} | {:.1}% | {:.1}% |",
            mean(&pts),
            mean(&img),
            100.0 * mean(&road),
            100.0 * mean(&roadm)
        );
        // KITTI object training 000000-000005: per-frame calib and image size.
        let obj = data.join("kitti-object/training");
        let (mut pts, mut img) = (vec![], vec![]);
        for i in 0..6 {
            let c = autolabel::io::kitti::read_bin(obj.join(format!("velodyne/{i:06}.bin")))?;
            let im = image::image_dimensions(obj.join(format!("image_2/{i:06}.png")))?;
            let mut rig = calib::load(&obj.join(format!("calib/{i:06}.txt")))?;
            rig.set_image_size("image_2", im.0, im.1)?;
            let cam = rig.camera("image_2").ok_or("no image_2")?;
            pts.push(c.len() as f64);
            img.push(in_image(cam, &c) as f64);
        }
        println!(
            "| KITTI object training (real) | 6 | {:.0} | {:.0} | - | - |",
            mean(&pts),
            mean(&img)
        );
    } else {
        eprintln!("skipped real data: {} not found", data.display());
    }
    for sensor in ["hdl-64e", "vlp-16"] {
        let (mut pts, mut img, mut road, mut roadm) = (vec![], vec![], vec![], vec![]);
        for seed in 0..seeds {
            let mut p = SceneParams {
                seed,
                frames: frames * 10,
                ..Default::default()
            };
            p.lidar.sensor = sensor.into();
            let scene = Scene::generate(&p)?;
            let cam = CameraModel::new(&scene.params.camera);
            for f in 0..frames {
                let s = simulate::lidar::scan(&scene, f * 10);
                let n = |ids: &[u16]| {
                    s.labels
                        .iter()
                        .filter(|&&x| ids.contains(&classes::class_of(x)))
                        .count() as f64
                };
                pts.push(s.cloud.len() as f64);
                img.push(in_image(&cam.camera, &s.cloud) as f64);
                road.push(n(&[classes::ROAD]) / s.labels.len() as f64);
                roadm.push(n(&[classes::ROAD, classes::LANE_MARKING]) / s.labels.len() as f64);
            }
        }
        println!(
            "| simulated {sensor}, 640x192 KITTI-scaled camera | {} ({seeds} seeds) | {:.0} | {:.0} | {:.1}% | {:.1}% |",
            pts.len(),
            mean(&pts),
            mean(&img),
            100.0 * mean(&road),
            100.0 * mean(&roadm)
        );
    }
    Ok(())
}
