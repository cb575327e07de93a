//! The split of a work list into shards.
//!
//! The work list's frames are numbered globally, drive after drive, `0..T`. Shard `k` of `n`
//! takes the global run `[floor(k T / n), floor((k + 1) T / n))`: every frame goes to exactly one
//! shard, shard sizes differ by at most one frame, and within each drive a shard's frames are one
//! contiguous run (neighbouring scans stay together). The split depends on the frame counts only.

use crate::ShardSpec;
use std::ops::Range;

/// Shard `spec`'s frames of each drive, as index ranges into the drive's frame list (empty where
/// the shard takes nothing of a drive); `counts[d]` is drive `d`'s number of frames.
pub fn split(counts: &[usize], spec: ShardSpec) -> Vec<Range<usize>> {
    let total: usize = counts.iter().sum();
    let bound = |k: usize| (k as u128 * total as u128 / spec.n as u128) as usize;
    let (lo, hi) = (bound(spec.k), bound(spec.k + 1));
    let mut offset = 0;
    counts
        .iter()
        .map(|&c| {
            let r = lo.clamp(offset, offset + c) - offset..hi.clamp(offset, offset + c) - offset;
            offset += c;
            r
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every frame in exactly one shard, shards in order and contiguous globally, sizes within
    /// one of each other: checked against a plain enumeration for many lists and shard counts.
    #[test]
    fn every_frame_once_in_order_balanced() {
        let lists: [&[usize]; 6] = [&[0], &[1], &[20, 20, 20], &[3, 0, 7, 1], &[100], &[0, 0]];
        for counts in lists {
            let total: usize = counts.iter().sum();
            for n in 1..=9 {
                // (drive, frame) of every frame, in the order the shards take them.
                let mut seen = vec![];
                let mut sizes = vec![];
                for k in 0..n {
                    let ranges = split(counts, ShardSpec { k, n });
                    assert_eq!(ranges.len(), counts.len());
                    let mut size = 0;
                    for (d, r) in ranges.iter().enumerate() {
                        assert!(r.end <= counts[d] && r.start <= r.end, "{counts:?} {k}/{n}");
                        seen.extend(r.clone().map(|f| (d, f)));
                        size += r.len();
                    }
                    sizes.push(size);
                }
                let all: Vec<(usize, usize)> = counts
                    .iter()
                    .enumerate()
                    .flat_map(|(d, &c)| (0..c).map(move |f| (d, f)))
                    .collect();
                assert_eq!(seen, all, "{counts:?} n={n}");
                let (min, max) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(max - min <= 1, "{counts:?} n={n}: {sizes:?}");
                assert_eq!(sizes.iter().sum::<usize>(), total);
            }
        }
    }

    /// Hand-worked: 3 drives x 20 frames in 7 shards: bounds floor(60 k / 7) =
    /// 0, 8, 17, 25, 34, 42, 51, 60.
    #[test]
    fn three_drives_in_seven_shards_by_hand() {
        let c = [20, 20, 20];
        assert_eq!(split(&c, ShardSpec { k: 0, n: 7 }), vec![0..8, 0..0, 0..0]);
        assert_eq!(
            split(&c, ShardSpec { k: 2, n: 7 }),
            vec![17..20, 0..5, 0..0]
        );
        assert_eq!(
            split(&c, ShardSpec { k: 4, n: 7 }),
            vec![20..20, 14..20, 0..2]
        );
        assert_eq!(
            split(&c, ShardSpec { k: 6, n: 7 }),
            vec![20..20, 20..20, 11..20]
        );
    }
}
