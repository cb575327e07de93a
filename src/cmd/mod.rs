//! One module per subcommand: each has an `Args` (clap) and `run(args) -> anyhow::Result<()>`.
pub mod convert;
pub mod info;
pub mod eval_labels;
pub mod label;
pub mod tune;
pub mod simulate;
pub mod train;
pub mod predict;
pub mod eval;
pub mod project;
