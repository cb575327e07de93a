//! Our own TOML rig format: one `[[camera]]` table per camera.
//!
//! ```toml
//! [[camera]]
//! name = "image_2"          # as typed on the command line; unique
//! width = 1242              # pixels; width = height = 0 (or both left out): taken from the image
//! height = 375
//! fx = 721.5377             # intrinsics in pixels, pixel centres at integers ...
//! fy = 721.5377
//! cx = 609.5593
//! cy = 172.854
//! # ... or instead: k = [fx, s, cx, 0, fy, cy, 0, 0, 1] (9 numbers or 3 rows of 3)
//! distortion = { k1 = -0.37, k2 = 0.2, p1 = 0.002, p2 = 0.001, k3 = -0.07 }  # optional, OpenCV
//! rect = [1, 0, 0, 0, 1, 0, 0, 0, 1]  # optional rectification rotation (9 numbers or 3 rows)
//! # lidar-to-camera transform X_cam = T x: 16 numbers row-major (or 4 rows of 4) ...
//! t_cam_lidar = [0, -1, 0, 0,  0, 0, -1, -0.08,  1, 0, 0, -0.27,  0, 0, 0, 1]
//! # ... or a `rotation` and a `translation` (the parts of t_cam_lidar, translation in metres in
//! # the camera frame) or a `position` (the camera centre in the lidar frame, metres):
//! # rotation = [0, -1, 0,  0, 0, -1,  1, 0, 0]     # R_cam_lidar, 9 numbers or 3 rows
//! # rotation = { roll = 0, pitch = 5, yaw = 0 }    # mount attitude, degrees, see below
//! # translation = [0, -0.08, -0.27]                # or: position = [0.27, 0, -0.08]
//! ```
//!
//! `rotation = { roll, pitch, yaw }` is the camera's mount attitude in the lidar frame
//! ([`geometry::mount_rotation_deg`]): all zero looks along lidar +x with image right = lidar
//! -y and image down = lidar -z; positive yaw turns the camera left, positive pitch tilts it
//! down, roll turns it about the viewing direction; the attitude is
//! `Rz(yaw) * Ry(pitch) * Rx(roll)`.
//!
//! A full example is `calib/examples/rig.toml`. Unknown keys are errors (a misspelt `translaton`
//! must not silently give a zero translation). [`write()`] writes `fx fy cx cy` (or `k` when
//! there is skew), `distortion` and `rect` when present, and `t_cam_lidar` as 4 rows; reading
//! it back gives the same [`Rig`] bit for bit (numbers are written in Rust's shortest
//! round-trip form).

use std::path::Path;

use nalgebra::{Matrix3, Matrix4, Vector3};
use serde::Deserialize;

