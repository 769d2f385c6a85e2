//! The analytic sphere: intersection, surface coordinates and partials as
//! the lecture notes derive them,
//! `p(u,v) = c + r (sin πv cos 2πu, sin πv sin 2πu, cos πv)`.

use crate::geometry::ray::{gamma, Ray};
use glam::{DVec3, Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

/// The local geometry at a point of a sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereGeometry {
    pub p: Vec3,
    pub p_error: Vec3,
    /// Outward unit normal (the side a sphere light emits to).
    pub n: Vec3,
    pub uv: Vec2,
    pub dpdu: Vec3,
    pub dpdv: Vec3,
    pub dndu: Vec3,
    pub dndv: Vec3,
}

impl Sphere {
    pub fn new(center: Vec3, radius: f32) -> Self {
        Sphere { center, radius }
    }

    /// Distance to the first hit in (0, ray.t_max), if any.
    ///
    /// The quadratic is solved in f64 with the discriminant in the form of
    /// Ray Tracing Gems ch. 7 (`r² − |f − (f·d) d|²`, no cancellation
    /// between b² and 4ac) and the roots by `q = −b' − sign(b')√Δ`,
    /// `t = c/q, q/a`, so neither root loses digits to cancellation.
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let d = ray.direction.as_dvec3();
        let f = ray.origin.as_dvec3() - self.center.as_dvec3();
        let r = self.radius as f64;
        let a = d.length_squared();
        let b = f.dot(d); // half of the usual b
        let c = f.length_squared() - r * r;
        let l = f - d * (b / a);
        let disc = a * (r * r - l.length_squared());
        if disc < 0.0 {
            return None;
        }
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
        // An origin on the surface up to the rounding of f32 coordinates (a
        // ray spawned from this sphere, or a user's ray started on it) has
        // one root that is zero in exact arithmetic: drop it, keep the other.
        let scale =
            ray.origin.abs().max_element() as f64 + self.center.abs().max_element() as f64 + r;
        let on_surface = (f.length() - r).abs() <= 8.0 * f32::EPSILON as f64 * scale;
        let (t0, t1) = if on_surface {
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
    pub fn geometry_at(&self, ray: &Ray, t: f32) -> SphereGeometry {
        let hit = ray.origin.as_dvec3() + ray.direction.as_dvec3() * t as f64;
        let local = hit - self.center.as_dvec3();
        let len = local.length();
        let local = if len > 0.0 {
            local * (self.radius as f64 / len)
        } else {
            DVec3::new(0.0, 0.0, self.radius as f64)
        };
        self.geometry_from_local(local)
    }

    /// Geometry at a point given relative to the centre (on the sphere).
    pub fn geometry_from_local(&self, local: DVec3) -> SphereGeometry {
        let r = self.radius as f64;
        let p = (self.center.as_dvec3() + local).as_vec3();
        let local32 = local.as_vec3();
        let p_error = gamma(6) * (local32.abs() + self.center.abs());
        let n = (local / r).as_vec3();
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
        let inv_r = 1.0 / self.radius;
        SphereGeometry {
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
}
