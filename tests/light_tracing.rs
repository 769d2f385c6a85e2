//! Light tracing takes the paths camera → smooth first hit → delta
//! vertices → area light from the path tracer (`integrator::light_tracing`).
//! The image must be the path tracer's alone in expectation: block by
//! block, the two renders agree within their noise (the film's own
//! variance estimates, exact for independent samples and the box filter),
//! and the same comparison sees a 3% error in the light-traced part alone.

mod common;
use common::*;
use limn::build::build_scene;
use limn::render::film::Film;
use limn::scene::description::SceneDescription;
use limn::scene::parse_scene_str;
use limn::world::Scene;
use std::path::PathBuf;

const BLOCK: usize = 6;

/// Mirror and glass spheres over a floor, a small sphere light above and
/// behind them: caustics on the floor from both, seen directly.
const SPHERES: &str = r#"
[render]
width = 48
height = 36
spp = 256
max_depth = 8
sampler = "independent"

[camera]
eye = [0, 1.6, 4.5]
look_at = [0, 0.3, 0]
fov = 40

[materials.floor]
type = "diffuse"
reflectance = [0.7, 0.7, 0.7]

[materials.mirror]
type = "conductor"
eta = [0.155, 0.117, 0.138]
k = [4.83, 3.12, 2.15]

[materials.glass]
type = "dielectric"
ior = 1.5

[materials.lamp]
type = "diffuse"
reflectance = 0

[[shapes]]
type = "rectangle"
material = "floor"
transform = { scale = 6, rotate = { axis = [1, 0, 0], angle = -90 } }

[[shapes]]
type = "sphere"
center = [-0.6, 0.5, 0]
radius = 0.5
material = "mirror"

[[shapes]]
type = "sphere"
center = [0.6, 0.5, 0.2]
radius = 0.5
material = "glass"

[[shapes]]
type = "sphere"
center = [0.3, 3, -1.5]
radius = 1
material = "lamp"
emission = [8, 7.6, 6.8]
"#;

/// A glass icosahedron with smooth vertex normals (its shading normals are
/// far from its faces' normals: light paths must correct for them as
/// pbrt-v4's importance transport does, or a region of this image is off
/// by 6σ), lit by a rectangle (triangles) above it and by a sphere light
/// inside a glass sphere (light leaving a denser medium: without undoing
/// the radiance compression light paths are 2.25× too bright there).
const MESHES: &str = r#"
[render]
width = 48
height = 36
spp = 256
max_depth = 8
sampler = "independent"

[camera]
eye = [0, 1.8, 4]
look_at = [0, 0.3, 0]
fov = 45

[materials.floor]
type = "diffuse"
reflectance = [0.6, 0.6, 0.6]

[materials.glass]
type = "dielectric"
ior = 1.5

[materials.lamp]
type = "diffuse"
reflectance = 0

[[shapes]]
type = "rectangle"
material = "floor"
transform = { scale = 6, rotate = { axis = [1, 0, 0], angle = -90 } }

[[shapes]]
type = "mesh"
file = "meshes/icosahedron.obj"
normals = "smooth"
material = "glass"
transform = { scale = 0.5, translate = [-0.5, 0.6, 0] }

[[shapes]]
type = "rectangle"
material = "lamp"
emission = [12, 12, 12]
transform = { scale = 0.3, rotate = { axis = [1, 0, 0], angle = 90 }, translate = [-0.4, 2.5, -0.3] }

[[shapes]]
type = "sphere"
center = [0.8, 0.6, 0.2]
radius = 0.4
material = "glass"

[[shapes]]
type = "sphere"
center = [0.8, 0.6, 0.2]
radius = 0.1
material = "lamp"
emission = [20, 20, 20]
"#;

fn scene(text: &str) -> SceneDescription {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/light-tracing-test.toml");
    parse_scene_str(text, &path).unwrap()
}

fn with_light_paths(desc: &SceneDescription, light_paths: f64, seed: u64, spp: u32) -> Scene {
    let mut d = desc.clone();
    d.render.light_paths = light_paths;
    d.render.seed = seed;
    d.render.spp = spp;
    build_scene(&d).unwrap()
}

const SEEDS: u64 = 12;
const SPP: u32 = 512;

