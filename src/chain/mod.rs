//! The stages `roadlabel demo` and `roadlabel run` chain, each a call into a library crate with
//! a progress bar: simulate, label (with optional scoring against ground-truth labels), project,
//! compose training sets, train; and [`stages`], the record of the finished ones.

pub mod stages;

use anyhow::{bail, Context, Result};
use autolabel::io;
use autolabel::label::{LabelParams, Labeller, Scores as LabelScores};
use projector::dataset::{build_dataset_from, DatasetOptions, DatasetSummary, FrameOutcome};
use projector::ProjectParams;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use stages::write_atomic;
use std::path::Path;
use trainer::train::{self, EpochMetrics, Event, TrainParams};

/// Simulates a drive into `out` (KITTI layout under `out/sequences/00`).
pub fn simulate_drive(p: &simulate::SceneParams, out: &Path, what: &str) -> Result<()> {
    let p = p.resolved()?;
    let pb = crate::ui::progress(p.frames as u64, what);
    simulate::write_sequence(&p, out, &|| pb.inc(1))
        .with_context(|| format!("simulating into {}", out.display()))?;
    pb.finish_and_clear();
    Ok(())
}

/// The labeller's scores on a drive with ground-truth labels (`scores.json` of its label
/// folder).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LabelSummary {
    /// Scans labelled.
    pub frames: usize,
    /// Points labelled road (40).
    pub road: usize,
    /// Points in all scans.
    pub points: usize,
    /// Pooled scores against ground-truth labels, when given.
    pub scores: Option<LabelScores>,
    /// Road precision / recall / F1 / IoU (percent) of the pooled scores.
    pub road_prf: Option<autolabel::label::eval::Prf>,
    /// Ground precision / recall / F1 / IoU (percent) of the pooled scores.
    pub ground_prf: Option<autolabel::label::eval::Prf>,
    /// The frames that failed to label (each printed as it failed); the scores are over the
    /// others.
    #[serde(default)]
    pub failed: Vec<String>,
}

