//! Integration tests of `roadlabel info` and `roadlabel convert`: the real binary on the real
//! files of `../shared/data` and on bad inputs made in temp dirs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
}

fn shared() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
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

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn json_of(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "failed: {}", stderr(o));
    serde_json::from_str(stdout(o).lines().next().unwrap()).unwrap()
}

#[test]
fn bad_usage_exits_2() {
    let o = run(&["info"]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["no-such-subcommand"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn info_on_a_semantickitti_scan_and_sequence() {
    let Some(d) = shared() else { return };
    let scan = d.join("semantickitti/sequences/00/velodyne/000000.bin");
    let v = json_of(&run(&["info", "--json", scan.to_str().unwrap()]));
    assert_eq!(v["kind"], "scan");
    // Checked fact of ../shared/data/README.md: 124,668 points.
    assert_eq!(v["points"], 124_668);
    assert_eq!(v["fields"], serde_json::json!(["x", "y", "z", "intensity"]));
    assert_eq!(v["non_finite"], 0);

    let seq = d.join("semantickitti/sequences/00");
    let v = json_of(&run(&["info", "--json", seq.to_str().unwrap()]));
    assert_eq!(v["kind"], "drive");
    assert_eq!(v["frames"], 6);
    assert_eq!(v["frames_with_labels"], 3);
    assert_eq!(v["calib"], "calib.txt");
}

#[test]
fn info_on_calibrations() {
    let Some(d) = shared() else { return };
    let f = d.join("kitti-object/training/calib/000000.txt");
    let v = json_of(&run(&["info", "--json", f.to_str().unwrap()]));
    assert_eq!(v["format"], "KittiObject");
    let cams = v["cameras"].as_array().unwrap();
    assert_eq!(cams.len(), 4);
    assert_eq!(cams[2]["name"], "image_2");
    // P2 of that file: fx = 7.070493e+02, cx = 6.040814e+02.
    assert!((cams[2]["fx"].as_f64().unwrap() - 707.0493).abs() < 1e-3);
    assert!((cams[2]["cx"].as_f64().unwrap() - 604.0814).abs() < 1e-3);

    let f = d.join("nuscenes/calib.json");
    let v = json_of(&run(&["info", "--json", f.to_str().unwrap()]));
    assert_eq!(v["cameras"].as_array().unwrap().len(), 6);
    assert_eq!(v["cameras"][0]["width"], 1600);

    let f = d.join("kitti-raw/2011_09_26");
    let v = json_of(&run(&["info", "--json", f.to_str().unwrap()]));
    assert_eq!(v["format"], "KittiRaw");
}

#[test]
fn info_text_output_names_the_fields() {
    let Some(d) = shared() else { return };
    let f = d.join("nuscenes");
    let scan = std::fs::read_dir(&f)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.to_string_lossy().ends_with(".pcd.bin"))
        .unwrap();
    let o = run(&["info", scan.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    assert!(s.contains("34688 points"), "{s}");
    assert!(s.contains("\"ring\""), "{s}");
}

#[test]
fn convert_bin_to_coloured_ply_and_back() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let scan = d.join("semantickitti/sequences/00/velodyne/000000.bin");
    let labels = d.join("semantickitti/sequences/00/labels/000000.label");
    let ply = tmp.path().join("s.ply");
    let o = run(&[
        "convert",
        scan.to_str().unwrap(),
        ply.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let head = std::fs::read(&ply).unwrap();
    let head = String::from_utf8_lossy(&head[..400]);
    assert!(head.contains("property uchar red"), "{head}");
    assert!(head.contains("element vertex 124668"), "{head}");
    let back = tmp.path().join("back.bin");
    let o = run(&["convert", ply.to_str().unwrap(), back.to_str().unwrap()]);
    // The PLY holds labels, which a .bin cannot: that is a clear error, not a silent loss.
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("labels cannot be stored"),
        "{}",
        stderr(&o)
    );
    let pcd = tmp.path().join("back.pcd");
    let o = run(&["convert", ply.to_str().unwrap(), pcd.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json_of(&run(&["info", "--json", pcd.to_str().unwrap()]));
    assert_eq!(v["points"], 124_668);
    // Same bytes as the original scan after bin -> ply -> pcd -> bin.
    let o = run(&[
        "convert",
        scan.to_str().unwrap(),
        tmp.path().join("a.ply").to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let o = run(&[
        "convert",
        tmp.path().join("a.ply").to_str().unwrap(),
        back.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&back).unwrap(), std::fs::read(&scan).unwrap());
}

#[test]
fn label_count_mismatch_names_both_files_and_counts() {
    let Some(d) = shared() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let scan = d.join("semantickitti/sequences/00/velodyne/000000.bin");
    let bad = tmp.path().join("short.label");
    std::fs::write(&bad, vec![0u8; 40]).unwrap();
    let o = run(&[
        "convert",
        scan.to_str().unwrap(),
        tmp.path().join("o.ply").to_str().unwrap(),
        "--labels",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("short.label") && e.contains("000000.bin"), "{e}");
    assert!(
        e.contains("10 labels") && e.contains("124668 points"),
        "{e}"
    );
}

/// Every bad input gives exit code 1 and a message naming the file and the problem.
#[test]
fn bad_inputs_give_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |n: &str| tmp.path().join(n);
    std::fs::write(p("odd.bin"), vec![0u8; 17]).unwrap();
    std::fs::write(p("empty.bin"), b"").unwrap();
    std::fs::write(
        p("trunc.ply"),
        b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0",
    )
    .unwrap();
    std::fs::write(
        p("trunc.pcd"),
        b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 5\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 5\nDATA binary\n\0\0\0\0\0\0\0\0",
    )
    .unwrap();
    std::fs::write(
        p("type.pcd"),
        b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n",
    )
    .unwrap();
    std::fs::write(
        p("nan.pcd"),
        b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3\nnan nan nan\n",
    )
    .unwrap();
    std::fs::write(
        p("calib.txt"),
        "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nP2: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: 1 0 0 0 0 1 0 0 0\n",
    )
    .unwrap();
    let cases: [(&str, &[&str]); 6] = [
        ("odd.bin", &["not a multiple of 16"]),
        ("empty.bin", &["empty"]),
        ("trunc.ply", &["truncated"]),
        ("trunc.pcd", &["truncated"]),
        ("type.pcd", &["`z`", "TYPE Q"]),
        ("calib.txt", &["Tr", "12", "9"]),
    ];
    for (name, needles) in cases {
        let o = run(&["info", p(name).to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{name}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(name),
            "{name}: message does not name the file: {e}"
        );
        for n in needles {
            assert!(e.contains(n), "{name}: message lacks {n:?}: {e}");
        }
    }
    // NaN points: counted by info, rejected by convert --non-finite reject, dropped by drop.
    let v = json_of(&run(&["info", "--json", p("nan.pcd").to_str().unwrap()]));
    assert_eq!(v["non_finite"], 1);
    let o = run(&[
        "convert",
        p("nan.pcd").to_str().unwrap(),
        p("o.bin").to_str().unwrap(),
        "--non-finite",
        "reject",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("point 1 has a non-finite coordinate"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "convert",
        p("nan.pcd").to_str().unwrap(),
        p("o.bin").to_str().unwrap(),
        "--non-finite",
        "drop",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::metadata(p("o.bin")).unwrap().len(), 16);
}

#[test]
fn shell_completions_name_the_subcommands() {
    for shell in ["bash", "zsh", "fish"] {
        let o = Command::new(env!("CARGO_BIN_EXE_roadlabel"))
            .args(["completions", shell])
            .output()
            .unwrap();
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            text.contains("eval-labels") && text.contains("sensor"),
            "{shell}"
        );
    }
    let o = Command::new(env!("CARGO_BIN_EXE_roadlabel"))
        .args(["completions", "tcsh"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
