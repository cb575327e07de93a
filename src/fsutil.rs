//! File writing shared by the subcommands.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Writes `path` atomically (`<path>.tmp`, then rename), creating its folder, so a killed run
/// never leaves a half-written output behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let written = std::fs::write(&tmp, bytes)
        .with_context(|| format!("writing {}", tmp.display()))
        .and_then(|()| {
            std::fs::rename(&tmp, path)
                .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
        });
    if written.is_err() {
        // A partial temp file (a full disk, a failed rename) is never left behind.
        let _ = std::fs::remove_file(&tmp);
    }
    written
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
