//! Random numbers as a function of (seed, pixel, sample index, dimension).
//!
//! No generator state crosses pixels or threads: every number a sample uses
//! is a hash of where it is used. So any thread count and tile order give
//! the same pixels, and sample ranges rendered apart merge into exactly the
//! full render.
//!
//! A path's numbers (`Sampler::camera_2d`, `Sampler::vertex_2d`,
//! `Sampler::rr_1d`) are indexed by what they are for, not drawn in turn:
//! vertex k always uses the same dimensions, whatever the path did before.
//! With Sobol', the 2D draws come in 4D groups, one Owen-scrambled 4D
//! Sobol' point per sample and group: group k holds the draw that leads to
//! vertex k (the camera's position in the pixel for k = 0, vertex k − 1's
//! BSDF sample after) and vertex k's light sample, so that the light
//! sample (the light chosen, the point on it) is stratified together with
//! where the vertex lies, not paired with it at random. The groups, and
//! the Russian roulette numbers, are padded: each has its own index
//! shuffle.

use super::multijitter;
pub use crate::settings::SamplerKind;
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
    kind: SamplerKind,
    key: u64,
    /// The sample's index in its pixel: bit-reversed for Sobol' (the form
    /// the index shuffle hashes, reversed once per sample); for
    /// multijitter its index within its grid.
    index: u32,
    /// The grid of the pixel's samples (multijitter only; 1 × 1
    /// otherwise).
    grid: multijitter::Grid,
    dimension: u32,
}

/// What the streams of one pixel's samples share, hashed once per pixel.
#[derive(Clone, Copy, Debug)]
pub struct PixelSampler {
    kind: SamplerKind,
    key: u64,
    /// The pixel's sample count, which multijitter lays out its grid for,
    /// and the grid.
    count: u32,
    grid: multijitter::Grid,
}

impl PixelSampler {
    pub fn new(kind: SamplerKind, seed: u64, x: u32, y: u32) -> Self {
        let k = mix64(mix64(seed ^ 0x6c69_6d6e_0000_0001) ^ ((x as u64) << 32 | y as u64));
        let key = match kind {
            SamplerKind::Independent => k,
            // The pixel's samples share one key: they are points of the
            // same scrambled sequences, told apart by their index.
            SamplerKind::Sobol => mix64(k ^ 0x736f_626f_6c00_0000),
            SamplerKind::Multijitter => mix64(k ^ 0x6d6a_6974_0000_0000),
        };
        PixelSampler {
            kind,
            key,
            count: 1,
            grid: multijitter::Grid::ONE,
        }
    }

    /// The pixel's samples number `count` (the render's spp, whatever
    /// range of them is rendered): multijitter's grid is laid out for
    /// them (above `multijitter::MAX_CELLS`, successive grids of that
    /// many). The other samplers do not depend on it. Without it a pixel
    /// counts one sample, and multijitter's draws are independent ones.
    pub fn with_count(mut self, count: u32) -> Self {
        self.count = count.clamp(1, multijitter::MAX_CELLS);
        self.grid = multijitter::Grid::new(self.count);
        self
    }

    /// The stream of the pixel's sample `sample_index`.
    #[inline]
    pub fn sample(&self, sample_index: u32) -> Sampler {
        match self.kind {
            SamplerKind::Independent => Sampler {
                kind: self.kind,
                key: mix64(self.key ^ sample_index as u64),
                index: 0,
                grid: multijitter::Grid::ONE,
                dimension: 0,
            },
            SamplerKind::Sobol => Sampler {
                kind: self.kind,
                key: self.key,
                index: sample_index.reverse_bits(),
                grid: multijitter::Grid::ONE,
                dimension: 0,
            },
            // Samples past the count, were any drawn, start grids of their
            // own, count by count: never a repeat of an earlier sample.
            SamplerKind::Multijitter => {
                let round = sample_index / self.count;
                Sampler {
                    kind: self.kind,
                    key: if round == 0 {
                        self.key
                    } else {
                        mix64(self.key ^ ((round as u64) << 32))
                    },
                    index: sample_index % self.count,
                    grid: self.grid,
                    dimension: 0,
                }
            }
        }
    }
}

impl Sampler {
    /// The independent sampler's stream of sample `sample_index` of pixel
    /// (x, y).
    pub fn new(seed: u64, x: u32, y: u32, sample_index: u32) -> Self {
        Self::of_kind(SamplerKind::Independent, seed, x, y, sample_index)
    }

    pub fn of_kind(kind: SamplerKind, seed: u64, x: u32, y: u32, sample_index: u32) -> Self {
        PixelSampler::new(kind, seed, x, y).sample(sample_index)
    }

    /// The stream of light path `path` of sample index `sample_index`
    /// (`integrator::light_tracing`), hashed apart from every pixel's.
    /// With Sobol', one sample index's paths are the points of its own
    /// scrambled sequences, so each draw is stratified over the paths of a
    /// batch; otherwise (multijitter too: its grid would need the batch's
    /// size) independent numbers.
    pub fn light_path(kind: SamplerKind, seed: u64, sample_index: u32, path: u32) -> Self {
        let k = mix64(mix64(seed ^ 0x6c69_6d6e_6c69_6768) ^ sample_index as u64);
        match kind {
            SamplerKind::Independent | SamplerKind::Multijitter => Sampler {
                kind: SamplerKind::Independent,
                key: mix64(k ^ ((path as u64) << 32 | 0x5054)),
                index: 0,
                grid: multijitter::Grid::ONE,
                dimension: 0,
            },
            SamplerKind::Sobol => Sampler {
                kind,
                key: mix64(k ^ 0x736f_626f_6c00_5054),
                index: path.reverse_bits(),
                grid: multijitter::Grid::ONE,
                dimension: 0,
            },
        }
    }

