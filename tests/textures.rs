//! Ray differentials and texture filtering (docs/textures.md).
//!
//! The differentials are checked against reality: the offset rays are
//! traced for real (their own hits, normals, reflections, refractions) and
//! the change in (u, v) they see is compared with the prediction from the
//! main ray's tangent plane. The prediction is first-order, so its relative
//! error must shrink in proportion to the offset.

mod common;

use glam::{DVec3, Vec2, Vec3};
use limn::geometry::differentials::{shading_normal_partials, SpecularVertex};
use limn::geometry::sphere::Sphere;
use limn::geometry::triangle::{intersect_triangle, triangle_geometry};
use limn::geometry::{CellMap, Ray, RayDifferential, SurfaceDifferentials};
use limn::material::checker::{
    checker_box_average, checker_cell_average, checker_footprint_average,
};
use limn::material::{ImageTexture, MipMap, TexCoord, Texture};
use limn::scene::description::*;

/// A small deterministic generator (the tests' fixed seeds).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The main ray and the two offset rays a camera at `eye` looking along
/// `d` makes with an angular step `h` (radians) right and down.
fn camera_rays(eye: Vec3, d: Vec3, h: f32) -> (Ray, RayDifferential) {
    let d = d.normalize();
    let right = d.cross(Vec3::Y).normalize();
    let down = d.cross(right).normalize();
    let dx = (d + right * h).normalize();
    let dy = (d + down * h).normalize();
    (
        Ray::new(eye, d, f32::INFINITY),
        RayDifferential {
            rx_origin: eye,
            rx_direction: dx,
            ry_origin: eye,
            ry_direction: dy,
            centre: Vec2::ZERO,
            camera: None,
        },
    )
}

fn offset_rays(rd: &RayDifferential) -> [Ray; 2] {
    [
        Ray::new(rd.rx_origin, rd.rx_direction, f32::INFINITY),
        Ray::new(rd.ry_origin, rd.ry_direction, f32::INFINITY),
    ]
}

/// |actual − predicted| / |predicted| for both offsets, the worse one.
fn relative_error(predicted: [Vec2; 2], actual: [Vec2; 2]) -> f32 {
    (0..2)
        .map(|i| (actual[i] - predicted[i]).length() / predicted[i].length())
        .fold(0.0, f32::max)
}

/// Errors at steps h, h/4, h/16: each must be at most `bound(h)` and the
/// sequence must fall like h (first order: each ≤ 0.35 of the last, where
/// exact proportionality gives 0.25).
fn assert_first_order(what: &str, err: impl Fn(f32) -> f32, h: f32, bound: f32) {
    let e: Vec<f32> = [h, h / 4.0, h / 16.0].iter().map(|&s| err(s)).collect();
    eprintln!("{what}: errors {e:?}");
    assert!(e[0] < bound, "{what}: error {} at step {h}", e[0]);
    assert!(
        e[0] > 0.0,
        "{what}: an exact zero means nothing was compared"
    );
    for k in 1..e.len() {
        assert!(
            e[k] < 0.35 * e[k - 1],
            "{what}: errors {e:?} at steps {h}, {}, {} do not shrink like the step",
            h / 4.0,
            h / 16.0
        );
    }
}

fn sphere_uv(s: &Sphere, ray: &Ray) -> (Vec2, limn::geometry::interaction::LocalGeometry) {
    let t = s.intersect(ray).expect("ray hits the sphere");
    let g = s.geometry_at(ray, t, true);
    (g.uv, g)
}

#[test]
fn sphere_uv_differentials_match_the_offset_rays_hits() {
    let s = Sphere::new(Vec3::new(0.2, -0.1, -4.0), 1.3);
    // Oblique to the surface, away from the u seam and the poles.
    let eye = Vec3::new(0.0, 0.0, 0.0);
    let d = Vec3::new(0.75, 0.45, -4.0);
    let err = |h: f32| {
        let (ray, rd) = camera_rays(eye, d, h);
        let (uv, g) = sphere_uv(&s, &ray);
        let sd = SurfaceDifferentials::at_hit(&rd, g.p, g.n, g.dpdu, g.dpdv);
        let [rx, ry] = offset_rays(&rd);
        let actual = [sphere_uv(&s, &rx).0 - uv, sphere_uv(&s, &ry).0 - uv];
        relative_error([sd.duvdx, sd.duvdy], actual)
    };
    assert_first_order("sphere", err, 0.005, 0.05);
}

#[test]
fn tilted_triangle_uv_differentials_are_exact() {
    // A plane is its own tangent plane: the prediction is exact up to
    // rounding, for large steps too.
    let p = [
        Vec3::new(-2.0, -1.0, -5.0),
        Vec3::new(2.5, -1.5, -3.0),
        Vec3::new(0.5, 2.0, -6.5),
    ];
    let uv = [
        Vec2::new(0.1, 0.2),
        Vec2::new(0.9, 0.35),
        Vec2::new(0.3, 1.1),
    ];
    let hit = |ray: &Ray| {
        let h = intersect_triangle(ray, p[0], p[1], p[2]).expect("ray hits the triangle");
        triangle_geometry(p, uv, h.b)
    };
    for h in [0.05f32, 0.01, 0.002] {
        let (ray, rd) = camera_rays(Vec3::ZERO, Vec3::new(0.1, 0.05, -1.0), h);
        let g = hit(&ray);
        let sd = SurfaceDifferentials::at_hit(&rd, g.p, g.n, g.dpdu, g.dpdv);
        let [rx, ry] = offset_rays(&rd);
        let actual = [hit(&rx).uv - g.uv, hit(&ry).uv - g.uv];
        let e = relative_error([sd.duvdx, sd.duvdy], actual);
        // f32 uv near 1 over changes of ~h/10: rounding of ~1e-7/(h/10).
        assert!(e < 2e-5 / h, "step {h}: relative error {e}");
    }
}

#[test]
fn triangle_shading_normal_derivatives_match_the_interpolated_normals() {
    let uv = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.2),
        Vec2::new(0.3, 0.9),
    ];
    let nv = [
        Vec3::new(0.0, 0.3, 1.0).normalize(),
        Vec3::new(0.5, -0.2, 1.0).normalize(),
        Vec3::new(-0.4, 0.1, 0.8).normalize(),
    ];
    let b = [0.3f32, 0.45, 0.25];
    // The shading normal as a function of (u, v): barycentrics from uv.
    let normal_at = |u: f64, v: f64| {
        let (a, c) = ((uv[1] - uv[0]).as_dvec2(), (uv[2] - uv[0]).as_dvec2());
        let det = a.x * c.y - a.y * c.x;
        let (du, dv) = (u - uv[0].x as f64, v - uv[0].y as f64);
        let b1 = (du * c.y - dv * c.x) / det;
        let b2 = (a.x * dv - a.y * du) / det;
        let n = nv[0].as_dvec3() * (1.0 - b1 - b2) + nv[1].as_dvec3() * b1 + nv[2].as_dvec3() * b2;
        n.normalize()
    };
    let uv_hit = (uv[0] * b[0] + uv[1] * b[1] + uv[2] * b[2]).as_dvec2();
    let (dndu, dndv) = shading_normal_partials(nv, uv, b);
    for (axis, predicted) in [(0, dndu), (1, dndv)] {
        let err = |h: f32| {
            let h = h as f64;
            let (du, dv) = if axis == 0 { (h, 0.0) } else { (0.0, h) };
            let actual =
                (normal_at(uv_hit.x + du, uv_hit.y + dv) - normal_at(uv_hit.x, uv_hit.y)) / h;
            ((actual - predicted.as_dvec3()).length() / predicted.as_dvec3().length()) as f32
        };
        assert_first_order("triangle normal", err, 0.05, 0.1);
    }
}

