//! `roadlabel label INPUT --out DIR`: label lidar scans as road / other ground / not ground.

use crate::cmd::drive_args::DriveArgs;
use anyhow::{Context, Result};
use autolabel::label::{presets, LabelParams, Labeller};
use pipeline::LabelOptions;
pub use pipeline::{frame_names, write_summary, DriveRun, Summary};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Label lidar scans: road (40), other ground (49), not ground (99), unknown (0).
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel label ../shared/data/semantickitti/sequences/00 --out out/seq00\n  \
roadlabel label scan.bin --out out/one --sensor vlp-16 --ply\n  \
roadlabel label velodyne/ --out out/tuned --config tuned.toml --force\n  \
roadlabel label sim/sequences/00 --out out/acc --accumulate 2   (neighbouring scans, by the poses)\n\n\
Writes DIR/labels/<frame>.label, DIR/stats/<frame>.json, DIR/ply/<frame>.ply (--ply),\n\
DIR/summary.json and the effective DIR/config.toml. A rerun skips frames already done."
)]
pub struct Args {
    /// A scan file (.bin, .pcd.bin, .ply, .pcd, .las, .laz), a ROS 2 bag (.mcap) or a drive
    /// folder of any layout: a `velodyne/` folder, a SemanticKITTI sequence (holding
    /// `velodyne/`), any folder of scans, a KITTI raw drive, KITTI-360, nuScenes (see --layout).
    #[arg(required_unless_present_any = ["print_config", "drives"], conflicts_with = "drives")]
    pub input: Option<PathBuf>,
    /// A work list instead of INPUT: a file of drive folders (or scan folders, bags), one a line
    /// (`#` comments; relative to the file's folder). Each drive's outputs go to DIR/<key>/, the
    /// key being the shortest run of the path's last folder names that tells the drives apart.
    #[arg(long)]
    pub drives: Option<PathBuf>,
    /// Label only shard K of N (0-based) of the work list: one contiguous run of its frames.
    /// The shard writes its frames and DIR/shards/K-of-N.json; `roadlabel merge DIR` writes
    /// summary.json and config.toml once every shard has reported.
    #[arg(long, value_parser = super::shard::shard_spec)]
    pub shard: Option<shards::ShardSpec>,
    #[command(flatten)]
    pub read: DriveArgs,
    /// Output folder.
    #[arg(long, required_unless_present = "print_config")]
    pub out: Option<PathBuf>,
    /// Sensor preset: hdl-64e (default), vlp-16, vlp-32c, os1-64, os1-128, rs-helios-32,
    /// pandar64, hdl-32e.
    #[arg(long, default_value = "hdl-64e", value_parser = super::sensor_name)]
    pub sensor: String,
    /// TOML file overriding the preset's params (only the fields it names).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Always level each scan with the mount estimated from it (by default the estimate only
    /// replaces the preset's mount where they disagree beyond mount.max_height_diff_m /
    /// max_tilt_diff_deg, with a warning).
    #[arg(long)]
    pub estimate_mount: bool,
    /// Also write coloured PLY files.
    #[arg(long)]
    pub ply: bool,
    /// Redo frames already done.
    #[arg(long)]
    pub force: bool,
    /// Print the effective params (preset, then --config) as TOML and exit: a starting point
    /// for a config file.
    #[arg(long)]
    pub print_config: bool,
    /// Label only the first N frames (in name order; of each drive with --drives).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Label each frame N times and record the median time in its stats (for benchmarks:
    /// the later runs are warm, as a long-running labeller is).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub repeat: u32,
    /// Output layout: `semantickitti` also writes DIR/sequences/XX/predictions/<frame>.label
    /// for semantic-kitti-api's evaluate_semantics.py (XX: the input's folder under
    /// `sequences/`, else --sequence).
    #[arg(long, value_enum, default_value_t = super::out_layout::OutLayout::Roadlabel)]
    pub out_layout: super::out_layout::OutLayout,
    /// The sequence XX of --out-layout semantickitti when INPUT is not under `sequences/`.
    #[arg(long)]
    pub sequence: Option<String>,
    /// Label each scan with the help of the K scans before and after it, brought into its
    /// frame with the drive's poses (KITTI: `poses.txt` and `calib.txt` of the sequence
    /// folder; KITTI-360: `data_poses`); sets accumulate.scans. A drive without poses is
    /// labelled scan by scan, with a note.
    #[arg(long, value_name = "K")]
    pub accumulate: Option<usize>,
}

