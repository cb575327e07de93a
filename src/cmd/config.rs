//! `roadlabel config print STAGE [--sensor S]`: a stage's default params as TOML, the
//! starting point of a `--config` file (`--scene` for simulate) that reads back to the same
//! params.

use super::usage::usage;
use super::values::{name_of, Sensor};
use anyhow::Result;

/// Print a stage's default configuration.
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel config print label --sensor vlp-16 > vlp16.toml\n  \
roadlabel label scans/ --out out --sensor vlp-16 --config vlp16.toml\n  \
roadlabel config print train > train.toml\n  \
roadlabel config print simulate --sensor os1-64 > scene.toml && roadlabel simulate --out sim --scene scene.toml"
)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(clap::Subcommand)]
enum Action {
    /// Print the default params of STAGE as TOML (for label: the sensor preset's).
    Print {
        /// The stage.
        stage: Stage,
        /// Sensor preset (label and simulate only) [default: hdl-64e].
        #[arg(long)]
        sensor: Option<Sensor>,
    },
}

/// A stage with a params file.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Stage {
    /// `label --config` (LabelParams).
    Label,
    /// `project --config` (ProjectParams).
    Project,
    /// `train --config` (TrainParams).
    Train,
    /// `simulate --scene` (SceneParams).
    Simulate,
}

/// The default params of `stage` as TOML.
fn default_toml(stage: Stage, sensor: Option<Sensor>) -> Result<String> {
    let sensor_name = name_of(&sensor.unwrap_or(Sensor::Hdl64e));
    Ok(match stage {
        Stage::Label => super::label::load_params(&sensor_name, None)?.to_toml_string(),
        Stage::Project => projector::ProjectParams::default().to_toml_string(),
        Stage::Train => toml::to_string(&trainer::train::TrainParams::default())?,
        Stage::Simulate => {
            let mut p = simulate::SceneParams::default();
            p.lidar.sensor = sensor_name;
            p.to_toml()?
        }
    })
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let Action::Print { stage, sensor } = args.action;
    if sensor.is_some() && matches!(stage, Stage::Project | Stage::Train) {
        return Err(usage(format!(
            "--sensor applies to `config print label` and `config print simulate`, not {}",
            name_of(&stage)
        )));
    }
    print!("{}", default_toml(stage, sensor)?);
    Ok(())
}
