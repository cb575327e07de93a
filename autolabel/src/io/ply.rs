//! PLY point clouds (Stanford polygon format): ascii, `binary_little_endian` and
//! `binary_big_endian`, read with `ply-rs-bw`, written by hand as binary little endian.
//!
//! Reading takes element `vertex` and these properties (names compared ASCII-case-insensitively;
//! any scalar type, converted):
//! - `x`, `y`, `z` (required);
//! - intensity: `intensity`, `scalar_intensity` (CloudCompare), `reflectance`;
//! - ring: `ring`, `scalar_ring` (must hold integers 0..=65535);
//! - time: `time`, `scalar_time` (seconds);
//! - label: `label`, `scalar_label` (raw SemanticKITTI entries, integers 0..=2^32-1; a
//!   negative `int` is the two's complement bit pattern of an entry at or above 2^31, an
//!   instance id of 32768 or more, as this module writes it).
//!
//! Other properties and other elements (faces, ...) are skipped. Binary payloads are parsed by
//! `ply-rs-bw`; ascii payloads by this module, because that crate's ascii grammar rejects the
//! `nan`/`inf` tokens PCL and others write (`nan`, `NaN`, `-nan`, `inf` are accepted here).
//! Before parsing the payload the
//! reader checks that the file is long enough for every element the header declares, so a
//! truncated file is [`FormatError::Truncated`] and a header declaring billions of elements
//! cannot make the reader allocate or loop without end.
//!
//! Writing gives `x y z` float, then `intensity` float, `ring` ushort and `time` float when the
//! cloud has them, and with labels a `label` int plus `red green blue` uchar from
//! [`crate::classes::color`] of the label's class, so the file opens coloured in
//! CloudCompare or MeshLab. The label is an `int` (the raw entry's 32 bits, read as signed),
//! not a `uint`: open3d's PLY reader drops `uint` properties and keeps `int` ones, and every
//! entry of a labeller output (class only, instance 0) reads as the same number either way.
//! Files written before as `uint label` read back unchanged.

use super::{read_bytes, write_atomic, FormatError};
use crate::classes::{class_of, color};
use crate::PointCloud;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{Encoding, Header, Property, PropertyAccess, PropertyType, ScalarType};
use std::path::Path;

const FORMAT: &str = "PLY";

const X: usize = 0;
const Y: usize = 1;
const Z: usize = 2;
const INTENSITY: usize = 3;
const RING: usize = 4;
const TIME: usize = 5;
const LABEL: usize = 6;

/// Which of the seven slots a property name fills.
fn slot_of(name: &str) -> Option<usize> {
    let is = |s: &str| name.eq_ignore_ascii_case(s);
    if is("x") {
        Some(X)
    } else if is("y") {
        Some(Y)
    } else if is("z") {
        Some(Z)
    } else if is("intensity") || is("scalar_intensity") || is("reflectance") {
        Some(INTENSITY)
    } else if is("ring") || is("scalar_ring") {
        Some(RING)
    } else if is("time") || is("scalar_time") {
        Some(TIME)
    } else if is("label") || is("scalar_label") {
        Some(LABEL)
    } else {
        None
    }
}

/// One PLY element as the seven values this reader keeps.
#[derive(Debug, Clone, Copy)]
struct Vertex([f64; 7]);

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex([0.0; 7])
    }
    fn set_property(&mut self, name: &str, p: Property) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::PropertyAccessResult::{Ignored, Set};
        let Some(slot) = slot_of(name) else {
            return Ignored;
        };
        let v = match p {
            Property::Char(v) => v as f64,
            Property::UChar(v) => v as f64,
            Property::Short(v) => v as f64,
            Property::UShort(v) => v as f64,
            Property::Int(v) => v as f64,
            Property::UInt(v) => v as f64,
            Property::Float(v) => v as f64,
            Property::Double(v) => v,
            _ => return Ignored,
        };
        self.0[slot] = v;
        Set
    }
}

