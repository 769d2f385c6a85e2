//! The wavefront (the render loop's path tracer: a batch of paths bounce by
//! bounce) gives every path the radiance, to the bit, and the ray counts
//! that the path-at-a-time `li` gives it: same steps, same random numbers,
//! same order of additions; and the render loop with it gives the film the
//! path-at-a-time loop gives.

use glam::{Vec2, Vec3};
use limn::geometry::{Frame, Ray, SurfaceInteraction};
use limn::integrator::bsdf_lanes::{
    BsdfLanes, ConductorLane, DiffuseLane, LaneBsdf, LaneKernel, LANES,
};
use limn::integrator::path::{li, PathState, Shading};
use limn::integrator::wavefront::Wavefront;
use limn::integrator::RayCounts;
use limn::light::{Emitter, LightPoint, LightSample, TrianglePick, NO_PRIMITIVE};
use limn::material::Bsdf;
use limn::render::{camera_samples, render_request, Crop, PathEngine, RenderRequest};
use limn::sampling::sampler::Sampler;
use limn::scene::SceneDescription;
use limn::world::Scene;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Every camera sample (6 a pixel) of `scene` at 48×36, through `li` one
/// at a time and through one wavefront for each way of finishing its
/// diffuse and rough conductor vertices: radiance bits and ray counts.
/// Returns the samples with light and the vertices the diffuse and the
/// conductor lanes finished.
fn both_ways(name: &str, mut desc: SceneDescription) -> (usize, (u64, u64)) {
    desc.render.width = 48;
    desc.render.height = 36;
    let scene = limn::build::build_scene(&desc).unwrap_or_else(|e| panic!("{e}"));
    let mut one_by_one = Vec::new();
    let mut counts_li = RayCounts::default();
    let mut starts = Vec::new();
    camera_samples(&scene, (0, 0, 48, 36), 0..6, |_, _, ray, rd, sampler| {
        starts.push(PathState::new(ray, rd, sampler.clone()));
        let mut sampler = sampler;
        counts_li.camera += 1;
        one_by_one.push(li(&scene, ray, rd, &mut sampler, &mut counts_li));
    });
    let (mut nonzero, mut shaded) = (0, (0, 0));
    for kernel in [LaneKernel::Off, LaneKernel::Generic, LaneKernel::Avx2] {
        let mut wf = Wavefront::default();
        wf.set_lane_kernel(kernel);
        wf.paths = starts.clone();
        let mut counts_wf = RayCounts {
            camera: wf.paths.len() as u64,
            ..RayCounts::default()
        };
        wf.run(&scene, &mut counts_wf);
        assert_eq!(counts_wf, counts_li, "{name}, {kernel:?}: ray counts");
        nonzero = 0;
        for (k, (a, b)) in wf.paths.iter().zip(&one_by_one).enumerate() {
            let (a, b) = (a.result.to_array(), b.to_array());
            assert_eq!(
                a.map(f32::to_bits),
                b.map(f32::to_bits),
                "{name}, {kernel:?}: sample {k}: {a:?} against {b:?}"
            );
            nonzero += (a != [0.0; 3]) as usize;
        }
        if kernel == LaneKernel::Off {
            assert_eq!(wf.lane_counts(), (0, 0));
        } else {
            shaded = wf.lane_counts();
        }
    }
    (nonzero, shaded)
}

#[test]
fn the_wavefront_gives_each_path_the_radiance_li_gives_it() {
    let root = root();
    let mut scenes = Vec::new();
    for dir in ["scenes", "tests/scenes"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                scenes.push(p);
            }
        }
    }
    scenes.sort();
    // Every scene the repository renders: diffuse, conductors, glass,
    // textures filtered over ray differentials, spheres, meshes, point and
    // environment lights, one-sided emitters.
    assert!(scenes.len() >= 20, "{scenes:?}");
    let (mut with_lanes, mut with_conductor_lanes) = (0, 0);
    for p in &scenes {
        let (nonzero, shaded) = both_ways(&p.display().to_string(), load(p));
        // Not a vacuous comparison of black images.
        assert!(
            nonzero > 100,
            "{}: {nonzero} samples with light",
            p.display()
        );
        with_lanes += (shaded.0 > 1000) as usize;
        with_conductor_lanes += (shaded.1 > 500) as usize;
    }
    // Most scenes have diffuse surfaces: the lanes were compared there.
    assert!(
        with_lanes >= 15,
        "{with_lanes} scenes used the diffuse lanes"
    );
    // Rough conductors: mesh-knot, subdivision and materials (700–2 900
    // vertices each at this size).
    assert!(
        with_conductor_lanes >= 3,
        "{with_conductor_lanes} scenes used the conductor lanes"
    );
}

