//! Correlated multi-jittered points (Kensler 2013, "Correlated Multi-Jittered
//! Sampling"), the layout of Mitsuba 3's `multijitter` sampler: a pixel's
//! `count` samples in a grid of n columns by m rows (m = ⌊√count⌋,
//! n = ⌈count / m⌉), one sample a cell, and within the cells placed so
//! that the m·n fine columns (width 1 / mn) and the m·n fine rows each hold
//! one sample too: a 2D draw is stratified like a Latin hypercube and like
//! a jittered grid at once. Each draw visits the cells in an order of its
//! own (its key's permutation of the sample index), so draws are padded
//! against each other as in Mitsuba.
//!
//! Every number is a function of (sample index, count, key): any sample can
//! be drawn alone, as the hashed sampler requires. Where count is not m·n
//! the samples take count of the m·n cells, at most one each. A grid holds
//! at most [`MAX_CELLS`] samples.

use super::sampler::{mix64, unit_f32};
use glam::Vec2;

/// The largest f32 below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

/// The most samples one grid holds, 2^24: its fine strata, 1 / count
/// wide, are then still wider than an f32's spacing below 1. A pixel of
/// more samples takes successive grids of this many.
pub const MAX_CELLS: u32 = 1 << 24;

/// The grid for `count` samples (at most [`MAX_CELLS`]): (m, n) with
/// m = ⌊√count⌋ rows, n = ⌈count / m⌉ columns, so m·n ≥ count and
/// n − m ≤ 2 (count < (m + 1)² gives count / m < m + 3).
pub fn strata(count: u32) -> (u32, u32) {
    let count = count.clamp(1, MAX_CELLS);
    // Exact below 2^52: the root of a non-square lies further than an
    // f64 ulp from the integers around it.
    let m = (count as f64).sqrt() as u32;
    (m, count.div_ceil(m))
}

/// A pixel's grid as the sampler carries it: m, and n − m (at most 2),
/// in 3 bytes, so that a sample's stream stays 24 bytes (copied into every
/// path).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    m: u16,
    extra: u8,
}

impl Grid {
    /// One cell (a pixel of one sample, or another sampler).
    pub const ONE: Grid = Grid { m: 1, extra: 0 };

    /// The grid of [`strata`] for `count` (m ≤ 4096).
    pub fn new(count: u32) -> Self {
        let (m, n) = strata(count);
        Grid {
            m: m as u16,
            extra: (n - m) as u8,
        }
    }

    /// (m, n).
    #[inline(always)]
    pub fn dims(self) -> (u32, u32) {
        (self.m as u32, self.m as u32 + self.extra as u32)
    }
}

/// A keyed permutation of 0..len (`i` < len): a bijection of the b-bit
/// integers (b the bits of len − 1) made of steps that are each one
/// (⊕ a key, multiplying by an odd number modulo 2^b, x ⊕ (x >> s)),
/// walked until it lands below len, then rotated by a key modulo len. The
/// rotation makes where any one index goes uniform over 0..len as the key
/// varies, which is all that unbiased draws need; the rest decorrelates
/// the orders of different keys.
#[inline]
pub fn permute(i: u32, len: u32, key: u32) -> u32 {
    if len <= 1 {
        return 0;
    }
    let bits = 32 - (len - 1).leading_zeros();
    let mask = u32::MAX >> (32 - bits);
    let shift = (bits / 2).max(1);
    // Two keyed rounds of (⊕ key, × odd, x ⊕ (x >> s)) a turn. The walk
    // takes 2^b / len < 2 turns on average (one where len is a power of
    // two); the second is taken with a select, since whether it is needed
    // is a coin toss to the branch predictor (a sixth less time a draw at
    // 32 spp, `cargo bench --bench sampler_cost`), and more in a loop.
    let (k0, k1) = (key.wrapping_mul(0x2c1b_3c6d), key.rotate_left(16) | 1);
    let turn = |mut x: u32| {
        x = (x ^ k0).wrapping_mul(k1) & mask;
        x ^= x >> shift;
        x = (x ^ (key >> 9)).wrapping_mul(0x6d2b_79f5) & mask;
        x ^ (x >> shift)
    };
    let t0 = turn(i);
    let t1 = turn(t0);
    let mut x = if t0 < len { t0 } else { t1 };
    while x >= len {
        x = turn(x);
    }
    // The rotation, (key · len) >> 32, is within 1 / 2^32 of uniform
    // over 0..len, without a division.
    let rotation = ((key.rotate_left(7) as u64 * len as u64) >> 32) as u32;
    // x + rotation modulo len for any len (the sum may wrap past 2^32 once
    // len > 2^31), in a form LLVM keeps as a select: as a branch it is a
    // coin toss that doubled the draw's time.
    let y = x.wrapping_add(rotation);
    if y >= len || y < x {
        y.wrapping_sub(len)
    } else {
        y
    }
}

