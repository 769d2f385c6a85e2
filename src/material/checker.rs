//! The checkerboard box-filtered in closed form.
//!
//! With the square wave `g(x) = (−1)^⌊x⌋`, the checker is color0 where
//! `g(s) g(t) = 1` and color1 where it is −1, so the weight of color1 at a
//! point is `(1 − g(s) g(t)) / 2`. Over a box [s0, s1] × [t0, t1] the
//! average of the product is the product of the averages (the box is
//! separable), and g's antiderivative is the triangle wave
//! `G(x) = 1 − |x mod 2 − 1|`, so the box average of the weight is exact:
//! `(1 − ḡ_s ḡ_t) / 2` with `ḡ = (G(x1) − G(x0)) / (x1 − x0)`.

use crate::geometry::floor::floor_f64 as floor;
use crate::geometry::CellMap;
use glam::Vec2;

/// `x mod 2` in [0, 2), by floor: `rem_euclid` is a call to fmod, several
/// times slower, and this runs at every filtered hit.
#[inline]
fn mod2(x: f64) -> f64 {
    x - 2.0 * floor(0.5 * x)
}

/// ∫₀ˣ (−1)^⌊ξ⌋ dξ.
#[inline]
fn triangle_wave(x: f64) -> f64 {
    1.0 - (mod2(x) - 1.0).abs()
}

/// The average of the square wave over [a, b]; its value at the midpoint
/// when the interval is too short to divide by.
#[inline]
fn square_wave_average(a: f64, b: f64) -> f64 {
    let w = b - a;
    if w > 1e-9 * (1.0 + a.abs().max(b.abs())) {
        (triangle_wave(b) - triangle_wave(a)) / w
    } else if mod2((a + b) * 0.5) < 1.0 {
        1.0
    } else {
        -1.0
    }
}

/// [`square_wave_average`] over [x − h, x + h] with 1 / 2h given (0: too
/// short to divide by, the value at `x`).
#[inline(always)]
fn square_wave_average_given(x: f64, h: f64, inv_width: f64) -> f64 {
    if inv_width > 0.0 {
        (triangle_wave(x + h) - triangle_wave(x - h)) * inv_width
    } else if mod2(x) < 1.0 {
        1.0
    } else {
        -1.0
    }
}

/// The fraction of the box [s0, s1] × [t0, t1] (in checker squares: square
/// (i, j) is color0 when i + j is even) that is color1.
#[inline]
pub fn checker_box_average(s0: f64, s1: f64, t0: f64, t1: f64) -> f64 {
    (1.0 - square_wave_average(s0, s1) * square_wave_average(t0, t1)) * 0.5
}

/// The most slices [`checker_footprint_average`] cuts a footprint into.
pub const MAX_FOOTPRINT_SLICES: usize = 4;