/// A large tilted rectangle (two triangles) as a receiver, uv over it.
struct Plane {
    p: [Vec3; 4],
    uv: [Vec2; 4],
}

impl Plane {
    fn hit(&self, ray: &Ray) -> limn::geometry::triangle::TriangleGeometry {
        for tri in [[0, 1, 2], [0, 2, 3]] {
            let p = tri.map(|i| self.p[i]);
            let uv = tri.map(|i| self.uv[i]);
            if let Some(h) = intersect_triangle(ray, p[0], p[1], p[2]) {
                return triangle_geometry(p, uv, h.b);
            }
        }
        panic!("ray misses the plane: {ray:?}");
    }
}

/// The bounce at sphere point `g` of `ray`, leaving from the hit itself.
fn specular_vertex(g: &limn::geometry::interaction::LocalGeometry, ray: &Ray) -> SpecularVertex {
    SpecularVertex {
        origin: g.p,
        d: ray.direction,
        ns: g.n,
        dndu: g.dndu,
        dndv: g.dndv,
    }
}

fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

#[test]
fn differentials_after_a_mirror_reflection_off_a_sphere_match() {
    let s = Sphere::new(Vec3::new(0.0, 0.0, -4.0), 1.0);
    // The floor below, seen in the sphere's lower half.
    let floor = Plane {
        p: [
            Vec3::new(-20.0, -2.0, 10.0),
            Vec3::new(20.0, -2.0, 10.0),
            Vec3::new(20.0, -2.5, -30.0),
            Vec3::new(-20.0, -2.5, -30.0),
        ],
        uv: [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ],
    };
    let bounce = |ray: &Ray| {
        let (_, g) = sphere_uv(&s, ray);
        let wi = reflect(ray.direction, g.n);
        (g, Ray::new(g.p, wi, f32::INFINITY))
    };
    let err = |h: f32| {
        let (ray, rd) = camera_rays(Vec3::ZERO, Vec3::new(0.15, -0.3, -4.0), h);
        let (g, next) = bounce(&ray);
        let sd = SurfaceDifferentials::at_hit(&rd, g.p, g.n, g.dpdu, g.dpdv);
        let v = specular_vertex(&g, &ray);
        let rd2 = v.reflect(&rd, &sd, next.direction);
        let f = floor.hit(&next);
        let sd2 = SurfaceDifferentials::at_hit(&rd2, f.p, f.n, f.dpdu, f.dpdv);
        let [rx, ry] = offset_rays(&rd);
        let actual = [
            floor.hit(&bounce(&rx).1).uv - f.uv,
            floor.hit(&bounce(&ry).1).uv - f.uv,
        ];
        relative_error([sd2.duvdx, sd2.duvdy], actual)
    };
    assert_first_order("mirror sphere", err, 0.01, 0.2);
}

/// The refraction of direction `d` at normal `n` (any side), `eta` the
/// ratio of indices incident over transmitted (Snell's law as vectors).
fn refract(d: Vec3, n: Vec3, eta: f32) -> Vec3 {
    let wo = -d;
    let n = if wo.dot(n) < 0.0 { -n } else { n };
    let c = wo.dot(n);
    let cos_t = (1.0 - eta * eta * (1.0 - c * c)).sqrt();
    (-eta * wo + (eta * c - cos_t) * n).normalize()
}

/// The far hit of a ray on the sphere, from inside (f64).
fn far_hit(s: &Sphere, ray: &Ray) -> limn::geometry::interaction::LocalGeometry {
    let (o, d) = (
        ray.origin.as_dvec3() - s.center_f64(),
        ray.direction.as_dvec3(),
    );
    let r = s.radius_f64();
    let (a, b, c) = (d.dot(d), o.dot(d), o.dot(o) - r * r);
    let t = (-b + (b * b - a * c).sqrt()) / a;
    s.geometry_from_local(o + d * t)
}

#[test]
fn differentials_through_one_refraction_match() {
    let s = Sphere::new(Vec3::new(0.0, 0.0, -4.0), 1.0);
    let eta = 1.0 / 1.5;
    let into = |ray: &Ray| {
        let (_, g) = sphere_uv(&s, ray);
        let wi = refract(ray.direction, g.n, eta);
        (g, Ray::new(g.p, wi, f32::INFINITY))
    };
    let err = |h: f32| {
        let (ray, rd) = camera_rays(Vec3::ZERO, Vec3::new(0.2, 0.1, -4.0), h);
        let (g, next) = into(&ray);
        let sd = SurfaceDifferentials::at_hit(&rd, g.p, g.n, g.dpdu, g.dpdv);
        let v = specular_vertex(&g, &ray);
        let rd2 = v.refract(&rd, &sd, next.direction, eta);
        let back = far_hit(&s, &next);
        let sd2 = SurfaceDifferentials::at_hit(&rd2, back.p, back.n, back.dpdu, back.dpdv);
        let [rx, ry] = offset_rays(&rd);
        let actual = [
            far_hit(&s, &into(&rx).1).uv - back.uv,
            far_hit(&s, &into(&ry).1).uv - back.uv,
        ];
        relative_error([sd2.duvdx, sd2.duvdy], actual)
    };
    assert_first_order("glass sphere", err, 0.01, 0.2);
}

// ------------------------------------------------------------ mip-maps ----

fn random_image(w: u32, h: u32, seed: u64) -> ImageTexture {
    let mut rng = Lcg(seed);
    let texels = (0..w * h)
        .map(|_| Vec3::new(rng.next() as f32, rng.next() as f32, rng.next() as f32))
        .collect();
    ImageTexture::new(w, h, texels)
}

fn mean(img: &ImageTexture) -> DVec3 {
    img.texels.iter().map(|t| t.as_dvec3()).sum::<DVec3>() / img.texels.len() as f64
}

#[test]
fn every_mip_level_keeps_the_mean_also_for_odd_sizes() {
    for (w, h) in [(37, 23), (64, 64), (1, 9), (100, 3)] {
        let m = MipMap::new(random_image(w, h, 7));
        let m0 = mean(m.base());
        let last = m.levels.last().unwrap();
        assert_eq!((last.width, last.height), (1, 1), "{w}×{h}");
        for (l, level) in m.levels.iter().enumerate() {
            let e = (mean(level) - m0).abs().max_element();
            // f32 texels: a few ulps of the values.
            assert!(e < 1e-6, "{w}×{h} level {l}: mean off by {e}");
        }
    }
}

/// uv of the centre of texel (x, y) (row 0 at the top).
fn texel_centre(img: &ImageTexture, x: u32, y: u32) -> Vec2 {
    Vec2::new(
        (x as f32 + 0.5) / img.width as f32,
        1.0 - (y as f32 + 0.5) / img.height as f32,
    )
}

#[test]
fn trilinear_and_ewa_give_the_texel_for_a_tiny_footprint() {
    let m = MipMap::new(random_image(37, 23, 3));
    let img = m.base().clone();
    for (x, y) in [(0, 0), (5, 7), (36, 22), (20, 11)] {
        let uv = texel_centre(&img, x, y);
        let texel = img.texels[(y * img.width + x) as usize];
        let (dx, dy) = (Vec2::new(1e-4, 2e-5), Vec2::new(-3e-5, 1e-4));
        for (name, v) in [
            ("trilinear", m.trilinear(uv, dx, dy)),
            ("ewa", m.ewa(uv, dx, dy)),
        ] {
            assert!(
                (v - texel).abs().max_element() < 1e-5,
                "{name} at ({x}, {y}): {v} vs {texel}"
            );
        }
    }
}

