//! `roadlabel plan slurm|k8s`: job files that run a `label` or `project` command as N shards
//! (`--shard K/N`) on a batch engine, with the merge after them. The command to shard follows
//! `--`; its paths are used as given (Slurm jobs start in the folder `plan` ran in; in a
//! Kubernetes pod they are relative to the volume's mount).
//!
//! Resources: memory is `1.25 x (base + threads x per frame in flight)` and the Slurm time
//! limit `3 x frames per shard x CPU seconds per frame / threads + 5 min`, from the measured
//! figures of `BENCHMARKS.md` ("Shards") or, with `--from-report`, from the shard report of a
//! run on the same data.

use crate::fsutil::write_atomic;
use anyhow::{Context, Result};
use serde_json::json;
use std::path::{Path, PathBuf};

/// The engine to plan for.
#[derive(clap::Subcommand)]
pub enum Engine {
    /// A Slurm job array (label.sbatch or project.sbatch), its merge job and submit.sh.
    #[command(after_help = "Example:\n  \
roadlabel plan slurm --shards 4 --jobs jobs -- label --drives fleet.txt --out out/labels --sensor vlp-16\n  \
sh jobs/submit.sh            # sbatch the array, then the merge with --dependency=afterok\n  \
sbatch --array=1,3 jobs/label.sbatch && sbatch jobs/merge.sbatch   # after failures: only unfinished frames")]
    Slurm(SlurmArgs),
    /// A Kubernetes Job with completionMode Indexed (job.json) and its merge Job (merge-job.json).
    #[command(after_help = "Example:\n  \
roadlabel plan k8s --shards 8 --jobs jobs --image registry/roadlabel:1 --claim fleet -- label --drives fleet.txt --out out/labels\n  \
kubectl apply -f jobs/job.json && kubectl wait --for=condition=complete --timeout=24h job/roadlabel-label \\\n    && kubectl apply -f jobs/merge-job.json")]
    K8s(K8sArgs),
}

/// What both engines need.
#[derive(clap::Args)]
pub struct Common {
    /// Number of shards N.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub shards: u32,
    /// Folder to write the job files into.
    #[arg(long)]
    pub jobs: PathBuf,
    /// CPUs (worker threads) per shard.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..))]
    pub cpus: u32,
    /// Take CPU seconds per frame and memory from this shard report (OUT/shards/K-of-N.json of
    /// an earlier run on the same kind of data) instead of the measured defaults.
    #[arg(long)]
    pub from_report: Option<PathBuf>,
    /// The `label` or `project` command to shard, without `--shard` (after `--`).
    #[arg(last = true, required = true)]
    pub command: Vec<String>,
}

/// `plan slurm`.
#[derive(clap::Args)]
pub struct SlurmArgs {
    #[command(flatten)]
    pub common: Common,
    /// Slurm partition (default: the cluster's default).
    #[arg(long)]
    pub partition: Option<String>,
    /// The roadlabel binary the jobs run (default: this one).
    #[arg(long)]
    pub bin: Option<PathBuf>,
}

/// `plan k8s`.
#[derive(clap::Args)]
pub struct K8sArgs {
    #[command(flatten)]
    pub common: Common,
    /// Container image holding `roadlabel` on its PATH.
    #[arg(long)]
    pub image: String,
    /// PersistentVolumeClaim holding the drives and the output (mounted read-write by every pod).
    #[arg(long)]
    pub claim: String,
    /// Where the volume is mounted in the pods (their working folder).
    #[arg(long, default_value = "/data")]
    pub mount: String,
}

/// Resource figures of one stage: the defaults are measured (BENCHMARKS.md, "Shards").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figures {
    /// CPU seconds per frame.
    pub cpu_s_per_frame: f64,
    /// Resident memory of the process with no frame in flight, MiB.
    pub base_mib: f64,
    /// Extra resident memory per frame in flight (per thread), MiB.
    pub per_frame_mib: f64,
}

impl Figures {
    /// Measured on a simulated HDL-64E drive (124k points, 1242x375 images; BENCHMARKS.md,
    /// "Shards": shard reports of 20 frames with 1 and 2 threads), rounded up.
    fn measured(stage: &str) -> Figures {
        match stage {
            "label" => Figures {
                cpu_s_per_frame: 0.015,
                base_mib: 6.0,
                per_frame_mib: 13.0,
            },
            _ => Figures {
                cpu_s_per_frame: 0.012,
                base_mib: 6.0,
                per_frame_mib: 6.0,
            },
        }
    }

    /// From a shard report: its CPU time over its frames done; its peak memory taken as all
    /// per-thread (an upper bound).
    fn from_report(path: &Path) -> Result<Figures> {
        let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        let r: shards::ShardReport<serde_json::Value> = serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a shard report", path.display()))?;
        let u = r
            .usage
            .with_context(|| format!("{}: the report has no usage figures", path.display()))?;
        if r.done == 0 {
            anyhow::bail!(
                "{}: the shard did no frame, so it measured nothing",
                path.display()
            );
        }
        Ok(Figures {
            cpu_s_per_frame: u.cpu_s / r.done as f64,
            base_mib: 0.0,
            per_frame_mib: u.peak_rss_mib / r.threads.max(1) as f64,
        })
    }

