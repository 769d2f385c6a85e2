//! Sphere and triangle intersection and the lecture notes' formulas.

use glam::{DVec3, Vec2, Vec3};
use limn::geometry::sphere::Sphere;
use limn::geometry::triangle::{edge_functions, intersect_triangle, triangle_geometry};
use limn::geometry::Ray;
use std::f64::consts::PI;

fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
    Ray::new(Vec3::from(o), Vec3::from(d).normalize(), f32::INFINITY)
}

/// The notes' parametrization p(u, v) of a sphere.
fn p_uv(c: DVec3, r: f64, u: f64, v: f64) -> DVec3 {
    c + r * DVec3::new(
        (PI * v).sin() * (2.0 * PI * u).cos(),
        (PI * v).sin() * (2.0 * PI * u).sin(),
        (PI * v).cos(),
    )
}

#[test]
fn sphere_known_hits_and_misses() {
    let s = Sphere::new(Vec3::new(1.0, 2.0, 3.0), 2.0);
    // Straight at it from outside: first hit at distance 10 − 2.
    let t = s
        .intersect(&ray([1.0, 2.0, 13.0], [0.0, 0.0, -1.0]))
        .unwrap();
    assert!((t - 8.0).abs() < 1e-5);
    // Pointing away: nothing.
    assert_eq!(s.intersect(&ray([1.0, 2.0, 13.0], [0.0, 0.0, 1.0])), None);
    // Passing by at distance 2.01: miss; at 1.99: hit.
    assert_eq!(s.intersect(&ray([3.01, 2.0, 13.0], [0.0, 0.0, -1.0])), None);
    assert!(s
        .intersect(&ray([2.99, 2.0, 13.0], [0.0, 0.0, -1.0]))
        .is_some());
    // From the centre: the far wall at distance r.
    let t = s
        .intersect(&ray([1.0, 2.0, 3.0], [0.3, -0.2, 0.9]))
        .unwrap();
    assert!((t - 2.0).abs() < 1e-6);
}

#[test]
fn sphere_tangent_ray_touches() {
    // A ray tangent to the unit sphere at (1, 0, 0) has a double root at t = 5.
    let s = Sphere::new(Vec3::ZERO, 1.0);
    let hit = s.intersect(&ray([1.0, 0.0, 5.0], [0.0, 0.0, -1.0]));
    if let Some(t) = hit {
        assert!((t - 5.0).abs() < 1e-3, "tangent hit at {t}");
    }
    // Just inside the tangent: a hit near t = 5, with two close roots.
    let t = s
        .intersect(&ray([0.999, 0.0, 5.0], [0.0, 0.0, -1.0]))
        .unwrap();
    assert!((t - (5.0 - (1.0f32 - 0.999 * 0.999).sqrt())).abs() < 1e-4);
}

#[test]
fn sphere_ray_starting_on_surface() {
    let s = Sphere::new(Vec3::ZERO, 1.0);
    // Leaving outward from the surface: no hit.
    let p = Vec3::new(0.6, 0.8, 0.0);
    assert_eq!(s.intersect(&ray(p.into(), [0.6, 0.8, 0.0])), None);
    // Going inward from the surface: the far side at distance 2 cos θ.
    let d = Vec3::new(-0.6, -0.8, 0.0);
    let t = s.intersect(&ray(p.into(), d.into())).unwrap();
    assert!((t - 2.0).abs() < 1e-5);
}

#[test]
fn sphere_is_precise_far_from_its_radius() {
    // Radius 1e-3 seen from 1e3 away: the quadratic's terms differ by 1e12.
    let s = Sphere::new(Vec3::new(0.0, 0.0, -1000.0), 1e-3);
    let t = s
        .intersect(&ray([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]))
        .unwrap();
    assert!(((t as f64) - (1000.0 - 1e-3)).abs() < 1e-4, "{t}");
    let t = s
        .intersect(&ray([0.0005, 0.0, 0.0], [0.0, 0.0, -1.0]))
        .unwrap();
    let want = 1000.0 - (1e-6f64 - 0.0005f64.powi(2)).sqrt();
    assert!(((t as f64) - want).abs() < 1e-4);
}