fn scalar_size(t: &ScalarType) -> usize {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

/// Read a PLY file: the cloud and, when the vertices have a `label` property, the labels.
pub fn read_ply(path: impl AsRef<Path>) -> Result<(PointCloud, Option<Vec<u32>>), FormatError> {
    let path = path.as_ref();
    let bytes = read_bytes(path, FORMAT)?;
    parse_ply(path, &bytes)
}

/// Parse the bytes of a PLY file; `path` only names the file in errors.
pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<(PointCloud, Option<Vec<u32>>), FormatError> {
    let header_err = |what: String| FormatError::Header {
        path: path.to_path_buf(),
        format: FORMAT,
        what,
    };
    if !bytes.starts_with(b"ply") {
        return Err(header_err("the file does not start with `ply`".into()));
    }
    let parser = Parser::<Vertex>::new();
    let mut reader = Reader::new(bytes);
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| header_err(e.to_string()))?;
    let body: &[u8] = reader.get_ref();
    check_payload_size(path, &header, body)?;

    let vertex_def = header
        .elements
        .get("vertex")
        .ok_or_else(|| header_err("no `vertex` element".into()))?;
    // Which slots the vertex element really has (as scalars).
    let mut present = [false; 7];
    let mut signed_label = false;
    for (name, p) in &vertex_def.properties {
        if let (Some(slot), PropertyType::Scalar(t)) = (slot_of(name), &p.data_type) {
            present[slot] = true;
            signed_label |= slot == LABEL && *t == ScalarType::Int;
        }
    }
    for (slot, field) in [(X, "x"), (Y, "y"), (Z, "z")] {
        if !present[slot] {
            return Err(FormatError::MissingField {
                path: path.to_path_buf(),
                format: FORMAT,
                field,
            });
        }
    }

    let ascii_verts;
    let payload;
    let verts: &[Vertex] = if header.encoding == Encoding::Ascii {
        ascii_verts = read_ascii_vertices(path, &header, body)?;
        &ascii_verts
    } else {
        payload = parser.read_payload(&mut reader, &header).map_err(|e| {
            let what = e.to_string();
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                FormatError::Truncated {
                    path: path.to_path_buf(),
                    format: FORMAT,
                    what,
                }
            } else {
                FormatError::Data {
                    path: path.to_path_buf(),
                    format: FORMAT,
                    what,
                }
            }
        })?;
        payload.get("vertex").map(Vec::as_slice).unwrap_or(&[])
    };
    let col = |slot: usize| verts.iter().map(|v| v.0[slot] as f32).collect::<Vec<f32>>();
    let mut cloud = PointCloud {
        x: col(X),
        y: col(Y),
        z: col(Z),
        ..PointCloud::default()
    };
    if present[INTENSITY] {
        cloud.intensity = Some(col(INTENSITY));
    }
    if present[TIME] {
        cloud.time = Some(col(TIME));
    }
    if present[RING] {
        let mut ring = Vec::with_capacity(verts.len());
        for (i, v) in verts.iter().enumerate() {
            ring.push(
                integer_in(v.0[RING], u16::MAX as f64).ok_or_else(|| FormatError::Data {
                    path: path.to_path_buf(),
                    format: FORMAT,
                    what: format!(
                        "vertex {i}: ring {} is not an integer in 0..=65535",
                        v.0[RING]
                    ),
                })? as u16,
            );
        }
        cloud.ring = Some(ring);
    }
    let labels = if present[LABEL] {
        let mut labels = Vec::with_capacity(verts.len());
        for (i, v) in verts.iter().enumerate() {
            labels.push(label_entry(v.0[LABEL], signed_label).ok_or_else(|| {
                FormatError::Data {
                    path: path.to_path_buf(),
                    format: FORMAT,
                    what: format!(
                        "vertex {i}: label {} is not an integer in 0..=4294967295",
                        v.0[LABEL]
                    ),
                }
            })?);
        }
        Some(labels)
    } else {
        None
    };
    Ok((cloud, labels))
}

