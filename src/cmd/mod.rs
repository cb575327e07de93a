//! One module per subcommand: each has an `Args` (clap) and `run(args) -> anyhow::Result<()>`.
pub mod config;
pub mod convert;
pub mod demo;
pub mod drive_args;
pub mod eval;
pub mod eval_labels;
pub mod info;
pub mod label;
pub mod merge;
pub mod out_layout;
pub mod plan;
pub mod predict;
pub mod project;
pub mod run;
pub mod shard;
pub mod simulate;
pub mod train;
pub mod tune;
pub mod usage;
pub mod values;

pub use values::{encoder_name, sensor_name};

/// clap value parser of a network input size `WxH`, both positive multiples of 32.
pub fn net_size(s: &str) -> Result<String, String> {
    let bad = || format!("size `{s}` must be WxH, both positive multiples of 32, e.g. 512x256");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if w == 0 || h == 0 || w % 32 != 0 || h % 32 != 0 {
        return Err(bad());
    }
    Ok(s.to_string())
}