/// A small deterministic generator for the inputs below.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - Vec3::ONE;
            if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }

    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[((self.next() * xs.len() as f32) as usize).min(xs.len() - 1)]
    }
}

/// Debug text of a path's whole state, bit-faithful for every float but
/// NaN payloads (shortest round-trip digits, -0 kept).
fn state(p: &PathState) -> String {
    format!("{p:?}")
}

/// The lanes against `finish_vertex` on made-up vertices with BSDFs from
/// `make` (of kind `B`), the edge cases of every early return in the scalar
/// code included: the disk's centre (u = ½, ½), a grazing view (wo.z = 0),
/// normals with z = ±0 and −1, lights behind the surface, delta (point)
/// lights, environment samples, infinite and tiny densities, black
/// throughput, Russian roulette on and off with u at its threshold. Every
/// lane's shadow test, its ending and the path state after must be the
/// scalar path's, bit for bit. Returns how many lanes had a shadow test,
/// ended, went on.
fn lanes_against_finish_vertex<B: LaneBsdf>(
    seed: u64,
    make: fn(&mut Lcg) -> Bsdf<'static>,
) -> (usize, usize, usize) {
    let scene = limn::build::build_scene(&load(&root().join("scenes/cornell-box.toml"))).unwrap();
    let mut g = Lcg(seed);
    let (mut shadows_seen, mut ended, mut went_on) = (0, 0, 0);
    for kernel in [LaneKernel::Generic, LaneKernel::Avx2] {
        // One set of lanes for all rounds, as the wavefront keeps them: each
        // batch meets the last one's leftovers.
        let mut lanes = BsdfLanes::<B>::default();
        lanes.set_kernel(kernel);
        if lanes.kernel() != kernel {
            eprintln!("{kernel:?}: not on this CPU, skipped");
            continue;
        }
        for round in 0..4000 {
            let mut paths = Vec::new();
            let mut expected = Vec::new();
            let mut shadows = Vec::new();
            let mut counts = RayCounts::default();
            let mut counts_scalar = RayCounts::default();
            let n_lanes = 1 + round % LANES;
            for i in 0..n_lanes {
                let ns = match g.pick(&[0, 1, 2, 3, 4, 4, 4, 4]) {
                    0 => Vec3::Z,
                    1 => -Vec3::Z,
                    2 => Vec3::new(0.6, 0.8, 0.0),
                    3 => Vec3::new(0.6, -0.8, -0.0),
                    _ => g.unit(),
                };
                let n = if g.next() < 0.5 { ns } else { g.unit() };
                let frame = Frame::from_normal(ns);
                let dir = match g.pick(&[0, 1, 1, 1]) {
                    0 => frame.s,
                    _ => g.unit(),
                };
                let p = Vec3::new(g.next(), g.next(), g.next()) * 10.0 - Vec3::splat(5.0);
                let si = SurfaceInteraction {
                    p,
                    p_error: Vec3::splat(g.next() * 1e-5),
                    n,
                    ns,
                    uv: Vec2::ZERO,
                    dpdu: Vec3::ZERO,
                    dpdv: Vec3::ZERO,
                    dndu: Vec3::ZERO,
                    dndv: Vec3::ZERO,
                    t: 1.0,
                    shape: 0,
                };
                let q = p + g.unit() * (0.1 + 3.0 * g.next());
                let light = match g.pick(&[0, 1, 2, 3, 3, 4, 4, 4, 5]) {
                    0 => Emitter::None,
                    4 | 5 => {
                        // A light's triangle near q, facing anywhere; 5: a
                        // degenerate one (zero normal).
                        let (a, b) = (g.unit(), g.unit());
                        let triangle = if g.next() < 0.5 {
                            [q, q + a, q + b]
                        } else {
                            [q, q + a, q + a * 2.0]
                        };
                        let n = (triangle[1] - triangle[0])
                            .cross(triangle[2] - triangle[0])
                            .normalize_or_zero();
                        Emitter::Triangle(TrianglePick {
                            triangle,
                            n,
                            emission: Vec3::new(g.next(), 0.0, 3.0),
                            pdf_area: g.pick(&[0.05, 1.0, 1e30]),
                            selection: g.pick(&[1.0, 0.25]),
                            u: Vec2::new(g.pick(&[0.0, 0.5, 0.999_999_9]), g.next()),
                        })
                    }
                    kind => Emitter::Sampled(LightSample {
                        wi: if kind == 1 {
                            g.unit()
                        } else {
                            (q - p).normalize()
                        },
                        radiance: Vec3::new(g.next(), g.next(), g.next())
                            * 20.0
                            * g.pick(&[0.0, 1.0, 1.0]),
                        pdf: g.pick(&[f32::INFINITY, 1e-30, 0.3, 2.0, 17.0]),
                        delta: kind == 2,
                        target: match kind {
                            1 => None,
                            2 => Some(LightPoint {
                                p: q,
                                p_error: Vec3::ZERO,
                                n: Vec3::ZERO,
                                primitive: NO_PRIMITIVE,
                            }),
                            _ => Some(LightPoint {
                                p: q,
                                p_error: Vec3::splat(1e-6),
                                n: g.unit(),
                                // A sphere light's (the shadow ray skips it).
                                primitive: g.pick(&[NO_PRIMITIVE, 0, 41]),
                            }),
                        },
                    }),
                };
                let u_bsdf = match g.pick(&[0, 1, 2, 3, 3, 3]) {
                    0 => Vec2::splat(0.5),
                    1 => Vec2::new(0.5, g.next()),
                    2 => Vec2::new(g.next(), 0.0),
                    _ => Vec2::new(g.next(), g.next()),
                };
                let bsdf = make(&mut g);
                let r = g.next();
                let u_rr = g.pick(&[0.0, 0.95, r]);
                let sh = Shading::new(si, bsdf, light, u_bsdf, u_rr);
                let depth_before = g.pick(&[0u32, 1, 2, 5]);
                let mut path = PathState::new(
                    Ray::new(p - dir, dir, f32::INFINITY),
                    None,
                    Sampler::new(1, 0, 0, 0),
                );
                // Reach the depth (Russian roulette's switch) through vertices
                // of the scalar path itself: diffuse, or glass entered or left
                // (so that η, which the roulette weighs, is 1.5 or 1/1.5).
                for _ in 0..depth_before {
                    let (bsdf, from_inside) = match g.pick(&[0, 0, 1, 2]) {
                        0 => (
                            Bsdf::Diffuse {
                                reflectance: Vec3::splat(0.9),
                            },
                            false,
                        ),
                        side => (Bsdf::Dielectric { eta: 1.5 }, side == 2),
                    };
                    let up = Shading::new(
                        SurfaceInteraction {
                            ns: Vec3::Z,
                            n: Vec3::Z,
                            ..si
                        },
                        bsdf,
                        Emitter::None,
                        // u.x above the Fresnel reflectance: refraction.
                        Vec2::new(0.99, 0.6),
                        0.0,
                    );
                    if from_inside {
                        // Straight out, well inside the critical angle.
                        path.ray = Ray::new(p - Vec3::Z, Vec3::Z, f32::INFINITY);
                    } else {
                        path.ray = Ray::new(p + Vec3::Z, -Vec3::Z, f32::INFINITY);
                    }
                    let mut c = RayCounts::default();
                    assert!(path.finish_vertex(&scene, &up, &mut c).1);
                }
                path.ray = Ray::new(p - dir, dir, f32::INFINITY);
                let mut scalar = path.clone();
                let (shadow, more) = scalar.finish_vertex(&scene, &sh, &mut counts_scalar);
                expected.push((shadow, more, scalar));
                paths.push(path.clone());
                assert!(lanes.push(i as u32, &paths[i], &sh, scene.settings.rr_depth));
            }
            // Each lane must say whether it goes on: start from the wrong
            // answer.
            let mut live: Vec<bool> = expected.iter().map(|e| !e.1).collect();
            lanes.finish(&mut paths, &mut shadows, &mut live, &mut counts);
            assert_eq!(counts, counts_scalar, "round {round}: shadow rays");
            for (i, (shadow, more, scalar)) in expected.iter().enumerate() {
                let got = shadows
                    .iter()
                    .find(|(j, _)| *j == i as u32)
                    .map(|(_, st)| st);
                assert_eq!(
                    format!("{got:?}"),
                    format!("{:?}", shadow.as_ref()),
                    "{kernel:?}, round {round}, lane {i}: shadow test"
                );
                assert_eq!(
                    live[i], *more,
                    "{kernel:?}, round {round}, lane {i}: goes on"
                );
                if *more {
                    assert_eq!(
                        state(&paths[i]),
                        state(scalar),
                        "{kernel:?}, round {round}, lane {i}"
                    );
                    went_on += 1;
                } else {
                    ended += 1;
                }
                shadows_seen += shadow.is_some() as usize;
            }
        }
    }
    (shadows_seen, ended, went_on)
}