/// Read the vertices of an ascii payload. Done here rather than by `ply-rs-bw`, whose ascii
/// grammar rejects `nan` and `inf` (which PCL and others write for missing returns): each
/// element is one line; a list is its length then that many values.
fn read_ascii_vertices(
    path: &Path,
    header: &Header,
    body: &[u8],
) -> Result<Vec<Vertex>, FormatError> {
    let data_err = |what: String| FormatError::Data {
        path: path.to_path_buf(),
        format: FORMAT,
        what,
    };
    let text = String::from_utf8_lossy(body);
    let mut lines = text.lines().enumerate();
    for (name, def) in &header.elements {
        let is_vertex = name == "vertex";
        let cap = if is_vertex {
            def.count.min(body.len() / 2 + 1)
        } else {
            0
        };
        let mut out = Vec::with_capacity(cap);
        for e in 0..def.count {
            let Some((line_idx, line)) = lines.next() else {
                return Err(FormatError::Truncated {
                    path: path.to_path_buf(),
                    format: FORMAT,
                    what: format!("element `{name}` {e} of {}: the data ends", def.count),
                });
            };
            let at = || format!("data line {} (element `{name}` {e})", line_idx + 1);
            let mut toks = line.split_whitespace();
            let mut v = Vertex::new();
            for (pname, p) in &def.properties {
                let mut next = || {
                    toks.next()
                        .ok_or_else(|| data_err(format!("{}: too few values", at())))
                };
                match &p.data_type {
                    PropertyType::Scalar(_) => {
                        let t = next()?;
                        if let Some(slot) = slot_of(pname).filter(|_| is_vertex) {
                            v.0[slot] = t.parse().map_err(|_| {
                                data_err(format!("{}: `{t}` is not a number", at()))
                            })?;
                        }
                    }
                    PropertyType::List(..) => {
                        let t = next()?;
                        let len: usize = t.parse().map_err(|_| {
                            data_err(format!("{}: list length `{t}` is not an integer", at()))
                        })?;
                        for _ in 0..len {
                            next()?;
                        }
                    }
                }
            }
            if toks.next().is_some() {
                return Err(data_err(format!(
                    "{}: more values than the header declares",
                    at()
                )));
            }
            if is_vertex {
                out.push(v);
            }
        }
        if is_vertex {
            let last = header.elements.keys().last().is_some_and(|k| k == name);
            let extra = if last {
                lines.find(|(_, l)| !l.trim().is_empty())
            } else {
                None
            };
            if let Some((i, _)) = extra {
                return Err(data_err(format!(
                    "data line {} comes after the {} vertices the header declares (its count is wrong)",
                    i + 1,
                    def.count
                )));
            }
            return Ok(out);
        }
    }
    Ok(Vec::new())
}

/// A label value as the raw 32-bit entry: an integer in `0..=2^32-1`, or, when the property is
/// a signed 32-bit `int`, a negative integer taken as its two's complement bit pattern.
fn label_entry(v: f64, signed: bool) -> Option<u32> {
    if signed && v < 0.0 && v >= i32::MIN as f64 && v.fract() == 0.0 {
        return Some(v as i32 as u32);
    }
    integer_in(v, u32::MAX as f64).map(|v| v as u32)
}

/// `v` as an integer when it is one in `0..=max`.
pub(crate) fn integer_in(v: f64, max: f64) -> Option<f64> {
    (v >= 0.0 && v <= max && v.fract() == 0.0).then_some(v)
}