    #[inline]
    fn dimension_hash(&mut self) -> u64 {
        let h = mix64(self.key ^ (self.dimension as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        self.dimension += 1;
        h
    }

    /// A uniform number in [0, 1), the next dimension of this sample.
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        let h = self.dimension_hash();
        match self.kind {
            SamplerKind::Independent => unit_f32_from_high_bits(h),
            SamplerKind::Sobol => {
                let (i, _) = shuffled_index_by_table(self.index, h as u32);
                // The Owen-scrambled van der Corput point i.reverse_bits():
                // reversed, hashed, reversed back, the first two reversals
                // cancelled (tests::reference_2d spells it out).
                unit_f32(lower_bits_hash(i, (h >> 32) as u32).reverse_bits())
            }
            SamplerKind::Multijitter => multijitter::draw_1d(self.index, self.grid.dims(), h),
        }
    }

    /// The next dimension if `used`, else 0 without computing it; either
    /// way later draws keep their dimensions (and values).
    #[inline]
    pub fn next_1d_if(&mut self, used: bool) -> f32 {
        if used {
            self.next_1d()
        } else {
            self.dimension += 1;
            0.0
        }
    }

    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        match self.kind {
            SamplerKind::Independent => {
                let a = self.next_1d();
                let b = self.next_1d();
                Vec2::new(a, b)
            }
            SamplerKind::Sobol => {
                let h = self.dimension_hash();
                sobol_2d_by_table(self.index, h as u32, h)
            }
            SamplerKind::Multijitter => {
                let h = self.dimension_hash();
                multijitter::draw_2d(self.index, self.grid.dims(), h)
            }
        }
    }
}

/// The dimensions of the path's draws are numbered apart from the
/// sequential ones (`next_1d`, `next_2d`): groups' parts, groups' index
/// shuffles, Russian roulette numbers.
const GROUP_PARTS: u64 = 0x1000_0000;
const GROUP_SHUFFLES: u64 = 0x2000_0000;
const RR_DIMENSIONS: u64 = 0x3000_0000;

impl Sampler {
    #[inline(always)]
    fn hash_of(&self, dimension: u64) -> u64 {
        mix64(self.key ^ dimension.wrapping_mul(0x9e37_79b9_7f4a_7c15))
    }

    /// Part `part` of 4D group `group`: Sobol' dimensions 1 and 2 (part
    /// 0) or 3 and 4 (part 1) of one point, at the index the group's
    /// shuffle gives; each coordinate scrambled by its own seed.
    #[inline(always)]
    fn group_2d(&self, group: u32, part: u32) -> Vec2 {
        let h = self.hash_of(GROUP_PARTS + 2 * group as u64 + part as u64);
        match self.kind {
            SamplerKind::Independent => Vec2::new(
                unit_f32_from_high_bits(h),
                unit_f32_from_high_bits(mix64(h)),
            ),
            SamplerKind::Sobol => {
                let shuffle = self.hash_of(GROUP_SHUFFLES + group as u64) as u32;
                if part == 0 {
                    sobol_2d_by_table(self.index, shuffle, h)
                } else {
                    sobol_34_by_table(self.index, shuffle, h)
                }
            }
            // Each part a 2D draw of its own, as Mitsuba's multijitter
            // draws every pair.
            SamplerKind::Multijitter => multijitter::draw_2d(self.index, self.grid.dims(), h),
        }
    }

    /// The camera sample's position in its pixel (part 0 of group 0).
    #[inline]
    pub fn camera_2d(&self) -> Vec2 {
        self.group_2d(0, 0)
    }

    /// The numbers of path vertex `k` (0: the camera ray's hit): its light
    /// sample (part 1 of group k, with the draw that led to the vertex)
    /// and its BSDF sample (part 0 of group k + 1, with the next vertex's
    /// light sample).
    #[inline]
    pub fn vertex_2d(&self, k: u32) -> (Vec2, Vec2) {
        (self.group_2d(k, 1), self.group_2d(k + 1, 0))
    }

    /// Russian roulette's number at vertex `k`: a padded 1D dimension.
    #[inline]
    pub fn rr_1d(&self, k: u32) -> f32 {
        let h = self.hash_of(RR_DIMENSIONS + k as u64);
        match self.kind {
            SamplerKind::Independent => unit_f32_from_high_bits(h),
            SamplerKind::Sobol => {
                let (i, _) = shuffled_index_by_table(self.index, h as u32);
                unit_f32(lower_bits_hash(i, (h >> 32) as u32).reverse_bits())
            }
            SamplerKind::Multijitter => multijitter::draw_1d(self.index, self.grid.dims(), h),
        }
    }
}

/// Camera samples draw their first dimensions this many at a time.
pub const FIRST_DRAWS: usize = 8;

