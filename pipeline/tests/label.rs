//! The library loop on a small drive (the real 2853-point scan of `tests/data/seq`, copied
//! three times): what it writes, what a rerun skips and redoes, how a bad frame is reported.

use autolabel::label::{presets, Labeller};
use pipeline::{label_drive, write_summary, LabelOptions, PipelineError, Progress, Summary};
use std::path::Path;
use std::sync::Mutex;

#[derive(Default)]
struct Record {
    ticks: Mutex<usize>,
    failed: Mutex<Vec<String>>,
    notes: Mutex<Vec<String>>,
}

impl Progress for Record {
    fn start(&self, _: usize) {}
    fn tick(&self) {
        *self.ticks.lock().unwrap() += 1;
    }
    fn failed(&self, scan: &str, e: &PipelineError) {
        self.failed.lock().unwrap().push(format!("{scan}: {e}"));
    }
    fn note(&self, text: &str) {
        self.notes.lock().unwrap().push(text.to_string());
    }
}

fn drive(dir: &Path) -> Box<dyn drives::Drive> {
    drives::open(dir, &drives::OpenOptions::default()).unwrap()
}

fn opts() -> LabelOptions {
    LabelOptions {
        ply: 1,
        force: false,
        repeat: 1,
        write_config: true,
    }
}

#[test]
fn reruns_skip_fresh_frames_redo_changed_ones_and_bad_frames_are_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let scans = tmp.path().join("velodyne");
    std::fs::create_dir_all(&scans).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/seq/velodyne/000000.bin");
    for i in 0..3 {
        std::fs::copy(&src, scans.join(format!("00000{i}.bin"))).unwrap();
    }
    let out = tmp.path().join("out");
    let lab = Labeller::new(presets::preset("hdl-64e").unwrap()).unwrap();
    let d = drive(&scans);
    let rec = Record::default();
    let run = label_drive(&lab, d.as_ref(), &out, 0..3, &opts(), &rec).unwrap();
    assert_eq!((run.labelled_ms.len(), run.skipped, run.tried), (3, 0, 3));
    assert_eq!(*rec.ticks.lock().unwrap(), 3);
    for i in 0..3 {
        assert!(out.join(format!("labels/00000{i}.label")).is_file());
        assert!(out.join(format!("stats/00000{i}.json")).is_file());
    }
    // `ply: 1`: only frame 0 gets a PLY.
    assert!(out.join("ply/000000.ply").is_file());
    assert!(!out.join("ply/000001.ply").exists());
    assert!(out.join("config.toml").is_file());

    // A rerun skips every frame; a scan rewritten after its label is redone.
    let run = label_drive(&lab, d.as_ref(), &out, 0..3, &opts(), &Record::default()).unwrap();
    assert_eq!((run.labelled_ms.len(), run.skipped), (0, 3));
    // (Its mtime set ahead of the labels', whatever the file system's time resolution.)
    let later = std::time::SystemTime::now() + std::time::Duration::from_secs(10);
    let f = std::fs::File::options()
        .write(true)
        .open(scans.join("000002.bin"))
        .unwrap();
    f.set_modified(later).unwrap();
    let run = label_drive(&lab, d.as_ref(), &out, 0..3, &opts(), &Record::default()).unwrap();
    assert_eq!((run.labelled_ms.len(), run.skipped), (1, 2));

    // Other params: every frame again, with a note.
    let mut p = presets::preset("hdl-64e").unwrap();
    p.plane.ransac_iterations += 1;
    let other = Labeller::new(p).unwrap();
    let rec = Record::default();
    let run = label_drive(&other, d.as_ref(), &out, 0..3, &opts(), &rec).unwrap();
    assert_eq!(run.labelled_ms.len(), 3);
    assert!(rec.notes.lock().unwrap()[0].contains("other parameters"));

    // A cut scan: reported with its name, the others labelled.
    std::fs::write(scans.join("000001.bin"), [0u8; 10]).unwrap();
    let rec = Record::default();
    let force = LabelOptions {
        force: true,
        ..opts()
    };
    let run = label_drive(&other, d.as_ref(), &out, 0..3, &force, &rec).unwrap();
    assert_eq!(run.labelled_ms.len(), 2);
    assert_eq!(run.failed.len(), 1);
    assert!(run.failed[0].0.ends_with("000001.bin"), "{:?}", run.failed);
    assert!(
        run.failed[0].1.contains("multiple of 16"),
        "{:?}",
        run.failed
    );
    assert_eq!(rec.failed.lock().unwrap().len(), 1);

    // The summary counts every frame with labels in the folder, not only this run's.
    let names: Vec<String> = (0..3).map(|i| format!("00000{i}")).collect();
    let s = Summary {
        input: "test",
        sensor: "hdl-64e",
        frames: &names,
        wall_s: 0.0,
        threads: 1,
        sequence: true,
    };
    let line = write_summary(&out, &s, &run, &other.params().checks)
        .unwrap()
        .line;
    assert!(
        line.contains("labelled 2 frames (0 already done, 1 failed)"),
        "{line}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["frames_with_labels"], 3, "{v}");
    assert_eq!(v["points"], 3 * 2853, "{v}");
}
