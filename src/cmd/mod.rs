//! One module per subcommand: each has an `Args` (clap) and `run(args) -> anyhow::Result<()>`.
pub mod convert;
pub mod demo;
pub mod drive_args;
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

/// clap value parser of `--sensor`: a preset name (anything else is a usage error, exit 2).
pub fn sensor_name(s: &str) -> Result<String, String> {
    if autolabel::label::presets::PRESET_NAMES.contains(&s) {
        Ok(s.to_string())
    } else {
        Err(format!(
            "unknown sensor preset `{s}` (known: {})",
            autolabel::label::presets::PRESET_NAMES.join(", ")
        ))
    }
}

/// clap value parser of `--encoder`: resnet18, resnet34 or resnet50.
pub fn encoder_name(s: &str) -> Result<String, String> {
    trainer::pspnet::Encoder::parse(s)
        .map(|_| s.to_string())
        .ok_or_else(|| format!("unknown encoder `{s}` (known: resnet18, resnet34, resnet50)"))
}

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
