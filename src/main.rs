//! `roadlabel`: the command-line front end. Every pipeline stage is a subcommand; the
//! libraries do the work, this binary owns stdout, progress bars and exit codes
//! (0 success, 1 the work failed, 2 bad usage, 130 interrupted by SIGINT / SIGTERM after the
//! frames in flight and the summary were written).

mod chain;
mod cmd;
mod fsutil;
mod ui;

use clap::{Parser, Subcommand};

/// Train camera road segmenters from automatic lidar labels, with no manual annotation.
#[derive(Parser)]
#[command(name = "roadlabel", version, about, long_about = None)]
struct Cli {
    /// Worker threads of every parallel stage (default: one per core, or RAYON_NUM_THREADS).
    #[arg(long, global = true, value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe scans, calibration files and drive folders.
    Info(cmd::info::Args),
    /// Convert a scan between formats (coloured PLY with --labels).
    Convert(cmd::convert::Args),
    /// Label lidar scans: road, other ground, not ground.
    Label(cmd::label::Args),
    /// Score predicted labels against SemanticKITTI ground truth.
    EvalLabels(cmd::eval_labels::Args),
    /// Tune the labeller's params on labelled frames.
    Tune(cmd::tune::Args),
    /// Project labelled scans into camera images: road and all-points masks (training data).
    Project(cmd::project::Args),
    /// Simulate a drive: lidar scans with classes, camera images, road masks (KITTI layout).
    Simulate(cmd::simulate::Args),
    /// Train the PSPNet road segmenter on a projected dataset.
    Train(cmd::train::Args),
    /// Predict road masks for a folder of images with a trained model.
    Predict(cmd::predict::Args),
    /// Score a trained model against a dataset's dense road masks.
    Eval(cmd::eval::Args),
    /// The paper's experiment on simulated drives: auto-label, project, train 2D / projected / mix.
    Demo(cmd::demo::Args),
    /// Label, project and train on your own drive (resumable).
    Run(cmd::run::Args),
    /// Put the shards of a `label --shard` / `project --shard` run back together.
    Merge(cmd::merge::Args),
    /// Write job files that run `label` / `project` as shards: a Slurm array, a Kubernetes Indexed Job.
    #[command(subcommand)]
    Plan(cmd::plan::Engine),
    /// Print a stage's default config as TOML: `roadlabel config print label|project|train|simulate`.
    Config(cmd::config::Args),
    /// Print a shell completion script: `roadlabel completions bash > /etc/bash_completion.d/roadlabel`.
    Completions {
        /// The shell: bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Some(n) = cli.threads {
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n as usize)
            .build_global()
        {
            eprintln!("error: --threads {n}: {e}");
            std::process::exit(2);
        }
    }
    let result: anyhow::Result<()> = match cli.command {
        Command::Info(a) => cmd::info::run(a),
        Command::Convert(a) => cmd::convert::run(a),
        Command::Label(a) => cmd::label::run(a),
        Command::EvalLabels(a) => cmd::eval_labels::run(a),
        Command::Tune(a) => cmd::tune::run(a),
        Command::Project(a) => cmd::project::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Predict(a) => cmd::predict::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Merge(a) => cmd::merge::run(a),
        Command::Plan(e) => cmd::plan::run(e),
        Command::Config(a) => cmd::config::run(a),
        Command::Completions { shell } => {
            use clap::CommandFactory;
            clap_complete::generate(
                shell,
                &mut Cli::command(),
                "roadlabel",
                &mut std::io::stdout(),
            );
            Ok(())
        }
    };
    if let Err(e) = result {
        ui::print_error(&e);
        let train_interrupted = matches!(
            e.downcast_ref::<trainer::train::TrainError>(),
            Some(trainer::train::TrainError::Interrupted { .. })
        );
        if e.downcast_ref::<ui::Interrupted>().is_some() || train_interrupted {
            std::process::exit(durable::interrupt::EXIT_CODE);
        }
        std::process::exit(cmd::usage::exit_code(&e));
    }
}