#[test]
fn sphere_partials_match_finite_differences() {
    let c = DVec3::new(0.5, -1.0, 2.0);
    let r = 1.7;
    let s = Sphere::new(c.as_vec3(), r as f32);
    for &(u, v) in &[(0.1, 0.3), (0.45, 0.5), (0.8, 0.77), (0.3, 0.05)] {
        let p = p_uv(c, r, u, v);
        let g = s.geometry_from_local(p - c);
        assert!(
            (g.uv - Vec2::new(u as f32, v as f32)).length() < 1e-5,
            "uv {:?}",
            g.uv
        );
        let h = 1e-6;
        let dpdu = (p_uv(c, r, u + h, v) - p_uv(c, r, u - h, v)) / (2.0 * h);
        let dpdv = (p_uv(c, r, u, v + h) - p_uv(c, r, u, v - h)) / (2.0 * h);
        assert!(
            (g.dpdu.as_dvec3() - dpdu).length() < 1e-4 * dpdu.length(),
            "dpdu"
        );
        assert!(
            (g.dpdv.as_dvec3() - dpdv).length() < 1e-4 * dpdv.length(),
            "dpdv"
        );
        // The notes' normal dpdu × dpdv points into the sphere; the surface's
        // front (where a sphere light emits) is outward, its negation.
        let cross = dpdu.cross(dpdv).normalize();
        let outward = (p - c).normalize();
        assert!((cross + outward).length() < 1e-6);
        assert!((g.n.as_dvec3() - outward).length() < 1e-6);
    }
}

#[test]
fn sphere_area_by_integrating_the_partials() {
    // A(s, t) = |∂p/∂s × ∂p/∂t| integrated over [0,1]² is 4πr² (midpoint rule).
    let r = 0.8f32;
    let s = Sphere::new(Vec3::ZERO, r);
    let n = 400;
    let mut area = 0.0f64;
    for i in 0..n {
        for j in 0..n {
            let (u, v) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
            let g = s.geometry_from_local(p_uv(DVec3::ZERO, r as f64, u, v));
            area += g.dpdu.as_dvec3().cross(g.dpdv.as_dvec3()).length();
        }
    }
    area /= (n * n) as f64;
    let exact = 4.0 * PI * (r as f64).powi(2);
    assert!((area - exact).abs() < 1e-4 * exact, "{area} vs {exact}");
    assert!((s.area() as f64 - exact).abs() < 1e-5 * exact);
}

