//! Rays and the robust spawning of rays from surfaces.

use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    /// Unit length for every ray the integrator traces, so `t` is a distance.
    pub direction: Vec3,
    pub t_max: f32,
}

impl Ray {
    pub fn new(origin: Vec3, direction: Vec3, t_max: f32) -> Self {
        Ray {
            origin,
            direction,
            t_max,
        }
    }

    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.direction * t
    }
}

/// `gamma(n)` of Higham's error analysis: a bound on the relative error of
/// `n` successive floating-point operations.
pub const fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5 * n as f32;
    e / (1.0 - e)
}

/// The next float toward +∞ (+∞ stays; −0 counts as 0).
#[cfg(test)]
fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    f32::from_bits(bits)
}

/// The next float toward −∞ (−∞ stays; +0 counts as −0).
#[cfg(test)]
fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    f32::from_bits(bits)
}

/// `v` moved one float up when `dir > 0`, down when `dir < 0`, unchanged
/// otherwise: `next_float_up` and `next_float_down` with selects instead
/// of branches (which side a ray leaves a surface on is a coin toss to the
/// branch predictor), on every non-NaN float; a NaN stays NaN. Down is up
/// mirrored: down(v) = −up(−v).
#[inline(always)]
fn step_float(v: f32, dir: f32) -> f32 {
    let down = dir < 0.0;
    // + 0.0 turns −0 into +0, as up wants; +∞ has no next float.
    let m = if down { -v } else { v } + 0.0;
    let b = m.to_bits();
    let up = if (b as i32) >= 0 {
        b.wrapping_add(1)
    } else {
        b.wrapping_sub(1)
    };
    // +∞ stays, and so does NaN (whose bits ± 1 could be a number).
    let up = if m < f32::INFINITY {
        f32::from_bits(up)
    } else {
        m
    };
    let r = if down { -up } else { up };
    if dir > 0.0 || down {
        r
    } else {
        v
    }
}

/// Move a surface point `p` (with absolute error bound `p_error` per axis)
/// off its surface, along the geometric normal `n` to the side `w` points
/// to, far enough that the rounded origin lies strictly on that side
/// (pbrt-v4's offset-by-error-bounds rule). A fixed epsilon would be too
/// large for small scenes and too small for large ones.
// Inline across crates too: benches/wavefront_probe.rs vectorizes it in
// its shading loop (called, the loop stays scalar).
#[inline(always)]
pub fn offset_ray_origin(p: Vec3, p_error: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(p_error);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let po = p + offset;
    Vec3::new(
        step_float(po.x, offset.x),
        step_float(po.y, offset.y),
        step_float(po.z, offset.z),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_float_steps_one_ulp() {
        assert_eq!(next_float_up(1.0), 1.0 + f32::EPSILON);
        assert_eq!(next_float_down(1.0), 1.0 - f32::EPSILON / 2.0);
        assert_eq!(next_float_up(0.0), f32::from_bits(1));
        assert_eq!(next_float_down(0.0), -f32::from_bits(1));
        assert_eq!(next_float_up(-0.0), f32::from_bits(1));
    }

    #[test]
    fn step_float_is_next_float_up_and_down() {
        let mut vals = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::from_bits(1),
            -f32::from_bits(1),
            f32::MAX,
            -f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        let mut h = 0x1234_5678_9abc_def0u64;
        let mut nans = vec![
            f32::NAN,
            f32::from_bits(0x7fff_ffff),
            f32::from_bits(0xffbf_ffff),
        ];
        for _ in 0..100_000 {
            h = crate::sampling::sampler::mix64(h);
            let v = f32::from_bits(h as u32);
            if v.is_nan() {
                nans.push(v);
            } else {
                vals.push(v);
            }
        }
        // NaN stays NaN (the branchy definition could step one to ±∞).
        for v in nans {
            assert!(step_float(v, 1.0).is_nan() && step_float(v, -1.0).is_nan());
        }
        for v in vals {
            for (dir, want) in [
                (1.0, next_float_up(v)),
                (1e-30, next_float_up(v)),
                (-2.0, next_float_down(v)),
                (-1e-30, next_float_down(v)),
                (0.0, v),
                (-0.0, v),
                (f32::NAN, v),
            ] {
                let got = step_float(v, dir);
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "{v:e} ({:#x}), {dir}",
                    v.to_bits()
                );
            }
        }
    }

    #[test]
    fn offset_goes_to_the_side_of_w() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        let err = Vec3::splat(1e-6);
        let n = Vec3::Z;
        let up = offset_ray_origin(p, err, n, Vec3::new(0.3, 0.0, 1.0));
        let down = offset_ray_origin(p, err, n, Vec3::new(0.3, 0.0, -1.0));
        assert!(up.z > p.z + 1e-6 * 0.999);
        assert!(down.z < p.z - 1e-6 * 0.999);
        assert_eq!(up.x, p.x);
    }
}
