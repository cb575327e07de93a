//! The ROS 2 messages a bag's drive reads, decoded from CDR ([`super::cdr`]), and their
//! encoders (used to write bags from KITTI data in tests and tools).
//!
//! `sensor_msgs/msg/PointCloud2` (x, y, z of FLOAT32 or FLOAT64; intensity, ring and time by
//! the names autolabel's PCD reader takes, values as stored), `sensor_msgs/msg/Image`
//! (`rgb8`, `bgr8`, `rgba8`, `bgra8`, `mono8`, `mono16`), `sensor_msgs/msg/CompressedImage`
//! (JPEG, PNG), `sensor_msgs/msg/CameraInfo` and `tf2_msgs/msg/TFMessage`.

use autolabel::PointCloud;
use image::RgbImage;
use nalgebra::{Matrix3, Matrix4, Quaternion, UnitQuaternion, Vector3};

use super::cdr::{CdrError, Reader, Writer};

type R<T> = Result<T, CdrError>;

/// Schema names.
pub const POINTCLOUD2: &str = "sensor_msgs/msg/PointCloud2";
/// Schema name of raw images.
pub const IMAGE: &str = "sensor_msgs/msg/Image";
/// Schema name of compressed images.
pub const COMPRESSED_IMAGE: &str = "sensor_msgs/msg/CompressedImage";
/// Schema name of camera calibration.
pub const CAMERA_INFO: &str = "sensor_msgs/msg/CameraInfo";
/// Schema name of transforms (`/tf_static`).
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";

/// `std_msgs/Header`: stamp and frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// Nanoseconds since the epoch (sec * 1e9 + nanosec).
    pub stamp_ns: u64,
    /// The coordinate frame.
    pub frame_id: String,
}

fn header(r: &mut Reader) -> R<Header> {
    let sec = r.i32("header.stamp.sec")?;
    let nsec = r.u32("header.stamp.nanosec")?;
    let frame_id = r.string("header.frame_id")?;
    Ok(Header {
        stamp_ns: (sec.max(0) as u64) * 1_000_000_000 + nsec as u64,
        frame_id,
    })
}

fn write_header(w: &mut Writer, h: &Header) {
    w.i32((h.stamp_ns / 1_000_000_000) as i32)
        .u32((h.stamp_ns % 1_000_000_000) as u32)
        .string(&h.frame_id);
}

/// Only the header of a message with one first (every stamped sensor message).
pub fn read_header(msg: &[u8]) -> R<Header> {
    header(&mut Reader::new(msg)?)
}

struct Field {
    name: String,
    offset: usize,
    datatype: u8,
}

/// Bytes of a PointField datatype (1..8), or `None` for an unknown one.
fn type_size(t: u8) -> Option<usize> {
    match t {
        1 | 2 => Some(1),
        3 | 4 => Some(2),
        5..=7 => Some(4),
        8 => Some(8),
        _ => None,
    }
}

fn value(b: &[u8], t: u8) -> f64 {
    let a4 = |b: &[u8]| [b[0], b[1], b[2], b[3]];
    match t {
        1 => b[0] as i8 as f64,
        2 => b[0] as f64,
        3 => i16::from_le_bytes([b[0], b[1]]) as f64,
        4 => u16::from_le_bytes([b[0], b[1]]) as f64,
        5 => i32::from_le_bytes(a4(b)) as f64,
        6 => u32::from_le_bytes(a4(b)) as f64,
        7 => f32::from_le_bytes(a4(b)) as f64,
        _ => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]),
    }
}

