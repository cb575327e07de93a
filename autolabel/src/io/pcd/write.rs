//! Writing PCD v0.7 files (ascii, binary, binary_compressed).

use super::PcdData;
use crate::io::{lzf, write_atomic, FormatError};
use crate::PointCloud;
use std::path::Path;

/// A field being written: name, TYPE letter, SIZE in bytes, one value per point.
type Column<'a> = (&'a str, char, usize, Vec<f64>);

/// The bytes of a PCD v0.7 file for `cloud` (and labels): fields `x y z` F4, then
/// `intensity` F4, `ring` U2, `time` F4 and `label` U4 when present; `WIDTH n HEIGHT 1`.
/// Ascii writes floats in Rust's shortest round-trip form and NaN as `nan`, as PCL does.
pub fn encode_pcd(cloud: &PointCloud, labels: Option<&[u32]>, data: PcdData) -> Vec<u8> {
    let n = cloud.len();
    // (name, type, size, values as f64 per point)
    let mut cols: Vec<Column> = vec![
        ("x", 'F', 4, cloud.x.iter().map(|&v| v as f64).collect()),
        ("y", 'F', 4, cloud.y.iter().map(|&v| v as f64).collect()),
        ("z", 'F', 4, cloud.z.iter().map(|&v| v as f64).collect()),
    ];
    if let Some(v) = &cloud.intensity {
        cols.push(("intensity", 'F', 4, v.iter().map(|&v| v as f64).collect()));
    }
    if let Some(v) = &cloud.ring {
        cols.push(("ring", 'U', 2, v.iter().map(|&v| v as f64).collect()));
    }
    if let Some(v) = &cloud.time {
        cols.push(("time", 'F', 4, v.iter().map(|&v| v as f64).collect()));
    }
    if let Some(l) = labels {
        cols.push(("label", 'U', 4, l.iter().map(|&v| v as f64).collect()));
    }
    let join = |f: &dyn Fn(&Column) -> String| cols.iter().map(f).collect::<Vec<_>>().join(" ");
    let data_name = match data {
        PcdData::Ascii => "ascii",
        PcdData::Binary => "binary",
        PcdData::BinaryCompressed => "binary_compressed",
    };
    let header = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}\n\
         WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data_name}\n",
        join(&|c| c.0.to_string()),
        join(&|c| c.2.to_string()),
        join(&|c| c.1.to_string()),
        join(&|_| "1".to_string()),
    );
    let mut out = header.into_bytes();
    let put = |buf: &mut Vec<u8>, ty: char, v: f64| match ty {
        'F' => buf.extend_from_slice(&(v as f32).to_le_bytes()),
        _ => buf.extend_from_slice(&(v as u32).to_le_bytes()),
    };
    let put_sized = |buf: &mut Vec<u8>, ty: char, size: usize, v: f64| {
        if size == 2 {
            buf.extend_from_slice(&(v as u16).to_le_bytes());
        } else {
            put(buf, ty, v);
        }
    };
    match data {
        PcdData::Ascii => {
            for i in 0..n {
                let line = cols
                    .iter()
                    .map(|c| {
                        let v = c.3[i];
                        if c.1 == 'F' {
                            let f = v as f32;
                            if f.is_nan() {
                                "nan".to_string()
                            } else {
                                format!("{f}")
                            }
                        } else {
                            format!("{}", v as u64)
                        }
                    })
                    .collect::<Vec<_>>()
                    .join(" ");
                out.extend_from_slice(line.as_bytes());
                out.push(b'\n');
            }
        }
        PcdData::Binary => {
            for i in 0..n {
                for c in &cols {
                    put_sized(&mut out, c.1, c.2, c.3[i]);
                }
            }
        }
        PcdData::BinaryCompressed => {
            let mut raw = Vec::new();
            for c in &cols {
                for &v in &c.3 {
                    put_sized(&mut raw, c.1, c.2, v);
                }
            }
            let comp = lzf::compress(&raw);
            out.extend_from_slice(&(comp.len() as u32).to_le_bytes());
            out.extend_from_slice(&(raw.len() as u32).to_le_bytes());
            out.extend_from_slice(&comp);
        }
    }
    out
}

/// Write a binary PCD file atomically (see [`encode_pcd`] for the fields).
pub fn write_pcd(
    path: impl AsRef<Path>,
    cloud: &PointCloud,
    labels: Option<&[u32]>,
) -> Result<(), FormatError> {
    write_pcd_as(path, cloud, labels, PcdData::Binary)
}

/// Write a PCD file atomically with the chosen data encoding.
pub fn write_pcd_as(
    path: impl AsRef<Path>,
    cloud: &PointCloud,
    labels: Option<&[u32]>,
    data: PcdData,
) -> Result<(), FormatError> {
    let path = path.as_ref();
    crate::io::check_writable(path, cloud, labels)?;
    write_atomic(path, &encode_pcd(cloud, labels, data))
}
