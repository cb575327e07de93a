//! Usage errors (exit 2): a flag value, a config file or a combination of flags the command
//! cannot run with, told apart from work that failed (exit 1).

use std::fmt;

/// A usage error raised by the binary itself (a flag combination, a refused weights file).
#[derive(Debug)]
pub struct UsageError(pub String);

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// A usage error with this message.
pub fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(msg.into()))
}

/// Whether one error of a chain says the user's input to the command (flags, config file,
/// weights file) is wrong, rather than the work.
fn is_usage(e: &(dyn std::error::Error + 'static)) -> bool {
    use autolabel::label::LabelError;
    use projector::ProjectError;
    use simulate::SimError;
    use trainer::data::DataError;
    use trainer::train::TrainError;
    e.is::<UsageError>()
        || e.is::<trainer::weights::WeightsError>()
        || matches!(
            e.downcast_ref::<TrainError>(),
            Some(
                TrainError::Params(_)
                    | TrainError::Weights(_)
                    | TrainError::Data(DataError::Params(_))
            )
        )
        || matches!(e.downcast_ref::<DataError>(), Some(DataError::Params(_)))
        || matches!(
            e.downcast_ref::<LabelError>(),
            Some(
                LabelError::InvalidParam { .. }
                    | LabelError::Config { .. }
                    | LabelError::UnknownPreset(_)
            )
        )
        || matches!(
            e.downcast_ref::<ProjectError>(),
            Some(ProjectError::Params { .. } | ProjectError::Toml(_))
        )
        || matches!(
            e.downcast_ref::<SimError>(),
            Some(
                SimError::Invalid(_)
                    | SimError::UnknownSensor { .. }
                    | SimError::UnknownFamily { .. }
                    | SimError::Parse { .. }
            )
        )
}

/// The exit code of a failed command: 2 for a usage error anywhere in its chain, else 1.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    if e.chain().any(is_usage) {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn usage_errors_exit_2_through_context_and_work_errors_1() {
        let e = usage("--out a differs from --resume b");
        assert_eq!(exit_code(&e), 2);
        let e: anyhow::Error = Err::<(), _>(trainer::train::TrainError::Params("epochs 0".into()))
            .context("training")
            .unwrap_err();
        assert_eq!(exit_code(&e), 2);
        let e: anyhow::Error = Err::<(), _>(std::io::Error::other("disk full"))
            .context("writing x")
            .unwrap_err();
        assert_eq!(exit_code(&e), 1);
    }
}
