//! `roadlabel project`: labelled scans into camera training data (road / points masks).

use crate::cmd::drive_args::DriveArgs;
use anyhow::{Context, Result};
use projector::dataset::{build_dataset_from, build_frames_from, DatasetOptions, FrameOutcome};
use projector::ProjectParams;
use shards::DriveEntry;
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    #[arg(long, required_unless_present = "drives", conflicts_with = "drives")]
    pub drive: Option<PathBuf>,
    /// A work list instead of --drive: a file of drive folders, one a line (`#` comments;
    /// relative to the file's folder). Drive <key>'s dataset goes to DATASET/<key>/ and its
    /// labels are read from LABELS/<key>/labels (the output of `label --drives`).
    #[arg(long)]
    pub drives: Option<PathBuf>,
    /// Project only shard K of N (0-based) of the work list: one contiguous run of its frames.
    /// The shard writes its samples and DATASET/shards/K-of-N.json; `roadlabel merge DATASET`
    /// writes manifest.json once every shard has reported.
    #[arg(long, value_parser = super::shard::shard_spec)]
    pub shard: Option<shards::ShardSpec>,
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
    /// Occlusion z-buffer neighbourhood radius, pixels (overrides the config; default 3).
    #[arg(long)]
    pub occlusion_radius: Option<u32>,
    /// Occlusion depth-ratio threshold (overrides the config; default 0.1).
    #[arg(long)]
    pub occlusion_ratio: Option<f64>,
    /// Dilate points to disks of this radius, pixels (overrides the config; default 0).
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
    /// Project each scan with the labelled ground (road, sidewalk, terrain, ...) of its K
    /// neighbouring scans on either side, brought into its frame by the drive's poses: denser
    /// far road in every image (the labels of `label --accumulate K` suit best). Needs
    /// --labels; a drive without poses is projected scan by scan, with a note.
    #[arg(long, requires = "labels")]
    pub accumulate: Option<usize>,
    /// With --accumulate: neighbours' points nearer than this to the scan's sensor are left
    /// out (the scan alone is dense there), metres; default the labeller's 15.
    #[arg(long, requires = "accumulate")]
    pub accumulate_min_range: Option<f32>,
}

/// The shard part of `project`'s report (`shards/K-of-N.json`): per drive of the work list, the
/// manifest of this shard's frames, which `roadlabel merge` joins into each `manifest.json`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectShard {
    /// Per drive: the manifest of the shard's frames.
    pub manifests: Vec<projector::dataset::Manifest>,
    /// How the drives were read (`--layout`, the bag's topics); absent in older reports.
    #[serde(default)]
    pub read: super::drive_args::ReadFlags,
    /// `--calib`, the calibration the drives were opened with (`None`: each drive's own).
    #[serde(default)]
    pub calib: Option<std::path::PathBuf>,
}

fn load_params(args: &Args) -> Result<ProjectParams> {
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
    Ok(params)
}