/// The exact area average of the full-resolution image over the square of
/// side `w` texels centred at texel coordinates (cx, cy), repeating.
fn box_average(img: &ImageTexture, cx: f64, cy: f64, w: f64) -> DVec3 {
    let axis = |c: f64| {
        let (a, b) = (c - w / 2.0, c + w / 2.0);
        (a.floor() as i64..b.ceil() as i64)
            .map(move |i| (i, (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0)))
    };
    let mut sum = DVec3::ZERO;
    for (y, wy) in axis(cy) {
        for (x, wx) in axis(cx) {
            let xi = x.rem_euclid(img.width as i64) as u32;
            let yi = y.rem_euclid(img.height as i64) as u32;
            sum += img.texels[(yi * img.width + xi) as usize].as_dvec3() * (wx * wy);
        }
    }
    sum / (w * w)
}

#[test]
fn ewa_over_a_large_footprint_approaches_the_box_average() {
    // Independent random texels: both averages are means of ~w² texels
    // with different weights, so they agree to ~σ/w, and the agreement
    // must improve as the footprint grows.
    let m = MipMap::new(random_image(256, 256, 11));
    let img = m.base().clone();
    let mut rng = Lcg(5);
    let mut rms = Vec::new();
    for w in [4.0f64, 16.0, 64.0] {
        let mut sum2 = 0.0;
        let trials = 24;
        for _ in 0..trials {
            let (cx, cy) = (rng.next() * 256.0, rng.next() * 256.0);
            let uv = Vec2::new((cx / 256.0) as f32, (1.0 - cy / 256.0) as f32);
            // A square footprint of side w texels: sides (w, 0) and (0, w).
            let side = (w / 256.0) as f32;
            let e = m.ewa(uv, Vec2::new(side, 0.0), Vec2::new(0.0, side));
            let b = box_average(&img, cx, cy, w);
            sum2 += (e.as_dvec3() - b).length_squared() / 3.0;
        }
        rms.push((sum2 / trials as f64).sqrt());
    }
    // σ of a uniform texel is 0.29: at w = 64 the averages of ~4000 texels
    // agree to well under a hundredth.
    assert!(
        rms[2] < 0.01,
        "rms differences {rms:?} for footprints 4, 16, 64"
    );
    assert!(
        rms[1] < 0.5 * rms[0] && rms[2] < 0.5 * rms[1],
        "rms differences {rms:?} do not shrink"
    );
}

// ------------------------------------------------------------- checker ----

#[test]
fn the_analytic_checker_filter_equals_a_numerical_integral() {
    let mut rng = Lcg(42);
    let n = 800;
    for _ in 0..200 {
        let s0 = (rng.next() - 0.5) * 200.0;
        let t0 = (rng.next() - 0.5) * 200.0;
        // Boxes from a hundredth of a square to five squares a side.
        let ws = 0.01 * 500f64.powf(rng.next());
        let wt = 0.01 * 500f64.powf(rng.next());
        let analytic = checker_box_average(s0, s0 + ws, t0, t0 + wt);
        // Midpoint rule on an n × n grid: only the cells a square's edge
        // crosses can be wrong, each by at most its own area.
        let mut odd = 0usize;
        for j in 0..n {
            let t = t0 + wt * (j as f64 + 0.5) / n as f64;
            for i in 0..n {
                let s = s0 + ws * (i as f64 + 0.5) / n as f64;
                if (s.floor() as i64 + t.floor() as i64).rem_euclid(2) == 1 {
                    odd += 1;
                }
            }
        }
        let numeric = odd as f64 / (n * n) as f64;
        let edges = ((s0 + ws).floor() - s0.floor()) + ((t0 + wt).floor() - t0.floor());
        let tol = edges / n as f64 + 1e-9;
        assert!(
            (analytic - numeric).abs() <= tol,
            "box [{s0}, {}] × [{t0}, {}]: analytic {analytic}, numeric {numeric}, tolerance {tol}",
            s0 + ws,
            t0 + wt
        );
    }
}

/// The fraction of the parallelogram `c ± ½a ± ½b` (in squares) that is
/// color1, by the midpoint rule on an n × n grid of the parallelogram's own
/// coordinates.
fn parallelogram_average(c: [f64; 2], a: [f64; 2], b: [f64; 2], n: usize) -> f64 {
    let mut odd = 0usize;
    for j in 0..n {
        let y = (j as f64 + 0.5) / n as f64 - 0.5;
        for i in 0..n {
            let x = (i as f64 + 0.5) / n as f64 - 0.5;
            let s = c[0] + x * a[0] + y * b[0];
            let t = c[1] + x * a[1] + y * b[1];
            odd += ((s.floor() as i64 + t.floor() as i64).rem_euclid(2) == 1) as usize;
        }
    }
    odd as f64 / (n * n) as f64
}

#[test]
fn the_checker_footprint_filter_follows_the_parallelogram_not_its_bounding_box() {
    // Long thin footprints at random angles, one to three squares long
    // and 4–8 times as long as wide: the usual footprint on a plane seen
    // at a grazing angle. Slicing must bring the error against the exact
    // parallelogram average well below the bounding box's, and stay small.
    let mut rng = Lcg(77);
    let (mut err_slices, mut err_box, mut count) = (0.0f64, 0.0f64, 0);
    for _ in 0..300 {
        let c = [(rng.next() - 0.5) * 40.0, (rng.next() - 0.5) * 40.0];
        let angle = rng.next() * std::f64::consts::PI;
        let len = 1.0 + 2.0 * rng.next();
        let wide = len / (4.0 + 4.0 * rng.next());
        let (ca, sa) = (angle.cos(), angle.sin());
        let a = [len * ca, len * sa];
        let b = [-wide * sa, wide * ca];
        let exact = parallelogram_average(c, a, b, 300);
        let sliced = checker_footprint_average(c, a, b);
        let half = [
            0.5 * (a[0].abs() + b[0].abs()),
            0.5 * (a[1].abs() + b[1].abs()),
        ];
        let boxed = checker_box_average(
            c[0] - half[0],
            c[0] + half[0],
            c[1] - half[1],
            c[1] + half[1],
        );
        err_slices += (sliced - exact).powi(2);
        err_box += (boxed - exact).powi(2);
        count += 1;
    }
    let (rms_slices, rms_box) = (
        (err_slices / count as f64).sqrt(),
        (err_box / count as f64).sqrt(),
    );
    assert!(
        rms_slices < 0.4 * rms_box && rms_slices < 0.05,
        "rms error against the parallelogram: slices {rms_slices}, bounding box {rms_box}"
    );
}

#[test]
fn a_footprint_inside_one_square_is_that_squares_colour_and_one_across_an_edge_is_not() {
    // Footprints from a hundredth to half a square, anywhere (far from the
    // origin too, and on negative coordinates): inside one square the
    // filter must give the square's colour exactly, across an edge the
    // parallelogram's share.
    let mut rng = Lcg(5);
    let (mut inside, mut across) = (0, 0);
    for k in 0..4000 {
        let far = if k % 4 == 0 { 1e6 } else { 20.0 };
        let c = [(rng.next() - 0.5) * far, (rng.next() - 0.5) * far];
        let size = 0.01 + 0.49 * rng.next();
        let angle = rng.next() * std::f64::consts::TAU;
        let (ca, sa) = (angle.cos(), angle.sin());
        let a = [size * ca, size * sa];
        let b = [-0.3 * size * sa, 0.3 * size * ca];
        let got = checker_footprint_average(c, a, b);
        let corners = [(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)];
        let square = |(x, y): (f64, f64)| {
            let s = c[0] + x * a[0] + y * b[0];
            let t = c[1] + x * a[1] + y * b[1];
            (s.floor(), t.floor())
        };
        let first = square(corners[0]);
        if corners.iter().all(|&q| square(q) == first) {
            let want = ((first.0 + first.1).rem_euclid(2.0) == 1.0) as u8 as f64;
            assert_eq!(got, want, "inside one square at {c:?}, {a:?}, {b:?}");
            inside += 1;
        } else if k % 4 != 0 {
            // Far out a 1/200 grid would not resolve the share.
            let exact = parallelogram_average(c, a, b, 200);
            assert!(
                (got - exact).abs() < 0.2,
                "across an edge at {c:?}, {a:?}, {b:?}: {got} vs {exact}"
            );
            assert!(got > 0.0 && got < 1.0, "across an edge: {got}");
            across += 1;
        }
    }
    assert!(
        inside > 1000 && across > 1000,
        "{inside} inside, {across} across"
    );
}

