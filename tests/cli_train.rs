//! Integration tests of `roadlabel train`, `predict` and `eval`: the real binary on a tiny
//! synthetic dataset (`trainer::synthetic`, 64x32 images) in temp dirs. The central one kills a
//! training run with SIGKILL in the middle and checks that `--resume` ends with the same weights
//! as an uninterrupted run of the same seed.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run roadlabel")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A tiny architecture so that a run takes seconds on two cores.
const CONFIG: &str = r#"
epochs = 4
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

fn lines(p: &Path) -> usize {
    std::fs::read_to_string(p)
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

fn max_diff(a: &Path, b: &Path) -> f32 {
    let (ta, _) = trainer::checkpoint::load(a).unwrap();
    let (tb, _) = trainer::checkpoint::load(b).unwrap();
    assert_eq!(ta.len(), tb.len());
    let mut worst = 0f32;
    for (k, va) in &ta {
        let d = (va - &tb[k])
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap();
        worst = worst.max(d.to_scalar::<f32>().unwrap());
    }
    worst
}

fn mode(p: &Path) -> u32 {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).unwrap().permissions().mode() & 0o777
}

fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[1..4], b"PNG", "{}", p.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn sigkill_mid_run_then_resume_matches_uninterrupted() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 12, 9).unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let d = data.to_str().unwrap();
    let c = cfg.to_str().unwrap();

    let a = dir.path().join("a");
    let o = run(&[
        "train",
        "--data",
        d,
        "--out",
        a.to_str().unwrap(),
        "--config",
        c,
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("4 epochs run, best val IoU"),
        "{}",
        text(&o.stdout)
    );
    for f in [
        "config.toml",
        "metrics.jsonl",
        "curves.svg",
        "last.safetensors",
        "best.safetensors",
    ] {
        assert!(a.join(f).exists(), "{f}");
    }
    assert_eq!(lines(&a.join("metrics.jsonl")), 4);

    // Same run, killed with SIGKILL as soon as its first epoch is logged.
    let b = dir.path().join("b");
    let mut child = bin()
        .args([
            "train",
            "--data",
            d,
            "--out",
            b.to_str().unwrap(),
            "--config",
            c,
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while lines(&b.join("metrics.jsonl")) < 1 || !b.join("last.safetensors").exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "run ended before it could be killed"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "first epoch never finished"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let logged = lines(&b.join("metrics.jsonl"));
    assert!(
        (1..4).contains(&logged),
        "killed after {logged} epochs: not mid-run"
    );
    // The lines of the epochs the checkpoint holds, which the resume keeps byte for byte.
    let committed = trainer::checkpoint::read_meta(&b.join("last.safetensors"))
        .unwrap()
        .epochs_done;
    let before = std::fs::read_to_string(b.join("metrics.jsonl")).unwrap();
    let prefix: String = before
        .split_inclusive('\n')
        .take(committed)
        .collect::<Vec<_>>()
        .concat();

    let o = run(&["train", "--data", d, "--resume", b.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("resuming"), "{}", text(&o.stderr));
    assert_eq!(lines(&b.join("metrics.jsonl")), 4);
    let after = std::fs::read_to_string(b.join("metrics.jsonl")).unwrap();
    assert!(after.starts_with(&prefix), "earlier lines rewritten");
    let worst = max_diff(&a.join("last.safetensors"), &b.join("last.safetensors"));
    assert!(worst < 1e-5, "resumed weights differ by {worst}");
    // best holds the epoch last records as the best; both files have the usual mode.
    for r in [&a, &b] {
        let last = trainer::checkpoint::read_meta(&r.join("last.safetensors")).unwrap();
        let best = trainer::checkpoint::read_meta(&r.join("best.safetensors")).unwrap();
        assert_eq!(last.best_epoch.map(|e| e + 1), Some(best.epochs_done));
        assert_eq!(best.best_iou, last.best_iou);
        assert_eq!(
            mode(&r.join("last.safetensors")),
            mode(&r.join("config.toml"))
        );
        assert_eq!(
            mode(&r.join("best.safetensors")),
            mode(&r.join("config.toml"))
        );
    }

    // eval: per-image-mean and pooled IoU, P, R; JSON written.
    let js = dir.path().join("scores.json");
    let model = a.join("best.safetensors");
    let o = run(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--data",
        d,
        "--json",
        js.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    for k in ["IoU (mean)", "IoU (pooled)", "precision", "recall"] {
        assert!(out.contains(k), "{out}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&js).unwrap()).unwrap();
    assert_eq!(v["scores"]["images"], 12);
    let iou = v["scores"]["iou_mean"].as_f64().unwrap();
    assert!(iou > 0.6, "eval IoU {iou}");

    // predict: probability, binary mask and overlay per image, at the image's size.
    let pred = dir.path().join("pred");
    let imgs = data.join("images");
    let o = run(&[
        "predict",
        "--model",
        model.to_str().unwrap(),
        "--images",
        imgs.to_str().unwrap(),
        "--out",
        pred.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for sub in ["prob", "mask", "overlay"] {
        assert_eq!(
            std::fs::read_dir(pred.join(sub)).unwrap().count(),
            12,
            "{sub}"
        );
        assert_eq!(
            png_size(&pred.join(sub).join("000000_image_2.png")),
            (64, 32)
        );
    }
}

#[test]
fn bad_train_arguments_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 2, 1).unwrap();
    let d = data.to_str().unwrap();
    let out = dir.path().join("r");
    let o = out.to_str().unwrap();
    let train = |extra: &[&'static str]| -> Vec<&str> {
        let mut a = vec!["train", "--data", d, "--out", o];
        a.extend_from_slice(extra);
        a
    };
    // (arguments, what the error must name, exit status: 2 for usage errors, 1 otherwise).
    let cases: Vec<(Vec<&str>, &str, i32)> = vec![
        (vec!["train", "--data", d], "--out RUN", 2),
        (train(&["--size", "63x32"]), "multiples of 32", 2),
        (
            train(&["--encoder", "resnet101"]),
            "resnet18, resnet34, resnet50",
            2,
        ),
        (train(&["--ema-decay", "1.5"]), "ema_decay", 2),
        (
            vec!["train", "--data", "/nonexistent/ds", "--out", o],
            "/nonexistent/ds/images",
            1,
        ),
        (
            vec!["eval", "--model", "/nonexistent/m.safetensors", "--data", d],
            "/nonexistent/m.safetensors",
            1,
        ),
    ];
    for (args, want, code) in cases {
        let r = run(&args);
        let e = text(&r.stderr);
        assert_eq!(r.status.code(), Some(code), "{args:?}: {e}");
        assert!(e.contains(want), "{args:?}: {e}");
    }
}

/// A copy of the checkpoint `from` at `to` with a NaN as the first value of the first
/// float32 network tensor (by name); returns that tensor's name.
fn with_a_nan(from: &Path, to: &Path) -> String {
    let mut b = std::fs::read(from).unwrap();
    let n = u64::from_le_bytes(b[..8].try_into().unwrap()) as usize;
    let header: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&b[8..8 + n]).unwrap();
    let mut names: Vec<&String> = header
        .keys()
        .filter(|k| *k != "__metadata__" && !k.starts_with("adam.") && header[*k]["dtype"] == "F32")
        .collect();
    names.sort();
    let name = names[0].clone();
    let at = 8 + n + header[&name]["data_offsets"][0].as_u64().unwrap() as usize;
    b[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(to, b).unwrap();
    name
}

#[test]
fn non_finite_weights_and_losses_fail_with_status_1() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 6, 4).unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let (d, c) = (data.to_str().unwrap(), cfg.to_str().unwrap());
    let r = dir.path().join("r");
    let o = run(&[
        "train",
        "--data",
        d,
        "--out",
        r.to_str().unwrap(),
        "--config",
        c,
        "--epochs",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));

    // eval and predict refuse a checkpoint with a NaN, naming the file and the tensor.
    let bad = dir.path().join("bad.safetensors");
    let tensor = with_a_nan(&r.join("last.safetensors"), &bad);
    let imgs = data.join("images");
    let pred = dir.path().join("pred");
    for args in [
        vec!["eval", "--model", bad.to_str().unwrap(), "--data", d],
        vec![
            "predict",
            "--model",
            bad.to_str().unwrap(),
            "--images",
            imgs.to_str().unwrap(),
            "--out",
            pred.to_str().unwrap(),
        ],
    ] {
        let o = run(&args);
        let e = text(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(
            e.contains("bad.safetensors") && e.contains(&tensor) && e.contains("non-finite"),
            "{args:?}: {e}"
        );
    }
    assert!(!pred.join("mask").exists(), "predict wrote masks");

    // A run whose loss turns NaN stops with status 1, naming the epoch and step.
    let nan = dir.path().join("nan");
    let o = run(&[
        "train",
        "--data",
        d,
        "--out",
        nan.to_str().unwrap(),
        "--config",
        c,
        "--lr",
        "1e30",
    ]);
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("epoch 1, step") && e.contains("training stopped"),
        "{e}"
    );
    assert!(!nan.join("last.safetensors").exists());
}

#[test]
fn one_command_starts_or_continues_a_run() {
    // `train --out R` continues R when it holds a checkpoint of the same params; `--resume R`
    // on a run killed before its first checkpoint starts it from its config.toml.
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 6, 4).unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let (d, c) = (data.to_str().unwrap(), cfg.to_str().unwrap());
    let r = dir.path().join("r");
    let rs = r.to_str().unwrap();
    let train = |extra: &[&str]| {
        let mut a = vec!["train", "--data", d, "--out", rs, "--config", c];
        a.extend_from_slice(extra);
        run(&a)
    };
    let o = train(&["--epochs", "1"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = train(&["--epochs", "2"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("continuing it"),
        "{}",
        text(&o.stderr)
    );
    assert_eq!(lines(&r.join("metrics.jsonl")), 2);
    // Other params into the same folder: refused, naming --resume.
    let o = train(&["--epochs", "3", "--lr", "0.5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--resume"), "{}", text(&o.stderr));
    // A run folder with its config and no checkpoint yet.
    let r2 = dir.path().join("r2");
    std::fs::create_dir_all(&r2).unwrap();
    std::fs::copy(r.join("config.toml"), r2.join("config.toml")).unwrap();
    let o = run(&[
        "train",
        "--data",
        d,
        "--resume",
        r2.to_str().unwrap(),
        "--epochs",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("no checkpoint yet"));
    assert!(r2.join("last.safetensors").is_file());
}
