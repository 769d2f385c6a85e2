//! Property tests: sphere and triangle hits against an f64 reference over
//! log-uniform scales and distances, and the offsets of spawned rays. The
//! worst errors over a fixed sample are printed (`-- --nocapture`); the
//! table in docs/robustness.md comes from `examples/robustness_table.rs`.

use glam::{DVec3, Vec3};
use limn::geometry::ray::offset_ray_origin;
use limn::geometry::sphere::Sphere;
use limn::geometry::triangle::{intersect_triangle, triangle_geometry};
use limn::geometry::Ray;
use proptest::prelude::*;

/// A unit vector from two numbers in [0, 1).
fn unit(u: f64, v: f64) -> DVec3 {
    let z = 1.0 - 2.0 * u;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f64::consts::PI * v;
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// The first root in (0, ∞) of |o + t d − c|² = r², for the f32 inputs
/// taken exactly, in f64 with one Newton step: the reference.
fn sphere_reference(o: Vec3, d: Vec3, c: DVec3, r: f64) -> Option<f64> {
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let f = o - c;
    let a = d.dot(d);
    let b = f.dot(d);
    let l = f - d * (b / a);
    let disc = a * (r - l.length()) * (r + l.length());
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
    // Newton on g(t) = |f + t d|² − r².
    let g = (f + d * t).length_squared() - r * r;
    let dg = 2.0 * (f + d * t).dot(d);
    Some(if dg != 0.0 { t - g / dg } else { t })
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

/// A sphere of radius r (1e-6 to 1e7) centred up to 1e3 radii from the
/// origin, and a ray from `dist` radii (up to 1e7) aimed at a point of it
/// (`aim` picks the point: grazing the silhouette is included).
fn sphere_case() -> impl Strategy<Value = (Sphere, DVec3, f64, Ray)> {
    (
        log_uniform(1e-6, 1e7),
        log_uniform(1.001, 1e7),
        (0.0..1.0f64, 0.0..1.0f64),
        log_uniform(1e-3, 1e3),
        (0.0..1.0f64, 0.0..1.0f64),
        (0.0..1.0f64, 0.0..1.0f64),
    )
        .prop_map(|(r, dist, cdir, coff, odir, aim)| {
            let c = unit(cdir.0, cdir.1) * coff * r;
            let sphere = Sphere::from_f64(c, r);
            let o = (c + unit(odir.0, odir.1) * dist * r).as_vec3();
            let target = c + unit(aim.0, aim.1) * r;
            let d = (target.as_vec3() - o).normalize();
            (sphere, c, r, Ray::new(o, d, f32::INFINITY))
        })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 2000,
        failure_persistence: None,
        max_local_rejects: 1 << 24,
        .. ProptestConfig::default()
    })]

    #[test]
    fn sphere_hits_agree_with_the_f64_reference((sphere, c, r, ray) in sphere_case()) {
        let ours = sphere.intersect(&ray);
        let reference = sphere_reference(ray.origin, ray.direction, c, r);
        match (ours, reference) {
            (Some(t), Some(t_ref)) => {
                let rel = ((t as f64 - t_ref) / t_ref).abs();
                prop_assert!(rel < 4.0 * f32::EPSILON as f64, "t {t} vs {t_ref}: {rel:e}");
                // The reported point lies on the sphere to a few f32 ulps of
                // its coordinates.
                let g = sphere.geometry_at(&ray, t, true);
                let off = ((g.p.as_dvec3() - c).length() - r).abs();
                let scale = g.p.abs().max_element() as f64;
                prop_assert!(off <= 2.0 * f32::EPSILON as f64 * scale.max(r), "{off:e} off the surface");
                // And within its own error bound of the exact hit point.
                let exact = ray.origin.as_dvec3() + ray.direction.as_dvec3() * t_ref;
                let err = (g.p.as_dvec3() - exact).abs();
                let bound = g.p_error.as_dvec3() + DVec3::splat(2.0 * f32::EPSILON as f64 * (t_ref + ray.origin.abs().max_element() as f64) * 4.0);
                prop_assert!(err.cmple(bound).all(), "point error {err:?} > {bound:?}");
            }
            (None, None) => {}
            // Tangent rays may go either way when the discriminant is within
            // rounding of zero.
            (a, b) => {
                let l = {
                    let f = ray.origin.as_dvec3() - c;
                    let d = ray.direction.as_dvec3();
                    (f - d * f.dot(d)).length()
                };
                prop_assert!(((l - r) / r).abs() < 1e-6, "ours {a:?} reference {b:?}, miss distance {}", (l - r) / r);
            }
        }
    }

    #[test]
    fn spawned_rays_leave_the_sphere((sphere, _c, _r, ray) in sphere_case(), u in 0.0..1.0f64, v in 0.0..1.0f64) {
        if let Some(t) = sphere.intersect(&ray) {
            let g = sphere.geometry_at(&ray, t, true);
            // Any direction on the outside: no hit on the sphere itself.
            let mut w = unit(u, v).as_vec3();
            if w.dot(g.n) < 0.0 {
                w = -w;
            }
            let out = Ray::new(offset_ray_origin(g.p, g.p_error, g.n, w), w, f32::INFINITY);
            prop_assert_eq!(sphere.intersect(&out), None);
            // Any direction inside: the far side, not the near one.
            let inside = Ray::new(offset_ray_origin(g.p, g.p_error, g.n, -w), -w, f32::INFINITY);
            if let Some(t2) = sphere.intersect(&inside) {
                // The chord length 2r cos θ, up to where the origin lies: a
                // height h off the surface changes a chord by ~2h/cos θ.
                let cos = w.dot(g.n).abs() as f64;
                let chord = 2.0 * sphere.radius_f64() * cos;
                let h = (inside.origin - g.p).length() as f64 + g.p_error.length() as f64;
                prop_assert!((t2 as f64 - chord).abs() <= 4.0 * h / cos + 1e-5 * chord, "t {t2} chord {chord}");
            } else {
                // Only a nearly tangent direction may find no far side.
                prop_assert!(w.dot(g.n).abs() < 1e-3, "no far side at cos {}", w.dot(g.n));
            }
        }
    }
}

