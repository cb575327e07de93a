//! The advisory lock of an output folder: two runs writing one folder would race on its
//! renames and summaries, so the second is refused with a message naming the folder and the
//! process that holds it. The lock is the OS's (flock on `DIR/.roadlabel.lock`): a killed run
//! releases it with its last file descriptor, and the file left behind holds no lock.
//!
//! Shards of one job write one folder at once, each its own frames: they take the lock
//! shared ([`FolderLock::acquire_shared`]), so they coexist with each other but not with a
//! whole run or a merge, which take it exclusively. On a file system without flock (some
//! cluster file systems) the lock is not held and [`FolderLock::unheld`] says why, for the
//! caller to warn.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the lock file inside the folder.
pub const LOCK_FILE: &str = ".roadlabel.lock";

/// Errors of [`FolderLock::acquire`].
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the folder.
    #[error("`{dir}` is in use by another roadlabel run ({holder}); wait for it to end, or write elsewhere")]
    Busy {
        /// The folder.
        dir: PathBuf,
        /// What the lock file says of its holder.
        holder: String,
    },
    /// The lock file could not be created or locked.
    #[error("`{path}`: {source}")]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// A held lock; released when dropped.
#[derive(Debug)]
pub struct FolderLock {
    _file: std::fs::File,
    path: PathBuf,
    unheld: Option<String>,
}

/// Whether a lock error means the file system has no flock (then the lock is not held).
fn unsupported(e: &std::io::Error) -> bool {
    e.kind() == std::io::ErrorKind::Unsupported || matches!(e.raw_os_error(), Some(37 | 95))
}

impl FolderLock {
    /// Creates `dir` when missing and locks it exclusively, or says who holds it.
    pub fn acquire(dir: &Path) -> Result<FolderLock, LockError> {
        Self::lock(dir, true)
    }

    /// Creates `dir` when missing and takes its lock shared (a shard of a job), or says who
    /// holds it exclusively.
    pub fn acquire_shared(dir: &Path) -> Result<FolderLock, LockError> {
        Self::lock(dir, false)
    }

    /// Why the lock is not held although acquired (a file system without flock), if so.
    pub fn unheld(&self) -> Option<&str> {
        self.unheld.as_deref()
    }

    fn lock(dir: &Path, exclusive: bool) -> Result<FolderLock, LockError> {
        let path = dir.join(LOCK_FILE);
        let io = |source| LockError::Io {
            path: path.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(io)?;
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        let locked = if exclusive {
            file.try_lock()
        } else {
            file.try_lock_shared()
        };
        match locked {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                let holder = match holder.trim() {
                    "" => "shards of a job, or a process that has not written its id yet".into(),
                    h => h.to_string(),
                };
                return Err(LockError::Busy {
                    dir: dir.to_path_buf(),
                    holder,
                });
            }
            Err(std::fs::TryLockError::Error(e)) if unsupported(&e) => {
                return Ok(FolderLock {
                    _file: file,
                    unheld: Some(format!(
                        "{}: the file system has no flock ({e})",
                        path.display()
                    )),
                    path,
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        if exclusive {
            file.set_len(0).map_err(io)?;
            writeln!(file, "pid {}", std::process::id()).map_err(io)?;
        }
        Ok(FolderLock {
            _file: file,
            path,
            unheld: None,
        })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // The exclusive holder's id goes with it, so that a later message names no dead run.
        if self.unheld.is_none()
            && std::fs::read_to_string(&self.path)
                .is_ok_and(|t| t.starts_with(&format!("pid {}\n", std::process::id())))
        {
            let _ = self._file.set_len(0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_folder_is_refused_until_the_first_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let first = FolderLock::acquire(&out).unwrap();
        let e = FolderLock::acquire(&out).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, LockError::Busy { .. }), "{msg}");
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        assert!(msg.contains("out"), "{msg}");
        drop(first);
        let whole = FolderLock::acquire(&out).unwrap();
        assert!(whole.unheld().is_none());
        assert!(FolderLock::acquire_shared(&out).is_err());
        drop(whole);
    }

    #[test]
    fn shards_share_the_lock_and_keep_a_whole_run_out() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let a = FolderLock::acquire_shared(&out).unwrap();
        let b = FolderLock::acquire_shared(&out).unwrap();
        let e = FolderLock::acquire(&out).unwrap_err();
        assert!(e.to_string().contains("shards of a job"), "{e}");
        drop((a, b));
        FolderLock::acquire(&out).unwrap();
    }
}
