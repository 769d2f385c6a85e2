//! `floor` without a call. The baseline x86-64 target has no rounding
//! instruction (SSE4.1's `roundss`), so `f32::floor` and `f64::floor` are
//! calls into a software floor of about 40 instructions; the camera makes
//! four of them per sample and a texture lookup two. Truncation to an
//! integer and back is three instructions and exact for every value that
//! is not an integer already.

/// `x.floor()`, except that −0 gives +0.
#[inline(always)]
pub fn floor_f32(x: f32) -> f32 {
    // Every f32 of magnitude 2²³ or more is an integer (or ±∞); NaN fails
    // the test and is returned as it is.
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        t - (t > x) as u8 as f32
    } else {
        x
    }
}

/// `x.floor()`, except that −0 gives +0.
#[inline(always)]
pub fn floor_f64(x: f64) -> f64 {
    if x.abs() < 4_503_599_627_370_496.0 {
        let t = x as i64 as f64;
        t - (t > x) as u8 as f64
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same32(a: f32, b: f32) -> bool {
        a == b || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn floor_f32_is_std_floor_up_to_the_sign_of_zero() {
        let specials = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -8_388_609.0,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        for x in specials {
            assert!(same32(floor_f32(x), x.floor()), "{x}");
        }
        // Every 4099th f32 bit pattern, both signs: all exponents, with
        // the values just below and above each integer among them.
        for bits in (0..=u32::MAX).step_by(4099) {
            let x = f32::from_bits(bits);
            assert!(same32(floor_f32(x), x.floor()), "{x:e} ({bits:#x})");
            for y in [x.next_up(), x.next_down()] {
                assert!(same32(floor_f32(y), y.floor()), "{y:e}");
            }
        }
        assert!(floor_f32(-0.0).is_sign_positive());
    }

    #[test]
    fn floor_f64_is_std_floor_up_to_the_sign_of_zero() {
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        for x in [
            0.0,
            -0.0,
            -0.5,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_497.0,
            f64::MAX,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            assert!(same(floor_f64(x), x.floor()), "{x}");
        }
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..2_000_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = f64::from_bits(s);
            for y in [x, x.next_up(), x.next_down()] {
                assert!(same(floor_f64(y), y.floor()), "{y:e}");
            }
        }
        for i in -1000..1000 {
            let x = i as f64 * 0.25;
            assert!(same(floor_f64(x), x.floor()), "{x}");
        }
    }
}