/// The effective params: preset, then the config file, then flags; validated once.
pub fn load_params(sensor: &str, config: Option<&Path>) -> Result<LabelParams> {
    let mut p = presets::preset(sensor)?;
    if let Some(c) = config {
        let text = std::fs::read_to_string(c)
            .with_context(|| format!("reading config {}", c.display()))?;
        p = p.overridden_by(&text, &c.display().to_string())?;
    }
    p.validate()?;
    Ok(p)
}

/// Frame name of a scan file: its name without the scan extension.
pub fn frame_name(path: &Path) -> String {
    drives::frame_name(path)
}

/// The scan files of INPUT (a file, `velodyne/`, or a folder of scans), sorted by name.
pub fn list_scans(input: &Path) -> Result<Vec<PathBuf>> {
    Ok(drives::kitti::list_scans(input)?)
}

/// The shard part of `label`'s report (`shards/K-of-N.json`): what `roadlabel merge` needs to
/// write the folders' `summary.json` and `config.toml` as one run would have.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelShard {
    /// The sensor preset.
    pub sensor: String,
    /// The effective params (what `config.toml` holds).
    pub config: String,
    /// `--limit`: frames per drive.
    pub limit: Option<usize>,
    /// Per drive of the work list: labelling time of each frame labelled now, milliseconds.
    pub ms: Vec<Vec<f64>>,
    /// Per drive: frames already done.
    pub skipped: Vec<usize>,
    /// How the drives were read (`--layout`, the bag's topics); absent in older reports.
    #[serde(default)]
    pub read: super::drive_args::ReadFlags,
}

