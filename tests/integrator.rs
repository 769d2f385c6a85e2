//! The path integrator's depth semantics (Mitsuba's `max_depth`), Russian
//! roulette's unbiasedness, and the AOVs, on scenes with closed-form pixels.

mod common;
use common::*;
use glam::{DMat4, DVec3};
use limn::scene::description::{IntegratorKind, MaterialDesc, TextureDesc};

/// A diffuse sphere of reflectance `a` in a uniform environment of radiance
/// 1, seen from +z: (mean over the sphere's central pixels ± se, background).
fn convex_sphere(a: f64, max_depth: i32, rr_depth: u32) -> ((f64, f64), f64) {
    let mut s = settings(32, 32, 64);
    s.max_depth = max_depth;
    s.rr_depth = rr_depth;
    let mut d = empty_scene(s, camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 40.0));
    let m = add_material(&mut d, diffuse(a));
    d.shapes.push(sphere([0.0, 0.0, 0.0], 1.0, m, None));
    d.environment = Some(DVec3::ONE);
    let film = render(&build(&d));
    let (mut sum, mut sum_sq, mut n) = (0.0, 0.0, 0.0);
    for y in 12..20 {
        for x in 12..20 {
            let p = film.pixels[y * 32 + x];
            sum += p.sum.x;
            sum_sq += p.sum_sq.x;
            n += p.count as f64;
        }
    }
    let mean = sum / n;
    let se = ((sum_sq / n - mean * mean).max(0.0) / n).sqrt();
    let corner = film.pixels[0];
    ((mean, se), corner.sum.x / corner.count as f64)
}

#[test]
fn max_depth_counts_vertices_like_mitsuba() {
    // 1: emitters seen directly only; the sphere emits nothing.
    let ((m1, _), bg) = convex_sphere(0.5, 1, 5);
    assert_eq!(m1, 0.0);
    assert_eq!(bg, 1.0);
    // 2: direct lighting; a convex sphere's bounce always escapes, so the
    // sphere shows a·L, and deeper paths add nothing.
    for depth in [2, 3, -1] {
        let ((m, se), bg) = convex_sphere(0.5, depth, 5);
        assert!(
            (m - 0.5).abs() < 4.0 * se + 1e-6,
            "max_depth {depth}: {m} ± {se}"
        );
        assert!(se < 0.01);
        assert_eq!(bg, 1.0);
    }
}

#[test]
fn russian_roulette_is_unbiased() {
    // White furnace with roulette from the first bounce on.
    let ((m, se), _) = convex_sphere(1.0, -1, 1);
    assert!((m - 1.0).abs() < 4.0 * se + 1e-6, "{m} ± {se}");
}

#[test]
fn depth_two_sees_a_lit_floor_but_no_interreflection() {
    // A floor lit by a small sphere light directly above it: at max_depth 2
    // the floor below the light has irradiance π L sin²α, i.e. radiance
    // (a/π)·E = a L (r/d)².
    let mut s = settings(16, 16, 256);
    s.max_depth = 2;
    let mut d = empty_scene(s, camera([0.0, 3.0, 0.001], [0.0, 0.0, 0.0], 5.0));
    let floor = add_material(&mut d, diffuse(0.6));
    let lamp = add_material(&mut d, diffuse(0.0));
    let t = DMat4::from_scale(DVec3::splat(10.0))
        * DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    d.shapes.push(rectangle(t, floor, None));
    // The light sits above the camera's view, out of the frame.
    d.shapes
        .push(sphere([0.0, 4.0, 0.0], 0.2, lamp, Some(50.0)));
    let (mean, se) = film_mean_and_se(&render(&build(&d)), 0);
    // The camera sees a tiny patch around the origin (fov 5° from height 3).
    let exact = 0.6 * 50.0 * (0.2f64 / 4.0).powi(2);
    assert!(
        (mean - exact).abs() < 4.0 * se + 0.01 * exact,
        "{mean} ± {se} vs {exact}"
    );
}

#[test]
fn aovs_report_the_first_hit() {
    // A sphere seen from +z: its front point (0, 0, 1) faces the camera.
    let mut s = settings(9, 9, 4);
    s.integrator = IntegratorKind::Normals;
    let mut d = empty_scene(s, camera([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], 30.0));
    let white = add_material(&mut d, diffuse(0.5));
    d.shapes.push(sphere([0.0, 0.0, 0.0], 1.0, white, None));
    let centre = |d: &limn::scene::SceneDescription| {
        let img = render(&build(d)).develop();
        (img[4 * 9 + 4], img[0])
    };
    let (c, corner) = centre(&d);
    assert!(
        (c - glam::Vec3::new(0.5, 0.5, 1.0)).length() < 0.02,
        "normal {c:?}"
    );
    assert_eq!(corner, glam::Vec3::ZERO, "black where nothing is hit");
    d.render.integrator = IntegratorKind::Depth;
    let (c, _) = centre(&d);
    assert!((c.x - 4.0).abs() < 0.01, "depth {c:?}");

    // A checkerboard rectangle in the plane z = 0, seen head on around the
    // point (0.5, 0.25), where uv = ((x+1)/2, (y+1)/2) = (0.75, 0.625).
    let mut s = settings(9, 9, 4);
    s.integrator = IntegratorKind::Uv;
    let mut d = empty_scene(s, camera([0.5, 0.25, 5.0], [0.5, 0.25, 0.0], 1.0));
    let checker = MaterialDesc::Diffuse {
        reflectance: TextureDesc::Checkerboard {
            color0: DVec3::new(0.1, 0.2, 0.3),
            color1: DVec3::new(0.9, 0.8, 0.7),
            scale: glam::DVec2::new(2.0, 2.0),
            offset: glam::DVec2::ZERO,
        },
        one_sided: false,
    };
    let m = add_material(&mut d, checker);
    d.shapes.push(rectangle(DMat4::IDENTITY, m, None));
    let (c, _) = centre(&d);
    assert!(
        (c - glam::Vec3::new(0.75, 0.625, 0.0)).length() < 0.01,
        "uv {c:?}"
    );
    // floor(0.75·2) + floor(0.625·2) = 2 is even: color0 there.
    d.render.integrator = IntegratorKind::Albedo;
    let (c, _) = centre(&d);
    assert!(
        (c - glam::Vec3::new(0.1, 0.2, 0.3)).length() < 1e-5,
        "albedo {c:?}"
    );
    // And at (-0.5, 0.25): floor(0.5) + floor(1.25) = 1, odd: color1.
    d.camera = camera([-0.5, 0.25, 5.0], [-0.5, 0.25, 0.0], 1.0);
    let (c, _) = centre(&d);
    assert!(
        (c - glam::Vec3::new(0.9, 0.8, 0.7)).length() < 1e-5,
        "albedo {c:?}"
    );
    // Conductors and dielectrics report white.
    d.materials[0] = MaterialDesc::Dielectric {
        ior: 1.5,
        ext_ior: 1.0,
    };
    let (c, _) = centre(&d);
    assert_eq!(c, glam::Vec3::ONE);
}
