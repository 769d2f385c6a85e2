//! Sine and cosine of the angles the samplers make (a disk's polar angle,
//! an azimuth 2πu), inline and without branches.
//!
//! glibc's `sinf`/`cosf` are calls the compiler cannot inline or vectorize:
//! the eight-lane kernels called them sixteen times per eight vertices.
//! These are plain f32 arithmetic (Cody–Waite reduction by π/2, Cephes'
//! minimax polynomials on [−π/4, π/4]), so a loop over lanes vectorizes, and
//! they round the same in the scalar and the AVX2 builds (IEEE operations,
//! no fused multiply-adds).

/// π/2 in three parts whose products with the small quadrant counts used
/// here are exact (Cephes' DP1..DP3, doubled).
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_513e-4;
const PIO2_3: f32 = 7.549_79e-8;

/// 1.5 · 2²³: adding and subtracting it rounds an f32 of magnitude below
/// 2²² to the nearest integer (ties to even) without `roundf`, which the
/// baseline x86-64 target has no instruction for.
const ROUND: f32 = 12_582_912.0;

/// (sin θ, cos θ) for |θ| ≤ 8, each within 1.5e-7 of the exact value (a
/// test checks it on a dense grid). Outside that range the reduction loses
/// accuracy; no caller goes there (their angles lie in [−π, 2π]).
#[inline(always)]
pub fn sin_cos(theta: f32) -> (f32, f32) {
    let q = (theta * std::f32::consts::FRAC_2_PI + ROUND) - ROUND;
    let a = ((theta - q * PIO2_1) - q * PIO2_2) - q * PIO2_3;
    let z = a * a;
    let s = a + a * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    // θ = qπ/2 + a: rotate (sin a, cos a) by q quarter turns.
    let k = q as i32 as u32;
    let (s, c) = if k & 1 == 1 { (c, s) } else { (s, c) };
    let sin = f32::from_bits(s.to_bits() ^ ((k & 2) << 30));
    let cos = f32::from_bits(c.to_bits() ^ ((k.wrapping_add(1) & 2) << 30));
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_exact_sine_and_cosine_over_its_range() {
        let n = 2_000_000;
        let mut worst = 0.0f64;
        for i in 0..=n {
            let theta = -8.0 + 16.0 * i as f32 / n as f32;
            let (s, c) = sin_cos(theta);
            let t = theta as f64;
            worst = worst.max((s as f64 - t.sin()).abs());
            worst = worst.max((c as f64 - t.cos()).abs());
        }
        // 9.2e-8 measured: the f32 rounding of the result and an ulp or so.
        assert!(worst < 1.5e-7, "worst error {worst:e}");
    }

    #[test]
    fn is_exact_where_the_answer_is_simple_and_odd_even_as_it_should_be() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        for i in 0..10_000 {
            let theta = i as f32 * 7.9e-4;
            let (s, c) = sin_cos(theta);
            let (sm, cm) = sin_cos(-theta);
            assert_eq!((sm, cm), (-s, c), "at {theta}");
            assert!(((s * s + c * c) as f64 - 1.0).abs() < 6e-7, "at {theta}");
        }
    }

    #[test]
    fn every_quadrant_has_its_signs() {
        use std::f32::consts::PI;
        for (theta, sin, cos) in [
            (PI / 4.0, 1.0, 1.0),
            (3.0 * PI / 4.0, 1.0, -1.0),
            (5.0 * PI / 4.0, -1.0, -1.0),
            (7.0 * PI / 4.0, -1.0, 1.0),
            (-PI / 4.0, -1.0, 1.0),
            (-3.0 * PI / 4.0, -1.0, -1.0),
        ] {
            let (s, c) = sin_cos(theta);
            let h = std::f32::consts::FRAC_1_SQRT_2;
            assert!(
                (s - sin * h).abs() < 3e-7 && (c - cos * h).abs() < 3e-7,
                "at {theta}: {s} {c}"
            );
        }
    }
}
