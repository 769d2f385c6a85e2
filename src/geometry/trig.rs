//! Sine and cosine of angles given in turns, for sampling directions.
//!
//! Every direction a sampler draws takes a sine and cosine of an angle
//! that is a uniform number times 2π (or π/4 on the concentric disk).
//! libm's `sincosf` reduces any argument, is a call, and was 2.7% of a
//! Cornell box render; here the argument is a fraction of a turn, which
//! reduces exactly to a quarter turn either side of zero, where short
//! Taylor polynomials are accurate to 1e-7 (f32 rounding dominates).

use std::f32::consts::TAU;

/// (sin 2πx, cos 2πx) for |x| ≤ 1, within 2.5e-7 of the exact values
/// (about 4 ulps of 1; libm is within one, which sampling does not need:
/// a direction off by 2.5e-7 radians).
#[inline]
pub fn sin_cos_turns(x: f32) -> (f32, f32) {
    // r in [−1/2, 1/2] turns: exact (Sterbenz), as is the mirroring of
    // |r| > 1/4 about ±1/2 (sin kept, cos negated).
    let r = x - x.round();
    let mirror = r.abs() > 0.25;
    let r = if mirror { 0.5f32.copysign(r) - r } else { r };
    let a = r * TAU;
    let a2 = a * a;
    // Taylor to a¹¹ and a¹²: the first omitted terms at |a| = π/2 are
    // 6e-8 and 6e-9.
    let s = a
        * (1.0
            + a2 * (-1.0 / 6.0
                + a2 * (1.0 / 120.0
                    + a2 * (-1.0 / 5040.0 + a2 * (1.0 / 362_880.0 + a2 * (-1.0 / 39_916_800.0))))));
    let c = 1.0
        + a2 * (-0.5
            + a2 * (1.0 / 24.0
                + a2 * (-1.0 / 720.0
                    + a2 * (1.0 / 40_320.0
                        + a2 * (-1.0 / 3_628_800.0 + a2 * (1.0 / 479_001_600.0))))));
    (s, if mirror { -c } else { c })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_f64_sine_and_cosine_over_two_turns() {
        let mut worst = 0.0f64;
        let n = 1 << 21;
        for k in -n..=n {
            let x = k as f32 / n as f32;
            let (s, c) = sin_cos_turns(x);
            let a = x as f64 * std::f64::consts::TAU;
            worst = worst
                .max((s as f64 - a.sin()).abs())
                .max((c as f64 - a.cos()).abs());
        }
        assert!(worst < 2.5e-7, "{worst}");
        assert_eq!(sin_cos_turns(0.0), (0.0, 1.0));
        assert_eq!(sin_cos_turns(0.5).1, -1.0);
    }

    #[test]
    fn unit_length_and_never_beyond_one() {
        for k in -100_000..=100_000 {
            let (s, c) = sin_cos_turns(k as f32 / 100_000.0);
            assert!((s * s + c * c - 1.0).abs() < 1e-6);
            assert!(s.abs() <= 1.0 && c.abs() <= 1.0, "{k}: {s} {c}");
        }
    }
}