/// `params` labelling each scan with its `k` neighbouring scans on either side (`--accumulate
/// K`), checked: a K out of range is a usage error (exit 2) before anything is written.
pub fn set_accumulate(params: &mut autolabel::label::LabelParams, k: usize) -> Result<()> {
    params.accumulate.scans = k;
    params.validate()?;
    Ok(())
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let mut params = load_params(&args.sensor, args.config.as_deref())?;
    if args.estimate_mount {
        params.mount.estimate = true;
    }
    if let Some(k) = args.accumulate {
        if args.repeat > 1 && k > 0 {
            return Err(super::usage::usage(
                "--repeat times scan-by-scan labelling; it cannot be combined with --accumulate",
            ));
        }
        set_accumulate(&mut params, k)?;
    }
    if args.print_config {
        print!("{}", params.to_toml_string());
        return Ok(());
    }
    // clap requires INPUT or --drives, and --out, unless --print-config.
    let Some(out) = args.out.clone() else {
        anyhow::bail!("give INPUT and --out DIR");
    };
    let lab = Labeller::new(params.clone())?;
    // Shards of one job write the folder together; a whole run keeps every other run out
    // and removes the temporary files a killed run left.
    let _lock = match args.shard {
        Some(_) => crate::fsutil::lock_folder_shared(&out)?,
        None => crate::fsutil::lock_folder(&out)?,
    };
    crate::ui::watch_interrupts()?;
    let work = super::shard::work_list(args.input.as_deref(), args.drives.as_deref())?;
    // The evaluator's layout is checked for every drive before any labelling.
    let sequences = work
        .drives
        .iter()
        .map(|d| {
            super::out_layout::predictions_sequence(
                args.out_layout,
                args.sequence.as_deref(),
                &d.path,
            )
        })
        .collect::<Result<Vec<Option<String>>>>()?;
    let opened = work
        .drives
        .iter()
        .map(|d| args.read.open(&d.path, None))
        .collect::<Result<Vec<_>>>()?;
    let names: Vec<Vec<String>> = opened
        .iter()
        .map(|d| frame_names(d.as_ref(), args.limit))
        .collect();
    let counts: Vec<usize> = names.iter().map(Vec::len).collect();
    let spec = args.shard.unwrap_or(shards::ShardSpec::WHOLE);
    let shares = shards::report::shares(&work, &counts, spec);
    let t0 = Instant::now();
    let mut runs = Vec::with_capacity(work.drives.len());
    let each = work.drives.iter().zip(&opened).zip(&names);
    for (((d, drive), names), (share, seq)) in each.zip(shares.iter().zip(&sequences)) {
        let t = Instant::now();
        if args.shard.is_none() {
            crate::fsutil::sweep_stale(&d.out_dir(&out), &["labels", "stats", "ply"])?;
        }
        let range = share.start..share.end;
        let r = label_drive(&lab, &args, &d.out_dir(&out), drive.as_ref(), range.clone())?;
        if let Some(seq) = seq {
            let part = &names[range];
            let (dir, n) = super::out_layout::write_predictions(&d.out_dir(&out), seq, part)?;
            println!("{n} prediction files in {}", dir.display());
        }
        if args.shard.is_none() {
            let s = Summary {
                input: &d.path.display().to_string(),
                sensor: &args.sensor,
                frames: names,
                wall_s: t.elapsed().as_secs_f64(),
                threads: rayon::current_num_threads(),
                sequence: drive.frames_in_sequence(),
            };
            println!(
                "{}",
                write_summary(&d.out_dir(&out), &s, &r, &params.checks)?.line
            );
        }
        runs.push(r);
    }
    let failed: Vec<(String, String)> = runs.iter().flat_map(|r| r.failed.clone()).collect();
    let tried: usize = runs.iter().map(|r| r.tried).sum();
    let not_started: usize = runs.iter().map(|r| r.not_started).sum();
    if let Some(spec) = args.shard {
        let run = super::shard::ShardRun {
            spec,
            done: runs.iter().map(|r| r.labelled_ms.len()).sum(),
            skipped: runs.iter().map(|r| r.skipped).sum(),
            failed: work
                .drives
                .iter()
                .zip(&runs)
                .flat_map(|(d, r)| {
                    r.failed.iter().map(|(f, e)| shards::FailedItem {
                        drive: d.key.clone(),
                        frame: f.clone(),
                        error: e.clone(),
                    })
                })
                .collect(),
            drives: shares,
            wall_s: t0.elapsed().as_secs_f64(),
        };
        let (done, skipped, nfail) = (run.done, run.skipped, run.failed.len());
        let payload = LabelShard {
            sensor: args.sensor.clone(),
            config: params.to_toml_string(),
            limit: args.limit,
            ms: runs.iter().map(|r| r.labelled_ms.clone()).collect(),
            skipped: runs.iter().map(|r| r.skipped).collect(),
            read: (&args.read).into(),
        };
        let path = super::shard::write_report(&out, "label", run, payload)?;
        println!(
            "{}",
            super::shard::report_line(spec, done, skipped, nfail, &path)
        );
    }
    if not_started > 0 {
        return Err(crate::ui::Interrupted { left: not_started }.into());
    }
    if failed.is_empty() {
        Ok(())
    } else {
        let names: Vec<&str> = failed.iter().map(|f| f.0.as_str()).collect();
        anyhow::bail!(
            "{} of {} frames failed: {}",
            failed.len(),
            tried,
            names.join(", ")
        )
    }
}

/// Labels the frames `range` of `drive` into `out` with a progress bar (a shard writes no
/// `config.toml`: `roadlabel merge` does, once every shard has reported).
fn label_drive(
    lab: &Labeller,
    args: &Args,
    out: &Path,
    drive: &dyn drives::Drive,
    range: std::ops::Range<usize>,
) -> Result<DriveRun> {
    let opts = LabelOptions {
        ply: if args.ply { usize::MAX } else { 0 },
        force: args.force,
        repeat: args.repeat,
        write_config: args.shard.is_none(),
    };
    let progress = crate::ui::BarProgress::new(range.len() as u64, "label");
    let run = pipeline::label_drive(lab, drive, out, range, &opts, &progress)?;
    progress.finish();
    Ok(run)
}
