//! Closed sets of flag values as clap `ValueEnum`s: `--help` and the shell completions list
//! them, and any other value is a usage error (exit 2) naming the values there are.

use clap::builder::{EnumValueParser, PossibleValue, TypedValueParser};
use clap::ValueEnum;
use std::ffi::OsStr;

/// A lidar sensor preset (the labeller's `autolabel::label::presets` and the simulator's
/// `simulate::lidar` know the same names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Sensor {
    /// Velodyne HDL-64E (KITTI).
    #[value(name = "hdl-64e")]
    Hdl64e,
    /// Velodyne VLP-16.
    #[value(name = "vlp-16")]
    Vlp16,
    /// Velodyne VLP-32C.
    #[value(name = "vlp-32c")]
    Vlp32c,
    /// Ouster OS1-64.
    #[value(name = "os1-64")]
    Os1_64,
    /// Ouster OS1-128.
    #[value(name = "os1-128")]
    Os1_128,
    /// RoboSense RS-Helios-32.
    #[value(name = "rs-helios-32")]
    RsHelios32,
    /// Hesai Pandar64.
    #[value(name = "pandar64")]
    Pandar64,
    /// Velodyne HDL-32E (nuScenes).
    #[value(name = "hdl-32e")]
    Hdl32e,
}

/// A ResNet encoder of the PSPNet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EncoderArg {
    /// ResNet-18.
    Resnet18,
    /// ResNet-34 (the paper's).
    Resnet34,
    /// ResNet-50.
    Resnet50,
}

impl EncoderArg {
    /// The trainer's encoder.
    pub fn encoder(self) -> trainer::pspnet::Encoder {
        use trainer::pspnet::Encoder;
        match self {
            EncoderArg::Resnet18 => Encoder::Resnet18,
            EncoderArg::Resnet34 => Encoder::Resnet34,
            EncoderArg::Resnet50 => Encoder::Resnet50,
        }
    }
}

/// Where random negatives go in sparse training samples (`trainer::data::Negatives`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum NegativesArg {
    /// The top half of the image (the reference).
    TopHalf,
    /// Above the highest projected lidar point of each column.
    AboveHorizon,
    /// No random negatives.
    None,
}

impl NegativesArg {
    /// The trainer's value.
    pub fn negatives(self) -> trainer::data::Negatives {
        use trainer::data::Negatives;
        match self {
            NegativesArg::TopHalf => Negatives::TopHalf,
            NegativesArg::AboveHorizon => Negatives::AboveHorizon,
            NegativesArg::None => Negatives::None,
        }
    }
}

/// How a mixed batch's per-pixel losses are combined (`trainer::loss::Weighting`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum WeightingArg {
    /// Each image's masked mean, then the mean over images.
    PerImage,
    /// One masked mean over the whole batch.
    Pooled,
}

impl WeightingArg {
    /// The trainer's value.
    pub fn weighting(self) -> trainer::loss::Weighting {
        use trainer::loss::Weighting;
        match self {
            WeightingArg::PerImage => Weighting::PerImage,
            WeightingArg::Pooled => Weighting::Pooled,
        }
    }
}

/// The name clap shows for a value of a `ValueEnum`.
pub fn name_of<E: ValueEnum>(v: &E) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
}

/// A value parser that takes a `ValueEnum`'s names (listed in `--help` and completions) and
/// yields the name as a `String`, for flags whose field stays a `String`.
#[derive(Clone, Copy, Debug)]
pub struct NameOf<E>(std::marker::PhantomData<E>);

impl<E: ValueEnum + Clone + Send + Sync + 'static> TypedValueParser for NameOf<E> {
    type Value = String;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<String, clap::Error> {
        EnumValueParser::<E>::new()
            .parse_ref(cmd, arg, value)
            .map(|v| name_of(&v))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(
            E::value_variants()
                .iter()
                .filter_map(ValueEnum::to_possible_value),
        ))
    }
}

/// clap value parser of `--sensor`: one of [`Sensor`]'s names, as a `String`.
#[allow(non_upper_case_globals)]
pub const sensor_name: NameOf<Sensor> = NameOf(std::marker::PhantomData);

/// clap value parser of `--encoder`: one of [`EncoderArg`]'s names, as a `String`.
#[allow(non_upper_case_globals)]
pub const encoder_name: NameOf<EncoderArg> = NameOf(std::marker::PhantomData);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_names_are_every_preset_of_the_labeller_and_the_simulator() {
        let ours: Vec<String> = Sensor::value_variants().iter().map(name_of).collect();
        assert_eq!(ours, autolabel::label::presets::PRESET_NAMES);
        assert_eq!(ours, simulate::PRESET_NAMES);
    }

    #[test]
    fn encoder_names_parse_in_the_trainer() {
        for v in EncoderArg::value_variants() {
            assert_eq!(
                trainer::pspnet::Encoder::parse(&name_of(v)),
                Some(v.encoder())
            );
        }
    }

    #[test]
    fn negatives_and_weighting_names_are_the_trainers_serde_names() {
        for v in NegativesArg::value_variants() {
            let s = serde_json::to_string(&v.negatives()).unwrap();
            assert_eq!(s.trim_matches('"'), name_of(v));
        }
        for v in WeightingArg::value_variants() {
            let s = serde_json::to_string(&v.weighting()).unwrap();
            assert_eq!(s.trim_matches('"'), name_of(v));
        }
    }
}