/// Decode a PointCloud2: its header and the points, in the message's order.
pub fn read_pointcloud2(msg: &[u8]) -> R<(Header, PointCloud)> {
    let mut r = Reader::new(msg)?;
    let h = header(&mut r)?;
    let height = r.u32("height")? as usize;
    let width = r.u32("width")? as usize;
    let nf = r.u32("fields")? as usize;
    let mut fields = Vec::with_capacity(nf.min(64));
    for _ in 0..nf {
        let name = r.string("fields.name")?;
        let offset = r.u32("fields.offset")? as usize;
        let datatype = r.u8("fields.datatype")?;
        let _count = r.u32("fields.count")?;
        fields.push(Field {
            name,
            offset,
            datatype,
        });
    }
    if r.u8("is_bigendian")? != 0 {
        return Err(CdrError("big-endian point data is not supported".into()));
    }
    let step = r.u32("point_step")? as usize;
    let _row_step = r.u32("row_step")?;
    let data = r.byte_seq("data")?;
    let n = height.saturating_mul(width);
    // (A stated size beyond the address space holds more bytes than any message.)
    if step == 0 || n.checked_mul(step).is_none_or(|b| data.len() < b) {
        return Err(CdrError(format!(
            "data holds {} bytes for {height} x {width} points of {step} bytes",
            data.len()
        )));
    }
    let find = |names: &[&str]| -> R<Option<&Field>> {
        let f = names
            .iter()
            .find_map(|want| fields.iter().find(|f| f.name.eq_ignore_ascii_case(want)));
        match f {
            Some(f) => match type_size(f.datatype) {
                Some(s) if f.offset + s <= step => Ok(Some(f)),
                _ => Err(CdrError(format!(
                    "field `{}`: datatype {} at offset {} does not fit a point of {step} bytes",
                    f.name, f.datatype, f.offset
                ))),
            },
            None => Ok(None),
        }
    };
    let column = |f: &Field| -> Vec<f32> {
        let s = type_size(f.datatype).unwrap_or(1);
        if f.datatype == 7 {
            // float32, the usual case: no conversion per value.
            return data[..n * step]
                .chunks_exact(step)
                .map(|p| {
                    let b = &p[f.offset..f.offset + 4];
                    f32::from_le_bytes([b[0], b[1], b[2], b[3]])
                })
                .collect();
        }
        (0..n)
            .map(|i| {
                let o = i * step + f.offset;
                value(&data[o..o + s], f.datatype) as f32
            })
            .collect()
    };
    let mut xyz = Vec::with_capacity(3);
    for axis in ["x", "y", "z"] {
        let f = find(&[axis])?.ok_or_else(|| CdrError(format!("no field `{axis}`")))?;
        xyz.push(column(f));
    }
    let z = xyz.pop().unwrap_or_default();
    let y = xyz.pop().unwrap_or_default();
    let x = xyz.pop().unwrap_or_default();
    let mut c = PointCloud::from_xyz(x, y, z);
    c.intensity = find(&["intensity", "i", "reflectivity"])?.map(column);
    c.ring = find(&["ring", "line"])?.map(|f| column(f).into_iter().map(|v| v as u16).collect());
    c.time = find(&["time", "t", "timestamp"])?.map(column);
    Ok((h, c))
}

/// Encode a PointCloud2 of float32 x, y, z, intensity (0 where the cloud has none), one row.
pub fn write_pointcloud2(h: &Header, c: &PointCloud) -> Vec<u8> {
    let mut w = Writer::default();
    write_header(&mut w, h);
    w.u32(1).u32(c.len() as u32).u32(4);
    for (k, name) in ["x", "y", "z", "intensity"].iter().enumerate() {
        w.string(name).u32(4 * k as u32).u8(7).u32(1);
    }
    w.u8(0).u32(16).u32(16 * c.len() as u32);
    let mut data = Vec::with_capacity(16 * c.len());
    for i in 0..c.len() {
        let it = c.intensity.as_ref().map_or(0.0, |v| v[i]);
        for v in [c.x[i], c.y[i], c.z[i], it] {
            data.extend(v.to_le_bytes());
        }
    }
    w.byte_seq(&data).u8(1);
    w.finish()
}

/// Decode a raw Image to RGB.
pub fn read_image(msg: &[u8]) -> R<(Header, RgbImage)> {
    let mut r = Reader::new(msg)?;
    let h = header(&mut r)?;
    let height = r.u32("height")?;
    let width = r.u32("width")?;
    let enc = r.string("encoding")?;
    let big = r.u8("is_bigendian")? != 0;
    let step = r.u32("step")? as usize;
    let data = r.byte_seq("data")?;
    let (ch, order): (usize, [usize; 3]) = match enc.as_str() {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        "mono8" | "8UC1" => (1, [0, 0, 0]),
        "mono16" | "16UC1" => (2, [0, 0, 0]),
        other => {
            return Err(CdrError(format!(
                "image encoding `{other}` is not supported"
            )))
        }
    };
    let (w, hh) = (width as usize, height as usize);
    if step < w * ch || data.len() < step * hh {
        return Err(CdrError(format!(
            "image data holds {} bytes for {width} x {height} `{enc}` with step {step}",
            data.len()
        )));
    }
    let mut out = RgbImage::new(width, height);
    for (y, row) in data.chunks(step).take(hh).enumerate() {
        for x in 0..w {
            let p = &row[x * ch..x * ch + ch];
            let px = if ch == 2 {
                let v = if big { p[0] } else { p[1] };
                [v, v, v]
            } else {
                [p[order[0]], p[order[1]], p[order[2]]]
            };
            out.put_pixel(x as u32, y as u32, image::Rgb(px));
        }
    }
    Ok((h, out))
}

/// Encode an `rgb8` Image.
pub fn write_image(h: &Header, img: &RgbImage) -> Vec<u8> {
    let mut w = Writer::default();
    write_header(&mut w, h);
    w.u32(img.height())
        .u32(img.width())
        .string("rgb8")
        .u8(0)
        .u32(3 * img.width())
        .byte_seq(img.as_raw());
    w.finish()
}

/// Decode a CompressedImage: header, format, the encoded bytes.
pub fn read_compressed(msg: &[u8]) -> R<(Header, String, &[u8])> {
    let mut r = Reader::new(msg)?;
    let h = header(&mut r)?;
    let format = r.string("format")?;
    let data = r.byte_seq("data")?;
    Ok((h, format, data))
}

/// Encode a CompressedImage.
pub fn write_compressed(h: &Header, format: &str, data: &[u8]) -> Vec<u8> {
    let mut w = Writer::default();
    write_header(&mut w, h);
    w.string(format).byte_seq(data);
    w.finish()
}

