//! The fault matrix of issue 14, through the real binary and the test-only fault hook of
//! `durable::fault` (`ROADLABEL_FAULT=kill@K` aborts the process half-way through its K-th
//! write; `fail@K` fails that write as a full disk would; `interrupt@K` requests an interrupt
//! there). For every write position of a 10-frame `label` run and of the `project` run over
//! its labels, the killed run followed by the same command again gives the uninterrupted
//! run's files (timings aside) and no temporary file. One thread, so that write K is the
//! same write in every run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn roadlabel(args: &[&str], fault: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_roadlabel"));
    c.arg("--threads").arg("1").args(args);
    match fault {
        Some(f) => c.env(durable::fault::ENV, f),
        None => c.env_remove(durable::fault::ENV),
    };
    c.output().expect("run roadlabel")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Drops the keys whose values are timings or counts of one invocation.
fn without_timings(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| {
                !(k.starts_with("ms_")
                    || [
                        "wall_s",
                        "median_ms_per_scan",
                        "labelled",
                        "skipped_done",
                        "threads",
                    ]
                    .contains(&k.as_str()))
            });
            m.values_mut().for_each(without_timings);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(without_timings),
        _ => {}
    }
}

/// Every file under `dir` (path relative to it -> contents), JSON with the timings taken
/// out; the lock file aside.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            if rel == Path::new(durable::lock::LOCK_FILE) {
                continue;
            }
            let mut bytes = std::fs::read(&p).unwrap();
            if p.extension().is_some_and(|e| e == "json") {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                without_timings(&mut v);
                bytes = serde_json::to_vec(&v).unwrap();
            }
            out.insert(rel, bytes);
        }
    }
    out
}

fn temporaries(files: &BTreeMap<PathBuf, Vec<u8>>) -> Vec<&PathBuf> {
    files
        .keys()
        .filter(|p| p.to_string_lossy().ends_with(durable::TMP_SUFFIX))
        .collect()
}

/// The differences between two folders' files, named.
fn differences(a: &BTreeMap<PathBuf, Vec<u8>>, b: &BTreeMap<PathBuf, Vec<u8>>) -> Vec<String> {
    let mut d: Vec<String> = a
        .iter()
        .filter(|(k, v)| b.get(*k) != Some(*v))
        .map(|(k, _)| format!("{} differs or is missing", k.display()))
        .collect();
    d.extend(
        b.keys()
            .filter(|k| !a.contains_key(*k))
            .map(|k| format!("{} is extra", k.display())),
    );
    d
}

struct Drive {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    seq: PathBuf,
}

