//! Writing a simulated drive in the KITTI odometry layout:
//!
//! ```text
//! OUT/sequences/00/velodyne/NNNNNN.bin   KITTI scans (x, y, z, intensity as float32)
//! OUT/sequences/00/labels/NNNNNN.label   SemanticKITTI labels (class | instance << 16)
//! OUT/sequences/00/image_2/NNNNNN.png    camera images
//! OUT/sequences/00/gt_road/NNNNNN.png    road masks (255 road and lane marking, 128 parking
//!                                         bay: void, not scored; 0 else)
//! OUT/sequences/00/calib.txt             P0..P3 and Tr, as KITTI writes them
//! OUT/sequences/00/poses.txt             camera-0 poses in the first camera-0 frame (3x4 rows)
//! OUT/sequences/00/times.txt             each frame's time in seconds (KITTI's `%e` format)
//! OUT/poses/00.txt                       the same poses where KITTI odometry tools (kiss-icp,
//!                                         the devkit) look for them
//! OUT/sequences/00/scene.toml            every parameter of the run (resolved)
//! OUT/sequences/00/stats.json            per-frame counts (points, points in the image, road points)
//! ```
//!
//! Frames are generated in parallel (rayon); every file is written atomically.

use std::path::Path;

use autolabel::classes;
use image::ImageEncoder;
use nalgebra::{Isometry3, Matrix3x4, Matrix4, Translation3};
use rayon::prelude::*;
use serde::Serialize;

use crate::camera::CameraModel;
use crate::error::SimError;
use crate::lidar::{self, Scan};
use crate::params::SceneParams;
use crate::render::{self, Rendered};
use crate::scene::Scene;

/// Stereo baseline offsets `t_x` (metres) of KITTI's cameras 0..3 relative to camera 0, from
/// sequence 00's `P_i[0,3] / P_i[0,0]`: 0, -0.5372, +0.0599, -0.4692.
pub const KITTI_BASELINES: [f64; 4] = [
    0.0,
    -386.1448 / 718.856,
    45.38225 / 718.856,
    -337.2877 / 718.856,
];

/// Counts of one written frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameStats {
    /// Frame index.
    pub frame: usize,
    /// Lidar points in the scan.
    pub points: usize,
    /// Points that project inside the image (depth > 0.1 m).
    pub points_in_image: usize,
    /// Points labelled road (40).
    pub road_points: usize,
    /// Points labelled lane marking (60).
    pub marking_points: usize,
    /// Pixels of the road mask that are road.
    pub road_pixels: usize,
}

/// One frame, in memory.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The lidar scan.
    pub scan: Scan,
    /// The image and road mask.
    pub rendered: Rendered,
}

/// Simulate frame `i` of a scene.
pub fn simulate_frame(scene: &Scene, cam: &CameraModel, i: usize) -> Frame {
    Frame {
        scan: lidar::scan(scene, i),
        rendered: render::render(scene, cam, i),
    }
}

/// Counts of a frame.
pub fn frame_stats(cam: &CameraModel, f: &Frame, i: usize) -> FrameStats {
    let c = &f.scan.cloud;
    let proj = &cam.camera;
    let points_in_image = (0..c.len())
        .filter(|&k| {
            let p = c.xyz(k);
            proj.project([p[0] as f64, p[1] as f64, p[2] as f64], 0.1)
                .is_some_and(|q| {
                    let (col, row) = q.pixel();
                    proj.contains_pixel(col, row)
                })
        })
        .count();
    let cls = |id: u16| {
        f.scan
            .labels
            .iter()
            .filter(|&&l| classes::class_of(l) == id)
            .count()
    };
    FrameStats {
        frame: i,
        points: c.len(),
        points_in_image,
        road_points: cls(classes::ROAD),
        marking_points: cls(classes::LANE_MARKING),
        road_pixels: f
            .rendered
            .road_mask
            .pixels()
            .filter(|p| p.0[0] == 255)
            .count(),
    }
}

/// Write `bytes` to `path` with the project's atomic writer.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    durable::write_atomic(path, bytes).map_err(|e| SimError::io(path, e))
}

