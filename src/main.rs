//! `roadlabel`: the command-line front end. Every pipeline stage is a subcommand; the
//! libraries do the work, this binary owns stdout, progress bars and exit codes
//! (0 success, 1 the work failed, 2 bad usage).

mod cmd;
mod ui;

use clap::{Parser, Subcommand};

/// Train camera road segmenters from automatic lidar labels, with no manual annotation.
#[derive(Parser)]
#[command(name = "roadlabel", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe scans, calibration files and drive folders.
    Info(cmd::info::Args),
    /// Convert a scan between formats (coloured PLY with --labels).
    Convert(cmd::convert::Args),
    /// Project labelled scans into camera images: road and all-points masks (training data).
    Project(cmd::project::Args),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Info(a) => cmd::info::run(a),
        Command::Convert(a) => cmd::convert::run(a),
        Command::Project(a) => cmd::project::run(a),
    };
    if let Err(e) = result {
        ui::print_error(&e);
        std::process::exit(1);
    }
}
