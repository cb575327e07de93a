//! A stable integer sort: the grouping of points by lattice cube in the vote
//! ([`super::vote`]) and the temporal vote ([`super::temporal`]) sorts one key per point.
//! [`groups`] packs each point's key with its position into one integer (a `u64` where both
//! fit, else a `u128`) and sorts it by the key's bits alone ([`sort_above`]: a
//! least-significant-digit radix sort over the bits in which keys differ, in digits of up
//! to 11 bits), which is the order of sorting `(key, position)` pairs.

use std::ops::{BitOr, BitXor, Shl, Shr};

/// An unsigned integer [`sort_above`] sorts (`u64`, `u128`).
pub trait Key:
    Copy
    + Default
    + Eq
    + BitOr<Output = Self>
    + BitXor<Output = Self>
    + Shl<u32, Output = Self>
    + Shr<u32, Output = Self>
{
    /// Width in bits.
    const BITS: u32;
    /// Leading zero bits.
    fn zeros(self) -> u32;
    /// The low bits (as many as a `usize` holds).
    fn low(self) -> usize;
    /// The low bits of `v` (as many as the type holds).
    fn from_u128(v: u128) -> Self;
}

macro_rules! key {
    ($t:ty) => {
        impl Key for $t {
            const BITS: u32 = <$t>::BITS;
            fn zeros(self) -> u32 {
                self.leading_zeros()
            }
            fn low(self) -> usize {
                self as usize
            }
            fn from_u128(v: u128) -> Self {
                v as $t
            }
        }
    };
}

key!(u64);
key!(u128);

/// Points `0..keys.len()` grouped by their keys: the positions in the order of their keys
/// (equal keys in position order) and where each group of equal keys starts (plus the end).
/// Keys and positions together must fit 128 bits.
pub fn groups<K: Copy + Into<u128>>(keys: &[K]) -> (Vec<u32>, Vec<usize>) {
    let n = keys.len();
    let most = keys.iter().map(|&k| k.into()).max().unwrap_or(0);
    let pos_bits = usize::BITS - n.saturating_sub(1).leading_zeros();
    let key_bits = u128::BITS - most.leading_zeros();
    assert!(
        key_bits + pos_bits <= 128 && n <= u32::MAX as usize,
        "key or count out of range"
    );
    if key_bits + pos_bits <= 64 {
        grouped::<u64, K>(keys, pos_bits)
    } else {
        grouped::<u128, K>(keys, pos_bits)
    }
}

/// [`groups`] with each key packed above its position's `pos_bits` bits in one `T`.
fn grouped<T: Key, K: Copy + Into<u128>>(keys: &[K], pos_bits: u32) -> (Vec<u32>, Vec<usize>) {
    let n = keys.len();
    let mut packed: Vec<T> = keys
        .iter()
        .enumerate()
        .map(|(i, &k)| T::from_u128((k.into() << pos_bits) | i as u128))
        .collect();
    sort_above(&mut packed, pos_bits);
    let pos_mask = (1usize << pos_bits).wrapping_sub(1);
    let mut starts: Vec<usize> = (0..n)
        .filter(|&k| k == 0 || packed[k - 1] >> pos_bits != packed[k] >> pos_bits)
        .collect();
    starts.push(n);
    let order = packed.iter().map(|k| (k.low() & pos_mask) as u32).collect();
    (order, starts)
}

/// Sort `keys` by their bits `low..`, keys equal there keeping their order: LSD radix over
/// the bits in which some keys differ, in equal digits of at most 11 bits.
pub fn sort_above<T: Key>(keys: &mut Vec<T>, low: u32) {
    let n = keys.len();
    if n < 2 || low >= T::BITS {
        return;
    }
    let first = keys[0];
    let differ = keys.iter().fold(T::default(), |a, &k| a | (k ^ first)) >> low;
    let bits = T::BITS - differ.zeros();
    if bits == 0 {
        return;
    }
    let passes = bits.div_ceil(11);
    let width = bits.div_ceil(passes);
    let size = 1usize << width;
    let mask = size - 1;
    let mut hist = vec![0usize; passes as usize * size];
    for &k in keys.iter() {
        let v = k >> low;
        for p in 0..passes {
            hist[p as usize * size + ((v >> (p * width)).low() & mask)] += 1;
        }
    }
    let mut tmp = vec![T::default(); n];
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
            let b = (k >> shift).low() & mask;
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
            sort_above(&mut keys, 32);
            assert_eq!(keys, want, "n = {n}");
        }
        let mut same: Vec<u128> = (0..100u128).map(|i| (7 << 64) | i).collect();
        let want = same.clone();
        sort_above(&mut same, 32);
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
            // The same keys in a u128's high half, sorted by the same bits: the same order.
            let mut wide: Vec<u128> = keys.iter().rev().map(|&k| u128::from(k) << 64).collect();
            let mut want_wide = wide.clone();
            want_wide.sort_by_key(|&k| k >> (64 + low));
            sort_above(&mut wide, 64 + low);
            assert_eq!(wide, want_wide, "u128, n = {n}, low = {low}");
            assert_eq!(keys, want, "n = {n}, low = {low}");
        }
    }
}
