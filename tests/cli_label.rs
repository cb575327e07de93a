//! Integration tests of `roadlabel label`, `eval-labels` and `tune`: the real binary on the
//! SemanticKITTI frames of `../shared/data` (floors of the issue) and on bad inputs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
}

fn seq() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/semantickitti/sequences/00");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: ../shared/data not found");
        None
    }
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run roadlabel")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Pooled (ground F1, road F1, road precision) of `eval-labels --json`.
fn eval(pred: &Path, gt: &Path, out: &Path) -> (f64, f64, f64) {
    ok(&run(&[
        "eval-labels",
        "--pred",
        s(pred),
        "--gt",
        s(gt),
        "--json",
        s(out),
    ]));
    let v = json(out);
    let f = |k: &str, m: &str| v["pooled"][k][m].as_f64().unwrap();
    (f("ground", "f1"), f("road", "f1"), f("road", "precision"))
}

#[test]
fn label_writes_outputs_meets_floors_and_resumes() {
    let Some(seq) = seq() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = ok(&run(&[
        "label",
        s(&seq),
        "--out",
        s(&out),
        "--limit",
        "3",
        "--ply",
    ]));
    assert!(o.contains("labelled 3 frames"), "{o}");
    for f in ["000000", "000001", "000002"] {
        let scan = std::fs::metadata(seq.join(format!("velodyne/{f}.bin")))
            .unwrap()
            .len();
        let lab = std::fs::metadata(out.join(format!("labels/{f}.label")))
            .unwrap()
            .len();
        assert_eq!(lab * 4, scan, "one u32 label per 16-byte point");
        assert!(out.join(format!("ply/{f}.ply")).is_file());
        let st = json(&out.join(format!("stats/{f}.json")));
        assert!(st["stats"]["road"].as_u64().unwrap() > 10_000, "{st}");
        assert!(st["planes"].as_array().unwrap().len() > 100);
    }
    let sum = json(&out.join("summary.json"));
    assert_eq!(sum["labelled"], 3);
    let cfg = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(cfg.contains("height_m = 1.73"), "{cfg}");
    // The floors of the issue, pooled over the three frames.
    let (g, r, rp) = eval(&out, &seq, &tmp.path().join("scores.json"));
    assert!(g >= 99.0, "ground F1 {g}");
    assert!(r >= 90.0, "road F1 {r}");
    assert!(rp >= 88.0, "road precision {rp}");
    // A rerun skips the done frames; --force redoes them.
    ok(&run(&["label", s(&seq), "--out", s(&out), "--limit", "3"]));
    assert_eq!(json(&out.join("summary.json"))["skipped_done"], 3);
    ok(&run(&[
        "label",
        s(&seq),
        "--out",
        s(&out),
        "--limit",
        "3",
        "--force",
    ]));
    assert_eq!(json(&out.join("summary.json"))["labelled"], 3);
}

#[test]
fn bad_frame_is_reported_and_the_rest_go_on() {
    let Some(seq) = seq() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let vel = tmp.path().join("velodyne");
    std::fs::create_dir_all(&vel).unwrap();
    std::fs::copy(seq.join("velodyne/000000.bin"), vel.join("000000.bin")).unwrap();
    std::fs::write(vel.join("000001.bin"), [0u8; 17]).unwrap(); // not a multiple of 16 bytes
    let out = tmp.path().join("out");
    let o = run(&["label", s(tmp.path()), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("000001.bin"), "{err}");
    assert!(out.join("labels/000000.label").is_file());
    assert!(!out.join("labels/000001.label").exists());
    assert_eq!(
        json(&out.join("summary.json"))["failed"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
}

#[test]
fn unknown_preset_and_bad_config_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let scan = tmp.path().join("a.bin");
    std::fs::write(&scan, [0u8; 32]).unwrap();
    let o = run(&[
        "label",
        s(&scan),
        "--out",
        s(&tmp.path().join("o")),
        "--sensor",
        "hdl-65",
    ]);
    // A usage error: exit 2, naming the known presets.
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("'hdl-65'") && err.contains("--sensor") && err.contains("vlp-16"),
        "{err}"
    );
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, "[zones]\nfine_sectors = 2\n").unwrap();
    let o = run(&[
        "label",
        s(&scan),
        "--out",
        s(&tmp.path().join("o")),
        "--config",
        s(&cfg),
    ]);
    // A parameter out of range is a usage error (issue 15: exit 2).
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("zones.fine_sectors"), "{err}");
}

