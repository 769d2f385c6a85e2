//! What the fuzzers run, shared by the libFuzzer targets (fuzz_targets/)
//! and the stable-toolchain mutation fuzzer (examples/fuzz.rs). Each entry
//! point takes arbitrary bytes and must return without panicking,
//! whatever they are: an `Err` is the right answer to bad input.
//!
//! Scenes are parsed as if they lived in a folder that does not exist, so
//! no fuzzed path reaches a real file. Meshes and images are written to a
//! per-process scratch file (the loaders read paths) and loaded; a mesh
//! that loads is also built into a scene and traced, and a scene that
//! builds is rendered at 2×2 pixels, so that the BVH, the render frame and
//! the integrator see the fuzzed geometry too.
#![allow(dead_code)]

use glam::{DMat4, DVec3, Vec2};
use limn::scene::description::*;
use std::path::{Path, PathBuf};

fn scratch(ext: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("limn-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    dir.join(format!("input.{ext}"))
}

/// Render a built scene at 2×2 pixels, one sample, a few bounces, and trace
/// a handful of rays: nothing may panic, and no sample may be non-finite
/// (the render counts and drops those; for a valid scene there must be
/// none).
fn exercise(desc: &mut SceneDescription) {
    desc.render.width = 2;
    desc.render.height = 2;
    desc.render.spp = 1;
    desc.render.max_depth = 4;
    let Ok(scene) = limn::build::build_scene(desc) else {
        return;
    };
    let (_film, stats) = limn::render::render(&scene, 0..1, &|_, _, _| {});
    assert_eq!(
        stats.dropped_samples, 0,
        "non-finite radiance in a valid scene"
    );
    for (x, y) in [(0.5, 0.5), (1.0, 1.0), (0.0, 2.0), (1.9, 0.1)] {
        let ray = scene.camera.generate_ray(Vec2::new(x, y));
        if let Some(si) = scene.intersect(&ray) {
            assert!(si.p.is_finite() && si.n.is_finite() && si.t.is_finite());
        }
    }
}

/// A scene file's text.
pub fn scene(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("/nonexistent/limn-fuzz/scene.toml");
    if let Ok(mut desc) = limn::scene::parse_scene_str(text, path) {
        let _ = limn::scene::limits::check_render_budget(&desc);
        exercise(&mut desc);
    }
}

fn mesh_file(data: &[u8], ext: &str) {
    let path = scratch(ext);
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let Ok(mesh) = limn::io::meshfile::load_mesh(&path) else {
        return;
    };
    // Whatever loads must be valid mesh data.
    let n = mesh.positions.len() as u32;
    assert!(mesh.triangles.iter().flatten().all(|&i| i < n));
    assert!(mesh.positions.iter().all(|p| p.is_finite()));
    // Build it (inline) in front of a camera, and render.
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(a, b), p| {
            (a.min(*p), b.max(*p))
        });
    let centre = 0.5 * (lo + hi);
    let size = (hi - lo).max_element().max(1e-30);
    let mut desc = SceneDescription {
        file: PathBuf::from("/nonexistent/limn-fuzz/mesh.toml"),
        render: RenderSettings {
            width: 2,
            height: 2,
            spp: 1,
            max_depth: 4,
            ..RenderSettings::default()
        },
        camera: CameraDesc {
            eye: centre + DVec3::new(0.3, 0.2, 2.0) * size,
            look_at: centre,
            up: DVec3::Y,
            fov: 40.0,
            fov_axis: FovAxis::X,
            clip: None,
        },
        materials: vec![MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(DVec3::splat(0.5)),
            one_sided: false,
        }],
        shapes: vec![ShapeDesc {
            name: "fuzzed".into(),
            material: 0,
            emission: Some(DVec3::ONE),
            geometry: GeometryDesc::Mesh {
                source: MeshSource::Inline(mesh),
                transform: DMat4::IDENTITY,
                normals: NormalsMode::Auto,
                subdivision: None,
            },
        }],
        point_lights: vec![],
        environment: Some(DVec3::splat(0.5)),
        environment_map: None,
    };
    if desc.camera.eye.is_finite() && desc.camera.eye != desc.camera.look_at {
        exercise(&mut desc);
    }
}

/// A Wavefront OBJ file.
pub fn obj(data: &[u8]) {
    mesh_file(data, "obj");
}

/// A glTF file: binary (.glb) when it starts with the GLB magic, else JSON.
pub fn gltf(data: &[u8]) {
    mesh_file(
        data,
        if data.starts_with(b"glTF") {
            "glb"
        } else {
            "gltf"
        },
    );
}

/// An image texture: PNG, JPEG or EXR by its magic number (PNG otherwise).
pub fn image(data: &[u8]) {
    let ext = if data.starts_with(b"\x76\x2f\x31\x01") {
        "exr"
    } else if data.starts_with(b"\xff\xd8") {
        "jpg"
    } else {
        "png"
    };
    let path = scratch(ext);
    if std::fs::write(&path, data).is_err() {
        return;
    }
    if let Ok(img) = limn::io::image::load_image_texture(&path, &Default::default()) {
        let _ = img;
    }
}