#[test]
fn triangle_hits_with_barycentrics() {
    let (p0, p1, p2) = (
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    let h = intersect_triangle(&ray([0.5, 0.25, 3.0], [0.0, 0.0, -1.0]), p0, p1, p2).unwrap();
    assert!((h.t - 3.0).abs() < 1e-6);
    assert!((h.b[1] - 0.25).abs() < 1e-6 && (h.b[2] - 0.125).abs() < 1e-6);
    assert!((h.b[0] + h.b[1] + h.b[2] - 1.0).abs() < 1e-6);
    // From behind too (no culling).
    assert!(intersect_triangle(&ray([0.5, 0.25, -3.0], [0.0, 0.0, 1.0]), p0, p1, p2).is_some());
    // Outside the edge x + y = 2.
    assert!(intersect_triangle(&ray([1.1, 1.0, 3.0], [0.0, 0.0, -1.0]), p0, p1, p2).is_none());
    // Parallel to the plane, and behind the origin.
    assert!(intersect_triangle(&ray([0.5, 0.25, 0.0], [1.0, 0.0, 0.0]), p0, p1, p2).is_none());
    assert!(intersect_triangle(&ray([0.5, 0.25, 3.0], [0.0, 0.0, 1.0]), p0, p1, p2).is_none());
    // Beyond t_max.
    let mut r = ray([0.5, 0.25, 3.0], [0.0, 0.0, -1.0]);
    r.t_max = 2.9;
    assert!(intersect_triangle(&r, p0, p1, p2).is_none());
}

#[test]
fn triangle_shared_edge_is_watertight() {
    // Rays exactly through the shared diagonal of a quad hit one of its two
    // triangles, never neither.
    let q = [
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let mut misses = 0;
    for i in 0..=1000 {
        let s = -1.0 + 2.0 * i as f32 / 1000.0;
        let r = Ray::new(
            Vec3::new(s, s, 1.0),
            Vec3::new(0.001, -0.0007, -1.0).normalize(),
            f32::INFINITY,
        );
        let r2 = Ray::new(
            r.origin - Vec3::new(0.001, -0.0007, 0.0) * 1.0,
            Vec3::new(0.0, 0.0, -1.0),
            f32::INFINITY,
        );
        for r in [r, r2] {
            let a = intersect_triangle(&r, q[0], q[1], q[2]).is_some();
            let b = intersect_triangle(&r, q[0], q[2], q[3]).is_some();
            let inside = {
                let p = r.at((0.0 - r.origin.z) / r.direction.z);
                p.x.abs() < 0.999 && p.y.abs() < 0.999
            };
            if inside && !a && !b {
                misses += 1;
            }
        }
    }
    assert_eq!(misses, 0);
}

/// The watertight test's edge functions have the exact value's sign,
/// also where the two products nearly cancel and the f32 difference
/// rounds to 0 (then they are redone in f64, whose difference of the
/// exact products has the exact sign). Without that fallback a 0 would
/// stand for a nonzero value thousands of times here.
#[test]
fn edge_functions_have_the_exact_sign_where_the_products_nearly_cancel() {
    let mut h = 0x005e_ed0f_ed9e_u64;
    let mut next = || {
        h = h.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = h;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut unit = || (next() >> 40) as f32 / (1u64 << 24) as f32;
    let exact_sign = |a: f32, b: f32, c: f32, d: f32| {
        (a as f64 * b as f64 - c as f64 * d as f64)
            .partial_cmp(&0.0)
            .unwrap()
    };
    let (mut zero_in_f32, mut checked) = (0, 0);
    for _ in 0..200_000 {
        let mut x = [0.0f32; 3];
        let mut y = [0.0f32; 3];
        for i in 0..3 {
            x[i] = (unit() - 0.5) * 8.0;
            y[i] = (unit() - 0.5) * 8.0;
        }
        // Edge 0's products x1·y2 and y1·x2 equal up to rounding.
        if x[2] != 0.0 {
            y[1] = x[1] * y[2] / x[2];
        }
        let e = edge_functions(x, y);
        if x[1] * y[2] - y[1] * x[2] == 0.0 {
            zero_in_f32 += 1;
        }
        let want = [
            exact_sign(x[1], y[2], y[1], x[2]),
            exact_sign(x[2], y[0], y[2], x[0]),
            exact_sign(x[0], y[1], y[0], x[1]),
        ];
        for k in 0..3 {
            assert_eq!(
                e[k].partial_cmp(&0.0).unwrap(),
                want[k],
                "{x:?} {y:?}: edge {k}"
            );
            checked += 1;
        }
    }
    // The case the fallback is for did come up, and often.
    assert!(zero_in_f32 > 10_000, "{zero_in_f32} of {checked}");
}

#[test]
fn triangle_partials_reproduce_the_parametrization() {
    let p = [
        Vec3::new(0.2, 0.1, 0.0),
        Vec3::new(1.5, 0.3, 0.4),
        Vec3::new(0.1, 1.2, -0.3),
    ];
    let uv = [
        Vec2::new(0.1, 0.2),
        Vec2::new(0.9, 0.25),
        Vec2::new(0.3, 0.8),
    ];
    let g = triangle_geometry(p, uv, [1.0 / 3.0; 3]);
    // p_i − p_0 = (u_i − u_0) ∂p/∂u + (v_i − v_0) ∂p/∂v for every corner.
    for i in 1..3 {
        let du = uv[i] - uv[0];
        let rebuilt = g.dpdu * du.x + g.dpdv * du.y;
        assert!((rebuilt - (p[i] - p[0])).length() < 1e-5);
    }
    // Geometric normal from the counter-clockwise winding.
    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
    assert!((g.n - n).length() < 1e-6);
    assert!((g.p - (p[0] + p[1] + p[2]) / 3.0).length() < 1e-6);
}

#[test]
fn degenerate_uvs_still_give_a_tangent_frame() {
    let p = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 1.0),
    ];
    for uv in [[Vec2::ZERO; 3], [Vec2::ZERO, Vec2::X, Vec2::X * 2.0]] {
        let g = triangle_geometry(p, uv, [0.2, 0.3, 0.5]);
        assert!(g.dpdu.is_finite() && g.dpdv.is_finite());
        assert!(g.dpdu.length() > 0.0 && g.dpdv.length() > 0.0);
        assert!(g.dpdu.dot(g.n).abs() < 1e-5 && g.dpdv.dot(g.n).abs() < 1e-5);
        assert!(g.dpdu.cross(g.dpdv).length() > 0.0);
    }
}

#[test]
fn degenerate_triangles_never_hit_or_nan() {
    let a = Vec3::new(0.0, 0.0, 0.0);
    let b = Vec3::new(1.0, 1.0, 0.0);
    let r = ray([0.5, 0.5, 1.0], [0.0, 0.0, -1.0]);
    assert!(intersect_triangle(&r, a, b, b).is_none());
    assert!(intersect_triangle(&r, a, a, a).is_none());
    assert!(intersect_triangle(&r, a, b, Vec3::new(2.0, 2.0, 0.0)).is_none());
}
