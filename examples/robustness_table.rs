//! The measurements behind docs/robustness.md's tables (not timed):
//!
//! 1. Sphere hits at radii 1e-6 to 1e7 and distances up to 1e7 radii: the
//!    worst relative error in t, the worst distance of the hit point from
//!    the surface (in radii), and the share of rays that should hit but do
//!    not, for the naive f32 quadratic, Ray Tracing Gems ch. 7 in f32, the
//!    same with one refinement step, and limn's f64 test.
//! 2. Triangle hits over the same scales: worst relative error in t and of
//!    the hit point.
//! 3. Spawned rays: a fixed epsilon (1e-4 along the normal, the classic
//!    choice) against the error-bound offset, at scene scales 1e-4, 1, 1e4:
//!    how often a ray re-hits its own surface, and how often it tunnels
//!    through a surface 1e-3 (relative) away.
//!
//! `cargo run --release --example robustness_table`

mod sphere_variants;

use glam::{DVec3, Vec2, Vec3};
use limn::geometry::ray::offset_ray_origin;
use limn::geometry::sphere::Sphere;
use limn::geometry::triangle::{intersect_triangle, triangle_geometry};
use limn::geometry::Ray;
use sphere_variants::*;

#[derive(Default, Clone, Copy)]
struct Worst {
    t: f64,
    surface: f64,
    missed: usize,
    n: usize,
}

impl Worst {
    fn add(&mut self, t: Option<f64>, t_ref: f64, o: Vec3, d: Vec3, c: DVec3, r: f64) {
        self.n += 1;
        match t {
            Some(t) => {
                self.t = self.t.max(((t - t_ref) / t_ref).abs());
                // Where o + t d is for this t (in f64: how well t locates
                // the surface; at 1e7 radii one f32 step of t is ~0.6 r).
                let p = o.as_dvec3() + d.as_dvec3() * t;
                self.surface = self.surface.max(((p - c).length() - r).abs() / r);
            }
            None => self.missed += 1,
        }
    }
}

fn sphere_table() {
    println!("### Spheres\n");
    println!("Rays from `dist` radii away aimed at random points of the visible cap (grazing included), sphere centre at 10 radii from the origin; 20000 rays per row. Columns: worst relative error of t / worst distance of o + t·d (evaluated in f64) from the surface, in radii / rays that should hit (the f64 reference on the same f32 inputs hits) but missed.\n");
    println!("| radius | dist (radii) | naive f32 | RTG7 f32 | RTG7 f32, origin moved near + refined | limn (f64) |");
    println!("|---|---|---|---|---|---|");
    let mut rng = Rng(1);
    for r in [1e-6, 1e-3, 1.0, 1e3, 1e7] {
        for dist in [2.0, 1e2, 1e4, 1e7] {
            let mut w = [Worst::default(); 4];
            for _ in 0..20000 {
                // f32-representable centre and radius, so that every variant
                // sees the same sphere.
                let c = (rng.unit() * 10.0 * r).as_vec3().as_dvec3();
                let rf = r as f32;
                let rr = rf as f64;
                let sphere = Sphere::new(c.as_vec3(), rf);
                let o = (c + rng.unit() * dist * rr).as_vec3();
                let toward = (c - o.as_dvec3()).normalize();
                // A point on the visible cap, including its rim.
                let mut p = rng.unit();
                if p.dot(toward) > 0.0 {
                    p = -p;
                }
                let d = ((c + p * rr) - o.as_dvec3()).normalize().as_vec3();
                let Some(t_ref) = reference(c, rr, o, d) else {
                    continue;
                };
                let cf = c.as_vec3();
                w[0].add(
                    naive_f32(cf, rf, o, d).map(|t| t as f64),
                    t_ref,
                    o,
                    d,
                    c,
                    rr,
                );
                w[1].add(rtg7_f32(cf, rf, o, d).map(|t| t as f64), t_ref, o, d, c, rr);
                w[2].add(
                    rtg7_f32_refined(cf, rf, o, d).map(|t| t as f64),
                    t_ref,
                    o,
                    d,
                    c,
                    rr,
                );
                let ray = Ray::new(o, d, f32::INFINITY);
                w[3].add(ours(&sphere, &ray).map(|t| t as f64), t_ref, o, d, c, rr);
            }
            let cell = |w: &Worst| {
                format!(
                    "{:.1e} / {:.1e} / {:.2}%",
                    w.t,
                    w.surface,
                    100.0 * w.missed as f64 / w.n.max(1) as f64
                )
            };
            println!(
                "| {r:e} | {dist:e} | {} | {} | {} | {} |",
                cell(&w[0]),
                cell(&w[1]),
                cell(&w[2]),
                cell(&w[3])
            );
        }
    }
    println!();
}

