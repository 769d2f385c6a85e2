//! Ray–sphere intersection variants, for the accuracy table
//! (`robustness_table.rs`) and the cost benchmark
//! (`benches/sphere_bench.rs`).
//! Each returns the first hit distance in (0, ∞). The renderer uses
//! `Sphere::intersect` (f64, `ours`).
#![allow(dead_code)]

use glam::{DVec3, Vec3};
use limn::geometry::sphere::Sphere;
use limn::geometry::Ray;

/// The textbook quadratic in f32: b² − 4ac, t = (−b ∓ √Δ) / 2a.
#[inline(never)]
pub fn naive_f32(c: Vec3, r: f32, o: Vec3, d: Vec3) -> Option<f32> {
    let f = o - c;
    let a = d.dot(d);
    let b = 2.0 * f.dot(d);
    let cc = f.dot(f) - r * r;
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let t0 = (-b - s) / (2.0 * a);
    let t1 = (-b + s) / (2.0 * a);
    if t0 > 0.0 {
        Some(t0)
    } else if t1 > 0.0 {
        Some(t1)
    } else {
        None
    }
}

/// Ray Tracing Gems ch. 7 in f32: the discriminant as r² − |f − (f·d)d|²
/// and the roots c/q, q/a with q = −b − sign(b)√Δ.
#[inline(always)]
fn rtg7_roots(c: Vec3, r: f32, o: Vec3, d: Vec3) -> Option<(f32, f32)> {
    let f = o - c;
    let a = d.dot(d);
    let b = f.dot(d);
    let l = f - d * (b / a);
    let ll = l.length();
    let disc = a * ((r - ll) * (r + ll));
    if disc < 0.0 {
        return None;
    }
    let fl = f.length();
    let cc = (fl - r) * (fl + r);
    let q = -b - b.signum() * disc.sqrt();
    if q == 0.0 {
        return None;
    }
    let (x, y) = (cc / q, q / a);
    Some((x.min(y), x.max(y)))
}

#[inline(never)]
pub fn rtg7_f32(c: Vec3, r: f32, o: Vec3, d: Vec3) -> Option<f32> {
    let (t0, t1) = rtg7_roots(c, r, o, d)?;
    if t0 > 0.0 {
        Some(t0)
    } else if t1 > 0.0 {
        Some(t1)
    } else {
        None
    }
}

/// RTG7 in f32 with the origin first moved to the ray's closest approach
/// to the centre (t_c = −f·d), where |f| is at most about r, so that the
/// discriminant no longer loses the digits of a far origin; then one
/// refinement from the first estimate of the hit point. The f32 refinement
/// the chapter suggests for distant spheres.
#[inline(never)]
pub fn rtg7_f32_refined(c: Vec3, r: f32, o: Vec3, d: Vec3) -> Option<f32> {
    let tc = (c - o).dot(d) / d.dot(d);
    let tc = tc.max(0.0);
    let o2 = o + d * tc;
    let (t0, t1) = rtg7_roots(c, r, o2, d)?;
    let t = if t0 + tc > 0.0 {
        t0
    } else if t1 + tc > 0.0 {
        t1
    } else {
        return None;
    };
    // Refine from the estimate of the hit point.
    let p = o2 + d * t;
    let dt = match rtg7_roots(c, r, p, d) {
        Some((a, b)) => {
            if a.abs() < b.abs() {
                a
            } else {
                b
            }
        }
        None => 0.0,
    };
    let total = tc + t + dt;
    if total > 0.0 {
        Some(total)
    } else {
        None
    }
}

/// The renderer's: f64 throughout, from the sphere's hi+lo centre.
#[inline(never)]
pub fn ours(s: &Sphere, ray: &Ray) -> Option<f32> {
    s.intersect(ray)
}

/// The f32 inputs taken exactly, solved in f64 with one Newton step.
pub fn reference(c: DVec3, r: f64, o: Vec3, d: Vec3) -> Option<f64> {
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let f = o - c;
    let a = d.dot(d);
    let b = f.dot(d);
    let l = (f - d * (b / a)).length();
    let disc = a * (r - l) * (r + l);
    if disc < 0.0 {
        return None;
    }
    let fl = f.length();
    let cc = (fl - r) * (fl + r);
    let q = -b - b.signum() * disc.sqrt();
    let (t0, t1) = (cc / q, q / a);
    let (t0, t1) = (t0.min(t1), t0.max(t1));
    let t = if t0 > 0.0 { t0 } else { t1 };
    if t <= 0.0 {
        return None;
    }
    let g = (f + d * t).length_squared() - r * r;
    let dg = 2.0 * (f + d * t).dot(d);
    Some(if dg != 0.0 { t - g / dg } else { t })
}

/// A deterministic uniform stream.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        (limn::sampling::sampler::mix64(self.0) >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn unit(&mut self) -> DVec3 {
        let z = 1.0 - 2.0 * self.next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * std::f64::consts::PI * self.next();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}
