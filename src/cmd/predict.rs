//! `roadlabel predict`: road masks for a folder of images with a trained model.

use anyhow::Result;
use std::path::PathBuf;
use trainer::eval::{self, Model};

/// Predict road probability and binary masks, and overlays, for a folder of images.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  roadlabel predict --model runs/r34/best.safetensors --images ds/images --out pred\n\n\
Writes OUT/prob/<name>.png (probability x 255), OUT/mask/<name>.png (255 = road) and\nOUT/overlay/<name>.png."
)]
pub struct Args {
    /// Checkpoint written by `roadlabel train` (best.safetensors or last.safetensors).
    #[arg(long)]
    pub model: PathBuf,
    /// Folder of images (png, jpg).
    #[arg(long)]
    pub images: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Probability at or above which a pixel is road.
    #[arg(long, default_value_t = 0.5)]
    pub threshold: f32,
    /// cpu or cuda:N.
    #[arg(long, default_value = "cpu")]
    pub device: String,
}

/// Run the subcommand.
pub fn run(a: Args) -> Result<()> {
    let device = eval::parse_device(&a.device)?;
    let model = Model::load(&a.model, &device)?;
    let images = eval::list_images(&a.images)?;
    if images.is_empty() {
        anyhow::bail!("{}: no png/jpg images", a.images.display());
    }
    let _lock = crate::fsutil::lock_folder(&a.out)?;
    let bar = crate::ui::progress(images.len() as u64, "predict");
    let mut road = 0.0;
    for img in &images {
        road += eval::predict_to_files(&model, img, &a.out, a.threshold)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!(
        "{} images -> {} (mean road fraction {:.3})",
        images.len(),
        a.out.display(),
        road / images.len() as f64
    );
    Ok(())
}
