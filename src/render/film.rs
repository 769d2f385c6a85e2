//! The film keeps sums: per pixel, the filter-weighted sum of sample
//! radiance and the sum of weights, in f64. The image is their quotient,
//! taken at the end, so merging pieces and progressive passes are sums.

pub use crate::sampling::filter::Filter;
use crate::sampling::filter::{gaussian_weights, tent_weights};
use glam::{DVec3, Vec2, Vec3};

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
    /// and channels of Var\[L\]/n / (mean² + 0.01) (the `render compare`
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
