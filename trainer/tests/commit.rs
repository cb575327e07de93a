//! The run folder as a committed whole: an epoch ends by writing its metrics line, then
//! `last.safetensors` (the commit point), then `best.safetensors`. These tests rebuild the
//! folder a kill leaves at each point of that sequence (from the files of a real run after
//! one and after two epochs) and check that a resume ends with a `best` that holds the epoch
//! `last` records as the best, the earlier metrics lines byte for byte, no temporary files,
//! and the usual file mode. A run whose loss turns NaN stops with an error naming the epoch
//! and keeps its last good checkpoint.

use candle_core::Tensor;
use std::collections::HashMap;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use trainer::checkpoint;
use trainer::pspnet::{Config, Encoder};
use trainer::train::{self, train, TrainError, TrainParams};

fn tiny_params(epochs: usize, val_fraction: f64) -> TrainParams {
    TrainParams {
        epochs,
        batch: 4,
        model: Config {
            encoder: Encoder::Resnet18,
            psp_channels: 32,
            dropout: 0.2,
        },
        data: trainer::data::DataParams {
            width: 64,
            height: 32,
            val_fraction,
            workers: 1,
            ..Default::default()
        },
        overlays: 1,
        warmup_epochs: 0.5,
        ..Default::default()
    }
}

/// The files of a run folder that the commit sequence writes.
#[derive(Clone)]
struct Snapshot {
    metrics: Vec<u8>,
    last: Vec<u8>,
    best: Vec<u8>,
}

impl Snapshot {
    fn take(run: &Path) -> Self {
        let read = |f: &str| std::fs::read(run.join(f)).unwrap();
        Self {
            metrics: read(train::METRICS),
            last: read(train::LAST),
            best: read(train::BEST),
        }
    }
}

fn tensors(path: &Path) -> HashMap<String, Tensor> {
    checkpoint::load(path).unwrap().0
}

fn max_diff(a: &HashMap<String, Tensor>, b: &HashMap<String, Tensor>) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .map(|(k, va)| {
            (va - &b[k])
                .unwrap()
                .abs()
                .unwrap()
                .flatten_all()
                .unwrap()
                .max(0)
                .unwrap()
                .to_scalar::<f32>()
                .unwrap()
        })
        .fold(0f32, f32::max)
}

fn mode(p: &Path) -> u32 {
    std::fs::metadata(p).unwrap().permissions().mode() & 0o777
}

/// What a kill leaves: the metrics log, last and best, and temporary files (name, bytes).
struct Killed {
    what: &'static str,
    metrics: Vec<u8>,
    last: Vec<u8>,
    best: Vec<u8>,
    temps: Vec<(&'static str, Vec<u8>)>,
    /// Epochs the folder's commit point holds.
    committed: usize,
}

/// The folders a kill leaves during the commit of the second epoch, `s1` and `s2` being the
/// files after the first and after the second.
fn kill_points(s1: &Snapshot, s2: &Snapshot) -> Vec<Killed> {
    let line2 = &s2.metrics[s1.metrics.len()..];
    let half = |b: &[u8]| b[..b.len() / 2].to_vec();
    let torn = [s1.metrics.clone(), half(line2)].concat();
    let k = |what, metrics: &Vec<u8>, last: &Vec<u8>, best: &Vec<u8>, temps, committed| Killed {
        what,
        metrics: metrics.clone(),
        last: last.clone(),
        best: best.clone(),
        temps,
        committed,
    };
    vec![
        k("in the metrics line", &torn, &s1.last, &s1.best, vec![], 1),
        k(
            "after the metrics line",
            &s2.metrics,
            &s1.last,
            &s1.best,
            vec![],
            1,
        ),
        k(
            "while writing last",
            &s2.metrics,
            &s1.last,
            &s1.best,
            vec![("last.safetensors.tmp", half(&s2.last))],
            1,
        ),
        k(
            "between last and best",
            &s2.metrics,
            &s2.last,
            &s1.best,
            vec![],
            2,
        ),
        k(
            "while writing best",
            &s2.metrics,
            &s2.last,
            &s1.best,
            vec![
                ("best.safetensors.tmp", half(&s2.best)),
                // safetensors' own temporary file, which earlier versions left behind.
                (".tmpQx81Zp", half(&s2.best)),
            ],
            2,
        ),
    ]
}

fn write_state(dir: &Path, config: &[u8], k: &Killed) {
    std::fs::create_dir_all(dir.join("overlays")).unwrap();
    std::fs::write(dir.join("config.toml"), config).unwrap();
    std::fs::write(dir.join(train::METRICS), &k.metrics).unwrap();
    std::fs::write(dir.join(train::LAST), &k.last).unwrap();
    std::fs::write(dir.join(train::BEST), &k.best).unwrap();
    for (name, bytes) in &k.temps {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

fn temporaries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_str().unwrap();
            n.ends_with(".tmp") || n.starts_with(".tmp")
        })
        .collect()
}

