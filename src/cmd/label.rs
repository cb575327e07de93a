//! `roadlabel label INPUT --out DIR`: label lidar scans as road / other ground / not ground.

use crate::fsutil::write_atomic;
use anyhow::{Context, Result};
use autolabel::io;
use autolabel::label::params::CheckParams;
use autolabel::label::{checks, presets, LabelParams, LabelResult, Labeller, Mount};
use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};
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
    /// A scan file (.bin, .pcd.bin, .ply, .pcd) or a folder: a `velodyne/` folder, a
    /// SemanticKITTI sequence (holding `velodyne/`), or any folder of scans.
    #[arg(required_unless_present = "print_config")]
    pub input: Option<PathBuf>,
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
    /// Label only the first N frames (in name order).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Label each frame N times and record the median time in its stats (for benchmarks:
    /// the later runs are warm, as a long-running labeller is).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub repeat: u32,
    /// Label each scan with the help of the K scans before and after it, brought into its
    /// frame with the drive's poses (`poses.txt` and `calib.txt` of the sequence folder);
    /// sets accumulate.scans. A drive without poses is labelled scan by scan, with a note.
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
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    for ext in [".pcd.bin", ".bin", ".ply", ".pcd"] {
        if let Some(s) = name.strip_suffix(ext) {
            return s.to_string();
        }
    }
    name
}

/// The scan files of INPUT, sorted by name.
pub fn list_scans(input: &Path) -> Result<Vec<PathBuf>> {
    if input.is_file() {
        return Ok(vec![input.to_path_buf()]);
    }
    if !input.is_dir() {
        anyhow::bail!("{}: no such file or folder", input.display());
    }
    let dir = if input.join("velodyne").is_dir() {
        input.join("velodyne")
    } else {
        input.to_path_buf()
    };
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && io::Format::from_path(p).is_ok())
        .collect();
    v.sort();
    // Two scans with one frame name (scan.bin and scan.ply, or two names that differ only
    // in bytes that are not UTF-8) would write the same label file.
    let mut names: std::collections::HashMap<String, &PathBuf> = Default::default();
    for p in &v {
        if let Some(other) = names.insert(frame_name(p), p) {
            anyhow::bail!(
                "{} and {} have the same frame name `{}`: their labels would overwrite each other; move one of them",
                other.display(),
                p.display(),
                frame_name(p)
            );
        }
    }
    if v.is_empty() {
        anyhow::bail!(
            "{}: no scan files (.bin, .pcd.bin, .ply, .pcd)",
            dir.display()
        );
    }
    Ok(v)
}

fn label_one(
    lab: &Labeller,
    scan: &Path,
    out: &Path,
    ply: bool,
    repeat: u32,
) -> Result<LabelResult> {
    let cloud = io::read_cloud(scan)?;
    if cloud.is_empty() {
        anyhow::bail!("{}: the scan holds no points", scan.display());
    }
    let mut r = lab
        .label(&cloud)
        .with_context(|| format!("labelling {}", scan.display()))?;
    if repeat > 1 {
        let mut ms = vec![r.stats.ms_total];
        for _ in 1..repeat {
            ms.push(lab.label(&cloud)?.stats.ms_total);
        }
        ms.sort_by(|a, b| a.total_cmp(b));
        r.stats.ms_total = ms[ms.len() / 2];
    }
    write_frame(scan, out, ply, &cloud, &r, None)?;
    Ok(r)
}

