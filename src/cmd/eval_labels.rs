//! `roadlabel eval-labels --pred DIR --gt DIR`: score predicted labels against ground truth.

use anyhow::{Context, Result};
use autolabel::io;
use autolabel::label::eval::Prf;
use autolabel::label::Scores;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Score predicted .label files against SemanticKITTI ground truth: ground (gt 40 44 48 49 60
/// 72; 70, 0, 1 not scored; predicted 40 or 49) and road (gt 40 60; 44, 0, 1 not scored; predicted 40).
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel eval-labels --pred out/seq00 --gt ../shared/data/semantickitti/sequences/00\n  \
roadlabel eval-labels --pred out/seq00/labels --gt gt/labels --json scores.json"
)]
pub struct Args {
    /// Folder of predicted .label files (or a `roadlabel label` output folder holding `labels/`).
    #[arg(long)]
    pub pred: PathBuf,
    /// Folder of ground-truth .label files (or a sequence folder holding `labels/`).
    #[arg(long)]
    pub gt: PathBuf,
    /// Also write the scores as JSON to this file (`-`: standard output).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

fn label_dir(p: &Path) -> PathBuf {
    if p.join("labels").is_dir() {
        p.join("labels")
    } else {
        p.to_path_buf()
    }
}

fn prf_json(p: &Prf) -> serde_json::Value {
    json!({"precision": p.precision, "recall": p.recall, "f1": p.f1, "iou": p.iou})
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let (pd, gd) = (label_dir(&args.pred), label_dir(&args.gt));
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&pd)
        .with_context(|| format!("listing {}", pd.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "label"))
        .collect();
    frames.sort();
    let mut pooled = Scores::default();
    let mut per = Vec::new();
    let mut missing = Vec::new();
    let mut failed = Vec::new();
    println!(
        "{:<12} {:>7} {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7} {:>7}",
        "frame", "gP", "gR", "gF1", "gIoU", "rP", "rR", "rF1", "rIoU"
    );
    for f in &frames {
        let name = f
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let g = gd.join(&name);
        if !g.is_file() {
            missing.push(name);
            continue;
        }
        let s = match score_frame(f, &g) {
            Ok(s) => s,
            Err(e) => {
                crate::ui::print_error(&e);
                failed.push(name);
                continue;
            }
        };
        let (a, b) = (s.ground.prf(), s.road.prf());
        let stem = name.trim_end_matches(".label").to_string();
        println!(
            "{:<12} {:>7.2} {:>7.2} {:>7.2} {:>7.2} | {:>7.2} {:>7.2} {:>7.2} {:>7.2}",
            stem, a.precision, a.recall, a.f1, a.iou, b.precision, b.recall, b.f1, b.iou
        );
        per.push(json!({"frame": stem, "ground": prf_json(&a), "road": prf_json(&b)}));
        pooled.merge(&s);
    }
    if per.is_empty() {
        anyhow::bail!(
            "no predicted frame in {} has ground truth in {} that could be scored",
            pd.display(),
            gd.display()
        );
    }
    let (a, b) = (pooled.ground.prf(), pooled.road.prf());
    println!(
        "{:<12} {:>7.2} {:>7.2} {:>7.2} {:>7.2} | {:>7.2} {:>7.2} {:>7.2} {:>7.2}",
        "pooled", a.precision, a.recall, a.f1, a.iou, b.precision, b.recall, b.f1, b.iou
    );
    if !missing.is_empty() {
        eprintln!(
            "note: {} predicted frames have no ground truth: {}",
            missing.len(),
            missing.join(", ")
        );
    }
    if let Some(j) = &args.json {
        let v = json!({"frames": per, "pooled": {"ground": prf_json(&a), "road": prf_json(&b),
            "ground_confusion": pooled.ground, "road_confusion": pooled.road}, "units": "percent"});
        crate::fsutil::write_report(j, serde_json::to_string_pretty(&v)?.as_bytes())?;
    }
    if failed.is_empty() {
        Ok(())
    } else {
        anyhow::bail!(
            "{} frames could not be scored (left out of the pooled scores): {}",
            failed.len(),
            failed.join(", ")
        )
    }
}

/// Scores of one predicted frame against its ground truth.
fn score_frame(pred: &Path, gt: &Path) -> Result<Scores> {
    let p: Vec<u16> = io::labels::read_labels(pred)?
        .iter()
        .map(|&l| autolabel::classes::class_of(l))
        .collect();
    let truth = io::labels::read_labels(gt)?;
    Scores::score(&p, &truth).with_context(|| format!("{} vs {}", pred.display(), gt.display()))
}
