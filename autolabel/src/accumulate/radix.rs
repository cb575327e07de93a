//! Stable integer sorts: the grouping of points by lattice cube in the vote
//! ([`super::vote`]) and the temporal vote ([`super::temporal`]) sorts one key per point.
//! [`groups`] packs each point's key with its position into one `u64` where both fit (a
//! least-significant-digit radix sort over the key's bits only, in digits of up to 11 bits)
//! and into one `u128` otherwise ([`sort_upper_96`], byte digits); both give the order of
//! sorting `(key, position)` pairs.

/// Bytes of the sort key (bits 32..128).
const KEY_BYTES: usize = 12;

/// Sort `keys` by bits 32..128, keys equal there keeping their order.
pub fn sort_upper_96(keys: &mut Vec<u128>) {
    let n = keys.len();
    if n < 2 {
        return;
    }
    // The key bytes in which some keys differ: only those are sorted on.
    let first = keys[0];
    let differ = keys.iter().fold(0u128, |a, &k| a | (k ^ first)) >> 32;
    let bytes: Vec<usize> = (0..KEY_BYTES)
        .filter(|d| (differ >> (8 * d)) & 0xff != 0)
        .collect();
    let mut hist = vec![[0usize; 256]; bytes.len()];
    for &k in keys.iter() {
        for (&d, h) in bytes.iter().zip(hist.iter_mut()) {
            h[((k >> (32 + 8 * d)) & 0xff) as usize] += 1;
        }
    }
    let mut tmp = vec![0u128; n];
    for (&d, h) in bytes.iter().zip(&hist) {
        let mut pos = [0usize; 256];
        let mut start = 0;
        for (p, &c) in pos.iter_mut().zip(h) {
            *p = start;
            start += c;
        }
        let shift = 32 + 8 * d;
        for &k in keys.iter() {
            let b = ((k >> shift) & 0xff) as usize;
            tmp[pos[b]] = k;
            pos[b] += 1;
        }
        std::mem::swap(keys, &mut tmp);
    }
}

/// Points `0..keys.len()` grouped by their keys (below 2^96): the positions in the order of
/// their keys (equal keys in position order) and where each group of equal keys starts (plus
/// the end).
pub fn groups<K: Copy + Into<u128>>(keys: &[K]) -> (Vec<u32>, Vec<usize>) {
    let n = keys.len();
    let key = |i: usize| -> u128 { keys[i].into() };
    let most = keys.iter().map(|&k| k.into()).max().unwrap_or(0);
    assert!(
        most >> 96 == 0 && n <= u32::MAX as usize,
        "key or count out of range"
    );
    let pos_bits = usize::BITS - n.saturating_sub(1).leading_zeros();
    let key_bits = u128::BITS - most.leading_zeros();
    let mut order = Vec::with_capacity(n);
    let mut starts = Vec::new();
    let mut push = |k: usize, pos: u32, same: bool| {
        if !same {
            starts.push(k);
        }
        order.push(pos);
    };
    if key_bits + pos_bits <= 64 {
        let mut packed: Vec<u64> = (0..n)
            .map(|i| ((key(i) as u64) << pos_bits) | i as u64)
            .collect();
        sort_above(&mut packed, pos_bits);
        let pos_mask = (1u64 << pos_bits).wrapping_sub(1);
        for k in 0..n {
            let same = k > 0 && packed[k - 1] >> pos_bits == packed[k] >> pos_bits;
            push(k, (packed[k] & pos_mask) as u32, same);
        }
    } else {
        let mut packed: Vec<u128> = (0..n).map(|i| (key(i) << 32) | i as u128).collect();
        sort_upper_96(&mut packed);
        for k in 0..n {
            let same = k > 0 && packed[k - 1] >> 32 == packed[k] >> 32;
            push(k, packed[k] as u32, same);
        }
    }
    starts.push(n);
    (order, starts)
}

