//! `roadlabel label --accumulate K` on a small simulated drive with moving vehicles: labels
//! from neighbouring scans, the drive's poses found and checked, a drive without poses
//! labelled scan by scan with a note.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
        .args(args)
        .output()
        .expect("run roadlabel")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stats(dir: &Path, frame: &str) -> serde_json::Value {
    let p = dir.join("stats").join(format!("{frame}.json"));
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A highway drive of `frames` frames (family `highway`, seed `seed`, `sensor`) with
/// `moving` moving cars per 100 m, written under `root`: its sequence folder.
fn highway(root: &Path, seed: &str, sensor: &str, frames: &str, moving: &str) -> PathBuf {
    ok(&run(&[
        "simulate",
        "--out",
        s(root),
        "--family",
        "highway",
        "--seed",
        seed,
        "--sensor",
        sensor,
        "--frames",
        frames,
        "--image",
        "64x24",
        "--moving-cars",
        moving,
    ]));
    root.join("sequences/00")
}

/// `label` on `seq` with `sensor`, scan by scan into `root/single` and with `--accumulate 2`
/// into `root/acc`: the two folders and the second run's output.
fn label_single_and_window(root: &Path, seq: &Path, sensor: &str) -> (PathBuf, PathBuf, String) {
    let (single, acc) = (root.join("single"), root.join("acc"));
    ok(&run(&[
        "label",
        s(seq),
        "--out",
        s(&single),
        "--sensor",
        sensor,
    ]));
    let out = ok(&run(&[
        "label",
        s(seq),
        "--out",
        s(&acc),
        "--sensor",
        sensor,
        "--accumulate",
        "2",
    ]));
    (single, acc, out)
}

/// A 5-frame VLP-16 highway drive with 8 moving cars per 100 m.
fn drive(root: &Path) -> PathBuf {
    highway(root, "100", "vlp-16", "5", "8")
}

#[test]
fn accumulate_labels_every_scan_with_its_neighbours() {
    let t = tempfile::tempdir().unwrap();
    let seq = drive(t.path());
    let (single, acc, out) = label_single_and_window(t.path(), &seq, "vlp-16");
    assert!(out.contains("labelled 5 frames"), "{out}");
    let config = std::fs::read_to_string(acc.join("config.toml")).unwrap();
    assert!(
        config.contains("[accumulate]") && config.contains("scans = 2"),
        "{config}"
    );
    let (mut moving, mut changed) = (0, 0);
    for (f, want) in [("000000", 2), ("000001", 3), ("000002", 4), ("000004", 2)] {
        let st = stats(&acc, f);
        let a = &st["accumulate"];
        assert_eq!(a["neighbours"], want, "frame {f}: {a}");
        assert!(
            a["neighbour_points"].as_u64().unwrap() > 1000,
            "frame {f}: {a}"
        );
        moving += a["moving_left_out"].as_u64().unwrap();
        // One label per point of the scan itself, not of the accumulated cloud.
        let n = std::fs::metadata(seq.join(format!("velodyne/{f}.bin")))
            .unwrap()
            .len()
            / 16;
        let l = std::fs::metadata(acc.join(format!("labels/{f}.label")))
            .unwrap()
            .len()
            / 4;
        assert_eq!(n, l, "frame {f}");
        let a_lab = std::fs::read(acc.join(format!("labels/{f}.label"))).unwrap();
        let s_lab = std::fs::read(single.join(format!("labels/{f}.label"))).unwrap();
        changed += a_lab
            .chunks(4)
            .zip(s_lab.chunks(4))
            .filter(|(a, b)| a != b)
            .count();
        assert!(stats(&single, f)["accumulate"].is_null());
    }
    assert!(moving > 0, "no neighbour point was left out as moving");
    assert!(changed > 0, "the neighbours changed no label");
}

/// Where the neighbours disagree, a point keeps its own label in the accumulated labelling by
/// default; with `on_disagreement = "unknown"` it becomes unknown. The vote is the same, so
/// the two runs differ exactly at the disagreed points whose own label was not unknown (the
/// temporal vote, which would relabel unknown points, is off in both).
#[test]
fn disagreed_points_keep_their_window_label_by_default() {
    let t = tempfile::tempdir().unwrap();
    let seq = drive(t.path());
    let (win, unk) = (t.path().join("window"), t.path().join("unknown"));
    let (cfg_w, cfg_u) = (t.path().join("window.toml"), t.path().join("unknown.toml"));
    let off = "[accumulate]\ntemporal_voxel_m = 0.0\n";
    std::fs::write(&cfg_w, off).unwrap();
    std::fs::write(&cfg_u, format!("{off}on_disagreement = \"unknown\"\n")).unwrap();
    for (out, cfg) in [(&win, &cfg_w), (&unk, &cfg_u)] {
        let mut args = vec!["label", s(&seq), "--out", s(out), "--sensor", "vlp-16"];
        args.extend(["--accumulate", "2", "--config", s(cfg)]);
        ok(&run(&args));
    }
    let (mut disagreed, mut differ, mut extra_unknown) = (0u64, 0u64, 0i64);
    for f in ["000000", "000001", "000002", "000003", "000004"] {
        let (w, u) = (stats(&win, f), stats(&unk, f));
        let d = w["accumulate"]["vote"]["disagreed"].as_u64().unwrap();
        assert_eq!(
            d,
            u["accumulate"]["vote"]["disagreed"].as_u64().unwrap(),
            "{f}"
        );
        disagreed += d;
        extra_unknown +=
            u["stats"]["unknown"].as_i64().unwrap() - w["stats"]["unknown"].as_i64().unwrap();
        let a = std::fs::read(win.join(format!("labels/{f}.label"))).unwrap();
        let b = std::fs::read(unk.join(format!("labels/{f}.label"))).unwrap();
        for (x, y) in a.chunks(4).zip(b.chunks(4)) {
            if x != y {
                differ += 1;
                assert_eq!(y, [0u8; 4], "{f}: a label other than unknown differs");
            }
        }
    }
    assert!(disagreed > 0, "no point's neighbours disagreed");
    assert!(differ > 0 && differ <= disagreed, "{differ} of {disagreed}");
    assert_eq!(differ as i64, extra_unknown);
}

/// The temporal vote: the labels with it differ from those without it exactly at the points
/// it counts (ground points changed, unknown points labelled), no not-ground point changes,
/// and labelling the drive in shards gives the same labels as one run (the frames at a
/// shard's edge are voted by the same neighbours' labels).
#[test]
fn the_temporal_vote_changes_what_it_counts_and_shards_agree_with_one_run() {
    let t = tempfile::tempdir().unwrap();
    let seq = drive(t.path());
    let (on, off) = (t.path().join("on"), t.path().join("off"));
    let cfg = t.path().join("off.toml");
    std::fs::write(&cfg, "[accumulate]\ntemporal_voxel_m = 0.0\n").unwrap();
    let base = ["label", s(&seq), "--sensor", "vlp-16", "--accumulate", "2"];
    ok(&run(&[&base[..], &["--out", s(&on)]].concat()));
    ok(&run(
        &[&base[..], &["--out", s(&off), "--config", s(&cfg)]].concat()
    ));
    let frames = ["000000", "000001", "000002", "000003", "000004"];
    let (mut counted, mut differ) = (0u64, 0u64);
    for (i, f) in frames.iter().copied().enumerate() {
        // The frame and up to 2 on either side of it, of 5.
        let window = 1 + i.min(2) + (4 - i).min(2);
        let st = &stats(&on, f)["accumulate"]["temporal"];
        assert_eq!(st["scans"].as_u64().unwrap(), window as u64, "{f}");
        counted += st["changed"].as_u64().unwrap() + st["unknown_labelled"].as_u64().unwrap();
        assert_eq!(stats(&off, f)["accumulate"]["temporal"]["scans"], 0);
        let (a, b) = (
            classes(&on.join(format!("labels/{f}.label"))),
            classes(&off.join(format!("labels/{f}.label"))),
        );
        for (x, y) in a.iter().zip(&b) {
            if x != y {
                differ += 1;
                assert_ne!(*y, 99, "{f}: a not-ground point changed");
            }
        }
    }
    assert!(differ > 0, "the temporal vote changed no label");
    assert_eq!(differ, counted);
    let sharded = t.path().join("sharded");
    for k in ["0/2", "1/2"] {
        ok(&run(
            &[&base[..], &["--out", s(&sharded), "--shard", k]].concat()
        ));
    }
    for f in frames {
        let (a, b) = (
            on.join(format!("labels/{f}.label")),
            sharded.join(format!("labels/{f}.label")),
        );
        assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap(), "{f}");
    }
}

