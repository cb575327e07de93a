//! `roadlabel tune --scans DIR --labels DIR --out FILE.toml`: search the labeller's params.

use anyhow::Result;
use autolabel::io;
use autolabel::label::tune::{tune, TuneOptions, TunedScores};
use std::path::PathBuf;

/// Tune the labeller's params on labelled frames (seeded random search, then local
/// refinement), maximising the mean of road and ground F1 with every third frame held out for validation.
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel tune --scans ../shared/data/semantickitti/sequences/00/velodyne \\\n    \
--labels ../shared/data/semantickitti/sequences/00/labels --out tuned.toml --trials 40 --seed 1"
)]
pub struct Args {
    /// Folder of scans (or a sequence folder holding `velodyne/`).
    #[arg(long)]
    pub scans: PathBuf,
    /// Folder of ground-truth .label files; scans without one are ignored.
    #[arg(long)]
    pub labels: PathBuf,
    /// Sensor preset to start from.
    #[arg(long, default_value = "hdl-64e", value_parser = super::sensor_name)]
    pub sensor: String,
    /// TOML file overriding the preset before tuning.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where to write the tuned params (TOML).
    #[arg(long)]
    pub out: PathBuf,
    /// Random-search trials.
    #[arg(long, default_value_t = 60)]
    pub trials: u32,
    /// Local refinement rounds.
    #[arg(long, default_value_t = 4)]
    pub refine: u32,
    /// Seed of the search.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

fn line(what: &str, s: &TunedScores) {
    let (t, v) = (s.train.road.prf(), s.validation.road.prf());
    let (tg, vg) = (s.train.ground.prf(), s.validation.ground.prf());
    println!(
        "{what:<8} train road F1 {:6.2} (P {:6.2} R {:6.2}) ground F1 {:6.2} | validation road F1 {:6.2} (P {:6.2} R {:6.2}) ground F1 {:6.2}",
        t.f1, t.precision, t.recall, tg.f1, v.f1, v.precision, v.recall, vg.f1
    );
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let start = super::label::load_params(&args.sensor, args.config.as_deref())?;
    let scans = super::label::list_scans(&args.scans)?;
    let mut frames = Vec::new();
    for s in &scans {
        let l = args
            .labels
            .join(format!("{}.label", super::label::frame_name(s)));
        if !l.is_file() {
            continue;
        }
        let cloud = io::read_cloud(s)?;
        let truth = io::labels::read_labels(&l)?;
        if truth.len() != cloud.len() {
            anyhow::bail!(
                "{} has {} labels for {} points in {}",
                l.display(),
                truth.len(),
                cloud.len(),
                s.display()
            );
        }
        frames.push((cloud, truth));
    }
    if frames.is_empty() {
        anyhow::bail!(
            "no scan in {} has a label file in {}",
            args.scans.display(),
            args.labels.display()
        );
    }
    let opt = TuneOptions {
        trials: args.trials,
        refine_rounds: args.refine,
        seed: args.seed,
        ..Default::default()
    };
    let r = tune(&frames, &start, &opt)?;
    println!(
        "{} frames ({} held out), {} evaluations",
        frames.len(),
        frames.len() / 3,
        r.evaluations
    );
    line("start", &r.start);
    line("tuned", &r.tuned);
    crate::fsutil::write_atomic(&args.out, r.params.to_toml_string().as_bytes())?;
    println!("wrote {}", args.out.display());
    Ok(())
}
