//! `roadlabel info PATH...`: what a scan, a calibration or a drive folder holds.

use crate::cmd::drive_args::DriveArgs;
use anyhow::{Context, Result};
use autolabel::io::{self, NonFinite, ReadOptions};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Describe scans, calibration files and drive folders.
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  roadlabel info tests/data/seq/velodyne/000000.bin\n  \
roadlabel info tests/data/calib/kitti_object_000000.txt\n  roadlabel info ../shared/data/semantickitti/sequences/00 --json"
)]
pub struct Args {
    /// Scan files (.bin, .pcd.bin, .ply, .pcd), calibration files/folders, or drive folders.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Print one JSON object per path instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub read: DriveArgs,
}

/// Run the subcommand: every path is described; the first failure is reported after the rest.
pub fn run(args: Args) -> Result<()> {
    let mut failed = Vec::new();
    for p in &args.paths {
        match describe(p, &args.read) {
            Ok(v) => {
                if args.json {
                    println!("{}", serde_json::to_string(&v)?);
                } else {
                    print_text(&v);
                }
            }
            Err(e) => {
                crate::ui::print_error(&e);
                failed.push(p.display().to_string());
            }
        }
    }
    if failed.is_empty() {
        Ok(())
    } else {
        anyhow::bail!(
            "could not describe {} of {} paths: {}",
            failed.len(),
            args.paths.len(),
            failed.join(", ")
        )
    }
}

fn describe(p: &Path, read: &DriveArgs) -> Result<Value> {
    let layout = read.layout.or_else(|| drives::detect(p));
    let other_layout =
        layout.is_some_and(|l| l != drives::Layout::Kitti && l != drives::Layout::Las);
    if read.layout.is_some() || (p.is_dir() && other_layout) || layout == Some(drives::Layout::Mcap)
    {
        return describe_any_drive(p, read);
    }
    if p.is_dir() {
        if looks_like_drive(p) {
            return describe_drive(p);
        }
        return describe_calib(p);
    }
    if !p.exists() {
        anyhow::bail!("{}: no such file or folder", p.display());
    }
    if drives::layout::is_las(p) {
        let cloud = drives::read_scan(p)?;
        let bounds = cloud.bounds().map(|(lo, hi)| json!({"min": lo, "max": hi}));
        return Ok(json!({"path": p, "kind": "scan", "points": cloud.len(),
            "fields": cloud.field_names(), "non_finite": cloud.count_non_finite(), "bounds_m": bounds}));
    }
    if io::Format::from_path(p).is_ok() {
        describe_scan(p)
    } else if p.extension().is_some_and(|e| e == "label") {
        let labels = io::labels::read_labels(p)?;
        let mut classes = std::collections::BTreeMap::<u16, usize>::new();
        for &l in &labels {
            *classes.entry(autolabel::classes::class_of(l)).or_default() += 1;
        }
        Ok(json!({"path": p, "kind": "labels", "points": labels.len(), "classes": classes}))
    } else {
        describe_calib(p)
    }
}

fn describe_scan(p: &Path) -> Result<Value> {
    let (cloud, report) = io::read_cloud_with(
        p,
        &ReadOptions {
            non_finite: NonFinite::Keep,
        },
    )?;
    let bounds = cloud.bounds().map(|(lo, hi)| json!({"min": lo, "max": hi}));
    Ok(json!({
        "path": p,
        "kind": "scan",
        "points": cloud.len(),
        "fields": cloud.field_names(),
        "non_finite": report.non_finite,
        "bounds_m": bounds,
    }))
}

fn describe_calib(p: &Path) -> Result<Value> {
    let (format, _) = calib::detect(p)
        .with_context(|| format!("{}: not a scan, drive folder or calibration", p.display()))?;
    let rig = calib::load(p)?;
    let cams = cameras_json(&rig);
    Ok(json!({"path": p, "kind": "calibration", "format": format!("{format:?}"), "cameras": cams}))
}

