//! Environment maps (src/light/envmap.rs): Mitsuba 3's latitude-longitude
//! layout, bilinear radiance, a density that integrates to one and is the
//! one samples are drawn with, rotation, and renders that converge to the
//! right image.

mod common;

use glam::{DMat3, DVec3, Mat3, Vec2, Vec3};
use limn::light::envmap::{direction_to_uv, uv_to_direction};
use limn::light::EnvironmentMap;
use limn::sampling::sampler::Sampler;
use limn::scene::description::SamplerKind;
use limn::scene::description::{EnvironmentMapDesc, MaterialDesc};
use std::f64::consts::PI;

/// Uniform numbers from the project's own sampler, seeded.
struct Draws(Sampler);
impl Draws {
    fn new(seed: u64) -> Self {
        Draws(Sampler::of_kind(SamplerKind::Independent, seed, 0, 0, 0))
    }
    fn next(&mut self) -> f32 {
        self.0.next_1d()
    }
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol * (1.0 + b.abs().max_element())
}

/// A `w` × `h` map of random texels, with a few much brighter ones.
fn random_map(w: usize, h: usize, seed: u64, to_world: Mat3) -> (EnvironmentMap, Vec<Vec3>) {
    let mut rng = Draws::new(seed);
    let texels: Vec<Vec3> = (0..w * h)
        .map(|k| {
            let t = Vec3::new(rng.next(), rng.next(), rng.next());
            if k % 7 == 3 {
                t * 50.0
            } else {
                t
            }
        })
        .collect();
    let map = EnvironmentMap::new(w, h, texels.clone(), 1.5, to_world).expect("emits");
    (map, texels)
}

#[test]
fn directions_follow_mitsubas_layout() {
    // u = 0 looks toward −z, u = ¼ toward +x, v = 0 is +y, v = 1 is −y.
    let cases = [
        (Vec2::new(0.0, 0.5), Vec3::new(0.0, 0.0, -1.0)),
        (Vec2::new(0.25, 0.5), Vec3::X),
        (Vec2::new(0.5, 0.5), Vec3::Z),
        (Vec2::new(0.75, 0.5), -Vec3::X),
        (Vec2::new(0.3, 0.0), Vec3::Y),
        (Vec2::new(0.3, 1.0), -Vec3::Y),
    ];
    for (uv, d) in cases {
        assert!(
            close(uv_to_direction(uv), d, 1e-6),
            "{uv} -> {}",
            uv_to_direction(uv)
        );
    }
    let mut rng = Draws::new(3);
    for _ in 0..1000 {
        let uv = Vec2::new(rng.next(), 0.01 + 0.98 * rng.next());
        let back = direction_to_uv(uv_to_direction(uv));
        let du = (back.x - uv.x).abs();
        assert!(
            du.min(1.0 - du) < 1e-5 && (back.y - uv.y).abs() < 1e-5,
            "{uv} -> {back}"
        );
    }
}

#[test]
fn radiance_is_bilinear_between_texel_centres_and_wraps_around() {
    let (w, h) = (8, 5);
    let (map, t) = random_map(w, h, 11, Mat3::IDENTITY);
    let texel = |i: usize, j: usize| t[j * w + i] * 1.5;
    let at = |u: f32, v: f32| map.radiance(uv_to_direction(Vec2::new(u, v)));
    // Column centres at (i + ½)/W; rows on the poles and between.
    for j in 1..h - 1 {
        for i in 0..w {
            let (u, v) = ((i as f32 + 0.5) / w as f32, j as f32 / (h - 1) as f32);
            assert!(close(at(u, v), texel(i, j), 1e-4), "texel ({i}, {j})");
            // Halfway to the next column, and to the next row.
            let next = (i + 1) % w;
            let mid = (texel(i, j) + texel(next, j)) * 0.5;
            assert!(
                close(at(u + 0.5 / w as f32, v), mid, 1e-4),
                "between columns {i}, {next}"
            );
            let down = (texel(i, j) + texel(i, j + 1)) * 0.5;
            assert!(
                close(at(u, v + 0.5 / (h - 1) as f32), down, 1e-4),
                "between rows"
            );
        }
    }
    // The seam: u = 0 lies halfway between the last column and the first.
    let seam = (texel(w - 1, 2) + texel(0, 2)) * 0.5;
    assert!(close(at(0.0, 0.5), seam, 1e-4));
    assert!(close(at(0.999_99, 0.5), seam, 1e-3));
}

