//! The command line's conventions (issue 15): `config print` for every stage reads back
//! through `--config` / `--scene`, closed sets of values are clap value enums, `--help` shows
//! the defaults, every usage error exits 2, a refused `--encoder-weights` file exits 2 naming
//! the tensor, and `label --out-layout semantickitti` writes the evaluator's layout.

use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
        .args(args)
        .output()
        .expect("run roadlabel")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "failed: {}", stderr(o));
    stdout(o)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn config_print_label_reads_back_through_config() {
    let dir = tempfile::tempdir().unwrap();
    for sensor in ["hdl-64e", "vlp-16"] {
        let printed = ok(&run(&["config", "print", "label", "--sensor", sensor]));
        assert_eq!(
            printed,
            ok(&run(&["label", "--print-config", "--sensor", sensor])),
            "{sensor}: config print differs from label --print-config"
        );
        let f = dir.path().join(format!("{sensor}.toml"));
        std::fs::write(&f, &printed).unwrap();
        let back = ok(&run(&[
            "label",
            "--print-config",
            "--sensor",
            sensor,
            "--config",
            s(&f),
        ]));
        assert_eq!(back, printed, "{sensor}: the file does not read back");
    }
    // The presets differ, so --sensor is not ignored.
    assert_ne!(
        ok(&run(&["config", "print", "label"])),
        ok(&run(&["config", "print", "label", "--sensor", "vlp-16"]))
    );
}

