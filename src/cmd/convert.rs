//! `roadlabel convert IN OUT [--labels FILE]`: between scan formats, coloured PLY with labels.

use anyhow::{Context, Result};
use autolabel::io::{self, NonFinite, ReadOptions};
use std::path::PathBuf;

/// Convert a scan between KITTI .bin, nuScenes .pcd.bin, PLY and PCD (chosen by extension).
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel convert tests/data/seq/velodyne/000000.bin scan.ply \
--labels tests/data/seq/labels/000000.label\n  roadlabel convert cloud.pcd cloud.bin"
)]
pub struct Args {
    /// Input scan (.bin, .pcd.bin, .ply, .pcd).
    pub input: PathBuf,
    /// Output scan; its extension picks the format (.bin, .pcd.bin, .ply, .pcd).
    pub output: PathBuf,
    /// SemanticKITTI .label file for the input (one entry per point); a PLY output is then
    /// coloured by class. KITTI .bin outputs cannot hold labels.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// What to do with points whose coordinates are NaN or infinite: keep, drop or reject.
    #[arg(long, default_value = "keep", value_parser = ["keep", "drop", "reject"])]
    pub non_finite: String,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let policy = match args.non_finite.as_str() {
        "drop" => NonFinite::Drop,
        "reject" => NonFinite::Reject,
        _ => NonFinite::Keep,
    };
    // Labels embedded in the input (PLY/PCD `label`) unless a .label file is given.
    let (cloud, embedded, _) = io::read_labelled_with(
        &args.input,
        &ReadOptions {
            non_finite: NonFinite::Keep,
        },
    )?;
    let labels = match &args.labels {
        Some(l) => Some(io::labels::read_labels_for(l, &args.input, cloud.len())?),
        None => embedded,
    };
    let (cloud, labels, report) = io::apply_non_finite(&args.input, cloud, labels, policy)?;
    io::write_cloud(&args.output, &cloud, labels.as_deref()).with_context(|| {
        format!(
            "converting {} to {}",
            args.input.display(),
            args.output.display()
        )
    })?;
    println!(
        "{} -> {}: {} points{}{}",
        args.input.display(),
        args.output.display(),
        cloud.len(),
        if labels.is_some() {
            ", with labels"
        } else {
            ""
        },
        if report.non_finite > 0 {
            format!(
                ", {} non-finite ({} dropped)",
                report.non_finite, report.dropped
            )
        } else {
            String::new()
        }
    );
    Ok(())
}
