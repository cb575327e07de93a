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
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
    };
    if let Err(e) = result {
        ui::print_error(&e);
        std::process::exit(1);
    }
}
