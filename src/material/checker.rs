//! The checkerboard box-filtered in closed form.
//!
//! With the square wave `g(x) = (−1)^⌊x⌋`, the checker is color0 where
//! `g(s) g(t) = 1` and color1 where it is −1, so the weight of color1 at a
//! point is `(1 − g(s) g(t)) / 2`. Over a box [s0, s1] × [t0, t1] the
//! average of the product is the product of the averages (the box is
//! separable), and g's antiderivative is the triangle wave
//! `G(x) = 1 − |x mod 2 − 1|`, so the box average of the weight is exact:
//! `(1 − ḡ_s ḡ_t) / 2` with `ḡ = (G(x1) − G(x0)) / (x1 − x0)`.

/// `x mod 2` in [0, 2), by floor: `rem_euclid` is a call to fmod, several
/// times slower, and this runs at every filtered hit.
fn mod2(x: f64) -> f64 {
    x - 2.0 * (0.5 * x).floor()
}

/// ∫₀ˣ (−1)^⌊ξ⌋ dξ.
fn triangle_wave(x: f64) -> f64 {
    1.0 - (mod2(x) - 1.0).abs()
}

/// The average of the square wave over [a, b]; its value at the midpoint
/// when the interval is too short to divide by.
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

/// The fraction of the box [s0, s1] × [t0, t1] (in checker squares: square
/// (i, j) is color0 when i + j is even) that is color1.
pub fn checker_box_average(s0: f64, s1: f64, t0: f64, t1: f64) -> f64 {
    (1.0 - square_wave_average(s0, s1) * square_wave_average(t0, t1)) * 0.5
}