/// Check that `body` can hold every element the header declares: in binary, at least
/// `count x (minimum element size)` bytes; in ascii, at least one line per element.
fn check_payload_size(path: &Path, header: &Header, body: &[u8]) -> Result<(), FormatError> {
    let truncated = |what: String| FormatError::Truncated {
        path: path.to_path_buf(),
        format: FORMAT,
        what,
    };
    let mut need: u128 = 0;
    let mut elements: u128 = 0;
    for (name, def) in &header.elements {
        if def.count > 0 && def.properties.is_empty() {
            return Err(FormatError::Header {
                path: path.to_path_buf(),
                format: FORMAT,
                what: format!("element `{name}` has {} entries but no property", def.count),
            });
        }
        let min_size = record_size(def);
        need += def.count as u128 * min_size as u128;
        elements += def.count as u128;
    }
    match header.encoding {
        Encoding::Ascii => {
            // Each element is one line; the last may lack its newline.
            let lines = body.iter().filter(|&&b| b == b'\n').count() as u128
                + u128::from(!body.is_empty() && !body.ends_with(b"\n"));
            if lines < elements {
                return Err(truncated(format!(
                    "the header declares {elements} elements (one line each), the data has {lines} lines"
                )));
            }
        }
        Encoding::BinaryLittleEndian | Encoding::BinaryBigEndian => {
            if (body.len() as u128) < need {
                return Err(truncated(format!(
                    "the header declares elements needing at least {need} bytes of data, the file has {} after the header",
                    body.len()
                )));
            }
            // With fixed-size elements (no lists) the size is exact: a whole record more
            // than the header declares means the count is wrong, not padding.
            let fixed = header.elements.values().all(|d| {
                d.properties
                    .values()
                    .all(|p| matches!(p.data_type, PropertyType::Scalar(_)))
            });
            let last = header
                .elements
                .values()
                .last()
                .map_or(0, |d| record_size(d) as u128);
            let extra = body.len() as u128 - need;
            if fixed && last > 0 && extra >= last {
                return Err(FormatError::Data {
                    path: path.to_path_buf(),
                    format: FORMAT,
                    what: format!(
                        "{extra} bytes of data after the {elements} elements the header declares (its counts are wrong)"
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Bytes of one record of an element (its scalars; a list counts its length's size).
fn record_size(def: &ply_rs_bw::ply::ElementDef) -> usize {
    def.properties
        .values()
        .map(|p| match &p.data_type {
            PropertyType::Scalar(t) => scalar_size(t),
            PropertyType::List(index, _) => scalar_size(index),
        })
        .sum()
}

/// The bytes of a binary little-endian PLY file for `cloud` (and labels, one per point).
pub fn encode_ply(cloud: &PointCloud, labels: Option<&[u32]>) -> Vec<u8> {
    let n = cloud.len();
    let mut h =
        String::from("ply\nformat binary_little_endian 1.0\ncomment written by roadlabel\n");
    h += &format!("element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n");
    if cloud.intensity.is_some() {
        h += "property float intensity\n";
    }
    if cloud.ring.is_some() {
        h += "property ushort ring\n";
    }
    if cloud.time.is_some() {
        h += "property float time\n";
    }
    if labels.is_some() {
        h += "property int label\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n";
    }
    h += "end_header\n";
    let mut out = h.into_bytes();
    for i in 0..n {
        for v in [cloud.x[i], cloud.y[i], cloud.z[i]] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        if let Some(v) = &cloud.intensity {
            out.extend_from_slice(&v[i].to_le_bytes());
        }
        if let Some(v) = &cloud.ring {
            out.extend_from_slice(&v[i].to_le_bytes());
        }
        if let Some(v) = &cloud.time {
            out.extend_from_slice(&v[i].to_le_bytes());
        }
        if let Some(l) = labels {
            // The same 32 bits as the raw entry, declared `int` (see the module doc).
            out.extend_from_slice(&(l[i] as i32).to_le_bytes());
            out.extend_from_slice(&color(class_of(l[i])));
        }
    }
    out
}

/// Write a binary little-endian PLY file atomically (see the module doc for the properties).
pub fn write_ply(
    path: impl AsRef<Path>,
    cloud: &PointCloud,
    labels: Option<&[u32]>,
) -> Result<(), FormatError> {
    let path = path.as_ref();
    super::check_writable(path, cloud, labels)?;
    write_atomic(path, &encode_ply(cloud, labels))
}