    /// Memory to ask for, MiB.
    pub fn memory_mib(&self, cpus: u32) -> u64 {
        (1.25 * (self.base_mib + cpus as f64 * self.per_frame_mib))
            .ceil()
            .max(256.0) as u64
    }

    /// Slurm time limit for a shard of `frames` frames, minutes.
    pub fn minutes(&self, frames: usize, cpus: u32) -> u64 {
        (3.0 * frames as f64 * self.cpu_s_per_frame / cpus as f64 / 60.0).ceil() as u64 + 5
    }
}

/// The command to shard, checked: its subcommand, its output folder, its frame count.
struct Sharded {
    stage: String,
    out: String,
    frames: usize,
}

fn usage_error(msg: String) -> ! {
    clap::Error::raw(clap::error::ErrorKind::ValueValidation, msg + "\n").exit()
}

fn check_command(cmd: &[String]) -> Result<Sharded> {
    use crate::{Cli, Command};
    use clap::Parser;
    let argv = std::iter::once("roadlabel".to_string()).chain(cmd.iter().cloned());
    let cli = Cli::try_parse_from(argv).unwrap_or_else(|e| {
        usage_error(format!(
            "the command after `--` is not a roadlabel command: {e}"
        ))
    });
    if cli.threads.is_some() {
        usage_error("the command after `--`: leave --threads out, --cpus sets it".into());
    }
    let (stage, shard, out, work, read, calib) = match &cli.command {
        Command::Label(a) => (
            "label",
            a.shard,
            a.out.clone().unwrap_or_default(),
            super::shard::work_list(a.input.as_deref(), a.drives.as_deref())?,
            &a.read,
            None,
        ),
        Command::Project(a) => (
            "project",
            a.shard,
            a.out.clone(),
            super::shard::work_list(a.drive.as_deref(), a.drives.as_deref())?,
            &a.read,
            a.calib.as_deref(),
        ),
        _ => usage_error("the command after `--` must be `label` or `project`".into()),
    };
    if shard.is_some() {
        usage_error("the command after `--`: leave --shard out, the plan adds it".into());
    }
    let mut frames = 0;
    for d in &work.drives {
        frames += read.open(&d.path, calib)?.frames().len();
    }
    Ok(Sharded {
        stage: stage.to_string(),
        out: out.display().to_string(),
        frames,
    })
}