/// A 32-bit hash of (value, key), for the jitter.
#[inline]
fn hash32(v: u32, key: u32) -> u32 {
    mix64((v as u64) << 32 | key as u64) as u32
}

/// `(cell + jitter) / cells` as an f32 in its stratum
/// [cell / cells, (cell + 1) / cells) and below 1: rounded from f64 and
/// moved back by an ulp where rounding took it across a boundary. (The
/// boundaries, products with the f64 reciprocal, are within 1e-16 of
/// themselves: exact where an f32 can lie on one, cells a power of two.)
#[inline]
fn place(cell: u32, jitter: f32, cells: u32) -> f32 {
    let inv = 1.0 / cells as f64;
    let (lo, hi) = (cell as f64 * inv, (cell + 1) as f64 * inv);
    let v = ((cell as f64 + jitter as f64) * inv) as f32;
    let v = if v as f64 >= hi { v.next_down() } else { v };
    let v = if (v as f64) < lo { v.next_up() } else { v };
    v.min(ONE_BELOW)
}

/// Sample `index` (< m·n) of a 2D draw on the grid (m, n) of
/// [`strata`] (n columns, m rows), the draw's numbers all from the 64-bit
/// `key`.
#[inline]
pub fn draw_2d(index: u32, (m, n): (u32, u32), key: u64) -> Vec2 {
    let (lo, hi) = (key as u32, (key >> 32) as u32);
    // The draw's own order of the cells, then the cell's column and row.
    let cell = permute(index, m * n, lo);
    let (col, row) = (cell % n, cell / n);
    // Correlated: the fine column within a column (one of m) depends on
    // the row only, the fine row within a row (one of n) on the column
    // only, each by one permutation for the whole draw; so the fine
    // columns and rows each get one sample.
    let sub_x = permute(row, m, hi ^ 0x5bd1_e995);
    let sub_y = permute(col, n, hi.rotate_left(13) ^ 0x1b87_3593);
    let jx = unit_f32(hash32(cell, lo ^ hi.rotate_left(7)));
    let jy = unit_f32(hash32(cell, hi ^ 0xcc9e_2d51));
    Vec2::new(
        place(col * m + sub_x, jx, m * n),
        place(row * n + sub_y, jy, m * n),
    )
}

