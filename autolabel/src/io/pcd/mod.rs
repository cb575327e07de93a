//! PCL PCD v0.7 point clouds: `DATA ascii`, `binary` and `binary_compressed` (LZF).
//!
//! The header lines `VERSION FIELDS SIZE TYPE COUNT WIDTH HEIGHT VIEWPOINT POINTS DATA` are
//! read in any order (`#` lines are comments, `COLUMNS` is accepted for `FIELDS`, `COUNT`
//! defaults to 1 per field, `HEIGHT` to 1, `POINTS` to `WIDTH x HEIGHT`; when both are given
//! they must agree; `VERSION` is not checked). Any other keyword is an error, so a file that
//! is not PCD fails on its first line rather than after a scan for `DATA`. `DATA` ends the
//! header. `VIEWPOINT` is parsed but not applied: points are returned in the file's frame.
//! Every field must have one of the TYPE/SIZE combinations F4 F8 U1 U2 U4 U8 I1 I2 I4 I8,
//! otherwise [`FormatError::UnknownType`] names it.
//!
//! Field names (ASCII-case-insensitive; the first listed name present wins; a field with
//! `COUNT > 1` is never taken; other names, such as PCL's `_` padding, `rgb`, normals and
//! descriptors, are skipped):
//! - `x`, `y`, `z`: required;
//! - intensity: `intensity`, then `i`, then `reflectivity` (Ouster writes both `intensity` and
//!   `reflectivity`; `intensity` wins);
//! - ring: `ring` (Velodyne, Ouster, Hesai ROS drivers), then `line` (Livox); integers 0..=65535;
//! - time, in seconds: `time` (Velodyne ROS driver, offset in seconds), then `t` (Ouster,
//!   nanoseconds), then `timestamp` (Hesai, Livox: absolute). An integer-typed time field is read
//!   as nanoseconds, a float one as seconds; a `timestamp` field is made relative by subtracting
//!   its smallest finite value (in f64, before rounding to f32);
//! - `label`: raw SemanticKITTI entries, returned beside the cloud by [`read_pcd`].
//!
//! Organised clouds (`HEIGHT > 1`) are read row by row into the flat cloud, NaN points
//! included, so indices stay `row * WIDTH + column`.
//!
//! Binary data is little endian. `binary_compressed` data is `u32 compressed size, u32
//! uncompressed size` and an LZF stream that expands to the points field by field
//! (all x, then all y, ...).

mod write;
pub use write::{encode_pcd, write_pcd, write_pcd_as};

use super::lzf;
use super::ply::integer_in;
use super::{read_bytes, FormatError};
use crate::PointCloud;
use std::path::Path;

const FORMAT: &str = "PCD";

/// The encodings of a PCD file's point data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PcdData {
    /// One text line per point.
    Ascii,
    /// Packed little-endian records, point by point.
    Binary,
    /// LZF-compressed, field by field.
    BinaryCompressed,
}

/// One field of a PCD header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PcdField {
    /// The field's name.
    pub name: String,
    /// `F` (float), `U` (unsigned) or `I` (signed).
    pub ty: u8,
    /// Bytes per value.
    pub size: usize,
    /// Values per point.
    pub count: usize,
}

/// A parsed PCD header.
#[derive(Debug, Clone, PartialEq)]
pub struct PcdHeader {
    /// The fields, in file order.
    pub fields: Vec<PcdField>,
    /// Points per row.
    pub width: usize,
    /// Rows (1 for unorganised clouds).
    pub height: usize,
    /// Number of points read.
    pub points: usize,
    /// `VIEWPOINT tx ty tz qw qx qy qz` (not applied to the points).
    pub viewpoint: [f64; 7],
    /// How the point data is stored.
    pub data: PcdData,
    /// Byte offset of the point data in the file (just after the `DATA` line).
    pub data_offset: usize,
}

fn header_err(path: &Path, what: String) -> FormatError {
    FormatError::Header {
        path: path.to_path_buf(),
        format: FORMAT,
        what,
    }
}

