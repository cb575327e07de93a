//! File writing shared by the subcommands.

use anyhow::{Context, Result};
use std::path::Path;

/// Writes `path` atomically with the one writer of the project ([`durable::write_atomic`]),
/// creating its folder, so a killed run never leaves a half-written output behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    durable::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Locks the output folder `dir` for this command (created when missing), or fails naming the
/// run that holds it: two runs into one folder would race on its renames and summaries.
pub fn lock_folder(dir: &Path) -> Result<durable::FolderLock> {
    warn_unheld(durable::FolderLock::acquire(dir)?)
}

/// [`lock_folder`] for one shard of a job: shards share the folder, whole runs and merges
/// are kept out while they run.
pub fn lock_folder_shared(dir: &Path) -> Result<durable::FolderLock> {
    warn_unheld(durable::FolderLock::acquire_shared(dir)?)
}

fn warn_unheld(lock: durable::FolderLock) -> Result<durable::FolderLock> {
    if let Some(why) = lock.unheld() {
        eprintln!("warning: {why}: two runs into this folder at once are not detected");
    }
    Ok(lock)
}

/// Removes the temporary files a killed run left in `dir` and its sub-folders `subs` (call it
/// holding the folder's lock: then no other run is writing them); returns how many.
pub fn sweep_stale(dir: &Path, subs: &[&str]) -> Result<usize> {
    let mut n = 0;
    for d in std::iter::once(dir.to_path_buf()).chain(subs.iter().map(|s| dir.join(s))) {
        n += durable::remove_stale(&d, &[])
            .with_context(|| format!("removing temporary files in {}", d.display()))?
            .len();
    }
    Ok(n)
}

/// Writes a report the user named: `-` is standard output, anything else a file written
/// atomically.
pub fn write_report(path: &Path, bytes: &[u8]) -> Result<()> {
    if path.as_os_str() == "-" {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        out.write_all(bytes)
            .and_then(|()| out.write_all(b"\n"))
            .context("writing to standard output")
    } else {
        write_atomic(path, bytes)
    }
}

#[cfg(test)]
mod write_tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        // The target is a non-empty folder: the rename fails, the temp file goes.
        let target = dir.path().join("out");
        std::fs::create_dir_all(target.join("inside")).unwrap();
        assert!(write_atomic(&target, b"x").is_err());
        assert!(!dir.path().join("out.tmp").exists());
        // A plain file is written and leaves no temp file either.
        let f = dir.path().join("f.json");
        write_atomic(&f, b"{}").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"{}");
        assert!(!dir.path().join("f.json.tmp").exists());
    }
}