#[test]
fn a_wrong_sensor_height_is_caught_by_the_mount_check_and_moved_back_by_tune() {
    // From the preset with its height 0.5 m too high: with the mount check (the default) the
    // labels are within 1 road-F1 point of the correct preset's and every frame says
    // `mount_disagrees`; with the check off, tuning on the labelled frames improves its
    // objective and moves the height back towards the true 1.73 m.
    let Some(seq) = seq() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let score = |cfg: Option<&Path>, name: &str| {
        let out = tmp.path().join(name);
        let mut a = vec!["label", s(&seq), "--out", s(&out), "--limit", "3"];
        if let Some(c) = cfg {
            a.extend(["--config", s(c)]);
        }
        ok(&run(&a));
        (
            out.clone(),
            eval(&out, &seq, &tmp.path().join(format!("{name}.json"))).1,
        )
    };
    let (_, correct) = score(None, "correct");
    let checked = tmp.path().join("checked.toml");
    std::fs::write(&checked, "[mount]\nheight_m = 2.23\n").unwrap();
    let (out, f) = score(Some(&checked), "checked");
    assert!(
        (f - correct).abs() <= 1.0,
        "road F1 {f} vs correct preset {correct}"
    );
    let sum = json(&out.join("summary.json"));
    assert_eq!(sum["warnings"]["mount_disagrees"], 3, "{sum}");

    let wrong = tmp.path().join("wrong.toml");
    std::fs::write(&wrong, "[mount]\nheight_m = 2.23\ncheck = false\n").unwrap();
    let tuned = tmp.path().join("tuned.toml");
    let o = ok(&run(&[
        "tune",
        "--scans",
        s(&seq),
        "--labels",
        s(&seq.join("labels")),
        "--config",
        s(&wrong),
        "--out",
        s(&tuned),
        "--trials",
        "24",
        "--refine",
        "2",
        "--seed",
        "3",
    ]));
    // "start train road F1 R (...) ground F1 G |" and the same for "tuned".
    let objective = |what: &str| -> f64 {
        let line = o.lines().find(|l| l.starts_with(what)).expect("score line");
        let num = |key: &str| -> f64 {
            let i = line.find(key).unwrap() + key.len();
            line[i..]
                .split_whitespace()
                .next()
                .unwrap()
                .parse()
                .unwrap()
        };
        0.5 * (num("train road F1") + num(") ground F1"))
    };
    assert!(objective("tuned") >= objective("start"), "{o}");
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(&tuned).unwrap()).unwrap();
    let h = t["mount"]["height_m"].as_float().unwrap();
    assert!((h - 1.73).abs() < 0.5, "tuned height {h}");
}

/// Fixture scans of this repository (tests/data), no ../shared needed.
fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seq")
}