/// Parse a PCD header from the start of `bytes`.
pub fn parse_header(path: &Path, bytes: &[u8]) -> Result<PcdHeader, FormatError> {
    let mut names: Option<Vec<String>> = None;
    let mut sizes: Option<Vec<String>> = None;
    let mut types: Option<Vec<String>> = None;
    let mut counts: Option<Vec<String>> = None;
    let (mut width, mut height, mut points) = (None, None, None);
    let mut viewpoint = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let num = |key: &str, toks: &[&str], line_no: usize| -> Result<usize, FormatError> {
        match toks {
            [v] => v.parse::<usize>().map_err(|_| {
                header_err(
                    path,
                    format!("line {line_no}: {key} `{v}` is not a non-negative integer"),
                )
            }),
            _ => Err(header_err(
                path,
                format!("line {line_no}: {key} needs one value"),
            )),
        }
    };
    loop {
        if pos >= bytes.len() {
            return Err(header_err(
                path,
                "no DATA line (the header never ends)".into(),
            ));
        }
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |e| pos + e);
        let line = String::from_utf8_lossy(&bytes[pos..end]);
        pos = (end + 1).min(bytes.len());
        line_no += 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let key = it.next().unwrap_or_default();
        let toks: Vec<&str> = it.collect();
        let owned = || toks.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        match key {
            "VERSION" => {}
            "FIELDS" | "COLUMNS" => names = Some(owned()),
            "SIZE" => sizes = Some(owned()),
            "TYPE" => types = Some(owned()),
            "COUNT" => counts = Some(owned()),
            "WIDTH" => width = Some(num(key, &toks, line_no)?),
            "HEIGHT" => height = Some(num(key, &toks, line_no)?),
            "POINTS" => points = Some(num(key, &toks, line_no)?),
            "VIEWPOINT" => {
                let v: Vec<f64> = toks.iter().filter_map(|t| t.parse().ok()).collect();
                if v.len() != 7 || toks.len() != 7 {
                    return Err(header_err(
                        path,
                        format!("line {line_no}: VIEWPOINT needs 7 numbers"),
                    ));
                }
                viewpoint.copy_from_slice(&v);
            }
            "DATA" => {
                let data = match toks.first().map(|s| s.to_ascii_lowercase()).as_deref() {
                    Some("ascii") => PcdData::Ascii,
                    Some("binary") => PcdData::Binary,
                    Some("binary_compressed") => PcdData::BinaryCompressed,
                    other => {
                        return Err(header_err(
                            path,
                            format!(
                            "line {line_no}: DATA `{}` is not ascii, binary or binary_compressed",
                            other.unwrap_or("")
                        ),
                        ))
                    }
                };
                let names = names.ok_or_else(|| header_err(path, "no FIELDS line".into()))?;
                let sizes = sizes.ok_or_else(|| header_err(path, "no SIZE line".into()))?;
                let types = types.ok_or_else(|| header_err(path, "no TYPE line".into()))?;
                let counts = counts.unwrap_or_else(|| vec!["1".into(); names.len()]);
                if sizes.len() != names.len()
                    || types.len() != names.len()
                    || counts.len() != names.len()
                {
                    return Err(header_err(
                        path,
                        format!(
                            "{} FIELDS but {} SIZE, {} TYPE and {} COUNT values",
                            names.len(),
                            sizes.len(),
                            types.len(),
                            counts.len()
                        ),
                    ));
                }
                let mut fields = Vec::with_capacity(names.len());
                for (k, name) in names.iter().enumerate() {
                    let unknown = || FormatError::UnknownType {
                        path: path.to_path_buf(),
                        field: name.clone(),
                        ty: types[k].clone(),
                        size: sizes[k].clone(),
                    };
                    let size: usize = sizes[k].parse().map_err(|_| unknown())?;
                    let ty = match types[k].as_str() {
                        "F" => b'F',
                        "U" => b'U',
                        "I" => b'I',
                        _ => return Err(unknown()),
                    };
                    let ok = match ty {
                        b'F' => size == 4 || size == 8,
                        _ => matches!(size, 1 | 2 | 4 | 8),
                    };
                    if !ok {
                        return Err(unknown());
                    }
                    let count: usize =
                        counts[k].parse().ok().filter(|&c| c >= 1).ok_or_else(|| {
                            header_err(
                                path,
                                format!(
                                    "field `{name}`: COUNT `{}` is not a positive integer",
                                    counts[k]
                                ),
                            )
                        })?;
                    fields.push(PcdField {
                        name: name.clone(),
                        ty,
                        size,
                        count,
                    });
                }
                let height = height.unwrap_or(1);
                let wh = width
                    .map(|w| {
                        w.checked_mul(height)
                            .ok_or_else(|| header_err(path, "WIDTH x HEIGHT overflows".into()))
                    })
                    .transpose()?;
                let points = match (points, wh) {
                    (Some(p), Some(n)) if p != n => {
                        return Err(header_err(
                            path,
                            format!("POINTS {p} disagrees with WIDTH x HEIGHT = {n}"),
                        ))
                    }
                    (Some(p), _) => p,
                    (None, Some(n)) => n,
                    (None, None) => {
                        return Err(header_err(path, "neither POINTS nor WIDTH given".into()))
                    }
                };
                return Ok(PcdHeader {
                    fields,
                    width: width.unwrap_or(points),
                    height,
                    points,
                    viewpoint,
                    data,
                    data_offset: pos,
                });
            }
            other => {
                return Err(header_err(
                    path,
                    format!("line {line_no}: unknown header keyword `{other}`"),
                ));
            }
        }
    }
}

