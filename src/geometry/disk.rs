//! The analytic disk: the unit disk x² + y² ≤ 1 in the plane z = 0, placed
//! by an affine map `p(x, y) = center + x·u + y·v` (u and v are the images
//! of the local x and y axes, so a non-uniform scale makes an ellipse).
//! Surface coordinates are polar, as in Mitsuba 3's `disk`:
//! `(s, t) = (r, φ / 2π)` with `(x, y) = r (cos φ, sin φ)`, φ in [0, 2π).

use crate::geometry::interaction::LocalGeometry;
use crate::geometry::ray::{gamma, Ray};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disk {
    pub center: Vec3,
    /// Where the local x axis goes (length: the radius along it).
    pub u: Vec3,
    /// Where the local y axis goes.
    pub v: Vec3,
    /// Whether the front is −(u × v): the placing map mirrors (a negative
    /// determinant), whose inverse transpose carries local +z to the side
    /// opposite u × v.
    pub flip: bool,
}

impl Disk {
    /// The unit normal on the front side (zero for a degenerate disk).
    #[inline]
    pub fn normal(&self) -> Vec3 {
        let n = self.u.cross(self.v).normalize_or_zero();
        if self.flip {
            -n
        } else {
            n
        }
    }

    /// The ellipse's area, π |u × v|.
    pub fn area(&self) -> f32 {
        PI * self.u.cross(self.v).length()
    }

