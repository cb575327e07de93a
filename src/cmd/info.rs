//! `roadlabel info PATH...`: what a scan, a calibration or a drive folder holds.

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
}

/// Run the subcommand: every path is described; the first failure is reported after the rest.
pub fn run(args: Args) -> Result<()> {
    let mut failed = Vec::new();
    for p in &args.paths {
        match describe(p) {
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

fn describe(p: &Path) -> Result<Value> {
    if p.is_dir() {
        if looks_like_drive(p) {
            return describe_drive(p);
        }
        return describe_calib(p);
    }
    if !p.exists() {
        anyhow::bail!("{}: no such file or folder", p.display());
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
    let cams: Vec<Value> = rig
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
        .collect();
    Ok(json!({"path": p, "kind": "calibration", "format": format!("{format:?}"), "cameras": cams}))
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
            for c in v["cameras"].as_array().into_iter().flatten() {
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