#[test]
fn config_print_project_and_train_read_back_to_the_defaults() {
    let printed = ok(&run(&["config", "print", "project"]));
    let back = projector::ProjectParams::from_toml_str(&printed).unwrap();
    assert_eq!(back, projector::ProjectParams::default());
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("train.toml");
    std::fs::write(&f, ok(&run(&["config", "print", "train"]))).unwrap();
    let back = trainer::train::TrainParams::from_toml_file(&f).unwrap();
    assert_eq!(back, trainer::train::TrainParams::default());
    // --sensor means nothing to them: a usage error.
    let o = run(&["config", "print", "train", "--sensor", "vlp-16"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn config_print_simulate_reads_back_through_scene() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("scene.toml");
    std::fs::write(
        &f,
        ok(&run(&["config", "print", "simulate", "--sensor", "vlp-16"])),
    )
    .unwrap();
    let back = simulate::SceneParams::from_toml_file(&f).unwrap();
    let mut want = simulate::SceneParams::default();
    want.lidar.sensor = "vlp-16".into();
    assert_eq!(back, want);
    // The simulator runs from it (one small frame).
    let out = dir.path().join("sim");
    let text = ok(&run(&[
        "simulate",
        "--out",
        s(&out),
        "--scene",
        s(&f),
        "--frames",
        "1",
        "--image",
        "96x32",
    ]));
    assert!(text.contains("vlp-16"), "{text}");
}

#[test]
fn train_help_shows_every_default_and_the_value_sets() {
    // `-h`: one line per flag, the value sets as `[possible values: ...]` (`--help` lists them
    // one per line with their descriptions).
    let help = ok(&run(&["train", "-h"]));
    let d = trainer::train::TrainParams::default();
    for want in [
        format!("[default: {}", d.epochs),
        format!("[default: {}", d.batch),
        format!("[default: {}x{}", d.data.width, d.data.height),
        format!("[default: {}", d.model.encoder.name()),
        format!("[default: {}", d.adam.lr),
        format!("[default: {}", d.ema_decay),
        format!("[default: {}", d.device),
        "[default: top-half".to_string(),
        "[default: per-image".to_string(),
        "[possible values: resnet18, resnet34, resnet50]".to_string(),
        "[possible values: top-half, above-horizon, none]".to_string(),
        "[possible values: per-image, pooled]".to_string(),
    ] {
        assert!(help.contains(&want), "train -h lacks {want:?}:\n{help}");
    }
    let long = ok(&run(&["train", "--help"]));
    assert!(long.contains(&format!("[default: {}", d.epochs)) && long.contains("- resnet18"));
    let help = ok(&run(&["label", "-h"]));
    assert!(
        help.contains("[default: hdl-64e]") && help.contains("possible values: hdl-64e, vlp-16")
    );
    assert!(help.contains("[default: roadlabel]") && help.contains("semantickitti"));
}

#[test]
fn project_and_demo_show_their_defaults() {
    // project's override flags name the params' defaults (ProjectParams::default()).
    let help = ok(&run(&["project", "-h"]));
    let d = projector::ProjectParams::default();
    for want in [
        format!("default {})", d.occlusion_radius_px),
        format!("default {})", d.occlusion_depth_ratio),
        format!("default {})", d.dilate_radius_px),
    ] {
        assert!(help.contains(&want), "project -h lacks {want:?}:\n{help}");
    }
    // demo --print-config: the effective config as TOML, --quick applied.
    let text = ok(&run(&["demo", "--quick", "--print-config"]));
    let cfg: toml::Table = toml::from_str(&text).unwrap();
    assert_eq!(cfg["train_frames"].as_integer(), Some(16), "{text}");
    assert_eq!(cfg["sensor"].as_str(), Some("hdl-64e"), "{text}");
    let full = ok(&run(&["demo", "--print-config"]));
    assert!(full.contains("train_frames = 48"), "{full}");
}

#[test]
fn every_bad_flag_value_and_flag_combination_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = s(dir.path());
    let bad_demo = dir.path().join("demo.toml");
    std::fs::write(&bad_demo, "epochz = 1\n").unwrap();
    let zero_demo = dir.path().join("demo0.toml");
    std::fs::write(&zero_demo, "epochs = 0\n").unwrap();
    let cases: [&[&str]; 14] = [
        &[
            "train",
            "--data",
            d,
            "--out",
            d,
            "--negatives",
            "everywhere",
        ],
        &["train", "--data", d, "--out", d, "--weighting", "mean"],
        &["train", "--data", d, "--out", d, "--encoder", "resnet101"],
        &["train", "--data", d],
        &["train", "--data", d, "--out", "a", "--resume", "b"],
        &["label", d, "--out", d, "--out-layout", "kitti"],
        &["label", d, "--out", d, "--sequence", "08"],
        &["simulate", "--out", d, "--sensor", "velodyne"],
        &["simulate", "--out", d, "--frames", "0"],
        &["simulate", "--out", d, "--tilt-deg", "50"],
        &["demo", "--config", s(&bad_demo), "--out", d],
        &["demo", "--config", s(&zero_demo), "--out", d],
        &["config", "print", "tune"],
        &[
            "tune", "--scans", d, "--labels", d, "--out", d, "--sensor", "x",
        ],
    ];
    for args in cases {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("error"), "{args:?}: {}", stderr(&o));
    }
    // A params value out of range from the command line: the library's check, exit 2.
    let data = dir.path().join("data");
    trainer::synthetic::write_dataset(&data, 2, 1).unwrap();
    let o = run(&["train", "--data", s(&data), "--out", d, "--mix-2d", "1.5"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("mix_2d"), "{}", stderr(&o));
}

/// A dataset and a tiny training config for the weights tests.
fn tiny_run(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let data = dir.join("data");
    trainer::synthetic::write_dataset(&data, 4, 2).unwrap();
    let cfg = dir.join("train.toml");
    std::fs::write(
        &cfg,
        "epochs = 1\nbatch = 2\noverlays = 0\n[model]\nencoder = \"resnet18\"\npsp_channels = 16\n\
         [data]\nwidth = 64\nheight = 32\nworkers = 1\n",
    )
    .unwrap();
    (data, cfg)
}

/// The network's encoder tensors with torchvision names (the network's names are smp's:
/// `encoder.` + torchvision's), from a model built like the one `train` builds.
fn encoder_tensors(skip: usize) -> std::collections::HashMap<String, candle_core::Tensor> {
    use candle_core::{DType, Device};
    let vm = candle_nn::VarMap::new();
    let cfg = trainer::pspnet::Config {
        encoder: trainer::pspnet::Encoder::Resnet18,
        psp_channels: 16,
        dropout: 0.0,
    };
    let vb = candle_nn::VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
    trainer::pspnet::PspNet::new(vb, &cfg, 0).unwrap();
    let data = vm.data().lock().unwrap();
    let mut names: Vec<&String> = data.keys().filter(|k| k.starts_with("encoder.")).collect();
    names.sort();
    names
        .into_iter()
        .skip(skip)
        .map(|k| {
            let t = data[k].as_tensor().ones_like().unwrap();
            (k.trim_start_matches("encoder.").to_string(), t)
        })
        .collect()
}

#[test]
fn encoder_weights_load_whole_or_exit_2_naming_the_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let (data, cfg) = tiny_run(dir.path());
    // Incomplete: the first name (sorted) left out.
    let partial = dir.path().join("partial.safetensors");
    candle_core::safetensors::save(&encoder_tensors(1), &partial).unwrap();
    let o = run(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&dir.path().join("r1")),
        "--config",
        s(&cfg),
        "--encoder-weights",
        s(&partial),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("partial.safetensors")
            && e.contains("49 of the encoder's 50 tensors match")
            && e.contains("1 missing, the first `bn1.bias`"),
        "{e}"
    );
    // Whole: trains, saying how many loaded.
    let whole = dir.path().join("whole.safetensors");
    candle_core::safetensors::save(&encoder_tensors(0), &whole).unwrap();
    let o = run(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&dir.path().join("r2")),
        "--config",
        s(&cfg),
        "--encoder-weights",
        s(&whole),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("encoder weights: 50 of the encoder's 50 tensors loaded from"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn label_out_layout_semantickitti_writes_the_evaluators_predictions() {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seq/velodyne/000000.bin");
    let dir = tempfile::tempdir().unwrap();
    let velodyne = dir.path().join("dataset/sequences/08/velodyne");
    std::fs::create_dir_all(&velodyne).unwrap();
    std::fs::copy(&fixture, velodyne.join("000000.bin")).unwrap();
    std::fs::copy(&fixture, velodyne.join("000001.bin")).unwrap();
    let out = dir.path().join("out");
    let seq = dir.path().join("dataset/sequences/08");
    let text = ok(&run(&[
        "label",
        s(&seq),
        "--out",
        s(&out),
        "--out-layout",
        "semantickitti",
    ]));
    assert!(text.contains("2 prediction files in"), "{text}");
    // evaluate_semantics.py reads DIR/sequences/08/predictions/<frame>.label.
    for f in ["000000", "000001"] {
        let p = out.join(format!("sequences/08/predictions/{f}.label"));
        let l = out.join(format!("labels/{f}.label"));
        assert_eq!(
            std::fs::read(&p).unwrap(),
            std::fs::read(&l).unwrap(),
            "{f}"
        );
    }
    // Not under sequences/: --sequence names it; without, exit 2 before any work.
    let o = run(&[
        "label",
        s(&velodyne.join("000000.bin")),
        "--out",
        s(&dir.path().join("o2")),
        "--out-layout",
        "semantickitti",
        "--sequence",
        "21",
    ]);
    ok(&o);
    assert!(dir
        .path()
        .join("o2/sequences/21/predictions/000000.label")
        .is_file());
    let lone = dir.path().join("lone");
    std::fs::create_dir_all(&lone).unwrap();
    std::fs::copy(&fixture, lone.join("000000.bin")).unwrap();
    let o = run(&[
        "label",
        s(&lone),
        "--out",
        s(&dir.path().join("o3")),
        "--out-layout",
        "semantickitti",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--sequence"), "{}", stderr(&o));
    assert!(!dir.path().join("o3/labels").exists());
}