/// A drive longer than one chunk of frames (32): the frames labelled for the first chunk's
/// vote are carried into the second; labelling it in one run gives the labels that two
/// shards (each one chunk, labelling their edges' neighbours afresh) give.
#[test]
fn frames_carried_across_chunks_label_as_shards_do() {
    let t = tempfile::tempdir().unwrap();
    let seq = highway(t.path(), "101", "vlp-16", "36", "8");
    let (one, sharded) = (t.path().join("one"), t.path().join("sharded"));
    let base = ["label", s(&seq), "--sensor", "vlp-16", "--accumulate", "2"];
    ok(&run(&[&base[..], &["--out", s(&one)]].concat()));
    for k in ["0/2", "1/2"] {
        ok(&run(
            &[&base[..], &["--out", s(&sharded), "--shard", k]].concat()
        ));
    }
    for f in 0..36 {
        let name = format!("labels/{f:06}.label");
        let (a, b) = (
            std::fs::read(one.join(&name)).unwrap(),
            std::fs::read(sharded.join(&name)).unwrap(),
        );
        assert_eq!(a, b, "{name}");
    }
}

/// `--accumulate` beyond its range is a usage error (exit 2) naming the parameter, for
/// `label`, `run` and `demo` alike, before anything is written: `run` records no labelling
/// settings that a corrected rerun would then be refused by.
#[test]
fn accumulate_out_of_range_is_refused_before_anything_is_written() {
    let t = tempfile::tempdir().unwrap();
    let seq = drive(t.path());
    for cmd in ["label", "run", "demo"] {
        let out = t.path().join(cmd);
        let mut args = vec![cmd];
        if cmd != "demo" {
            args.push(s(&seq));
        }
        args.extend(["--out", s(&out), "--accumulate", "51"]);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("accumulate.scans"), "{cmd}: {err}");
        assert!(!out.join("label_settings.toml").exists(), "{cmd}");
        assert!(
            !out.join("sim").exists() && !out.join("labels").exists(),
            "{cmd}"
        );
    }
}