#[test]
fn a_single_row_map_is_constant_from_pole_to_pole() {
    let texels = vec![Vec3::new(1.0, 2.0, 3.0), Vec3::new(3.0, 2.0, 1.0)];
    let map = EnvironmentMap::new(2, 1, texels, 1.0, Mat3::IDENTITY).unwrap();
    // (At the poles themselves the azimuth, and so the column, is
    // undefined.)
    for v in [0.01, 0.3, 0.7, 0.99] {
        let l = map.radiance(uv_to_direction(Vec2::new(0.25, v)));
        assert!(close(l, Vec3::new(1.0, 2.0, 3.0), 1e-5), "v {v}: {l}");
    }
}

/// ∫ L dω over the sphere by the midpoint rule on a fine (θ, φ) grid.
fn integral(map: &EnvironmentMap, n: usize) -> DVec3 {
    let mut sum = DVec3::ZERO;
    for j in 0..n {
        let theta = PI * (j as f64 + 0.5) / n as f64;
        for i in 0..2 * n {
            let phi = PI * (i as f64 + 0.5) / n as f64;
            let uv = Vec2::new((phi / (2.0 * PI)) as f32, (theta / PI) as f32);
            sum += map.radiance(uv_to_direction(uv)).as_dvec3() * theta.sin();
        }
    }
    sum * (PI / n as f64) * (PI / n as f64)
}

#[test]
fn the_density_integrates_to_one_and_is_the_one_samples_are_drawn_with() {
    let (map, _) = random_map(16, 9, 5, Mat3::IDENTITY);
    // ∫ pdf dω by uniform directions: the mean of 4π·pdf is 1.
    let mut rng = Draws::new(17);
    let n = 400_000;
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let z = 1.0 - 2.0 * rng.next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * std::f32::consts::PI * rng.next();
        let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
        let x = 4.0 * PI * map.pdf(d) as f64;
        s += x;
        s2 += x * x;
    }
    let mean = s / n as f64;
    let se = ((s2 / n as f64 - mean * mean) / n as f64).sqrt();
    assert!((mean - 1.0).abs() < 4.0 * se, "∫ pdf = {mean} ± {se}");

    // Each sample's density is `pdf` of its direction, and its radiance
    // the map's there; the estimate L / pdf converges to the integral.
    let want = integral(&map, 1024);
    let (mut sum, mut sum_sq) = (DVec3::ZERO, DVec3::ZERO);
    let m = 200_000;
    for _ in 0..m {
        let (wi, l, pdf) = map
            .sample(Vec2::new(rng.next(), rng.next()))
            .expect("a sample");
        assert!((wi.length() - 1.0).abs() < 1e-5);
        assert!(
            (pdf / map.pdf(wi) - 1.0).abs() < 1e-3,
            "pdf {pdf} vs {}",
            map.pdf(wi)
        );
        if wi.y.abs() < 0.999 {
            assert!(
                close(l, map.radiance(wi), 1e-4),
                "{wi}: {l} vs {}",
                map.radiance(wi)
            );
        }
        let x = (l / pdf).as_dvec3();
        sum += x;
        sum_sq += x * x;
    }
    let mean = sum / m as f64;
    let se = ((sum_sq / m as f64 - mean * mean) / m as f64).map(f64::sqrt);
    for c in 0..3 {
        assert!(
            (mean[c] - want[c]).abs() < 4.0 * se[c] + 1e-3 * want[c],
            "channel {c}: {} ± {} vs {}",
            mean[c],
            se[c],
            want[c]
        );
    }
    // And it has far less variance than uniform directions would (the
    // bright texels dominate the integral).
    let var_is = ((sum_sq / m as f64 - mean * mean) * m as f64).y / m as f64;
    let (mut u, mut u2) = (0.0f64, 0.0f64);
    for _ in 0..m {
        let z = 1.0 - 2.0 * rng.next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * std::f32::consts::PI * rng.next();
        let x = map.radiance(Vec3::new(r * phi.cos(), r * phi.sin(), z)).y as f64 * 4.0 * PI;
        u += x;
        u2 += x * x;
    }
    let var_uniform = u2 / m as f64 - (u / m as f64).powi(2);
    assert!(
        var_is < 0.5 * var_uniform,
        "importance {var_is}, uniform {var_uniform}"
    );
}