/// Labels every frame of `drive` into `out` as `roadlabel label` does (the same library
/// loop: `labels/`, `stats/`, `config.toml`, `summary.json`; a rerun skips the frames done),
/// with coloured PLY files in `out/ply/` for the first `ply` frames. Scores the labels against
/// `truth/<frame>.label` when given, into `out/scores.json`. A bad frame is printed and the
/// others go on; [`LabelSummary::failed`] names them (the caller decides what follows).
pub fn label_drive(
    drive: &dyn drives::Drive,
    (sensor, params): (&str, &LabelParams),
    out: &Path,
    ply: usize,
    truth: Option<&Path>,
) -> Result<LabelSummary> {
    let lab = Labeller::new(params.clone())?;
    let frames = drive.frames();
    let t = std::time::Instant::now();
    let opts = pipeline::LabelOptions {
        ply,
        force: false,
        repeat: 1,
        write_config: true,
    };
    let progress = crate::ui::BarProgress::new(frames.len() as u64, "label");
    let run = pipeline::label_drive(&lab, drive, out, 0..frames.len(), &opts, &progress)?;
    progress.finish();
    let names = pipeline::frame_names(drive, None);
    let s = pipeline::Summary {
        input: &drive.root().display().to_string(),
        sensor,
        frames: &names,
        wall_s: t.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
        sequence: drive.frames_in_sequence(),
    };
    let written = pipeline::write_summary(out, &s, &run, &params.checks)?;
    if run.not_started > 0 {
        return Err(crate::ui::Interrupted {
            left: run.not_started,
        }
        .into());
    }
    if let Some(w) = self_check_warning(written.warned.values(), out) {
        eprintln!("{w}");
    }
    let bad: Vec<&str> = run.failed.iter().map(|f| f.0.as_str()).collect();
    let mut summary = score_drive(drive, out, truth, &bad)?;
    summary.failed = frames
        .iter()
        .filter(|f| bad.contains(&f.scan.to_string().as_str()))
        .map(|f| f.name.clone())
        .collect();
    write_atomic(
        &out.join("scores.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}

/// The totals of the label folder `out` and, with `truth`, the pooled scores of its labels
/// against `truth/<frame>.label`, leaving out the scans `failed`.
fn score_drive(
    drive: &dyn drives::Drive,
    out: &Path,
    truth: Option<&Path>,
    failed: &[&str],
) -> Result<LabelSummary> {
    type Frame = (usize, usize, Option<LabelScores>);
    let per: Vec<Frame> = drive
        .frames()
        .par_iter()
        .filter(|f| !failed.contains(&f.scan.to_string().as_str()))
        .map(|f| -> Result<Frame> {
            let lf = out.join("labels").join(format!("{}.label", f.name));
            let raw = io::labels::read_labels(&lf)?;
            let labels: Vec<u16> = raw
                .iter()
                .map(|&l| u16::try_from(l).ok())
                .collect::<Option<_>>()
                .with_context(|| {
                    format!("{}: a label the labeller does not write", lf.display())
                })?;
            let road = labels
                .iter()
                .filter(|&&l| l == autolabel::classes::ROAD)
                .count();
            let scores = match truth {
                Some(t) => {
                    let tf = t.join(format!("{}.label", f.name));
                    let gt = io::labels::read_labels(&tf)?;
                    Some(LabelScores::score(&labels, &gt).with_context(|| {
                        format!("scoring {} against {}", lf.display(), tf.display())
                    })?)
                }
                None => None,
            };
            Ok((labels.len(), road, scores))
        })
        .collect::<Result<_>>()?;
    let mut pooled: Option<LabelScores> = None;
    for (_, _, s) in &per {
        if let Some(s) = s {
            pooled.get_or_insert_with(LabelScores::default).merge(s);
        }
    }
    Ok(LabelSummary {
        frames: per.len(),
        points: per.iter().map(|p| p.0).sum(),
        road: per.iter().map(|p| p.1).sum(),
        road_prf: pooled.map(|s| s.road.prf()),
        ground_prf: pooled.map(|s| s.ground.prf()),
        scores: pooled,
        failed: Vec::new(),
    })
}

/// The line saying how many frames the labeller's self-checks warned about, by warning (the
/// chain goes on; `roadlabel label` writes the details per frame), or `None` when none did.
fn self_check_warning<'a>(
    frames: impl Iterator<Item = &'a Vec<String>>,
    out: &Path,
) -> Option<String> {
    let mut by_name = std::collections::BTreeMap::<&str, usize>::new();
    let mut warned = 0;
    for w in frames {
        warned += usize::from(!w.is_empty());
        for n in w {
            *by_name.entry(n.as_str()).or_default() += 1;
        }
    }
    let names: Vec<String> = by_name.iter().map(|(k, v)| format!("{k}: {v}")).collect();
    (warned > 0).then(|| {
        format!(
            "warning: the labeller's self-checks warned on {warned} frames ({}) of {}; `roadlabel label` writes the details per frame",
            names.join(", "),
            out.display()
        )
    })
}

/// Projects the labelled drive into the dataset folder `out` (every `val_every`-th frame
/// `val`; 0 = none), with the calibration `calib` recorded in the manifest. The frames named
/// in `unlabelled` (whose labelling failed, already reported) are left out quietly: the
/// manifest lists them as failed; any other failed frame fails the stage. With `neighbours`,
/// each scan's neighbouring scans' labelled ground is projected with it.
#[allow(clippy::too_many_arguments)]
pub fn project_drive(
    drive: &dyn drives::Drive,
    labels: &Path,
    calib: &Path,
    out: &Path,
    params: &ProjectParams,
    val_every: usize,
    what: &str,
    unlabelled: &[String],
    neighbours: Option<projector::dataset::Neighbours>,
) -> Result<DatasetSummary> {
    let opts = DatasetOptions {
        drive: drive.root().to_path_buf(),
        labels: Some(labels.to_path_buf()),
        calib: calib.to_path_buf(),
        cameras: None,
        out: out.to_path_buf(),
        params: params.clone(),
        evocargo: false,
        val_every,
        force: true,
        neighbours,
    };
    let n = drive.frames().len();
    let pb = crate::ui::progress(n as u64, what);
    let on_frame = |frame: &str, o: &FrameOutcome| {
        if let FrameOutcome::Failed(e) = o {
            if !unlabelled.iter().any(|u| u == frame) {
                pb.suspend(|| eprintln!("error: {e}"));
            }
        }
        pb.set_message(frame.to_string());
        pb.inc(1);
    };
    let root = drive.root().display();
    let summary = build_dataset_from(drive, &opts, &on_frame)
        .with_context(|| format!("projecting {root} into {}", out.display()))?;
    pb.finish_and_clear();
    if summary.interrupted > 0 {
        return Err(crate::ui::Interrupted {
            left: summary.interrupted,
        }
        .into());
    }
    let failed = summary.manifest.failed.iter();
    let failed = failed.filter(|f| !unlabelled.contains(&f.frame)).count();
    if failed > 0 {
        bail!(
            "{} of {} frames of {root} failed to project (see {}/manifest.json)",
            failed,
            n,
            out.display()
        );
    }
    Ok(summary)
}

/// What `--accumulate K` projects with each scan: its K neighbours on either side, by the
/// drive's poses, their points from `min_range_m` on; `None` for K = 0, or with a note when
/// the drive has no poses (each scan is then projected alone). Poses that cannot be read are
/// an error.
pub fn projection_neighbours(
    drive: &dyn drives::Drive,
    scans: usize,
    min_range_m: f32,
) -> Result<Option<projector::dataset::Neighbours>> {
    /// Prints the notes of the pose lookup.
    struct Notes;
    impl pipeline::Progress for Notes {
        fn start(&self, _: usize) {}
        fn tick(&self) {}
        fn failed(&self, _: &str, _: &pipeline::PipelineError) {}
        fn note(&self, text: &str) {
            eprintln!("note: {text}");
        }
    }
    if scans == 0 {
        return Ok(None);
    }
    let poses = pipeline::accumulate::drive_poses(drive, &Notes)?;
    Ok(poses.map(|poses| projector::dataset::Neighbours {
        scans,
        poses,
        min_range_m,
    }))
}

/// Opens the drive at `path` with its layout detected from its files.
pub fn open_drive(path: &Path) -> Result<Box<dyn drives::Drive>> {
    drives::open(path, &drives::OpenOptions::default())
        .with_context(|| format!("opening the drive {}", path.display()))
}

/// Which supervision of a source's training frames a composed dataset carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compose {
    /// Images and dense masks only.
    Dense,
    /// Images and lidar masks only.
    Projected,
    /// Every frame as a lidar sample and, under the name `<name>_2d`, as a dense sample: with
    /// the trainer's `mix_2d = f`, a share `f` of the dense copies is added on top of all the
    /// projected frames (`roadlabel run` on a drive with 2D masks).
    Both,
}

/// One projected dataset a composed training set takes frames from.
#[derive(Debug, Clone, Copy)]
pub struct Source<'a> {
    /// The projected dataset (the projector's output folder).
    pub dataset: &'a Path,
    /// Prefix of its sample names in the composed set (keeps sources apart).
    pub tag: &'a str,
    /// Which of its labels are used.
    pub what: Compose,
}