impl PixelSampler {
    /// Samples `first..first + FIRST_DRAWS` of this pixel: each one's
    /// stream and its camera draw (`Sampler::camera_2d`). For Sobol',
    /// whose camera draw hashes the same key for all of a pixel's samples
    /// (only the index differs), the draws are computed in one loop the
    /// compiler vectorizes.
    #[inline(always)]
    pub fn first_draws(&self, first: u32) -> ([Sampler; FIRST_DRAWS], [Vec2; FIRST_DRAWS]) {
        let index = |l: usize| first.wrapping_add(l as u32);
        match self.kind {
            SamplerKind::Independent | SamplerKind::Multijitter => {
                let samplers: [Sampler; FIRST_DRAWS] =
                    std::array::from_fn(|l| self.sample(index(l)));
                let draws = samplers.each_ref().map(|s| s.camera_2d());
                (samplers, draws)
            }
            SamplerKind::Sobol => {
                // `sample`'s Sobol' streams, built here without its match
                // on the kind, which kept the index reversals from being
                // vectorized.
                let reversed: [u32; FIRST_DRAWS] = std::array::from_fn(|l| index(l).reverse_bits());
                let samplers: [Sampler; FIRST_DRAWS] = std::array::from_fn(|l| Sampler {
                    kind: SamplerKind::Sobol,
                    key: self.key,
                    index: reversed[l],
                    grid: multijitter::Grid::ONE,
                    dimension: 0,
                });
                let h = samplers[0].hash_of(GROUP_PARTS);
                let shuffle = samplers[0].hash_of(GROUP_SHUFFLES) as u32;
                let (mut x, mut y) = ([0.0f32; FIRST_DRAWS], [0.0f32; FIRST_DRAWS]);
                for l in 0..FIRST_DRAWS {
                    let d = sobol_2d(reversed[l], shuffle, h);
                    (x[l], y[l]) = (d.x, d.y);
                }
                (samplers, std::array::from_fn(|l| Vec2::new(x[l], y[l])))
            }
        }
    }
}

/// The sample's index in a draw's order: an Owen scramble of the index
/// (bit k flipped by a function of the bits above it), so the first 2ᵏ
/// samples are still one aligned block of 2ᵏ Sobol' points (a
/// (0,k,2)-net), while each draw gets its own order (padding without
/// correlation). From the index reversed beforehand.
#[inline(always)]
fn shuffled_index(index_reversed: u32, seed: u32) -> u32 {
    lower_bits_hash(index_reversed, seed).reverse_bits()
}

/// The Sobol' 2D draw of the sample whose index reversed is
/// `index_reversed`, at the index shuffled by `shuffle`, with the
/// coordinates scrambled by seeds from `h`.
#[inline(always)]
fn sobol_2d(index_reversed: u32, shuffle: u32, h: u64) -> Vec2 {
    // A third 32-bit seed from the same hash (its high bits times an odd
    // constant mix all of h).
    let seed_y = (h.wrapping_mul(0xd1b5_4a32_d192_ed03) >> 32) as u32;
    let i = shuffled_index(index_reversed, shuffle);
    // Both coordinates Owen-scrambled, with the reversals that cancel left
    // out (tests::reference_2d spells it out).
    let x = lower_bits_hash(i, (h >> 32) as u32).reverse_bits();
    let y = lower_bits_hash(pascal_digits(i), seed_y).reverse_bits();
    Vec2::new(unit_f32(x), unit_f32(y))
}

/// `sobol_2d` with the shuffled index and its Pascal digits looked up
/// (`shuffled_index_by_table`) instead of computed: the same bits. The
/// scalar draws use it; the camera's lanes keep `sobol_2d`, which the
/// compiler vectorizes and which table lookups would break up.
#[inline(always)]
fn sobol_2d_by_table(index_reversed: u32, shuffle: u32, h: u64) -> Vec2 {
    let seed_y = (h.wrapping_mul(0xd1b5_4a32_d192_ed03) >> 32) as u32;
    let (i, digits) = shuffled_index_by_table(index_reversed, shuffle);
    let x = lower_bits_hash(i, (h >> 32) as u32).reverse_bits();
    let y = lower_bits_hash(digits, seed_y).reverse_bits();
    Vec2::new(unit_f32(x), unit_f32(y))
}

/// Sobol' dimensions 3 and 4 (`sobol_2d_by_table`'s 1 and 2 of the same
/// shuffled index), Owen-scrambled by seeds from `h`.
#[inline(always)]
fn sobol_34_by_table(index_reversed: u32, shuffle: u32, h: u64) -> Vec2 {
    let seed_y = (h.wrapping_mul(0xd1b5_4a32_d192_ed03) >> 32) as u32;
    let r = lower_bits_hash(index_reversed, shuffle);
    let t = &DIGITS_34_BYTES;
    let v = t[0][(r & 0xff) as usize]
        ^ t[1][((r >> 8) & 0xff) as usize]
        ^ t[2][((r >> 16) & 0xff) as usize]
        ^ t[3][(r >> 24) as usize];
    let x = lower_bits_hash(v as u32, (h >> 32) as u32).reverse_bits();
    let y = lower_bits_hash((v >> 32) as u32, seed_y).reverse_bits();
    Vec2::new(unit_f32(x), unit_f32(y))
}

/// The digits (digit j after the point in bit j) of Sobol' dimension 3
/// (low half) and 4 (high half) at index `i`.
const fn digits_34(i: u32) -> u64 {
    let (mut a, mut b) = (0u32, 0u32);
    let mut k = 0;
    while k < 32 {
        if (i >> k) & 1 != 0 {
            a ^= SOBOL_34_DIGITS[0][k];
            b ^= SOBOL_34_DIGITS[1][k];
        }
        k += 1;
    }
    (b as u64) << 32 | a as u64
}

/// `INDEX_BYTES` for `digits_34` of the shuffled index: for byte k of the
/// hashed reversed index and each value of it, what it contributes.
static DIGITS_34_BYTES: [[u64; 256]; 4] = digits_34_bytes();

