//! `roadlabel label INPUT --out DIR`: label lidar scans as road / other ground / not ground.

use crate::cmd::drive_args::DriveArgs;
use crate::fsutil::write_atomic;
use anyhow::{Context, Result};
use autolabel::io;
use autolabel::label::params::CheckParams;
use autolabel::label::{checks, presets, LabelParams, LabelResult, Labeller, Mount};
use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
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

fn label_one(
    lab: &Labeller,
    drive: &dyn drives::Drive,
    i: usize,
    out: &Path,
    ply: bool,
    repeat: u32,
) -> Result<LabelResult> {
    let frame = &drive.frames()[i];
    let scan = &frame.scan;
    let cloud = drive.read_scan(i)?;
    if cloud.is_empty() {
        anyhow::bail!("{scan}: the scan holds no points");
    }
    let mut r = lab
        .label(&cloud)
        .with_context(|| format!("labelling {scan}"))?;
    if repeat > 1 {
        let mut ms = vec![r.stats.ms_total];
        for _ in 1..repeat {
            ms.push(lab.label(&cloud)?.stats.ms_total);
        }
        ms.sort_by(|a, b| a.total_cmp(b));
        r.stats.ms_total = ms[ms.len() / 2];
    }
    write_frame(frame, out, ply, &cloud, &r, None)?;
    Ok(r)
}

/// Write a labelled frame's outputs: PLY (when asked for), stats (with `extra` under
/// `accumulate`), then the label file, whose presence marks the frame done.
pub(crate) fn write_frame(
    frame: &drives::Frame,
    out: &Path,
    ply: bool,
    cloud: &autolabel::PointCloud,
    r: &LabelResult,
    extra: Option<serde_json::Value>,
) -> Result<()> {
    let name = &frame.name;
    let raw: Vec<u32> = r.labels.iter().map(|&l| l as u32).collect();
    if ply {
        io::write_cloud(
            out.join("ply").join(format!("{name}.ply")),
            cloud,
            Some(&raw),
        )?;
    }
    let stats = json!({
        "frame": name,
        "scan": frame.scan.to_string(),
        "stats": r.stats,
        "mount": r.mount,
        "mount_estimate": r.mount_estimate,
        "warnings": r.warnings,
        "planes": r.planes,
        "accumulate": extra,
        "units": {"ms_*": "milliseconds", "height_m": "metres", "roll_deg/pitch_deg": "degrees",
                  "planes": "levelled frame: normal up, normal . p + offset = height above the plane"},
    });
    write_atomic(
        &out.join("stats").join(format!("{name}.json")),
        serde_json::to_string(&stats)?.as_bytes(),
    )?;
    // The label file last: its presence marks the frame done.
    io::labels::write_labels(out.join("labels").join(format!("{name}.label")), &raw)?;
    Ok(())
}

/// Whether a frame's outputs are complete and newer than its scan: the label file (written
/// last), its stats, its PLY when asked for. A scan rewritten after its label is redone.
fn frame_done(out: &Path, frame: &drives::Frame, ply: bool) -> bool {
    let (name, scan) = (&frame.name, frame.scan.file());
    let label = out.join("labels").join(format!("{name}.label"));
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let fresh = match (mtime(&label), mtime(scan)) {
        (Some(l), Some(s)) => l >= s,
        _ => false,
    };
    fresh
        && out.join("stats").join(format!("{name}.json")).is_file()
        && (!ply || out.join("ply").join(format!("{name}.ply")).is_file())
}