fn link(src: &Path, dst: &Path) -> Result<()> {
    if dst.exists() {
        std::fs::remove_file(dst).with_context(|| format!("removing {}", dst.display()))?;
    }
    if std::fs::hard_link(src, dst).is_err() {
        std::fs::copy(src, dst)
            .with_context(|| format!("copying {} to {}", src.display(), dst.display()))?;
    }
    Ok(())
}

/// What [`compose`] wrote, and what it left out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Composed {
    /// Training samples with lidar masks.
    pub projected: usize,
    /// Training samples with dense masks.
    pub dense: usize,
    /// Validation frames (each with its dense mask).
    pub val: usize,
    /// Frames that were to give a lidar sample but have no lidar masks (the projector found
    /// no point in their image): no lidar sample.
    pub no_lidar: usize,
    /// Frames of a [`Compose::Both`] source, or validation frames, without a dense mask (a
    /// drive annotated in part): no dense sample, not validated.
    pub no_gt: usize,
}

impl Composed {
    /// Training samples in all.
    pub fn train(&self) -> usize {
        self.projected + self.dense
    }

    /// One line for the CLI: what went in, and what was left out.
    pub fn describe(&self, out: &Path) -> String {
        let mut s = format!(
            "{}: {} training samples ({} lidar, {} dense), {} validation frames",
            out.display(),
            self.train(),
            self.projected,
            self.dense,
            self.val
        );
        if self.no_lidar > 0 {
            s += &format!("; {} frames without lidar masks left out", self.no_lidar);
        }
        if self.no_gt > 0 {
            s += &format!("; {} frames without a dense mask left out", self.no_gt);
        }
        s
    }
}

