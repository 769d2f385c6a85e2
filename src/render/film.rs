//! The film keeps sums: per pixel, the filter-weighted sum of sample
//! radiance and the sum of weights, in f64. The image is their quotient,
//! taken at the end, so merging pieces and progressive passes are sums.

use crate::scene::description::FilterKind;
use glam::{DVec3, Vec2, Vec3};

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
fn tent_weights(dx: f32, dy: f32) -> ([f32; TAPS], [f32; TAPS]) {
    let mut wx = [0.0; TAPS];
    let mut wy = [0.0; TAPS];
    for i in 0..TAPS {
        wx[i] = (1.0 - (dx - i as f32).abs()).max(0.0);
        wy[i] = (1.0 - (dy - i as f32).abs()).max(0.0);
    }
    (wx, wy)
}

/// Taps of a Gaussian splat along one axis.
const TAPS: usize = 2 * GAUSSIAN_MARGIN as usize + 1;

/// The Gaussian's weights at offsets `dx`, `dx − 1`, ... and `dy`,
/// `dy − 1`, ... from a sample to consecutive pixel centres:
/// `Filter::eval_1d`'s values, computed in one branch-free loop over
/// both axes (padded to a multiple of four lanes) so that it vectorizes.
#[inline(always)]
fn gaussian_weights(dx: f32, dy: f32) -> ([f32; TAPS], [f32; TAPS]) {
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

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelSums {
    /// Σ w·L
    pub weighted: DVec3,
    /// Σ w
    pub weight: f64,
    /// Σ L (unweighted) and Σ L², over the samples taken in this pixel, for
    /// variance estimates.
    pub sum: DVec3,
    pub sum_sq: DVec3,
    pub count: u64,
}

impl PixelSums {
    pub fn add(&mut self, o: &PixelSums) {
        self.weighted += o.weighted;
        self.weight += o.weight;
        self.sum += o.sum;
        self.sum_sq += o.sum_sq;
        self.count += o.count;
    }
}

/// Light tracing's estimates of one pixel (`integrator::light_tracing`),
/// one per sample index: their sum, the sum of their squares and how many
/// there are. The pixel's value is the camera samples' weighted mean plus
/// the mean of these.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightSums {
    pub sum: DVec3,
    pub sum_sq: DVec3,
    pub batches: u64,
}

impl LightSums {
    pub fn add(&mut self, o: &LightSums) {
        self.sum += o.sum;
        self.sum_sq += o.sum_sq;
        self.batches += o.batches;
    }

    /// The mean of the estimates (zero without any).
    pub fn mean(&self) -> DVec3 {
        if self.batches > 0 {
            self.sum / self.batches as f64
        } else {
            DVec3::ZERO
        }
    }

    /// The variance of `mean`, from the estimates' spread.
    pub fn mean_variance(&self) -> DVec3 {
        if self.batches < 2 {
            return DVec3::ZERO;
        }
        let n = self.batches as f64;
        let mean = self.sum / n;
        (self.sum_sq / n - mean * mean).max(DVec3::ZERO) / (n - 1.0)
    }
}

/// Add a tile's complete pixel sums (`tw` pixels wide, starting at column
/// `x` of `rows`, whose rows are `row_len` pixels long and whose first row
/// is the tile's) to `rows`, a band of a film's rows.
pub fn add_tile_rows(
    rows: &mut [PixelSums],
    row_len: usize,
    x: u32,
    tw: usize,
    sums: &[PixelSums],
) {
    for (r, tile_row) in sums.chunks(tw).enumerate() {
        let start = r * row_len + x as usize;
        for (p, t) in rows[start..start + tw].iter_mut().zip(tile_row) {
            p.add(t);
        }
    }
}

