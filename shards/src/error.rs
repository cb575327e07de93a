//! Errors of work lists, shard specs and shard reports; each names the file or the value.

use std::path::PathBuf;
use thiserror::Error;

/// What went wrong.
#[derive(Debug, Error)]
pub enum ShardError {
    /// `--shard` is not `K/N` with `0 <= K < N`.
    #[error("--shard `{0}`: expected K/N with 0 <= K < N (0-based), e.g. 0/4")]
    Spec(String),
    /// A file could not be read.
    #[error("`{path}`: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A work list is malformed.
    #[error("work list `{path}`: {what}")]
    WorkList {
        /// The list file.
        path: PathBuf,
        /// What is wrong, with line numbers.
        what: String,
    },
    /// A shard report cannot be parsed.
    #[error("shard report `{path}`: {what}")]
    Report {
        /// The report file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// The reports of a folder do not form one complete set.
    #[error("{0}")]
    Incomplete(String),
}
