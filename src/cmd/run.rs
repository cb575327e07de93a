//! `roadlabel run DRIVE --out DIR`: the demo's chain on a user's drive (any layout the
//! `drives` crate reads: scans, images, calibration): label into `DIR/labels`, project into
//! `DIR/dataset`, train into `DIR/train` (projected only; mixed with the dense masks when the
//! drive has them). `DIR/stages.json` records the finished stages; a rerun continues from the
//! first unfinished one (an interrupted training resumes from its last checkpoint).

use crate::chain::stages::{write_atomic, Stages};
use crate::chain::{compose, label_drive, project_drive, train_model, Compose, Source};
use crate::cmd::drive_args::DriveArgs;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::time::Instant;
use trainer::pspnet::Encoder;
use trainer::train::TrainParams;

/// Label, project and train on your own drive, resumably.
#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
roadlabel run ../shared/data/semantickitti/sequences/00 --out runs/seq00\n  \
roadlabel run ../shared/data/kitti-object/training --out runs/obj --calib ../shared/data/kitti-object/training/calib\n  \
roadlabel run sim/sequences/00 --out runs/sim --epochs 4 --size 320x96 --encoder resnet18\n  \
roadlabel run 2011_09_26/2011_09_26_drive_0001_sync --out runs/raw   (KITTI raw; also KITTI-360, nuScenes, .mcap)\n\n\
Writes DIR/labels (as `roadlabel label` does, and scores.json), DIR/dataset (the projected training\n\
data; every 5th frame val), DIR/sets/mix when the drive has dense road masks, DIR/train (the run)\n\
and DIR/stages.json. Ground-truth labels in DRIVE/labels (SemanticKITTI) are used only to score\n\
the labeller. A drive without cameras (a folder of LAS scans) is refused: there is nothing to train on.")]
pub struct Args {
    /// Drive folder or bag of any layout (KITTI: velodyne/, image_2/ ..., calib.txt or calib/,
    /// gt_road/ or gt_image_2/ dense masks optional; KITTI raw, KITTI-360, nuScenes, a ROS 2
    /// bag; see --layout).
    pub drive: PathBuf,
    #[command(flatten)]
    pub read: DriveArgs,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Labeller preset: hdl-64e (default), vlp-16, vlp-32c, os1-64, os1-128, rs-helios-32,
    /// pandar64, hdl-32e.
    #[arg(long, default_value = "hdl-64e", value_parser = super::sensor_name)]
    pub sensor: String,
    /// Labeller params overriding the preset (TOML).
    #[arg(long)]
    pub label_config: Option<PathBuf>,
    /// Calibration file or folder of per-frame files (default: the drive's own; KITTI:
    /// DRIVE/calib.txt, else DRIVE/calib/).
    #[arg(long)]
    pub calib: Option<PathBuf>,
    /// TrainParams TOML; the flags below override it.
    #[arg(long)]
    pub train_config: Option<PathBuf>,
    /// Training epochs (default 20).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Network input size WxH, multiples of 32 (default 512x256).
    #[arg(long, value_parser = super::net_size)]
    pub size: Option<String>,
    /// Encoder: resnet18, resnet34 (default) or resnet50.
    #[arg(long, value_parser = super::encoder_name)]
    pub encoder: Option<String>,
    /// Share of the frames with dense masks added as dense samples on top of all projected
    /// frames (0..1; default 1 when the drive has dense masks).
    #[arg(long = "mix-2d")]
    pub mix_2d: Option<f64>,
    /// Also write the labelled scans as coloured PLY (DIR/labels/ply).
    #[arg(long)]
    pub ply: bool,
    /// Label each scan with its K neighbouring scans on either side, by the drive's poses (as
    /// `label --accumulate K`), and project their labelled ground with it (as `project
    /// --accumulate K`). Default: the label config's `accumulate.scans` (0: scan by scan).
    #[arg(long)]
    pub accumulate: Option<usize>,
}