/// A CameraInfo: size, model and matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    /// Header (frame: the camera's optical frame).
    pub header: Header,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// `plumb_bob`, `rational_polynomial`, ...
    pub distortion_model: String,
    /// Distortion coefficients.
    pub d: Vec<f64>,
    /// Intrinsics, row-major.
    pub k: [f64; 9],
    /// Rectification rotation, row-major.
    pub r: [f64; 9],
    /// Projection of the rectified image, row-major 3x4.
    pub p: [f64; 12],
}

/// Decode a CameraInfo.
pub fn read_camera_info(msg: &[u8]) -> R<CameraInfo> {
    let mut r = Reader::new(msg)?;
    let header = header(&mut r)?;
    let height = r.u32("height")?;
    let width = r.u32("width")?;
    let distortion_model = r.string("distortion_model")?;
    let nd = r.u32("d")? as usize;
    if nd > 64 {
        return Err(CdrError(format!("d: {nd} distortion coefficients")));
    }
    let d = r.f64s(nd, "d")?;
    let arr = |v: Vec<f64>| v;
    let k = arr(r.f64s(9, "k")?);
    let rr = arr(r.f64s(9, "r")?);
    let p = arr(r.f64s(12, "p")?);
    let mut info = CameraInfo {
        header,
        width,
        height,
        distortion_model,
        d,
        k: [0.0; 9],
        r: [0.0; 9],
        p: [0.0; 12],
    };
    info.k.copy_from_slice(&k);
    info.r.copy_from_slice(&rr);
    info.p.copy_from_slice(&p);
    Ok(info)
}

/// Encode a CameraInfo (binning 0, empty region of interest).
pub fn write_camera_info(c: &CameraInfo) -> Vec<u8> {
    let mut w = Writer::default();
    write_header(&mut w, &c.header);
    w.u32(c.height)
        .u32(c.width)
        .string(&c.distortion_model)
        .u32(c.d.len() as u32);
    for v in c.d.iter().chain(&c.k).chain(&c.r).chain(&c.p) {
        w.f64(*v);
    }
    w.u32(0).u32(0).u32(0).u32(0).u32(0).u32(0).u8(0);
    w.finish()
}

/// One transform of a TFMessage: `parent <- child`.
#[derive(Debug, Clone, PartialEq)]
pub struct Transform {
    /// The parent frame (`header.frame_id`).
    pub parent: String,
    /// The child frame.
    pub child: String,
    /// Child to parent, metres.
    pub translation: [f64; 3],
    /// Child to parent, quaternion `x, y, z, w`.
    pub rotation_xyzw: [f64; 4],
}

impl Transform {
    /// As a 4x4 (child to parent).
    pub fn matrix(&self) -> Matrix4<f64> {
        let [x, y, z, w] = self.rotation_xyzw;
        let q = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let mut m = Matrix4::identity();
        let r: Matrix3<f64> = *q.to_rotation_matrix().matrix();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        m.fixed_view_mut::<3, 1>(0, 3)
            .copy_from(&Vector3::from(self.translation));
        m
    }
}

/// Decode a TFMessage.
pub fn read_tf(msg: &[u8]) -> R<Vec<Transform>> {
    let mut r = Reader::new(msg)?;
    let n = r.u32("transforms")? as usize;
    let mut out = Vec::with_capacity(n.min(1024));
    for _ in 0..n {
        let h = header(&mut r)?;
        let child = r.string("child_frame_id")?;
        let t = r.f64s(3, "translation")?;
        let q = r.f64s(4, "rotation")?;
        out.push(Transform {
            parent: h.frame_id,
            child,
            translation: [t[0], t[1], t[2]],
            rotation_xyzw: [q[0], q[1], q[2], q[3]],
        });
    }
    Ok(out)
}

/// Encode a TFMessage (stamps 0, as static transforms are).
pub fn write_tf(ts: &[Transform]) -> Vec<u8> {
    let mut w = Writer::default();
    w.u32(ts.len() as u32);
    for t in ts {
        write_header(
            &mut w,
            &Header {
                stamp_ns: 0,
                frame_id: t.parent.clone(),
            },
        );
        w.string(&t.child);
        for v in t.translation.iter().chain(&t.rotation_xyzw) {
            w.f64(*v);
        }
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2^31 x 2^31 points of 16 bytes: more than the address space (found by the `mcap`
    /// fuzz target, where the product overflowed and panicked).
    #[test]
    fn a_pointcloud2_whose_stated_size_overflows_is_an_error() {
        let h = Header {
            stamp_ns: 1,
            frame_id: "v".into(),
        };
        let mut w = Writer::default();
        write_header(&mut w, &h);
        w.u32(1 << 31).u32(1 << 31).u32(1);
        w.string("x").u32(0).u8(7).u32(1);
        w.u8(0).u32(16).u32(16);
        w.byte_seq(&[0u8; 32]).u8(1);
        let e = read_pointcloud2(&w.finish()).unwrap_err();
        assert!(e.0.contains("points of 16 bytes"), "{}", e.0);
    }
}