/// Per block (BLOCK² pixels, all channels summed) of one seed's pair of
/// renders: path tracing alone minus path and light tracing, and the
/// light-traced part alone.
fn block_sums(a: &Film, b: &Film) -> Vec<(f64, f64)> {
    let (w, h) = (a.width as usize, a.height as usize);
    let (da, db) = (a.develop(), b.develop());
    let mut out = Vec::new();
    for by in 0..h / BLOCK {
        for bx in 0..w / BLOCK {
            let (mut d, mut l) = (0.0, 0.0);
            for y in by * BLOCK..(by + 1) * BLOCK {
                for x in bx * BLOCK..(bx + 1) * BLOCK {
                    let i = y * w + x;
                    d += (da[i] - db[i]).element_sum() as f64;
                    l += b.light_at(i).mean().element_sum();
                }
            }
            out.push((d, l));
        }
    }
    out
}

/// z of the mean difference over `seeds` (per seed, per block), summed
/// over the blocks `keep` selects: blocks are independent, so their
/// variances (each from the spread over the seeds) add.
fn z_over(diffs: &[Vec<f64>], keep: impl Fn(usize) -> bool) -> f64 {
    let k = diffs.len() as f64;
    let (mut mean, mut var) = (0.0, 0.0);
    for j in (0..diffs[0].len()).filter(|&j| keep(j)) {
        let m = diffs.iter().map(|d| d[j]).sum::<f64>() / k;
        let v = diffs.iter().map(|d| (d[j] - m).powi(2)).sum::<f64>() / (k - 1.0);
        mean += m;
        var += v / k;
    }
    if var > 0.0 {
        mean / var.sqrt()
    } else {
        0.0
    }
}

/// The largest |z| of the whole image and of each region of a 4×3 grid
/// that holds at least 2% of the light-traced part (`light`, per block).
/// Where the class is that rare, path tracing finds its paths so seldom
/// that its error over a few seeds is far from normal (it finds none in
/// most, and the spread of those says nothing of what it misses); the
/// whole image still counts them.
fn worst_z(diffs: &[Vec<f64>], light: &[f64], bw: usize, bh: usize) -> (f64, f64) {
    let global = z_over(diffs, |_| true);
    let total: f64 = light.iter().sum();
    let mut worst = 0.0f64;
    for ry in 0..3 {
        for rx in 0..4 {
            let inside = |j: usize| (j % bw) * 4 / bw == rx && (j / bw) * 3 / bh == ry;
            let share: f64 = (0..light.len())
                .filter(|&j| inside(j))
                .map(|j| light[j])
                .sum();
            if share < 0.02 * total {
                continue;
            }
            let z = z_over(diffs, inside);
            if std::env::var("LT_DEBUG").is_ok() {
                eprintln!(
                    "region {rx},{ry}: z {z:.2}, {:.1}% of the light-traced part",
                    100.0 * share / total
                );
            }
            worst = worst.max(z.abs());
        }
    }
    (global, worst)
}

/// Path tracing alone against path tracing with light tracing, each
/// seed's pair with the same seed: the camera paths are then the same,
/// and their difference is the path tracer's estimate of the class
/// against the light tracer's, without the noise of the rest.
/// A smooth plastic sphere (white coating, dark base) beside a mirror
/// sphere, lit by a sphere light: the floor sees the light in the
/// coating's mirror lobe. Those paths (camera → floor → coating → light)
/// are the path tracer's: the light tracer stops at the plastic, which is
/// not delta as a whole, so the path tracer must not leave them to it.
const PLASTIC: &str = r#"
[render]
width = 48
height = 36
spp = 256
max_depth = 8
sampler = "independent"

[camera]
eye = [0, 1.6, 4.5]
look_at = [0, 0.3, 0]
fov = 40

[materials.floor]
type = "diffuse"
reflectance = [0.7, 0.7, 0.7]

[materials.mirror]
type = "conductor"
eta = [0.155, 0.117, 0.138]
k = [4.83, 3.12, 2.15]

[materials.plastic]
type = "plastic"
reflectance = [0.05, 0.05, 0.05]
ior = 2.5

[materials.lamp]
type = "diffuse"
reflectance = 0

[[shapes]]
type = "rectangle"
material = "floor"
transform = { scale = 6, rotate = { axis = [1, 0, 0], angle = -90 } }