fn triangle_table() {
    println!("### Triangles\n");
    println!("Triangles of size `scale` centred up to 1e3 sizes from the origin, rays from `dist` sizes away aimed at interior points (barycentrics ≥ 0.05); 20000 rays per row. Worst relative error of t against the f64 plane intersection / worst distance of the interpolated hit point from the plane, in units of its error bound / interior points missed (points farther inside than f32 rounding of the ray can move them).\n");
    println!("| scale | dist (sizes) | limn (watertight, f32) |");
    println!("|---|---|---|");
    let mut rng = Rng(2);
    for scale in [1e-5, 1.0, 1e5] {
        for dist in [1.0, 1e2, 1e4] {
            let (mut wt, mut wp, mut missed, mut n) = (0.0f64, 0.0f64, 0, 0);
            for _ in 0..20000 {
                let centre = rng.unit() * rng.next() * 1e3 * scale;
                let p = [0, 1, 2].map(|_| (centre + rng.unit() * scale).as_vec3());
                let pd = p.map(|v| v.as_dvec3());
                let nrm = (pd[1] - pd[0]).cross(pd[2] - pd[0]);
                if nrm.length() < 0.1 * scale * scale {
                    continue;
                }
                let (b1, b2) = (0.05 + 0.45 * rng.next(), 0.05 + 0.45 * rng.next());
                let target = pd[0] * (1.0 - b1 - b2) + pd[1] * b1 + pd[2] * b2;
                let o = (target + rng.unit() * dist * scale).as_vec3();
                let d = (target.as_vec3() - o).normalize();
                let (od, dd) = (o.as_dvec3(), d.as_dvec3());
                let cos = dd.dot(nrm.normalize()).abs();
                if cos < 0.05 {
                    continue;
                }
                let t_ref = (pd[0] - od).dot(nrm) / dd.dot(nrm);
                // Where the f32 ray really meets the plane, and how far inside
                // the triangle that is against the rounding an f32 test works
                // with (a few ulps of the vertices' distance from the origin,
                // 1/cos θ as much along the plane).
                let x = od + dd * t_ref;
                let inside = (0..3)
                    .map(|i| {
                        let (a, b) = (pd[(i + 1) % 3], pd[(i + 2) % 3]);
                        (b - a).cross(x - a).dot(nrm) / (nrm.length() * (b - a).length())
                    })
                    .fold(f64::INFINITY, f64::min);
                let far = pd.iter().map(|v| (*v - od).length()).fold(0.0, f64::max);
                if inside < 64.0 * f32::EPSILON as f64 * far / cos {
                    continue;
                }
                n += 1;
                match intersect_triangle(&Ray::new(o, d, f32::INFINITY), p[0], p[1], p[2]) {
                    Some(h) => {
                        wt = wt.max(((h.t as f64 - t_ref) / t_ref).abs());
                        let g = triangle_geometry(p, [Vec2::ZERO, Vec2::X, Vec2::Y], h.b);
                        let off = (g.p.as_dvec3() - pd[0]).dot(nrm.normalize()).abs();
                        let bound = nrm.normalize().abs().dot(g.p_error.as_dvec3());
                        wp = wp.max(off / bound);
                    }
                    None => missed += 1,
                }
            }
            println!("| {scale:e} | {dist:e} | {wt:.1e} / {wp:.2} / {missed} of {n} |");
        }
    }
    println!();
}