/// Writes the training dataset `out` from the projected datasets `sources` (their `gt/` the
/// dense masks) and the validation dataset `val` (images and `gt/`, all marked `val` in the
/// manifest, so the trainer validates on them and never trains on them). Without `val`, the
/// frames the sources' manifests mark `val` validate instead. Files are hard links (copies
/// where linking fails).
///
/// A frame without lidar masks gives no lidar sample, and one without a dense mask no dense
/// sample of a [`Compose::Both`] source and no validation; both are counted in the result. A
/// [`Compose::Dense`] source must have every frame's dense mask (an error names the frame).
pub fn compose(out: &Path, sources: &[Source], val: Option<&Path>) -> Result<Composed> {
    for sub in ["images", "road", "points", "gt"] {
        std::fs::create_dir_all(out.join(sub))
            .with_context(|| format!("creating {}", out.join(sub).display()))?;
    }
    let ext = |p: &Path| {
        p.extension()
            .map(|e| e.to_string_lossy().to_string())
            .unwrap_or_else(|| "png".into())
    };
    // Links a frame's image under `name` and records the sample.
    let mut samples = Vec::new();
    let mut add = |f: &trainer::data::Frame, name: &str, split: &str, supervision: &str| {
        link(
            &f.image,
            &out.join("images").join(format!("{name}.{}", ext(&f.image))),
        )?;
        samples.push(serde_json::json!({"name": name, "split": split, "supervision": supervision}));
        anyhow::Ok(())
    };
    let mut done = Composed::default();
    let mut va_frames = match val {
        Some(v) => trainer::data::Dataset::open(v)?.frames,
        None => Vec::new(),
    };
    for src in sources {
        let tr = trainer::data::Dataset::open(src.dataset)?;
        let (tr_frames, manifest_val): (Vec<_>, Vec<_>) = tr
            .frames
            .into_iter()
            .partition(|f| val.is_some() || f.split.as_deref() != Some("val"));
        va_frames.extend(manifest_val);
        for f in &tr_frames {
            let name = format!("{}{}", src.tag, f.name);
            if matches!(src.what, Compose::Projected | Compose::Both) {
                if let (Some(r), Some(p)) = (&f.road, &f.points) {
                    add(f, &name, "train", "projected")?;
                    link(r, &out.join("road").join(format!("{name}.png")))?;
                    link(p, &out.join("points").join(format!("{name}.png")))?;
                    done.projected += 1;
                } else {
                    done.no_lidar += 1;
                }
            }
            if matches!(src.what, Compose::Dense | Compose::Both) {
                let dn = if src.what == Compose::Both {
                    format!("{name}_2d")
                } else {
                    name.clone()
                };
                match &f.gt {
                    Some(g) => {
                        add(f, &dn, "train", "dense")?;
                        link(g, &out.join("gt").join(format!("{dn}.png")))?;
                        done.dense += 1;
                    }
                    None if src.what == Compose::Dense => anyhow::bail!(
                        "{}: frame {} has no gt/ mask",
                        src.dataset.display(),
                        f.name
                    ),
                    None => done.no_gt += 1,
                }
            }
        }
    }
    for f in &va_frames {
        let Some(g) = &f.gt else {
            done.no_gt += 1;
            continue;
        };
        let name = format!("v{}", f.name);
        add(f, &name, "val", "dense")?;
        link(g, &out.join("gt").join(format!("{name}.png")))?;
        done.val += 1;
    }
    let manifest = serde_json::json!({
        "composed_from": {
            "train": sources.iter().map(|s| serde_json::json!({
                "dataset": s.dataset.display().to_string(),
                "tag": s.tag,
                "labels": format!("{:?}", s.what).to_lowercase(),
            })).collect::<Vec<_>>(),
            "val": val.map(|v| v.display().to_string()),
        },
        "samples": samples,
        "left_out": {"no_lidar_masks": done.no_lidar, "no_dense_mask": done.no_gt},
    });
    write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;
    Ok(done)
}

