//! `label --out-layout`: where the label files go besides `DIR/labels/`. `semantickitti`
//! also writes them as the official SemanticKITTI evaluator (semantic-kitti-api's
//! `evaluate_semantics.py --predictions DIR`) reads predictions:
//! `DIR/sequences/XX/predictions/<frame>.label`.

use crate::fsutil::write_atomic;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// An output layout of `label`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OutLayout {
    /// DIR/labels/<frame>.label (with stats/, ply/, summary.json).
    Roadlabel,
    /// Also DIR/sequences/XX/predictions/<frame>.label, XX the input's sequence.
    Semantickitti,
}

/// The SemanticKITTI sequence of an input: the folder name under `sequences/` of INPUT,
/// INPUT/.. (a `velodyne/` folder) or INPUT/../.. (a scan file).
pub fn sequence_of(input: &Path) -> Option<String> {
    input
        .ancestors()
        .take(3)
        .find(|p| {
            p.parent()
                .and_then(Path::file_name)
                .is_some_and(|n| n == "sequences")
        })
        .and_then(Path::file_name)
        .map(|n| n.to_string_lossy().into_owned())
}

/// The sequence to write predictions for: none for the `roadlabel` layout; for
/// `semantickitti`, `--sequence` or the input's (a usage error when it has none).
pub fn predictions_sequence(
    layout: OutLayout,
    given: Option<&str>,
    input: &Path,
) -> Result<Option<String>> {
    if layout == OutLayout::Roadlabel {
        return match given {
            Some(_) => Err(super::usage::usage(
                "--sequence applies to --out-layout semantickitti only",
            )),
            None => Ok(None),
        };
    }
    match given.map(str::to_string).or_else(|| sequence_of(input)) {
        Some(seq) => Ok(Some(seq)),
        None => Err(super::usage::usage(format!(
            "--out-layout semantickitti: {} is not under a `sequences/` folder: give --sequence XX",
            input.display()
        ))),
    }
}

/// Copies `DIR/labels/<frame>.label` of every frame in `frames` that has one to
/// `DIR/sequences/<sequence>/predictions/`; returns that folder and the count.
pub fn write_predictions(
    out: &Path,
    sequence: &str,
    frames: &[String],
) -> Result<(PathBuf, usize)> {
    let dir = out.join("sequences").join(sequence).join("predictions");
    let mut n = 0;
    for name in frames {
        let src = out.join("labels").join(format!("{name}.label"));
        if !src.is_file() {
            continue; // a frame that failed: reported by the labelling
        }
        let bytes = std::fs::read(&src).with_context(|| format!("reading {}", src.display()))?;
        write_atomic(&dir.join(format!("{name}.label")), &bytes)?;
        n += 1;
    }
    Ok((dir, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sequence_comes_from_the_folder_under_sequences() {
        for p in [
            "data/sequences/08",
            "data/sequences/08/velodyne",
            "data/sequences/08/velodyne/000000.bin",
        ] {
            assert_eq!(sequence_of(Path::new(p)).as_deref(), Some("08"), "{p}");
        }
        assert_eq!(sequence_of(Path::new("drive/velodyne")), None);
        assert_eq!(sequence_of(Path::new("sequences")), None);
    }
}