/// Spawned rays from hits on a sphere (radius s, centred 3s from the
/// origin) and on a tessellated square (16×16 quads of size s, tilted, 3s
/// from the origin), in random directions away from the surface down to
/// grazing (self-intersection: any hit on the same surface), and into it
/// toward a parallel copy 1e-3·s beyond (tunnelling: the copy is not hit
/// where it should be).
fn offsets_table() {
    println!("### Spawned rays: fixed epsilon against error-bound offsets\n");
    println!("Per scene scale s, 20000 spawned rays per cell: self-intersections (a ray leaving a surface hits it again; on the square, any of its 512 triangles) / tunnelling (a ray into the surface misses the copy 1e-3·s beyond it, or hits it further than 10× the gap along the ray).\n");
    println!("| scale s | fixed ε = 1e-4, sphere | error bounds, sphere | fixed ε = 1e-4, tessellated square | error bounds, tessellated square |");
    println!("|---|---|---|---|---|");
    let rot = glam::DMat3::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.4);
    for s in [1e-4f64, 1.0, 1e4] {
        let mut rng = Rng(3);
        let mut cells = Vec::new();
        let grid = |z: f64, ext: f64| -> Vec<[Vec3; 3]> {
            let m = 16;
            let at = |i: usize, j: usize| {
                let x = 3.0 - ext + (1.0 + 2.0 * ext) * i as f64 / m as f64;
                let y = -ext + (1.0 + 2.0 * ext) * j as f64 / m as f64;
                (rot * DVec3::new(x, y, z) * s).as_vec3()
            };
            let mut t = Vec::new();
            for i in 0..m {
                for j in 0..m {
                    let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                    t.push([a, b, c]);
                    t.push([a, c, d]);
                }
            }
            t
        };
        let square = grid(0.37, 0.0);
        let below = grid(0.37 - 1e-3, 0.1);
        let first = |tris: &[[Vec3; 3]], r: &Ray| {
            let mut best: Option<(usize, f32, [f32; 3])> = None;
            let mut r = *r;
            for (k, t) in tris.iter().enumerate() {
                if let Some(h) = intersect_triangle(&r, t[0], t[1], t[2]) {
                    r.t_max = h.t;
                    best = Some((k, h.t, h.b));
                }
            }
            best
        };
        for tri in [false, true] {
            for fixed in [true, false] {
                let (mut selfhit, mut tunnel, mut n) = (0, 0, 0);
                let c = DVec3::new(3.0 * s, 0.0, 0.0);
                let sphere = Sphere::from_f64(c, s);
                let inner = Sphere::from_f64(c, s * (1.0 - 1e-3));
                for _ in 0..20000 {
                    let (p, p_err, nrm) = if !tri {
                        let o = (c + rng.unit() * 10.0 * s).as_vec3();
                        let aim = (c + rng.unit() * 0.9 * s).as_vec3();
                        let ray = Ray::new(o, (aim - o).normalize(), f32::INFINITY);
                        let Some(t) = sphere.intersect(&ray) else {
                            continue;
                        };
                        let g = sphere.geometry_at(&ray, t, true);
                        (g.p, g.p_error, g.n)
                    } else {
                        let target = (rot
                            * DVec3::new(3.05 + 0.9 * rng.next(), 0.05 + 0.9 * rng.next(), 0.37)
                            * s)
                            .as_vec3();
                        let o = (target.as_dvec3()
                            + rot * DVec3::new(rng.next() - 0.5, rng.next() - 0.5, 1.0) * 5.0 * s)
                            .as_vec3();
                        let ray = Ray::new(o, (target - o).normalize(), f32::INFINITY);
                        let Some((k, _, b)) = first(&square, &ray) else {
                            continue;
                        };
                        let g = triangle_geometry(square[k], [Vec2::ZERO, Vec2::X, Vec2::Y], b);
                        (g.p, g.p_error, g.n)
                    };
                    n += 1;
                    let spawn = |w: Vec3| {
                        let o = if fixed {
                            p + nrm * (1e-4 * w.dot(nrm).signum())
                        } else {
                            offset_ray_origin(p, p_err, nrm, w)
                        };
                        Ray::new(o, w, f32::INFINITY)
                    };
                    // Away from the surface, down to grazing: must not hit it.
                    let mut w = rng.unit().as_vec3();
                    if w.dot(nrm) < 0.0 {
                        w = -w;
                    }
                    let out = spawn(w);
                    let again = if tri {
                        first(&square, &out).is_some()
                    } else {
                        sphere.intersect(&out).is_some()
                    };
                    if again {
                        selfhit += 1;
                    }
                    // Into the surface, toward the copy beyond it.
                    let w2 = (-nrm + rng.unit().as_vec3() * 0.5).normalize();
                    let w2 = if w2.dot(nrm) < -0.5 { w2 } else { -nrm };
                    let into = spawn(w2);
                    let gap = 1e-3 * s / (-w2.dot(nrm)) as f64;
                    let t_gap = if tri {
                        first(&below, &into).map(|h| h.1)
                    } else {
                        inner.intersect(&into)
                    };
                    match t_gap {
                        Some(t) if (t as f64) < 10.0 * gap => {}
                        _ => tunnel += 1,
                    }
                }
                cells.push(format!(
                    "{:.2}% / {:.2}%",
                    100.0 * selfhit as f64 / n.max(1) as f64,
                    100.0 * tunnel as f64 / n.max(1) as f64
                ));
            }
        }
        println!(
            "| {s:e} | {} | {} | {} | {} |",
            cells[0], cells[1], cells[2], cells[3]
        );
    }
    println!();
}

fn main() {
    sphere_table();
    triangle_table();
    offsets_table();
}