#[test]
fn same_frame_names_empty_scans_and_misspelt_keys_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let scan = fixture().join("velodyne/000000.bin");
    // scan.bin and scan.ply would both write labels/scan.label.
    let d = tmp.path().join("clash");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::copy(&scan, d.join("scan.bin")).unwrap();
    ok(&run(&["convert", s(&scan), s(&d.join("scan.ply"))]));
    let o = run(&["label", s(&d), "--out", s(&tmp.path().join("o1"))]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("same frame name `scan`"), "{err}");
    // A scan without points is a failed frame, not a 0-byte label.
    let e = tmp.path().join("empty");
    std::fs::create_dir_all(&e).unwrap();
    std::fs::write(
        e.join("a.ply"),
        "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
    )
    .unwrap();
    std::fs::copy(&scan, e.join("b.bin")).unwrap();
    let out = tmp.path().join("o2");
    let o = run(&["label", s(&e), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("a.ply") && err.contains("no points"), "{err}");
    assert!(!out.join("labels/a.label").exists());
    assert!(out.join("labels/b.label").is_file());
    // A misspelt key names itself.
    let cfg = tmp.path().join("c.toml");
    std::fs::write(&cfg, "[roughness]\nmax_intensity_sigmaa = 2.0\n").unwrap();
    let o = run(&[
        "label",
        s(&scan),
        "--out",
        s(&tmp.path().join("o3")),
        "--config",
        s(&cfg),
    ]);
    // A config file the params refuse is a usage error (issue 15: exit 2).
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("max_intensity_sigmaa"), "{err}");
}

