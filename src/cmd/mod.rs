//! One module per subcommand: each has an `Args` (clap) and `run(args) -> anyhow::Result<()>`.
pub mod convert;
pub mod demo;
pub mod eval;
pub mod eval_labels;
pub mod info;
pub mod label;
pub mod predict;
pub mod project;
pub mod run;
pub mod simulate;
pub mod train;
pub mod tune;
