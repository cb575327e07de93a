//! Time the lidar scan and the camera render of one frame on the calling thread (CPU time
//! matters on a shared machine: run with `time` too).
//!
//! `cargo run --release -p simulate --example timing -- [SENSOR] [WxH] [REPEATS]`

use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let mut p = simulate::SceneParams {
        frames: 50,
        ..Default::default()
    };
    if let Some(s) = args.get(1) {
        p.lidar.sensor = s.clone();
    }
    if let Some(wh) = args.get(2) {
        let (w, h) = wh.split_once('x').ok_or("image size must be WxH")?;
        p.camera.width = w.parse()?;
        p.camera.height = h.parse()?;
    }
    let reps: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(3);
    let t = Instant::now();
    let scene = simulate::Scene::generate(&p)?;
    println!(
        "scene: {:.3} s, {} objects",
        t.elapsed().as_secs_f64(),
        scene.objects.items.len()
    );
    let cam = simulate::CameraModel::new(&scene.params.camera);
    let (mut tl, mut tr) = (0.0, 0.0);
    for i in 0..reps {
        let t = Instant::now();
        let s = simulate::lidar::scan(&scene, i * 10);
        tl += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let r = simulate::render::render(&scene, &cam, i * 10);
        tr += t.elapsed().as_secs_f64();
        std::hint::black_box((s, r));
    }
    println!(
        "lidar scan {:.3} s, render {:.3} s per frame (wall, one thread)",
        tl / reps as f64,
        tr / reps as f64
    );
    Ok(())
}