[[shapes]]
type = "sphere"
center = [-0.7, 0.5, 0]
radius = 0.5
material = "mirror"

[[shapes]]
type = "sphere"
center = [0.6, 0.6, 0.2]
radius = 0.6
material = "plastic"

[[shapes]]
type = "sphere"
center = [1.4, 1.2, 1.2]
radius = 0.4
material = "lamp"
emission = [8, 7.6, 6.8]
"#;

/// Whether light tracing's image agrees with path tracing's over `SEEDS`
/// independent seeds. Built with the `mutate-light-tracing` feature, the
/// light tracer is 3% too bright, and where `catch_3_percent` says its part
/// is large enough to see, the check must fail instead.
fn check(name: &str, text: &str, catch_3_percent: bool) {
    let desc = scene(text);
    let mut diffs = Vec::new();
    let (mut light, mut all) = (0.0, 0.0);
    let mut light_blocks =
        vec![0.0; (desc.render.width as usize / BLOCK) * (desc.render.height as usize / BLOCK)];
    let (bw, bh) = (
        desc.render.width as usize / BLOCK,
        desc.render.height as usize / BLOCK,
    );
    for seed in 0..SEEDS {
        let traced = with_light_paths(&desc, 1.0, 100 + seed, SPP);
        let lt = traced
            .light_tracer
            .as_ref()
            .expect("the scene has light tracing");
        assert!(lt.paths_per_sample > 0);
        let path_only = with_light_paths(&desc, 0.0, 100 + seed, SPP);
        assert!(path_only.light_tracer.is_none());
        let (a, b) = (render(&path_only), render(&traced));
        let sums = block_sums(&a, &b);
        light += sums.iter().map(|s| s.1).sum::<f64>();
        for (l, s) in light_blocks.iter_mut().zip(&sums) {
            *l += s.1;
        }
        all += b
            .develop()
            .iter()
            .map(|v| v.element_sum() as f64)
            .sum::<f64>();
        diffs.push(sums.iter().map(|s| s.0).collect::<Vec<_>>());
    }
    let (z, worst) = worst_z(&diffs, &light_blocks, bw, bh);
    eprintln!(
        "{name}: light-traced share {:.2}% of the image; z = {z:.2} (whole image), {worst:.2} (worst of 12 regions)",
        100.0 * light / all
    );
    assert!(light > 0.0, "{name}: light tracing added nothing");
    if cfg!(feature = "mutate-light-tracing") {
        assert!(
            !catch_3_percent || z.abs() > 4.0,
            "{name}: a light tracer 3% too bright passes (z = {z:.2})"
        );
    } else {
        assert!(
            z.abs() < 4.0 && worst < 4.0,
            "{name}: light tracing's paths disagree with path tracing's: z = {z:.2} (whole image), {worst:.2} (worst region)"
        );
    }
}

#[test]
fn spheres_light_traced_agree_with_path_traced_and_would_catch_3_percent() {
    check("spheres", SPHERES, true);
}

#[test]
fn a_plastic_coatings_mirror_lobe_is_path_traced_beside_light_tracing() {
    // The light-traced part is small here (0.2%); what this sees is the
    // coating's paths left to the light tracer, which dropped them: z = 67.
    check("plastic", PLASTIC, false);
}

/// `hide_emitters`: the spheres' caustics seen through a hidden emitter
/// (a dim screen between the camera and the floor, facing the camera).
/// Camera rays pass through it, so the light tracer's connections to the
/// eye must too: blocked by it, the caustics behind it would be missing
/// from the light-traced image (z far beyond 4).
#[test]
fn caustics_behind_a_hidden_emitter_are_light_traced_as_path_traced() {
    let text = SPHERES.replace(
        "sampler = \"independent\"",
        "sampler = \"independent\"\nhide_emitters = true",
    ) + r#"
[[shapes]]
type = "rectangle"
material = "lamp"
emission = [0.5, 0.5, 0.5]
transform = { scale = [0.8, 0.4, 1], translate = [0, 0.6, 2] }
"#;
    check("spheres behind a hidden emitter", &text, true);
}