/// The fraction of the parallelogram `c ± ½a ± ½b` (in checker squares)
/// that is color1, approximately: the parallelogram is cut across its
/// longer side into slices about as long as the shorter side is wide (at
/// most [`MAX_FOOTPRINT_SLICES`]), and each slice counts with its bounding
/// box's exact average. One box over the whole parallelogram would blur a
/// long diagonal footprint, the usual one on a plane seen at a grazing
/// angle, over a square as wide as it is long.
pub fn checker_footprint_average(c: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    // Most footprints lie inside one square (all of them where squares
    // span many pixels): the average is then the square's colour, exactly,
    // for four floors instead of the slices' divisions.
    let (hs, ht) = (
        0.5 * (a[0].abs() + b[0].abs()),
        0.5 * (a[1].abs() + b[1].abs()),
    );
    let (i, j) = (floor(c[0] - hs), floor(c[1] - ht));
    if floor(c[0] + hs) == i && floor(c[1] + ht) == j {
        return mod2(i + j);
    }
    let len2 = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
    let (long, short) = if len2(a) >= len2(b) { (a, b) } else { (b, a) };
    // As many slices as the bounding box is larger than the parallelogram
    // (rounded): none where the footprint lines up with the squares, as
    // many as it is long for wide where it runs diagonally.
    let bbox = (a[0].abs() + b[0].abs()) * (a[1].abs() + b[1].abs());
    let area = (a[0] * b[1] - a[1] * b[0]).abs();
    let mut n = 1;
    while n < MAX_FOOTPRINT_SLICES && !(bbox < (n as f64 + 0.5) * area) {
        n += 1;
    }
    let step = [long[0] / n as f64, long[1] / n as f64];
    let half = [
        0.5 * (step[0].abs() + short[0].abs()),
        0.5 * (step[1].abs() + short[1].abs()),
    ];
    // Every slice's box has the same sides: one division each.
    let reach = |i: usize| c[i].abs() + 0.5 * long[i].abs() + half[i];
    let inv = |i: usize| {
        let w = 2.0 * half[i];
        if w > 1e-9 * (1.0 + reach(i)) {
            1.0 / w
        } else {
            0.0
        }
    };
    let (inv_s, inv_t) = (inv(0), inv(1));
    let mut sum = 0.0;
    for k in 0..n {
        let f = (k as f64 + 0.5) - 0.5 * n as f64;
        let (s, t) = (c[0] + f * step[0], c[1] + f * step[1]);
        let gs = square_wave_average_given(s, half[0], inv_s);
        let gt = square_wave_average_given(t, half[1], inv_t);
        sum += (1.0 - gs * gt) * 0.5;
    }
    sum / n as f64
}

/// How far from affine a film cell's map must be (`CellMap`'s
/// `|da| + |db|`, the relative change of its denominator across the cell)
/// for [`checker_cell_average`] to cut it into pieces; below it the
/// first-order footprint about the cell's centre is used, which is the
/// same to second order.
pub const EXACT_CELL_BEND: f32 = 0.01;

/// The fraction of a film cell that is color1, the cell's map to the
/// squares being `cell` about `s` (`CellMap`, in squares): where the map
/// is projective enough to matter, the cell is cut into 2 × 2 pieces,
/// each averaged over its own parallelogram (the map's first order at the
/// piece's centre), so that the pieces tile the cell's true footprint to
/// second order in half the cell instead of in the whole cell (4 × 4
/// pieces measured no better on the grazing scenes, for twice the cost).
pub fn checker_cell_average(s: Vec2, cell: &CellMap) -> f64 {
    // A cell inside one square (its corners' box is: the map is
    // projective, so the cell is the convex hull of its corners) is that
    // square's colour.
    let corners = [(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)]
        .map(|(u, t)| (s + cell.at(u, t)).as_dvec2());
    let lo = corners.iter().fold(corners[0], |a, c| a.min(*c));
    let hi = corners.iter().fold(corners[0], |a, c| a.max(*c));
    let (i, j) = (floor(lo.x), floor(lo.y));
    if floor(hi.x) == i && floor(hi.y) == j {
        return mod2(i + j);
    }
    let k = if cell.da.abs() + cell.db.abs() < EXACT_CELL_BEND {
        1
    } else {
        2
    };
    let step = 1.0 / k as f32;
    let mut sum = 0.0;
    for j in 0..k {
        let t = (j as f32 + 0.5) * step - 0.5;
        for i in 0..k {
            let u = (i as f32 + 0.5) * step - 0.5;
            let at = cell.at(u, t);
            let inv = 1.0 / (1.0 + cell.da * u + cell.db * t);
            // ∂(N/D)/∂s = (na − (N/D)·da)/D, and likewise along t.
            let a = (cell.na - at * cell.da) * (inv * step);
            let b = (cell.nb - at * cell.db) * (inv * step);
            let c = (s + at).as_dvec2();
            sum += checker_footprint_average(c.into(), a.as_dvec2().into(), b.as_dvec2().into());
        }
    }
    sum / (k * k) as f64
}