/// Sort `keys` by their bits `low..64`, keys equal there keeping their order: LSD radix
/// over the bits in which some keys differ, in equal digits of at most 11 bits.
pub fn sort_above(keys: &mut Vec<u64>, low: u32) {
    let n = keys.len();
    if n < 2 || low >= 64 {
        return;
    }
    let first = keys[0];
    let differ = keys.iter().fold(0u64, |a, &k| a | (k ^ first)) >> low;
    let bits = u64::BITS - differ.leading_zeros();
    if bits == 0 {
        return;
    }
    let passes = bits.div_ceil(11);
    let width = bits.div_ceil(passes);
    let size = 1usize << width;
    let mask = (size - 1) as u64;
    let mut hist = vec![0usize; passes as usize * size];
    for &k in keys.iter() {
        let v = k >> low;
        for p in 0..passes {
            hist[p as usize * size + ((v >> (p * width)) & mask) as usize] += 1;
        }
    }
    let mut tmp = vec![0u64; n];
    for (p, h) in hist.chunks_exact_mut(size).enumerate() {
        if h.contains(&n) {
            continue;
        }
        let mut start = 0;
        for c in h.iter_mut() {
            (*c, start) = (start, start + *c);
        }
        let shift = low + p as u32 * width;
        for &k in keys.iter() {
            let b = ((k >> shift) & mask) as usize;
            tmp[h[b]] = k;
            h[b] += 1;
        }
        std::mem::swap(keys, &mut tmp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn radix_order_is_the_comparison_sorts_when_indices_ascend() {
        // Keys as the vote builds them: three sign-flipped i32 cube indices (clustered, a few
        // far apart and negative) and the ascending point index; also all equal, and empty.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let flip = |c: i32| (c as u32 ^ 0x8000_0000) as u128;
        for n in [0usize, 1, 2, 1000, 20_000] {
            let mut keys: Vec<u128> = (0..n)
                .map(|i| {
                    let far = rng.gen::<f32>() < 0.01;
                    let s = if far { 1_000_000 } else { 300 };
                    let c = [
                        rng.gen_range(-s..s),
                        rng.gen_range(-s..s),
                        rng.gen_range(-8..8),
                    ];
                    (flip(c[0]) << 96) | (flip(c[1]) << 64) | (flip(c[2]) << 32) | i as u128
                })
                .collect();
            let mut want = keys.clone();
            want.sort_unstable();
            sort_upper_96(&mut keys);
            assert_eq!(keys, want, "n = {n}");
        }
        let mut same: Vec<u128> = (0..100u128).map(|i| (7 << 64) | i).collect();
        let want = same.clone();
        sort_upper_96(&mut same);
        assert_eq!(same, want);
    }

    #[test]
    fn groups_are_the_pair_sorts_in_both_widths() {
        // Keys narrow enough to pack with the position in a u64, and wide ones (u128), also
        // all equal and empty: positions and group starts as sorting (key, position) pairs.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for (n, most) in [
            (0usize, 10u128),
            (1, 10),
            (5000, 1 << 20),
            (5000, 1 << 40),
            (3000, 1 << 90),
            (100, 1),
        ] {
            let keys: Vec<u128> = (0..n).map(|_| rng.gen_range(0..most)).collect();
            let (order, starts) = groups(&keys);
            let mut pairs: Vec<(u128, u32)> = (0..n).map(|i| (keys[i], i as u32)).collect();
            pairs.sort_unstable();
            assert_eq!(
                order,
                pairs.iter().map(|p| p.1).collect::<Vec<_>>(),
                "n = {n}"
            );
            let want: Vec<usize> = (0..n)
                .filter(|&k| k == 0 || pairs[k - 1].0 != pairs[k].0)
                .chain([n])
                .collect();
            assert_eq!(starts, want, "n = {n}");
        }
    }

    #[test]
    fn sort_above_orders_by_the_upper_bits_only_and_stably() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for (n, low) in [
            (2usize, 0u32),
            (20_000, 15),
            (20_000, 0),
            (777, 40),
            (10, 63),
        ] {
            let mut keys: Vec<u64> = (0..n).map(|_| rng.gen()).collect();
            let mut want = keys.clone();
            want.sort_by_key(|&k| if low >= 64 { 0 } else { k >> low });
            sort_above(&mut keys, low);
            assert_eq!(keys, want, "n = {n}, low = {low}");
        }
    }
}
