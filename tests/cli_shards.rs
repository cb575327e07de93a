//! `--drives`, `--shard K/N`, `roadlabel merge` and `roadlabel plan` through the real binary on
//! three small simulated drives (VLP-16, 64x24 images): the union of N shards equals one
//! process over the whole work list, byte for byte (timings excepted); merge names the shards
//! to rerun; a rerun redoes only unfinished frames; the job files have what their engines need.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn roadlabel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadlabel"))
        .args(args)
        .output()
        .expect("run roadlabel")
}

fn ok(args: &[&str]) -> String {
    let o = roadlabel(args);
    assert!(
        o.status.success(),
        "{args:?}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Three drives of 3, 4 and 2 frames (shards then cross drive boundaries) and their list.
fn fleet(dir: &Path) -> PathBuf {
    let mut list = String::new();
    for (i, frames) in [3, 4, 2].iter().enumerate() {
        let out = dir.join(format!("fleet/d{i}"));
        let seed = (11 + i).to_string();
        let f = frames.to_string();
        ok(&[
            "simulate",
            "--out",
            s(&out),
            "--frames",
            &f,
            "--sensor",
            "vlp-16",
            "--image",
            "64x24",
            "--seed",
            &seed,
        ]);
        list += &format!("fleet/d{i}/sequences/00\n");
    }
    let path = dir.join("drives.txt");
    std::fs::write(&path, list).unwrap();
    path
}

/// Every file under `root` (but `shards/` and the lock file), by relative path, with timings taken out: the
/// `ms_*` fields of the stats files and the wall time and median of `summary.json`.
fn tree(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().display().to_string();
            if p.is_dir() {
                if rel != "shards" {
                    stack.push(p);
                }
                continue;
            }
            if rel.ends_with(durable::lock::LOCK_FILE) {
                // The lock file holds the id of the last whole run.
                continue;
            }
            let bytes = std::fs::read(&p).unwrap();
            let bytes = if rel.contains("stats/") || rel.ends_with("summary.json") {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                untime(&mut v);
                serde_json::to_vec(&v).unwrap()
            } else {
                bytes
            };
            out.insert(rel, bytes);
        }
    }
    out
}

fn untime(v: &mut serde_json::Value) {
    if let Some(m) = v.as_object_mut() {
        m.retain(|k, _| !k.starts_with("ms_") && k != "wall_s" && k != "median_ms_per_scan");
        m.values_mut().for_each(untime);
    }
}

fn same_trees(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{} vs {}",
        a.display(),
        b.display()
    );
    for (k, v) in &ta {
        assert!(
            v == &tb[k],
            "{k} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    assert!(ta
        .keys()
        .any(|k| k.ends_with(".label") || k.ends_with("manifest.json")));
}

#[test]
fn the_union_of_n_shards_is_the_single_run_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let list = fleet(dir.path());
    let l = s(&list);
    let single = dir.path().join("single");
    ok(&[
        "label",
        "--drives",
        l,
        "--out",
        s(&single.join("labels")),
        "--sensor",
        "vlp-16",
    ]);
    ok(&[
        "project",
        "--drives",
        l,
        "--labels",
        s(&single.join("labels")),
        "--out",
        s(&single.join("ds")),
        "--val-every",
        "2",
    ]);
    // 9 frames; with --val-every 2 each drive has val frames, and a frame's split follows its
    // index in its drive whatever shard projects it.
    for n in [1, 2, 3, 7] {
        let run = dir.path().join(format!("n{n}"));
        let (labels, ds) = (run.join("labels"), run.join("ds"));
        for k in 0..n {
            let shard = format!("{k}/{n}");
            let o = ok(&[
                "label",
                "--drives",
                l,
                "--out",
                s(&labels),
                "--sensor",
                "vlp-16",
                "--shard",
                &shard,
            ]);
            assert!(o.contains(&format!("shard {shard}:")), "{o}");
        }
        // Before the merge, no shard wrote a folder-wide file.
        assert!(!labels.join("d0/sequences/00/summary.json").exists());
        assert!(!labels.join("d0/sequences/00/config.toml").exists());
        let o = ok(&["merge", s(&labels)]);
        assert!(
            o.contains(&format!(
                "merged {n} shards of `label`: 9 frames of 3 drives"
            )),
            "{o}"
        );
        for k in 0..n {
            let shard = format!("{k}/{n}");
            // From the single run's labels (shown identical above): the manifest names them.
            let from = single.join("labels");
            ok(&[
                "project",
                "--drives",
                l,
                "--labels",
                s(&from),
                "--out",
                s(&ds),
                "--shard",
                &shard,
                "--val-every",
                "2",
            ]);
        }
        assert!(!ds.join("d1/sequences/00/manifest.json").exists());
        ok(&["merge", s(&ds)]);
        same_trees(&single.join("labels"), &labels);
        same_trees(&single.join("ds"), &ds);
    }
}