use crate::camera::{Camera, Distortion, Rig};
use crate::error::CalibError;
use crate::geometry;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigFile {
    #[serde(default)]
    camera: Vec<CameraEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraEntry {
    name: String,
    #[serde(default)]
    width: u32,
    #[serde(default)]
    height: u32,
    fx: Option<f64>,
    fy: Option<f64>,
    cx: Option<f64>,
    cy: Option<f64>,
    k: Option<Numbers>,
    distortion: Option<DistortionEntry>,
    rect: Option<Numbers>,
    t_cam_lidar: Option<Numbers>,
    rotation: Option<RotationEntry>,
    translation: Option<Vec<f64>>,
    position: Option<Vec<f64>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct DistortionEntry {
    k1: f64,
    k2: f64,
    p1: f64,
    p2: f64,
    k3: f64,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Numbers {
    Flat(Vec<f64>),
    Rows(Vec<Vec<f64>>),
}

impl Numbers {
    fn flat(self) -> Vec<f64> {
        match self {
            Numbers::Flat(v) => v,
            Numbers::Rows(r) => r.concat(),
        }
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RotationEntry {
    Matrix(Numbers),
    Rpy {
        #[serde(default)]
        roll: f64,
        #[serde(default)]
        pitch: f64,
        #[serde(default)]
        yaw: f64,
    },
}

/// Read a TOML rig file.
pub fn read(path: &Path) -> Result<Rig, CalibError> {
    let text = std::fs::read_to_string(path).map_err(|e| CalibError::io(path, e))?;
    parse(path, &text)
}

/// Parse TOML rig text (read from `path`, named in errors).
pub fn parse(path: &Path, text: &str) -> Result<Rig, CalibError> {
    if text.trim().is_empty() {
        return Err(CalibError::Empty {
            path: path.to_path_buf(),
        });
    }
    let file: RigFile = toml::from_str(text).map_err(|e| CalibError::Syntax {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    if file.camera.is_empty() {
        return Err(CalibError::missing(path, "[[camera]]"));
    }
    let mut rig = Rig::default();
    for e in file.camera {
        let cam = entry_to_camera(path, e)?;
        if rig.camera(&cam.name).is_some() {
            return Err(CalibError::invalid(
                path,
                format!("camera `{}` listed twice", cam.name),
            ));
        }
        rig.cameras.push(cam);
    }
    Ok(rig)
}

fn count(path: &Path, key: &str, v: &[f64], n: &[usize]) -> Result<(), CalibError> {
    crate::text::check_count(path, key, v, n)
}

fn entry_to_camera(path: &Path, e: CameraEntry) -> Result<Camera, CalibError> {
    let name = e.name.trim().to_string();
    if name.is_empty() || name.contains(char::is_whitespace) {
        return Err(CalibError::invalid(
            path,
            format!("camera name `{}` must be one word", e.name),
        ));
    }
    let key = |k: &str| format!("camera[{name}].{k}");
    if (e.width == 0) != (e.height == 0) {
        return Err(CalibError::invalid(
            path,
            format!(
                "{}: width and height must both be set or both be 0",
                key("size")
            ),
        ));
    }
    let k = match (e.k, e.fx, e.fy, e.cx, e.cy) {
        (Some(k), None, None, None, None) => {
            let v = k.flat();
            count(path, &key("k"), &v, &[9])?;
            geometry::mat3(&v)
        }
        (None, Some(fx), Some(fy), Some(cx), Some(cy)) => {
            Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0)
        }
        _ => {
            return Err(CalibError::invalid(
                path,
                format!(
                    "{}: give either all of `fx fy cx cy` or `k`",
                    key("intrinsics")
                ),
            ))
        }
    };
    geometry::check_intrinsics(path, &key("k"), &k)?;
    let rect = match e.rect {
        None => None,
        Some(r) => {
            let v = r.flat();
            count(path, &key("rect"), &v, &[9])?;
            let r = geometry::mat3(&v);
            geometry::check_rotation(path, &key("rect"), &r)?;
            Some(r)
        }
    };
    let t_cam_lidar = match (e.t_cam_lidar, e.rotation, e.translation, e.position) {
        (Some(t), None, None, None) => {
            let v = t.flat();
            count(path, &key("t_cam_lidar"), &v, &[16])?;
            Matrix4::from_row_slice(&v)
        }
        (None, Some(r), t, pos) => {
            let r = match r {
                RotationEntry::Matrix(m) => {
                    let v = m.flat();
                    count(path, &key("rotation"), &v, &[9])?;
                    geometry::mat3(&v)
                }
                RotationEntry::Rpy { roll, pitch, yaw } => {
                    geometry::mount_rotation_deg(roll, pitch, yaw)
                }
            };
            let t = match (t, pos) {
                (Some(t), None) => {
                    count(path, &key("translation"), &t, &[3])?;
                    Vector3::new(t[0], t[1], t[2])
                }
                (None, Some(c)) => {
                    count(path, &key("position"), &c, &[3])?;
                    -(r * Vector3::new(c[0], c[1], c[2]))
                }
                _ => {
                    return Err(CalibError::invalid(
                        path,
                        format!("{}: give exactly one of `translation` and `position`", key("extrinsics")),
                    ))
                }
            };
            geometry::from_rt(&r, &t)
        }
        _ => {
            return Err(CalibError::invalid(
                path,
                format!(
                    "{}: give either `t_cam_lidar`, or `rotation` with one of `translation` and `position`",
                    key("extrinsics")
                ),
            ))
        }
    };
    geometry::check_rigid(path, &key("t_cam_lidar"), &t_cam_lidar)?;
    let distortion = e.distortion.map(|d| Distortion {
        k1: d.k1,
        k2: d.k2,
        p1: d.p1,
        p2: d.p2,
        k3: d.k3,
    });
    if let Some(d) = &distortion {
        if ![d.k1, d.k2, d.p1, d.p2, d.k3].iter().all(|x| x.is_finite()) {
            return Err(CalibError::invalid(
                path,
                format!("{}: not finite", key("distortion")),
            ));
        }
    }
    Ok(Camera {
        name,
        width: e.width,
        height: e.height,
        k,
        distortion,
        rect,
        t_cam_lidar,
    })
}

/// Rust's shortest round-trip form, always with a `.` or exponent (a TOML float).
fn num(x: f64) -> String {
    format!("{x:?}")
}

fn list(v: impl IntoIterator<Item = f64>) -> String {
    let s: Vec<String> = v.into_iter().map(num).collect();
    format!("[{}]", s.join(", "))
}

/// The TOML text of a rig (see the module docs for the format).
pub fn to_string(rig: &Rig) -> String {
    let mut out =
        String::from("# roadlabel camera rig (format: calib crate docs, `calib::rig_toml`)\n");
    for c in &rig.cameras {
        out += "\n[[camera]]\n";
        out += &format!("name = {:?}\n", c.name);
        out += &format!("width = {}\nheight = {}\n", c.width, c.height);
        let k = &c.k;
        if k[(0, 1)] == 0.0 {
            out += &format!(
                "fx = {}\nfy = {}\ncx = {}\ncy = {}\n",
                num(k[(0, 0)]),
                num(k[(1, 1)]),
                num(k[(0, 2)]),
                num(k[(1, 2)])
            );
        } else {
            out += &format!(
                "k = {}\n",
                list((0..3).flat_map(|r| (0..3).map(move |cc| k[(r, cc)])))
            );
        }
        if let Some(d) = &c.distortion {
            out += &format!(
                "distortion = {{ k1 = {}, k2 = {}, p1 = {}, p2 = {}, k3 = {} }}\n",
                num(d.k1),
                num(d.k2),
                num(d.p1),
                num(d.p2),
                num(d.k3)
            );
        }
        if let Some(r) = &c.rect {
            out += &format!(
                "rect = {}\n",
                list((0..3).flat_map(|i| (0..3).map(move |j| r[(i, j)])))
            );
        }
        let t = &c.t_cam_lidar;
        let rows: Vec<String> = (0..4).map(|i| list((0..4).map(|j| t[(i, j)]))).collect();
        out += &format!("t_cam_lidar = [\n    {},\n]\n", rows.join(",\n    "));
    }
    out
}

/// Write a rig as TOML, atomically (`path.tmp`, then rename).
pub fn write(path: &Path, rig: &Rig) -> Result<(), CalibError> {
    crate::kitti::write_atomic(path, to_string(rig).as_bytes())
}
