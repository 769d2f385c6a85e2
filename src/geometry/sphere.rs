//! The analytic sphere: intersection, surface coordinates and partials as
//! the lecture notes derive them,
//! `p(u,v) = c + r (sin πv cos 2πu, sin πv sin 2πu, cos πv)`.

use crate::geometry::interaction::LocalGeometry;
use crate::geometry::ray::{gamma, Ray};
use glam::{DVec3, Vec2, Vec3};
use std::f32::consts::PI;

/// A sphere whose centre and radius are each held as an unevaluated sum of
/// two f32s (`center + center_lo`, `radius + radius_lo`), so that it keeps
/// its f64 place wherever it sits in the render frame: a ground sphere of
/// radius 1e6 under unit spheres would otherwise move by ~0.03 units
/// relative to them when its centre is rounded to f32.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// The f32 nearest the centre.
    pub center: Vec3,
    /// The f32 nearest the radius.
    pub radius: f32,
    /// What `center` leaves out of the f64 centre.
    pub center_lo: Vec3,
    /// What `radius` leaves out of the f64 radius.
    pub radius_lo: f32,
}

impl Sphere {
    pub fn new(center: Vec3, radius: f32) -> Self {
        Sphere {
            center,
            radius,
            center_lo: Vec3::ZERO,
            radius_lo: 0.0,
        }
    }

    /// A sphere that keeps an f64 centre and radius to about 48 bits.
    pub fn from_f64(center: DVec3, radius: f64) -> Self {
        let c = center.as_vec3();
        let r = radius as f32;
        Sphere {
            center: c,
            radius: r,
            center_lo: (center - c.as_dvec3()).as_vec3(),
            radius_lo: (radius - r as f64) as f32,
        }
    }

    #[inline]
    pub fn center_f64(&self) -> DVec3 {
        self.center.as_dvec3() + self.center_lo.as_dvec3()
    }

    #[inline]
    pub fn radius_f64(&self) -> f64 {
        self.radius as f64 + self.radius_lo as f64
    }

    /// Whether `p` lies inside or on the sphere (in f64).
    pub fn contains(&self, p: Vec3) -> bool {
        let r = self.radius_f64();
        (p.as_dvec3() - self.center_f64()).length_squared() <= r * r
    }

