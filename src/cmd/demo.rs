//! `roadlabel demo`: the paper's experiment end to end on simulated drives, with no manual
//! label anywhere. Three drives are simulated, each with its own seed and road layout: the
//! training drive (the "annotated" one: its dense masks stand for manual 2D labels), a lidar
//! drive nobody annotated, and the validation drive. Every scan is auto-labelled by
//! `autolabel` (the simulator's lidar classes only score the labeller) and projected by
//! `projector`. Three models are trained with one step budget and scored on the validation
//! drive's dense masks: 2D only (the training drive's masks), projected only (the training
//! drive's auto-labels: the same frames, so the two differ only in their labels) and mix (the
//! training drive's masks plus the lidar drive's auto-labels, as in the paper's mixing, where
//! lidar-labelled frames are added to the 2D-labelled ones).
//!
//! Output folder: `config.toml` (the effective [`DemoConfig`]), `stages.json` (finished stages:
//! a rerun skips them; an interrupted training resumes), `results.md`, `results.json`,
//! `curves.png`, `montage.png`, `sweep.png` (with `--sweep`), and one sub-folder per stage:
//! `sim/{train,lidar,val}` (drives, with `scene.toml`), `labels/{train,lidar,val}` (labels,
//! `stats/`, `ply/`, `config.toml`, `summary.json` as `roadlabel label` writes them, `scores.json`
//! with the labeller's scores), `dataset/{train,lidar,val}`
//! (projected), `sets/{2d,proj,mix}` (the composed training sets), `runs/<model>` (each
//! training run) and `eval/<model>.json`.

mod report;

use crate::chain::{
    compose, label_drive, open_drive, project_drive, projection_neighbours, simulate_drive,
    train_model, Compose, LabelSummary, Source,
};

use crate::chain::stages::{write_atomic, Stages};
use anyhow::{bail, Context, Result};
use report::ModelRow;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::Instant;
use trainer::data::Dataset;
use trainer::pspnet::Encoder;
use trainer::train::TrainParams;

/// Run the paper's experiment on simulated drives: auto-label, project, train 2D-only /
/// projected-only / mixed models, compare on held-out dense ground truth.
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel demo                 (default size, 3 training seeds per model, under 20 minutes on 2 cores)\n  \
roadlabel demo --quick --out runs/quick   (under 4 minutes; what CI runs)\n  \
roadlabel demo --sweep          (adds 2D fractions 0, 0.25 and 0.5 on top of the lidar drive)\n  \
roadlabel demo --quick --print-config   (the effective config, every field with its value)\n\n\
Writes DIR/results.md, results.json, curves.png, montage.png (sweep.png with --sweep) and each\n\
stage's output in sub-folders. A rerun skips the stages recorded in DIR/stages.json."
)]
pub struct Args {
    /// Small and fast (CI): fewer frames and epochs.
    #[arg(long)]
    pub quick: bool,
    /// Also train the mixing sweep (2D fractions of `sweep_fractions`) and draw sweep.png.
    #[arg(long)]
    pub sweep: bool,
    /// Output folder.
    #[arg(long, default_value = "runs/demo")]
    pub out: PathBuf,
    /// TOML file overriding fields of the demo's config (see DIR/config.toml for them all).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the effective config (defaults, `--quick`, `--config` applied) as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Label and project the training and lidar drives' scans with their K neighbours on
    /// either side (overrides the config's `accumulate`).
    #[arg(long)]
    pub accumulate: Option<usize>,
}