#[test]
fn the_filtered_checkerboard_texture_averages_its_footprint() {
    let tex = Texture::Checkerboard {
        color0: Vec3::new(1.0, 0.0, 0.0),
        color1: Vec3::new(0.0, 0.0, 1.0),
        scale: Vec2::new(10.0, 4.0),
        offset: Vec2::ZERO,
    };
    let scale = [10.0f64, 4.0];
    let mut rng = Lcg(9);
    for filter in [
        TextureFilter::Trilinear,
        TextureFilter::Ewa,
        TextureFilter::Box,
    ] {
        for k in 0..100 {
            let uv = Vec2::new(rng.next() as f32, rng.next() as f32);
            let mut r = || (rng.next() - 0.5) as f32 * 0.3;
            let (mut dx, mut dy) = (Vec2::new(r(), r()), Vec2::new(r(), r()));
            if k % 2 == 0 {
                // Lined up with the squares: the box is the parallelogram,
                // and the filter is exact.
                (dx.y, dy.x) = (0.0, 0.0);
            }
            let tc = TexCoord {
                uv,
                footprint: Some((dx, dy)),
                centre: Vec2::ZERO,
                cell: None,
            };
            let v = tex.eval_filtered(&tc, &[], filter);
            let sq = |p: Vec2| [p.x as f64 * scale[0], p.y as f64 * scale[1]];
            let (c, a, b) = (sq(uv), sq(dx), sq(dy));
            let n = 400;
            let reach = (a[0].abs() + b[0].abs()) + (a[1].abs() + b[1].abs());
            let (w1, tol) = if k % 2 == 0 {
                // Each square edge the footprint crosses costs the grid at
                // most a cell row.
                let w = parallelogram_average(c, a, b, n) as f32;
                (w, (reach as f32 + 2.0) / n as f32 + 1e-5)
            } else {
                // Any other footprint: the slices, in squares (the test
                // above measures how close they come).
                (checker_footprint_average(c, a, b) as f32, 1e-5)
            };
            assert!(
                (v.z - w1).abs() <= tol,
                "{filter:?} at {uv}: {} vs {w1}",
                v.z
            );
            assert!((v.x + v.z - 1.0).abs() < 1e-5);
        }
        // No footprint (a path after a diffuse bounce): the point value.
        let p = Vec2::new(0.33, 0.71);
        assert_eq!(
            tex.eval_filtered(&TexCoord::point(p), &[], filter),
            tex.eval(p, &[])
        );
    }
}

// --------------------------------------------------------- zero cost ----

fn smooth_mirror() -> MaterialDesc {
    MaterialDesc::Conductor {
        eta: DVec3::splat(0.2),
        k: DVec3::splat(3.0),
        alpha_u: 0.0,
        alpha_v: 0.0,
        distribution: Distribution::Ggx,
        specular_reflectance: DVec3::ONE,
        one_sided: false,
    }
}

fn textureless_scene(filter: TextureFilter) -> SceneDescription {
    let mut d = common::empty_scene(
        common::settings(24, 16, 8),
        common::camera([0.0, 1.0, 5.0], [0.0, 0.0, 0.0], 40.0),
    );
    d.render.texture_filter = filter;
    let white = common::add_material(&mut d, common::diffuse(0.7));
    let mirror = common::add_material(&mut d, smooth_mirror());
    d.shapes
        .push(common::sphere([0.0, 0.0, 0.0], 1.0, mirror, None));
    d.shapes
        .push(common::sphere([1.5, 0.0, -1.0], 0.5, white, None));
    d.shapes
        .push(common::sphere([0.0, 4.0, 0.0], 0.5, white, Some(5.0)));
    d.environment = Some(DVec3::splat(0.2));
    d
}

#[test]
fn a_scene_without_textures_renders_the_same_bits_with_every_filter() {
    let base = common::build(&textureless_scene(TextureFilter::None));
    assert!(!base.differentials, "no texture: no differentials");
    let want = common::render(&base);
    for filter in [
        TextureFilter::Bilinear,
        TextureFilter::Trilinear,
        TextureFilter::Ewa,
        TextureFilter::Box,
    ] {
        let scene = common::build(&textureless_scene(filter));
        assert!(
            !scene.differentials,
            "{filter:?}: no texture, no differentials"
        );
        let film = common::render(&scene);
        for (a, b) in want.pixels.iter().zip(&film.pixels) {
            assert_eq!(
                a.sum.to_array().map(f64::to_bits),
                b.sum.to_array().map(f64::to_bits),
                "{filter:?}"
            );
            assert_eq!(a.count, b.count);
        }
    }
}

#[test]
fn differentials_are_made_only_for_filters_that_read_them() {
    let mut d = textureless_scene(TextureFilter::Ewa);
    d.materials[0] = MaterialDesc::Diffuse {
        reflectance: TextureDesc::Checkerboard {
            color0: DVec3::ZERO,
            color1: DVec3::ONE,
            scale: glam::DVec2::splat(8.0),
            offset: glam::DVec2::ZERO,
        },
        one_sided: false,
    };
    for (filter, on) in [
        (TextureFilter::None, false),
        (TextureFilter::Bilinear, false),
        (TextureFilter::Trilinear, true),
        (TextureFilter::Ewa, true),
        (TextureFilter::Box, true),
    ] {
        d.render.texture_filter = filter;
        assert_eq!(common::build(&d).differentials, on, "{filter:?}");
    }
    // The footprint AOV needs them whatever the filter.
    d.render.texture_filter = TextureFilter::None;
    d.render.integrator = IntegratorKind::Footprint;
    assert!(common::build(&d).differentials);
}

/// A checkerboard floor seen directly and in a flat mirror (both meshes),
/// beside an untextured diffuse mesh, lit by a sphere light.
fn mirrored_checker_floor() -> SceneDescription {
    let mut d = common::empty_scene(
        common::settings(32, 24, 4),
        common::camera([0.0, 1.5, 4.0], [0.0, 0.5, 0.0], 50.0),
    );
    d.render.texture_filter = TextureFilter::Trilinear;
    let checker = common::add_material(
        &mut d,
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Checkerboard {
                color0: DVec3::splat(0.1),
                color1: DVec3::splat(0.8),
                scale: glam::DVec2::splat(30.0),
                offset: glam::DVec2::ZERO,
            },
            one_sided: false,
        },
    );
    let white = common::add_material(&mut d, common::diffuse(0.6));
    let mirror = common::add_material(&mut d, smooth_mirror());
    let floor = glam::DMat4::from_scale(DVec3::splat(4.0))
        * glam::DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    d.shapes.push(common::rectangle(floor, checker, None));
    let wall = |x: f64, turn: f64| {
        glam::DMat4::from_translation(DVec3::new(x, 1.0, -0.5)) * glam::DMat4::from_rotation_y(turn)
    };
    // The mirror is a quad with normals spread outward, a convex mirror:
    // its reflected differentials need ∂n/∂u and ∂n/∂v.
    let corners = [[-0.6, -0.6], [0.6, -0.6], [0.6, 0.6], [-0.6, 0.6]];
    let at = |m: glam::DMat4, v: DVec3| m.transform_point3(v);
    let mut bent = common::inline_mesh(
        corners
            .iter()
            .map(|c| at(wall(-0.8, 0.6), DVec3::new(c[0], c[1], 0.0)))
            .collect(),
        vec![[0, 1, 2], [0, 2, 3]],
        Some(vec![
            glam::DVec2::new(0.0, 0.0),
            glam::DVec2::new(1.0, 0.0),
            glam::DVec2::new(1.0, 1.0),
            glam::DVec2::new(0.0, 1.0),
        ]),
        mirror,
    );
    if let GeometryDesc::Mesh {
        source: MeshSource::Inline(md),
        normals,
        ..
    } = &mut bent.geometry
    {
        md.normals = corners
            .iter()
            .map(|c| {
                wall(-0.8, 0.6)
                    .transform_vector3(DVec3::new(0.5 * c[0], 0.5 * c[1], 1.0))
                    .normalize()
            })
            .collect();
        md.normal_triangles = vec![Some([0, 1, 2]), Some([0, 2, 3])];
        *normals = NormalsMode::FileElseAngleWeighted;
    }
    d.shapes.push(bent);
    d.shapes
        .push(common::rectangle(wall(1.2, -0.6), white, None));
    d.shapes
        .push(common::sphere([0.0, 3.0, 2.0], 0.4, white, Some(8.0)));
    d.environment = Some(DVec3::splat(0.1));
    d
}