/// What labelling one drive's frames did.
pub struct DriveRun {
    /// Labelling time of each frame labelled now, milliseconds.
    pub labelled_ms: Vec<f64>,
    /// Frames already done.
    pub skipped: usize,
    /// Scans that failed, with the error.
    pub failed: Vec<(String, String)>,
    /// Frames labelled or tried now.
    pub tried: usize,
    /// Frames not started because an interrupt arrived.
    pub not_started: usize,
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
        params.accumulate.scans = k;
        params.validate()?;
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
            };
            println!(
                "{}",
                write_summary(&d.out_dir(&out), &s, &r, &params.checks)?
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

/// The names of a drive's first `limit` frames (all without a limit), in order.
pub fn frame_names(drive: &dyn drives::Drive, limit: Option<usize>) -> Vec<String> {
    let frames = drive.frames();
    let n = limit.map_or(frames.len(), |n| n.min(frames.len()));
    frames[..n].iter().map(|f| f.name.clone()).collect()
}

/// Labels the frames `range` of `drive` into `out` (a shard writes no `config.toml`:
/// `roadlabel merge` does, once every shard has reported).
fn label_drive(
    lab: &Labeller,
    args: &Args,
    out: &Path,
    drive: &dyn drives::Drive,
    range: std::ops::Range<usize>,
) -> Result<DriveRun> {
    let frames = drive.frames();
    for sub in ["labels", "stats"].iter().chain(args.ply.then_some(&"ply")) {
        std::fs::create_dir_all(out.join(sub))
            .with_context(|| format!("creating {}", out.join(sub).display()))?;
    }
    let poses = match lab.params().accumulate.scans {
        0 => None,
        _ => super::label_accumulate::drive_poses(drive)?,
    };
    // A drive without poses is labelled scan by scan: its config.toml says so.
    let config = match poses {
        None if lab.params().accumulate.scans > 0 => {
            let mut p = lab.params().clone();
            p.accumulate.scans = 0;
            p.to_toml_string()
        }
        _ => lab.params().to_toml_string(),
    };
    let before = std::fs::read_to_string(out.join("config.toml")).ok();
    let changed = before.as_deref().is_some_and(|b| b != config);
    if changed && !args.force {
        eprintln!(
            "note: {} was labelled with other parameters (its config.toml differs): every frame is labelled again",
            out.display()
        );
    }
    if args.shard.is_none() {
        write_atomic(&out.join("config.toml"), config.as_bytes())?;
    }
    let redo = args.force || changed;
    let todo: Vec<usize> = range
        .clone()
        .filter(|&i| redo || !frame_done(out, &frames[i], args.ply))
        .collect();
    let skipped = range.len() - todo.len();
    let pb = crate::ui::progress(todo.len() as u64, "label");
    let failures = Mutex::new(Vec::new());
    let not_started = AtomicUsize::new(0);
    let report = |i: usize, e: anyhow::Error| {
        let s = &frames[i].scan;
        let e = e.context(format!("frame {s}"));
        pb.suspend(|| crate::ui::print_error(&e));
        failures
            .lock()
            .map(|mut f| f.push((s.to_string(), format!("{e:#}"))))
            .ok();
    };
    let labelled_ms: Vec<f64> = match &poses {
        Some(poses) => super::label_accumulate::label_frames(
            lab,
            drive,
            &todo,
            poses,
            (out, args.ply),
            &|| pb.inc(1),
            &report,
            &not_started,
        ),
        None => todo
            .par_iter()
            .filter_map(|&i| {
                if durable::interrupt::requested() {
                    not_started.fetch_add(1, Ordering::Relaxed);
                    return None;
                }
                let r = label_one(lab, drive, i, out, args.ply, args.repeat);
                pb.inc(1);
                match r {
                    Ok(r) => Some(r.stats.ms_total),
                    Err(e) => {
                        report(i, e);
                        None
                    }
                }
            })
            .collect(),
    };
    pb.finish_and_clear();
    let mut failed = failures.into_inner().unwrap_or_default();
    failed.sort();
    Ok(DriveRun {
        labelled_ms,
        skipped,
        failed,
        tried: todo.len(),
        not_started: not_started.into_inner(),
    })
}

/// What a folder's `summary.json` says beside the per-frame stats.
pub struct Summary<'a> {
    /// The input as given.
    pub input: &'a str,
    /// The sensor preset.
    pub sensor: &'a str,
    /// The names of every frame of the input (in order).
    pub frames: &'a [String],
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
}