/// Splat sample `l` taken in source pixel `q` at image position `pos` into
/// `sums`, the pixels of the window `(x0, y0, x1, y1)`. `own` says whether
/// `q` lies in the window (its unweighted moments are recorded there).
/// Inlined: called once per sample, the call and its arguments cost as
/// much as the box filter's additions.
#[inline]
pub fn splat(
    filter: Filter,
    sums: &mut [PixelSums],
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    (qx, qy): (u32, u32),
    own: bool,
    pos: Vec2,
    l: Vec3,
) {
    let tw = (x1 - x0) as usize;
    let ld = l.as_dvec3();
    let at = |x: u32, y: u32| (y - y0) as usize * tw + (x - x0) as usize;
    if own {
        let s = &mut sums[at(qx, qy)];
        s.sum += ld;
        s.sum_sq += ld * ld;
        s.count += 1;
    }
    match filter {
        Filter::Box => {
            if own {
                let s = &mut sums[at(qx, qy)];
                s.weighted += ld;
                s.weight += 1.0;
            }
        }
        Filter::Gaussian | Filter::Tent => {
            let m = filter.margin() as i64;
            let lo_x = (qx as i64 - m).max(x0 as i64);
            let hi_x = (qx as i64 + m).min(x1 as i64 - 1);
            let lo_y = (qy as i64 - m).max(y0 as i64);
            let hi_y = (qy as i64 + m).min(y1 as i64 - 1);
            // The row and column weights once per sample, not once per
            // pixel: the exponentials were most of a Gaussian splat's cost.
            let (dx, dy) = (pos.x - (lo_x as f32 + 0.5), pos.y - (lo_y as f32 + 0.5));
            let (wx, wys) = if filter == Filter::Tent {
                tent_weights(dx, dy)
            } else {
                gaussian_weights(dx, dy)
            };
            for (&wy, y) in wys.iter().zip(lo_y..=hi_y) {
                if wy == 0.0 {
                    continue;
                }
                for (&wxi, x) in wx.iter().zip(lo_x..=hi_x) {
                    let w = wy * wxi;
                    if w == 0.0 {
                        continue;
                    }
                    let s = &mut sums[at(x as u32, y as u32)];
                    s.weighted += ld * w as f64;
                    s.weight += w as f64;
                }
            }
        }
    }
}

