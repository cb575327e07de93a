//! End to end: `roadlabel demo --quick` (what CI runs) and `roadlabel run` on a simulated
//! drive and, when present, on the KITTI object sample in ../shared/data.

use std::path::Path;
use std::process::Command;

fn roadlabel(args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_roadlabel"))
        .args(args)
        .output()
        .expect("running roadlabel");
    assert!(
        o.status.success(),
        "roadlabel {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// `roadlabel ARGS`, whatever its exit status.
fn roadlabel_status(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
        .args(args)
        .output()
        .expect("running roadlabel")
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("reading json")).expect("json")
}

fn count(dir: &Path, ext: &str) -> usize {
    std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .filter(|e| e.path().extension().is_some_and(|x| x == ext))
                .count()
        })
        .unwrap_or(0)
}

/// Per-image-mean IoU of predicting road everywhere, computed here from the gt PNGs: per image
/// it is (road pixels) / (pixels that are not void).
fn all_road_iou(gt_dir: &Path) -> f64 {
    let mut ious = Vec::new();
    for e in std::fs::read_dir(gt_dir).expect("gt dir") {
        let img = image::open(e.expect("entry").path())
            .expect("gt png")
            .to_luma8();
        // 255 road, 0 not road, 128 void (parking bays: not scored): predicting road
        // everywhere scores road / (pixels that are not void).
        let road = img.pixels().filter(|p| p.0[0] >= 192).count();
        let scored = img
            .pixels()
            .filter(|p| !(64..192).contains(&p.0[0]))
            .count();
        if road > 0 {
            ious.push(road as f64 / scored as f64);
        }
    }
    ious.iter().sum::<f64>() / ious.len() as f64
}