/// Write a labelled frame's outputs: PLY (when asked for), stats (with `extra` under
/// `accumulate`), then the label file, whose presence marks the frame done.
fn write_frame(
    scan: &Path,
    out: &Path,
    ply: bool,
    cloud: &autolabel::PointCloud,
    r: &LabelResult,
    extra: Option<serde_json::Value>,
) -> Result<()> {
    let name = frame_name(scan);
    let raw: Vec<u32> = r.labels.iter().map(|&l| l as u32).collect();
    if ply {
        io::write_cloud(
            out.join("ply").join(format!("{name}.ply")),
            &cloud,
            Some(&raw),
        )?;
    }
    let stats = json!({
        "frame": name,
        "scan": scan.display().to_string(),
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
fn frame_done(out: &Path, scan: &Path, ply: bool) -> bool {
    let name = frame_name(scan);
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

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let mut params = load_params(&args.sensor, args.config.as_deref())?;
    if args.estimate_mount {
        params.mount.estimate = true;
    }
    if let Some(k) = args.accumulate {
        if args.repeat > 1 && k > 0 {
            anyhow::bail!(
                "--repeat times scan-by-scan labelling; it cannot be combined with --accumulate"
            );
        }
        params.accumulate.scans = k;
        params.validate()?;
    }
    if args.print_config {
        print!("{}", params.to_toml_string());
        return Ok(());
    }
    // clap requires both unless --print-config.
    let (Some(input), Some(out)) = (args.input.clone(), args.out.clone()) else {
        anyhow::bail!("give INPUT and --out DIR");
    };
    let poses = drive_poses(&input, &mut params)?;
    let lab = Labeller::new(params.clone())?;
    let mut scans = list_scans(&input)?;
    if let Some(n) = args.limit {
        scans.truncate(n);
    }
    for sub in ["labels", "stats"].iter().chain(args.ply.then_some(&"ply")) {
        std::fs::create_dir_all(out.join(sub))
            .with_context(|| format!("creating {}", out.join(sub).display()))?;
    }
    let config = params.to_toml_string();
    let before = std::fs::read_to_string(out.join("config.toml")).ok();
    let changed = before.as_deref().is_some_and(|b| b != config);
    if changed && !args.force {
        eprintln!(
            "note: {} was labelled with other parameters (its config.toml differs): every frame is labelled again",
            out.display()
        );
    }
    write_atomic(&out.join("config.toml"), config.as_bytes())?;
    let redo = args.force || changed;
    let todo: Vec<&PathBuf> = scans
        .iter()
        .filter(|s| redo || !frame_done(&out, s, args.ply))
        .collect();
    let skipped = scans.len() - todo.len();
    let pb = crate::ui::progress(todo.len() as u64, "label");
    let failures = Mutex::new(Vec::new());
    let t0 = Instant::now();
    let report = |s: &Path, e: anyhow::Error| {
        pb.suspend(|| crate::ui::print_error(&e.context(format!("frame {}", s.display()))));
        failures
            .lock()
            .map(|mut f| f.push(s.display().to_string()))
            .ok();
    };
    let done: Vec<(String, autolabel::label::LabelStats)> = match &poses {
        Some(poses) => label_accumulated(
            &lab,
            &scans,
            &todo,
            poses,
            &out,
            args.ply,
            &|| pb.inc(1),
            &report,
        )?,
        None => todo
            .par_iter()
            .filter_map(|s| {
                let r = label_one(&lab, s, &out, args.ply, args.repeat);
                pb.inc(1);
                match r {
                    Ok(r) => Some((frame_name(s), r.stats)),
                    Err(e) => {
                        report(s, e);
                        None
                    }
                }
            })
            .collect(),
    };
    pb.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let failures = failures.into_inner().unwrap_or_default();
    let mut ms: Vec<f64> = done.iter().map(|(_, s)| s.ms_total).collect();
    ms.sort_by(|a, b| a.total_cmp(b));
    let median = if ms.is_empty() { 0.0 } else { ms[ms.len() / 2] };
    let folder = FolderSummary::read(&out, &scans, &params.checks)?;
    let summary = json!({
        "input": input.display().to_string(),
        "sensor": args.sensor,
        "frames": scans.len(),
        "labelled": done.len(),
        "skipped_done": skipped,
        "failed": failures,
        "frames_with_labels": folder.frames,
        "points": folder.counts[0],
        "road": folder.counts[1],
        "other_ground": folder.counts[2],
        "not_ground": folder.counts[3],
        "unknown": folder.counts[4],
        "warnings": folder.by_name,
        "frames_with_warnings": folder.warned,
        "median_ms_per_scan": median,
        "wall_s": wall,
        "threads": rayon::current_num_threads(),
        "units": {"wall_s": "seconds", "median_ms_per_scan": "milliseconds (this invocation's frames)",
                  "points/road/...": "points, over every labelled frame of the folder"},
    });
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    println!(
        "labelled {} frames ({} already done, {} failed) in {:.2} s; median {:.2} ms/scan; {} warnings on {} frames{}; output {}",
        done.len(),
        skipped,
        failures.len(),
        wall,
        median,
        folder.total_warnings(),
        folder.warned.len(),
        folder.names_line(),
        out.display()
    );
    if failures.is_empty() {
        Ok(())
    } else {
        anyhow::bail!(
            "{} of {} frames failed: {}",
            failures.len(),
            todo.len(),
            failures.join(", ")
        )
    }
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
    fn read(out: &Path, scans: &[PathBuf], checks: &CheckParams) -> Result<Self> {
        let mut f = FolderSummary {
            frames: 0,
            counts: [0; 5],
            by_name: Default::default(),
            warned: Default::default(),
        };
        let mut prev: Option<Mount> = None;
        for scan in scans {
            let name = frame_name(scan);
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
                f.warned.insert(name, w);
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

// --accumulate K: labels from neighbouring scans (the per-drive work is
// autolabel::accumulate::label_drive).

/// The drive's poses when `accumulate.scans > 0`: `None` (and `accumulate.scans` set to 0,
/// with a note) when the drive has none; an error when they cannot be read.
fn drive_poses(
    input: &Path,
    params: &mut autolabel::label::LabelParams,
) -> Result<Option<calib::Poses>> {
    if params.accumulate.scans == 0 {
        return Ok(None);
    }
    let dir = if input.is_file() {
        input.parent().unwrap_or(input)
    } else {
        input
    };
    match calib::Poses::find(dir) {
        Some(p) => {
            Ok(Some(p.with_context(|| {
                format!("reading the poses of {}", dir.display())
            })?))
        }
        None => {
            eprintln!(
                "note: {} has no poses.txt (with calib.txt): --accumulate needs the drive's poses; labelling scan by scan",
                dir.display()
            );
            params.accumulate.scans = 0;
            Ok(None)
        }
    }
}

/// The frame number of a scan (its name, `000123.bin` -> 123), which indexes the poses.
fn frame_number(scan: &Path) -> Result<usize> {
    let name = frame_name(scan);
    name.parse().map_err(|_| {
        anyhow::anyhow!(
            "{}: frame name `{name}` is not a frame number; --accumulate pairs scans with the lines of poses.txt by number (000000.bin, 000001.bin, ...)",
            scan.display()
        )
    })
}

/// Label `todo` with the help of their neighbouring scans; failures go to `report`.
#[allow(clippy::too_many_arguments)]
fn label_accumulated(
    lab: &Labeller,
    scans: &[PathBuf],
    todo: &[&PathBuf],
    poses: &calib::Poses,
    out: &Path,
    ply: bool,
    tick: &(dyn Fn() + Sync),
    report: &(dyn Fn(&Path, anyhow::Error) + Sync),
) -> Result<Vec<(String, autolabel::label::LabelStats)>> {
    use autolabel::accumulate::{label_drive, Accumulator};
    let mut by_frame = std::collections::BTreeMap::new();
    for s in scans {
        by_frame.insert(frame_number(s)?, s.clone());
    }
    let available: Vec<usize> = by_frame.keys().copied().collect();
    let mut want: Vec<usize> = todo
        .iter()
        .map(|s| frame_number(s))
        .collect::<Result<_>>()?;
    want.sort_unstable();
    let acc = Accumulator::new(lab.clone());
    let done = Mutex::new(Vec::new());
    let load = |f: usize| io::read_cloud(&by_frame[&f]).map_err(|e| e.to_string());
    label_drive(&acc, &want, &available, &poses.lidar, load, |f, r| {
        let scan = &by_frame[&f];
        let written = r.map_err(anyhow::Error::from).and_then(|a| {
            let cloud = if ply {
                io::read_cloud(scan)?
            } else {
                Default::default()
            };
            write_frame(
                scan,
                out,
                ply,
                &cloud,
                &a.result,
                Some(serde_json::to_value(&a.stats)?),
            )?;
            Ok(a.result.stats)
        });
        tick();
        match written {
            Ok(st) => done
                .lock()
                .map(|mut d| d.push((frame_name(scan), st)))
                .unwrap_or(()),
            Err(e) => report(scan, e),
        }
    });
    Ok(done.into_inner().unwrap_or_default())
}