#[test]
fn hits_compute_partials_only_where_differentials_go_on_and_no_pixel_changes() {
    let mut scene = common::build(&mirrored_checker_floor());
    assert!(scene.differentials);
    let kinds: Vec<bool> = scene.meshes.iter().map(|m| m.partials).collect();
    assert_eq!(
        kinds,
        [true, true, false],
        "textured, mirror, plain diffuse"
    );
    let want = common::film_bits(&common::render(&scene));
    for m in &mut scene.meshes {
        m.partials = true;
    }
    assert_eq!(
        common::film_bits(&common::render(&scene)),
        want,
        "partials everywhere must change nothing"
    );
    // Without the mirror's partials the floor it reflects is filtered over
    // the wrong footprint: the flag is not vacuous.
    scene.meshes[1].partials = false;
    assert_ne!(common::film_bits(&common::render(&scene)), want);
}

// ------------------------------------------------------- footprint AOV ----

/// A checkerboard rectangle facing a camera straight on, all lengths times
/// `k` and moved by `offset` (the render frame must undo both).
fn facing_checker(k: f64, offset: DVec3, spp: u32) -> SceneDescription {
    let eye = offset + DVec3::new(0.0, 0.0, 4.0 * k);
    let mut d = common::empty_scene(
        common::settings(33, 33, spp),
        common::camera(eye.to_array(), offset.to_array(), 40.0),
    );
    d.render.integrator = IntegratorKind::Footprint;
    let m = common::add_material(
        &mut d,
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Checkerboard {
                color0: DVec3::ZERO,
                color1: DVec3::ONE,
                scale: glam::DVec2::new(40.0, 40.0),
                offset: glam::DVec2::ZERO,
            },
            one_sided: false,
        },
    );
    let t = glam::DMat4::from_translation(offset)
        * glam::DMat4::from_scale(DVec3::new(1.5 * k, 1.5 * k, 1.0));
    d.shapes.push(common::rectangle(t, m, None));
    d
}

#[test]
fn the_footprint_aov_is_the_predicted_size_in_any_frame() {
    for spp in [1u32, 16] {
        // At the centre the plane is square to the ray: a pixel spans
        // 2·4·tan 20° / 33 units, the step 1/√spp of it, and the rectangle
        // (3 units wide) holds 40 squares.
        let pixel = 2.0 * 4.0 * 20f64.to_radians().tan() / 33.0;
        let want = (pixel / (spp as f64).sqrt() * 40.0 / 3.0).log2();
        for (k, offset) in [(1.0, DVec3::ZERO), (1000.0, DVec3::new(1e4, -3e3, 5e3))] {
            let film = common::render(&common::build(&facing_checker(k, offset, spp)));
            let p = film.pixels[16 * 33 + 16];
            let got = p.sum.x / p.count as f64;
            assert!(
                (got - want).abs() < 0.01,
                "spp {spp}, scale {k}: footprint log2 {got}, predicted {want}"
            );
        }
    }
}

/// The footprint rule rests on this: the first 2^m Sobol' camera samples
/// of a pixel lie one in each of its 2^m film cells
/// (`build::differential_step`), whatever the pixel and seed, and
/// `cell_centre` is the way from a sample to its own cell's centre.
#[test]
fn the_first_power_of_two_sobol_samples_of_a_pixel_fill_its_footprint_cells_one_each() {
    use limn::build::differential_step;
    use limn::camera::cell_centre;
    use limn::sampling::sampler::PixelSampler;
    for spp in [1u32, 2, 4, 8, 16, 32, 64, 256] {
        let step = differential_step(spp);
        let (nx, ny) = ((1.0 / step.x).round() as u32, (1.0 / step.y).round() as u32);
        assert_eq!(nx * ny, spp, "spp {spp}: {step}");
        assert!(nx == ny || nx == 2 * ny, "spp {spp}: {nx}x{ny}");
        for (seed, x, y) in [(0u64, 0u32, 0u32), (7, 13, 5), (99, 250, 191)] {
            let pixel = PixelSampler::new(SamplerKind::Sobol, seed, x, y);
            let mut seen = vec![false; spp as usize];
            for s in 0..spp {
                let u = pixel.sample(s).camera_2d();
                let film = Vec2::new(x as f32, y as f32) + u;
                let (i, j) = ((u.x / step.x) as u32, (u.y / step.y) as u32);
                assert!(
                    !seen[(j * nx + i) as usize],
                    "spp {spp}: two samples in cell {i},{j}"
                );
                seen[(j * nx + i) as usize] = true;
                // The centre, `cell_centre` steps away, is the cell's.
                let c = film + cell_centre(film, step) * step;
                let want = Vec2::new(
                    x as f32 + (i as f32 + 0.5) * step.x,
                    y as f32 + (j as f32 + 0.5) * step.y,
                );
                assert!(
                    (c - want).abs().max_element() < 1e-4,
                    "spp {spp}: {c} against {want}"
                );
            }
        }
    }
    // Past a power of two, the cells are those of the power below.
    assert_eq!(differential_step(100), differential_step(64));
    assert_eq!(differential_step(3), differential_step(2));
}

/// A checkerboard floor seen at grazing angles, its albedo (no lighting
/// noise), at `spp` with `filter`. The view looks down far enough that
/// the floor fills it (its top row 3° below the horizon): no silhouette,
/// whose coverage no texture filter changes, only texture.
fn grazing_checker(spp: u32, filter: TextureFilter) -> Vec<Vec3> {
    grazing_checker_of(100.0, spp, filter)
}

/// `grazing_checker` with `squares` squares across each uv unit.
fn grazing_checker_of(squares: f64, spp: u32, filter: TextureFilter) -> Vec<Vec3> {
    let mut d = common::empty_scene(
        common::settings(96, 54, spp),
        common::camera([0.0, 0.5, 4.0], [0.0, -2.57, -4.0], 60.0),
    );
    d.render.integrator = IntegratorKind::Albedo;
    d.render.texture_filter = filter;
    d.render.seed = 1 + spp as u64;
    let checker = common::add_material(
        &mut d,
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Checkerboard {
                color0: DVec3::splat(0.75),
                color1: DVec3::splat(0.1),
                scale: glam::DVec2::splat(squares),
                offset: glam::DVec2::ZERO,
            },
            one_sided: false,
        },
    );
    let floor = glam::DMat4::from_scale(DVec3::splat(50.0))
        * glam::DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    d.shapes.push(common::rectangle(floor, checker, None));
    common::render(&common::build(&d)).develop()
}

