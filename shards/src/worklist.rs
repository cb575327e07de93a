//! The work list: the drives to process, in order, and the output folder each gets.
//!
//! A list file (`--drives LIST.txt`) holds one drive folder a line; blank lines and lines
//! starting with `#` are ignored; a relative path is relative to the list file's folder. Each
//! drive's outputs go to `OUT/<key>/`, where the key is the shortest run of the path's last
//! components that tells the drives apart (`runs/a/seq` and `runs/b/seq` get `a/seq` and
//! `b/seq`). A single input (no list) writes straight into `OUT/` (key `""`), as without shards.

use crate::ShardError;
use std::path::{Component, Path, PathBuf};

/// One drive of the work list.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DriveEntry {
    /// The drive folder (or scan file) as listed, resolved against the list's folder.
    pub path: PathBuf,
    /// The output sub-folder (`""`: the output folder itself).
    pub key: String,
}

impl DriveEntry {
    /// The drive's output folder under `out`.
    pub fn out_dir(&self, out: &Path) -> PathBuf {
        if self.key.is_empty() {
            out.to_path_buf()
        } else {
            out.join(&self.key)
        }
    }
}

/// The drives, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorkList {
    /// The drives in list order.
    pub drives: Vec<DriveEntry>,
}

impl WorkList {
    /// A single input, written straight into the output folder.
    pub fn single(input: &Path) -> WorkList {
        WorkList {
            drives: vec![DriveEntry {
                path: input.to_path_buf(),
                key: String::new(),
            }],
        }
    }

    /// Reads a list file.
    pub fn read(list: &Path) -> Result<WorkList, ShardError> {
        let text = std::fs::read_to_string(list).map_err(|source| ShardError::Io {
            path: list.to_path_buf(),
            source,
        })?;
        let base = list.parent().unwrap_or(Path::new(""));
        let lines: Vec<(usize, PathBuf)> = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
            .map(|(i, l)| (i, base.join(l)))
            .collect();
        Self::from_paths(&lines).map_err(|what| ShardError::WorkList {
            path: list.to_path_buf(),
            what,
        })
    }

    /// Builds the list from `(line number, path)` pairs; the error names the lines.
    pub fn from_paths(lines: &[(usize, PathBuf)]) -> Result<WorkList, String> {
        if lines.is_empty() {
            return Err("no drive listed".into());
        }
        let parts: Vec<Vec<String>> = lines.iter().map(|(_, p)| components(p)).collect();
        for (i, (line, p)) in lines.iter().enumerate() {
            if parts[i].is_empty() {
                return Err(format!("line {line}: `{}` names no folder", p.display()));
            }
            if let Some(j) = (0..i).find(|&j| lines[j].1 == *p) {
                return Err(format!(
                    "`{}` is listed twice (lines {} and {line})",
                    p.display(),
                    lines[j].0
                ));
            }
        }
        let keys = unique_suffixes(&parts).map_err(|(i, j)| {
            format!(
                "lines {} and {}: `{}` and `{}` end in the same folder names, so their outputs would collide",
                lines[i].0,
                lines[j].0,
                lines[i].1.display(),
                lines[j].1.display()
            )
        })?;
        for (i, a) in keys.iter().enumerate() {
            for (j, b) in keys.iter().enumerate() {
                if i != j && b.starts_with(&format!("{a}/")) {
                    return Err(format!(
                        "lines {} and {}: output folder `{b}` would lie inside `{a}`",
                        lines[i].0, lines[j].0
                    ));
                }
            }
        }
        Ok(WorkList {
            drives: lines
                .iter()
                .zip(keys)
                .map(|((_, p), key)| DriveEntry {
                    path: p.clone(),
                    key,
                })
                .collect(),
        })
    }
}

/// The plain folder names of a path (`.`, `..`, roots left out).
fn components(p: &Path) -> Vec<String> {
    p.components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect()
}

/// Per path the shortest suffix of its components that no other path shares; `Err((i, j))`
/// when paths `i` and `j` cannot be told apart that way.
fn unique_suffixes(parts: &[Vec<String>]) -> Result<Vec<String>, (usize, usize)> {
    let suffix = |p: &[String], n: usize| p[p.len() - n.min(p.len())..].join("/");
    let mut keys = Vec::with_capacity(parts.len());
    for (i, p) in parts.iter().enumerate() {
        let mut n = 1;
        loop {
            let key = suffix(p, n);
            let clash = (0..parts.len()).find(|&j| j != i && suffix(&parts[j], n) == key);
            match clash {
                None => break,
                Some(j) if n >= p.len() => return Err((i.min(j), i.max(j))),
                Some(_) => n += 1,
            }
        }
        keys.push(suffix(p, n));
    }
    Ok(keys)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn list(paths: &[&str]) -> Result<WorkList, String> {
        let v: Vec<(usize, PathBuf)> = paths
            .iter()
            .enumerate()
            .map(|(i, p)| (i + 1, PathBuf::from(p)))
            .collect();
        WorkList::from_paths(&v)
    }

    fn keys(paths: &[&str]) -> Vec<String> {
        list(paths)
            .unwrap()
            .drives
            .into_iter()
            .map(|d| d.key)
            .collect()
    }

    #[test]
    fn keys_are_the_shortest_distinct_suffixes() {
        assert_eq!(keys(&["sim/d0"]), ["d0"]);
        assert_eq!(
            keys(&["f/d0/sequences/00", "f/d1/sequences/00", "/abs/d2/x"]),
            ["d0/sequences/00", "d1/sequences/00", "x"]
        );
        assert_eq!(keys(&["./a/b/", "../c"]), ["b", "c"]);
    }

    #[test]
    fn refuses_duplicates_and_collisions() {
        let e = list(&["a/b", "x", "a/b"]).unwrap_err();
        assert!(e.contains("listed twice (lines 1 and 3)"), "{e}");
        let e = list(&["/data/s", "../data/s"]).unwrap_err();
        assert!(e.contains("lines 1 and 2") && e.contains("collide"), "{e}");
        let e = list(&["m/a", "a/b", "c/b"]).unwrap_err();
        assert!(e.contains("would lie inside `a`"), "{e}");
        assert!(list(&[]).unwrap_err().contains("no drive"));
        assert!(list(&[".."]).unwrap_err().contains("names no folder"));
    }

    #[test]
    fn reads_a_file_relative_to_its_folder() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("drives.txt");
        std::fs::write(&f, "# fleet\nd0\n\n  d1  \n/abs/d2\n").unwrap();
        let w = WorkList::read(&f).unwrap();
        let paths: Vec<PathBuf> = w.drives.iter().map(|d| d.path.clone()).collect();
        assert_eq!(
            paths,
            [
                dir.path().join("d0"),
                dir.path().join("d1"),
                "/abs/d2".into()
            ]
        );
        let e = WorkList::read(&dir.path().join("none.txt")).unwrap_err();
        assert!(e.to_string().contains("none.txt"), "{e}");
    }
}