/// Each camera of a rig: size, intrinsics, distortion, lidar-to-camera transform.
fn cameras_json(rig: &calib::Rig) -> Vec<Value> {
    rig
        .cameras
        .iter()
        .map(|c| {
            let k = c.k;
            let t = c.t_rect_lidar();
            json!({
                "name": c.name,
                "width": c.width,
                "height": c.height,
                "fx": k[(0, 0)], "fy": k[(1, 1)], "cx": k[(0, 2)], "cy": k[(1, 2)],
                "distortion": c.distortion.map(|d| [d.k1, d.k2, d.p1, d.p2, d.k3]),
                "rectified": c.rect.is_some(),
                "t_cam_lidar": (0..4).map(|r| (0..4).map(|col| t[(r, col)]).collect::<Vec<f64>>()).collect::<Vec<_>>(),
                "centre_in_lidar_m": c.centre_in_lidar().map(|v| [v.x, v.y, v.z]),
            })
        })
        .collect()
}

/// A drive of any layout ([`drives::open`]): layout, frames, time span, cameras and their
/// calibration (frame 0's, for layouts that calibrate per frame), poses.
fn describe_any_drive(p: &Path, read: &DriveArgs) -> Result<Value> {
    let d = read.open(p, None)?;
    let frames = d.frames();
    let times: Vec<f64> = frames.iter().filter_map(|f| f.timestamp_s).collect();
    let mut cams = match d.rig(0) {
        Ok(rig) => cameras_json(&rig),
        Err(e) => vec![json!({"error": format!("{e}")})],
    };
    for c in &mut cams {
        if let Some(name) = c["name"].as_str().map(str::to_string) {
            let n = frames.iter().filter(|f| f.image(&name).is_some()).count();
            c["frames_with_images"] = json!(n);
        }
    }
    let poses = d.poses().map_err(anyhow::Error::from);
    Ok(json!({
        "path": p,
        "kind": "drive",
        "layout": d.layout().name(),
        "frames": frames.len(),
        "first_frame": frames.first().map(|f| &f.name),
        "last_frame": frames.last().map(|f| &f.name),
        "first_scan": frames.first().map(|f| f.scan.to_string()),
        "time_span_s": (times.len() == frames.len() && !times.is_empty())
            .then(|| [times[0], times[times.len() - 1]]),
        "cameras": cams,
        "calib": d.calibration(),
        "poses": match poses {
            Ok(Some(p)) => json!(p.len()),
            Ok(None) => Value::Null,
            Err(e) => json!(format!("unreadable: {e:#}")),
        },
    }))
}

/// The sub-folders a KITTI / SemanticKITTI / simulated drive may hold.
const IMAGE_DIRS: [&str; 4] = ["image_0", "image_1", "image_2", "image_3"];

fn looks_like_drive(p: &Path) -> bool {
    p.join("velodyne").is_dir() || p.join("sequences").is_dir()
}

fn stems(dir: &Path, suffixes: &[&str]) -> Vec<String> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter_map(|n| {
            suffixes
                .iter()
                .find_map(|s| n.strip_suffix(s).map(str::to_string))
        })
        .collect();
    v.sort();
    v
}