/// Read one little-endian value of PCD type `ty`/`size` as f64.
fn value(b: &[u8], ty: u8, size: usize) -> f64 {
    match (ty, size) {
        (b'F', 4) => f32::from_le_bytes(b[..4].try_into().unwrap_or([0; 4])) as f64,
        (b'F', _) => f64::from_le_bytes(b[..8].try_into().unwrap_or([0; 8])),
        (b'U', 1) => b[0] as f64,
        (b'U', 2) => u16::from_le_bytes([b[0], b[1]]) as f64,
        (b'U', 4) => u32::from_le_bytes(b[..4].try_into().unwrap_or([0; 4])) as f64,
        (b'U', _) => u64::from_le_bytes(b[..8].try_into().unwrap_or([0; 8])) as f64,
        (_, 1) => b[0] as i8 as f64,
        (_, 2) => i16::from_le_bytes([b[0], b[1]]) as f64,
        (_, 4) => i32::from_le_bytes(b[..4].try_into().unwrap_or([0; 4])) as f64,
        (_, _) => i64::from_le_bytes(b[..8].try_into().unwrap_or([0; 8])) as f64,
    }
}

/// Slots of the fields this reader keeps.
const SLOTS: [&[&str]; 7] = [
    &["x"],
    &["y"],
    &["z"],
    &["intensity", "i", "reflectivity"],
    &["ring", "line"],
    &["time", "t", "timestamp"],
    &["label"],
];

/// For each slot, the index of the field that fills it.
fn pick_fields(fields: &[PcdField]) -> [Option<usize>; 7] {
    let mut pick = [None; 7];
    for (slot, names) in SLOTS.iter().enumerate() {
        pick[slot] = names.iter().find_map(|want| {
            fields
                .iter()
                .position(|f| f.count == 1 && f.name.eq_ignore_ascii_case(want))
        });
    }
    pick
}

/// Read a PCD file: the cloud and, when it has a `label` field, the labels.
pub fn read_pcd(path: impl AsRef<Path>) -> Result<(PointCloud, Option<Vec<u32>>), FormatError> {
    let path = path.as_ref();
    let bytes = read_bytes(path, FORMAT)?;
    parse_pcd(path, &bytes)
}