#[test]
fn label_summary_counts_every_frame_and_eval_goes_on_past_a_bad_one() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = fixture();
    let d = tmp.path().join("v");
    std::fs::create_dir_all(&d).unwrap();
    for f in ["000000", "000001"] {
        std::fs::copy(seq.join("velodyne/000000.bin"), d.join(format!("{f}.bin"))).unwrap();
    }
    let out = tmp.path().join("out");
    ok(&run(&["label", s(&d), "--out", s(&out), "--limit", "1"]));
    // The rerun labels the second frame only; the summary counts both.
    let last = ok(&run(&["label", s(&d), "--out", s(&out)]));
    assert!(last.contains("warnings on"), "{last}");
    let sum = json(&out.join("summary.json"));
    assert_eq!(sum["labelled"], 1);
    assert_eq!(sum["frames_with_labels"], 2);
    assert_eq!(sum["points"].as_u64().unwrap(), 2 * 2853);
    // A rerun knows what it skips: the same params skip both; --ply redoes the frames
    // without a PLY; other params redo every frame.
    ok(&run(&["label", s(&d), "--out", s(&out)]));
    assert_eq!(json(&out.join("summary.json"))["labelled"], 0);
    ok(&run(&["label", s(&d), "--out", s(&out), "--ply"]));
    assert_eq!(json(&out.join("summary.json"))["labelled"], 2);
    assert!(out.join("ply/000001.ply").is_file());
    let o = run(&[
        "label",
        s(&d),
        "--out",
        s(&out),
        "--ply",
        "--sensor",
        "vlp-16",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("labelled again"));
    assert_eq!(json(&out.join("summary.json"))["labelled"], 2);
    ok(&run(&["label", s(&d), "--out", s(&out)]));
    // eval-labels: one predicted frame has a truncated label file; the other is scored.
    let gt = tmp.path().join("gt");
    std::fs::create_dir_all(&gt).unwrap();
    for f in ["000000", "000001"] {
        std::fs::copy(
            seq.join("labels/000000.label"),
            gt.join(format!("{f}.label")),
        )
        .unwrap();
    }
    std::fs::write(out.join("labels/000001.label"), [0u8; 6]).unwrap();
    let o = bin()
        .current_dir(tmp.path())
        .args([
            "eval-labels",
            "--pred",
            s(&out),
            "--gt",
            s(&gt),
            "--json",
            "-",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("pooled") && stdout.contains("\"road_confusion\""),
        "{stdout}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("000001"));
    // `--json -` is standard output, not a file named `-`.
    assert!(!tmp.path().join("-").exists());
}

#[test]
fn print_config_round_trips_and_threads_are_set() {
    let tmp = tempfile::tempdir().unwrap();
    let text = ok(&run(&["label", "--print-config", "--sensor", "vlp-16"]));
    let t: toml::Table = toml::from_str(&text).unwrap();
    assert_eq!(t["zones"]["fine_sectors"].as_integer(), Some(240));
    let cfg = tmp.path().join("mine.toml");
    std::fs::write(&cfg, &text).unwrap();
    let out = tmp.path().join("o");
    let scan = fixture().join("velodyne/000000.bin");
    ok(&run(&[
        "--threads",
        "1",
        "label",
        s(&scan),
        "--out",
        s(&out),
        "--config",
        s(&cfg),
    ]));
    let sum = json(&out.join("summary.json"));
    assert_eq!(sum["threads"], 1);
    // The written config is the printed one: the preset's values came through the file.
    let written = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert_eq!(written, text);
}

/// Two scans whose sensors sit 0.3 m apart in height (the fixture scan, and a copy of it 0.3
/// m lower: a sensor 0.3 m higher): in a drive (one `calib.txt`) the mount estimate jumping
/// between them is a warning; in a folder of separate captures (KITTI object: a calibration
/// file per frame) it is not, and the other checks still run.
#[test]
fn a_mount_jump_is_warned_between_scans_of_a_drive_only() {
    let scan = std::fs::read(fixture().join("velodyne/000000.bin")).unwrap();
    let mut lower = scan.clone();
    for p in lower.chunks_exact_mut(16) {
        let z = f32::from_le_bytes(p[8..12].try_into().unwrap()) - 0.3;
        p[8..12].copy_from_slice(&z.to_le_bytes());
    }
    // KITTI object training/calib/000000.txt, rounded (the labeller reads no camera).
    let calib = "P0: 707.0493 0 604.0814 0 0 707.0493 180.5066 0 0 0 1 0\n\
                 P1: 707.0493 0 604.0814 -379.7842 0 707.0493 180.5066 0 0 0 1 0\n\
                 P2: 707.0493 0 604.0814 45.75831 0 707.0493 180.5066 -0.3454157 0 0 1 0.004981016\n\
                 P3: 707.0493 0 604.0814 -334.1081 0 707.0493 180.5066 2.33066 0 0 1 0.003201153\n\
                 R0_rect: 0.9999128 0.01009263 -0.008511932 -0.01012729 0.9999406 -0.004037671 0.008541 0.004123522 0.9999551\n\
                 Tr_velo_to_cam: 0.006927964 -0.9999722 -0.002757829 -0.02457729 -0.001162982 0.002749836 -0.9999955 -0.06127237 0.9999753 0.006931141 -0.001143899 -0.3321029\n\
                 Tr_imu_to_velo: 0.9999976 0.0007553071 -0.002035826 -0.8086759 -0.0007854027 0.9998898 -0.01482298 0.3195559 0.002024406 0.01482454 0.9998881 -0.7997231\n";
    let tmp = tempfile::tempdir().unwrap();
    let mut warned = Vec::new();
    for per_frame in [false, true] {
        let d = tmp.path().join(if per_frame { "object" } else { "drive" });
        std::fs::create_dir_all(d.join("velodyne")).unwrap();
        std::fs::write(d.join("velodyne/000000.bin"), &scan).unwrap();
        std::fs::write(d.join("velodyne/000001.bin"), &lower).unwrap();
        if per_frame {
            std::fs::create_dir_all(d.join("calib")).unwrap();
            for f in ["000000", "000001"] {
                std::fs::write(d.join(format!("calib/{f}.txt")), calib).unwrap();
            }
        } else {
            std::fs::write(d.join("calib.txt"), calib).unwrap();
        }
        let out = tmp
            .path()
            .join(if per_frame { "out_object" } else { "out_drive" });
        ok(&run(&["label", s(&d), "--out", s(&out)]));
        let v = json(&out.join("summary.json"));
        eprintln!(
            "per-frame calibration {per_frame}: warnings {}",
            v["warnings"]
        );
        warned.push(v["warnings"]["mount_jump"].as_u64().unwrap_or(0));
        // The per-scan checks run in both: the lower copy's estimate is 0.3 m off the preset.
        assert!(
            v["warnings"]["mount_disagrees"].as_u64().unwrap_or(0) >= 1,
            "{v}"
        );
    }
    assert_eq!(
        warned,
        vec![1, 0],
        "mount_jump in a drive, then in separate captures"
    );
}