/// The spheres' caustics on an anisotropic rough metal floor (its
/// tangent, its rectangle's local x, turned 35° off the x axis): the light
/// tracer evaluates the floor's BSDF toward the eye in the frame of ∂p/∂u,
/// as the path tracer does.
#[test]
fn caustics_on_an_anisotropic_floor_are_light_traced_as_path_traced() {
    let text = SPHERES
        .replace(
            "[materials.floor]\ntype = \"diffuse\"\nreflectance = [0.7, 0.7, 0.7]",
            "[materials.floor]\ntype = \"conductor\"\neta = [1.66, 0.88, 0.52]\n\
             k = [9.22, 6.27, 4.84]\nalpha_u = 0.08\nalpha_v = 0.5",
        )
        .replace(
            "transform = { scale = 6, rotate = { axis = [1, 0, 0], angle = -90 } }",
            "transform = { matrix = [4.9149, -3.44148, 0, 0, 0, 0, 6, 0, -3.44148, -4.9149, 0, 0, 0, 0, 0, 1] }",
        );
    assert!(text.contains("alpha_u") && text.contains("matrix"));
    check("anisotropic floor", &text, true);
}

#[test]
fn glass_mesh_and_light_in_glass_agree_with_path_traced_and_would_catch_3_percent() {
    check("meshes", MESHES, true);
}

#[test]
fn only_scenes_with_the_class_light_trace() {
    // No delta surface: nothing to trace.
    let mut d = scene(SPHERES);
    let text = SPHERES.replace("type = \"dielectric\"\nior = 1.5", "type = \"diffuse\"");
    let text = text.replace(
        "k = [4.83, 3.12, 2.15]",
        "k = [4.83, 3.12, 2.15]\nroughness = 0.3",
    );
    assert!(build_scene(&scene(&text)).unwrap().light_tracer.is_none());
    // max_depth 2 (direct light) cannot reach a light through a delta vertex.
    d.render.max_depth = 2;
    assert!(build_scene(&d).unwrap().light_tracer.is_none());
    d.render.max_depth = 3;
    assert!(build_scene(&d).unwrap().light_tracer.is_some());
    // An AOV integrator traces no light.
    d.render.integrator = limn::scene::description::IntegratorKind::Albedo;
    assert!(build_scene(&d).unwrap().light_tracer.is_none());
}

/// Peak memory of `render` on SPHERES at 128×96, 8 spp, with `light_paths`.
fn peak_bytes(light_paths: f64) -> u64 {
    let dir = scratch(&format!("light-memory-{light_paths}"));
    let text = SPHERES
        .replace("width = 48", "width = 128")
        .replace("height = 36", "height = 96")
        .replace(
            "spp = 256",
            &format!("spp = 8\nlight_paths = {light_paths}"),
        );
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let stats = dir.join("stats.json");
    let o = cli::run(&[
        scene.to_str().unwrap(),
        "-o",
        dir.join("out.exr").to_str().unwrap(),
        "--quiet",
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", cli::stderr(&o));
    let json = std::fs::read_to_string(&stats).unwrap();
    let line = json
        .lines()
        .find(|l| l.contains("\"peak_memory_bytes\""))
        .expect("peak_memory_bytes in the stats");
    let digits: String = line.chars().filter(|c| c.is_ascii_digit()).collect();
    digits
        .parse()
        .expect("a byte count (this platform reports peak memory)")
}

#[test]
fn light_passes_hold_a_bounded_number_of_splats() {
    // 64 light paths per camera sample trace 6.3 million paths a pass;
    // held all at once their splats would take some 30 MB more than one
    // path per sample does (measured: 43.5 against 13.2 MB in all).
    let many = peak_bytes(64.0);
    let few = peak_bytes(1.0);
    assert!(
        many < few + (10 << 20),
        "peak {many} B with 64 light paths per sample against {few} B with 1"
    );
}

#[test]
fn stratified_light_paths_agree_with_path_traced() {
    // With Sobol', each batch's light paths are the points of scrambled
    // sequences; the camera paths too. Each seed is still an independent
    // estimate, so the seeds' spread gives the variance as before.
    for (name, text) in [("spheres sobol", SPHERES), ("meshes sobol", MESHES)] {
        let text = text.replace("sampler = \"independent\"", "sampler = \"sobol\"");
        assert!(text.contains("sampler = \"sobol\""));
        check(name, &text, true);
    }
}
