//! The same scene, seed and spp give the same pixels for any thread count.

mod common;
use common::*;
use glam::{DMat4, DVec3};
use limn::scene::description::{Distribution, FilterKind, MaterialDesc};

fn scene(filter: FilterKind) -> limn::world::Scene {
    let mut s = settings(40, 24, 4);
    s.filter = filter;
    let mut d = empty_scene(s, camera([0.0, 1.0, 4.0], [0.0, 0.5, 0.0], 50.0));
    let white = add_material(&mut d, diffuse(0.7));
    let glass = add_material(
        &mut d,
        MaterialDesc::Dielectric {
            ior: 1.5,
            ext_ior: 1.0,
        },
    );
    let metal = add_material(
        &mut d,
        MaterialDesc::Conductor {
            eta: DVec3::splat(0.2),
            k: DVec3::splat(3.0),
            alpha_u: 0.2,
            alpha_v: 0.2,
            distribution: Distribution::Ggx,
            specular_reflectance: DVec3::ONE,
            one_sided: false,
        },
    );
    d.shapes.push(rectangle(
        DMat4::from_scale(DVec3::splat(3.0)) * DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2),
        white,
        None,
    ));
    d.shapes.push(sphere([-0.6, 0.5, 0.0], 0.5, glass, None));
    d.shapes.push(sphere([0.6, 0.5, 0.0], 0.5, metal, None));
    // Anisotropic: shaded one vertex at a time, in the frame of ∂p/∂u.
    let brushed = add_material(
        &mut d,
        MaterialDesc::Conductor {
            eta: DVec3::splat(0.2),
            k: DVec3::splat(3.0),
            alpha_u: 0.05,
            alpha_v: 0.4,
            distribution: Distribution::Beckmann,
            specular_reflectance: DVec3::ONE,
            one_sided: false,
        },
    );
    d.shapes.push(sphere([0.0, 0.25, 0.9], 0.25, brushed, None));
    d.shapes
        .push(sphere([0.0, 2.5, 1.0], 0.3, white, Some(10.0)));
    d.environment = Some(DVec3::splat(0.1));
    build(&d)
}

fn render_with(threads: usize, filter: FilterKind) -> Vec<u64> {
    render_scene_with(threads, scene(filter))
}

fn render_scene_with(threads: usize, sc: limn::world::Scene) -> Vec<u64> {
    // The glass sphere and the sphere light make light tracing run too:
    // its sums are among the bits compared.
    assert!(sc.light_tracer.is_some());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    film_bits(&pool.install(|| render(&sc)))
}

#[test]
fn one_and_two_threads_give_identical_pixels() {
    for filter in [FilterKind::Box, FilterKind::Gaussian] {
        let a = render_with(1, filter);
        let b = render_with(2, filter);
        let c = render_with(3, filter);
        assert!(a.iter().any(|&x| x != 0));
        assert_eq!(a, b, "{filter:?}");
        assert_eq!(a, c, "{filter:?}");
    }
}

#[test]
fn every_sampler_gives_identical_pixels_for_any_thread_count() {
    use limn::settings::SamplerKind;
    for kind in [SamplerKind::Independent, SamplerKind::Multijitter] {
        let with = |threads| {
            let mut sc = scene(FilterKind::Box);
            sc.settings.sampler = kind;
            render_scene_with(threads, sc)
        };
        let a = with(1);
        assert_eq!(a, with(2), "{kind:?}");
        assert_eq!(a, with(3), "{kind:?}");
        assert_ne!(a, render_with(1, FilterKind::Box), "{kind:?} is not Sobol'");
    }
}

#[test]
fn another_seed_gives_other_pixels() {
    let a = render_with(2, FilterKind::Box);
    let mut s = scene(FilterKind::Box);
    s.settings.seed = 1;
    assert_ne!(a, film_bits(&render(&s)));
}

/// FNV-1a over what `Debug` writes, so that a large tree is compared
/// without holding its text.
struct DebugHash(u64);

impl std::fmt::Write for DebugHash {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        for b in s.bytes() {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
        Ok(())
    }
}

#[test]
fn the_bvh_is_the_same_for_any_thread_count() {
    use limn::accel::Bvh;
    use limn::geometry::primitive::Primitive;
    use limn::tuning::BvhPreset;
    use std::fmt::Write;
    // Enough triangles for every parallel stage of the build (obvhs
    // parallelizes its PLOC search from 500 000 primitives on).
    let mut state = 11u64;
    let mut next = || {
        state = limn::sampling::sampler::mix64(state.wrapping_add(0x9E37_79B9_7F4A_7C15));
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let prims: Vec<Primitive> = (0..600_000u32)
        .map(|i| {
            let c = glam::Vec3::new(next(), next(), next()) * 10.0;
            let p = [0, 1, 2].map(|_| c + glam::Vec3::new(next(), next(), next()) * 0.05);
            Primitive::Triangle {
                p,
                mesh: 0,
                face: i,
            }
        })
        .collect();
    // Both presets a scene is given (`limn::accel::bvh::preset_for`).
    for preset in [BvhPreset::Medium, BvhPreset::VeryFast] {
        let tree = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let bvh = pool.install(|| Bvh::build_with(prims.clone(), preset));
            let mut h = DebugHash(0xcbf2_9ce4_8422_2325);
            write!(h, "{:?}", bvh.nodes()).unwrap();
            (h.0, bvh.stats().nodes)
        };
        let one = tree(1);
        assert_eq!(tree(2), one, "{preset:?}");
        assert_eq!(tree(3), one, "{preset:?}");
    }
}
