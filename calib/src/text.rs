//! The `key: n1 n2 ...` text files of the KITTI family, read into a keyed table of numbers.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix3x4, Matrix4};

use crate::error::CalibError;
use crate::geometry;

/// The lines of a KITTI-style calibration file: `key: values...`, values separated by white
/// space. Lines whose values are not all numbers (`calib_time: 09-Jan-2012 13:57:47`) are kept
/// as text and reported as [`CalibError::NotANumber`] only when a caller asks for their numbers.
#[derive(Debug, Clone)]
pub struct KeyValues {
    /// The file the table was read from (for error messages).
    pub path: PathBuf,
    /// `(key, values)` in file order.
    pub entries: Vec<(String, Vec<String>)>,
}

impl KeyValues {
    /// Read and split a file. Fails on an unreadable or empty file, on a non-blank line
    /// without a `key:`, or on a key given twice.
    pub fn read(path: &Path) -> Result<Self, CalibError> {
        let text = std::fs::read_to_string(path).map_err(|e| CalibError::io(path, e))?;
        Self::parse(path, &text)
    }

    /// Split `text` (read from `path`).
    pub fn parse(path: &Path, text: &str) -> Result<Self, CalibError> {
        let mut entries = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            let Some((key, rest)) = line.split_once(':') else {
                return Err(CalibError::Syntax {
                    path: path.to_path_buf(),
                    message: format!("line {}: expected `key: values`, found `{}`", i + 1, line),
                });
            };
            let key = key.trim().to_string();
            if let Some(first) = entries
                .iter()
                .position(|(k, _): &(String, Vec<String>)| *k == key)
            {
                return Err(CalibError::Syntax {
                    path: path.to_path_buf(),
                    message: format!(
                        "line {}: `{key}` is given a second time (first on the {}. entry); which one is meant?",
                        i + 1,
                        first + 1
                    ),
                });
            }
            let vals = rest.split_whitespace().map(str::to_string).collect();
            entries.push((key, vals));
        }
        if entries.is_empty() {
            return Err(CalibError::Empty {
                path: path.to_path_buf(),
            });
        }
        Ok(KeyValues {
            path: path.to_path_buf(),
            entries,
        })
    }

    /// True when the file has `key`.
    pub fn has(&self, key: &str) -> bool {
        self.entries.iter().any(|(k, _)| k == key)
    }

    /// The numbers of `key`, `None` when the key is absent.
    pub fn numbers_opt(&self, key: &str) -> Result<Option<Vec<f64>>, CalibError> {
        let Some((_, vals)) = self.entries.iter().find(|(k, _)| k == key) else {
            return Ok(None);
        };
        parse_numbers(&self.path, key, vals.iter().map(String::as_str)).map(Some)
    }

    /// The numbers of `key`; the key must exist and hold one of the `counts`.
    pub fn numbers(&self, key: &str, counts: &[usize]) -> Result<Vec<f64>, CalibError> {
        let v = self
            .numbers_opt(key)?
            .ok_or_else(|| CalibError::missing(&self.path, key))?;
        check_count(&self.path, key, &v, counts)?;
        Ok(v)
    }

    /// A 3x3 matrix (9 numbers) under `key`.
    pub fn mat3(&self, key: &str) -> Result<Matrix3<f64>, CalibError> {
        Ok(geometry::mat3(&self.numbers(key, &[9])?))
    }

    /// A 3x4 matrix under `key`: 12 numbers, or 16 whose last row is `0 0 0 1`.
    pub fn mat3x4(&self, key: &str) -> Result<Matrix3x4<f64>, CalibError> {
        let v = self.numbers(key, &[12, 16])?;
        if v.len() == 16 && v[12..] != [0.0, 0.0, 0.0, 1.0] {
            return Err(CalibError::bad_matrix(
                &self.path,
                key,
                format!(
                    "last row of the 4x4 must be `0 0 0 1`, found {:?}",
                    &v[12..]
                ),
            ));
        }
        Ok(geometry::mat3x4(&v))
    }

    /// A rigid 4x4 transform under `key` (12 or 16 numbers), checked with
    /// [`geometry::check_rigid`].
    pub fn rigid(&self, key: &str) -> Result<Matrix4<f64>, CalibError> {
        let t = geometry::hom(&self.mat3x4(key)?);
        geometry::check_rigid(&self.path, key, &t)?;
        Ok(t)
    }

    /// A rotation (9 numbers) under `key`, checked with [`geometry::check_rotation`].
    pub fn rotation(&self, key: &str) -> Result<Matrix3<f64>, CalibError> {
        let r = self.mat3(key)?;
        geometry::check_rotation(&self.path, key, &r)?;
        Ok(r)
    }

    /// An image size `S_xx: width height` under `key`, `None` when absent.
    pub fn size_opt(&self, key: &str) -> Result<Option<(u32, u32)>, CalibError> {
        let Some(v) = self.numbers_opt(key)? else {
            return Ok(None);
        };
        check_count(&self.path, key, &v, &[2])?;
        let ok = |x: f64| x.fract() == 0.0 && x >= 1.0 && x <= u32::MAX as f64;
        if !ok(v[0]) || !ok(v[1]) {
            return Err(CalibError::bad_matrix(
                &self.path,
                key,
                format!(
                    "image size must be two positive whole numbers, found {} {}",
                    v[0], v[1]
                ),
            ));
        }
        Ok(Some((v[0] as u32, v[1] as u32)))
    }
}

/// Parse white-space separated tokens as finite numbers.
pub fn parse_numbers<'a>(
    path: &Path,
    key: &str,
    tokens: impl Iterator<Item = &'a str>,
) -> Result<Vec<f64>, CalibError> {
    tokens
        .map(|t| match t.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(CalibError::NotANumber {
                path: path.to_path_buf(),
                key: key.to_string(),
                token: t.to_string(),
            }),
        })
        .collect()
}

/// Check that `v` holds one of `counts` values.
pub fn check_count(path: &Path, key: &str, v: &[f64], counts: &[usize]) -> Result<(), CalibError> {
    if counts.contains(&v.len()) {
        return Ok(());
    }
    let words: Vec<String> = counts.iter().map(|c| c.to_string()).collect();
    Err(CalibError::WrongCount {
        path: path.to_path_buf(),
        key: key.to_string(),
        expected: format!("{} numbers", words.join(" or ")),
        found: v.len(),
    })
}
