//! The checks of `roadlabel merge`: the reports of a folder form one complete set of N shards
//! over one work list, every frame in exactly one shard.

use crate::{split, DriveShare, ShardError, ShardReport, ShardSpec};
use std::path::PathBuf;

/// A complete set of reports.
#[derive(Debug)]
pub struct Checked {
    /// The number of shards.
    pub n: usize,
    /// The subcommand that wrote them.
    pub command: String,
    /// The work list (`start`/`end` of shard 0).
    pub drives: Vec<DriveShare>,
    /// The reports, in shard order (`reports[k]` is shard `k`).
    pub reports: Vec<ShardReport<serde_json::Value>>,
    /// Shards that reported failed frames (a rerun redoes only their unfinished frames).
    pub rerun: Vec<usize>,
}

/// `--shard K/N` flags for a list of shards.
pub fn rerun_flags(ks: &[usize], n: usize) -> String {
    ks.iter()
        .map(|k| format!("--shard {k}/{n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Checks the reports of one folder. `n`: the shard count to merge (needed only when reports of
/// several counts lie in the folder). The error says what is wrong and which shards to rerun.
pub fn check(
    found: Vec<(PathBuf, ShardReport<serde_json::Value>)>,
    n: Option<usize>,
) -> Result<Checked, ShardError> {
    let mut counts: Vec<usize> = found.iter().map(|(_, r)| r.of).collect();
    counts.sort();
    counts.dedup();
    let n = match (n, counts.as_slice()) {
        (_, []) => return Err(ShardError::Incomplete("no shard report (shards/K-of-N.json)".into())),
        (Some(n), _) => n,
        (None, [n]) => *n,
        (None, many) => {
            return Err(ShardError::Incomplete(format!(
                "reports of {} shard counts ({}) lie in the folder: name the count to merge (--shards N) or remove the stale reports",
                many.len(),
                many.iter().map(|c| format!("{c}")).collect::<Vec<_>>().join(", ")
            )))
        }
    };
    let mut slots: Vec<Option<(PathBuf, ShardReport<serde_json::Value>)>> = vec![None; n];
    for (p, r) in found.into_iter().filter(|(_, r)| r.of == n) {
        let k = r.shard;
        slots[k] = Some((p, r));
    }
    let missing: Vec<usize> = (0..n).filter(|&k| slots[k].is_none()).collect();
    if !missing.is_empty() {
        return Err(ShardError::Incomplete(format!(
            "{} of {n} shards have not reported (no shards/K-of-{n}.json): rerun {}",
            missing.len(),
            rerun_flags(&missing, n)
        )));
    }
    let reports: Vec<(PathBuf, ShardReport<serde_json::Value>)> =
        slots.into_iter().flatten().collect();
    let first = &reports[0].1;
    let list = |r: &ShardReport<serde_json::Value>| -> Vec<(String, String, usize)> {
        r.drives
            .iter()
            .map(|d| (d.key.clone(), d.path.clone(), d.frames))
            .collect()
    };
    let frame_counts: Vec<usize> = first.drives.iter().map(|d| d.frames).collect();
    let mut stale = vec![];
    for (p, r) in &reports {
        let expected = split(&frame_counts, ShardSpec { k: r.shard, n });
        let ranges: Vec<_> = r.drives.iter().map(|d| d.start..d.end).collect();
        if r.command != first.command {
            return Err(ShardError::Report {
                path: p.clone(),
                what: format!("written by `{}`, shard 0 by `{}`", r.command, first.command),
            });
        }
        if list(r) != list(first) || ranges != expected {
            stale.push(r.shard);
        }
    }
    if !stale.is_empty() {
        return Err(ShardError::Incomplete(format!(
            "the work list (drives, frame counts) of shards {} differs from shard 0's or from the split: rerun {} on the same list",
            stale.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", "),
            rerun_flags(&stale, n)
        )));
    }
    let rerun = reports
        .iter()
        .filter(|(_, r)| !r.failed.is_empty())
        .map(|(_, r)| r.shard)
        .collect();
    Ok(Checked {
        n,
        command: first.command.clone(),
        drives: first.drives.clone(),
        reports: reports.into_iter().map(|(_, r)| r).collect(),
        rerun,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::shares;
    use crate::WorkList;

    fn report(
        work: &WorkList,
        counts: &[usize],
        spec: ShardSpec,
    ) -> (PathBuf, ShardReport<serde_json::Value>) {
        let r = ShardReport {
            version: 1,
            command: "label".into(),
            shard: spec.k,
            of: spec.n,
            drives: shares(work, counts, spec),
            done: 1,
            skipped: 0,
            failed: vec![],
            wall_s: 0.0,
            threads: 1,
            usage: None,
            payload: serde_json::Value::Null,
        };
        (PathBuf::from(spec.file_name()), r)
    }

    fn work() -> WorkList {
        WorkList::from_paths(&[(1, "a".into()), (2, "b".into())]).unwrap()
    }

    fn all(n: usize) -> Vec<(PathBuf, ShardReport<serde_json::Value>)> {
        (0..n)
            .map(|k| report(&work(), &[5, 4], ShardSpec { k, n }))
            .collect()
    }

    #[test]
    fn a_complete_set_passes_and_names_failing_shards() {
        let mut set = all(3);
        set[1].1.failed.push(crate::FailedItem {
            drive: "a".into(),
            frame: "000003".into(),
            error: "unreadable".into(),
        });
        let c = check(set, None).unwrap();
        assert_eq!((c.n, c.reports.len(), c.rerun.clone()), (3, 3, vec![1]));
        assert!(c.reports.iter().enumerate().all(|(k, r)| r.shard == k));
    }

    #[test]
    fn missing_shards_are_named_with_their_flags() {
        let mut set = all(4);
        set.remove(3);
        set.remove(1);
        let e = check(set, None).unwrap_err().to_string();
        assert!(
            e.contains("2 of 4 shards") && e.contains("--shard 1/4, --shard 3/4"),
            "{e}"
        );
        assert!(check(vec![], None)
            .unwrap_err()
            .to_string()
            .contains("no shard report"));
    }

    #[test]
    fn mixed_counts_need_a_choice_and_another_work_list_is_stale() {
        let mut set = all(2);
        set.extend(all(3));
        let e = check(set.clone(), None).unwrap_err().to_string();
        assert!(e.contains("2, 3") && e.contains("--shards N"), "{e}");
        assert_eq!(check(set, Some(3)).unwrap().n, 3);
        // Shard 1 saw drive b with 6 frames: its range no longer tiles with the others.
        let mut set = all(2);
        set[1] = report(&work(), &[5, 6], ShardSpec { k: 1, n: 2 });
        let e = check(set, None).unwrap_err().to_string();
        assert!(
            e.contains("shards 1 differs") && e.contains("--shard 1/2"),
            "{e}"
        );
    }
}