fn train_params(a: &Args) -> Result<TrainParams> {
    let mut p = match &a.train_config {
        Some(c) => TrainParams::from_toml_file(c)?,
        None => TrainParams::default(),
    };
    if let Some(e) = a.epochs {
        p.epochs = e;
    }
    if let Some(s) = &a.size {
        let (w, h) = s
            .split_once(['x', 'X'])
            .with_context(|| format!("--size {s}: expected WxH, e.g. 512x256"))?;
        p.data.width = w.trim().parse().context("--size width")?;
        p.data.height = h.trim().parse().context("--size height")?;
    }
    if let Some(e) = &a.encoder {
        p.model.encoder = Encoder::parse(e)
            .with_context(|| format!("--encoder {e}: expected resnet18, resnet34 or resnet50"))?;
    }
    p.validate()?;
    Ok(p)
}

/// The labelling a run folder holds (`DIR/label_settings.toml`: the preset and the effective
/// label params, `accumulate` with them, which the projection follows too). A rerun that asks
/// for another is refused: its recorded stages would otherwise hand it the old labels.
#[derive(serde::Serialize)]
struct LabelSettings {
    sensor: String,
    label: autolabel::label::LabelParams,
}

fn check_label_settings(
    out: &std::path::Path,
    sensor: &str,
    p: &autolabel::label::LabelParams,
) -> Result<()> {
    let now = LabelSettings {
        sensor: sensor.to_string(),
        label: p.clone(),
    };
    let path = out.join("label_settings.toml");
    let text = toml::to_string(&now)?;
    if path.is_file() {
        let old = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        // Compared as written, so that settings of a roadlabel without some of today's keys
        // (read back, they would take today's defaults) do not pass for today's.
        if old != text {
            return Err(super::usage::usage(format!(
                "{} holds a run labelled with other settings (--sensor, --label-config or --accumulate, or by a roadlabel whose settings had other keys; see {}): use another --out, or delete the folder",
                out.display(),
                path.display()
            )));
        }
        return Ok(());
    }
    write_atomic(&path, text.as_bytes())
}

