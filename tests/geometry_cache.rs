//! The geometry cache (`--geometry-cache`, src/build/geometry_cache.rs): a
//! scene whose geometry comes from the cache renders the same bits as one
//! that builds it; a cache file that is damaged, cut short, of another
//! geometry, or that holds a tree that is not a tree over the scene's
//! primitives is never used, and the scene is built instead.

mod common;

use common::cli::{run, stderr};
use common::*;
use limn::accel::bvh::preset_for;
use limn::accel::node::NodeLinks;
use limn::build::build_scene_cached;
use limn::build::geometry_cache::{CachedGeometry, CachedShape, GeometryCache, PrimitiveKey};
use limn::scene::{parse_scene_str, SceneDescription};
use limn::tuning::BvhPreset;
use std::path::{Path, PathBuf};

/// Every kind of geometry the cache holds: a subdivided mesh from a file
/// (with uv), a creased inline mesh, a flat-shaded mesh, spheres (one
/// emitting), rectangles (one emitting, one textured).
fn scene_text(spp: u32, seed: u64, cube_x: f64) -> String {
    let ico = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes/icosahedron.obj");
    format!(
        r#"
[render]
width = 40
height = 30
spp = {spp}
seed = {seed}
max_depth = 5

[camera]
eye = [0, 1.9, 4.4]
look_at = [0, 0.45, 0]
fov = 50

[materials.floor]
type = "diffuse"
reflectance = {{ texture = "checkerboard", color0 = [0.75, 0.75, 0.72], color1 = [0.25, 0.27, 0.3], scale = [8, 8] }}

[materials.white]
type = "diffuse"
reflectance = 0.6

[materials.copper]
type = "conductor"
eta = [0.2, 0.92, 1.1]
k = [3.9, 2.45, 2.14]
roughness = 0.1

[materials.lamp]
type = "diffuse"
reflectance = 0

[[shapes]]
name = "floor"
type = "rectangle"
material = "floor"
transform = {{ scale = 4, rotate = {{ axis = [1, 0, 0], angle = -90 }} }}

[[shapes]]
name = "ball"
type = "sphere"
center = [-1.2, 0.3, 0.8]
radius = 0.3
material = "copper"

[[shapes]]
name = "limit surface"
type = "mesh"
file = "{ico}"
material = "copper"
subdivision = {{ levels = 3 }}
transform = {{ scale = 0.62, translate = [0, 0.5, 0] }}

[[shapes]]
name = "control mesh"
type = "mesh"
file = "{ico}"
material = "white"
normals = "flat"
transform = {{ scale = 0.4, translate = [-1.3, 0.5, -0.5] }}

[[shapes]]
name = "creased cube"
type = "mesh"
material = "white"
positions = [[-1, -1, -1], [1, -1, -1], [-1, 1, -1], [1, 1, -1], [-1, -1, 1], [1, -1, 1], [-1, 1, 1], [1, 1, 1]]
indices = [[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4], [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]]
subdivision = {{ levels = 2, creases = [[2, 3], [3, 7], [7, 6], [6, 2]] }}
transform = {{ scale = 0.42, rotate = {{ axis = [0, 1, 0], angle = 30 }}, translate = [{cube_x}, 0.45, 0] }}

[[shapes]]
name = "glow"
type = "sphere"
center = [1.4, 1.5, -0.6]
radius = 0.15
material = "lamp"
emission = [4, 3, 2]

[[shapes]]
name = "dish"
type = "disk"
material = "white"
emission = [1, 2, 3]
transform = {{ scale = [0.3, 0.2, -1], rotate = {{ axis = [0, 1, 0], angle = 20 }}, translate = [1.2, 0.6, 0.9] }}

[[shapes]]
name = "light"
type = "rectangle"
material = "lamp"
emission = [12, 11, 10]
transform = {{ scale = [0.8, 0.5, 1], rotate = {{ axis = [1, 0, 0], angle = 90 }}, translate = [0.3, 3.2, 0.8] }}

[environment]
radiance = [0.05, 0.06, 0.08]
"#,
        ico = ico.display()
    )
}