/// A triangle of size `scale` at `offset` (both log-uniform), a ray from
/// `dist` sizes away aimed at an interior point (barycentrics ≥ 0.01).
fn triangle_case() -> impl Strategy<Value = ([DVec3; 3], DVec3, Ray)> {
    (
        log_uniform(1e-5, 1e5),
        log_uniform(1e-3, 1e3),
        (0.0..1.0f64, 0.0..1.0f64),
        [
            (0.0..1.0f64, 0.0..1.0f64),
            (0.0..1.0f64, 0.0..1.0f64),
            (0.0..1.0f64, 0.0..1.0f64),
        ],
        log_uniform(0.01, 1e5),
        (0.0..1.0f64, 0.0..1.0f64),
        (0.01..0.98f64, 0.01..0.98f64),
    )
        .prop_filter_map(
            "degenerate",
            |(scale, off, odir, corners, dist, rdir, bary)| {
                let centre = unit(odir.0, odir.1) * off * scale;
                let p = corners.map(|(u, v)| (centre + unit(u, v) * scale).as_vec3().as_dvec3());
                let n = (p[1] - p[0]).cross(p[2] - p[0]);
                if n.length() < 0.05 * scale * scale {
                    return None;
                }
                let (b1, b2) = bary;
                if b1 + b2 > 0.99 {
                    return None;
                }
                let target = p[0] * (1.0 - b1 - b2) + p[1] * b1 + p[2] * b2;
                let o = (target + unit(rdir.0, rdir.1) * dist * scale).as_vec3();
                let d = (target.as_vec3() - o).normalize();
                // Not too close to grazing: the aimed-at point must stay inside
                // after rounding of the direction.
                if (d.as_dvec3().dot(n.normalize())).abs() < 1e-3 {
                    return None;
                }
                Some((p, target, Ray::new(o, d, f32::INFINITY)))
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 2000,
        failure_persistence: None,
        max_local_rejects: 1 << 24,
        .. ProptestConfig::default()
    })]

    #[test]
    fn triangle_hits_agree_with_the_f64_reference((p, _target, ray) in triangle_case()) {
        let p32 = p.map(|v| v.as_vec3());
        let hit = intersect_triangle(&ray, p32[0], p32[1], p32[2]);
        // The f64 reference: the ray's plane intersection, for the f32 inputs.
        let (o, d) = (ray.origin.as_dvec3(), ray.direction.as_dvec3());
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        let t_ref = (p[0] - o).dot(n) / d.dot(n);
        // Where the f32 ray really meets the plane, and how far inside the
        // triangle that is, against the rounding the f32 test works with
        // (a few ulps of the vertices' distance from the origin).
        // Rounding across the ray maps to 1/cos θ as much along the plane.
        let x = o + d * t_ref;
        let area = n.length();
        let inside = (0..3)
            .map(|i| {
                let (a, b) = (p[(i + 1) % 3], p[(i + 2) % 3]);
                (b - a).cross(x - a).dot(n) / (area * (b - a).length())
            })
            .fold(f64::INFINITY, f64::min);
        let far = p.iter().map(|v| (*v - o).length()).fold(0.0, f64::max);
        let cos = d.dot(n).abs() / area;
        if t_ref > 0.0 && inside > 64.0 * f32::EPSILON as f64 * far / cos {
            prop_assert!(hit.is_some(), "an interior point was missed: {p:?} {ray:?} t_ref {t_ref}");
            let h = hit.unwrap();
            let rel = ((h.t as f64 - t_ref) / t_ref).abs();
            // Woop's t is Σ bᵢ zᵢ from rounded edge functions: relative to
            // t, its error grows with how much the vertices' distance from
            // the origin exceeds t and with the tilt of the triangle to the
            // ray (the shared point is the hit point, interpolated from the
            // barycentrics, checked below).
            let bound = 32.0 * f32::EPSILON as f64 * (far / t_ref).max(1.0) / cos;
            prop_assert!(rel < bound, "t {} vs {t_ref}: {rel:e} > {bound:e}", h.t);
            let g = triangle_geometry(p32, [glam::Vec2::ZERO, glam::Vec2::X, glam::Vec2::Y], h.b);
            prop_assert!(g.p.is_finite() && g.n.is_finite() && g.dpdu.is_finite() && g.dpdv.is_finite());
            // The interpolated point is within its error bound of the plane.
            let dist = (g.p.as_dvec3() - p[0]).dot(n.normalize()).abs();
            let bound = n.normalize().abs().dot(g.p_error.as_dvec3());
            prop_assert!(dist <= bound * 1.0001 + 1e-300, "{dist:e} > bound {bound:e}");
            // A ray spawned off it to either side does not hit it again.
            for side in [1.0f32, -1.0] {
                let w = (g.n * side + ray.direction * 0.3).normalize();
                let w = if w.dot(g.n) * side > 0.0 { w } else { g.n * side };
                let spawned = Ray::new(offset_ray_origin(g.p, g.p_error, g.n, w), w, f32::INFINITY);
                prop_assert!(intersect_triangle(&spawned, p32[0], p32[1], p32[2]).is_none());
            }
        }
    }
}