    /// Box around the ellipse: along each axis the extent of
    /// `x·u + y·v` over the unit disk is `√(u_i² + v_i²)`, widened by a few
    /// ulps so the rounded box still contains it.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let e = (self.u * self.u + self.v * self.v).powf(0.5);
        let (lo, hi) = (self.center - e, self.center + e);
        let pad = |p: Vec3| (p.abs() + e) * gamma(4) + Vec3::splat(f32::MIN_POSITIVE);
        (lo - pad(lo), hi + pad(hi))
    }

    /// The local coordinates (x, y) of a point `q` of the plane, given
    /// relative to the centre: the solution of `q = x·u + y·v`.
    #[inline]
    fn local(&self, q: Vec3, m: Vec3, inv_m2: f32) -> Vec2 {
        Vec2::new(q.cross(self.v).dot(m), self.u.cross(q).dot(m)) * inv_m2
    }

    /// Distance to the hit in (0, ray.t_max), if any. The plane's
    /// distance is taken from the centre (`m·(c − o) / m·d`, m = u × v),
    /// so a ray spawned on the disk finds t ≈ 0 and no hit.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let m = self.u.cross(self.v);
        let denom = m.dot(ray.direction);
        let f = self.center - ray.origin;
        let t = m.dot(f) / denom;
        if !(t > 0.0 && t < ray.t_max) {
            return None;
        }
        let q = ray.direction * t - f;
        let inv_m2 = 1.0 / m.length_squared();
        let xy = self.local(q, m, inv_m2);
        (xy.length_squared() <= 1.0).then_some(t)
    }

    /// The point at local (x, y) and its error bound.
    #[inline]
    pub fn point(&self, xy: Vec2) -> (Vec3, Vec3) {
        let (a, b) = (self.u * xy.x, self.v * xy.y);
        let p = self.center + a + b;
        let p_error = gamma(3) * (self.center.abs() + a.abs() + b.abs());
        (p, p_error)
    }

    /// Surface geometry at the hit point of `ray` at distance `t`: the
    /// point is moved back onto the plane along the normal, which leaves
    /// its error to the few roundings of that step. With `parametric`
    /// false, uv and the partials are left zero (hits whose scene reads
    /// neither).
    pub fn geometry_at(&self, ray: &Ray, t: f32, parametric: bool) -> LocalGeometry {
        let m = self.u.cross(self.v);
        let n_plane = m.normalize_or_zero();
        let hit = ray.origin + ray.direction * t;
        let p = hit + n_plane * n_plane.dot(self.center - hit);
        let p_error = gamma(7) * (p.abs() + self.center.abs());
        let n = if self.flip { -n_plane } else { n_plane };
        if !parametric {
            return LocalGeometry::point(p, p_error, n);
        }
        let xy = self.local(p - self.center, m, 1.0 / m.length_squared());
        let r = xy.length();
        let (cos_phi, sin_phi) = if r > 0.0 {
            (xy.x / r, xy.y / r)
        } else {
            (1.0, 0.0)
        };
        let mut s = xy.y.atan2(xy.x) / (2.0 * PI);
        if s < 0.0 {
            s += 1.0;
        }
        // ∂p/∂r = u cos φ + v sin φ, ∂p/∂φ = r (−u sin φ + v cos φ), and
        // the second coordinate is φ / 2π.
        LocalGeometry {
            p,
            p_error,
            n,
            uv: Vec2::new(r.min(1.0), s.min(1.0 - f32::EPSILON / 2.0)),
            dpdu: self.u * cos_phi + self.v * sin_phi,
            dpdv: (self.v * cos_phi - self.u * sin_phi) * (2.0 * PI * r),
            // Flat: the normal does not change.
            dndu: Vec3::ZERO,
            dndv: Vec3::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipse() -> Disk {
        // Rotated, non-uniformly scaled, off the origin.
        Disk {
            center: Vec3::new(0.3, -0.2, 1.5),
            u: Vec3::new(0.8, 0.6, 0.0) * 2.0,
            v: Vec3::new(-0.6, 0.8, 0.0) * 0.5,
            flip: false,
        }
    }

    /// Hits exactly where the local point is inside the unit disk, at the
    /// distance to the plane; the local point recovers the map's inverse.
    #[test]
    fn hits_the_ellipse_and_only_it() {
        let d = ellipse();
        let mut state = 777u32;
        let mut next = || {
            state = state.wrapping_mul(747796405).wrapping_add(2891336453);
            (state >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20000 {
            let (x, y) = (1.3 * next(), 1.3 * next());
            let r2 = x * x + y * y;
            if (r2 - 1.0).abs() < 1e-3 {
                continue;
            }
            let target = d.center + d.u * x + d.v * y;
            let origin = Vec3::new(next(), next(), 4.0 + next());
            let dir = (target - origin).normalize();
            let got = d.intersect(&Ray::new(origin, dir, f32::INFINITY));
            let expected = (target - origin).length();
            match got {
                Some(t) => {
                    assert!(r2 < 1.0, "hit outside at ({x}, {y})");
                    assert!((t - expected).abs() < 1e-5 * expected, "{t} vs {expected}");
                    hits += 1;
                }
                None => {
                    assert!(r2 > 1.0, "missed inside at ({x}, {y})");
                    misses += 1;
                }
            }
        }
        assert!(hits > 5000 && misses > 5000, "{hits} {misses}");
    }

    #[test]
    fn rays_from_the_back_hit_too_and_parallel_rays_miss() {
        let d = ellipse();
        let below = Ray::new(d.center - Vec3::Z, Vec3::Z, f32::INFINITY);
        assert!((d.intersect(&below).unwrap() - 1.0).abs() < 1e-6);
        let along = Ray::new(d.center - 3.0 * d.u, d.u.normalize(), f32::INFINITY);
        assert_eq!(d.intersect(&along), None);
        let short = Ray::new(d.center + Vec3::Z, -Vec3::Z, 0.99);
        assert_eq!(d.intersect(&short), None);
    }

    /// A ray spawned from a hit, offset by the error bound along the
    /// normal, never meets the disk again, at grazing angles too.
    #[test]
    fn spawned_rays_do_not_hit_their_own_disk() {
        let d = Disk {
            center: Vec3::new(1234.5, -987.25, 77.0),
            u: Vec3::new(3.0, 0.1, 0.2),
            v: Vec3::new(-0.1, 2.5, 0.4),
            flip: true,
        };
        for k in 0..2000 {
            let a = k as f32 * 0.618;
            let target = d.center + d.u * (0.7 * a.cos()) + d.v * (0.7 * a.sin());
            let n = d.normal();
            let origin = target + n * 50.0 + d.u * (k as f32 * 0.01);
            let ray = Ray::new(origin, (target - origin).normalize(), f32::INFINITY);
            let t = d.intersect(&ray).expect("aimed at the disk");
            let g = d.geometry_at(&ray, t, true);
            // Out on the side it came from, grazing.
            let out = (ray.direction - 2.0 * ray.direction.dot(n) * n + d.u * 40.0).normalize();
            let o = crate::geometry::offset_ray_origin(g.p, g.p_error, g.n, out);
            assert_eq!(
                d.intersect(&Ray::new(o, out, f32::INFINITY)),
                None,
                "ray {k}"
            );
        }
    }

    /// uv and the partials match the parametrization
    /// p(s, t) = c + s (cos 2πt · u + sin 2πt · v) by finite differences.
    #[test]
    fn uv_and_partials_follow_the_polar_parametrization() {
        let d = ellipse();
        let p = |s: f64, t: f64| {
            let (sin, cos) = (2.0 * std::f64::consts::PI * t).sin_cos();
            d.center.as_dvec3() + s * (cos * d.u.as_dvec3() + sin * d.v.as_dvec3())
        };
        for &(s, t) in &[(0.5, 0.1), (0.9, 0.45), (0.2, 0.8), (0.99, 0.999)] {
            let target = p(s, t).as_vec3();
            let origin = target + Vec3::new(0.1, 0.2, 3.0);
            let ray = Ray::new(origin, (target - origin).normalize(), f32::INFINITY);
            let hit = d.intersect(&ray).unwrap();
            let g = d.geometry_at(&ray, hit, true);
            assert!(
                (g.uv.x as f64 - s).abs() < 1e-5 && (g.uv.y as f64 - t).abs() < 1e-5,
                "{:?} vs ({s}, {t})",
                g.uv
            );
            let h = 1e-6;
            let dpds = (p(s + h, t) - p(s - h, t)) / (2.0 * h);
            let dpdt = (p(s, t + h) - p(s, t - h)) / (2.0 * h);
            assert!(
                (g.dpdu.as_dvec3() - dpds).length() < 1e-4 * dpds.length(),
                "{:?} {dpds:?}",
                g.dpdu
            );
            assert!(
                (g.dpdv.as_dvec3() - dpdt).length() < 1e-4 * dpdt.length(),
                "{:?} {dpdt:?}",
                g.dpdv
            );
            assert!(g.n.dot(Vec3::Z) > 0.999);
            assert!((g.p - target).length() < 1e-5);
        }
    }

    /// The area is the ellipse's π·a·b (semi-axes 2 and 0.5 here), and the
    /// box holds every point of the rim and is tight on each axis.
    #[test]
    fn area_and_bounds_of_an_ellipse() {
        let d = ellipse();
        assert!((d.area() - PI * 2.0 * 0.5).abs() < 1e-5);
        let (lo, hi) = d.bounds();
        let (mut rlo, mut rhi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for k in 0..10000 {
            let a = k as f32 / 10000.0 * 2.0 * PI;
            let (q, _) = d.point(Vec2::new(a.cos(), a.sin()));
            assert!(
                q.cmpge(lo).all() && q.cmple(hi).all(),
                "{q:?} outside {lo:?} {hi:?}"
            );
            rlo = rlo.min(q);
            rhi = rhi.max(q);
        }
        assert!((rlo - lo).abs().max_element() < 1e-4 && (rhi - hi).abs().max_element() < 1e-4);
    }

    #[test]
    fn a_mirrored_disk_faces_the_other_way() {
        let mut d = ellipse();
        assert!(d.normal().dot(Vec3::Z) > 0.999);
        d.flip = true;
        assert!(d.normal().dot(Vec3::Z) < -0.999);
    }
}
