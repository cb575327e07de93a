//! Floors to integers without a call to libm (baseline x86-64 has no rounding instruction):
//! the lattice indices of the vote ([`super::vote`]) and the temporal vote
//! ([`super::temporal`]), computed for every point of a window.

/// `t.floor() as i32` for every `f32` (saturating, NaN to 0).
#[inline]
pub fn floor_i32(t: f32) -> i32 {
    let i = t as i32;
    if (i as f32) > t {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// `t.floor() as i64` for every `f64` (saturating, NaN to 0).
#[inline]
pub fn floor_i64(t: f64) -> i64 {
    let i = t as i64;
    if (i as f64) > t {
        i.saturating_sub(1)
    } else {
        i
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_i32_is_floor() {
        let vals = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999,
            -2.999,
            1e9,
            -1e9,
            3e9,
            -3e9,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            1e-40,
            -1e-40,
        ];
        for v in vals {
            assert_eq!(floor_i32(v), v.floor() as i32, "{v}");
        }
    }

    #[test]
    fn floor_i64_is_floor() {
        let vals = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            -1.0,
            2.999,
            -2.999,
            1e15,
            -1e15,
            1e19,
            -1e19,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1e-310,
            -1e-310,
        ];
        for v in vals {
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
    }
}