#[test]
fn quick_demo_writes_the_table_pictures_and_beats_the_all_road_baseline() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("demo");
    let o = roadlabel(&["demo", "--quick", "--out", out.to_str().expect("utf8")]);
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    for f in [
        "results.md",
        "results.json",
        "curves.png",
        "montage.png",
        "config.toml",
        "stages.json",
        "labels/train/config.toml",
        "sim/train/sequences/00/scene.toml",
        "dataset/val/manifest.json",
        "runs/2d/last.safetensors",
        "runs/proj/last.safetensors",
        "runs/mix/last.safetensors",
        "eval/proj.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // --quick writes the first 4 training scans as coloured PLY.
    assert_eq!(count(&out.join("labels/train/ply"), "ply"), 4);
    let md = std::fs::read_to_string(out.join("results.md")).expect("results.md");
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| Training"))
        .collect();
    assert_eq!(rows.len(), 3, "table rows:\n{md}");
    assert!(
        stdout.contains("| Projected only (auto-labels) |"),
        "{stdout}"
    );

    let r = json(&out.join("results.json"));
    let models = r["models"].as_array().expect("models");
    assert_eq!(models.len(), 3);
    let keys: Vec<&str> = models
        .iter()
        .map(|m| m["key"].as_str().expect("key"))
        .collect();
    assert_eq!(keys, ["2d", "proj", "mix"]);
    let steps: Vec<u64> = models
        .iter()
        .map(|m| m["steps"].as_u64().expect("steps"))
        .collect();
    assert_eq!(
        steps[0], steps[1],
        "2D-only and projected-only share the budget"
    );
    assert_eq!(
        steps[1], steps[2],
        "mix runs the same steps (half the epochs of twice the samples)"
    );
    for m in models {
        for k in ["iou_mean", "iou_pooled", "precision", "recall"] {
            let v = m["scores"][k].as_f64().expect("score");
            assert!((0.0..=1.0).contains(&v), "{k} = {v}");
        }
        assert_eq!(
            m["scores"]["images"].as_u64(),
            Some(8),
            "8 validation frames"
        );
    }
    // The trivial baseline: road everywhere. The demo's number equals this independent count.
    let all_road = all_road_iou(&out.join("dataset/val/gt"));
    let b = r["baselines"]
        .as_array()
        .expect("baselines")
        .iter()
        .find(|b| b["name"] == "all-road")
        .expect("all-road baseline");
    let reported = b["scores"]["iou_mean"].as_f64().expect("baseline iou");
    assert!(
        (reported - all_road).abs() < 1e-9,
        "{reported} vs {all_road}"
    );
    let proj = models[1]["scores"]["iou_mean"].as_f64().expect("proj iou");
    assert!(
        proj > all_road + 0.3,
        "projected-only IoU {proj} does not beat the all-road baseline {all_road} by 30 points"
    );
    // 2D only and projected only train on the same frames of the training drive; the mix adds
    // the lidar drive's auto-labels to the training drive's dense masks.
    let train_samples = |set: &str| -> Vec<(String, String)> {
        json(&out.join("sets").join(set).join("manifest.json"))["samples"]
            .as_array()
            .expect("samples")
            .iter()
            .filter(|s| s["split"] == "train")
            .map(|s| {
                (
                    s["name"].as_str().expect("name").to_string(),
                    s["supervision"].as_str().expect("supervision").to_string(),
                )
            })
            .collect()
    };
    let (d2, pr, mx) = (
        train_samples("2d"),
        train_samples("proj"),
        train_samples("mix"),
    );
    assert_eq!(d2.len(), 16);
    let names = |v: &[(String, String)]| v.iter().map(|s| s.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&d2), names(&pr), "same frames, other labels");
    assert!(d2.iter().all(|s| s.1 == "dense") && pr.iter().all(|s| s.1 == "projected"));
    let from_lidar: Vec<_> = mx.iter().filter(|s| s.0.starts_with('l')).collect();
    assert_eq!(from_lidar.len(), 16);
    assert!(from_lidar.iter().all(|s| s.1 == "projected"));
    assert_eq!(
        mx.iter()
            .filter(|s| s.0.starts_with('t'))
            .cloned()
            .collect::<Vec<_>>(),
        d2
    );
    // The labeller's scores on the simulated training scans (it has ground truth).
    let prf = &r["autolabel_train"]["road_prf"];
    for k in ["precision", "recall"] {
        let v = prf[k].as_f64().expect("autolabel prf");
        assert!(v > 50.0 && v <= 100.0, "autolabel road {k} {v}%");
    }

    // A rerun skips every finished stage and reports the same table.
    let o2 = roadlabel(&["demo", "--quick", "--out", out.to_str().expect("utf8")]);
    let err = String::from_utf8_lossy(&o2.stderr);
    for s in [
        "simulate-train",
        "simulate-lidar",
        "label-train",
        "label-lidar",
        "project-val",
        "compose",
        "train-2d",
        "train-proj",
        "train-mix",
    ] {
        assert!(
            err.contains(&format!("{s}: done before, skipped")),
            "{s} not skipped:\n{err}"
        );
    }
    let table = |s: &str| {
        s.lines()
            .filter(|l| l.starts_with('|'))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(table(&String::from_utf8_lossy(&o2.stdout)), table(&stdout));
}

