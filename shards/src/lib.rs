//! Deterministic shards of a work list of drives, for running `roadlabel label` and
//! `roadlabel project` as N independent processes (Slurm job arrays, Kubernetes Indexed Jobs)
//! and putting their results back together.
//!
//! - [`WorkList`]: the drives to process, in order, each with the output folder it gets;
//! - [`ShardSpec`] and [`split`]: shard `K` of `N` takes one contiguous run of the work list's
//!   frames (so a shard's frames are contiguous within each drive); the split depends only on the
//!   frame counts of the work list;
//! - [`ShardReport`]: what one shard did (`shards/K-of-N.json`), and [`check`]: whether the
//!   reports of a folder cover every frame exactly once, and which shards to rerun.
//!
//! This crate knows nothing of labelling or projecting: a stage adds its own payload to the
//! report. It is its own crate so that `label` (autolabel) and `project` (projector) share the
//! arithmetic without either depending on the other, and so that it builds and tests in seconds.

pub mod check;
pub mod error;
pub mod report;
pub mod spec;
pub mod split;
pub mod usage;
pub mod worklist;

pub use check::{check, Checked};
pub use error::ShardError;
pub use report::{DriveShare, FailedItem, ShardReport};
pub use spec::ShardSpec;
pub use split::split;
pub use usage::Usage;
pub use worklist::{DriveEntry, WorkList};
