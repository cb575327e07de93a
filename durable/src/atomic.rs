//! The atomic writer: the bytes go to `<name>.tmp` beside the target, are flushed to disk and
//! renamed over it, and the folder is flushed, so a reader, or a run resumed after a kill,
//! sees the old file or the new one and never a part. The temporary file is removed on every
//! error path (a full disk included); one a killed process left behind is replaced by the
//! next write of the same file, or removed by [`remove_stale`]. Files get the mode every
//! other output gets (0666 less the umask: 0644 by default). The target's folder is created
//! when missing.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Suffix of the temporary file a write goes through.
pub const TMP_SUFFIX: &str = ".tmp";

/// `<path>.tmp`, the temporary file of a write of `path`.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(TMP_SUFFIX);
    PathBuf::from(s)
}

/// Writes `bytes` to `path` atomically through [`tmp_path`], creating the folder; on any error
/// the temporary file is gone and `path` untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    if let Some(d) = dir {
        std::fs::create_dir_all(d)?;
    }
    let tmp = tmp_path(path);
    // A stale file of a killed write may carry another mode: start afresh.
    match std::fs::remove_file(&tmp) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
        _ => {}
    }
    let r = write_then_rename(&tmp, path, bytes);
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r?;
    // The rename is durable once the folder's entry is on disk; a folder that cannot be
    // opened for that (some network file systems) keeps the file's own flush.
    if let Some(Ok(d)) = dir.map(std::fs::File::open) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Appends `bytes` to `path` (created when missing) and flushes it: for logs whose readers
/// drop an incomplete last line, as `metrics.jsonl`'s do. Goes through the fault hook as
/// [`write_atomic`] does.
pub fn append(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)?;
    crate::fault::before_write(&mut f, bytes)?;
    f.write_all(bytes)?;
    f.sync_data()
}

fn write_then_rename(tmp: &Path, path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(tmp)?;
    crate::fault::before_write(&mut f, bytes)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    drop(f);
    std::fs::rename(tmp, path)
}

/// Whether `name` is a temporary file of safetensors' own writer (`.tmp` and six letters or
/// digits), which earlier versions of the trainer left behind when killed.
fn is_legacy_tmp(name: &str) -> bool {
    name.len() == 10
        && name.starts_with(".tmp")
        && name[4..].bytes().all(|b| b.is_ascii_alphanumeric())
}

/// Removes the temporary files of writes to the files `names` of `dir` (every `*.tmp` file
/// when `names` is empty), and those of safetensors' own writer; returns what it removed,
/// sorted. A missing folder has none.
pub fn remove_stale(dir: &Path, names: &[&str]) -> std::io::Result<Vec<PathBuf>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let mut removed = Vec::new();
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let ours = name
            .strip_suffix(TMP_SUFFIX)
            .is_some_and(|stem| names.is_empty() || names.contains(&stem));
        if (ours || is_legacy_tmp(name)) && entry.file_type()?.is_file() {
            std::fs::remove_file(entry.path())?;
            removed.push(entry.path());
        }
    }
    removed.sort();
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn mode(p: &Path) -> u32 {
        std::fs::metadata(p).unwrap().permissions().mode() & 0o777
    }

    #[test]
    fn writes_with_the_usual_mode_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        std::fs::write(&plain, b"x").unwrap();
        let p = dir.path().join("a.safetensors");
        // A stale temporary file with a narrower mode does not pass its mode on.
        std::fs::write(tmp_path(&p), b"stale").unwrap();
        std::fs::set_permissions(tmp_path(&p), std::fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(mode(&p), mode(&plain));
        assert!(!tmp_path(&p).exists());
    }

    #[test]
    fn creates_the_folder_of_the_target() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a").join("b").join("f.json");
        write_atomic(&p, b"{}").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"{}");
    }

    #[test]
    fn a_failed_write_removes_its_temporary_file_and_keeps_the_target() {
        let dir = tempfile::tempdir().unwrap();
        // The rename fails: the target is a folder that is not empty.
        let p = dir.path().join("last.safetensors");
        std::fs::create_dir(&p).unwrap();
        std::fs::write(p.join("inside"), b"x").unwrap();
        assert!(write_atomic(&p, b"new").is_err());
        assert!(!tmp_path(&p).exists());
        assert!(p.join("inside").exists());
        // The folder cannot be created (a file stands in its place): nothing is left.
        std::fs::write(dir.path().join("file"), b"x").unwrap();
        let q = dir.path().join("file").join("best.safetensors");
        assert!(write_atomic(&q, b"new").is_err());
        assert_eq!(std::fs::read(dir.path().join("file")).unwrap(), b"x");
    }

    #[test]
    fn remove_stale_takes_only_the_named_temporary_files() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for f in [
            "last.safetensors.tmp",
            ".tmpAb12Cd",
            "last.safetensors",
            "notes.tmp",
            ".tmpshort",
        ] {
            std::fs::write(d.join(f), b"x").unwrap();
        }
        let removed = remove_stale(d, &["last.safetensors", "best.safetensors"]).unwrap();
        assert_eq!(
            removed,
            vec![d.join(".tmpAb12Cd"), d.join("last.safetensors.tmp")]
        );
        for kept in ["last.safetensors", "notes.tmp", ".tmpshort"] {
            assert!(d.join(kept).exists(), "{kept}");
        }
        // No names: every temporary file of the folder.
        assert_eq!(remove_stale(d, &[]).unwrap(), vec![d.join("notes.tmp")]);
        assert!(remove_stale(&d.join("none"), &[]).unwrap().is_empty());
    }
}
