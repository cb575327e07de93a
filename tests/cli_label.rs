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
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown sensor preset `hdl-65`"));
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
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("zones.fine_sectors"), "{err}");
}

#[test]
fn tune_recovers_from_a_wrong_sensor_height() {
    // Acceptance of the issue: from the preset with its height 0.5 m too high, tuning on the
    // labelled frames gets a road F1 within 1 point of the correct preset's.
    let Some(seq) = seq() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let wrong = tmp.path().join("wrong.toml");
    std::fs::write(&wrong, "[mount]\nheight_m = 2.23\n").unwrap();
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
    assert!(o.contains("tuned"), "{o}");
    let score = |cfg: Option<&Path>, name: &str| {
        let out = tmp.path().join(name);
        let mut a = vec!["label", s(&seq), "--out", s(&out), "--limit", "3"];
        if let Some(c) = cfg {
            a.extend(["--config", s(c)]);
        }
        ok(&run(&a));
        eval(&out, &seq, &tmp.path().join(format!("{name}.json"))).1
    };
    let correct = score(None, "correct");
    let from_tuned = score(Some(&tuned), "tuned");
    assert!(
        from_tuned >= correct - 1.0,
        "tuned road F1 {from_tuned} vs correct preset {correct}"
    );
    // The wrong height costs the ground (bins are gated on their elevation above the expected
    // ground); tuning moves the height back towards the true 1.73 m.
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(&tuned).unwrap()).unwrap();
    let h = t["mount"]["height_m"].as_float().unwrap();
    assert!((h - 1.73).abs() < 0.45, "tuned height {h}");
}