#[test]
fn accumulate_without_poses_labels_scan_by_scan_and_says_so() {
    let t = tempfile::tempdir().unwrap();
    let seq = drive(t.path());
    let bare = t.path().join("bare");
    std::fs::create_dir_all(&bare).unwrap();
    for f in ["000000", "000001"] {
        std::fs::copy(
            seq.join(format!("velodyne/{f}.bin")),
            bare.join(format!("{f}.bin")),
        )
        .unwrap();
    }
    let out = t.path().join("out");
    let o = run(&[
        "label",
        s(&bare),
        "--out",
        s(&out),
        "--sensor",
        "vlp-16",
        "--accumulate",
        "2",
    ]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no poses.txt") && err.contains("scan by scan"),
        "{err}"
    );
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(config.contains("scans = 0"), "{config}");
}

#[test]
fn accumulate_reports_bad_and_missing_poses() {
    let t = tempfile::tempdir().unwrap();
    let seq = drive(t.path());
    let poses = std::fs::read_to_string(seq.join("poses.txt")).unwrap();
    // A line cut short: an error naming the file and the line, nothing labelled.
    let mut lines: Vec<&str> = poses.lines().collect();
    let cut = lines[2].rsplit_once(' ').unwrap().0.to_string();
    lines[2] = &cut;
    std::fs::write(seq.join("poses.txt"), lines.join("\n")).unwrap();
    let o = run(&[
        "label",
        s(&seq),
        "--out",
        s(&t.path().join("a")),
        "--accumulate",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("poses.txt") && err.contains("line 3") && err.contains("found 11"),
        "{err}"
    );
    // Poses for 4 of 5 frames: frame 4 fails naming its missing pose, the rest are labelled.
    let four: Vec<&str> = poses.lines().take(4).collect();
    std::fs::write(seq.join("poses.txt"), four.join("\n")).unwrap();
    let out = t.path().join("b");
    let o = run(&[
        "label",
        s(&seq),
        "--out",
        s(&out),
        "--sensor",
        "vlp-16",
        "--accumulate",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("frame 4") && err.contains("no pose"), "{err}");
    assert!(out.join("labels/000003.label").is_file());
    assert!(!out.join("labels/000004.label").exists());
}

/// Labels of a `.label` file, classes only.
fn classes(path: &Path) -> Vec<u16> {
    let b = std::fs::read(path).unwrap();
    b.chunks(4)
        .map(|c| (u32::from_le_bytes([c[0], c[1], c[2], c[3]]) & 0xFFFF) as u16)
        .collect()
}

fn manifest(ds: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(ds.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn project_accumulate_adds_the_neighbours_ground_and_reruns_know_it() {
    let t = tempfile::tempdir().unwrap();
    let seq = drive(t.path());
    let labels = seq.join("labels");
    let project = |out: &Path, extra: &[&str]| {
        let mut a = vec!["project", "--drive", s(&seq), "--labels", s(&labels)];
        a.extend(["--out", s(out)]);
        a.extend(extra);
        run(&a)
    };
    let (alone, with) = (t.path().join("alone"), t.path().join("with"));
    ok(&project(&alone, &[]));
    let exact = ["--accumulate", "1", "--accumulate-min-range", "0"];
    let o = project(&with, &exact);
    assert!(ok(&o).contains("neighbouring scans:"));
    let (m0, m1) = (manifest(&alone), manifest(&with));
    let total = |m: &serde_json::Value, k: &str| m["totals"][k].as_u64().unwrap();
    assert_eq!(total(&m0, "neighbour_points"), 0);
    assert!(total(&m1, "road_points") > total(&m0, "road_points"));
    assert_eq!(total(&m1, "neighbours_missing"), 0);
    // Frame 0's one neighbour is frame 1: from 0 m on, every ground point of frame 1's
    // (ground-truth) labels comes along, nothing else.
    let ground = [40u16, 44, 48, 49, 60, 72];
    let want = classes(&labels.join("000001.label"))
        .iter()
        .filter(|c| ground.contains(c))
        .count() as u64;
    let s0 = m1["samples"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["frame"] == "000000")
        .unwrap();
    assert_eq!(s0["counts"]["neighbour_points"].as_u64().unwrap(), want);
    assert_eq!(s0["accumulated"].as_u64().unwrap(), 1);
    // A rerun asking the same skips every frame; one asking otherwise redoes them: from the
    // default 15 m on, fewer neighbour points (but some: the drive runs on), then none.
    assert!(ok(&project(&with, &exact)).contains("5 skipped"));
    let far = ok(&project(&with, &["--accumulate", "1"]));
    assert!(far.contains("5 frames projected, 0 skipped"), "{far}");
    let n_far = total(&manifest(&with), "neighbour_points");
    assert!(
        n_far > 0 && n_far < total(&m1, "neighbour_points"),
        "{n_far}"
    );
    let again = ok(&project(&with, &[]));
    assert!(again.contains("5 frames projected, 0 skipped"), "{again}");
    assert_eq!(total(&manifest(&with), "neighbour_points"), 0);
    // Poses for frames 0-2 only: the frames past them, and their neighbours, go without and
    // say so (frame 3: no pose, both neighbours missing; frame 2: neighbour 3 missing).
    let poses = std::fs::read_to_string(seq.join("poses.txt")).unwrap();
    let three: String = poses.lines().take(3).map(|l| format!("{l}\n")).collect();
    std::fs::write(seq.join("poses.txt"), three).unwrap();
    let short = t.path().join("short");
    let o = project(&short, &["--accumulate", "1"]);
    assert!(ok(&o).contains("neighbours left out"));
    let m = manifest(&short);
    let missing = |frame: &str| {
        m["samples"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["frame"] == frame)
            .unwrap()["counts"]["neighbours_missing"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(
        (missing("000001"), missing("000002"), missing("000003")),
        (0, 1, 2)
    );
    // Without poses: a note, and each scan alone.
    std::fs::remove_file(seq.join("poses.txt")).unwrap();
    let bare = t.path().join("bare");
    let o = project(&bare, &["--accumulate", "1"]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no poses.txt"), "{err}");
    assert_eq!(total(&manifest(&bare), "neighbour_points"), 0);
    // --accumulate without --labels is a usage error.
    let o = run(&[
        "project",
        "--drive",
        s(&seq),
        "--out",
        s(&bare),
        "--accumulate",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// Gt road points beyond 40 m (horizontal, up to 80 m) of frame 000002 of `seq` and the share
/// of them labelled road in `out`, percent.
fn far_road_recall(seq: &Path, out: &Path) -> (usize, f64) {
    let bin = std::fs::read(seq.join("velodyne/000002.bin")).unwrap();
    let xyz: Vec<[f32; 2]> = bin
        .chunks_exact(16)
        .map(|c| [0, 4].map(|o| f32::from_le_bytes(c[o..o + 4].try_into().unwrap())))
        .collect();
    let gt = classes(&seq.join("labels/000002.label"));
    let pred = classes(&out.join("labels/000002.label"));
    let far = (0..gt.len()).filter(|&i| {
        let r = (xyz[i][0] * xyz[i][0] + xyz[i][1] * xyz[i][1]).sqrt();
        (gt[i] == 40 || gt[i] == 60) && r > 40.0 && r < 80.0
    });
    let (n, hit) = far.fold((0, 0), |(n, h), i| (n + 1, h + usize::from(pred[i] == 40)));
    (n, 100.0 * hit as f64 / n.max(1) as f64)
}

#[test]
fn a_windows_far_road_on_a_grade_is_judged_along_the_surface() {
    // Highway HDL-64E, tuning seed 104: the road climbs ahead, and a window's far cells hold
    // the rings of five scans at different ranges, so their points lie at heights along the
    // grade. Judged against the cell's mean height, K = 2 labelled 88.0 % of frame 2's road at
    // 40-80 m (single scan 98.6 %); judged along the fitted surface, 97.6 %.
    let t = tempfile::tempdir().unwrap();
    let seq = highway(t.path(), "104", "hdl-64e", "5", "0");
    let (single, acc, _) = label_single_and_window(t.path(), &seq, "hdl-64e");
    let (n, r_single) = far_road_recall(&seq, &single);
    let (_, r_acc) = far_road_recall(&seq, &acc);
    assert!(n > 500, "{n} far road points");
    assert!(
        r_acc >= 95.0,
        "K = 2 far road recall {r_acc:.1} % (single {r_single:.1} %)"
    );
    assert!(
        r_acc >= r_single - 2.0,
        "K = 2 {r_acc:.1} % against single {r_single:.1} %"
    );
}