#[test]
fn a_kill_at_any_point_of_the_commit_resumes_to_a_consistent_best_and_log() {
    // Without validation frames every epoch is the best, so both files are written at every
    // epoch and every point between the writes matters.
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 6, 5).unwrap();
    let a = dir.path().join("a");
    train(&data, &a, &tiny_params(1, 0.0), false, &mut |_| {}).unwrap();
    let s1 = Snapshot::take(&a);
    train(&data, &a, &tiny_params(2, 0.0), true, &mut |_| {}).unwrap();
    let s2 = Snapshot::take(&a);
    let config = std::fs::read(a.join("config.toml")).unwrap();
    let plain = dir.path().join("plain");
    std::fs::write(&plain, b"x").unwrap();
    let ta = tensors(&a.join(train::LAST));

    for (i, k) in kill_points(&s1, &s2).iter().enumerate() {
        let run = dir.path().join(format!("k{i}"));
        write_state(&run, &config, k);
        // Finished is what last records, whatever the number of metrics lines.
        let meta = train::recover(&run).unwrap().unwrap();
        assert_eq!(meta.epochs_done, k.committed, "{}", k.what);
        train(&data, &run, &tiny_params(2, 0.0), true, &mut |_| {}).unwrap();

        let (tl, ml) = checkpoint::load(&run.join(train::LAST)).unwrap();
        let (tb, mb) = checkpoint::load(&run.join(train::BEST)).unwrap();
        assert_eq!(ml.epochs_done, 2, "{}", k.what);
        assert_eq!(ml.best_epoch, Some(1), "{}", k.what);
        assert_eq!(mb.epochs_done, ml.best_epoch.unwrap() + 1, "{}", k.what);
        assert_eq!(max_diff(&tl, &tb), 0.0, "{}: best is not last", k.what);
        let worst = max_diff(&tl, &ta);
        assert!(worst < 1e-5, "{}: weights differ by {worst}", k.what);

        let m = std::fs::read(run.join(train::METRICS)).unwrap();
        assert_eq!(String::from_utf8_lossy(&m).lines().count(), 2, "{}", k.what);
        assert_eq!(&m[..s1.metrics.len()], &s1.metrics[..], "{}", k.what);
        if k.committed == 2 {
            assert_eq!(m, s2.metrics, "{}: the log was rewritten", k.what);
        }
        assert!(
            temporaries(&run).is_empty(),
            "{}: {:?}",
            k.what,
            temporaries(&run)
        );
        for f in [train::LAST, train::BEST] {
            assert_eq!(mode(&run.join(f)), mode(&plain), "{}: {f}", k.what);
        }
    }
}

#[test]
fn resume_keeps_earlier_metrics_lines_byte_for_byte() {
    // With validation: the lines carry the scores, whose re-serialisation used to move them
    // by an ulp. A kill after epoch 2's line and before its checkpoint: the resume drops that
    // line and keeps epoch 1's as written.
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 8, 3).unwrap();
    let a = dir.path().join("a");
    train(&data, &a, &tiny_params(1, 0.25), false, &mut |_| {}).unwrap();
    let s1 = Snapshot::take(&a);
    train(&data, &a, &tiny_params(2, 0.25), true, &mut |_| {}).unwrap();
    let s2 = Snapshot::take(&a);
    assert!(String::from_utf8_lossy(&s1.metrics).contains("iou_mean"));
    // Back to epoch 1's checkpoints with epoch 2's line logged. Epoch 1's line spelled as
    // serde_json would not write it (a space after a colon): parsing and writing it again
    // would change it, keeping it must not.
    let line1 =
        String::from_utf8(s1.metrics.clone())
            .unwrap()
            .replacen("\"epoch\":0,", "\"epoch\": 0,", 1);
    assert_ne!(line1.as_bytes(), &s1.metrics[..]);
    let line2 = &s2.metrics[s1.metrics.len()..];
    std::fs::write(a.join(train::LAST), &s1.last).unwrap();
    std::fs::write(a.join(train::BEST), &s1.best).unwrap();
    std::fs::write(a.join(train::METRICS), [line1.as_bytes(), line2].concat()).unwrap();
    train(&data, &a, &tiny_params(3, 0.25), true, &mut |_| {}).unwrap();
    let m = std::fs::read(a.join(train::METRICS)).unwrap();
    assert_eq!(&m[..line1.len()], line1.as_bytes());
    assert_eq!(String::from_utf8_lossy(&m).lines().count(), 3);
    // last records which epoch is the best, and best holds it.
    let ml = checkpoint::read_meta(&a.join(train::LAST)).unwrap();
    let mb = checkpoint::read_meta(&a.join(train::BEST)).unwrap();
    assert_eq!(Some(mb.epochs_done), ml.best_epoch.map(|b| b + 1));
    assert_eq!(mb.best_iou, ml.best_iou);
}