/// A writer's error on `path` (another crate's error type) as [`SimError::Write`].
fn write_error(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Write {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

fn write_png(
    path: &Path,
    w: u32,
    h: u32,
    data: &[u8],
    colour: image::ExtendedColorType,
) -> Result<(), SimError> {
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(data, w, h, colour)
        .map_err(|e| SimError::Image {
            path: path.into(),
            msg: e.to_string(),
        })?;
    write_atomic(path, &bytes)
}

/// The KITTI calibration of a camera model: `P0..P3 = K [I | (b_i, 0, 0)]` with KITTI's
/// baselines and `Tr = T_cam0_lidar`, camera 0 sitting `b_2` to the right of our camera
/// (`image_2`), so that `P2 * Tr` projects exactly as `cam`.
pub fn kitti_calib(cam: &CameraModel) -> ([Matrix3x4<f64>; 4], Matrix4<f64>) {
    let k = cam.camera.k;
    let p = KITTI_BASELINES.map(|b| {
        let mut m = Matrix3x4::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&k);
        m.set_column(3, &(k * nalgebra::Vector3::new(b, 0.0, 0.0)));
        m
    });
    let shift = Translation3::new(-KITTI_BASELINES[2], 0.0, 0.0).to_homogeneous();
    (p, shift * cam.camera.t_cam_lidar)
}

fn pose_line(m: &Matrix4<f64>) -> String {
    let v: Vec<String> = (0..3)
        .flat_map(|r| (0..4).map(move |c| (r, c)))
        .map(|(r, c)| calib::kitti::format_number(m[(r, c)]))
        .collect();
    v.join(" ") + "\n"
}

/// A time in seconds as KITTI's `times.txt` writes it (C's `%e`: `1.036659e-01`).
pub fn kitti_time(t: f64) -> String {
    let s = format!("{t:.6e}");
    let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{mantissa}e{sign}{:02}", exp.abs())
}

/// Write a whole sequence under `out` (see the module doc); `on_frame` is called after each
/// frame is written (from worker threads). Returns the per-frame counts, in frame order.
pub fn write_sequence(
    params: &SceneParams,
    out: &Path,
    on_frame: &(dyn Fn() + Sync),
) -> Result<Vec<FrameStats>, SimError> {
    let scene = Scene::generate(params)?;
    let p = &scene.params;
    let cam = CameraModel::new(&p.camera);
    let dir = out.join("sequences").join("00");
    for sub in ["velodyne", "labels", "image_2", "gt_road"] {
        let d = dir.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| SimError::io(&d, e))?;
    }
    write_atomic(&dir.join("scene.toml"), p.to_toml()?.as_bytes())?;
    let (pm, tr) = kitti_calib(&cam);
    let calib_path = dir.join("calib.txt");
    calib::kitti::write_odometry(&calib_path, &pm, &tr).map_err(|e| write_error(&calib_path, e))?;
    // poses.txt: camera-0 poses in the frame of the first camera 0.
    let lidar_from_cam0: Isometry3<f64> = {
        let m = tr.try_inverse().unwrap_or_else(Matrix4::identity);
        nalgebra::try_convert(m).unwrap_or_else(Isometry3::identity)
    };
    let cam0_pose = |i: usize| scene.lidar_pose(i) * lidar_from_cam0;
    let first_inv = cam0_pose(0).inverse();
    let poses: String = (0..p.frames)
        .map(|i| pose_line(&(first_inv * cam0_pose(i)).to_homogeneous()))
        .collect();
    write_atomic(&dir.join("poses.txt"), poses.as_bytes())?;
    let poses_dir = out.join("poses");
    std::fs::create_dir_all(&poses_dir).map_err(|e| SimError::io(&poses_dir, e))?;
    write_atomic(&poses_dir.join("00.txt"), poses.as_bytes())?;
    let times: String = (0..p.frames)
        .map(|i| kitti_time(i as f64 / p.ego.frame_rate) + "\n")
        .collect();
    write_atomic(&dir.join("times.txt"), times.as_bytes())?;
    let stats: Vec<FrameStats> = (0..p.frames)
        .into_par_iter()
        .map(|i| {
            let f = simulate_frame(&scene, &cam, i);
            let name = format!("{i:06}");
            let bin = dir.join("velodyne").join(format!("{name}.bin"));
            autolabel::io::kitti::write_bin(&bin, &f.scan.cloud)
                .map_err(|e| write_error(&bin, e))?;
            let lab = dir.join("labels").join(format!("{name}.label"));
            autolabel::io::labels::write_labels(&lab, &f.scan.labels)
                .map_err(|e| write_error(&lab, e))?;
            let img = &f.rendered.image;
            write_png(
                &dir.join("image_2").join(format!("{name}.png")),
                img.width(),
                img.height(),
                img.as_raw(),
                image::ExtendedColorType::Rgb8,
            )?;
            let m = &f.rendered.road_mask;
            write_png(
                &dir.join("gt_road").join(format!("{name}.png")),
                m.width(),
                m.height(),
                m.as_raw(),
                image::ExtendedColorType::L8,
            )?;
            let s = frame_stats(&cam, &f, i);
            on_frame();
            Ok(s)
        })
        .collect::<Result<_, SimError>>()?;
    let json = serde_json::to_string_pretty(&stats)
        .map_err(|e| write_error(&dir.join("stats.json"), e))?;
    write_atomic(&dir.join("stats.json"), json.as_bytes())?;
    Ok(stats)
}