/// A rectangle of film: the whole image, or a tile with the margin its
/// filter reaches into.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    /// The window this film covers in image pixels: [x0, x1) × [y0, y1).
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
    pub pixels: Vec<PixelSums>,
    /// Light tracing's sums, pixel by pixel as `pixels`; empty where the
    /// render traced no light (a scene without the class costs nothing).
    pub light: Vec<LightSums>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Self {
        Self::window(width, height, 0, 0, width, height)
    }

    pub fn window(width: u32, height: u32, x0: u32, y0: u32, x1: u32, y1: u32) -> Self {
        let n = ((x1 - x0) * (y1 - y0)) as usize;
        Film {
            width,
            height,
            x0,
            y0,
            x1,
            y1,
            pixels: vec![PixelSums::default(); n],
            light: Vec::new(),
        }
    }

    fn index(&self, x: u32, y: u32) -> usize {
        ((y - self.y0) * (self.x1 - self.x0) + (x - self.x0)) as usize
    }

    /// Light tracing's sums of pixel `i` (of `pixels`), zero where none.
    pub fn light_at(&self, i: usize) -> LightSums {
        self.light.get(i).copied().unwrap_or_default()
    }

    /// Light tracing's sums, made (zero) if the film has none yet.
    pub fn light_mut(&mut self) -> &mut [LightSums] {
        if self.light.is_empty() {
            self.light = vec![LightSums::default(); self.pixels.len()];
        }
        &mut self.light
    }

    /// Add another film's sums (a tile, a pass, a piece) into this one.
    pub fn merge(&mut self, other: &Film) {
        for y in other.y0.max(self.y0)..other.y1.min(self.y1) {
            for x in other.x0.max(self.x0)..other.x1.min(self.x1) {
                let (j, i) = (other.index(x, y), self.index(x, y));
                let o = other.pixels[j];
                self.pixels[i].add(&o);
                if !other.light.is_empty() {
                    let l = other.light[j];
                    self.light_mut()[i].add(&l);
                }
            }
        }
    }

    /// The relMSE the image is expected to have against the converged one,
    /// estimated from each pixel's sample variance: the mean over pixels
    /// and channels of Var[L]/n / (mean² + 0.01) (the `render compare`
    /// relMSE's form). Box-filter exact for independent samples; for wider
    /// filters, an estimate. Stratified (Sobol') samples have the same
    /// per-sample variance but a mean closer to the truth, so for them this
    /// overstates the error of smooth and edge pixels (up to 6.4× on the
    /// scenes here at 64 spp). With fireflies it understates any sampler's
    /// error, as a firefly raises the mean it is relative to.
    /// render::convergence estimates Sobol' renders' error instead.
    pub fn estimated_relmse(&self) -> f64 {
        let mut acc = 0.0;
        let mut n = 0usize;
        for (i, p) in self.pixels.iter().enumerate() {
            if p.count < 2 {
                return f64::INFINITY;
            }
            let c = p.count as f64;
            let mean = p.sum / c;
            let var = (p.sum_sq / c - mean * mean).max(glam::DVec3::ZERO) * (c / (c - 1.0));
            // Light tracing's share, independent of the camera samples'.
            let l = self.light_at(i);
            let (lm, lv) = (l.mean(), l.mean_variance());
            for k in 0..3 {
                let m = mean[k] + lm[k];
                acc += (var[k] / c + lv[k]) / (m * m + 0.01);
            }
            n += 3;
        }
        if n == 0 {
            f64::INFINITY
        } else {
            acc / n as f64
        }
    }

    /// The image: weighted sums over weights, row 0 at the top.
    pub fn develop(&self) -> Vec<Vec3> {
        self.pixels
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let camera = if s.weight > 0.0 {
                    s.weighted / s.weight
                } else {
                    DVec3::ZERO
                };
                (camera + self.light_at(i).mean()).as_vec3()
            })
            .collect()
    }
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

    #[test]
    fn tent_splats_are_the_tent_and_sum_to_one() {
        // Mitsuba's tent: 1 − |d| within one pixel, so a sample anywhere
        // adds weights summing to 1 over the pixels around it, and the
        // weight of a pixel is the tent at its centre.
        let f = Filter::Tent;
        assert_eq!(
            (f.eval_1d(0.0), f.eval_1d(0.25), f.eval_1d(-1.0)),
            (1.0, 0.75, 0.0)
        );
        let mut sums = vec![PixelSums::default(); 25];
        for k in 0..64 {
            let pos = Vec2::new(2.0 + (k % 8) as f32 / 8.0, 2.0 + (k / 8) as f32 / 8.0);
            let before: f64 = sums.iter().map(|s| s.weight).sum();
            splat(f, &mut sums, (0, 0, 5, 5), (2, 2), true, pos, Vec3::ONE);
            let added: f64 = sums.iter().map(|s| s.weight).sum::<f64>() - before;
            assert!((added - 1.0).abs() < 1e-6, "{pos}: {added}");
        }
        // Nothing reaches past the neighbours.
        for (i, s) in sums.iter().enumerate() {
            let (x, y) = (i % 5, i / 5);
            assert_eq!(
                s.weight > 0.0,
                (1..=3).contains(&x) && (1..=3).contains(&y),
                "{x},{y}"
            );
        }
    }

    #[test]
    fn splats_reach_two_pixels_and_respect_the_window() {
        let f = Filter::Gaussian;
        let mut sums = vec![PixelSums::default(); 8 * 8];
        // A sample in pixel (4, 4) near its left edge reaches pixel 2.
        splat(
            f,
            &mut sums,
            (0, 0, 8, 8),
            (4, 4),
            true,
            Vec2::new(4.05, 4.5),
            Vec3::ONE,
        );
        assert!(sums[4 * 8 + 2].weight > 0.0);
        assert_eq!(sums[4 * 8 + 7].weight, 0.0);
        assert_eq!(sums[4 * 8 + 4].count, 1);
        assert_eq!(sums[4 * 8 + 3].count, 0);
        // From outside the window (a margin pixel) it adds weight, no moments.
        let mut win = vec![PixelSums::default(); 4 * 4];
        splat(
            f,
            &mut win,
            (4, 4, 8, 8),
            (3, 5),
            false,
            Vec2::new(3.9, 5.5),
            Vec3::ONE,
        );
        assert!(win[4].weight > 0.0);
        assert!(win.iter().all(|p| p.count == 0));
    }
}
