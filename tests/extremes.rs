//! Whole renders at the numerical extremes: scenes moved far away and
//! scaled render like the original; unit spheres on a ground sphere of
//! radius 1e6 look like unit spheres on a flat floor; surfaces lit at
//! grazing angles show no acne at any scale; emission from 1e-30 to 1e30
//! renders finitely.

mod common;
use common::*;
use glam::{DMat4, DVec3, Vec2};
use limn::render::film::Film;
use limn::scene::description::*;
use limn::scene::load_scene;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The same scene with every length multiplied by `s` and then moved by
/// `t`; point intensities scale by s² so that the image is unchanged.
fn transformed(d: &SceneDescription, s: f64, t: DVec3) -> SceneDescription {
    let m = DMat4::from_translation(t) * DMat4::from_scale(DVec3::splat(s));
    let mut d = d.clone();
    d.camera.eye = m.transform_point3(d.camera.eye);
    d.camera.look_at = m.transform_point3(d.camera.look_at);
    for shape in &mut d.shapes {
        match &mut shape.geometry {
            GeometryDesc::Sphere { center, radius } => {
                *center = m.transform_point3(*center);
                *radius *= s;
            }
            GeometryDesc::Rectangle { transform } | GeometryDesc::Disk { transform } => {
                *transform = m * *transform
            }
            GeometryDesc::Mesh { transform, .. } => *transform = m * *transform,
        }
    }
    for l in &mut d.point_lights {
        l.position = m.transform_point3(l.position);
        l.intensity *= s * s;
    }
    d
}

fn image(film: &Film) -> limn::compare::RgbImage {
    limn::compare::RgbImage {
        width: film.width,
        height: film.height,
        pixels: film.develop(),
    }
}

/// χ² over 8×8-pixel block means of two independent renders, each block's
/// variance from the films' per-pixel moments; and the number of terms.
fn chi2_between(a: &Film, b: &Film) -> (f64, usize) {
    const BLOCK: usize = 8;
    let (w, h) = (a.width as usize, a.height as usize);
    let (mut chi2, mut terms) = (0.0, 0);
    for by in 0..h / BLOCK {
        for bx in 0..w / BLOCK {
            for c in 0..3 {
                let (mut ma, mut mb, mut var) = (0.0, 0.0, 0.0);
                for y in by * BLOCK..(by + 1) * BLOCK {
                    for x in bx * BLOCK..(bx + 1) * BLOCK {
                        let i = y * w + x;
                        let (m1, s1) = pixel_mean_and_se(a, i);
                        let (m2, s2) = pixel_mean_and_se(b, i);
                        ma += m1[c];
                        mb += m2[c];
                        var += s1[c] * s1[c] + s2[c] * s2[c];
                    }
                }
                if var > 0.0 {
                    chi2 += (ma - mb).powi(2) / var;
                    terms += 1;
                }
            }
        }
    }
    (chi2, terms)
}

fn chi2_limit(k: usize) -> f64 {
    k as f64 + 5.0 * (2.0 * k as f64).sqrt()
}

fn render_counted(d: &SceneDescription) -> (Film, u64) {
    let scene = build(d);
    let (film, stats) = limn::render::render(&scene, 0..scene.settings.spp, &|_, _, _| {});
    (film, stats.dropped_samples)
}

#[test]
fn moved_and_scaled_cornell_boxes_render_like_the_original() {
    renders_like_the_original_moved_and_scaled("scenes/cornell-box.toml", 64, 64);
}

/// Disks (an elliptical light, a mirrored one, a textured floor) far off
/// and at every scale.
#[test]
fn moved_and_scaled_disks_render_like_the_original() {
    renders_like_the_original_moved_and_scaled("tests/scenes/disk.toml", 96, 54);
}