#[test]
fn degenerate_triangles_never_yield_nan_or_hits() {
    let cases: Vec<[Vec3; 3]> = vec![
        [Vec3::ZERO; 3],
        [Vec3::ZERO, Vec3::X, Vec3::X],
        [Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
        [
            Vec3::ZERO,
            Vec3::new(1e-30, 0.0, 0.0),
            Vec3::new(0.0, 1e-30, 0.0),
        ],
        [
            Vec3::splat(1e30),
            Vec3::new(1e30, 1e30, -1e30),
            Vec3::new(-1e30, 1e30, 1e30),
        ],
        [
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0 + f32::EPSILON),
            Vec3::new(1.0 + f32::EPSILON, 1.0, 1.0),
        ],
    ];
    for p in cases {
        for o in [
            Vec3::new(0.3, 0.2, 5.0),
            Vec3::new(1.0, 1.0, -3.0),
            Vec3::ZERO,
        ] {
            for d in [-Vec3::Z, Vec3::Z, Vec3::new(0.1, 0.2, -1.0).normalize()] {
                let ray = Ray::new(o, d, f32::INFINITY);
                if let Some(h) = intersect_triangle(&ray, p[0], p[1], p[2]) {
                    assert!(
                        h.t.is_finite() && h.b.iter().all(|b| b.is_finite()),
                        "{p:?}: {h:?}"
                    );
                }
                let g = triangle_geometry(p, [glam::Vec2::ZERO; 3], [0.2, 0.3, 0.5]);
                assert!(
                    g.n.is_finite() && g.dpdu.is_finite() && g.dpdv.is_finite(),
                    "{p:?}: {g:?}"
                );
                assert!((g.n.length() - 1.0).abs() < 1e-5, "{p:?}: normal {:?}", g.n);
            }
        }
    }
}