fn relmse(a: &[Vec3], reference: &[Vec3]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            (0..3)
                .map(|c| {
                    let (a, b) = (a[c] as f64, b[c] as f64);
                    (a - b).powi(2) / (b * b + 0.01)
                })
                .sum::<f64>()
        })
        .sum();
    sum / (3 * a.len()) as f64
}

/// Each sample's checkerboard footprint is its own film cell, averaged
/// about the cell's centre: 4 filtered samples beat 64 unfiltered on a
/// floor seen at grazing angles (against 4096 unfiltered), and the
/// filtered render stays 100 times below the unfiltered one at 16 and 256
/// spp. Footprints about the samples themselves (the cells' size, not
/// their place) give 56 times the error at 4 spp, which fails the first
/// check. With squares twice as dense the default still beats 64
/// unfiltered samples, by reading the cell's exact map; the first-order
/// footprint about the cell's centre (`ewa`) fails that.
#[test]
fn a_checkerboard_filtered_over_each_samples_film_cell_makes_4_spp_beat_64_unfiltered() {
    let reference = grazing_checker(4096, TextureFilter::None);
    let filtered_4 = relmse(&grazing_checker(4, DEFAULT_TEXTURE_FILTER), &reference);
    let unfiltered_64 = relmse(&grazing_checker(64, TextureFilter::None), &reference);
    let unfiltered_4 = relmse(&grazing_checker(4, TextureFilter::None), &reference);
    eprintln!("relMSE: 4 spp filtered {filtered_4:.3e}, unfiltered {unfiltered_4:.3e}; 64 spp unfiltered {unfiltered_64:.3e}");
    assert!(
        filtered_4 < unfiltered_64,
        "{filtered_4:.3e} against {unfiltered_64:.3e}"
    );
    let dense_reference = grazing_checker_of(200.0, 4096, TextureFilter::None);
    let dense = |spp, filter| relmse(&grazing_checker_of(200.0, spp, filter), &dense_reference);
    let (dense_4, dense_affine_4, dense_none_64) = (
        dense(4, DEFAULT_TEXTURE_FILTER),
        dense(4, TextureFilter::Ewa),
        dense(64, TextureFilter::None),
    );
    eprintln!("twice as dense: 4 spp {dense_4:.3e} (affine {dense_affine_4:.3e}); 64 spp unfiltered {dense_none_64:.3e}");
    assert!(
        dense_4 < dense_none_64,
        "{dense_4:.3e} against {dense_none_64:.3e}"
    );
    assert!(
        dense_affine_4 > dense_none_64,
        "{dense_affine_4:.3e}: the check can fail"
    );
    // Never worse than no filter, at higher spp too.
    for spp in [16, 256] {
        let f = relmse(&grazing_checker(spp, DEFAULT_TEXTURE_FILTER), &reference);
        let n = relmse(&grazing_checker(spp, TextureFilter::None), &reference);
        eprintln!("{spp} spp: filtered {f:.3e}, unfiltered {n:.3e}");
        assert!(f <= 1.05 * n, "{spp} spp: {f:.3e} against {n:.3e}");
    }
}

/// A convention scene's render at `spp` with `filter`, as relMSE against
/// its Mitsuba reference (point samples at 16384 spp).
fn relmse_against_mitsuba(name: &str, spp: u32, filter: TextureFilter) -> f64 {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut d = limn::scene::load_scene(&root.join(format!("tests/scenes/{name}.toml")))
        .expect("convention scene loads");
    d.render.spp = spp;
    d.render.seed = 7;
    d.render.texture_filter = filter;
    let ours = common::render(&common::build(&d)).develop();
    let (_, _, reference) = common::read_exr(&root.join(format!("reference_images/{name}.exr")));
    let reference: Vec<Vec3> = reference.into_iter().map(Vec3::from).collect();
    relmse(&ours, &reference)
}

/// Issue-level promise of the default filter: at grazing angles, where
/// filters blur most, it is never worse than no filter at all (relMSE
/// against Mitsuba's point-sampled reference within 5%, at 1 to 1024 spp),
/// on a checkerboard and on a photo-like image. `trilinear`, which blurs a
/// grazing footprint as wide as it is long, fails it on the image: the
/// check can fail.
#[test]
fn the_default_filter_is_never_worse_than_none_at_grazing_angles_against_mitsuba() {
    assert_eq!(DEFAULT_TEXTURE_FILTER, TextureFilter::Box);
    for name in ["grazing-checker", "grazing-texture"] {
        for spp in [1, 4, 16, 64, 256, 1024] {
            let filtered = relmse_against_mitsuba(name, spp, DEFAULT_TEXTURE_FILTER);
            // `bilinear` is Mitsuba's own reconstruction of an image;
            // `none` the nearest texel (the same on a checkerboard).
            let none = relmse_against_mitsuba(name, spp, TextureFilter::None)
                .min(relmse_against_mitsuba(name, spp, TextureFilter::Bilinear));
            eprintln!("{name} {spp} spp: default {filtered:.3e}, unfiltered {none:.3e}");
            assert!(
                filtered <= 1.05 * none,
                "{name} {spp} spp: {filtered:.3e} against {none:.3e}"
            );
        }
    }
    let trilinear = relmse_against_mitsuba("grazing-texture", 64, TextureFilter::Trilinear);
    let none = relmse_against_mitsuba("grazing-texture", 64, TextureFilter::Bilinear);
    eprintln!("grazing-texture 64 spp: trilinear {trilinear:.3e}, bilinear {none:.3e}");
    assert!(
        trilinear > 1.05 * none,
        "{trilinear:.3e} against {none:.3e}"
    );
}

// ------------------------------------------------- the box filter ----

/// A camera 0.5 above a floor (a tilted, non-orthogonal uv basis, moved
/// `far` from the origin), looking at it at grazing angles: the plane's
/// origin, partials and normal, and the camera.
fn grazing_floor(far: f32) -> (Vec3, Vec3, Vec3, Vec3, limn::camera::Camera) {
    let shift = Vec3::new(far, 0.0, -far);
    let origin = Vec3::new(-3.0, 0.0, 1.0) + shift;
    let (dpdu, dpdv) = (Vec3::new(0.9, 0.0, -0.2), Vec3::new(0.3, 0.0, -1.1));
    let n = dpdu.cross(dpdv).normalize();
    let eye = Vec3::new(0.0, 0.5, 4.0) + shift;
    let forward = Vec3::new(0.0, -0.15, -8.0).normalize();
    let camera = limn::camera::Camera::new(eye, forward, Vec3::Y, (0.58, 0.33), 128, 72);
    (origin, dpdu, dpdv, n, camera)
}

/// Where `ray` meets the plane through `origin` spanned by `dpdu`, `dpdv`,
/// as (hit, uv), in f64.
fn plane_uv(ray: &Ray, origin: Vec3, dpdu: Vec3, dpdv: Vec3) -> Option<(Vec3, Vec2)> {
    let (o, d) = (ray.origin.as_dvec3(), ray.direction.as_dvec3());
    let (p0, a, b) = (origin.as_dvec3(), dpdu.as_dvec3(), dpdv.as_dvec3());
    let n = a.cross(b);
    let t = n.dot(p0 - o) / n.dot(d);
    if t.is_nan() || t <= 0.0 {
        return None;
    }
    let q = o + d * t - p0;
    // q = u a + v b: Cramer on the 2×2 normal equations.
    let (aa, ab, bb, qa, qb) = (a.dot(a), a.dot(b), b.dot(b), q.dot(a), q.dot(b));
    let det = aa * bb - ab * ab;
    let uv = glam::DVec2::new(qa * bb - qb * ab, qb * aa - qa * ab) / det;
    Some(((o + d * t).as_vec3(), uv.as_vec2()))
}

