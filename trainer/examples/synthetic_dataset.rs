//! Writes the tiny synthetic dataset of `trainer::synthetic` (64x32 images, projector layout)
//! for trying `roadlabel train` in seconds:
//! `cargo run -p trainer --example synthetic_dataset -- DIR [FRAMES] [SEED]`.

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let Some(dir) = args.get(1) else {
        eprintln!("usage: synthetic_dataset DIR [FRAMES=24] [SEED=0]");
        std::process::exit(2);
    };
    let frames = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(24);
    let seed = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0);
    trainer::synthetic::write_dataset(std::path::Path::new(dir), frames, seed)?;
    println!("{frames} frames written to {dir}");
    Ok(())
}