/// Everything the demo is configured by (written to `DIR/config.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DemoConfig {
    /// Frames of the training drive, the one whose dense masks stand for manual 2D labels
    /// (count). Default 48; `--quick` 16.
    pub train_frames: usize,
    /// Frames of the lidar drive, which nobody annotated: only its auto-labels train (the mix
    /// and the sweep) (count). Default 48; `--quick` 16.
    pub lidar_frames: usize,
    /// Frames of the validation drive (count). Default 16; `--quick` 8.
    pub val_frames: usize,
    /// Scene seed of the training drive. Default 1.
    pub train_seed: u64,
    /// Scene seed of the validation drive (another road layout). Default 2.
    pub val_seed: u64,
    /// Scene seed of the lidar drive (a third road layout). Default 3.
    pub lidar_seed: u64,
    /// Simulated lidar and labeller preset. Default `hdl-64e`.
    pub sensor: String,
    /// Camera image size `[width, height]`, pixels. Default `[320, 96]`.
    pub image: [u32; 2],
    /// Distance driven between frames, metres (sets the frame rate at the simulator's speed).
    /// Default 8.
    pub frame_spacing_m: f64,
    /// Network input size `[width, height]`, pixels (multiples of 32). Default `[320, 96]`.
    pub net: [u32; 2],
    /// Encoder: resnet18, resnet34 or resnet50. Default `resnet18`.
    pub encoder: String,
    /// Epochs of the projected-only model; its step count is the budget of every model
    /// (others run `round(budget / their steps per epoch)` epochs). Default 24; `--quick` 10.
    pub epochs: usize,
    /// Warm-up of the projected-only model, epochs (others: the same number of steps).
    /// Default 1.
    pub warmup_epochs: f64,
    /// Learning rate at the last step as a fraction of the peak (linear decay). Default 0.5
    /// (the trainer's; 0.05 measured no better on the default demo).
    pub final_lr_factor: f64,
    /// Images per step. Default 4.
    pub batch: usize,
    /// Peak learning rate. Default 0.001.
    pub lr: f64,
    /// Training seed (same for every model). Default 0.
    pub seed: u64,
    /// Training runs per model, with seeds `seed`, `seed + 1`, ...: the table reports the mean
    /// per-image IoU ± its standard deviation over the runs, and the floors use the means
    /// (every run's scores are in results.json). Default 3; `--quick` 1.
    pub repeats: usize,
    /// Validation frames in the montage (count, spread over the drive). Default 4.
    pub montage_frames: usize,
    /// Labelled training scans written as coloured PLY (the first N by name). Default 8.
    pub ply_frames: usize,
    /// Probability of a parking lane along a road side, overriding the simulator's (0..1;
    /// parking bays are void in the dense masks: not scored, not trained). Default none: the
    /// simulator's own.
    pub parking_probability: Option<f64>,
    /// Where the projected samples' random negatives go (`top-half`, the reference, or
    /// `above-horizon`: above each column's highest lidar point). Default `top-half`.
    pub negatives: trainer::data::Negatives,
    /// 2D fractions of the `--sweep`: that share of the training drive's dense masks on top of
    /// the lidar drive's auto-labels (each 0..1; 1 is the mix model). Default `[0, 0.25, 0.5, 1]`.
    pub sweep_fractions: Vec<f64>,
    /// Scans on either side that each scan of the training and lidar drives is labelled and
    /// projected with (`label --accumulate K`, `project --accumulate K`, by the simulated
    /// poses); the validation drive is scored on its dense masks and not affected. Default 0:
    /// scan by scan.
    pub accumulate: usize,
}

impl Default for DemoConfig {
    fn default() -> Self {
        Self {
            train_frames: 48,
            lidar_frames: 48,
            val_frames: 16,
            train_seed: 1,
            val_seed: 2,
            lidar_seed: 3,
            sensor: "hdl-64e".into(),
            image: [320, 96],
            frame_spacing_m: 8.0,
            net: [320, 96],
            encoder: "resnet18".into(),
            epochs: 24,
            warmup_epochs: 1.0,
            final_lr_factor: 0.5,
            batch: 4,
            lr: 1e-3,
            seed: 0,
            repeats: 3,
            montage_frames: 4,
            ply_frames: 8,
            parking_probability: None,
            negatives: trainer::data::Negatives::TopHalf,
            sweep_fractions: vec![0.0, 0.25, 0.5, 1.0],
            accumulate: 0,
        }
    }
}

