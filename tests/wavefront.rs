//! The wavefront (the render loop's path tracer: a batch of paths bounce by
//! bounce) gives every path the radiance, to the bit, and the ray counts
//! that the path-at-a-time `li` gives it: same steps, same random numbers,
//! same order of additions; and the render loop with it gives the film the
//! path-at-a-time loop gives.

use limn::integrator::path::{li, PathState};
use limn::integrator::wavefront::Wavefront;
use limn::integrator::RayCounts;
use limn::render::{camera_samples, render_request, Crop, PathEngine, RenderRequest};
use limn::scene::{Scene, SceneDescription};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Every camera sample (6 a pixel) of `scene` at 48×36, through `li`
/// one at a time and through one wavefront: radiance bits and ray counts.
fn both_ways(name: &str, mut desc: SceneDescription) -> usize {
    desc.render.width = 48;
    desc.render.height = 36;
    let scene = limn::scene::build_scene(&desc).unwrap_or_else(|e| panic!("{e}"));
    let mut one_by_one = Vec::new();
    let mut counts_li = RayCounts::default();
    let mut wf = Wavefront::default();
    camera_samples(&scene, (0, 0, 48, 36), 0..6, |_, _, ray, rd, sampler| {
        wf.paths.push(PathState::new(ray, rd, sampler.clone()));
        let mut sampler = sampler;
        counts_li.camera += 1;
        one_by_one.push(li(&scene, ray, rd, &mut sampler, &mut counts_li));
    });
    let mut counts_wf = RayCounts {
        camera: wf.paths.len() as u64,
        ..RayCounts::default()
    };
    wf.run(&scene, &mut counts_wf);
    assert_eq!(counts_wf, counts_li, "{name}: ray counts");
    let mut nonzero = 0;
    for (k, (a, b)) in wf.paths.iter().zip(&one_by_one).enumerate() {
        let (a, b) = (a.result.to_array(), b.to_array());
        assert_eq!(
            a.map(f32::to_bits),
            b.map(f32::to_bits),
            "{name}: sample {k}: {a:?} against {b:?}"
        );
        nonzero += (a != [0.0; 3]) as usize;
    }
    nonzero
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
    for p in &scenes {
        let nonzero = both_ways(&p.display().to_string(), load(p));
        // Not a vacuous comparison of black images.
        assert!(
            nonzero > 100,
            "{}: {nonzero} samples with light",
            p.display()
        );
    }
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
    let scene = limn::scene::build_scene(&desc).unwrap();
    assert!(
        scene.differentials,
        "the checker is filtered over footprints"
    );
    let nonzero = both_ways("checker with mirror and glass", desc);
    assert!(nonzero > 1000, "{nonzero}");
}

fn film_bits(scene: &Scene, req: &RenderRequest) -> (Vec<[u64; 11]>, u64, u64) {
    let (film, stats) = render_request(
        scene,
        req,
        None,
        &|_, _, _| {},
        &AtomicBool::new(false),
        None,
    );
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
        let scene = limn::scene::build_scene(&desc).unwrap_or_else(|e| panic!("{e}"));
        // Explicitly the wavefront: `full` takes LIMN_PATH_ENGINE.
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