/// Trains (or, after an interruption, resumes; or, when its `last.safetensors` records all
/// epochs done, just reads back) the run `run` on `data`. Returns every epoch's metrics.
pub fn train_model(
    data: &Path,
    run: &Path,
    params: &TrainParams,
    what: &str,
) -> Result<Vec<EpochMetrics>> {
    let metrics = run.join(train::METRICS);
    // Finished is what the committed checkpoint records, not the metrics lines: a kill after
    // an epoch's line and before its checkpoint leaves one line too many.
    let committed = train::recover(run).with_context(|| format!("training {}", run.display()))?;
    if committed
        .as_ref()
        .is_some_and(|m| m.epochs_done >= params.epochs)
    {
        return Ok(train::read_metrics(&metrics)?);
    }
    let resume = committed.is_some();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let mut done_steps = 0u64;
    let what = what.to_string();
    train::train(data, run, params, resume, &mut |ev| match ev {
        Event::Start {
            start_epoch,
            epochs,
            steps_per_epoch,
            ..
        } => {
            let b = crate::ui::progress((epochs * steps_per_epoch) as u64, &what);
            done_steps = (start_epoch * steps_per_epoch) as u64;
            b.set_position(done_steps);
            bar = Some(b);
        }
        Event::Step { loss, .. } => {
            if let Some(b) = &bar {
                b.inc(1);
                b.set_message(format!("loss {loss:.4}"));
            }
        }
        Event::Epoch(m) => {
            if let (Some(b), Some(v)) = (&bar, &m.val) {
                b.set_message(format!("epoch {} val IoU {:.3}", m.epoch + 1, v.iou_mean));
            }
        }
    })
    .with_context(|| format!("training {}", run.display()))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(train::read_metrics(&metrics)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn self_check_warnings_are_counted_per_frame_and_per_name() {
        let w = |n: &[&str]| n.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let frames = [w(&[]), w(&["no_road", "ground_share_low"]), w(&["no_road"])];
        let line = self_check_warning(frames.iter(), Path::new("out")).unwrap();
        assert!(
            line.contains("warned on 2 frames (ground_share_low: 1, no_road: 2) of out"),
            "{line}"
        );
        assert!(self_check_warning([w(&[])].iter(), Path::new("out")).is_none());
    }

    #[test]
    fn compose_leaves_out_frames_without_masks_and_counts_them() {
        // A drive annotated in part: frame 1 has no dense mask, frame 2 no lidar masks (the
        // projector found no point in it). Validation drive: frame 0 lacks its mask.
        let tmp = tempfile::tempdir().unwrap();
        let (a, v) = (tmp.path().join("a"), tmp.path().join("v"));
        trainer::synthetic::write_dataset(&a, 5, 1).unwrap();
        trainer::synthetic::write_dataset(&v, 3, 2).unwrap();
        let f = |i: usize| format!("{i:06}_image_2.png");
        std::fs::remove_file(a.join("gt").join(f(1))).unwrap();
        std::fs::remove_file(a.join("road").join(f(2))).unwrap();
        std::fs::remove_file(a.join("points").join(f(2))).unwrap();
        std::fs::remove_file(v.join("gt").join(f(0))).unwrap();
        let src = |what| Source {
            dataset: &a,
            tag: "t",
            what,
        };
        let out = tmp.path().join("both");
        let c = compose(&out, &[src(Compose::Both)], Some(&v)).unwrap();
        assert_eq!(
            c,
            Composed {
                projected: 4,
                dense: 4,
                val: 2,
                no_lidar: 1,
                no_gt: 2,
            }
        );
        let d = c.describe(&out);
        assert!(
            d.contains("8 training samples (4 lidar, 4 dense), 2 validation frames"),
            "{d}"
        );
        assert!(d.contains("1 frames without lidar masks"), "{d}");
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
        let names: Vec<&str> = m["samples"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["name"].as_str().unwrap())
            .collect();
        assert_eq!(names.len(), 10);
        assert!(names.contains(&"t000001_image_2"));
        assert!(!names.contains(&"t000001_image_2_2d"));
        assert!(names.contains(&"t000002_image_2_2d"));
        assert!(!names.contains(&"t000002_image_2"));
        assert!(!names.contains(&"v000000_image_2"));
        assert_eq!(m["left_out"]["no_dense_mask"], 2);
        // The trainer reads the composed set back: one frame per sample, 2 validating.
        let ds = trainer::data::Dataset::open(&out).unwrap();
        assert_eq!(ds.frames.len(), 10);
        let val_frames = ds
            .frames
            .iter()
            .filter(|f| f.split.as_deref() == Some("val"));
        assert_eq!(val_frames.count(), 2);
        // A 2D-only set needs every mask: the error names the dataset and the frame.
        let e = compose(&tmp.path().join("dense"), &[src(Compose::Dense)], None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("000001_image_2") && e.contains(&a.display().to_string()),
            "{e}"
        );
    }

    #[test]
    fn a_run_killed_after_its_last_metrics_line_is_not_taken_as_finished() {
        // Two epochs asked; the kill fell after epoch 2's metrics line and before its
        // checkpoint: two lines, a checkpoint of one epoch. train_model must resume.
        let tmp = tempfile::tempdir().unwrap();
        let data = tmp.path().join("data");
        trainer::synthetic::write_dataset(&data, 6, 5).unwrap();
        let run = tmp.path().join("run");
        let mut p = TrainParams {
            epochs: 1,
            batch: 4,
            overlays: 0,
            ..Default::default()
        };
        p.model.encoder = trainer::pspnet::Encoder::Resnet18;
        p.model.psp_channels = 32;
        (p.data.width, p.data.height, p.data.workers) = (64, 32, 1);
        train::train(&data, &run, &p, false, &mut |_| {}).unwrap();
        let metrics = run.join(train::METRICS);
        let line1 = std::fs::read_to_string(&metrics).unwrap();
        let line2 = line1.replacen("\"epoch\":0,", "\"epoch\":1,", 1);
        std::fs::write(&metrics, format!("{line1}{line2}")).unwrap();
        p.epochs = 2;
        let got = train_model(&data, &run, &p, "train").unwrap();
        assert_eq!(got.len(), 2);
        let last = trainer::checkpoint::read_meta(&run.join(train::LAST)).unwrap();
        assert_eq!(last.epochs_done, 2, "the stage was taken as finished");
        let text = std::fs::read_to_string(&metrics).unwrap();
        assert!(
            text.starts_with(&line1) && !text.ends_with(&line2),
            "{text}"
        );
    }
}