#[test]
fn a_best_that_cannot_be_recovered_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 6, 5).unwrap();
    let a = dir.path().join("a");
    train(&data, &a, &tiny_params(2, 0.0), false, &mut |_| {}).unwrap();
    // last records epoch 1 as the best while best holds epoch 2: last (epoch 2) cannot stand
    // in for it.
    let last = a.join(train::LAST);
    let (t, mut meta) = checkpoint::load(&last).unwrap();
    meta.best_epoch = Some(0);
    let vm = candle_nn::VarMap::new();
    {
        let mut d = vm.data().lock().unwrap();
        for (k, v) in t {
            d.insert(k, candle_core::Var::from_tensor(&v).unwrap());
        }
    }
    checkpoint::save(&last, &vm, &HashMap::new(), &meta).unwrap();
    let e = train::recover(&a).unwrap_err().to_string();
    assert!(
        e.contains("best.safetensors")
            && e.contains("epoch 2")
            && e.contains("cannot be recovered"),
        "{e}"
    );
}

#[test]
fn a_diverging_run_stops_at_the_first_nan_and_keeps_the_last_good_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 6, 5).unwrap();
    let run = dir.path().join("run");
    train(&data, &run, &tiny_params(1, 0.2), false, &mut |_| {}).unwrap();
    let s1 = Snapshot::take(&run);
    // A learning rate of 1e30 sends the weights to 1e30 in one step: the next forward
    // pass overflows.
    let mut p = tiny_params(3, 0.2);
    p.adam.lr = 1e30;
    let e = train(&data, &run, &p, true, &mut |_| {}).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, TrainError::NonFinite { epoch: 2, .. }), "{msg}");
    assert!(
        msg.contains("training stopped") && msg.contains("holds epoch 1"),
        "{msg}"
    );
    let s = Snapshot::take(&run);
    assert!(
        s.last == s1.last && s.best == s1.best,
        "checkpoints changed"
    );
    assert_eq!(s.metrics, s1.metrics);
    // From the start: no checkpoint at all.
    let fresh = dir.path().join("fresh");
    let mut p = tiny_params(2, 0.2);
    p.adam.lr = 1e30;
    let msg = train(&data, &fresh, &p, false, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("epoch 1") && msg.contains("no checkpoint was written"),
        "{msg}"
    );
    assert!(!fresh.join(train::LAST).exists() && !fresh.join(train::BEST).exists());
    // A positive weight beyond f32 makes the first loss NaN (0 * inf on background pixels):
    // the step check stops it there.
    let mut p = tiny_params(2, 0.2);
    p.loss.pos_weight = 1e39;
    let msg = train(&data, &dir.path().join("w"), &p, false, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with("epoch 1, step 1: the training loss is NaN"),
        "{msg}"
    );
}

#[test]
fn a_best_left_as_a_temporary_file_by_an_older_version_is_recovered() {
    // Older versions wrote last, then best.safetensors.tmp, renamed to best; their files
    // record no best epoch. A kill before the rename: best is an epoch behind, the
    // temporary file holds last's epoch.
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 6, 5).unwrap();
    let a = dir.path().join("a");
    train(&data, &a, &tiny_params(1, 0.0), false, &mut |_| {}).unwrap();
    let s1 = Snapshot::take(&a);
    train(&data, &a, &tiny_params(2, 0.0), true, &mut |_| {}).unwrap();
    let older = |path: &Path| {
        let (t, mut meta) = checkpoint::load(path).unwrap();
        meta.best_epoch = None;
        let vm = candle_nn::VarMap::new();
        {
            let mut d = vm.data().lock().unwrap();
            for (k, v) in t {
                d.insert(k, candle_core::Var::from_tensor(&v).unwrap());
            }
        }
        checkpoint::save(path, &vm, &HashMap::new(), &meta).unwrap();
    };
    older(&a.join(train::LAST));
    std::fs::write(a.join(train::BEST), &s1.best).unwrap();
    older(&a.join(train::BEST));
    std::fs::copy(a.join(train::LAST), a.join("best.safetensors.tmp")).unwrap();
    assert_eq!(
        checkpoint::read_meta(&a.join(train::BEST))
            .unwrap()
            .epochs_done,
        1
    );
    train::recover(&a).unwrap();
    assert!(
        std::fs::read(a.join(train::BEST)).unwrap() == std::fs::read(a.join(train::LAST)).unwrap(),
        "best was not recovered"
    );
    assert!(temporaries(&a).is_empty());
    // Without the temporary file, an older best is taken as it is.
    let kept = std::fs::read(a.join(train::BEST)).unwrap();
    std::fs::write(a.join(train::BEST), &s1.best).unwrap();
    train::recover(&a).unwrap();
    assert!(std::fs::read(a.join(train::BEST)).unwrap() == s1.best);
    assert!(kept != s1.best);
}