#[test]
fn the_diffuse_lanes_finish_a_vertex_as_finish_vertex_does_at_the_edges() {
    let (shadows, ended, went_on) = lanes_against_finish_vertex::<DiffuseLane>(7, |g| {
        let reflectance = match g.pick(&[0, 1, 1]) {
            0 => Vec3::ZERO,
            _ => Vec3::new(g.next(), g.next(), g.next()),
        };
        Bsdf::Diffuse { reflectance }
    });
    // The cases happened.
    assert!(
        shadows > 5000 && ended > 2000 && went_on > 5000,
        "{shadows} {ended} {went_on}"
    );
}

#[test]
fn the_conductor_lanes_finish_a_vertex_as_finish_vertex_does_at_the_edges() {
    let (shadows, ended, went_on) = lanes_against_finish_vertex::<ConductorLane>(11, |g| {
        let rgb = |g: &mut Lcg, s: f32| Vec3::new(g.next(), g.next(), g.next()) * s;
        let alpha = g.pick(&[1e-4, 0.05, 0.3, 1.0]);
        Bsdf::RoughConductor {
            eta: rgb(g, 2.0),
            k: rgb(g, 5.0),
            alpha_u: alpha,
            alpha_v: alpha,
            tint: Vec3::ONE,
        }
    });
    assert!(
        shadows > 3000 && ended > 2000 && went_on > 3000,
        "{shadows} {ended} {went_on}"
    );
}