const fn digits_34_bytes() -> [[u64; 256]; 4] {
    let mut t = [[0u64; 256]; 4];
    let mut k = 0;
    while k < 4 {
        let mut b = 0;
        while b < 256 {
            t[k][b] = digits_34(((b as u32) << (8 * k)).reverse_bits());
            b += 1;
        }
        k += 1;
    }
    t
}

/// The direction numbers of Sobol' dimensions 3 and 4 (Joe and Kuo's
/// s = 2, a = 1, m = 1, 3 and s = 3, a = 1, m = 1, 3, 1), as digits.
const SOBOL_34_DIGITS: [[u32; 32]; 2] = [
    direction_digits(2, 1, &[1, 3]),
    direction_digits(3, 1, &[1, 3, 1]),
];

/// The 32 direction numbers of the Sobol' dimension with primitive
/// polynomial degree `s`, coefficients `a` and initial numbers `m0`
/// (Bratley and Fox's recurrence), each as digits.
const fn direction_digits(s: usize, a: u32, m0: &[u32]) -> [u32; 32] {
    let mut m = [0u32; 32];
    let mut k = 0;
    while k < 32 {
        if k < s {
            m[k] = m0[k];
        } else {
            let mut v = m[k - s] ^ (m[k - s] << s);
            let mut j = 1;
            while j < s {
                if (a >> (s - 1 - j)) & 1 != 0 {
                    v ^= m[k - j] << j;
                }
                j += 1;
            }
            m[k] = v;
        }
        k += 1;
    }
    let mut out = [0u32; 32];
    let mut k = 0;
    while k < 32 {
        // v_k = m_k / 2^(k+1), as a 32-bit fraction, then as digits.
        out[k] = (m[k] << (31 - k)).reverse_bits();
        k += 1;
    }
    out
}

/// `shuffled_index` and `pascal_digits` of it, both linear over GF(2) in
/// the hashed reversed index, so each is the XOR of what the hash's four
/// bytes contribute: four lookups in `INDEX_BYTES` instead of a reversal
/// (bswap and three shift-and-mask steps) and then the five steps of
/// `pascal_digits`, one after the other.
#[inline(always)]
fn shuffled_index_by_table(index_reversed: u32, seed: u32) -> (u32, u32) {
    let r = lower_bits_hash(index_reversed, seed);
    let t = &INDEX_BYTES;
    let v = t[0][(r & 0xff) as usize]
        ^ t[1][((r >> 8) & 0xff) as usize]
        ^ t[2][((r >> 16) & 0xff) as usize]
        ^ t[3][(r >> 24) as usize];
    (v as u32, (v >> 32) as u32)
}

/// For byte k of a hashed reversed index and each value b of it: the
/// index bits it gives (its reversal) in the low half and their Pascal
/// digits in the high half. 8 KiB.
static INDEX_BYTES: [[u64; 256]; 4] = index_bytes();

const fn index_bytes() -> [[u64; 256]; 4] {
    let mut t = [[0u64; 256]; 4];
    let mut k = 0;
    while k < 4 {
        let mut b = 0;
        while b < 256 {
            let i = ((b as u32) << (8 * k)).reverse_bits();
            t[k][b] = (pascal_digits(i) as u64) << 32 | i as u64;
            b += 1;
        }
        k += 1;
    }
    t
}