fn desc(spp: u32, seed: u64, cube_x: f64) -> SceneDescription {
    parse_scene_str(&scene_text(spp, seed, cube_x), Path::new("cache-test.toml")).unwrap()
}

fn cache_for(dir: &Path, d: &SceneDescription) -> GeometryCache {
    GeometryCache::for_scene(dir, d).expect("the scene can be keyed")
}

/// Built (or read) with the cache, rendered; whether it came from the cache.
fn render_with(d: &SceneDescription, cache: Option<&GeometryCache>) -> (Vec<u64>, bool) {
    let scene = build_scene_cached(d, cache).unwrap();
    (film_bits(&render(&scene)), scene.geometry_cached)
}

#[test]
fn a_cached_geometry_renders_the_same_bits_as_a_built_one() {
    let dir = scratch("geometry-cache-same");
    let d = desc(16, 3, 1.3);
    let cache = cache_for(&dir, &d);
    let (built, from_cache) = render_with(&d, None);
    assert!(!from_cache);
    assert!(!cache.file.exists());
    let (stored, from_cache) = render_with(&d, Some(&cache));
    assert!(!from_cache, "the first build stores the cache");
    assert!(cache.file.exists(), "{} was written", cache.file.display());
    let (read, from_cache) = render_with(&d, Some(&cache));
    assert!(from_cache, "the second build reads it");
    assert_eq!(stored, built);
    assert_eq!(read, built, "the cached geometry renders the same bits");

    // The same primitives in the same order, and the same tree.
    let a = build_scene_cached(&d, None).unwrap();
    let b = build_scene_cached(&d, Some(&cache)).unwrap();
    assert!(b.geometry_cached);
    assert_eq!(a.bvh.primitives, b.bvh.primitives);
    assert_eq!(a.bvh.links(), b.bvh.links());
    assert_eq!(a.bvh.depth(), b.bvh.depth());
    assert_eq!(a.meshes.len(), b.meshes.len());
    for (m, n) in a.meshes.iter().zip(&b.meshes) {
        assert_eq!(m.positions, n.positions);
        assert_eq!(m.triangles, n.triangles);
        assert_eq!(m.uvs, n.uvs);
        assert_eq!(m.uv_triangles, n.uv_triangles);
        assert_eq!(m.normals, n.normals);
        assert_eq!(m.normal_triangles, n.normal_triangles);
        assert_eq!(m.partials, n.partials);
    }
    assert_eq!(a.lights.lights.len(), b.lights.lights.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The BVH preset a build of `d` chooses, and its primitives.
fn preset_of(d: &SceneDescription) -> (BvhPreset, usize) {
    let scene = build_scene_cached(d, None).unwrap();
    (scene.bvh.preset, scene.bvh.primitives.len())
}

#[test]
fn the_cache_is_keyed_by_the_geometry_and_not_by_the_samples() {
    let dir = scratch("geometry-cache-key");
    let d = desc(32, 3, 1.3);
    let cache = cache_for(&dir, &d);
    render_with(&d, Some(&cache));
    // Another spp and seed: the same geometry, the same file, read.
    let other_samples = desc(64, 9, 1.3);
    assert_eq!(
        preset_of(&other_samples),
        preset_of(&d),
        "one preset for both"
    );
    let same = cache_for(&dir, &other_samples);
    assert_eq!(same.file, cache.file);
    let (bits, from_cache) = render_with(&other_samples, Some(&same));
    assert!(from_cache);
    assert_eq!(bits, render_with(&other_samples, None).0);
    // A shape moved: another file, built, and another image.
    let moved = desc(16, 3, 1.1);
    let other = cache_for(&dir, &moved);
    assert_ne!(other.file, cache.file);
    let (moved_bits, from_cache) = render_with(&moved, Some(&other));
    assert!(!from_cache);
    assert_ne!(moved_bits, render_with(&d, None).0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_cache_of_a_tree_built_for_fewer_samples_is_rebuilt_for_more() {
    // At 1 spp the build costs more than the render: the tree is built
    // with the cheaper preset, which a render of 64 spp would not choose.
    let dir = scratch("geometry-cache-preset");
    let few = desc(1, 3, 1.3);
    let many = desc(64, 3, 1.3);
    let (p_few, primitives) = preset_of(&few);
    let (p_many, _) = preset_of(&many);
    assert_eq!(p_few, preset_for(primitives, 40 * 30));
    assert_eq!(p_many, preset_for(primitives, 40 * 30 * 64));
    assert_eq!((p_few, p_many), (BvhPreset::VeryFast, BvhPreset::Medium));
    let cache = cache_for(&dir, &few);
    assert_eq!(cache_for(&dir, &many).file, cache.file, "one file");
    render_with(&few, Some(&cache));
    assert!(
        render_with(&few, Some(&cache)).1,
        "the 1-spp render reads it"
    );
    // The 64-spp render builds its own tree, the same bits as without a
    // cache, and stores it; then it reads it.
    let (bits, from_cache) = render_with(&many, Some(&cache));
    assert!(!from_cache, "a tree of another preset is not used");
    assert_eq!(bits, render_with(&many, None).0);
    let (again, from_cache) = render_with(&many, Some(&cache));
    assert!(from_cache);
    assert_eq!(again, bits);
    let read = build_scene_cached(&many, Some(&cache)).unwrap();
    assert_eq!(read.bvh.preset, BvhPreset::Medium);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scene_without_shapes_is_cached_and_read_back() {
    let dir = scratch("geometry-cache-empty");
    let text = r#"
[render]
width = 8
height = 6
spp = 2

[camera]
eye = [0, 0, 3]
look_at = [0, 0, 0]
fov = 40

[environment]
radiance = [0.5, 0.4, 0.3]
"#;
    let d = parse_scene_str(text, Path::new("empty.toml")).unwrap();
    let cache = cache_for(&dir, &d);
    let (built, from_cache) = render_with(&d, Some(&cache));
    assert!(!from_cache);
    assert!(cache.file.exists(), "an empty geometry is stored too");
    let (read, from_cache) = render_with(&d, Some(&cache));
    assert!(from_cache);
    assert_eq!(read, built);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_damaged_or_cut_short_cache_is_not_used_and_is_rewritten() {
    let dir = scratch("geometry-cache-damaged");
    let d = desc(8, 1, 1.3);
    let cache = cache_for(&dir, &d);
    let (built, _) = render_with(&d, None);
    render_with(&d, Some(&cache));
    let good = std::fs::read(&cache.file).unwrap();
    let mut flipped = good.clone();
    let mid = good.len() / 2;
    flipped[mid] ^= 0x10;
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("one bit flipped", flipped),
        ("cut short", good[..good.len() - 9].to_vec()),
        ("cut to its header", good[..40].to_vec()),
        ("empty", Vec::new()),
        (
            "not a cache",
            b"hello, this is not a geometry cache at all".to_vec(),
        ),
    ];
    for (what, bytes) in cases {
        std::fs::write(&cache.file, &bytes).unwrap();
        assert!(cache.load().is_none(), "{what}: not loaded");
        let (bits, from_cache) = render_with(&d, Some(&cache));
        assert!(!from_cache, "{what}: built instead");
        assert_eq!(bits, built, "{what}");
        assert_eq!(
            std::fs::read(&cache.file).unwrap(),
            good,
            "{what}: rewritten"
        );
        assert!(
            render_with(&d, Some(&cache)).1,
            "{what}: read once rewritten"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Stores `g` changed by `f` (with a valid checksum), then builds.
fn build_with_changed(
    d: &SceneDescription,
    cache: &GeometryCache,
    f: impl FnOnce(&mut Vec<NodeLinks>, &mut Vec<PrimitiveKey>),
) -> (Vec<u64>, bool) {
    let g = cache.load().expect("a valid cache");
    let (mut links, mut keys) = (g.links, g.primitives);
    f(&mut links, &mut keys);
    let meshes: Vec<_> = g
        .shapes
        .iter()
        .filter_map(|s| match s {
            CachedShape::Mesh(m) => Some(m),
            CachedShape::Sphere { .. } | CachedShape::Disk { .. } => None,
        })
        .collect();
    let mut mesh = meshes.into_iter();
    let shapes = g
        .shapes
        .iter()
        .map(|s| match s {
            CachedShape::Sphere { center, radius } => CachedShape::Sphere {
                center: *center,
                radius: *radius,
            },
            CachedShape::Disk { center, u, v, flip } => CachedShape::Disk {
                center: *center,
                u: *u,
                v: *v,
                flip: *flip,
            },
            CachedShape::Mesh(_) => CachedShape::Mesh(mesh.next().unwrap()),
        })
        .collect();
    cache
        .store(&CachedGeometry {
            frame: g.frame,
            bounds: g.bounds,
            shapes,
            preset: g.preset,
            links,
            primitives: keys,
        })
        .unwrap();
    assert!(
        cache.load().is_some(),
        "the changed file passes its checksum"
    );
    render_with(d, Some(cache))
}

#[test]
fn a_cache_whose_tree_is_not_a_tree_over_the_scenes_primitives_is_never_walked() {
    let dir = scratch("geometry-cache-tree");
    let d = desc(8, 1, 1.3);
    let cache = cache_for(&dir, &d);
    let (built, _) = render_with(&d, None);
    render_with(&d, Some(&cache));
    let internal = |l: &NodeLinks| l.imask != 0;
    let leaf_slot = |l: &NodeLinks| (0..8).find(|&c| l.imask & (1 << c) == 0 && l.meta[c] != 0);
    type Change = Box<dyn Fn(&mut Vec<NodeLinks>, &mut Vec<PrimitiveKey>)>;
    let changes: Vec<(&str, Change)> = vec![
        (
            "children past the last node",
            Box::new(move |l, _| {
                let n = l.len() as u32;
                l.iter_mut().find(|x| internal(x)).unwrap().child_base_idx = n;
            }),
        ),
        (
            "a child before its parent (a cycle)",
            Box::new(move |l, _| {
                l.iter_mut()
                    .skip(1)
                    .find(|x| internal(x))
                    .unwrap()
                    .child_base_idx = 0;
            }),
        ),
        (
            "a leaf past the last primitive",
            Box::new(move |l, k| {
                let n = k.len() as u32;
                l.iter_mut()
                    .find(|x| leaf_slot(x).is_some())
                    .unwrap()
                    .primitive_base_idx = n;
            }),
        ),
        (
            "an internal slot's byte not its own",
            Box::new(move |l, _| {
                let x = l.iter_mut().find(|x| internal(x)).unwrap();
                let c = (0..8).find(|&c| x.imask & (1 << c) != 0).unwrap();
                x.meta[c] = 0b0010_0000 | (24 + ((c as u8 + 1) % 8));
            }),
        ),
        (
            "a leaf count of four",
            Box::new(move |l, _| {
                let x = l.iter_mut().find(|x| leaf_slot(x).is_some()).unwrap();
                let c = leaf_slot(x).unwrap();
                x.meta[c] = (x.meta[c] & 0b1_1111) | 0b1010_0000;
            }),
        ),
        (
            "a node left out",
            Box::new(|l, _| {
                l.pop();
            }),
        ),
        (
            "a primitive left out",
            Box::new(|_, k| {
                k.pop();
            }),
        ),
        ("a primitive twice", Box::new(|_, k| k[1] = k[0])),
        (
            "a face the mesh does not have",
            Box::new(|_, k| {
                let i = k
                    .iter()
                    .position(|p| matches!(p, PrimitiveKey::Triangle { .. }))
                    .unwrap();
                k[i] = PrimitiveKey::Triangle {
                    mesh: 0,
                    face: 1 << 30,
                };
            }),
        ),
        (
            "a sphere the scene does not have",
            Box::new(|_, k| {
                let i = k
                    .iter()
                    .position(|p| matches!(p, PrimitiveKey::Analytic { .. }))
                    .unwrap();
                k[i] = PrimitiveKey::Analytic { shape: 0 };
            }),
        ),
        (
            "an analytic shape listed twice (the disk for the sphere)",
            Box::new(|_, k| {
                let i = k
                    .iter()
                    .position(|p| *p == PrimitiveKey::Analytic { shape: 1 })
                    .unwrap();
                k[i] = PrimitiveKey::Analytic { shape: 6 };
            }),
        ),
    ];
    for (what, change) in changes {
        let (bits, from_cache) = build_with_changed(&d, &cache, |l, k| change(l, k));
        assert!(!from_cache, "{what}: the tree is refused, the scene built");
        assert_eq!(bits, built, "{what}");
        assert!(
            render_with(&d, Some(&cache)).1,
            "{what}: the rebuilt cache is read"
        );
    }
    // Unchanged, the same path through store and load is read.
    let (bits, from_cache) = build_with_changed(&d, &cache, |_, _| {});
    assert!(from_cache);
    assert_eq!(bits, built);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn render_and_info_take_the_geometry_from_the_cache_folder() {
    let dir = scratch("geometry-cache-cli");
    let scene: PathBuf = dir.join("scene.toml");
    std::fs::write(&scene, scene_text(8, 1, 1.3)).unwrap();
    let cache = dir.join("cache");
    let (s, c) = (scene.to_str().unwrap(), cache.to_str().unwrap());
    let info = run(&["info", s, "--geometry-cache", c]);
    assert!(info.status.success(), "{}", stderr(&info));
    let out = String::from_utf8_lossy(&info.stdout);
    assert!(out.contains("geometry: built and stored in"), "{out}");
    let files: Vec<_> = std::fs::read_dir(&cache).unwrap().collect();
    assert_eq!(files.len(), 1, "one cache file");
    let a = dir.join("a.exr");
    let b = dir.join("b.exr");
    let with = run(&[s, "-o", a.to_str().unwrap(), "-q", "--geometry-cache", c]);
    assert!(with.status.success(), "{}", stderr(&with));
    assert!(
        stderr(&with).is_empty(),
        "a cache hit is silent: {}",
        stderr(&with)
    );
    let without = run(&[s, "-o", b.to_str().unwrap(), "-q"]);
    assert!(without.status.success());
    assert_eq!(
        read_exr(&a),
        read_exr(&b),
        "the same pixels with and without the cache"
    );
    let info = run(&["info", s, "--geometry-cache", c]);
    assert!(String::from_utf8_lossy(&info.stdout).contains("geometry: read from"));

    // LIMN_BVH_BUILD forcing another preset: that tree is built, with a
    // note naming both, and stored for the next such render.
    let forced = |out: &Path| {
        common::cli::render_bin()
            .env("LIMN_BVH_BUILD", "slow")
            .args([s, "-o", out.to_str().unwrap(), "-q", "--geometry-cache", c])
            .output()
            .unwrap()
    };
    let slow = forced(&a);
    assert!(slow.status.success(), "{}", stderr(&slow));
    assert!(
        stderr(&slow).contains("preset; this render's is slow: building it instead"),
        "{}",
        stderr(&slow)
    );
    let again = forced(&a);
    assert!(stderr(&again).is_empty(), "read: {}", stderr(&again));
    assert!(
        run(&[s, "-o", a.to_str().unwrap(), "-q", "--geometry-cache", c])
            .status
            .success()
    );

    // A damaged file: a warning naming it, the same image, exit 0.
    let file = std::fs::read_dir(&cache)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let mut bytes = std::fs::read(&file).unwrap();
    let n = bytes.len();
    bytes[n / 3] ^= 1;
    std::fs::write(&file, &bytes).unwrap();
    let damaged = run(&[s, "-o", a.to_str().unwrap(), "-q", "--geometry-cache", c]);
    assert!(damaged.status.success(), "{}", stderr(&damaged));
    let e = stderr(&damaged);
    assert!(
        e.contains("warning: geometry cache") && e.contains(file.to_str().unwrap()),
        "{e}"
    );
    assert_eq!(read_exr(&a), read_exr(&b));
    let _ = std::fs::remove_dir_all(&dir);
}