/// The conductor lanes take GGX conductors that are isotropic and
/// untinted only: their slots hold one alpha and no tint, and their frame
/// is the normal's alone.
#[test]
fn the_conductor_lanes_refuse_anisotropic_and_tinted_conductors() {
    let conductor = |alpha_u, alpha_v, tint| Bsdf::RoughConductor {
        eta: Vec3::splat(1.5),
        k: Vec3::splat(3.0),
        alpha_u,
        alpha_v,
        tint,
    };
    assert!(ConductorLane::from_bsdf(&conductor(0.2, 0.2, Vec3::ONE)).is_some());
    assert!(ConductorLane::from_bsdf(&conductor(0.05, 0.4, Vec3::ONE)).is_none());
    assert!(ConductorLane::from_bsdf(&conductor(0.2, 0.2, Vec3::splat(0.5))).is_none());
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load(p: &Path) -> SceneDescription {
    limn::scene::load_scene(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `scenes/checker.toml` with a mirror and a glass sphere in front of its
/// sphere: textures filtered over ray differentials carried through
/// specular bounces, which no repository scene has.
fn specular_textured() -> SceneDescription {
    let checker = root().join("scenes/checker.toml");
    let text = std::fs::read_to_string(&checker).unwrap() + SPECULAR_SPHERES;
    limn::scene::parse_scene_str(&text, &checker).unwrap_or_else(|e| panic!("{e}"))
}

const SPECULAR_SPHERES: &str = r#"
[materials.mirror]
type = "conductor"
eta = [0.2, 0.9, 1.1]
k = [3.9, 2.4, 2.2]
roughness = 0

[materials.glass]
type = "dielectric"
ior = 1.5
ext_ior = 1.0

[[shapes]]
name = "mirror"
type = "sphere"
center = [-1.3, 0.5, 0.8]
radius = 0.5
material = "mirror"

[[shapes]]
name = "glass"
type = "sphere"
center = [1.1, 0.5, 1.2]
radius = 0.5
material = "glass"
"#;

#[test]
fn the_wavefront_sees_textures_through_specular_bounces_as_li_does() {
    let desc = specular_textured();
    let scene = limn::build::build_scene(&desc).unwrap();
    assert!(
        scene.differentials,
        "the checker is filtered over footprints"
    );
    let nonzero = both_ways("checker with mirror and glass", desc);
    assert!(nonzero.0 > 1000, "{nonzero:?}");
}

fn film_bits(scene: &Scene, req: &RenderRequest) -> (Vec<[u64; 11]>, u64, u64) {
    let (film, stats) = render_request(
        scene,
        req,
        None,
        &|_, _, _| {},
        &AtomicBool::new(false),
        None,
    )
    .unwrap();
    let bits = film
        .pixels
        .iter()
        .map(|p| {
            let (w, s, q) = (p.weighted.to_array(), p.sum.to_array(), p.sum_sq.to_array());
            [
                w[0].to_bits(),
                w[1].to_bits(),
                w[2].to_bits(),
                p.weight.to_bits(),
                s[0].to_bits(),
                s[1].to_bits(),
                s[2].to_bits(),
                q[0].to_bits(),
                q[1].to_bits(),
                q[2].to_bits(),
                p.count,
            ]
        })
        .collect();
    (bits, stats.rays.total(), stats.dropped_samples)
}

/// The render loop, wavefront against one path at a time: every pixel's
/// sums to the bit and the ray and dropped-sample counts, over sample
/// ranges that start and end inside a pass, a crop, both filters, batches
/// that end inside a tile (a 16×16 tile pass is 2048 paths, four batches)
/// and one thread's wavefront reused across scenes.
#[test]
fn the_render_loop_gives_the_film_one_path_at_a_time_gives() {
    let root = root();
    let scenes = [
        ("cornell-box", load(&root.join("scenes/cornell-box.toml"))),
        ("materials", load(&root.join("scenes/materials.toml"))),
        ("mesh-knot", load(&root.join("scenes/mesh-knot.toml"))),
        (
            "filter-gaussian",
            load(&root.join("tests/scenes/filter-gaussian.toml")),
        ),
        ("checker with mirror and glass", specular_textured()),
    ];
    for (name, mut desc) in scenes {
        desc.render.width = 37;
        desc.render.height = 21;
        let scene = limn::build::build_scene(&desc).unwrap_or_else(|e| panic!("{e}"));
        // Explicitly the wavefront: `full` takes the tuning's engine.
        let full = RenderRequest {
            engine: PathEngine::Wavefront,
            ..RenderRequest::full(&scene)
        };
        let requests = [
            RenderRequest {
                samples: 0..11,
                ..full.clone()
            },
            RenderRequest {
                samples: 3..13,
                crop: Crop {
                    x0: 5,
                    y0: 2,
                    x1: 30,
                    y1: 19,
                },
                ..full.clone()
            },
        ];
        for req in requests {
            let wavefront = film_bits(&scene, &req);
            let one = film_bits(
                &scene,
                &RenderRequest {
                    engine: PathEngine::OneAtATime,
                    ..req.clone()
                },
            );
            assert_eq!(wavefront.1, one.1, "{name} {req:?}: rays");
            assert_eq!(wavefront.2, one.2, "{name} {req:?}: dropped samples");
            let differ = wavefront
                .0
                .iter()
                .zip(&one.0)
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(differ, 0, "{name} {req:?}: {differ} pixels differ");
            assert!(wavefront.1 > 0);
        }
    }
}

#[test]
fn a_start_film_of_another_window_is_an_error_not_dropped() {
    let desc = limn::scene::parse::parse_scene_str(
        "[render]\nwidth = 8\nheight = 6\nspp = 2\n[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n",
        std::path::Path::new("start.toml"),
    )
    .unwrap();
    let scene = limn::build::build_scene(&desc).unwrap();
    let mut req = RenderRequest::full(&scene);
    req.crop = limn::render::Crop {
        x0: 0,
        y0: 0,
        x1: 4,
        y1: 6,
    };
    let other = limn::render::film::Film::window(8, 6, 4, 0, 8, 6);
    let err = render_request(
        &scene,
        &req,
        Some(other),
        &|_, _, _| {},
        &AtomicBool::new(false),
        None,
    )
    .unwrap_err();
    assert!(err.to_string().contains("covers pixels 4,0,8,6"), "{err}");
    // The same window continues.
    let same = limn::render::film::Film::window(8, 6, 0, 0, 4, 6);
    assert!(render_request(
        &scene,
        &req,
        Some(same),
        &|_, _, _| {},
        &AtomicBool::new(false),
        None
    )
    .is_ok());
}