#[test]
fn a_turned_map_turns_its_radiance_and_density() {
    let r = Mat3::from_axis_angle(Vec3::new(0.3, 1.0, -0.2).normalize(), 1.1);
    let (plain, _) = random_map(12, 7, 23, Mat3::IDENTITY);
    let (turned, _) = random_map(12, 7, 23, r);
    let mut rng = Draws::new(29);
    for _ in 0..2000 {
        // Away from the poles, where a rounding of d moves the azimuth.
        let d = uv_to_direction(Vec2::new(rng.next(), 0.02 + 0.96 * rng.next()));
        assert!(close(turned.radiance(r * d), plain.radiance(d), 1e-3));
        let (a, b) = (turned.pdf(r * d), plain.pdf(d));
        assert!((a - b).abs() <= 1e-3 * b.max(1e-3), "pdf {a} vs {b}");
    }
}

#[test]
fn a_black_map_is_no_light() {
    assert!(EnvironmentMap::new(4, 2, vec![Vec3::ZERO; 8], 1.0, Mat3::IDENTITY).is_none());
}

/// An EXR of `w` × `h` pixels from `f(x, y)`, in a scratch folder.
fn write_exr(
    name: &str,
    w: usize,
    h: usize,
    f: impl Fn(usize, usize) -> [f32; 3] + Sync,
) -> std::path::PathBuf {
    let path = common::scratch(name).join("map.exr");
    exr::prelude::write_rgb_file(&path, w, h, |x, y| {
        let c = f(x, y);
        (c[0], c[1], c[2])
    })
    .expect("writes the EXR");
    path
}

/// A white-furnace scene: a sphere of `material` in an environment map of
/// the one colour 1, and its pixels' mean over all samples with its error.
fn furnace_mean(material: MaterialDesc, map: &std::path::Path) -> (f64, f64) {
    let mut s = common::settings(16, 16, 64);
    s.max_depth = -1;
    let mut d = common::empty_scene(s, common::camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 40.0));
    let m = common::add_material(&mut d, material);
    d.shapes.push(common::sphere([0.0, 0.0, 0.0], 1.0, m, None));
    d.environment_map = Some(EnvironmentMapDesc {
        file: map.to_path_buf(),
        place: Default::default(),
        scale: 1.0,
        to_world: DMat3::from_rotation_y(0.7),
    });
    common::film_mean_and_se(&common::render(&common::build(&d)), 1)
}

#[test]
fn a_white_sphere_vanishes_in_a_uniform_map_and_a_grey_one_does_not() {
    // Emitter samples of the map and BSDF samples meeting it must weigh
    // together to exactly the map's radiance.
    let map = write_exr("furnace", 32, 16, |_, _| [1.0, 1.0, 1.0]);
    let (mean, se) = furnace_mean(common::diffuse(1.0), &map);
    assert!(
        (mean - 1.0).abs() < 4.0 * se.max(1e-4),
        "white: {mean} ± {se}"
    );
    let (mean, se) = furnace_mean(common::diffuse(0.97), &map);
    assert!(mean < 1.0 - 4.0 * se, "grey 0.97: {mean} ± {se}");
}