fn describe_drive(p: &Path) -> Result<Value> {
    if p.join("sequences").is_dir() {
        let mut seqs = Vec::new();
        let mut names: Vec<_> = std::fs::read_dir(p.join("sequences"))
            .with_context(|| format!("{}: cannot list sequences/", p.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|e| e.is_dir())
            .collect();
        names.sort();
        for s in names {
            seqs.push(describe_drive(&s)?);
        }
        return Ok(json!({"path": p, "kind": "dataset", "sequences": seqs}));
    }
    let frames = stems(&p.join("velodyne"), &[".bin", ".pcd", ".ply"]);
    let labels = stems(&p.join("labels"), &[".label"]);
    let with_labels = frames
        .iter()
        .filter(|f| labels.binary_search(f).is_ok())
        .count();
    let mut images = serde_json::Map::new();
    for d in IMAGE_DIRS {
        let s = stems(&p.join(d), &[".png", ".jpg"]);
        if !s.is_empty() {
            let n = frames.iter().filter(|f| s.binary_search(f).is_ok()).count();
            images.insert(d.to_string(), json!(n));
        }
    }
    let gt = stems(&p.join("gt_road"), &[".png"]);
    let calib = if p.join("calib.txt").is_file() {
        json!("calib.txt")
    } else if p.join("calib").is_dir() {
        json!(format!(
            "calib/ ({} files)",
            stems(&p.join("calib"), &[".txt"]).len()
        ))
    } else {
        Value::Null
    };
    Ok(json!({
        "path": p,
        "kind": "drive",
        "layout": "kitti",
        "frames": frames.len(),
        "first_frame": frames.first(),
        "last_frame": frames.last(),
        "frames_with_labels": with_labels,
        "frames_with_images": images,
        "frames_with_gt_road": frames.iter().filter(|f| gt.binary_search(f).is_ok()).count(),
        "calib": calib,
        "poses": p.join("poses.txt").is_file(),
    }))
}

fn print_text(v: &Value) {
    let path = v["path"].as_str().unwrap_or("?");
    match v["kind"].as_str() {
        Some("scan") => {
            println!(
                "{path}: scan, {} points, fields {}",
                v["points"], v["fields"]
            );
            println!("  non-finite points: {}", v["non_finite"]);
            if let Some(b) = v.get("bounds_m").filter(|b| !b.is_null()) {
                println!("  bounds (m): min {} max {}", b["min"], b["max"]);
            }
        }
        Some("labels") => println!(
            "{path}: labels, {} points, classes {}",
            v["points"], v["classes"]
        ),
        Some("calibration") => {
            println!(
                "{path}: calibration ({})",
                v["format"].as_str().unwrap_or("?")
            );
            print_cameras(v);
        }
        Some("drive") if v["cameras"].is_array() => {
            println!(
                "{path}: drive, layout {}, {} frames ({} .. {}), first scan {}",
                v["layout"].as_str().unwrap_or("?"),
                v["frames"],
                v["first_frame"],
                v["last_frame"],
                v["first_scan"].as_str().unwrap_or("?")
            );
            if let Some(t) = v["time_span_s"].as_array() {
                let (a, b) = (t[0].as_f64().unwrap_or(0.0), t[1].as_f64().unwrap_or(0.0));
                println!("  time: {a:.6} .. {b:.6} s ({:.3} s)", b - a);
            }
            println!("  calibration: {}", v["calib"].as_str().unwrap_or("?"));
            println!("  poses: {}", v["poses"]);
            print_cameras(v);
        }
        Some("drive") => {
            println!(
                "{path}: drive, {} frames ({} .. {})",
                v["frames"], v["first_frame"], v["last_frame"]
            );
            println!(
                "  with labels: {}, with gt_road: {}",
                v["frames_with_labels"], v["frames_with_gt_road"]
            );
            println!("  with images: {}", v["frames_with_images"]);
            println!("  calibration: {}, poses: {}", v["calib"], v["poses"]);
        }
        Some("dataset") => {
            println!("{path}: dataset");
            for s in v["sequences"].as_array().into_iter().flatten() {
                print_text(s);
            }
        }
        _ => println!("{v}"),
    }
}

/// The cameras of a calibration or drive description, one block each.
fn print_cameras(v: &Value) {
    for c in v["cameras"].as_array().into_iter().flatten() {
        if let Some(e) = c["error"].as_str() {
            println!("  calibration unreadable: {e}");
            continue;
        }
        let size = if c["width"] == 0 {
            "size from the images".to_string()
        } else {
            format!("{}x{}", c["width"], c["height"])
        };
        println!(
            "  {}: {size}, fx {:.3} fy {:.3} cx {:.3} cy {:.3}{}{}",
            c["name"].as_str().unwrap_or("?"),
            c["fx"].as_f64().unwrap_or(0.0),
            c["fy"].as_f64().unwrap_or(0.0),
            c["cx"].as_f64().unwrap_or(0.0),
            c["cy"].as_f64().unwrap_or(0.0),
            if c["distortion"].is_null() {
                ""
            } else {
                ", distorted"
            },
            if c["rectified"] == true {
                ", rectified"
            } else {
                ""
            },
        );
        if let Some(n) = c["frames_with_images"].as_u64() {
            println!("      frames with an image: {n}");
        }
        for row in c["t_cam_lidar"].as_array().into_iter().flatten().take(3) {
            let r: Vec<String> = row
                .as_array()
                .into_iter()
                .flatten()
                .map(|x| format!("{:>10.6}", x.as_f64().unwrap_or(0.0)))
                .collect();
            println!("      T_cam_lidar [{}]", r.join(" "));
        }
    }
}