fn drive() -> Drive {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().to_path_buf();
    let sim = root.join("sim");
    let o = roadlabel(
        &[
            "simulate",
            "--out",
            s(&sim),
            "--frames",
            "10",
            "--sensor",
            "vlp-16",
            "--image",
            "320x96",
            "--seed",
            "5",
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    Drive {
        seq: sim.join("sequences/00"),
        _tmp: tmp,
        root,
    }
}

/// Runs `args` (whose output folder is `out`) killed at every write position in turn, then
/// again without the fault, and compares with the uninterrupted run. Returns the number of
/// write positions.
fn kill_matrix(d: &Drive, what: &str, args: &dyn Fn(&Path) -> Vec<String>) -> usize {
    let reference = d.root.join(format!("{what}-reference"));
    let a = args(&reference);
    let o = roadlabel(&a.iter().map(String::as_str).collect::<Vec<_>>(), None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = files(&reference);
    let mut k = 1;
    loop {
        let out = d.root.join(format!("{what}-kill{k}"));
        let a = args(&out);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let killed = roadlabel(&a, Some(&format!("kill@{k}")));
        if killed.status.success() {
            // Fewer than k writes: every position was covered.
            std::fs::remove_dir_all(&out).unwrap();
            return k - 1;
        }
        assert_eq!(
            killed.status.code(),
            None,
            "{what} kill@{k}: a signal, not an exit: {}",
            String::from_utf8_lossy(&killed.stderr)
        );
        let o = roadlabel(&a, None);
        assert!(
            o.status.success(),
            "{what} rerun after kill@{k}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let got = files(&out);
        assert!(
            temporaries(&got).is_empty(),
            "{what} kill@{k}: {:?}",
            temporaries(&got)
        );
        let diff = differences(&want, &got);
        assert!(diff.is_empty(), "{what} kill@{k}: {diff:?}");
        std::fs::remove_dir_all(&out).unwrap();
        k += 1;
    }
}

#[test]
fn label_and_project_killed_at_every_write_resume_to_the_uninterrupted_files() {
    let d = drive();
    let seq = d.seq.clone();
    let label = |out: &Path| -> Vec<String> {
        [
            "label",
            s(&seq),
            "--out",
            s(out),
            "--sensor",
            "vlp-16",
            "--ply",
        ]
        .map(String::from)
        .to_vec()
    };
    let n = kill_matrix(&d, "label", &label);
    // config.toml, then per frame its PLY, stats and label, then summary.json.
    assert_eq!(n, 1 + 10 * 3 + 1, "write positions of label");
    let labels = d.root.join("label-reference/labels");
    let project = |out: &Path| -> Vec<String> {
        [
            "project",
            "--drive",
            s(&seq),
            "--labels",
            s(&labels),
            "--out",
            s(out),
        ]
        .map(String::from)
        .to_vec()
    };
    let n = kill_matrix(&d, "project", &project);
    assert!(
        n > 10 * 5,
        "project wrote {n} files: fewer than five per frame"
    );
}

#[test]
fn a_failed_write_is_reported_leaves_no_temporary_file_and_a_rerun_completes() {
    let d = drive();
    let reference = d.root.join("reference");
    let args = |out: &Path| {
        ["label", s(&d.seq), "--out", s(out), "--sensor", "vlp-16"]
            .map(String::from)
            .to_vec()
    };
    let a = args(&reference);
    assert!(
        roadlabel(&a.iter().map(String::as_str).collect::<Vec<_>>(), None)
            .status
            .success()
    );
    let want = files(&reference);
    // Writes 2-21 are the frames' stats and labels: each failure is one failed frame.
    for k in [2, 7, 21] {
        let out = d.root.join(format!("fail{k}"));
        let a = args(&out);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = roadlabel(&a, Some(&format!("fail@{k}")));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "fail@{k}: {err}");
        assert!(err.contains("No space left on device"), "fail@{k}: {err}");
        assert!(err.contains("1 of 10 frames failed"), "fail@{k}: {err}");
        let got = files(&out);
        assert!(
            temporaries(&got).is_empty(),
            "fail@{k}: {:?}",
            temporaries(&got)
        );
        assert_eq!(
            got.keys().filter(|p| p.starts_with("labels")).count(),
            9,
            "fail@{k}: the other frames are labelled"
        );
        assert!(roadlabel(&a, None).status.success());
        assert!(differences(&want, &files(&out)).is_empty(), "fail@{k}");
    }
}

#[test]
fn an_interrupt_finishes_the_frame_in_flight_writes_the_summary_and_exits_130() {
    let d = drive();
    let out = d.root.join("interrupted");
    let a = ["label", s(&d.seq), "--out", s(&out), "--sensor", "vlp-16"];
    // Write 4 is the second frame's stats: the interrupt arrives while it is labelled.
    let o = roadlabel(&a, Some("interrupt@4"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted: 8 frames not started"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["frames_with_labels"], 2);
    assert_eq!(summary["interrupted_not_started"], 8);
    // The same command finishes the rest.
    let o = roadlabel(&a, None);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("labelled 8 frames (2 already done"));
}

#[test]
fn a_second_run_into_a_folder_in_use_is_refused_naming_it() {
    let d = drive();
    let out = d.root.join("busy");
    let _held = durable::FolderLock::acquire(&out).unwrap();
    let o = roadlabel(
        &["label", s(&d.seq), "--out", s(&out), "--sensor", "vlp-16"],
        None,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("in use by another roadlabel run"), "{err}");
    assert!(
        err.contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
}

/// A tiny architecture so that a run takes seconds on two cores (as in `tests/cli_train.rs`).
const TINY_TRAINING: &str = r#"
epochs = 3
batch = 2
seed = 3
overlays = 1
warmup_epochs = 0.5
[model]
encoder = "resnet18"
psp_channels = 32
[data]
width = 64
height = 32
workers = 1
"#;

/// The metrics lines without their timings.
fn metrics(run: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut()
                .unwrap()
                .retain(|k, _| !["seconds", "images_per_s"].contains(&k.as_str()));
            v
        })
        .collect()
}

/// The tensors of a checkpoint as raw bytes, by name, and the epoch it holds.
fn checkpoint(p: &Path) -> (BTreeMap<String, Vec<u8>>, usize) {
    let bytes = std::fs::read(p).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let t = st
        .tensors()
        .into_iter()
        .map(|(n, v)| (n, v.data().to_vec()))
        .collect();
    (t, trainer::checkpoint::read_meta(p).unwrap().epochs_done)
}

/// A tiny synthetic dataset and config in `dir`, and the `train` arguments of a run into a
/// given folder.
fn tiny_training(dir: &Path) -> impl Fn(&Path) -> Vec<String> {
    let data = dir.join("data");
    trainer::synthetic::write_dataset(&data, 8, 4).unwrap();
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY_TRAINING).unwrap();
    move |out: &Path| {
        [
            "train",
            "--data",
            s(&data),
            "--out",
            s(out),
            "--config",
            s(&cfg),
        ]
        .map(String::from)
        .to_vec()
    }
}

#[test]
fn training_killed_at_every_write_resumes_to_the_uninterrupted_checkpoints() {
    let tmp = tempfile::tempdir().unwrap();
    let args = tiny_training(tmp.path());
    let reference = tmp.path().join("reference");
    let a = args(&reference);
    let o = roadlabel(&a.iter().map(String::as_str).collect::<Vec<_>>(), None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (want_last, want_best) = (
        checkpoint(&reference.join("last.safetensors")),
        checkpoint(&reference.join("best.safetensors")),
    );
    let want_metrics = metrics(&reference);
    let mut k = 1;
    loop {
        let out = tmp.path().join(format!("kill{k}"));
        let a = args(&out);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let killed = roadlabel(&a, Some(&format!("kill@{k}")));
        if killed.status.success() {
            break;
        }
        assert_eq!(
            killed.status.code(),
            None,
            "train kill@{k}: {}",
            String::from_utf8_lossy(&killed.stderr)
        );
        // The same command continues the run (or starts it when nothing was committed).
        let o = roadlabel(&a, None);
        assert!(
            o.status.success(),
            "train after kill@{k}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            checkpoint(&out.join("last.safetensors")) == want_last,
            "kill@{k}: last differs"
        );
        assert!(
            checkpoint(&out.join("best.safetensors")) == want_best,
            "kill@{k}: best differs"
        );
        assert_eq!(metrics(&out), want_metrics, "kill@{k}: metrics.jsonl");
        let left = files(&out);
        assert!(
            temporaries(&left).is_empty(),
            "kill@{k}: {:?}",
            temporaries(&left)
        );
        std::fs::remove_dir_all(&out).unwrap();
        k += 1;
    }
    // config.toml, then per epoch at least its metrics line and last.safetensors.
    assert!(k > 1 + 3 * 2, "{} write positions", k - 1);
}

#[test]
fn an_interrupted_training_stops_at_the_next_step_exits_130_and_resumes_to_the_same_checkpoints() {
    let tmp = tempfile::tempdir().unwrap();
    let args = tiny_training(tmp.path());
    let reference = tmp.path().join("reference");
    let a = args(&reference);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    assert!(roadlabel(&a, None).status.success());
    // Write 2 comes as epoch 1 ends (config.toml is write 1): the interrupt is seen at the
    // first step of epoch 2.
    let out = tmp.path().join("interrupted");
    let b = args(&out);
    let b: Vec<&str> = b.iter().map(String::as_str).collect();
    let o = roadlabel(&b, Some("interrupt@2"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted in epoch"), "{err}");
    let (_, epochs) = checkpoint(&out.join("last.safetensors"));
    assert!(epochs < 3, "stopped before the end: {epochs} epochs");
    let o = roadlabel(&b, None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["last.safetensors", "best.safetensors"] {
        assert!(
            checkpoint(&out.join(f)) == checkpoint(&reference.join(f)),
            "{f} differs from the uninterrupted run's"
        );
    }
    assert_eq!(metrics(&out), metrics(&reference));
}
