//! `stages.json`: which stages of a pipeline run have finished (and how long each took), so a
//! rerun skips them. A stage is recorded only after all its outputs are written.

pub use crate::fsutil::write_atomic;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One finished stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// Stage name (e.g. `label`, `train-proj`).
    pub name: String,
    /// Wall-clock seconds the stage took when it ran.
    pub seconds: f64,
}

/// The finished stages of one output folder, in the order they finished.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stages {
    /// Finished stages.
    pub done: Vec<StageRecord>,
    /// The last run went on past frames that failed to label: what it wrote after its label
    /// stage is stale (a rerun redoes it, training from scratch).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub partial: bool,
    #[serde(skip)]
    path: PathBuf,
}

impl Stages {
    /// Reads `dir/stages.json` (none yet: no stage finished).
    pub fn load(dir: &Path) -> Result<Self> {
        let path = dir.join("stages.json");
        let mut s = if path.is_file() {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str::<Stages>(&text)
                .with_context(|| format!("{}: not a stages file", path.display()))?
        } else {
            Stages::default()
        };
        s.path = path;
        Ok(s)
    }

    /// Whether `name` finished.
    pub fn is_done(&self, name: &str) -> bool {
        self.done.iter().any(|r| r.name == name)
    }

    /// Records whether this run is partial (see [`Stages::partial`]) and writes the file.
    pub fn set_partial(&mut self, partial: bool) -> Result<()> {
        self.partial = partial;
        write_atomic(&self.path, serde_json::to_string_pretty(self)?.as_bytes())
    }

    /// Records `name` as finished and writes the file atomically.
    pub fn finish(&mut self, name: &str, seconds: f64) -> Result<()> {
        self.done.retain(|r| r.name != name);
        self.done.push(StageRecord {
            name: name.to_string(),
            seconds,
        });
        write_atomic(&self.path, serde_json::to_string_pretty(self)?.as_bytes())
    }
}