/// The box filter's map of the camera ray `ray` (with `rd`) hitting the
/// plane at `p`.
fn cell_map(
    ray: &Ray,
    rd: &RayDifferential,
    p: Vec3,
    plane: (Vec3, Vec3, Vec3),
) -> Option<CellMap> {
    let (n, dpdu, dpdv) = plane;
    let cell = rd.camera.expect("a camera ray knows its cell");
    CellMap::through_camera(
        &cell,
        rd.centre,
        ray.origin,
        ray.direction,
        p,
        n,
        dpdu,
        dpdv,
    )
}

/// The film cell's map (`CellMap::through_camera`) is the camera's own
/// rays through the cell met with the plane: at the cell's corners and
/// inside it, to within f32 rounding of the footprint, near the origin and
/// 10⁴ units from it, where the first-order (affine) footprint about the
/// cell's centre is off by most of a cell near the horizon. Two
/// samples of one cell give it the same place, so the cells of a pixel
/// tile it.
#[test]
fn a_film_cells_map_is_where_the_cameras_rays_through_it_meet_the_plane() {
    let mut rng = Lcg(31);
    for far in [0.0, 1.0e4] {
        let (origin, dpdu, dpdv, n, camera) = grazing_floor(far);
        let step = Vec2::new(0.5, 0.5);
        let (mut checked, mut worst_affine) = (0, 0.0f32);
        for _ in 0..2000 {
            let film = Vec2::new(rng.next() as f32 * 128.0, rng.next() as f32 * 72.0);
            let (ray, rd) = camera.generate_ray_differential(film, step);
            let Some((p, uv)) = plane_uv(&ray, origin, dpdu, dpdv) else {
                continue;
            };
            let Some(map) = cell_map(&ray, &rd, p, (n, dpdu, dpdv)) else {
                continue;
            };
            let sd = SurfaceDifferentials::at_hit(&rd, p, n, dpdu, dpdv);
            let affine = CellMap::affine(sd.uv_offset(rd.centre), sd.duvdx, sd.duvdy);
            let size = map.na.length().max(map.nb.length());
            let centre_film = film + rd.centre * step;
            // A second sample elsewhere in the same cell.
            let other = centre_film
                + (Vec2::new(rng.next() as f32, rng.next() as f32) - 0.5) * step * 0.999;
            let (ray2, rd2) = camera.generate_ray_differential(other, step);
            let (p2, uv2) = plane_uv(&ray2, origin, dpdu, dpdv).expect("same plane");
            let map2 = cell_map(&ray2, &rd2, p2, (n, dpdu, dpdv)).expect("same cell");
            for (s, t) in [
                (-0.5, -0.5),
                (0.5, -0.5),
                (-0.5, 0.5),
                (0.5, 0.5),
                (0.1, -0.3),
            ] {
                let exact_ray = camera.generate_ray(centre_film + Vec2::new(s, t) * step);
                let Some((_, exact)) = plane_uv(&exact_ray, origin, dpdu, dpdv) else {
                    continue;
                };
                let got = uv + map.at(s, t);
                assert!(
                    (got - exact).length() <= 1e-3 * size + 2e-6 * exact.length(),
                    "far {far}, film {film}, ({s}, {t}): {got} vs {exact} (cell {size})"
                );
                let again = uv2 + map2.at(s, t);
                assert!(
                    (again - got).length() <= 1e-3 * size + 2e-6 * exact.length(),
                    "two samples of a cell: {again} vs {got}"
                );
                worst_affine = worst_affine.max((uv + affine.at(s, t) - exact).length() / size);
                checked += 1;
            }
        }
        assert!(checked > 5000, "{checked} corners checked");
        eprintln!("far {far}: affine footprint off by up to {worst_affine:.3} of a cell");
        assert!(worst_affine > 0.05, "the check sees the projective part");
    }
}

/// A texture of random texels, repeating.
fn noise_image(w: u32, h: u32, seed: u64) -> ImageTexture {
    let mut rng = Lcg(seed);
    let texels = (0..w * h).map(|_| Vec3::splat(rng.next() as f32)).collect();
    ImageTexture::new(w, h, texels)
}

