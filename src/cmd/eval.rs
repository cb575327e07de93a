//! `roadlabel eval`: score a trained model on the frames of a dataset that have dense ground truth.

use anyhow::Result;
use std::path::PathBuf;
use trainer::data::Dataset;
use trainer::eval::{self, Model};

/// Score a model against the dense road masks (gt/) of a dataset: per-image-mean and pooled
/// IoU, precision, recall.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  roadlabel eval --model runs/r34/best.safetensors --data ds --json scores.json"
)]
pub struct Args {
    /// Checkpoint written by `roadlabel train`.
    #[arg(long)]
    pub model: PathBuf,
    /// Dataset folder with gt/.
    #[arg(long)]
    pub data: PathBuf,
    /// Also write the scores (and per-frame counts) as JSON here (`-`: standard output).
    #[arg(long)]
    pub json: Option<PathBuf>,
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
    let ds = Dataset::open(&a.data)?;
    let ev = eval::evaluate_dataset(&model, &ds, a.threshold)?;
    if ev.scores.images == 0 {
        anyhow::bail!(
            "{}: no frame has a gt/ mask to evaluate against",
            a.data.display()
        );
    }
    let s = &ev.scores;
    println!("frames        {}", s.images);
    println!("IoU (mean)    {:.4}", s.iou_mean);
    println!("IoU (pooled)  {:.4}", s.iou_pooled);
    println!("precision     {:.4}", s.precision);
    println!("recall        {:.4}", s.recall);
    if let Some(path) = &a.json {
        crate::fsutil::write_report(path, serde_json::to_string_pretty(&ev)?.as_bytes())?;
    }
    Ok(())
}