/// A word quoted for sh.
fn sh(word: &str) -> String {
    if !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// Run the subcommand.
pub fn run(e: Engine) -> Result<()> {
    let common = match &e {
        Engine::Slurm(a) => &a.common,
        Engine::K8s(a) => &a.common,
    };
    let s = check_command(&common.command)?;
    let fig = match &common.from_report {
        Some(p) => Figures::from_report(p)?,
        None => Figures::measured(&s.stage),
    };
    let n = common.shards as usize;
    let per_shard = s.frames.div_ceil(n);
    std::fs::create_dir_all(&common.jobs)
        .with_context(|| format!("creating {}", common.jobs.display()))?;
    let files = match &e {
        Engine::Slurm(a) => slurm(a, &s, &fig, per_shard)?,
        Engine::K8s(a) => k8s(a, &s, &fig)?,
    };
    for (name, text) in &files {
        write_atomic(&common.jobs.join(name), text.as_bytes())?;
    }
    println!(
        "{} shards of `{}` over {} frames (up to {per_shard} a shard), {} CPUs and {} MiB each: {}",
        n,
        s.stage,
        s.frames,
        common.cpus,
        fig.memory_mib(common.cpus),
        files
            .iter()
            .map(|(f, _)| common.jobs.join(f).display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

fn slurm(
    a: &SlurmArgs,
    s: &Sharded,
    fig: &Figures,
    per_shard: usize,
) -> Result<Vec<(String, String)>> {
    let c = &a.common;
    let n = c.shards;
    let bin = match &a.bin {
        Some(b) => b.clone(),
        None => std::env::current_exe().context("finding this binary's path")?,
    };
    let cwd = std::env::current_dir().context("the current folder")?;
    let jobs = std::path::absolute(&c.jobs).context("the jobs folder")?;
    let logs = jobs.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let min = fig.minutes(per_shard, c.cpus);
    let head = |name: &str, cpus: u32, mem: u64, minutes: u64| {
        let mut h = format!(
            "#!/bin/bash\n#SBATCH --job-name=roadlabel-{name}\n#SBATCH --chdir={}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --mem={mem}M\n#SBATCH --time={}:{:02}:00\n#SBATCH --output={}/{name}-%A_%a.out\n",
            sh(&cwd.display().to_string()),
            minutes / 60,
            minutes % 60,
            sh(&logs.display().to_string()),
        );
        if let Some(p) = &a.partition {
            h += &format!("#SBATCH --partition={}\n", sh(p));
        }
        h
    };
    let words: Vec<String> = c.command.iter().map(|w| sh(w)).collect();
    let array = format!(
        "{}#SBATCH --array=0-{}\n# {} frames of `{}` in {n} shards of up to {per_shard}; {:.3} CPU s a frame, memory 1.25 x ({:.0} + {} x {:.0}) MiB.\n# A rerun of a task (sbatch --array=K) redoes only its unfinished frames.\nset -euo pipefail\nexec {} --threads {} {} --shard \"$SLURM_ARRAY_TASK_ID/{n}\"\n",
        head(&s.stage, c.cpus, fig.memory_mib(c.cpus), min),
        n - 1,
        s.frames,
        s.stage,
        fig.cpu_s_per_frame,
        fig.base_mib,
        c.cpus,
        fig.per_frame_mib,
        sh(&bin.display().to_string()),
        c.cpus,
        words.join(" "),
    );
    let merge = format!(
        "{}set -euo pipefail\nexec {} merge {} --shards {n}\n",
        head("merge", 1, 512, 30),
        sh(&bin.display().to_string()),
        sh(&s.out)
    );
    let script = format!("{}.sbatch", s.stage);
    let submit = format!(
        "#!/bin/sh\n# The array, then the merge once every task succeeded.\nset -eu\ncd \"$(dirname \"$0\")\"\narray=$(sbatch --parsable {script})\narray=${{array%%;*}}\nmerge=$(sbatch --parsable --dependency=afterok:$array --kill-on-invalid-dep=yes merge.sbatch)\necho \"array job $array, merge job ${{merge%%;*}}\"\n"
    );
    Ok(vec![
        (script, array),
        ("merge.sbatch".into(), merge),
        ("submit.sh".into(), submit),
    ])
}

fn k8s(a: &K8sArgs, s: &Sharded, fig: &Figures) -> Result<Vec<(String, String)>> {
    let c = &a.common;
    let n = c.shards;
    let mem = format!("{}Mi", fig.memory_mib(c.cpus));
    let volume = json!([{"name": "data", "persistentVolumeClaim": {"claimName": a.claim}}]);
    let mount = json!([{"name": "data", "mountPath": a.mount}]);
    let mut args: Vec<String> = vec!["--threads".into(), c.cpus.to_string()];
    args.extend(c.command.iter().cloned());
    args.extend([
        "--shard".to_string(),
        format!("$(JOB_COMPLETION_INDEX)/{n}"),
    ]);
    let job = json!({
        "apiVersion": "batch/v1",
        "kind": "Job",
        "metadata": {"name": format!("roadlabel-{}", s.stage)},
        "spec": {
            "completionMode": "Indexed",
            "completions": n,
            "parallelism": n,
            "backoffLimit": 2 * n,
            "template": {"spec": {
                "restartPolicy": "Never",
                "containers": [{
                    "name": "roadlabel",
                    "image": a.image,
                    "command": ["roadlabel"],
                    "args": args,
                    "workingDir": a.mount,
                    "env": [{"name": "JOB_COMPLETION_INDEX", "valueFrom": {"fieldRef": {
                        "fieldPath": "metadata.annotations['batch.kubernetes.io/job-completion-index']"}}}],
                    "resources": {"requests": {"cpu": c.cpus.to_string(), "memory": mem}, "limits": {"memory": mem}},
                    "volumeMounts": mount,
                }],
                "volumes": volume,
            }},
        },
    });
    let merge = json!({
        "apiVersion": "batch/v1",
        "kind": "Job",
        "metadata": {"name": format!("roadlabel-{}-merge", s.stage)},
        "spec": {
            "completions": 1,
            "backoffLimit": 0,
            "template": {"spec": {
                "restartPolicy": "Never",
                "containers": [{
                    "name": "merge",
                    "image": a.image,
                    "command": ["roadlabel"],
                    "args": ["merge", s.out, "--shards", n.to_string()],
                    "workingDir": a.mount,
                    "resources": {"requests": {"cpu": "1", "memory": "512Mi"}, "limits": {"memory": "512Mi"}},
                    "volumeMounts": mount,
                }],
                "volumes": volume,
            }},
        },
    });
    Ok(vec![
        (
            "job.json".into(),
            serde_json::to_string_pretty(&job)? + "\n",
        ),
        (
            "merge-job.json".into(),
            serde_json::to_string_pretty(&merge)? + "\n",
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_and_time_follow_the_figures() {
        let f = Figures {
            cpu_s_per_frame: 0.5,
            base_mib: 100.0,
            per_frame_mib: 60.0,
        };
        // 1.25 x (100 + 2 x 60) = 275; 1.25 x (100 + 0) = 125 -> the 256 MiB floor.
        assert_eq!(f.memory_mib(2), 275);
        assert_eq!(
            Figures {
                per_frame_mib: 0.0,
                ..f
            }
            .memory_mib(4),
            256
        );
        // 3 x 400 x 0.5 / 2 = 300 s = 5 min, + 5.
        assert_eq!(f.minutes(400, 2), 10);
    }

    #[test]
    fn words_are_quoted_for_sh() {
        assert_eq!(sh("out/labels"), "out/labels");
        assert_eq!(sh("a b"), "'a b'");
        assert_eq!(sh("it's"), r"'it'\''s'");
        assert_eq!(sh(""), "''");
    }
}