#[test]
fn merge_names_the_shards_to_rerun_and_a_rerun_redoes_only_unfinished_frames() {
    let dir = tempfile::tempdir().unwrap();
    let list = fleet(dir.path());
    let l = s(&list);
    let out = dir.path().join("labels");
    let label = |shard: &str| {
        roadlabel(&[
            "label",
            "--drives",
            l,
            "--out",
            s(&out),
            "--sensor",
            "vlp-16",
            "--shard",
            shard,
        ])
    };
    // Shards of 3 over 9 frames: 0 = d0 0..3, 1 = d1 0..3, 2 = d1 3..4 + d2 0..2.
    assert!(label("0/3").status.success() && label("2/3").status.success());
    let o = roadlabel(&["merge", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("1 of 3 shards have not reported") && err.contains("--shard 1/3"),
        "{err}"
    );
    // Shard 1 with one unreadable scan (a size that is no multiple of 16 bytes): it reports
    // the failure, labels the rest, and merge writes the summary but names shard 1.
    let scan = dir.path().join("fleet/d1/sequences/00/velodyne/000001.bin");
    let good = std::fs::read(&scan).unwrap();
    std::fs::write(&scan, &good[..good.len() - 3]).unwrap();
    assert_eq!(label("1/3").status.code(), Some(1));
    let o = roadlabel(&["merge", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("1 frames failed") && err.contains("rerun --shard 1/3"),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("d1/sequences/00/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["frames_with_labels"], 3);
    assert!(
        summary["failed"][0]
            .as_str()
            .unwrap()
            .ends_with("000001.bin"),
        "{summary}"
    );
    // The scan mended, the rerun of shard 1 labels only that frame.
    std::fs::write(&scan, &good).unwrap();
    let o = label("1/3");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("shard 1/3: 1 frames done, 2 already done, 0 failed"),
        "{stdout}"
    );
    let o = ok(&["merge", s(&out)]);
    assert!(o.contains("merged 3 shards"), "{o}");
    // A stale set of another count is refused unless the count is named.
    assert!(label("0/2").status.success());
    let o = roadlabel(&["merge", s(&out)]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shards N"));
    ok(&["merge", s(&out), "--shards", "3"]);
}

#[test]
fn bad_shard_flags_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = s(dir.path());
    for args in [
        vec!["label", d, "--out", d, "--shard", "3/3"],
        vec!["label", d, "--drives", d, "--out", d],
        vec!["project", "--drive", d, "--out", d, "--shard", "1/0"],
        vec![
            "plan", "slurm", "--shards", "2", "--jobs", d, "--", "label", d, "--out", d, "--shard",
            "0/2",
        ],
        vec![
            "plan", "k8s", "--shards", "2", "--jobs", d, "--image", "i", "--claim", "c", "--",
            "train",
        ],
    ] {
        let o = roadlabel(&args);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn plan_slurm_writes_an_array_and_a_dependent_merge() {
    let dir = tempfile::tempdir().unwrap();
    let list = fleet(dir.path());
    let jobs = dir.path().join("jobs");
    let o = ok(&[
        "plan",
        "slurm",
        "--shards",
        "4",
        "--jobs",
        s(&jobs),
        "--cpus",
        "2",
        "--",
        "label",
        "--drives",
        s(&list),
        "--out",
        "out labels",
        "--sensor",
        "vlp-16",
    ]);
    assert!(
        o.contains("4 shards of `label` over 9 frames (up to 3 a shard)"),
        "{o}"
    );
    let array = std::fs::read_to_string(jobs.join("label.sbatch")).unwrap();
    for want in [
        "#SBATCH --array=0-3",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --mem=",
        "--threads 2 label",
        "'out labels'",
        "--shard \"$SLURM_ARRAY_TASK_ID/4\"",
    ] {
        assert!(array.contains(want), "{want} not in\n{array}");
    }
    let merge = std::fs::read_to_string(jobs.join("merge.sbatch")).unwrap();
    assert!(merge.contains("merge 'out labels' --shards 4"), "{merge}");
    let submit = std::fs::read_to_string(jobs.join("submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:$array"), "{submit}");
    for f in ["label.sbatch", "merge.sbatch", "submit.sh"] {
        let o = Command::new("sh")
            .arg("-n")
            .arg(jobs.join(f))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

/// The fields the Kubernetes batch/v1 Job schema requires (and what an Indexed Job needs):
/// apiVersion, kind, metadata.name, spec.template.spec.containers[] with name and image, a
/// restartPolicy of Never or OnFailure, completions with completionMode Indexed, every
/// volumeMount naming a volume.
#[test]
fn plan_k8s_writes_an_indexed_job_with_the_schema_required_fields() {
    let dir = tempfile::tempdir().unwrap();
    let list = fleet(dir.path());
    let jobs = dir.path().join("jobs");
    ok(&[
        "plan",
        "k8s",
        "--shards",
        "3",
        "--jobs",
        s(&jobs),
        "--image",
        "reg/roadlabel:1",
        "--claim",
        "fleet",
        "--",
        "project",
        "--drives",
        s(&list),
        "--out",
        "ds",
    ]);
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(jobs.join(f)).unwrap()).unwrap()
    };
    for (f, indexed) in [("job.json", true), ("merge-job.json", false)] {
        let j = read(f);
        assert_eq!(j["apiVersion"], "batch/v1", "{f}");
        assert_eq!(j["kind"], "Job");
        assert!(j["metadata"]["name"]
            .as_str()
            .is_some_and(|n| !n.is_empty()));
        let pod = &j["spec"]["template"]["spec"];
        assert!(["Never", "OnFailure"].contains(&pod["restartPolicy"].as_str().unwrap()));
        let volumes: Vec<&str> = pod["volumes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| {
                assert!(v["persistentVolumeClaim"]["claimName"] == "fleet");
                v["name"].as_str().unwrap()
            })
            .collect();
        let containers = pod["containers"].as_array().unwrap();
        assert!(!containers.is_empty());
        for c in containers {
            assert!(c["name"].as_str().is_some() && c["image"] == "reg/roadlabel:1");
            for m in c["volumeMounts"].as_array().unwrap() {
                assert!(volumes.contains(&m["name"].as_str().unwrap()));
                assert!(m["mountPath"].as_str().unwrap().starts_with('/'));
            }
        }
        if indexed {
            assert_eq!(j["spec"]["completionMode"], "Indexed");
            assert_eq!(j["spec"]["completions"], 3);
            let args: Vec<&str> = containers[0]["args"]
                .as_array()
                .unwrap()
                .iter()
                .map(|a| a.as_str().unwrap())
                .collect();
            assert!(
                args.windows(2)
                    .any(|w| w == ["--shard", "$(JOB_COMPLETION_INDEX)/3"]),
                "{args:?}"
            );
            let env = &containers[0]["env"][0];
            assert_eq!(env["name"], "JOB_COMPLETION_INDEX");
            assert!(env["valueFrom"]["fieldRef"]["fieldPath"]
                .as_str()
                .unwrap()
                .contains("job-completion-index"));
        } else {
            assert_eq!(containers[0]["args"][0], "merge");
        }
    }
}

#[test]
fn merge_reads_the_drives_with_the_shards_drive_flags_and_refuses_mixed_ones() {
    let dir = tempfile::tempdir().unwrap();
    let list = fleet(dir.path());
    let l = s(&list);
    let label = |out: &Path, shard: &str, extra: &[&str]| {
        let mut a = vec![
            "label",
            "--drives",
            l,
            "--out",
            s(out),
            "--sensor",
            "vlp-16",
            "--shard",
            shard,
        ];
        a.extend_from_slice(extra);
        roadlabel(&a)
    };
    // Both shards with --layout kitti: the reports record it, merge reads the drives so.
    let same = dir.path().join("same");
    for k in ["0/2", "1/2"] {
        assert!(label(&same, k, &["--layout", "kitti"]).status.success());
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(same.join("shards/0-of-2.json")).unwrap())
            .unwrap();
    assert_eq!(report["payload"]["read"]["layout"], "kitti", "{report}");
    ok(&["merge", s(&same)]);
    // One shard forced the layout, the other detected it: merge refuses, naming the flags.
    let mixed = dir.path().join("mixed");
    assert!(label(&mixed, "0/2", &["--layout", "kitti"])
        .status
        .success());
    assert!(label(&mixed, "1/2", &[]).status.success());
    let o = roadlabel(&["merge", s(&mixed)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("drive flags"), "{err}");
}

#[test]
fn project_merge_reads_the_drives_with_the_shards_flags_and_refuses_mixed_or_changed_ones() {
    let dir = tempfile::tempdir().unwrap();
    let list = fleet(dir.path());
    let l = s(&list);
    let labels = dir.path().join("labels");
    ok(&[
        "label",
        "--drives",
        l,
        "--out",
        s(&labels),
        "--sensor",
        "vlp-16",
    ]);
    let project = |out: &Path, shard: &str, extra: &[&str]| {
        let mut a = vec![
            "project",
            "--drives",
            l,
            "--labels",
            s(&labels),
            "--out",
            s(out),
            "--shard",
            shard,
        ];
        a.extend_from_slice(extra);
        roadlabel(&a)
    };
    // Both shards with --layout kitti: the reports record it, merge reads the drives so.
    let same = dir.path().join("same");
    for k in ["0/2", "1/2"] {
        assert!(project(&same, k, &["--layout", "kitti"]).status.success());
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(same.join("shards/1-of-2.json")).unwrap())
            .unwrap();
    assert_eq!(report["payload"]["read"]["layout"], "kitti", "{report}");
    ok(&["merge", s(&same)]);
    // One shard forced the layout, the other detected it: merge refuses, naming the flags.
    let mixed = dir.path().join("mixed");
    assert!(project(&mixed, "0/2", &["--layout", "kitti"])
        .status
        .success());
    assert!(project(&mixed, "1/2", &[]).status.success());
    let o = roadlabel(&["merge", s(&mixed)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("drive flags"), "{err}");
    // A drive that lost a scan after the shards ran: merge refuses, naming the drive.
    let changed = dir.path().join("changed");
    for k in ["0/2", "1/2"] {
        assert!(project(&changed, k, &[]).status.success());
    }
    let d1 = dir.path().join("fleet/d1/sequences/00");
    std::fs::remove_file(d1.join("velodyne/000003.bin")).unwrap();
    let o = roadlabel(&["merge", s(&changed)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("the drive changed") && err.contains("d1"),
        "{err}"
    );
}