/// 24 random bits: every value is exact in f32 and below 1.
#[inline]
fn unit_f32_from_high_bits(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// The 32-bit fixed-point fraction `v` / 2³², rounded down to 24 bits.
#[inline]
pub(super) fn unit_f32(v: u32) -> f32 {
    (v >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// The digits of Sobol's second dimension, digit j (after the point) in
/// bit j. Its generator matrix is Pascal's triangle mod 2: by Lucas'
/// theorem index bit k feeds digit j iff C(k, j) is odd iff j ⊆ k (as bit
/// sets), so digit j is the XOR of the index bits at every superset of j —
/// a superset transform over the 5-bit positions, five shift-and-mask steps
/// (no loop over the index bits, no branch).
#[inline]
const fn pascal_digits(mut t: u32) -> u32 {
    t ^= (t >> 1) & 0x5555_5555;
    t ^= (t >> 2) & 0x3333_3333;
    t ^= (t >> 4) & 0x0f0f_0f0f;
    t ^= (t >> 8) & 0x00ff_00ff;
    t ^= (t >> 16) & 0x0000_ffff;
    t
}

/// A seeded bijection of u32 in which output bit k depends only on input
/// bits 0..=k (only additions, odd multiplications and x ⊕ x·even).
/// Applied to a bit-reversed fraction it is a nested uniform (Owen)
/// scramble: each digit flipped by a function of the digits above it
/// only, so points in one elementary interval stay in one.
#[inline]
fn lower_bits_hash(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x7a4c_2b56);
    x = x.wrapping_mul((seed >> 13) | 1);
    x ^= x.wrapping_mul(0x3b91_e0a4);
    x = x.wrapping_add(seed.rotate_left(11));
    x ^= x.wrapping_mul(0x95d3_1c6e);
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Owen scramble of the fraction v / 2³², written out.
    fn owen_scramble(v: u32, seed: u32) -> u32 {
        lower_bits_hash(v.reverse_bits(), seed).reverse_bits()
    }

    /// The second dimension of the Sobol' sequence (the first is van der
    /// Corput's, `i.reverse_bits()`), as a fraction.
    fn sobol_second(i: u32) -> u32 {
        pascal_digits(i).reverse_bits()
    }

    /// A Sobol' 2D draw as the definitions say, no reversals cancelled:
    /// the index shuffled (Owen-scrambled), the point (van der Corput,
    /// Sobol' 2) at it, each coordinate Owen-scrambled.
    fn reference_2d(index: u32, h: u64) -> Vec2 {
        let seed_y = (h.wrapping_mul(0xd1b5_4a32_d192_ed03) >> 32) as u32;
        let i = owen_scramble(index, h as u32);
        let x = owen_scramble(i.reverse_bits(), (h >> 32) as u32);
        let y = owen_scramble(sobol_second(i), seed_y);
        Vec2::new(unit_f32(x), unit_f32(y))
    }

    #[test]
    fn sobol_draws_are_the_scrambled_points_they_stand_for() {
        for s in [0u32, 1, 2, 3, 63, 64, 1000, 1 << 20, u32::MAX] {
            let mut sm = Sampler::of_kind(SamplerKind::Sobol, 5, 17, 4, s);
            for _ in 0..6 {
                let h = sm.clone().dimension_hash();
                assert_eq!(sm.next_2d(), reference_2d(s, h), "sample {s}");
                let h = sm.clone().dimension_hash();
                assert_eq!(sm.next_1d(), reference_2d(s, h).x, "sample {s}");
            }
        }
    }

    #[test]
    fn table_lookups_give_the_shuffled_index_and_its_digits_as_computed() {
        for n in 0..200_000u64 {
            let h = mix64(n);
            let (index_reversed, seed) = (h as u32, (h >> 32) as u32);
            let i = shuffled_index(index_reversed, seed);
            assert_eq!(
                shuffled_index_by_table(index_reversed, seed),
                (i, pascal_digits(i)),
                "{index_reversed:#x} {seed:#x}"
            );
            let h2 = mix64(h);
            assert_eq!(
                sobol_2d_by_table(index_reversed, h2 as u32, h2),
                sobol_2d(index_reversed, h2 as u32, h2)
            );
            let i = shuffled_index(index_reversed, h2 as u32);
            let d = digits_34(i);
            let seed_y = (h2.wrapping_mul(0xd1b5_4a32_d192_ed03) >> 32) as u32;
            assert_eq!(
                sobol_34_by_table(index_reversed, h2 as u32, h2),
                Vec2::new(
                    unit_f32(lower_bits_hash(d as u32, (h2 >> 32) as u32).reverse_bits()),
                    unit_f32(lower_bits_hash((d >> 32) as u32, seed_y).reverse_bits())
                )
            );
        }
    }

    #[test]
    fn first_draws_in_lanes_are_the_draws_one_at_a_time() {
        for kind in ALL_KINDS {
            for (x, y) in [(0, 0), (17, 4), (1023, 767)] {
                let pixel = PixelSampler::new(kind, 9, x, y).with_count(100);
                // Pass starts, an unaligned start, and indices that wrap.
                for first in [0u32, 8, 16, 1000, 3, u32::MAX - 3] {
                    let (mut samplers, draws) = pixel.first_draws(first);
                    for l in 0..FIRST_DRAWS {
                        let mut one = pixel.sample(first.wrapping_add(l as u32));
                        assert_eq!(draws[l], one.camera_2d(), "{kind:?} sample {first}+{l}");
                        // The streams continue alike.
                        for _ in 0..3 {
                            assert_eq!(samplers[l].next_2d(), one.next_2d());
                            assert_eq!(samplers[l].next_1d(), one.next_1d());
                        }
                    }
                }
            }
        }
    }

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

    fn sobol(x: u32, s: u32) -> Sampler {
        Sampler::of_kind(SamplerKind::Sobol, 11, x, 3, s)
    }

    /// The point of draw `d` (0-based, all 2D) of sample `s` of pixel x.
    fn point_2d(x: u32, s: u32, d: u32) -> Vec2 {
        let mut sm = sobol(x, s);
        for _ in 0..d {
            sm.next_2d();
        }
        sm.next_2d()
    }

    #[test]
    fn sobol_2d_prefixes_are_nets() {
        // The first 2^k samples of any 2D draw put exactly one point in each
        // of the 2^k cells of every elementary grid 2^a × 2^(k−a).
        for x in 0..12 {
            for d in 0..4 {
                let pts: Vec<Vec2> = (0..256).map(|s| point_2d(x, s, d)).collect();
                for k in 0..=8u32 {
                    let n = 1usize << k;
                    for a in 0..=k {
                        let (cx, cy) = (1u32 << a, 1u32 << (k - a));
                        let mut hits = vec![0u8; n];
                        for p in &pts[..n] {
                            let i = (p.x * cx as f32) as usize;
                            let j = (p.y * cy as f32) as usize;
                            hits[j * cx as usize + i] += 1;
                        }
                        assert!(
                            hits.iter().all(|&h| h == 1),
                            "pixel {x} draw {d}: first {n} points not a net in {cx}×{cy} cells"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn sobol_1d_prefixes_are_stratified() {
        for x in 0..12 {
            for d in 0..4 {
                let us: Vec<f32> = (0..256)
                    .map(|s| {
                        let mut sm = sobol(x, s);
                        for _ in 0..d {
                            sm.next_1d();
                        }
                        sm.next_1d()
                    })
                    .collect();
                for k in 0..=8 {
                    let n = 1usize << k;
                    let mut hits = vec![0u8; n];
                    for u in &us[..n] {
                        hits[(u * n as f32) as usize] += 1;
                    }
                    assert!(
                        hits.iter().all(|&h| h == 1),
                        "pixel {x} draw {d}, first {n}"
                    );
                }
            }
        }
    }

    #[test]
    fn sobol_points_are_uniform_and_independent_across_pixels() {
        // One sample's numbers, over many pixels: mean 1/2, variance 1/12,
        // the two coordinates of a draw and two draws of the same sample
        // uncorrelated (each within 5 standard errors).
        let n = 100_000u32;
        let (mut s, mut s2, mut sxy, mut sab) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for x in 0..n {
            let mut sm = sobol(x, 5);
            let a = sm.next_2d();
            let b = sm.next_1d() as f64;
            let u = a.y as f64;
            s += u;
            s2 += u * u;
            sxy += (a.x as f64 - 0.5) * (u - 0.5);
            sab += (u - 0.5) * (b - 0.5);
        }
        let nf = n as f64;
        let mean = s / nf;
        let var = s2 / nf - mean * mean;
        assert!(
            (mean - 0.5).abs() < 5.0 * (1.0 / 12.0 / nf).sqrt(),
            "mean {mean}"
        );
        assert!(
            (var - 1.0 / 12.0).abs() < 5.0 * (1.0 / 180.0 / nf).sqrt(),
            "var {var}"
        );
        for (what, c) in [("x, y of a 2D draw", sxy), ("two draws", sab)] {
            let cov = c / nf;
            assert!(
                cov.abs() < 5.0 * (1.0 / 144.0 / nf).sqrt(),
                "{what}: cov {cov}"
            );
        }
    }

    /// The variance over pixels of each pixel's n-sample estimate of f.
    fn estimator_variance(kind: SamplerKind, n: u32, f: impl Fn(&mut Sampler) -> f64) -> f64 {
        estimator_moments(kind, n, f).1
    }

    /// The mean and the variance over pixels of each pixel's n-sample
    /// estimate of f.
    fn estimator_moments(kind: SamplerKind, n: u32, f: impl Fn(&mut Sampler) -> f64) -> (f64, f64) {
        let pixels = 2000;
        let est: Vec<f64> = (0..pixels)
            .map(|x| {
                let pixel = PixelSampler::new(kind, 4, x, 9).with_count(n);
                (0..n).map(|s| f(&mut pixel.sample(s))).sum::<f64>() / n as f64
            })
            .collect();
        let m = est.iter().sum::<f64>() / pixels as f64;
        let v = est.iter().map(|e| (e - m).powi(2)).sum::<f64>() / (pixels - 1) as f64;
        (m, v)
    }

    #[test]
    fn different_draws_are_not_stratified_against_each_other() {
        // An integrand coupling the first coordinate of two different 2D
        // draws. Were the draws' sample orders the same (no shuffle), their
        // leading digits would move together and each pixel's estimate of
        // P(a < 1/2, b < 1/2) = 1/4 would be 0 or 1/2 (variance 1/16).
        // Shuffled, it is no worse than independent sampling.
        let n = 64;
        let f = |sm: &mut Sampler| {
            let a = sm.next_2d().x;
            let b = sm.next_2d().x;
            ((a < 0.5) && (b < 0.5)) as u8 as f64
        };
        let v = estimator_variance(SamplerKind::Sobol, n, f);
        let independent = 0.25 * 0.75 / n as f64;
        // The sample variance of 2000 estimates is within ~7% of the truth.
        assert!(
            v < 1.3 * independent,
            "variance {v}, independent {independent}"
        );
    }

    #[test]
    fn sobol_beats_independent_sampling_on_smooth_and_edged_integrands() {
        // Scrambled nets: variance O(n⁻³) for smooth integrands, O(n^-1.5)
        // across an edge; independent samples O(n⁻¹). At n = 256 that is
        // orders of magnitude; demand 100× and 10×.
        let n = 256;
        let gauss = |sm: &mut Sampler| {
            let p = sm.next_2d();
            let (x, y) = (p.x as f64 - 0.3, p.y as f64 - 0.6);
            (-(x * x + y * y) * 8.0).exp()
        };
        let g_s = estimator_variance(SamplerKind::Sobol, n, gauss);
        let g_i = estimator_variance(SamplerKind::Independent, n, gauss);
        assert!(g_s * 100.0 < g_i, "smooth: sobol {g_s}, independent {g_i}");
        let edge = |sm: &mut Sampler| {
            sm.next_1d();
            let p = sm.next_2d();
            if (p.x as f64 + 0.37 * p.y as f64) < 0.61 {
                1.0
            } else {
                0.0
            }
        };
        let e_s = estimator_variance(SamplerKind::Sobol, n, edge);
        let e_i = estimator_variance(SamplerKind::Independent, n, edge);
        assert!(e_s * 10.0 < e_i, "edge: sobol {e_s}, independent {e_i}");
    }

    #[test]
    fn independent_stream_is_unchanged_by_the_sampler_choice() {
        // Sampler::new is the independent sampler, number for number.
        let mut a = Sampler::new(3, 10, 20, 5);
        let mut b = Sampler::of_kind(SamplerKind::Independent, 3, 10, 20, 5);
        for _ in 0..8 {
            assert_eq!(a.next_1d(), b.next_1d());
            assert_eq!(a.next_2d(), b.next_2d());
        }
    }

    #[test]
    fn sobol_second_dimension_follows_its_direction_numbers() {
        // The textbook construction: v₁ = 1/2, v_{k+1} = v_k ⊕ (v_k >> 1)
        // (m = 1, 3, 5, 15, 17, 51, ...), x = ⊕ of v_k over the index bits.
        let reference = |mut i: u32| {
            let (mut v, mut r) = (1u32 << 31, 0u32);
            while i != 0 {
                if i & 1 != 0 {
                    r ^= v;
                }
                i >>= 1;
                v ^= v >> 1;
            }
            r
        };
        assert_eq!(sobol_second(1), 1 << 31);
        assert_eq!(sobol_second(2), 0b11 << 30);
        assert_eq!(sobol_second(4), 0b101 << 29);
        let mut h = 1u64;
        for i in (0..70_000u32).chain((0..70_000).map(|_| {
            h = mix64(h);
            h as u32
        })) {
            assert_eq!(sobol_second(i), reference(i), "index {i}");
        }
    }

    /// Which of the 2^a × 2^b cells (a + b = m) each point of `pts` is in.
    fn max_in_cell(pts: &[(f32, f32)], a: u32, b: u32) -> u32 {
        let mut hits = vec![0u32; 1 << (a + b)];
        for &(x, y) in pts {
            let i = (x * (1u32 << a) as f32) as usize;
            let j = (y * (1u32 << b) as f32) as usize;
            hits[(j << a) + i] += 1;
        }
        *hits.iter().max().unwrap()
    }

    #[test]
    fn a_group_is_a_4d_net_stratified_in_every_pair_of_coordinates() {
        // Part 0 (the camera's position, or the BSDF sample that led to a
        // vertex) and part 1 (the vertex's light sample) of one group: the
        // first 2^m samples put at most 2^t points in each 2^a × 2^(m−a)
        // cell of every pair of the four coordinates, t = 0 within part 0
        // and at most 2 otherwise (Sobol' dimensions 1-4 pairwise; 1 and 3,
        // which choose the light against the position across the pixel,
        // t = 1 from m = 5 on).
        for x in 0..6 {
            for group in [0u32, 1, 5] {
                let pts: Vec<[f32; 4]> = (0..256)
                    .map(|s| {
                        let sm = sobol(x, s);
                        let (p, q) = (sm.group_2d(group, 0), sm.group_2d(group, 1));
                        [p.x, p.y, q.x, q.y]
                    })
                    .collect();
                for m in 0..=8u32 {
                    let n = 1usize << m;
                    for (c0, c1) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
                        let t = if (c0, c1) == (0, 1) { 0 } else { 2 };
                        let pair: Vec<(f32, f32)> =
                            pts[..n].iter().map(|p| (p[c0], p[c1])).collect();
                        for a in 0..=m {
                            let most = max_in_cell(&pair, a, m - a);
                            assert!(
                                most <= 1 << t.min(m),
                                "pixel {x} group {group}: {n} points, coordinates {c0} {c1}, \
                                 {a}+{} bits: {most} in a cell",
                                m - a
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn a_vertex_draws_the_same_numbers_whatever_was_drawn_before() {
        // Draws are indexed by the vertex, not taken in turn: a path that
        // used more or fewer numbers earlier (sequential draws here) meets
        // the same ones at vertex k.
        for kind in ALL_KINDS {
            let fresh = PixelSampler::new(kind, 2, 7, 8).with_count(32).sample(13);
            let mut used = fresh.clone();
            for _ in 0..5 {
                used.next_2d();
                used.next_1d();
            }
            for k in 0..8 {
                assert_eq!(fresh.vertex_2d(k), used.vertex_2d(k), "{kind:?} vertex {k}");
                assert_eq!(fresh.rr_1d(k), used.rr_1d(k), "{kind:?} vertex {k}");
            }
            assert_eq!(fresh.camera_2d(), used.camera_2d());
            // The BSDF sample of vertex k is the draw that leads to vertex
            // k + 1: part 0 of group k + 1, as the camera's is of group 0.
            assert_eq!(fresh.group_2d(0, 0), fresh.camera_2d());
            assert_eq!(fresh.vertex_2d(2).1, fresh.group_2d(3, 0));
            assert_eq!(fresh.vertex_2d(3).0, fresh.group_2d(3, 1));
        }
    }

    #[test]
    fn russian_roulette_numbers_are_stratified() {
        for x in 0..8 {
            for k in [0u32, 3] {
                let us: Vec<f32> = (0..64).map(|s| sobol(x, s).rr_1d(k)).collect();
                for m in 0..=6 {
                    let n = 1usize << m;
                    let mut hits = vec![0u8; n];
                    for u in &us[..n] {
                        hits[(u * n as f32) as usize] += 1;
                    }
                    assert!(
                        hits.iter().all(|&h| h == 1),
                        "pixel {x} vertex {k}, first {n}"
                    );
                }
            }
        }
    }

    const ALL_KINDS: [SamplerKind; 3] = [
        SamplerKind::Sobol,
        SamplerKind::Independent,
        SamplerKind::Multijitter,
    ];

    /// Whether `points` (one per sample of a pixel of `count`) lie one in
    /// each cell of the multijitter grid (n columns, m rows) and in each
    /// fine column and row.
    fn multijittered(points: &[Vec2], count: u32) -> bool {
        let (m, n) = multijitter::strata(count);
        let fine = |v: f32| (v as f64 * (m * n) as f64).floor() as u32;
        let mut cells = vec![0u8; (m * n) as usize];
        let mut cols = vec![0u8; (m * n) as usize];
        let mut rows = vec![0u8; (m * n) as usize];
        for p in points {
            let (x, y) = (fine(p.x), fine(p.y));
            cells[((y / n) * n + x / m) as usize] += 1;
            cols[x as usize] += 1;
            rows[y as usize] += 1;
        }
        [cells, cols, rows]
            .iter()
            .all(|v| v.iter().all(|&c| c <= 1))
    }

    #[test]
    fn multijitter_stratifies_every_draw_of_a_pixels_samples() {
        for count in [16u32, 64, 100, 128] {
            for x in [0u32, 5] {
                let pixel = PixelSampler::new(SamplerKind::Multijitter, 6, x, 2).with_count(count);
                let samples: Vec<Sampler> = (0..count).map(|s| pixel.sample(s)).collect();
                let draws: [&dyn Fn(&Sampler) -> Vec2; 5] = [
                    &|s| s.camera_2d(),
                    &|s| s.vertex_2d(0).0,
                    &|s| s.vertex_2d(0).1,
                    &|s| s.vertex_2d(4).0,
                    &|s| s.clone().next_2d(),
                ];
                for (d, draw) in draws.iter().enumerate() {
                    let pts: Vec<Vec2> = samples.iter().map(draw).collect();
                    assert!(
                        multijittered(&pts, count),
                        "count {count} pixel {x} draw {d}"
                    );
                }
                let (m, n) = multijitter::strata(count);
                for k in [0u32, 3] {
                    let mut strata: Vec<u32> = samples
                        .iter()
                        .map(|s| (s.rr_1d(k) as f64 * (m * n) as f64).floor() as u32)
                        .collect();
                    strata.sort_unstable();
                    strata.dedup();
                    assert_eq!(strata.len(), count as usize, "rr {k}");
                }
            }
        }
        // Past the count, each further count of samples is a grid of its
        // own, not the first one again.
        let pixel = PixelSampler::new(SamplerKind::Multijitter, 6, 0, 0).with_count(16);
        let first: Vec<Vec2> = (0..16).map(|s| pixel.sample(s).camera_2d()).collect();
        let second: Vec<Vec2> = (16..32).map(|s| pixel.sample(s).camera_2d()).collect();
        assert!(multijittered(&second, 16));
        assert!(first.iter().all(|p| !second.contains(p)));
    }

    #[test]
    fn multijitter_beats_independent_sampling_on_smooth_and_edged_integrands() {
        // Jittered strata: variance O(n⁻²) for smooth integrands, O(n^-1.5)
        // across an edge; independent samples O(n⁻¹). At n = 256, demand
        // 50× and 5×.
        let n = 256;
        let gauss = |sm: &mut Sampler| {
            let p = sm.camera_2d();
            let (x, y) = (p.x as f64 - 0.3, p.y as f64 - 0.6);
            (-(x * x + y * y) * 8.0).exp()
        };
        let g_m = estimator_variance(SamplerKind::Multijitter, n, gauss);
        let g_i = estimator_variance(SamplerKind::Independent, n, gauss);
        assert!(
            g_m * 50.0 < g_i,
            "smooth: multijitter {g_m}, independent {g_i}"
        );
        let edge = |sm: &mut Sampler| {
            let p = sm.vertex_2d(1).1;
            ((p.x as f64 + 0.37 * p.y as f64) < 0.61) as u8 as f64
        };
        let e_m = estimator_variance(SamplerKind::Multijitter, n, edge);
        let e_i = estimator_variance(SamplerKind::Independent, n, edge);
        assert!(
            e_m * 5.0 < e_i,
            "edge: multijitter {e_m}, independent {e_i}"
        );
    }

    #[test]
    fn multijitter_draws_are_padded_against_each_other() {
        // As `different_draws_are_not_stratified_against_each_other`: two
        // draws' cells are visited in orders of their own. Were they
        // visited in one order, a and b would share their column and each
        // pixel would estimate P(a < 1/2, b < 1/2) = 1/4 as about 1/2.
        let n = 64;
        let independent = 0.25 * 0.75 / n as f64;
        let f = |sm: &mut Sampler| {
            let (a, b) = sm.vertex_2d(1);
            ((a.x < 0.5) && (b.x < 0.5)) as u8 as f64
        };
        let (m, v) = estimator_moments(SamplerKind::Multijitter, n, f);
        assert!(
            v < 1.3 * independent,
            "variance {v}, independent {independent}"
        );
        let se = (v / 2000.0).sqrt();
        assert!((m - 0.25).abs() < 5.0 * se, "mean {m} ± {se}");
    }

    #[test]
    fn different_groups_are_not_stratified_against_each_other() {
        // As `different_draws_are_not_stratified_against_each_other`, for
        // the light samples of two vertices (parts 1 of groups 1 and 2) and
        // for a BSDF sample against the light sample of the vertex it
        // leaves (parts 1 and 0 of groups 1 and 2).
        let n = 64;
        let independent = 0.25 * 0.75 / n as f64;
        for (g, pa, pb) in [(1, 1, 1), (1, 1, 0)] {
            let f = |sm: &mut Sampler| {
                let a = sm.group_2d(g, pa).x;
                let b = sm.group_2d(g + 1, pb).x;
                ((a < 0.5) && (b < 0.5)) as u8 as f64
            };
            let v = estimator_variance(SamplerKind::Sobol, n, f);
            assert!(
                v < 1.3 * independent,
                "variance {v}, independent {independent}"
            );
        }
    }
}