fn renders_like_the_original_moved_and_scaled(file: &str, width: u32, height: u32) {
    let mut d = load_scene(&root().join(file)).unwrap();
    d.render.width = width;
    d.render.height = height;
    d.render.spp = 16;
    let (base, dropped) = render_counted(&d);
    assert_eq!(dropped, 0);
    for (s, t) in [
        (1e3, DVec3::new(1e5, -1e5, 1e5)),
        (1e-4, DVec3::ZERO),
        (1e-4, DVec3::new(3.0, 0.0, -2.0)),
    ] {
        let (film, dropped) = render_counted(&transformed(&d, s, t));
        assert_eq!(dropped, 0, "×{s} +{t}: samples dropped");
        // The same seeds: the same paths, up to rounding. Compare the
        // images directly, and (independently of seeds) by χ² with
        // another seed.
        let m = limn::compare::compare(&image(&film), &image(&base)).unwrap();
        assert!(
            m.mean_bias.abs() < 2e-3 && m.worst_block_bias < 1e-2 && m.relmse < 1e-3,
            "×{s} +{t}: {m:?}"
        );
        let mut other = transformed(&d, s, t);
        other.render.seed = 99;
        let (film, _) = render_counted(&other);
        let (chi2, k) = chi2_between(&film, &base);
        assert!(chi2 < chi2_limit(k), "×{s} +{t}: χ² {chi2:.0} over {k}");
    }
}

/// Unit spheres resting on the ground, lit by a sphere light and a sky,
/// seen from above so that no horizon is in view.
fn spheres_on_ground(ground: ShapeDesc) -> SceneDescription {
    let mut d = empty_scene(
        settings(64, 64, 64),
        camera([0.0, 6.0, 5.0], [0.0, 0.5, 0.0], 50.0),
    );
    let m = add_material(&mut d, diffuse(0.7));
    let mut ground = ground;
    ground.material = m;
    d.shapes.push(ground);
    d.shapes.push(sphere([0.0, 1.0, 0.0], 1.0, m, None));
    d.shapes.push(sphere([2.0, 0.5, 1.0], 0.5, m, None));
    d.shapes.push(sphere([-1.8, 0.25, 1.2], 0.25, m, None));
    // Behind the spheres, so that their shadows fall toward the camera.
    d.shapes
        .push(sphere([-4.0, 12.0, -8.0], 2.0, m, Some(15.0)));
    d.environment = Some(DVec3::splat(0.3));
    d
}

#[test]
fn unit_spheres_on_a_ground_sphere_of_radius_1e6_look_like_on_a_floor() {
    let r = 1e6;
    let sphere_ground = sphere([0.0, -r, 0.0], r, 0, None);
    let floor = rectangle(
        DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2) * DMat4::from_scale(DVec3::splat(1e3)),
        0,
        None,
    );
    let a = spheres_on_ground(sphere_ground);
    let mut b = spheres_on_ground(floor);
    b.render.seed = 5;
    let (fa, da) = render_counted(&a);
    let (fb, db) = render_counted(&b);
    assert_eq!((da, db), (0, 0));
    let (chi2, k) = chi2_between(&fa, &fb);
    eprintln!(
        "ground sphere vs floor: χ² = {chi2:.0} over {k} (limit {:.0})",
        chi2_limit(k)
    );
    assert!(chi2 < chi2_limit(k), "χ² {chi2:.0} over {k}");
    // The big sphere's shadow is there, right up to the contact: the floor
    // in it is much darker than the open floor.
    let scene = build(&a);
    let pixels = fa.develop();
    let lum_at = |target: DVec3| {
        // The pixel whose centre ray meets the ground nearest `target`.
        let mut best = (f64::INFINITY, 0.0);
        for y in 0..scene.settings.height {
            for x in 0..scene.settings.width {
                let ray = scene
                    .camera
                    .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
                if let Some(si) = scene.intersect(&ray) {
                    let p = si.p.as_dvec3() / scene.frame.scale + scene.frame.center;
                    let dist = (p - target).length();
                    if si.shape == 0 && dist < best.0 {
                        let c = pixels[(y * scene.settings.width + x) as usize];
                        best = (dist, ((c.x + c.y + c.z) / 3.0) as f64);
                    }
                }
            }
        }
        assert!(best.0 < 0.2, "no pixel sees {target}");
        best.1
    };
    let contact = lum_at(DVec3::new(0.36, 0.0, 0.73));
    let open = lum_at(DVec3::new(-2.0, 0.0, 2.5));
    assert!(
        contact < 0.7 * open,
        "no contact shadow: {contact} vs {open}"
    );
}

