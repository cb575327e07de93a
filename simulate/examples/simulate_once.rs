//! Simulate a short drive and print per-frame counts and timing.
//!
//! `cargo run --release -p simulate --example simulate_once -- OUT FRAMES [SENSOR] [WxH]`

use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).map(String::as_str).unwrap_or("/tmp/sim_once");
    let frames: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(4);
    let mut p = simulate::SceneParams {
        frames,
        ..Default::default()
    };
    if let Some(s) = args.get(3) {
        p.lidar.sensor = s.clone();
    }
    if let Some(wh) = args.get(4) {
        let (w, h) = wh.split_once('x').ok_or("image size must be WxH")?;
        p.camera.width = w.parse()?;
        p.camera.height = h.parse()?;
    }
    let t0 = Instant::now();
    let stats = simulate::write_sequence(&p, out.as_ref(), &|| {})?;
    let dt = t0.elapsed().as_secs_f64();
    for s in &stats {
        println!("{s:?}");
    }
    println!(
        "{frames} frames in {dt:.2} s: {:.2} frames/s on {} threads",
        frames as f64 / dt,
        rayon::current_num_threads()
    );
    Ok(())
}