/// Run the subcommand.
pub fn run(a: Args) -> Result<()> {
    let t0 = Instant::now();
    let mut tp = train_params(&a)?;
    let drive = a.read.open(&a.drive, a.calib.as_deref())?;
    if drive.cameras().is_empty() {
        bail!(
            "{}: the drive ({} layout) has no camera images: run labels, projects into images and trains on them; use `roadlabel label` for scans alone",
            a.drive.display(),
            drive.layout()
        );
    }
    let calib = a.calib.clone().unwrap_or_else(|| drive.calib_path(0));
    let mut lparams = crate::cmd::label::load_params(&a.sensor, a.label_config.as_deref())?;
    if let Some(k) = a.accumulate {
        crate::cmd::label::set_accumulate(&mut lparams, k)?;
    }
    let acc = &lparams.accumulate;
    let neighbours =
        crate::chain::projection_neighbours(drive.as_ref(), acc.scans, acc.min_range_m)?;
    let _lock = crate::fsutil::lock_folder(&a.out)?;
    check_label_settings(&a.out, &a.sensor, &lparams)?;
    crate::ui::watch_interrupts()?;
    let mut st = Stages::load(&a.out)?;
    // A stage is recorded done only when every earlier stage of this run was complete: after a
    // label stage with bad frames the run goes on with the others, records nothing more, and
    // a rerun (once the scans are fixed) labels only the frames missing and redoes the rest.
    let mut partial = false;
    let train_dir = a.out.join("train");
    if st.partial && train_dir.exists() {
        eprintln!(
            "note: the last run went on past frames that failed to label; its training ({}) is redone from scratch",
            train_dir.display()
        );
        std::fs::remove_dir_all(&train_dir)
            .with_context(|| format!("removing {}", train_dir.display()))?;
    }
    let mut run_stage =
        |st: &mut Stages, name: &str, f: &mut dyn FnMut() -> Result<bool>| -> Result<()> {
            if st.is_done(name) {
                eprintln!("{name}: done before, skipped");
                return Ok(());
            }
            let t = Instant::now();
            let complete = f().with_context(|| format!("stage {name}"))?;
            let dt = t.elapsed().as_secs_f64();
            if !complete && !partial {
                st.set_partial(true)?;
            }
            partial |= !complete;
            if partial {
                eprintln!("{name}: {dt:.1} s (not recorded as done: frames failed to label)");
                return Ok(());
            }
            eprintln!("{name}: {dt:.1} s");
            st.finish(name, dt)
        };
    let labels = a.out.join("labels");
    let truth = a.drive.join("labels");
    let mut unlabelled: Vec<String> = Vec::new();
    run_stage(&mut st, "label", &mut || {
        let s = label_drive(
            drive.as_ref(),
            (&a.sensor, &lparams),
            &labels,
            if a.ply { usize::MAX } else { 0 },
            truth.is_dir().then_some(truth.as_path()),
        )?;
        println!(
            "labelled {} scans ({} road points){}",
            s.frames,
            s.road,
            match s.failed.len() {
                0 => String::new(),
                n => format!("; {n} failed, the run goes on with the others"),
            }
        );
        if let Some(r) = s.road_prf {
            println!(
                "against {}: road precision {:.2}%, recall {:.2}%, IoU {:.2}%",
                truth.display(),
                r.precision,
                r.recall,
                r.iou
            );
        }
        unlabelled = s.failed;
        Ok(unlabelled.is_empty())
    })?;
    let dataset = a.out.join("dataset");
    run_stage(&mut st, "project", &mut || {
        let s = project_drive(
            drive.as_ref(),
            &labels.join("labels"),
            &calib,
            &dataset,
            &projector::ProjectParams::default(),
            5,
            "project",
            &unlabelled,
            neighbours.clone(),
        )?;
        println!(
            "projected {} samples ({} kept points, {} road)",
            s.manifest.samples.len(),
            s.manifest.totals.kept,
            s.manifest.totals.road_points
        );
        Ok(true)
    })?;
    let ds = trainer::data::Dataset::open(&dataset)?;
    let has_gt = ds.frames.iter().any(|f| f.gt.is_some());
    let data = if has_gt {
        let mix = a.out.join("sets/mix");
        run_stage(&mut st, "compose", &mut || {
            if mix.exists() {
                std::fs::remove_dir_all(&mix)
                    .with_context(|| format!("clearing {}", mix.display()))?;
            }
            let c = compose(
                &mix,
                &[Source {
                    dataset: &dataset,
                    tag: "t",
                    what: Compose::Both,
                }],
                None,
            )?;
            println!("{}", c.describe(&mix));
            Ok(true)
        })?;
        tp.data.mix_2d = a.mix_2d.unwrap_or(1.0);
        mix
    } else {
        if a.mix_2d.is_some_and(|m| m > 0.0) {
            bail!("--mix-2d: {} has no dense road masks", a.drive.display());
        }
        tp.data.mix_2d = 0.0;
        dataset.clone()
    };
    tp.validate()?;
    let run = train_dir;
    let cfg = serde_json::json!({
        "drive": a.drive.display().to_string(),
        "calib": calib.display().to_string(),
        "sensor": a.sensor,
        "training_data": data.display().to_string(),
        "mixed": has_gt,
    });
    write_atomic(
        &a.out.join("run.json"),
        serde_json::to_string_pretty(&cfg)?.as_bytes(),
    )?;
    let mut last = Vec::new();
    run_stage(&mut st, "train", &mut || {
        last = train_model(&data, &run, &tp, "train")?;
        Ok(true)
    })?;
    if last.is_empty() {
        last = trainer::train::read_metrics(&run.join("metrics.jsonl"))?;
    }
    let best = last
        .iter()
        .filter_map(|m| m.val.map(|v| v.iou_mean))
        .fold(f64::NAN, f64::max);
    println!(
        "{}: {} ({} epochs{}) in {:.1} s; model {}",
        a.out.display(),
        if has_gt {
            "mixed training"
        } else {
            "projected-only training"
        },
        last.len(),
        if best.is_finite() {
            format!(", best val IoU {best:.4}")
        } else {
            String::new()
        },
        t0.elapsed().as_secs_f64(),
        run.join("last.safetensors").display()
    );
    if !unlabelled.is_empty() {
        bail!(
            "{} of {} frames failed to label ({}); the run went on with the others; fix them and rerun: the label stage labels only the frames missing",
            unlabelled.len(),
            drive.frames().len(),
            unlabelled.join(", ")
        );
    }
    if st.partial {
        st.set_partial(false)?;
    }
    Ok(())
}