/// A point light nearly in the plane of a tessellated, tilted square: the
/// direct light on it is I cos θ / d², which every pixel must show (acne
/// would make pixels black or speckled). Returns the worst ratio of a
/// pixel's value to the analytic one, over the pixels that see the square.
fn grazing_worst_ratio(scale: f64, elevation_deg: f64) -> (f64, f64) {
    let mut d = empty_scene(
        settings(48, 48, 4),
        camera([0.0, 3.0, 3.0], [0.0, 0.0, 0.0], 40.0),
    );
    d.render.max_depth = 2;
    let m = add_material(&mut d, diffuse(0.5));
    // The square [-1,1]² in the xz-plane, 24×24 quads, tilted about an
    // oblique axis so that no coordinate is exact.
    let tilt = DMat4::from_axis_angle(DVec3::new(1.0, 0.3, 0.2).normalize(), 0.35);
    let n = 24;
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let p = DVec3::new(
                -1.0 + 2.0 * i as f64 / n as f64,
                0.0,
                -1.0 + 2.0 * j as f64 / n as f64,
            );
            positions.push(tilt.transform_point3(p));
        }
    }
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let (b, c, e) = (a + 1, a + n + 1, a + n + 2);
            tris.push([a, c, e]);
            tris.push([a, e, b]);
        }
    }
    d.shapes.push(inline_mesh(positions, tris, None, m));
    let normal = tilt.transform_vector3(DVec3::Y);
    let in_plane = tilt.transform_vector3(DVec3::new(-1.0, 0.0, -0.4).normalize());
    let e = elevation_deg.to_radians();
    let light = in_plane * (8.0 * e.cos()) + normal * (8.0 * e.sin());
    d.point_lights.push(PointLightDesc {
        position: light,
        intensity: DVec3::splat(40.0),
    });
    let plane_point = DVec3::ZERO;
    let d = transformed(&d, scale, DVec3::ZERO);
    let (film, dropped) = render_counted(&d);
    assert_eq!(dropped, 0);
    // Analytic: intersect each pixel's centre ray with the plane (in the
    // unscaled scene), E = I cos / d², radiance ρ/π E.
    let scene = build(&d);
    let pixels = film.develop();
    let (mut worst_low, mut worst_high) = (f64::INFINITY, 0.0f64);
    for y in 0..48u32 {
        for x in 0..48u32 {
            let ray = scene
                .camera
                .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let o = (ray.origin.as_dvec3() / scene.frame.scale + scene.frame.center) / scale;
            let dir = ray.direction.as_dvec3();
            let t = (plane_point - o).dot(normal) / dir.dot(normal);
            let p = o + dir * t;
            let local = tilt.inverse().transform_point3(p);
            // Only pixels well inside the square (away from its edges).
            if !(t > 0.0 && local.x.abs() < 0.9 && local.z.abs() < 0.9) {
                continue;
            }
            let to_light = light - p;
            let cos = to_light.normalize().dot(normal);
            let want = 0.5 / std::f64::consts::PI * 40.0 * cos / to_light.length_squared();
            let got = pixels[(y * 48 + x) as usize].x as f64;
            let ratio = got / want;
            worst_low = worst_low.min(ratio);
            worst_high = worst_high.max(ratio);
        }
    }
    (worst_low, worst_high)
}

#[test]
fn grazing_light_shows_no_acne_at_any_scale() {
    for scale in [1e-4, 1.0, 1e4] {
        for elevation in [0.5, 2.0] {
            let (low, high) = grazing_worst_ratio(scale, elevation);
            // The pixel footprint averages a slowly varying irradiance:
            // a few percent; acne would be ratios near 0.
            assert!(
                low > 0.9 && high < 1.1,
                "×{scale}, light {elevation}° above the plane: pixel/analytic in [{low:.3}, {high:.3}]"
            );
        }
    }
}

