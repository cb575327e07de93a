//! The work `roadlabel`'s commands share, as a library: [`label`] labels a drive's frames into
//! an output folder (a rerun skips the frames done and fresh, every frame gets its stats, the
//! neighbouring scans help when poses are there, an interrupt lets the frames in flight
//! finish, a bad frame is reported and the others go on), and [`summary`] writes the folder's
//! `summary.json` over every frame it holds. `roadlabel label`, `run` and `demo` all label
//! through it.
//!
//! The library never prints: progress, notes and each bad frame go to the [`Progress`] the
//! caller gives.

pub mod accumulate;
pub mod error;
pub mod label;
pub mod summary;

pub use error::PipelineError;
pub use label::{frame_names, label_drive, DriveRun, LabelOptions, Progress};
pub use summary::{write_summary, Summary, Written};
