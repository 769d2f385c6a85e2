//! The pixel reconstruction filters (Mitsuba's `box`, `gaussian` and
//! `tent` rfilters): a sample's weight in the pixels around it, for the
//! film's splats and the light tracer's.

use crate::settings::FilterKind;

/// Mitsuba's `gaussian` rfilter: σ = 0.5 px, truncated at 2 px and shifted
/// to reach zero there.
const GAUSSIAN_SIGMA: f32 = 0.5;
const GAUSSIAN_RADIUS: f32 = 2.0;
/// How many pixels beyond its own a Gaussian splat reaches.
const GAUSSIAN_MARGIN: u32 = 2;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    Box,
    Gaussian,
    /// Mitsuba's `tent` rfilter: 1 − |d| out to radius 1 px, per axis.
    Tent,
}

impl From<FilterKind> for Filter {
    fn from(k: FilterKind) -> Self {
        match k {
            FilterKind::Box => Filter::Box,
            FilterKind::Gaussian => Filter::Gaussian,
            FilterKind::Tent => Filter::Tent,
        }
    }
}

impl Filter {
    /// How many pixels beyond its own a sample reaches.
    pub fn margin(self) -> u32 {
        match self {
            Filter::Box => 0,
            Filter::Gaussian => GAUSSIAN_MARGIN,
            Filter::Tent => 1,
        }
    }

    /// The 1D filter weight at offset `d` pixels from a pixel centre.
    pub fn eval_1d(self, d: f32) -> f32 {
        match self {
            Filter::Box => {
                if (-0.5..0.5).contains(&d) {
                    1.0
                } else {
                    0.0
                }
            }
            Filter::Gaussian => {
                let s2 = 2.0 * GAUSSIAN_SIGMA * GAUSSIAN_SIGMA;
                let edge = exp_neg(-GAUSSIAN_RADIUS * GAUSSIAN_RADIUS / s2);
                if d.abs() >= GAUSSIAN_RADIUS {
                    0.0
                } else {
                    (exp_neg(-d * d / s2) - edge).max(0.0)
                }
            }
            Filter::Tent => (1.0 - d.abs()).max(0.0),
        }
    }
}

/// The tent's weights at the offsets `gaussian_weights` takes.
#[inline(always)]
pub(crate) fn tent_weights(dx: f32, dy: f32) -> ([f32; TAPS], [f32; TAPS]) {
    let mut wx = [0.0; TAPS];
    let mut wy = [0.0; TAPS];
    for i in 0..TAPS {
        wx[i] = (1.0 - (dx - i as f32).abs()).max(0.0);
        wy[i] = (1.0 - (dy - i as f32).abs()).max(0.0);
    }
    (wx, wy)
}

/// Taps of a Gaussian splat along one axis.
pub(crate) const TAPS: usize = 2 * GAUSSIAN_MARGIN as usize + 1;

/// The Gaussian's weights at offsets `dx`, `dx − 1`, ... and `dy`,
/// `dy − 1`, ... from a sample to consecutive pixel centres:
/// `Filter::eval_1d`'s values, computed in one branch-free loop over
/// both axes (padded to a multiple of four lanes) so that it vectorizes.
#[inline(always)]
pub(crate) fn gaussian_weights(dx: f32, dy: f32) -> ([f32; TAPS], [f32; TAPS]) {
    const LANES: usize = (2 * TAPS).div_ceil(4) * 4;
    let s2 = 2.0 * GAUSSIAN_SIGMA * GAUSSIAN_SIGMA;
    let edge = exp_neg(-GAUSSIAN_RADIUS * GAUSSIAN_RADIUS / s2);
    let mut d = [GAUSSIAN_RADIUS; LANES];
    for i in 0..TAPS {
        d[i] = dx - i as f32;
        d[TAPS + i] = dy - i as f32;
    }
    let mut w = [0.0f32; LANES];
    for (w, &d) in w.iter_mut().zip(&d) {
        let v = (exp_neg(-d * d / s2) - edge).max(0.0);
        *w = if d.abs() < GAUSSIAN_RADIUS { v } else { 0.0 };
    }
    let mut wx = [0.0; TAPS];
    let mut wy = [0.0; TAPS];
    wx.copy_from_slice(&w[..TAPS]);
    wy.copy_from_slice(&w[TAPS..2 * TAPS]);
    (wx, wy)
}

/// 1.5 · 2²³: adding and subtracting it rounds an f32 of magnitude below
/// 2²² to the nearest integer without `roundf`.
const ROUND: f32 = 12_582_912.0;

/// e^x for x in [−87, 0], within 2 ulp (a test checks it on a dense grid).
/// Inline f32 arithmetic (Cody–Waite reduction by ln 2, Cephes' minimax
/// polynomial), where glibc's `expf` is a call: the Gaussian splat needs
/// ten of them per sample, and as calls they were a tenth of the render's
/// time on a simple scene.
#[inline(always)]
fn exp_neg(x: f32) -> f32 {
    let x = x.max(-87.0);
    let n = (x * std::f32::consts::LOG2_E + ROUND) - ROUND;
    // ln 2 in two parts; n·0.693359375 is exact for |n| < 2^15.
    let r = (x - n * 0.693_359_4) - n * -2.121_944_4e-4;
    let p = 1.987_569_1e-4;
    let p = p * r + 1.398_199_9e-3;
    let p = p * r + 8.333_452e-3;
    let p = p * r + 4.166_579_6e-2;
    let p = p * r + 1.666_666_5e-1;
    let p = p * r + 0.5;
    let e = p * (r * r) + r + 1.0;
    // 2^n from its exponent bits: n ∈ [−126, 0] here, a normal float.
    e * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_neg_is_within_two_ulp_of_exp() {
        let mut worst = 0.0f64;
        for i in 0..=870_000 {
            let x = -(i as f32) * 1e-4;
            let exact = (x as f64).exp();
            let ulp = (exact as f32).abs() * f32::EPSILON;
            worst = worst.max((exp_neg(x) as f64 - exact).abs() / ulp as f64);
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
        assert_eq!(exp_neg(0.0), 1.0);
    }

    #[test]
    fn gaussian_weights_are_the_filter_at_each_offset() {
        for k in 0..=4000 {
            let d = -2.5 + k as f32 * 1e-3;
            let (wx, wy) = gaussian_weights(d, 0.7 - d);
            for i in 0..TAPS {
                let f = |d: f32| Filter::Gaussian.eval_1d(d - i as f32);
                assert_eq!(wx[i], f(d), "d {d}, i {i}");
                assert_eq!(wy[i], f(0.7 - d), "d {}, i {i}", 0.7 - d);
            }
        }
    }

    #[test]
    fn the_margin_covers_the_radius() {
        assert_eq!(GAUSSIAN_MARGIN, (GAUSSIAN_RADIUS - 0.5).ceil() as u32);
    }

    #[test]
    fn gaussian_matches_mitsuba_shape() {
        let f = Filter::Gaussian;
        let edge = (-8.0f32).exp();
        assert!((f.eval_1d(0.0) - (1.0 - edge)).abs() < 1e-6);
        assert!((f.eval_1d(0.5) - ((-0.5f32).exp() - edge)).abs() < 1e-6);
        assert_eq!(f.eval_1d(2.0), 0.0);
        assert_eq!(f.eval_1d(-2.5), 0.0);
    }
}
