//! The film keeps sums: per pixel, the filter-weighted sum of sample
//! radiance and the sum of weights, in f64. The image is their quotient,
//! taken at the end, so merging pieces and progressive passes are sums.

use crate::scene::description::FilterKind;
use glam::{DVec3, Vec2, Vec3};

/// Mitsuba's `gaussian` rfilter: σ = 0.5 px, truncated at 2 px and shifted
/// to reach zero there.
const GAUSSIAN_SIGMA: f32 = 0.5;
const GAUSSIAN_RADIUS: f32 = 2.0;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    Box,
    Gaussian,
}

impl From<FilterKind> for Filter {
    fn from(k: FilterKind) -> Self {
        match k {
            FilterKind::Box => Filter::Box,
            FilterKind::Gaussian => Filter::Gaussian,
        }
    }
}

impl Filter {
    /// How many pixels beyond its own a sample reaches.
    pub fn margin(self) -> u32 {
        match self {
            Filter::Box => 0,
            Filter::Gaussian => (GAUSSIAN_RADIUS - 0.5).ceil() as u32,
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
                let edge = (-GAUSSIAN_RADIUS * GAUSSIAN_RADIUS / s2).exp();
                if d.abs() >= GAUSSIAN_RADIUS {
                    0.0
                } else {
                    ((-d * d / s2).exp() - edge).max(0.0)
                }
            }
        }
    }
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
        }
    }

    fn index(&self, x: u32, y: u32) -> usize {
        ((y - self.y0) * (self.x1 - self.x0) + (x - self.x0)) as usize
    }

    /// Add a sample taken in pixel (px, py) at image position `pos`.
    pub fn add_sample(&mut self, filter: Filter, px: u32, py: u32, pos: Vec2, l: Vec3) {
        let ld = l.as_dvec3();
        {
            let i = self.index(px, py);
            let s = &mut self.pixels[i];
            s.sum += ld;
            s.sum_sq += ld * ld;
            s.count += 1;
        }
        match filter {
            Filter::Box => {
                let i = self.index(px, py);
                let s = &mut self.pixels[i];
                s.weighted += ld;
                s.weight += 1.0;
            }
            Filter::Gaussian => {
                let m = filter.margin() as i64;
                let lo_x = (px as i64 - m).max(self.x0 as i64);
                let hi_x = (px as i64 + m).min(self.x1 as i64 - 1);
                let lo_y = (py as i64 - m).max(self.y0 as i64);
                let hi_y = (py as i64 + m).min(self.y1 as i64 - 1);
                for y in lo_y..=hi_y {
                    let wy = filter.eval_1d(pos.y - (y as f32 + 0.5));
                    if wy == 0.0 {
                        continue;
                    }
                    for x in lo_x..=hi_x {
                        let w = wy * filter.eval_1d(pos.x - (x as f32 + 0.5));
                        if w == 0.0 {
                            continue;
                        }
                        let i = self.index(x as u32, y as u32);
                        let s = &mut self.pixels[i];
                        s.weighted += ld * w as f64;
                        s.weight += w as f64;
                    }
                }
            }
        }
    }

    /// Add another film's sums (a tile, a pass, a piece) into this one.
    pub fn merge(&mut self, other: &Film) {
        for y in other.y0.max(self.y0)..other.y1.min(self.y1) {
            for x in other.x0.max(self.x0)..other.x1.min(self.x1) {
                let o = other.pixels[other.index(x, y)];
                let i = self.index(x, y);
                let s = &mut self.pixels[i];
                s.weighted += o.weighted;
                s.weight += o.weight;
                s.sum += o.sum;
                s.sum_sq += o.sum_sq;
                s.count += o.count;
            }
        }
    }

    /// The image: weighted sums over weights, row 0 at the top.
    pub fn develop(&self) -> Vec<Vec3> {
        self.pixels
            .iter()
            .map(|s| {
                if s.weight > 0.0 {
                    (s.weighted / s.weight).as_vec3()
                } else {
                    Vec3::ZERO
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn a_tile_with_its_margin_catches_every_weight() {
        let f = Filter::Gaussian;
        let m = f.margin();
        let mut whole = Film::new(16, 16);
        let mut tile = Film::window(16, 16, 4 - m, 4 - m, 8 + m, 8 + m);
        let mut i = 0u32;
        for y in 4..8 {
            for x in 4..8 {
                i += 1;
                let pos = Vec2::new(
                    x as f32 + (i % 7) as f32 / 7.0,
                    y as f32 + (i % 5) as f32 / 5.0,
                );
                let l = Vec3::new(i as f32, 1.0, 0.5);
                whole.add_sample(f, x, y, pos, l);
                tile.add_sample(f, x, y, pos, l);
            }
        }
        let mut merged = Film::new(16, 16);
        merged.merge(&tile);
        assert_eq!(merged.pixels, whole.pixels);
        // A sample near a pixel's edge reaches two pixels over.
        assert!(whole.pixels[4 * 16 + 2].weight > 0.0);
    }
}
