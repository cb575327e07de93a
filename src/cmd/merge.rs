//! `roadlabel merge OUT`: put the shards of a `label --shard` or `project --shard` run back
//! together. Checks that every shard of N reported over one work list (so every frame lies in
//! exactly one shard), that every frame has its outputs or is reported failed, and writes each
//! folder's `summary.json` and `config.toml` (label) or `manifest.json` (project) as one
//! process over the whole list would have; names the shards to rerun when some failed.

use crate::cmd::label::{write_summary, DriveRun, LabelShard, Summary};
use crate::cmd::project::ProjectShard;
use crate::fsutil::write_atomic;
use anyhow::{bail, Context, Result};
use projector::dataset::Manifest;
use shards::check::rerun_flags;
use shards::{Checked, DriveEntry, DriveShare};
use std::path::{Path, PathBuf};

/// Merge the shards of a label or project run.
#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
roadlabel label --drives fleet.txt --out out/labels --shard 0/2 && roadlabel label --drives fleet.txt --out out/labels --shard 1/2\n  \
roadlabel merge out/labels\n\n\
Exit 1 naming the shards to rerun (--shard K/N) when a shard has not reported, its work list\n\
differs, or frames failed; a rerun of a shard redoes only its unfinished frames. Run it from\n\
the folder the shards ran in: it reads the drives at the paths the shards recorded.")]
pub struct Args {
    /// The output folder the shards wrote into (it holds shards/K-of-N.json).
    pub out: PathBuf,
    /// The shard count to merge when reports of several counts lie in the folder.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub shards: Option<u32>,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    // No shard may still be writing while the folder's summary is made.
    let _lock = crate::fsutil::lock_folder(&args.out)?;
    let found = shards::report::read_all(&args.out)
        .with_context(|| format!("reading the shard reports of {}", args.out.display()))?;
    let c = shards::check(found, args.shards.map(|n| n as usize))
        .with_context(|| format!("merging {}", args.out.display()))?;
    let frames = match c.command.as_str() {
        "label" => merge_label(&args.out, &c)?,
        "project" => merge_project(&args.out, &c)?,
        other => bail!(
            "{}: shard reports of `{other}`, which has no merge",
            args.out.display()
        ),
    };
    println!(
        "merged {} shards of `{}`: {frames} frames of {} drives into {}",
        c.n,
        c.command,
        c.drives.len(),
        args.out.display()
    );
    println!("{}", usage_line(&c));
    if !c.rerun.is_empty() {
        let failed: usize = c.reports.iter().map(|r| r.failed.len()).sum();
        bail!(
            "{failed} frames failed (in the shard reports): rerun {} (a rerun redoes only the unfinished frames), then merge again",
            rerun_flags(&c.rerun, c.n)
        );
    }
    Ok(())
}

/// The figures a cluster user sizes an array with: CPU seconds per frame, peak memory.
fn usage_line(c: &Checked) -> String {
    let done: usize = c.reports.iter().map(|r| r.done).sum();
    let usage: Vec<shards::Usage> = c.reports.iter().filter_map(|r| r.usage).collect();
    let cpu: f64 = usage.iter().map(|u| u.cpu_s).sum();
    let peak = usage.iter().map(|u| u.peak_rss_mib).fold(0.0, f64::max);
    let wall = c.reports.iter().map(|r| r.wall_s).fold(0.0, f64::max);
    format!(
        "shards: {:.3} CPU s per frame done ({done} frames), peak memory {peak:.0} MiB (largest shard), longest shard {wall:.1} s",
        cpu / done.max(1) as f64
    )
}

fn entry(d: &DriveShare) -> DriveEntry {
    DriveEntry {
        path: PathBuf::from(&d.path),
        key: d.key.clone(),
    }
}

/// The shard whose run of drive `d`'s frames holds frame `i`.
fn owner(c: &Checked, d: usize, i: usize) -> usize {
    c.reports
        .iter()
        .position(|r| (r.drives[d].start..r.drives[d].end).contains(&i))
        .unwrap_or(0)
}

fn payloads<T: serde::de::DeserializeOwned>(c: &Checked, out: &Path) -> Result<Vec<T>> {
    c.reports
        .iter()
        .map(|r| {
            serde_json::from_value(r.payload.clone()).with_context(|| {
                format!(
                    "{}: not a `{}` shard report",
                    shards::report::path(out, r.spec()).display(),
                    c.command
                )
            })
        })
        .collect()
}

/// Frames without outputs that no shard reported failed: the error names their shards.
fn missing_error(c: &Checked, d: usize, missing: &[(usize, String)], dir: &Path) -> anyhow::Error {
    let mut ks: Vec<usize> = missing.iter().map(|(i, _)| owner(c, d, *i)).collect();
    ks.dedup();
    let names: Vec<&str> = missing.iter().take(5).map(|(_, n)| n.as_str()).collect();
    anyhow::anyhow!(
        "{}: {} frames have no outputs and were not reported failed ({}{}): rerun {}",
        dir.display(),
        missing.len(),
        names.join(", "),
        if missing.len() > 5 { ", ..." } else { "" },
        rerun_flags(&ks, c.n)
    )
}

