//! One module per subcommand: each has an `Args` (clap) and `run(args) -> anyhow::Result<()>`.
pub mod convert;
pub mod info;
pub mod project;