/// Sample `index` (< m·n) of a 1D draw: one sample in each of the m·n
/// strata of [0, 1) (at most one where the pixel has fewer samples), in
/// the key's order, jittered.
#[inline]
pub fn draw_1d(index: u32, (m, n): (u32, u32), key: u64) -> f32 {
    let (lo, hi) = (key as u32, (key >> 32) as u32);
    let stratum = permute(index, m * n, lo);
    place(stratum, unit_f32(hash32(stratum, hi)), m * n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_holds_every_sample_and_is_nearly_square() {
        for count in (1..=5000u32).chain(MAX_CELLS - 5000..=MAX_CELLS) {
            let (m, n) = strata(count);
            assert!(m * n >= count && m * (n - 1) < count, "{count}: {m}x{n}");
            assert!(m <= n && n - m <= 2, "{count}: {m}x{n}");
            assert_eq!(Grid::new(count).dims(), (m, n), "{count}");
        }
        // Larger counts take grids of MAX_CELLS (`PixelSampler::sample`).
        for count in [MAX_CELLS + 1, u32::MAX] {
            assert_eq!(strata(count), (4096, 4096), "{count}");
        }
        assert_eq!(strata(64), (8, 8));
        assert_eq!(strata(256), (16, 16));
        assert_eq!(strata(32), (5, 7));
    }

    #[test]
    fn permutations_are_bijections_with_uniform_images() {
        for len in [1u32, 2, 3, 5, 7, 8, 16, 33, 100, 1024, 4099] {
            for key in [0u32, 1, 0xdead_beef, 0x8000_0000, u32::MAX] {
                let mut seen = vec![false; len as usize];
                for i in 0..len {
                    let p = permute(i, len, key);
                    assert!(p < len && !seen[p as usize], "len {len} key {key:#x}");
                    seen[p as usize] = true;
                }
            }
        }
        // Indices near the top of the largest domains stay below len (no
        // overflow in the rotation).
        for len in [MAX_CELLS, MAX_CELLS - 1, u32::MAX] {
            for key in [0u32, 0xdead_beef, u32::MAX] {
                for i in [0, len / 2, len - 2, len - 1] {
                    assert!(permute(i, len, key) < len, "len {len} key {key:#x} i {i}");
                }
            }
        }
        // Where index 0 goes, over many keys: uniform over 0..len (a
        // chi-square test at 5 sigma of its 6 degrees of freedom).
        let len = 7u32;
        let trials = 70_000u32;
        let mut hits = [0u32; 7];
        for k in 0..trials {
            let key = hash32(k, 0x1234_5678);
            hits[permute(0, len, key) as usize] += 1;
        }
        let expect = trials as f64 / len as f64;
        let chi2: f64 = hits
            .iter()
            .map(|&h| (h as f64 - expect).powi(2) / expect)
            .sum();
        assert!(chi2 < 6.0 + 5.0 * 12f64.sqrt(), "chi2 {chi2}: {hits:?}");
    }

    /// The cells, fine columns and fine rows of one draw's points.
    fn strata_of(count: u32, key: u64) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
        let (m, n) = strata(count);
        let (mut cells, mut cols, mut rows) = (vec![], vec![], vec![]);
        for i in 0..count {
            let p = draw_2d(i, (m, n), key);
            assert!(
                (0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y),
                "{p}"
            );
            let fine = |v: f32| (v as f64 * (m * n) as f64).floor() as u32;
            let (x, y) = (fine(p.x), fine(p.y));
            // n columns of m fine columns, m rows of n fine rows.
            cells.push((y / n) * n + x / m);
            cols.push(x);
            rows.push(y);
        }
        (cells, cols, rows)
    }

    fn distinct(mut v: Vec<u32>) -> bool {
        let len = v.len();
        v.sort_unstable();
        v.dedup();
        v.len() == len
    }

    #[test]
    fn a_draw_puts_one_sample_in_each_cell_fine_column_and_fine_row() {
        for count in [1u32, 4, 16, 32, 64, 100, 128, 256, 1000] {
            for key in [0u64, 7, 0x0123_4567_89ab_cdef, u64::MAX] {
                let (cells, cols, rows) = strata_of(count, key);
                assert!(distinct(cells), "cells, count {count} key {key:#x}");
                assert!(distinct(cols), "fine columns, count {count} key {key:#x}");
                assert!(distinct(rows), "fine rows, count {count} key {key:#x}");
            }
        }
    }

    #[test]
    fn one_dimensional_draws_fill_every_stratum_once() {
        for count in [1u32, 3, 64, 250] {
            let (m, n) = strata(count);
            let mut s: Vec<u32> = (0..count)
                .map(|i| {
                    let u = draw_1d(i, (m, n), 0x42_0000_0017);
                    (u as f64 * (m * n) as f64).floor() as u32
                })
                .collect();
            s.sort_unstable();
            s.dedup();
            assert_eq!(s.len(), count as usize, "count {count}");
            if m * n == count {
                assert_eq!(s, (0..count).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn a_sample_is_uniform_over_keys() {
        // Sample 5 of 16 over 40 000 keys: its mean and its share of each
        // quarter of the square, within 5 standard errors.
        let keys = 40_000u64;
        let (mut sx, mut sy) = (0.0f64, 0.0f64);
        let mut quarters = [0u32; 4];
        for k in 0..keys {
            let key = mix64(k);
            let p = draw_2d(5, (4, 4), key);
            sx += p.x as f64;
            sy += p.y as f64;
            quarters[(p.x >= 0.5) as usize + 2 * (p.y >= 0.5) as usize] += 1;
        }
        let se = (1.0 / 12.0 / keys as f64).sqrt();
        assert!(
            (sx / keys as f64 - 0.5).abs() < 5.0 * se,
            "{}",
            sx / keys as f64
        );
        assert!(
            (sy / keys as f64 - 0.5).abs() < 5.0 * se,
            "{}",
            sy / keys as f64
        );
        let q_se = (keys as f64 * 0.25 * 0.75).sqrt();
        for q in quarters {
            assert!(
                (q as f64 - keys as f64 / 4.0).abs() < 5.0 * q_se,
                "{quarters:?}"
            );
        }
    }
}