    /// Distance to the first hit in (0, ray.t_max), if any.
    ///
    /// The quadratic is solved in f64 with the discriminant in the form of
    /// Ray Tracing Gems ch. 7 (`r² − |f − (f·d) d|²`, here factored as
    /// `(r − |l|)(r + |l|)`, so no cancellation between b² and 4ac nor
    /// between r² and |l|² for grazing rays) and the roots by
    /// `q = −b' − sign(b')√Δ`, `t = c/q, q/a`, with `c = (|f| − r)(|f| + r)`,
    /// so neither root loses digits to cancellation. docs/robustness.md
    /// measures it against an f32 version with a refinement step.
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let d = ray.direction.as_dvec3();
        let center = self.center_f64();
        let f = ray.origin.as_dvec3() - center;
        let r = self.radius_f64();
        let a = d.length_squared();
        // Half of the usual b.
        let b = f.dot(d);
        let f2 = f.length_squared();
        // An origin outside, moving away from the centre (rays leaving a
        // sphere's surface outward, by far the commonest miss): both roots
        // are negative (their sum −2b/a ≤ 0, their product c/a > 0), and
        // the full test below returns None for them too, with or without
        // the on-surface rule (|f|² > fl(r²) gives a rounded |f| ≥ r, so
        // c ≥ 0 and q ≤ 0). Leaving here skips its divisions and roots.
        if b >= 0.0 && f2 > r * r {
            return None;
        }
        // l is the distance from the centre to the line. A miss by more than
        // rounding leaves before the square roots and divisions: l² >
        // r²(1 + 8ε) gives a rounded l above r, so `disc` below would be
        // negative too (same hits, only sooner).
        let l2 = (f - d * (b / a)).length_squared();
        if !(l2 <= r * r * (1.0 + 8.0 * f64::EPSILON)) {
            return None;
        }
        let l = l2.sqrt();
        let disc = a * ((r - l) * (r + l));
        if !(disc >= 0.0) {
            return None;
        }
        let fl = f2.sqrt();
        let c = (fl - r) * (fl + r);
        let q = -b - b.signum() * disc.sqrt();
        let (t0, t1) = if q == 0.0 {
            (0.0, 0.0)
        } else {
            let (x, y) = (c / q, q / a);
            if x < y {
                (x, y)
            } else {
                (y, x)
            }
        };
        // An origin on the surface up to its own rounding to f32 (a user's
        // ray started on the sphere) has one root that is zero in exact
        // arithmetic: drop it, keep the other. The tolerance is the f32
        // rounding of the origin only (the centre and radius are exact to
        // f64), so an origin merely near the sphere (a ray spawned from a
        // surface touching it) keeps its near root and cannot tunnel
        // through. Rays spawned from this sphere are offset beyond their
        // error bound and need no such rule.
        let tol = f32::EPSILON as f64 * ray.origin.length() as f64
            + 16.0 * f64::EPSILON * (center.abs().max_element() + r);
        let (t0, t1) = if (fl - r).abs() <= tol {
            if t0.abs() < t1.abs() {
                (t1, t1)
            } else {
                (t0, t0)
            }
        } else {
            (t0, t1)
        };
        let t_max = ray.t_max as f64;
        for t in [t0, t1] {
            if t > 0.0 && t < t_max {
                let t32 = t as f32;
                // Rounding to f32 must not move a hit out of range.
                if t32 > 0.0 && t32 < ray.t_max {
                    return Some(t32);
                }
            }
        }
        None
    }

    /// Surface geometry at the hit point of `ray` at distance `t`. The
    /// point is reprojected onto the sphere, which bounds its error by a
    /// few ulps of its coordinates (pbrt-v4's argument).
    /// With `parametric` false, uv and the partials are left zero (hits
    /// whose scene reads neither: no textures, no differentials, no uv
    /// AOV), which saves an atan2 and an acos.
    pub fn geometry_at(&self, ray: &Ray, t: f32, parametric: bool) -> LocalGeometry {
        let hit = ray.origin.as_dvec3() + ray.direction.as_dvec3() * t as f64;
        // Projected onto the sphere there.
        self.geometry_from_local_with(hit - self.center_f64(), parametric)
    }

    /// Geometry at a point given relative to the centre, projected onto
    /// the sphere first (a sampled direction is a unit vector only up to
    /// rounding).
    pub fn geometry_from_local(&self, local: DVec3) -> LocalGeometry {
        self.geometry_from_local_with(local, true)
    }

    /// Position, error bound and normal only (uv and partials zero), as
    /// light sampling needs them.
    pub fn point_from_local(&self, local: DVec3) -> LocalGeometry {
        self.geometry_from_local_with(local, false)
    }

    fn geometry_from_local_with(&self, local: DVec3, parametric: bool) -> LocalGeometry {
        let r = self.radius_f64();
        let center = self.center_f64();
        let len = local.length();
        let local = if len > 0.0 && len.is_finite() {
            local * (r / len)
        } else {
            DVec3::new(0.0, 0.0, r)
        };
        let p = (center + local).as_vec3();
        // `p` is the f64 point rounded once to f32 (half an ulp per axis,
        // bounded with margin by γ(2)|p|), and the f64 point is on the
        // sphere to a few f64 ulps of its size.
        let p_error = gamma(2) * p.abs()
            + Vec3::splat((16.0 * f64::EPSILON * (center.abs().max_element() + r)) as f32);
        let n = (local / r).as_vec3();
        if !parametric {
            return LocalGeometry::point(p, p_error, n);
        }
        let rho = (local.x * local.x + local.y * local.y).sqrt();
        let mut phi = local.y.atan2(local.x);
        if phi < 0.0 {
            phi += 2.0 * std::f64::consts::PI;
        }
        let theta = (local.z / r).clamp(-1.0, 1.0).acos();
        let u = (phi / (2.0 * std::f64::consts::PI)) as f32;
        let v = (theta / std::f64::consts::PI) as f32;
        // ∂p/∂u = 2π r (−sin πv sin 2πu, sin πv cos 2πu, 0) = 2π (−y, x, 0)
        let dpdu = (2.0 * PI) * Vec3::new(-local.y as f32, local.x as f32, 0.0);
        // ∂p/∂v = π r (cos πv cos 2πu, cos πv sin 2πu, −sin πv)
        let (cos_phi, sin_phi) = if rho > 0.0 {
            (local.x / rho, local.y / rho)
        } else {
            (1.0, 0.0)
        };
        let dpdv = PI
            * Vec3::new(
                (local.z * cos_phi) as f32,
                (local.z * sin_phi) as f32,
                -rho as f32,
            );
        let inv_r = (1.0 / r) as f32;
        LocalGeometry {
            p,
            p_error,
            n,
            uv: Vec2::new(u, v),
            dpdu,
            dpdv,
            dndu: dpdu * inv_r,
            dndv: dpdv * inv_r,
        }
    }

    pub fn area(&self) -> f32 {
        4.0 * PI * self.radius * self.radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_from_outside_and_inside() {
        let s = Sphere::new(Vec3::new(0.0, 0.0, -5.0), 1.0);
        let ray = Ray::new(Vec3::ZERO, -Vec3::Z, f32::INFINITY);
        assert!((s.intersect(&ray).unwrap() - 4.0).abs() < 1e-6);
        let inside = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::X, f32::INFINITY);
        assert!((s.intersect(&inside).unwrap() - 1.0).abs() < 1e-6);
        let short = Ray::new(Vec3::ZERO, -Vec3::Z, 3.9);
        assert_eq!(s.intersect(&short), None);
    }

    /// Origins just outside, at 1.001 radii, in every direction: rays that
    /// skim inward (f·d slightly negative) hit, outward ones miss, as the
    /// textbook quadratic in f64 says wherever it is far from tangency.
    #[test]
    fn rays_from_just_outside_hit_exactly_when_they_head_in() {
        let s = Sphere::new(Vec3::new(0.3, -0.2, 0.1), 1.0);
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(747796405).wrapping_add(2891336453);
            (state >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        let (mut hits, mut checked) = (0, 0);
        for _ in 0..20000 {
            let v = Vec3::new(next(), next(), next());
            let w = Vec3::new(next(), next(), next());
            if v.length() < 0.1 || w.length() < 0.1 {
                continue;
            }
            let origin = s.center + v.normalize() * 1.001;
            let d = w.normalize();
            let f = origin.as_dvec3() - s.center.as_dvec3();
            let dd = d.as_dvec3();
            let (a, b, c) = (dd.dot(dd), f.dot(dd), f.dot(f) - 1.0);
            let disc = b * b - a * c;
            if disc.abs() < 1e-6 {
                continue;
            }
            // Outside, both roots have one sign: the nearer is c / q.
            let q = -b - b.signum() * disc.max(0.0).sqrt();
            let expected = (disc > 0.0)
                .then(|| (c / q).min(q / a))
                .filter(|&t| t > 0.0);
            let got = s.intersect(&Ray::new(origin, d, f32::INFINITY));
            match (expected, got) {
                (Some(t), Some(g)) => assert!((g as f64 - t).abs() < 1e-6 * t, "{t} {g}"),
                (None, None) => {}
                _ => panic!("{origin:?} {d:?}: expected {expected:?}, got {got:?}"),
            }
            hits += expected.is_some() as u32;
            checked += 1;
        }
        assert!(hits > 1000 && checked - hits > 1000, "{hits} of {checked}");
    }
}