impl DemoConfig {
    /// The `--quick` config (CI): fewer frames and epochs.
    pub fn quick() -> Self {
        Self {
            train_frames: 16,
            lidar_frames: 16,
            val_frames: 8,
            epochs: 10,
            ply_frames: 4,
            montage_frames: 3,
            repeats: 1,
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<()> {
        if self.train_frames == 0 || self.val_frames == 0 || self.lidar_frames == 0 {
            return Err(super::usage::usage(
                "demo config: train_frames, lidar_frames and val_frames must be at least 1",
            ));
        }
        if self.frame_spacing_m.is_nan() || self.frame_spacing_m <= 0.0 {
            return Err(super::usage::usage(format!(
                "demo config: frame_spacing_m = {} must be > 0",
                self.frame_spacing_m
            )));
        }
        if Encoder::parse(&self.encoder).is_none() {
            return Err(super::usage::usage(format!(
                "demo config: encoder `{}`: expected resnet18, resnet34 or resnet50",
                self.encoder
            )));
        }
        if self.epochs == 0 || self.batch == 0 || self.repeats == 0 {
            return Err(super::usage::usage(
                "demo config: epochs, batch and repeats must be at least 1",
            ));
        }
        let accumulate = autolabel::accumulate::AccumulateParams {
            scans: self.accumulate,
            ..Default::default()
        };
        accumulate.validate()?;
        if let Some(f) = self
            .sweep_fractions
            .iter()
            .find(|f| !(0.0..=1.0).contains(*f))
        {
            return Err(super::usage::usage(format!(
                "demo config: sweep fraction {f} must be in [0, 1]"
            )));
        }
        Ok(())
    }

    fn scene(&self, seed: u64, frames: usize) -> simulate::SceneParams {
        let mut p = simulate::SceneParams {
            seed,
            frames,
            ..Default::default()
        };
        if p.lidar.sensor != self.sensor {
            p.lidar.sensor = self.sensor.clone();
            p.lidar.elevations_deg = None;
            p.lidar.azimuth_steps = None;
            p.lidar.max_range = None;
            p.lidar.range_noise = None;
        }
        p.camera.width = self.image[0];
        p.camera.height = self.image[1];
        p.camera.intrinsics = None;
        p.ego.frame_rate = p.ego.speed / self.frame_spacing_m;
        if let Some(v) = self.parking_probability {
            p.road.parking_probability = v;
        }
        p
    }

    /// Training params of a model with `samples` training samples per epoch, given the
    /// projected-only model's `ref_samples`: same step budget, warm-up steps, seed and size.
    pub fn train_params(&self, samples: usize, ref_samples: usize, mix_2d: f64) -> TrainParams {
        let mut p = TrainParams::default();
        let spe_ref = ref_samples.div_ceil(self.batch).max(1) as f64;
        let spe = samples.div_ceil(self.batch).max(1) as f64;
        let budget = self.epochs as f64 * spe_ref;
        p.epochs = ((budget / spe).round() as usize).max(1);
        p.warmup_epochs = self.warmup_epochs * spe_ref / spe;
        p.final_lr_factor = self.final_lr_factor;
        p.batch = self.batch;
        p.seed = self.seed;
        p.adam.lr = self.lr;
        p.overlays = 1;
        p.model.encoder = Encoder::parse(&self.encoder).unwrap_or(Encoder::Resnet18);
        p.data.width = self.net[0];
        p.data.height = self.net[1];
        p.data.mix_2d = mix_2d;
        p.data.negatives = self.negatives;
        p
    }
}

/// One model of the experiment.
struct Spec {
    key: String,
    label: String,
    set: &'static str,
    mix_2d: f64,
    fraction: Option<f64>,
}

fn specs(cfg: &DemoConfig, sweep: bool) -> Vec<Spec> {
    let mut v = vec![
        Spec {
            key: "2d".into(),
            label: "2D only (dense simulated gt)".into(),
            set: "2d",
            mix_2d: 1.0,
            fraction: None,
        },
        Spec {
            key: "proj".into(),
            label: "Projected only (auto-labels)".into(),
            set: "proj",
            mix_2d: 0.0,
            fraction: None,
        },
        Spec {
            key: "mix".into(),
            label: "Mix (2D + lidar drive's auto-labels)".into(),
            set: "mix",
            mix_2d: 1.0,
            fraction: Some(1.0),
        },
    ];
    if sweep {
        for &f in &cfg.sweep_fractions {
            if (0.0..1.0).contains(&f) {
                v.push(Spec {
                    key: format!("mix-{f}"),
                    label: if f == 0.0 {
                        "Lidar drive's auto-labels only".into()
                    } else {
                        format!("Lidar drive's auto-labels + {:.0}% of 2D", 100.0 * f)
                    },
                    set: "mix",
                    mix_2d: f,
                    fraction: Some(f),
                });
            }
        }
    }
    v
}

/// Runs `f` as stage `name` unless `stages.json` records it; records it after.
fn stage(st: &mut Stages, name: &str, f: impl FnOnce() -> Result<()>) -> Result<()> {
    if st.is_done(name) {
        eprintln!("{name}: done before, skipped");
        return Ok(());
    }
    let t0 = Instant::now();
    f().with_context(|| format!("stage {name}"))?;
    let dt = t0.elapsed().as_secs_f64();
    eprintln!("{name}: {dt:.1} s");
    st.finish(name, dt)
}

/// Run the subcommand.
/// The demo's config: the defaults (or `--quick`'s), with `--config`'s fields over them,
/// validated. A wrong file or value is a usage error.
fn effective_config(a: &Args) -> Result<DemoConfig> {
    let mut cfg = if a.quick {
        DemoConfig::quick()
    } else {
        DemoConfig::default()
    };
    if let Some(c) = &a.config {
        let text =
            std::fs::read_to_string(c).with_context(|| format!("reading {}", c.display()))?;
        let over: toml::Table = toml::from_str(&text)
            .map_err(|e| super::usage::usage(format!("{}: invalid TOML: {e}", c.display())))?;
        let mut base = toml::Table::try_from(&cfg)?;
        // Every field name, the optional ones included.
        let known = toml::Table::try_from(DemoConfig {
            parking_probability: Some(0.0),
            ..DemoConfig::default()
        })?;
        for (k, v) in over {
            if !known.contains_key(&k) {
                return Err(super::usage::usage(format!(
                    "{}: unknown demo config field `{k}`",
                    c.display()
                )));
            }
            base.insert(k, v);
        }
        cfg = base
            .try_into()
            .map_err(|e| super::usage::usage(format!("{}: bad demo config: {e}", c.display())))?;
    }
    if let Some(k) = a.accumulate {
        cfg.accumulate = k;
    }
    cfg.validate()?;
    Ok(cfg)
}

pub fn run(a: Args) -> Result<()> {
    let t_all = Instant::now();
    let cfg = effective_config(&a)?;
    if a.print_config {
        print!("{}", toml::to_string_pretty(&cfg)?);
        return Ok(());
    }
    let out = a.out.clone();
    let _lock = crate::fsutil::lock_folder(&out)?;
    crate::ui::watch_interrupts()?;
    let cfg_path = out.join("config.toml");
    let cfg_text = toml::to_string(&cfg)?;
    if cfg_path.is_file() {
        let old = std::fs::read_to_string(&cfg_path)?;
        if toml::from_str::<DemoConfig>(&old).ok().as_ref() != Some(&cfg) {
            bail!(
                "{} holds a demo run with another config: use another --out, or delete the folder",
                out.display()
            );
        }
    }
    write_atomic(&cfg_path, cfg_text.as_bytes())?;
    let mut st = Stages::load(&out)?;
    let drive = |w: &str| out.join("sim").join(w).join("sequences/00");

    for (w, seed, n) in [
        ("train", cfg.train_seed, cfg.train_frames),
        ("lidar", cfg.lidar_seed, cfg.lidar_frames),
        ("val", cfg.val_seed, cfg.val_frames),
    ] {
        stage(&mut st, &format!("simulate-{w}"), || {
            simulate_drive(
                &cfg.scene(seed, n),
                &out.join("sim").join(w),
                &format!("sim {w}"),
            )
        })?;
    }
    let lparams = crate::cmd::label::load_params(&cfg.sensor, None)?;
    // The training and lidar drives' scans with their neighbours, when asked.
    let accumulate = |w: &str| if w == "val" { 0 } else { cfg.accumulate };
    for (w, ply) in [("train", cfg.ply_frames), ("lidar", 0), ("val", 0)] {
        stage(&mut st, &format!("label-{w}"), || {
            let mut lparams = lparams.clone();
            crate::cmd::label::set_accumulate(&mut lparams, accumulate(w))?;
            let s = label_drive(
                open_drive(&drive(w))?.as_ref(),
                (&cfg.sensor, &lparams),
                &out.join("labels").join(w),
                ply,
                Some(&drive(w).join("labels")),
            )?;
            // The demo's drives are simulated: a frame that fails to label is a defect, and
            // the demo stops there (`roadlabel run` goes on with the other frames).
            if !s.failed.is_empty() {
                bail!(
                    "{} frames of the simulated {w} drive failed to label ({})",
                    s.failed.len(),
                    s.failed.join(", ")
                );
            }
            if let Some(r) = s.road_prf {
                eprintln!(
                    "autolabel on the {w} drive: road precision {:.1}%, recall {:.1}%",
                    r.precision, r.recall
                );
            }
            Ok(())
        })?;
    }
    let pparams = projector::ProjectParams::default();
    for w in ["train", "lidar", "val"] {
        stage(&mut st, &format!("project-{w}"), || {
            let d = open_drive(&drive(w))?;
            let min_range = lparams.accumulate.min_range_m;
            let neighbours = projection_neighbours(d.as_ref(), accumulate(w), min_range)?;
            project_drive(
                d.as_ref(),
                &out.join("labels").join(w).join("labels"),
                &drive(w).join("calib.txt"),
                &out.join("dataset").join(w),
                &pparams,
                0,
                &format!("proj {w}"),
                &[],
                neighbours,
            )
            .map(|_| ())
        })?;
    }
    let (ds_train, ds_lidar, ds_val) = (
        out.join("dataset/train"),
        out.join("dataset/lidar"),
        out.join("dataset/val"),
    );
    stage(&mut st, "compose", || {
        let src = |dataset, tag, what| Source { dataset, tag, what };
        let dense = src(&ds_train, "t", Compose::Dense);
        for (name, sources) in [
            ("2d", vec![dense]),
            ("proj", vec![src(&ds_train, "t", Compose::Projected)]),
            ("mix", vec![dense, src(&ds_lidar, "l", Compose::Projected)]),
        ] {
            let dir = out.join("sets").join(name);
            if dir.exists() {
                std::fs::remove_dir_all(&dir)
                    .with_context(|| format!("clearing {}", dir.display()))?;
            }
            println!("{}", compose(&dir, &sources, Some(&ds_val))?.describe(&dir));
        }
        Ok(())
    })?;
    let samples_of = |set: &str| -> Result<usize> {
        let ds = Dataset::open(&out.join("sets").join(set))?;
        let (tr, _) = ds.split(0.2, cfg.seed);
        Ok(ds.supervision(&tr, 1.0, cfg.seed).len())
    };
    let ref_samples = samples_of("proj")?;
    let specs = specs(&cfg, a.sweep);
    let mut rows = Vec::new();
    let val = Dataset::open(&ds_val)?;
    let mut models = Vec::new();
    for s in &specs {
        let data = out.join("sets").join(s.set);
        let ds = Dataset::open(&data)?;
        let (tr, _) = ds.split(0.2, cfg.seed);
        let samples = ds.supervision(&tr, s.mix_2d, cfg.seed).len();
        let mut first = None;
        let mut runs = Vec::new();
        for r in 0..cfg.repeats {
            let seed = cfg.seed + r as u64;
            let mut tp = cfg.train_params(samples, ref_samples, s.mix_2d);
            tp.seed = seed;
            // The first run keeps the plain names; further seeds get a suffix.
            let key = if r == 0 {
                s.key.clone()
            } else {
                format!("{}-seed{seed}", s.key)
            };
            let run = out.join("runs").join(&key);
            stage(&mut st, &format!("train-{key}"), || {
                train_model(&data, &run, &tp, &key).map(|_| ())
            })?;
            let (model, ev) = report::evaluate_run(&run, &val)?;
            write_atomic(
                &out.join("eval").join(format!("{key}.json")),
                serde_json::to_string_pretty(&ev)?.as_bytes(),
            )?;
            runs.push(report::RunScores {
                seed,
                scores: ev.scores,
                scores_void_as_not_road: ev.scores_void_as_not_road,
            });
            if r == 0 {
                let metrics = trainer::train::read_metrics(&run.join("metrics.jsonl"))?;
                first = Some((model, ev, metrics));
            }
        }
        let Some((model, ev, metrics)) = first else {
            bail!("demo config: repeats must be at least 1");
        };
        rows.push(ModelRow::new(
            &s.key, &s.label, s.fraction, samples, cfg.batch, &metrics, ev, runs,
        ));
        if models.len() < 3 {
            models.push(model);
        }
    }
    let t_report = Instant::now();
    let main: Vec<&ModelRow> = rows.iter().take(3).collect();
    let baselines = report::baselines(&val, &Dataset::open(&out.join("sets/2d"))?)?;
    report::curves_png(&main, &out.join("curves.png"))?;
    let with_gt: Vec<usize> = (0..val.frames.len())
        .filter(|&i| val.frames[i].gt.is_some())
        .collect();
    let k = cfg.montage_frames.min(with_gt.len()).max(1);
    let pick: Vec<usize> = (0..k)
        .map(|j| with_gt[(j * with_gt.len()) / k + with_gt.len() / (2 * k)])
        .collect();
    let mrefs: Vec<&trainer::eval::Model> = models.iter().collect();
    report::montage_png(&val, &pick, &mrefs, &out.join("montage.png"))?;
    let mut sweep_rows: Vec<&ModelRow> = rows
        .iter()
        .filter(|r| r.fraction_2d.is_some() && (a.sweep || r.key != "mix"))
        .filter(|r| cfg.sweep_fractions.contains(&r.fraction_2d.unwrap_or(-1.0)))
        .collect();
    sweep_rows.sort_by(|x, y| {
        x.fraction_2d
            .partial_cmp(&y.fraction_2d)
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    if a.sweep {
        report::sweep_png(&sweep_rows, &rows[0], &out.join("sweep.png"))?;
    }

    let (d2, pr, mx) = (&rows[0].scores, &rows[1].scores, &rows[2].scores);
    let gap = 100.0 * (d2.iou_mean - pr.iou_mean);
    let mix_delta = 100.0 * (mx.iou_mean - d2.iou_mean);
    let label_train: LabelSummary = serde_json::from_str(
        &std::fs::read_to_string(out.join("labels/train/scores.json"))
            .context("reading labels/train/scores.json")?,
    )
    .unwrap_or(LabelSummary {
        frames: 0,
        road: 0,
        points: 0,
        scores: None,
        road_prf: None,
        ground_prf: None,
        failed: Vec::new(),
    });
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(ds_train.join("manifest.json"))
            .context("reading dataset/train/manifest.json")?,
    )?;
    let mut md = format!(
        "# roadlabel demo{}\n\nRoad IoU on the {} frames of the validation drive (seed {}, dense simulated \
         road masks), last checkpoint (moving average of the weights) of each model, threshold 0.5. \
         Training drive: {} frames (seed {}), its dense masks training 2D only and mix, its \
         auto-labels projected only; lidar drive: {} frames (seed {}), its auto-labels added in the \
         mix; every scan auto-labelled by `autolabel` ({} preset); every model {} steps of {} images \
         at {}x{}, {}, {}.\n\n",
        if a.quick { " (--quick)" } else { "" },
        d2.images,
        cfg.val_seed,
        cfg.train_frames,
        cfg.train_seed,
        cfg.lidar_frames,
        cfg.lidar_seed,
        cfg.sensor,
        rows[1].steps,
        cfg.batch,
        cfg.net[0],
        cfg.net[1],
        cfg.encoder,
        if cfg.repeats > 1 {
            format!(
                "training seeds {} to {} (every figure the mean over them; per-image IoU ± its \
                 standard deviation)",
                cfg.seed,
                cfg.seed + cfg.repeats as u64 - 1
            )
        } else {
            format!("training seed {}", cfg.seed)
        }
    );
    md += &report::table_md(&main);
    md += &format!(
        "\nProjected only is {gap:.2} points of per-image IoU behind 2D only (floor: within 3.0); \
         mix minus 2D only is {mix_delta:+.2} points (floor: >= -0.5).\n\nTrivial baselines: {}.\n",
        baselines
            .iter()
            .map(|(n, s)| format!(
                "{n} {:.2}% per image, {:.2}% pooled",
                100.0 * s.iou_mean,
                100.0 * s.iou_pooled
            ))
            .collect::<Vec<_>>()
            .join("; ")
    );
    if let Some(r) = &label_train.road_prf {
        md += &format!(
            "\nAuto-labels on the training scans against the simulator's classes: road precision {:.2}%, \
             recall {:.2}%, IoU {:.2}%.\n",
            r.precision, r.recall, r.iou
        );
    }
    if cfg.accumulate > 0 {
        md += &format!(
            "\nThe training and lidar drives' scans were labelled and projected with their {} \
             neighbouring scans on either side (`--accumulate {}`, by the simulated poses).\n",
            cfg.accumulate, cfg.accumulate
        );
    }
    if a.sweep {
        md += "\n## Mixing sweep (share of the training drive's 2D masks on top of the lidar drive's auto-labels)\n\n";
        md += &report::table_md(&sweep_rows);
    }
    md += "\nPictures: `curves.png` (top: validation IoU per epoch, axis 0..1; bottom: training loss; x: share of \
           the step budget; blue 2D only, orange projected only, green mix), `montage.png` (per validation frame: \
           image | 2D gt | projected auto-labelled points, road green | 2D only | projected only | mix; \
           green true positive, red false positive, blue missed)";
    md += if a.sweep {
        ", `sweep.png` (IoU per image green, pooled dark green, against the 2D fraction 0..1; blue lines: 2D only).\n"
    } else {
        ".\n"
    };
    let stage_secs: serde_json::Map<String, serde_json::Value> = st
        .done
        .iter()
        .map(|r| (r.name.clone(), serde_json::json!(r.seconds)))
        .collect();
    let json = serde_json::json!({
        "config": cfg,
        "quick": a.quick,
        "models": main,
        "sweep": if a.sweep { serde_json::to_value(&sweep_rows)? } else { serde_json::Value::Null },
        "baselines": baselines.iter().map(|(n, s)| serde_json::json!({"name": n, "scores": s})).collect::<Vec<_>>(),
        "floors": {
            "proj_behind_2d_points": gap,
            "proj_within_3_points": gap <= 3.0,
            "mix_minus_2d_points": mix_delta,
            "mix_at_least_2d_minus_0_5": mix_delta >= -0.5,
        },
        "autolabel_train": label_train,
        "projection_gt_agreement": manifest.get("gt_agreement"),
        "stage_seconds": stage_secs,
    });
    write_atomic(&out.join("results.md"), md.as_bytes())?;
    write_atomic(
        &out.join("results.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    eprintln!("report: {:.1} s", t_report.elapsed().as_secs_f64());
    println!("{}", report::table_md(&main));
    println!(
        "projected only {gap:.2} points behind 2D only; mix {mix_delta:+.2} points vs 2D only; baselines: {}",
        baselines
            .iter()
            .map(|(n, s)| format!("{n} {:.2}%", 100.0 * s.iou_mean))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "wrote {} (results.md, results.json, curves.png, montage.png{}) in {:.1} s",
        out.display(),
        if a.sweep { ", sweep.png" } else { "" },
        t_all.elapsed().as_secs_f64()
    );
    Ok(())
}
