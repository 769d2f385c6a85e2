//! Random numbers as a function of (seed, pixel, sample index, dimension).
//!
//! No generator state crosses pixels or threads: every number a sample uses
//! is a hash of where it is used. So any thread count and tile order give
//! the same pixels, and sample ranges rendered apart merge into exactly the
//! full render.

use glam::Vec2;

/// A strong 64-bit mixer (the finalizer of SplitMix64 / Stafford's Mix13).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// The random stream of one pixel sample.
#[derive(Clone, Debug)]
pub struct Sampler {
    key: u64,
    dimension: u32,
}

impl Sampler {
    pub fn new(seed: u64, x: u32, y: u32, sample_index: u32) -> Self {
        let mut k = mix64(seed ^ 0x6c69_6d6e_0000_0001);
        k = mix64(k ^ ((x as u64) << 32 | y as u64));
        k = mix64(k ^ sample_index as u64);
        Sampler {
            key: k,
            dimension: 0,
        }
    }

    /// A uniform number in [0, 1), the next dimension of this sample.
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        let h = mix64(self.key ^ (self.dimension as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        self.dimension += 1;
        // 24 random bits: every value is exact in f32 and below 1.
        (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        let a = self.next_1d();
        let b = self.next_1d();
        Vec2::new(a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_functions_of_their_key() {
        let mut a = Sampler::new(3, 10, 20, 5);
        let mut b = Sampler::new(3, 10, 20, 5);
        let xs: Vec<f32> = (0..8).map(|_| a.next_1d()).collect();
        let ys: Vec<f32> = (0..8).map(|_| b.next_1d()).collect();
        assert_eq!(xs, ys);
        let mut c = Sampler::new(3, 10, 20, 6);
        assert_ne!(xs[0], c.next_1d());
        let mut d = Sampler::new(4, 10, 20, 5);
        assert_ne!(xs[0], d.next_1d());
    }

    #[test]
    fn uniform_moments() {
        // Mean 1/2 and variance 1/12 over many keys, within 5 standard errors.
        let n = 200_000;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for i in 0..n {
            let mut sm = Sampler::new(0, i % 512, i / 512, 0);
            let x = sm.next_1d() as f64;
            assert!((0.0..1.0).contains(&x));
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        let se = (1.0f64 / 12.0 / n as f64).sqrt();
        assert!((mean - 0.5).abs() < 5.0 * se, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "var {var}");
    }
}
