//! Durable outputs: every file roadlabel writes goes through [`write_atomic`]; every command
//! that writes a folder holds its [`FolderLock`]; long commands stop cleanly on an interrupt
//! ([`interrupt`]); and a test-only fault hook ([`fault`]) kills or fails the process at the
//! k-th write, so that tests can show that a killed run resumes to the same result.

pub mod atomic;
pub mod fault;
pub mod interrupt;
pub mod lock;

pub use atomic::{append, remove_stale, tmp_path, write_atomic, TMP_SUFFIX};
pub use lock::{FolderLock, LockError};