fn merge_label(out: &Path, c: &Checked) -> Result<usize> {
    let p: Vec<LabelShard> = payloads(c, out)?;
    for (r, q) in c.reports.iter().zip(&p) {
        let same = q.sensor == p[0].sensor
            && q.config == p[0].config
            && q.limit == p[0].limit
            && q.read == p[0].read;
        if !same {
            bail!(
                "shard {} labelled with other params, --limit or drive flags (--layout, topics) than shard 0: rerun {} with the same flags",
                r.shard,
                rerun_flags(&[r.shard], c.n)
            );
        }
    }
    let params = autolabel::label::presets::preset(&p[0].sensor)?
        .overridden_by(&p[0].config, "the shard reports' config")?;
    let wall_s = c.reports.iter().map(|r| r.wall_s).fold(0.0, f64::max);
    let threads = c.reports.iter().map(|r| r.threads).max().unwrap_or(1);
    let read = p[0].read.drive_args()?;
    for (d, share) in c.drives.iter().enumerate() {
        let dir = entry(share).out_dir(out);
        // The drive is read as the shards read it (their --layout and topic flags, from
        // their reports): the frame names and scans to check against.
        let drive = read.open(Path::new(&share.path), None)?;
        let frames = &drive.frames()[..share.frames.min(drive.frames().len())];
        let names = crate::cmd::label::frame_names(drive.as_ref(), p[0].limit);
        if names.len() != share.frames {
            bail!(
                "{}: {} scans now, {} when the shards ran: the drive changed, rerun every shard",
                share.path,
                names.len(),
                share.frames
            );
        }
        let failed: Vec<(String, String)> = c
            .reports
            .iter()
            .flat_map(|r| r.failed.iter().filter(|f| f.drive == share.key))
            .map(|f| (f.frame.clone(), f.error.clone()))
            .collect();
        let missing: Vec<(usize, String)> = frames
            .iter()
            .enumerate()
            .filter(|(_, f)| {
                let label = dir.join("labels").join(format!("{}.label", f.name));
                !label.is_file() && !failed.iter().any(|x| x.0 == f.scan.to_string())
            })
            .map(|(i, f)| (i, f.name.clone()))
            .collect();
        if !missing.is_empty() {
            return Err(missing_error(c, d, &missing, &dir));
        }
        write_atomic(&dir.join("config.toml"), p[0].config.as_bytes())?;
        let run = DriveRun {
            labelled_ms: p.iter().flat_map(|q| q.ms[d].iter().copied()).collect(),
            skipped: p.iter().map(|q| q.skipped[d]).sum(),
            tried: 0,
            failed,
            not_started: 0,
        };
        let s = Summary {
            input: &share.path,
            sensor: &p[0].sensor,
            frames: &names,
            wall_s,
            threads,
            sequence: drive.frames_in_sequence(),
        };
        println!("{}", write_summary(&dir, &s, &run, &params.checks)?.line);
    }
    Ok(c.drives.iter().map(|d| d.frames).sum())
}

fn merge_project(out: &Path, c: &Checked) -> Result<usize> {
    let p: Vec<ProjectShard> = payloads(c, out)?;
    for (r, q) in c.reports.iter().zip(&p) {
        if q.read != p[0].read || q.calib != p[0].calib {
            bail!(
                "shard {} read the drives with other drive flags (--layout, topics, --calib) than shard 0: rerun {} with the same flags",
                r.shard,
                rerun_flags(&[r.shard], c.n)
            );
        }
    }
    let read = p[0].read.drive_args()?;
    for (d, share) in c.drives.iter().enumerate() {
        let dir = entry(share).out_dir(out);
        // The drive is read as the shards read it: it must still have the frames they had.
        let drive = read.open(Path::new(&share.path), p[0].calib.as_deref())?;
        if drive.frames().len() != share.frames {
            bail!(
                "{}: {} frames now, {} when the shards ran: the drive changed, rerun every shard",
                share.path,
                drive.frames().len(),
                share.frames
            );
        }
        let parts: Vec<Manifest> = p.iter().map(|q| q.manifests[d].clone()).collect();
        for (r, m) in c.reports.iter().zip(&parts) {
            if m.settings() != parts[0].settings() {
                bail!(
                    "{}: shard {} projected with other settings (labels, calibration, cameras, params) than shard 0: rerun {} with the same flags",
                    dir.display(),
                    r.shard,
                    rerun_flags(&[r.shard], c.n)
                );
            }
        }
        let m = Manifest::merged(&parts).context("no shard")?;
        let mut names: Vec<&str> = m.samples.iter().map(|s| s.name.as_str()).collect();
        names.dedup();
        if names.len() != m.samples.len() {
            bail!(
                "{}: a sample lies in two shards' reports: rerun every shard",
                dir.display()
            );
        }
        // Every frame of a shard's run is projected (one sample per camera) or failed.
        let short: Vec<usize> = c
            .reports
            .iter()
            .zip(&parts)
            .filter(|(r, m)| {
                let want = r.drives[d].end - r.drives[d].start;
                m.samples.len() + m.failed.len() * m.cameras.len() != want * m.cameras.len()
            })
            .map(|(r, _)| r.shard)
            .collect();
        if !short.is_empty() {
            bail!(
                "{}: shards {:?} reported fewer frames than they were given: rerun {}",
                dir.display(),
                short,
                rerun_flags(&short, c.n)
            );
        }
        projector::dataset::write_manifest(&dir, &m)?;
        println!(
            "{}: {} samples, {} failed frames; manifest.json written",
            dir.display(),
            m.samples.len(),
            m.failed.len()
        );
    }
    Ok(c.drives.iter().map(|d| d.frames).sum())
}