/// Writes `out/summary.json` (the totals and warnings over every labelled frame of the
/// folder) and returns `label`'s last line. `roadlabel merge` writes it this way too.
pub fn write_summary(
    out: &Path,
    s: &Summary,
    run: &DriveRun,
    checks: &CheckParams,
) -> Result<String> {
    let mut ms = run.labelled_ms.clone();
    ms.sort_by(|a, b| a.total_cmp(b));
    let median = if ms.is_empty() { 0.0 } else { ms[ms.len() / 2] };
    let failures: Vec<&str> = run.failed.iter().map(|f| f.0.as_str()).collect();
    let folder = FolderSummary::read(out, s.frames, checks)?;
    let summary = json!({
        "input": s.input,
        "sensor": s.sensor,
        "frames": s.frames.len(),
        "labelled": run.labelled_ms.len(),
        "skipped_done": run.skipped,
        "failed": failures,
        "interrupted_not_started": run.not_started,
        "frames_with_labels": folder.frames,
        "points": folder.counts[0],
        "road": folder.counts[1],
        "other_ground": folder.counts[2],
        "not_ground": folder.counts[3],
        "unknown": folder.counts[4],
        "warnings": folder.by_name,
        "frames_with_warnings": folder.warned,
        "median_ms_per_scan": median,
        "wall_s": s.wall_s,
        "threads": s.threads,
        "units": {"wall_s": "seconds", "median_ms_per_scan": "milliseconds (this invocation's frames)",
                  "points/road/...": "points, over every labelled frame of the folder"},
    });
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(format!(
        "labelled {} frames ({} already done, {} failed) in {:.2} s; median {:.2} ms/scan; {} warnings on {} frames{}; output {}",
        run.labelled_ms.len(),
        run.skipped,
        run.failed.len(),
        s.wall_s,
        median,
        folder.total_warnings(),
        folder.warned.len(),
        folder.names_line(),
        out.display()
    ))
}

/// The folder's totals over every frame with labels (this run's and earlier runs'), from
/// the per-frame stats files, and the self-check warnings, including mount jumps between
/// consecutive frames (name order).
struct FolderSummary {
    /// Frames with a stats file.
    frames: usize,
    /// Points, road, other ground, not ground, unknown.
    counts: [u64; 5],
    /// Warning name -> number of frames with it.
    by_name: std::collections::BTreeMap<String, usize>,
    /// Frame -> its warnings.
    warned: std::collections::BTreeMap<String, Vec<serde_json::Value>>,
}

impl FolderSummary {
    fn read(out: &Path, frames: &[String], checks: &CheckParams) -> Result<Self> {
        let mut f = FolderSummary {
            frames: 0,
            counts: [0; 5],
            by_name: Default::default(),
            warned: Default::default(),
        };
        let mut prev: Option<Mount> = None;
        for name in frames {
            let path = out.join("stats").join(format!("{name}.json"));
            let Ok(text) = std::fs::read_to_string(&path) else {
                prev = None;
                continue;
            };
            let v: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a stats file", path.display()))?;
            f.frames += 1;
            for (k, key) in ["points", "road", "other_ground", "not_ground", "unknown"]
                .iter()
                .enumerate()
            {
                f.counts[k] += v["stats"][key].as_u64().unwrap_or(0);
            }
            let mut w: Vec<serde_json::Value> =
                v["warnings"].as_array().cloned().unwrap_or_default();
            let est: Option<Mount> = serde_json::from_value(v["mount_estimate"].clone()).ok();
            if let (Some(a), Some(b)) = (&prev, &est) {
                if let Some(j) = checks::mount_jump(a, b, checks) {
                    w.push(serde_json::to_value(j)?);
                }
            }
            prev = est;
            for x in &w {
                let n = x["warning"].as_str().unwrap_or("unknown").to_string();
                *f.by_name.entry(n).or_default() += 1;
            }
            if !w.is_empty() {
                f.warned.insert(name.clone(), w);
            }
        }
        Ok(f)
    }

    fn total_warnings(&self) -> usize {
        self.by_name.values().sum()
    }

    /// ` (name: count, ...)` or nothing.
    fn names_line(&self) -> String {
        if self.by_name.is_empty() {
            return String::new();
        }
        let parts: Vec<String> = self
            .by_name
            .iter()
            .map(|(k, v)| format!("{k}: {v}"))
            .collect();
        format!(" ({})", parts.join(", "))
    }
}
