//! `roadlabel project`: labelled scans into camera training data (road / points masks).

use crate::cmd::drive_args::DriveArgs;
use anyhow::{Context, Result};
use projector::dataset::{build_dataset_from, DatasetOptions, FrameOutcome};
use projector::ProjectParams;
use std::path::PathBuf;

/// Project labelled lidar scans into the camera images: road and all-points masks per frame.
#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
roadlabel project --drive ../shared/data/kitti-object/training --calib ../shared/data/kitti-object/training/calib --out ds\n  \
roadlabel project --drive sim/sequences/00 --labels sim/sequences/00/labels --calib sim/sequences/00/calib.txt --out ds --format evocargo\n  \
roadlabel project --drive seq/00 --labels labelled/labels --calib seq/00/calib.txt --cameras image_2,image_3 --out ds")]
pub struct Args {
    /// Drive folder (or bag) of any layout: KITTI (velodyne/, image_2/, image_3/; SemanticKITTI
    /// sequences and simulated drives as they are; gt_road/ or gt_image_2/ dense masks when
    /// present), KITTI raw, KITTI-360, nuScenes, a ROS 2 bag (see --layout).
    #[arg(long)]
    pub drive: PathBuf,
    #[command(flatten)]
    pub read: DriveArgs,
    /// Folder of <frame>.label files (the labeller's output or ground truth). Without it every
    /// point goes to the points mask and none is road.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Calibration file for the drive, or a folder of per-frame <frame>.txt files (KITTI
    /// object / road). Default: the drive's own (KITTI: <drive>/calib.txt, else <drive>/calib/).
    #[arg(long)]
    pub calib: Option<PathBuf>,
    /// Comma-separated camera names (default: every calibrated camera with an image folder).
    #[arg(long, value_delimiter = ',')]
    pub cameras: Option<Vec<String>>,
    /// Output dataset folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Projection parameters (TOML, any subset of the fields of ProjectParams).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Turn the occlusion filter off.
    #[arg(long)]
    pub no_occlusion: bool,
    /// Occlusion z-buffer neighbourhood radius, pixels (overrides the config).
    #[arg(long)]
    pub occlusion_radius: Option<u32>,
    /// Occlusion depth-ratio threshold (overrides the config).
    #[arg(long)]
    pub occlusion_ratio: Option<f64>,
    /// Dilate points to disks of this radius, pixels (overrides the config).
    #[arg(long)]
    pub dilate: Option<u32>,
    /// Also write the paper's PyTorch layout (`evocargo`).
    #[arg(long, value_parser = ["evocargo"])]
    pub format: Option<String>,
    /// Every N-th frame (sorted by name) is `val` in the manifest and the evocargo layout (0 = none).
    #[arg(long, default_value_t = 5)]
    pub val_every: usize,
    /// Redo frames whose outputs already exist.
    #[arg(long)]
    pub force: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let mut params = match &args.config {
        Some(p) => {
            let s =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            ProjectParams::from_toml_str(&s).with_context(|| format!("in {}", p.display()))?
        }
        None => ProjectParams::default(),
    };
    if args.no_occlusion {
        params.occlusion = false;
    }
    if let Some(r) = args.occlusion_radius {
        params.occlusion_radius_px = r;
    }
    if let Some(r) = args.occlusion_ratio {
        params.occlusion_depth_ratio = r;
    }
    if let Some(r) = args.dilate {
        params.dilate_radius_px = r;
    }
    params.validate()?;
    let drive = args.read.open(&args.drive, args.calib.as_deref())?;
    let calib = args.calib.clone().unwrap_or_else(|| drive.calib_path(0));
    let opts = DatasetOptions {
        drive: args.drive.clone(),
        labels: args.labels,
        calib,
        cameras: args.cameras,
        out: args.out.clone(),
        params,
        evocargo: args.format.is_some(),
        val_every: args.val_every,
        force: args.force,
    };
    let n = drive.frames().len();
    let pb = crate::ui::progress(n as u64, "project");
    let on_frame = |frame: &str, o: &FrameOutcome| {
        if let FrameOutcome::Failed(e) = o {
            pb.suspend(|| eprintln!("error: {e}"));
        } else {
            pb.set_message(frame.to_string());
        }
        pb.inc(1);
    };
    let summary = build_dataset_from(drive.as_ref(), &opts, &on_frame)?;
    pb.finish_and_clear();
    let t = &summary.manifest.totals;
    println!(
        "{} frames projected, {} skipped (outputs existed), {} failed; {} samples into {} ({})",
        summary.done,
        summary.skipped,
        summary.failed.len(),
        summary.manifest.samples.len(),
        args.out.display(),
        summary.manifest.cameras.join(", ")
    );
    println!(
        "points: {} in image, {} occluded, {} unknown skipped, {} kept ({} road); pixels: {} road, {} points",
        t.in_image, t.occluded, t.unknown_skipped, t.kept, t.road_points, t.road_pixels, t.point_pixels
    );
    let sec = &summary.seconds;
    println!(
        "time summed over threads: read {:.2} s, project {:.3} s, encode+write {:.2} s",
        sec.read, sec.project, sec.write
    );
    if let Some((on, all)) = summary.manifest.gt_agreement {
        println!(
            "dense ground truth: {on} of {all} kept road points on gt road ({:.2}%)",
            100.0 * on as f64 / all.max(1) as f64
        );
    }
    let warnings = projector::dataset::sanity::warnings(&summary.manifest.samples);
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    if !warnings.is_empty() {
        eprintln!(
            "{} of {} samples look useless (warnings above); the labels are projected but the calibration or image size is probably wrong",
            warnings.len(),
            summary.manifest.samples.len()
        );
    }
    if !summary.failed.is_empty() {
        anyhow::bail!(
            "{} of {} frames failed (listed above and in {}/manifest.json)",
            summary.failed.len(),
            n,
            args.out.display()
        );
    }
    Ok(())
}
