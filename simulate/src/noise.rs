//! Counter-based pseudo-random numbers and value noise.
//!
//! Everything random in a frame is a pure function of `(seed, stream, counter)`, so frames can
//! be generated in any order, on any number of threads, and give byte-identical outputs.

/// `x.floor()` without a libm call (x86-64 without SSE4.1 has no rounding instruction);
/// exact for `|x| < 2^52`.
#[inline(always)]
pub fn floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// SplitMix64 finaliser: a bijective 64-bit mix.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A key from a seed and up to three counters.
#[inline]
pub fn key(seed: u64, a: u64, b: u64, c: u64) -> u64 {
    mix64(mix64(mix64(seed ^ 0x5851_F42D_4C95_7F2D).wrapping_add(a)).wrapping_add(b))
        .wrapping_add(c)
}

/// A uniform number in `[0, 1)` from a key.
#[inline]
pub fn uniform(k: u64) -> f64 {
    (mix64(k) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal number from a key (Box-Muller on two derived uniforms).
#[inline]
pub fn normal(k: u64) -> f64 {
    let u1 = uniform(k).max(1e-300);
    let u2 = uniform(k ^ 0xA5A5_A5A5_5A5A_5A5A);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Hash of an integer lattice point to `[-1, 1]`.
#[inline]
fn lattice(seed: u64, ix: i64, iy: i64) -> f64 {
    let h =
        mix64(seed ^ mix64((ix as u64).wrapping_mul(0x9E37_79B9) ^ (iy as u64).wrapping_shl(32)));
    (h >> 11) as f64 * (2.0 / (1u64 << 53) as f64) - 1.0
}

/// Smooth 2D value noise in `[-1, 1]` with unit lattice spacing (C1 continuous).
#[inline]
pub fn value2(seed: u64, x: f64, y: f64) -> f64 {
    let (fx, fy) = (floor(x), floor(y));
    let (ix, iy) = (fx as i64, fy as i64);
    let (tx, ty) = (x - fx, y - fy);
    let sx = tx * tx * (3.0 - 2.0 * tx);
    let sy = ty * ty * (3.0 - 2.0 * ty);
    let a = lattice(seed, ix, iy);
    let b = lattice(seed, ix + 1, iy);
    let c = lattice(seed, ix, iy + 1);
    let d = lattice(seed, ix + 1, iy + 1);
    let ab = a + (b - a) * sx;
    let cd = c + (d - c) * sx;
    ab + (cd - ab) * sy
}

/// Two-octave fractal value noise in about `[-1, 1]`; `scale` is the coarse wavelength, metres.
#[inline]
pub fn fbm2(seed: u64, x: f64, y: f64, scale: f64) -> f64 {
    let (u, v) = (x / scale, y / scale);
    (value2(seed, u, v) * 2.0 + value2(seed ^ 0x1234_5678, u * 2.7, v * 2.7)) / 3.0
}

/// 3D hash of a position quantised to `cell` metres, in `[0, 1)` (per-texel speckle).
#[inline]
pub fn speckle3(seed: u64, p: [f64; 3], cell: f64) -> f64 {
    let q = |c: f64| floor(c / cell) as i64 as u64;
    uniform(key(seed, q(p[0]), q(p[1]), q(p[2])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_and_normal_moments() {
        let n = 20000;
        let (mut s, mut s2, mut m) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let u = uniform(key(7, i, 0, 0));
            assert!((0.0..1.0).contains(&u));
            m += u;
            let z = normal(key(7, i, 1, 0));
            s += z;
            s2 += z * z;
        }
        let n = n as f64;
        // Standard errors: mean of U(0,1) 0.002, of N(0,1) 0.007, variance 0.01.
        assert!((m / n - 0.5).abs() < 0.01);
        assert!((s / n).abs() < 0.03);
        assert!((s2 / n - 1.0).abs() < 0.05);
    }

    #[test]
    fn fast_floor_matches_std() {
        for i in -2000..2000 {
            let x = i as f64 * 0.37 + 0.001 * (i % 7) as f64;
            assert_eq!(floor(x), x.floor(), "{x}");
        }
        for x in [-1.0, 0.0, 1.0, -0.5, 0.5, -1e-12, 1e15 + 0.5, -3.0] {
            assert_eq!(floor(x), x.floor(), "{x}");
        }
    }

    #[test]
    fn value_noise_is_continuous_and_bounded() {
        let mut prev = value2(3, 0.0, 0.3);
        for i in 1..5000 {
            let x = i as f64 * 0.001;
            let v = value2(3, x, 0.3);
            assert!((-1.0..=1.0).contains(&v));
            // Slope of smoothstep-interpolated lattice noise is at most 1.5 * 2 per unit.
            assert!((v - prev).abs() <= 3.0 * 0.001 + 1e-12);
            prev = v;
        }
    }
}