#[test]
fn run_labels_projects_and_trains_a_simulated_drive_and_resumes() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let sim = tmp.path().join("sim");
    let s = sim.to_str().expect("utf8");
    roadlabel(&[
        "simulate", "--out", s, "--frames", "6", "--image", "320x96", "--seed", "4",
    ]);
    let drive = sim.join("sequences/00");
    let out = tmp.path().join("run");
    let args = [
        "run",
        drive.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
        "--epochs",
        "1",
        "--size",
        "320x96",
        "--encoder",
        "resnet18",
    ];
    let o = roadlabel(&args);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("mixed training"), "{stdout}");
    // The drive carries the simulator's classes: the labeller is scored against them.
    assert!(stdout.contains("road precision"), "{stdout}");
    assert_eq!(count(&out.join("labels/labels"), "label"), 6);
    assert_eq!(count(&out.join("dataset/images"), "png"), 6);
    // Every 5th of the 6 frames validates (one); the mix set has 5 projected + 5 dense samples.
    let m = json(&out.join("sets/mix/manifest.json"));
    let samples = m["samples"].as_array().expect("samples");
    let n = |split: &str| samples.iter().filter(|s| s["split"] == split).count();
    assert_eq!((n("train"), n("val")), (10, 1));
    assert!(out.join("train/last.safetensors").is_file());
    let st = json(&out.join("stages.json"));
    let names: Vec<&str> = st["done"]
        .as_array()
        .expect("done")
        .iter()
        .map(|r| r["name"].as_str().expect("name"))
        .collect();
    assert_eq!(names, ["label", "project", "compose", "train"]);

    // Interrupted after projecting: the rerun skips label and project and trains.
    std::fs::write(
        out.join("stages.json"),
        serde_json::json!({"done": st["done"].as_array().expect("done")[..2]}).to_string(),
    )
    .expect("rewrite stages");
    std::fs::remove_dir_all(out.join("train")).expect("rm train");
    let o = roadlabel(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("label: done before, skipped"), "{err}");
    assert!(err.contains("project: done before, skipped"), "{err}");
    assert!(!err.contains("train: done before"), "{err}");
    assert!(out.join("train/last.safetensors").is_file());

    // A rerun asking for other labelling (here, with neighbouring scans) is refused: the
    // recorded stages would hand it the old labels.
    let mut other = args.to_vec();
    other.extend(["--accumulate", "1"]);
    let o = roadlabel_status(&other);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("labelled with other settings"), "{err}");

    // Settings written by a roadlabel that lacked a key of today's (read back, it would take
    // today's default) are other settings too.
    let settings = out.join("label_settings.toml");
    let text = std::fs::read_to_string(&settings).expect("settings");
    assert!(text.contains("temporal_min_weight"), "{text}");
    let older: String = text
        .lines()
        .filter(|l| !l.starts_with("temporal_"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&settings, older).expect("rewrite settings");
    let o = roadlabel_status(&args);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("whose settings had other keys"), "{err}");
}

#[test]
fn run_on_kitti_object_sample_with_per_frame_calib() {
    let data = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/kitti-object/training"
    );
    if !Path::new(data).is_dir() {
        eprintln!("skipped: ../shared/data/kitti-object/training not found");
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("obj");
    let o = roadlabel(&[
        "run",
        data,
        "--out",
        out.to_str().expect("utf8"),
        "--calib",
        &format!("{data}/calib"),
        "--epochs",
        "1",
        "--size",
        "320x96",
        "--encoder",
        "resnet18",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("projected-only training"), "{stdout}");
    let scans = count(&Path::new(data).join("velodyne"), "bin");
    assert_eq!(count(&out.join("labels/labels"), "label"), scans);
    assert_eq!(count(&out.join("dataset/road"), "png"), scans);
    assert!(out.join("train/last.safetensors").is_file());
}

#[test]
fn demo_config_errors_name_the_file_and_the_field() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for (text, needle) in [
        (
            "train_frame = 3\n",
            "unknown demo config field `train_frame`",
        ),
        ("frame_spacing_m = 0.0\n", "frame_spacing_m = 0 must be > 0"),
        ("encoder = \"vgg\"\n", "encoder `vgg`"),
        (
            "sweep_fractions = [0.5, 1.5]\n",
            "sweep fraction 1.5 must be in [0, 1]",
        ),
    ] {
        let cfg = tmp.path().join("demo.toml");
        std::fs::write(&cfg, text).expect("write config");
        let o = Command::new(env!("CARGO_BIN_EXE_roadlabel"))
            .args(["demo", "--config", cfg.to_str().expect("utf8"), "--out"])
            .arg(tmp.path().join("out"))
            .output()
            .expect("running roadlabel");
        assert_eq!(
            o.status.code(),
            Some(2),
            "{text}: a config error is a usage error"
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{text}: {err}");
        assert!(
            !tmp.path().join("out").exists(),
            "nothing written on a bad config"
        );
    }
}