/// The options of one drive of the work list: its labels (`--labels DIR`, with `--drives`
/// `DIR/<key>/labels`), its calibration (`--calib`, else the drive's own), its output folder.
fn drive_options(
    args: &Args,
    d: &DriveEntry,
    drive: &dyn drives::Drive,
    params: &ProjectParams,
) -> Result<DatasetOptions> {
    let calib = args.calib.clone().unwrap_or_else(|| drive.calib_path(0));
    let labels = match (&args.labels, args.drives.is_some()) {
        (Some(l), true) => Some(d.out_dir(l).join("labels")),
        (l, _) => l.clone(),
    };
    let min_range = args
        .accumulate_min_range
        .unwrap_or(autolabel::accumulate::AccumulateParams::default().min_range_m);
    if !(min_range.is_finite() && min_range >= 0.0) {
        return Err(super::usage::usage(format!(
            "--accumulate-min-range {min_range}: must be a finite number of metres >= 0"
        )));
    }
    let neighbours =
        crate::chain::projection_neighbours(drive, args.accumulate.unwrap_or(0), min_range)?;
    Ok(DatasetOptions {
        drive: d.path.clone(),
        labels,
        calib,
        cameras: args.cameras.clone(),
        out: d.out_dir(&args.out),
        params: params.clone(),
        evocargo: args.format.is_some(),
        val_every: args.val_every,
        force: args.force,
        neighbours,
    })
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let params = load_params(&args)?;
    let work = super::shard::work_list(args.drive.as_deref(), args.drives.as_deref())?;
    let opened = work
        .drives
        .iter()
        .map(|d| args.read.open(&d.path, args.calib.as_deref()))
        .collect::<Result<Vec<_>>>()?;
    let counts: Vec<usize> = opened.iter().map(|d| d.frames().len()).collect();
    let spec = args.shard.unwrap_or(shards::ShardSpec::WHOLE);
    let shares = shards::report::shares(&work, &counts, spec);
    // Shards of one job write the folder together; a whole run keeps every other run out
    // and removes the temporary files a killed run left.
    let _lock = match args.shard {
        Some(_) => crate::fsutil::lock_folder_shared(&args.out)?,
        None => crate::fsutil::lock_folder(&args.out)?,
    };
    crate::ui::watch_interrupts()?;
    let t0 = Instant::now();
    let (mut manifests, mut failed, mut done, mut skipped) = (vec![], vec![], 0, 0);
    let mut interrupted = 0;
    for ((d, share), drive) in work.drives.iter().zip(&shares).zip(&opened) {
        let opts = drive_options(&args, d, drive.as_ref(), &params)?;
        if args.shard.is_none() {
            let dirs = projector::dataset::output_dirs();
            let dirs: Vec<&str> = dirs.iter().map(String::as_str).collect();
            crate::fsutil::sweep_stale(&opts.out, &dirs)?;
        }
        let pb = crate::ui::progress((share.end - share.start) as u64, "project");
        let on_frame = |frame: &str, o: &FrameOutcome| {
            if let FrameOutcome::Failed(e) = o {
                pb.suspend(|| eprintln!("error: {e}"));
            } else {
                pb.set_message(frame.to_string());
            }
            pb.inc(1);
        };
        let summary = if args.shard.is_some() {
            build_frames_from(
                drive.as_ref(),
                &opts,
                Some(share.start..share.end),
                &on_frame,
            )?
        } else {
            build_dataset_from(drive.as_ref(), &opts, &on_frame)?
        };
        pb.finish_and_clear();
        report(&summary, &opts.out);
        done += summary.done;
        skipped += summary.skipped;
        interrupted += summary.interrupted;
        failed.extend(summary.manifest.failed.iter().map(|f| shards::FailedItem {
            drive: d.key.clone(),
            frame: f.frame.clone(),
            error: f.error.clone(),
        }));
        manifests.push(summary.manifest);
    }
    let stopped = || -> anyhow::Error { crate::ui::Interrupted { left: interrupted }.into() };
    if interrupted > 0 && args.shard.is_none() {
        return Err(stopped());
    }
    if let Some(spec) = args.shard {
        let nfail = failed.len();
        let run = super::shard::ShardRun {
            spec,
            drives: shares,
            done,
            skipped,
            failed,
            wall_s: t0.elapsed().as_secs_f64(),
        };
        let payload = ProjectShard {
            manifests,
            read: (&args.read).into(),
            calib: args.calib.clone(),
        };
        let path = super::shard::write_report(&args.out, "project", run, payload)?;
        println!(
            "{}",
            super::shard::report_line(spec, done, skipped, nfail, &path)
        );
        if interrupted > 0 {
            return Err(stopped());
        }
        if nfail > 0 {
            anyhow::bail!(
                "{nfail} frames failed (listed above and in {})",
                path.display()
            );
        }
    } else if !failed.is_empty() {
        anyhow::bail!(
            "{} of {} frames failed (listed above and in the manifest.json of {})",
            failed.len(),
            counts.iter().sum::<usize>(),
            args.out.display()
        );
    }
    Ok(())
}

/// Prints what projecting one drive (or a shard's part of it) did.
fn report(summary: &projector::dataset::DatasetSummary, out: &Path) {
    let t = &summary.manifest.totals;
    println!(
        "{} frames projected, {} skipped (outputs existed), {} failed; {} samples into {} ({})",
        summary.done,
        summary.skipped,
        summary.failed.len(),
        summary.manifest.samples.len(),
        out.display(),
        summary.manifest.cameras.join(", ")
    );
    println!(
        "points: {} in image, {} occluded, {} unknown skipped, {} kept ({} road); pixels: {} road, {} points",
        t.in_image, t.occluded, t.unknown_skipped, t.kept, t.road_points, t.road_pixels, t.point_pixels
    );
    if t.neighbour_points > 0 || t.neighbours_missing > 0 {
        println!(
            "neighbouring scans: {} ground points projected with their scans ({} neighbours left out: no scan, labels or pose)",
            t.neighbour_points, t.neighbours_missing
        );
    }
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
    if summary.done > 0 && summary.manifest.samples.is_empty() {
        eprintln!(
            "warning: {} frames projected but no sample written into {}: no frame has an image of the cameras ({}); for a bag, no image within --max-stamp-gap of a scan",
            summary.done,
            out.display(),
            summary.manifest.cameras.join(", ")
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
}