#[test]
fn the_light_choice_changes_the_noise_of_a_mapped_scene_not_its_image() {
    // A map bright in its upper half, and a point light. Choosing among
    // the lights uniformly or by their irradiance gives each a different
    // share of the emitter samples and so different MIS weights; a wrong
    // density of the map's samples would weigh the two differently, and
    // the images would part by more than their noise.
    let map = write_exr("halves", 32, 16, |x, y| {
        if y < 8 {
            [3.0, 2.0, 1.0 + x as f32 * 0.05]
        } else {
            [0.1, 0.1, 0.1]
        }
    });
    let render = |selection| {
        let mut s = common::settings(24, 24, 256);
        s.light_selection = selection;
        let mut d = common::empty_scene(s, common::camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 40.0));
        let m = common::add_material(&mut d, common::diffuse(0.7));
        d.shapes.push(common::sphere([0.0, 0.0, 0.0], 1.0, m, None));
        d.point_lights
            .push(limn::scene::description::PointLightDesc {
                position: DVec3::new(2.0, 2.0, 2.0),
                intensity: DVec3::splat(2.0),
            });
        d.environment_map = Some(EnvironmentMapDesc {
            file: map.clone(),
            place: Default::default(),
            scale: 1.0,
            to_world: DMat3::IDENTITY,
        });
        common::render(&common::build(&d))
    };
    use limn::scene::description::LightSelection;
    let (a, b) = (
        render(LightSelection::Uniform),
        render(LightSelection::Spatial),
    );
    let mut chi2 = 0.0;
    for i in 0..a.pixels.len() {
        let (ma, sa) = common::pixel_mean_and_se(&a, i);
        let (mb, sb) = common::pixel_mean_and_se(&b, i);
        let var = sa * sa + sb * sb;
        chi2 += ((ma - mb) * (ma - mb) / var.max(DVec3::splat(1e-12))).y;
    }
    let n = a.pixels.len() as f64;
    assert!(
        chi2 < n + 5.0 * (2.0 * n).sqrt(),
        "χ² {chi2} over {n} pixels"
    );
}

#[test]
fn a_radiance_hdr_image_reads_as_linear_values_and_a_png_as_srgb() {
    // HDR values above 1 stay as they are (no sRGB decoding); an 8-bit
    // PNG's are decoded from sRGB.
    let dir = common::scratch("hdr-linear");
    let values = [0.25f32, 2.5, 40.0, 0.5, 1.0, 7.0];
    let pixels: Vec<image::Rgb<f32>> = values
        .chunks(3)
        .map(|c| image::Rgb([c[0], c[1], c[2]]))
        .collect();
    let hdr = dir.join("map.hdr");
    image::codecs::hdr::HdrEncoder::new(std::fs::File::create(&hdr).unwrap())
        .encode(&pixels, 2, 1)
        .unwrap();
    let img = limn::io::image::load_image_texture(&hdr, &Default::default()).unwrap();
    for (t, c) in img.texels.iter().zip(values.chunks(3)) {
        // RGBE keeps 8 bits of mantissa per channel.
        let want = Vec3::new(c[0], c[1], c[2]);
        assert!(close(*t, want, 1e-2), "{t} vs {want}");
    }
    let png = dir.join("map.png");
    image::RgbImage::from_pixel(1, 1, image::Rgb([128, 128, 128]))
        .save(&png)
        .unwrap();
    let img = limn::io::image::load_image_texture(&png, &Default::default()).unwrap();
    let want = limn::io::image::srgb_to_linear(128.0 / 255.0);
    assert!((img.texels[0].x - want).abs() < 1e-6, "{}", img.texels[0]);
}