#[test]
fn emission_from_1e_minus_30_to_1e30_renders_finitely() {
    let mut d = load_scene(&root().join("scenes/cornell-box.toml")).unwrap();
    d.render.width = 32;
    d.render.height = 32;
    d.render.spp = 8;
    d.environment = Some(DVec3::splat(0.1));
    d.point_lights.push(PointLightDesc {
        position: DVec3::new(0.3, 1.5, 0.2),
        intensity: DVec3::splat(0.5),
    });
    let (base, _) = render_counted(&d);
    let base = base.develop();
    for k in [1e-30, 1e-20, 1e-10, 1e10, 1e20, 1e30] {
        let mut dk = d.clone();
        for s in &mut dk.shapes {
            if let Some(e) = &mut s.emission {
                *e *= k;
            }
        }
        dk.environment = dk.environment.map(|e| e * k);
        for l in &mut dk.point_lights {
            l.intensity *= k;
        }
        let (film, dropped) = render_counted(&dk);
        assert_eq!(dropped, 0, "emission ×{k:e}: samples dropped");
        let px = film.develop();
        assert!(
            px.iter().all(|p| p.is_finite()),
            "emission ×{k:e}: non-finite pixels"
        );
        // Linear in the emission: the same image, scaled.
        let (sum_k, sum_1): (f64, f64) = px
            .iter()
            .zip(&base)
            .map(|(a, b)| ((a.x + a.y + a.z) as f64, (b.x + b.y + b.z) as f64))
            .fold((0.0, 0.0), |(x, y), (a, b)| (x + a, y + b));
        let ratio = sum_k / (sum_1 * k);
        assert!(
            (ratio - 1.0).abs() < 1e-3,
            "emission ×{k:e}: image scaled by {ratio} × k"
        );
    }
}

#[test]
fn a_telephoto_view_from_1e7_scene_sizes_away_is_sharp() {
    // The Cornell box seen along the same axis from 1e3 and from 1e7 times
    // its viewing distance, the field of view narrowed to frame it alike:
    // both are nearly orthographic views and must agree. (An f32 eye at
    // 1e7 would put camera rays' origins 0.6 box sizes apart.) Compared on
    // the path-traced image's relMSE and on the normals AOV, which shows
    // the geometry each camera ray meets without path noise: there a camera
    // moved by 1% of the box gives a relMSE of 5e-3, the two views 5–7e-4.
    // (No per-block check on the path-traced pair: at 8 spp a single path
    // that grazes an edge differently in the two views walks off on other
    // random numbers and can move a 12×12-pixel block by up to 19%, over
    // seeds and either sampler, so such a check measured luck.)
    let mut d = load_scene(&root().join("scenes/cornell-box.toml")).unwrap();
    d.render.width = 48;
    d.render.height = 48;
    d.render.spp = 8;
    let from = |k: f64| {
        let mut v = d.clone();
        v.camera.eye = v.camera.look_at + (d.camera.eye - d.camera.look_at) * k;
        let t = (d.camera.fov.to_radians() / 2.0).tan() / k;
        v.camera.fov = 2.0 * t.atan().to_degrees();
        v
    };
    let (near, d1) = render_counted(&from(1e3));
    let (far, d2) = render_counted(&from(1e7));
    assert_eq!((d1, d2), (0, 0));
    let m = limn::compare::compare(&image(&far), &image(&near)).unwrap();
    assert!(m.relmse < 1e-3, "path traced: {m:?}");
    let normals = |k: f64| {
        let mut v = from(k);
        v.render.integrator = IntegratorKind::Normals;
        render_counted(&v).0
    };
    let m = limn::compare::compare(&image(&normals(1e7)), &image(&normals(1e3))).unwrap();
    assert!(m.relmse < 1e-3, "normals: {m:?}");
    // Beyond what f64 can place precisely: refused, naming the key.
    let e = limn::build::build_scene(&from(1e13))
        .err()
        .expect("refused");
    assert_eq!(e.exit_code(), 2);
    assert_eq!(e.place.key.as_deref(), Some("camera.eye"), "{e}");
}