/// Parse the bytes of a PCD file; `path` only names the file in errors.
pub fn parse_pcd(path: &Path, bytes: &[u8]) -> Result<(PointCloud, Option<Vec<u32>>), FormatError> {
    let h = parse_header(path, bytes)?;
    let pick = pick_fields(&h.fields);
    for (slot, field) in [(0, "x"), (1, "y"), (2, "z")] {
        if pick[slot].is_none() {
            return Err(FormatError::MissingField {
                path: path.to_path_buf(),
                format: FORMAT,
                field,
            });
        }
    }
    let n = h.points;
    let data = &bytes[h.data_offset..];
    let truncated = |what: String| FormatError::Truncated {
        path: path.to_path_buf(),
        format: FORMAT,
        what,
    };
    let bad_data = |what: String| FormatError::Data {
        path: path.to_path_buf(),
        format: FORMAT,
        what,
    };
    // Bytes per point and each field's byte offset within a point record.
    let mut offsets = Vec::with_capacity(h.fields.len());
    let mut rec: u128 = 0;
    for f in &h.fields {
        offsets.push(rec);
        rec += f.size as u128 * f.count as u128;
    }
    let total = rec * n as u128;
    // cols[slot][point], filled for the picked slots only.
    let mut cols: [Vec<f64>; 7] = Default::default();
    match h.data {
        PcdData::Binary | PcdData::BinaryCompressed => {
            let unpacked: std::borrow::Cow<[u8]> = if h.data == PcdData::Binary {
                if (data.len() as u128) < total {
                    return Err(truncated(format!(
                        "{n} points of {rec} bytes need {total} bytes of binary data, the file has {}",
                        data.len()
                    )));
                }
                data.into()
            } else {
                if n == 0 && data.len() < 8 {
                    return Ok((empty_cloud(&pick), pick[6].map(|_| Vec::new())));
                }
                if data.len() < 8 {
                    return Err(truncated(
                        "binary_compressed data lacks its 8-byte size prefix".into(),
                    ));
                }
                let csize = u32::from_le_bytes([data[0], data[1], data[2], data[3]]) as usize;
                let usize_ = u32::from_le_bytes([data[4], data[5], data[6], data[7]]) as u128;
                if usize_ != total {
                    return Err(bad_data(format!(
                        "binary_compressed uncompressed size {usize_} bytes, but {n} points of {rec} bytes need {total}"
                    )));
                }
                if data.len() - 8 < csize {
                    return Err(truncated(format!(
                        "binary_compressed data of {csize} bytes declared, {} present",
                        data.len() - 8
                    )));
                }
                lzf::decompress(&data[8..8 + csize], total as usize)
                    .map_err(|e| bad_data(format!("binary_compressed: {e}")))?
                    .into()
            };
            for (slot, f) in pick.iter().enumerate() {
                let Some(k) = *f else { continue };
                let fd = &h.fields[k];
                let (start, stride) = if h.data == PcdData::Binary {
                    (offsets[k] as usize, rec as usize)
                } else {
                    // Field-major: all earlier fields' values for every point come first.
                    ((offsets[k] * n as u128) as usize, fd.size)
                };
                cols[slot] = (0..n)
                    .map(|i| value(&unpacked[start + i * stride..], fd.ty, fd.size))
                    .collect();
            }
        }
        PcdData::Ascii => {
            let per_point: usize = h.fields.iter().map(|f| f.count).sum();
            // Token index of each picked field within a line.
            let mut tok_of = [0usize; 7];
            for (slot, f) in pick.iter().enumerate() {
                if let Some(k) = *f {
                    tok_of[slot] = h.fields[..k].iter().map(|f| f.count).sum();
                }
            }
            for c in cols.iter_mut() {
                c.reserve(n.min(data.len() / 2 + 1));
            }
            let text = String::from_utf8_lossy(data);
            let mut lines = text
                .lines()
                .enumerate()
                .filter(|(_, l)| !l.trim().is_empty());
            // A header's COUNT can claim more values than the data holds bytes (found by
            // tests/mutants.rs: a 64 GiB request); a line cannot hold more than that.
            let mut toks: Vec<&str> = Vec::with_capacity(per_point.min(data.len() / 2 + 1));
            for i in 0..n {
                let Some((line_idx, line)) = lines.next() else {
                    return Err(truncated(format!(
                        "the header declares {n} points, the ascii data has {i} lines"
                    )));
                };
                toks.clear();
                toks.extend(line.split_whitespace());
                if toks.len() != per_point {
                    return Err(bad_data(format!(
                        "data line {} (point {i}): {} values, the header declares {per_point}",
                        line_idx + 1,
                        toks.len()
                    )));
                }
                for (slot, f) in pick.iter().enumerate() {
                    if f.is_none() {
                        continue;
                    }
                    let t = toks[tok_of[slot]];
                    let v: f64 = t.parse().map_err(|_| {
                        bad_data(format!(
                            "data line {} (point {i}): `{t}` is not a number",
                            line_idx + 1
                        ))
                    })?;
                    cols[slot].push(v);
                }
            }
        }
    }
    let [x, y, z, inten, ring, time, label] = cols;
    let f32s = |v: Vec<f64>| v.into_iter().map(|v| v as f32).collect::<Vec<f32>>();
    let mut cloud = PointCloud {
        x: f32s(x),
        y: f32s(y),
        z: f32s(z),
        ..PointCloud::default()
    };
    if pick[3].is_some() {
        cloud.intensity = Some(f32s(inten));
    }
    if pick[4].is_some() {
        let mut r = Vec::with_capacity(ring.len());
        for (i, v) in ring.into_iter().enumerate() {
            let v = integer_in(v, u16::MAX as f64).ok_or_else(|| {
                bad_data(format!(
                    "point {i}: ring {v} is not an integer in 0..=65535"
                ))
            })?;
            r.push(v as u16);
        }
        cloud.ring = Some(r);
    }
    if let Some(k) = pick[5] {
        let f = &h.fields[k];
        let scale = if f.ty == b'F' { 1.0 } else { 1e-9 };
        let mut t: Vec<f64> = time.into_iter().map(|v| v * scale).collect();
        if f.name.eq_ignore_ascii_case("timestamp") {
            let t0 = t
                .iter()
                .copied()
                .filter(|v| v.is_finite())
                .fold(f64::INFINITY, f64::min);
            if t0.is_finite() {
                t.iter_mut().for_each(|v| *v -= t0);
            }
        }
        cloud.time = Some(f32s(t));
    }
    let labels = match pick[6] {
        None => None,
        Some(_) => {
            let mut l = Vec::with_capacity(label.len());
            for (i, v) in label.into_iter().enumerate() {
                let v = integer_in(v, u32::MAX as f64).ok_or_else(|| {
                    bad_data(format!(
                        "point {i}: label {v} is not an integer in 0..=4294967295"
                    ))
                })?;
                l.push(v as u32);
            }
            Some(l)
        }
    };
    Ok((cloud, labels))
}

fn empty_cloud(pick: &[Option<usize>; 7]) -> PointCloud {
    PointCloud {
        intensity: pick[3].map(|_| Vec::new()),
        ring: pick[4].map(|_| Vec::new()),
        time: pick[5].map(|_| Vec::new()),
        ..PointCloud::default()
    }
}
