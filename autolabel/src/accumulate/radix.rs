//! A stable sort of `u128` keys by their upper 96 bits: an LSD radix sort over those 12
//! bytes, skipping every byte that all keys share (the vote's cube indices, offset by their
//! least value per axis, differ in their two low bytes). It replaces a comparison sort of the vote's cube keys
//! (`(x, y, z, index)` in 32 bits each) with the same result: the indices in the low 32 bits
//! are ascending in the input, so keeping equal cubes in input order is the full key's order.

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
}