/// A random sample in each of pixel `px`'s four film cells (the cells of
/// 4 spp) on the grazing floor (`origin`, `dpdu`, `dpdv`, `n`): its
/// differentials, hit, uv and cell map; None where one misses the floor
/// or has no map.
fn pixel_cell_samples(
    camera: &limn::camera::Camera,
    (origin, dpdu, dpdv, n): (Vec3, Vec3, Vec3, Vec3),
    px: Vec2,
    rng: &mut Lcg,
) -> Option<Vec<(RayDifferential, Vec3, Vec2, CellMap)>> {
    let step = Vec2::new(0.5, 0.5);
    [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
        .into_iter()
        .map(|(cx, cy)| {
            let film =
                px + (Vec2::new(cx, cy) + Vec2::new(rng.next() as f32, rng.next() as f32)) * step;
            let (ray, rd) = camera.generate_ray_differential(film, step);
            let (p, uv) = plane_uv(&ray, origin, dpdu, dpdv)?;
            let map = cell_map(&ray, &rd, p, (n, dpdu, dpdv))?;
            Some((rd, p, uv, map))
        })
        .collect()
}

/// Over a pixel of a grazing floor, the `box` filter's values for its four
/// film cells (each from a random sample in the cell) average to the
/// pixel's film-space average of the bilinear texture (a 48×48 grid of the
/// camera's rays): across 300 pixels near the camera, where the filter
/// reads the full-resolution image, their RMS difference is under a
/// tenth of a point sample's RMS difference. The same lookups about the
/// samples' own places instead of their cells' fail the check.
#[test]
fn the_box_filter_over_a_pixels_film_cells_gives_its_average_of_the_texture() {
    let (origin, dpdu, dpdv, n, camera) = grazing_floor(0.0);
    let mip = MipMap::new(noise_image(64, 64, 5));
    // 6 uv units a side: texels of 0.094 scene units, several a pixel.
    let uv_scale = Vec2::splat(1.0 / 6.0);
    let mut rng = Lcg(77);
    let (mut box_err, mut about_sample_err, mut point_err, mut pixels) = (0.0, 0.0, 0.0, 0);
    while pixels < 300 {
        // Rows in the lower half: the floor, within ~15 units.
        let px = Vec2::new(
            (rng.next() * 128.0).floor() as f32,
            (36.0 + rng.next() * 36.0).floor() as f32,
        );
        let Some(samples) = pixel_cell_samples(&camera, (origin, dpdu, dpdv, n), px, &mut rng)
        else {
            continue;
        };
        let mut sum = Vec3::ZERO;
        let mut sum_sample = Vec3::ZERO;
        for (_, _, uv, map) in samples {
            sum += mip.cell_box(uv * uv_scale, &map.scaled(uv_scale));
            let about_sample = CellMap {
                n0: Vec2::ZERO,
                ..map
            };
            sum_sample += mip.cell_box(uv * uv_scale, &about_sample.scaled(uv_scale));
        }
        let k = 48;
        let mut exact = Vec3::ZERO;
        for j in 0..k {
            for i in 0..k {
                let f = px + Vec2::new((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                let (_, uv) = plane_uv(&camera.generate_ray(f), origin, dpdu, dpdv).unwrap();
                exact += mip.base().lookup(uv * uv_scale);
            }
        }
        let exact = exact.x / (k * k) as f32;
        let f = px + Vec2::new(rng.next() as f32, rng.next() as f32);
        let (_, uv) = plane_uv(&camera.generate_ray(f), origin, dpdu, dpdv).unwrap();
        let point = mip.base().lookup(uv * uv_scale).x;
        box_err += ((sum.x / 4.0 - exact) as f64).powi(2);
        about_sample_err += ((sum_sample.x / 4.0 - exact) as f64).powi(2);
        point_err += ((point - exact) as f64).powi(2);
        pixels += 1;
    }
    let rms = |e: f64| (e / pixels as f64).sqrt();
    let (b, s, p) = (rms(box_err), rms(about_sample_err), rms(point_err));
    eprintln!(
        "RMS against the pixel average: box {b:.2e}, about the samples {s:.2e}, a point {p:.2e}"
    );
    assert!(b < 0.1 * p, "box {b:.2e} against a point sample's {p:.2e}");
    assert!(
        s > 0.1 * p,
        "about the samples {s:.2e}: the check cannot see the cells"
    );
}

/// The moonshot on an image: on the photo-like grazing floor
/// (tests/scenes/grazing-texture.toml), 4 samples filtered by the default
/// beat 64 unfiltered ones (the better of `none` and `bilinear`) against
/// Mitsuba's reference. EWA, filtering about the samples, fails the same
/// check by two orders of magnitude.
#[test]
fn an_image_filtered_over_each_samples_film_cell_makes_4_spp_beat_64_unfiltered() {
    let name = "grazing-texture";
    let filtered_4 = relmse_against_mitsuba(name, 4, DEFAULT_TEXTURE_FILTER);
    let unfiltered_64 = relmse_against_mitsuba(name, 64, TextureFilter::None)
        .min(relmse_against_mitsuba(name, 64, TextureFilter::Bilinear));
    let ewa_4 = relmse_against_mitsuba(name, 4, TextureFilter::Ewa);
    eprintln!("{name}: 4 spp default {filtered_4:.3e}, ewa {ewa_4:.3e}; 64 spp unfiltered {unfiltered_64:.3e}");
    assert!(
        filtered_4 < unfiltered_64,
        "{filtered_4:.3e} against {unfiltered_64:.3e}"
    );
    assert!(ewa_4 > unfiltered_64, "{ewa_4:.3e}: the check can fail");
}

/// The albedo of tests/scenes/shared/grazing-photo.toml (Spot's
/// photograph from ../shared/meshes on a grazing floor), looking down far
/// enough that the floor fills the view (its top row 3° below the
/// horizon: no silhouette, whose coverage no texture filter changes), at
/// `spp` with `filter`; None where ../shared is absent and skipped.
fn grazing_photo_albedo(spp: u32, filter: TextureFilter) -> Option<Vec<Vec3>> {
    common::shared_meshes()?;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut d = limn::scene::load_scene(&root.join("tests/scenes/shared/grazing-photo.toml"))
        .expect("the photograph's scene loads");
    d.render.integrator = IntegratorKind::Albedo;
    (d.render.width, d.render.height) = (128, 72);
    d.camera.look_at = DVec3::new(0.0, -2.57, -4.0);
    d.render.spp = spp;
    d.render.seed = 3 + spp as u64;
    d.render.texture_filter = filter;
    Some(common::render(&common::build(&d)).develop())
}

/// The moonshot on a photograph, texture alone: 4 samples filtered by
/// the default beat 64 unfiltered ones (the better of `none` and
/// `bilinear`) against 4096 point-sampled bilinear ones, which is the
/// pixel integral Mitsuba's reference converges to. EWA fails the same
/// check.
#[test]
fn a_photographs_albedo_filtered_over_each_samples_film_cell_makes_4_spp_beat_64_unfiltered() {
    let Some(reference) = grazing_photo_albedo(4096, TextureFilter::Bilinear) else {
        return;
    };
    let at = |spp, filter| relmse(&grazing_photo_albedo(spp, filter).unwrap(), &reference);
    let filtered_4 = at(4, DEFAULT_TEXTURE_FILTER);
    let unfiltered_64 = at(64, TextureFilter::None).min(at(64, TextureFilter::Bilinear));
    let ewa_4 = at(4, TextureFilter::Ewa);
    eprintln!("photograph albedo: 4 spp default {filtered_4:.3e}, ewa {ewa_4:.3e}; 64 spp unfiltered {unfiltered_64:.3e}");
    assert!(
        filtered_4 < unfiltered_64,
        "{filtered_4:.3e} against {unfiltered_64:.3e}"
    );
    assert!(ewa_4 > unfiltered_64, "{ewa_4:.3e}: the check can fail");
}

/// As the image test above, for a checkerboard (4 squares a uv unit) on
/// the grazing floor, in the rows near the horizon where the cells are
/// most projective: a pixel's four cells' `checker_cell_average` makes
/// its film-space average (a 48×48 grid of the camera's rays) far closer
/// than a point sample, and closer than the first-order footprints about
/// the cells' centres (what `ewa` and `trilinear` read), whose pieces do
/// not tile the pixel there.
#[test]
fn the_checkers_cell_average_over_a_pixels_film_cells_gives_its_average() {
    let (origin, dpdu, dpdv, n, camera) = grazing_floor(0.0);
    let squares = Vec2::splat(4.0);
    let checker = |uv: Vec2| {
        let (i, j) = (
            (uv.x * squares.x).floor() as i64,
            (uv.y * squares.y).floor() as i64,
        );
        ((i + j).rem_euclid(2)) as f64
    };
    let mut rng = Lcg(13);
    let (mut cell_err, mut affine_err, mut point_err, mut pixels) = (0.0, 0.0, 0.0, 0);
    while pixels < 300 {
        // Rows 37-44: the floor from about 10 to 40 units away.
        let px = Vec2::new(
            (rng.next() * 128.0).floor() as f32,
            (37.0 + rng.next() * 8.0).floor() as f32,
        );
        let Some(samples) = pixel_cell_samples(&camera, (origin, dpdu, dpdv, n), px, &mut rng)
        else {
            continue;
        };
        let (mut cells, mut affine) = (0.0, 0.0);
        for (rd, p, uv, map) in samples {
            cells += checker_cell_average(uv * squares, &map.scaled(squares));
            let sd = SurfaceDifferentials::at_hit(&rd, p, n, dpdu, dpdv);
            let c = ((uv + sd.uv_offset(rd.centre)) * squares).as_dvec2();
            let (a, b) = (
                (sd.duvdx * squares).as_dvec2(),
                (sd.duvdy * squares).as_dvec2(),
            );
            affine += checker_footprint_average(c.into(), a.into(), b.into());
        }
        let k = 48;
        let mut exact = 0.0;
        for j in 0..k {
            for i in 0..k {
                let f = px + Vec2::new((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                exact += checker(
                    plane_uv(&camera.generate_ray(f), origin, dpdu, dpdv)
                        .unwrap()
                        .1,
                );
            }
        }
        let exact = exact / (k * k) as f64;
        let f = px + Vec2::new(rng.next() as f32, rng.next() as f32);
        let point = checker(
            plane_uv(&camera.generate_ray(f), origin, dpdu, dpdv)
                .unwrap()
                .1,
        );
        cell_err += (cells / 4.0 - exact).powi(2);
        affine_err += (affine / 4.0 - exact).powi(2);
        point_err += (point - exact).powi(2);
        pixels += 1;
    }
    let rms = |e: f64| (e / pixels as f64).sqrt();
    let (c, a, p) = (rms(cell_err), rms(affine_err), rms(point_err));
    eprintln!("checker RMS against the pixel average: cells {c:.2e}, affine footprints {a:.2e}, a point {p:.2e}");
    assert!(
        c < 0.1 * p,
        "cells {c:.2e} against a point sample's {p:.2e}"
    );
    assert!(
        c < a,
        "cells {c:.2e} against the affine footprints' {a:.2e}"
    );
}
