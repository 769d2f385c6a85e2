//! Scene descriptions built in code, so tests can enter the pipeline after
//! parsing; `cli` for the tests that run the `render` binary.
#![allow(dead_code)]

pub mod cli;

use glam::{DMat4, DVec2, DVec3};
use limn::build::build_scene;
use limn::render::film::Film;
use limn::scene::description::*;
use limn::world::Scene;
use std::path::PathBuf;

pub fn settings(width: u32, height: u32, spp: u32) -> RenderSettings {
    RenderSettings {
        width,
        height,
        spp,
        ..RenderSettings::default()
    }
}

pub fn camera(eye: [f64; 3], look_at: [f64; 3], fov: f64) -> CameraDesc {
    CameraDesc {
        eye: DVec3::from(eye),
        look_at: DVec3::from(look_at),
        up: DVec3::Y,
        fov,
        fov_axis: FovAxis::X,
        clip: None,
    }
}

pub fn empty_scene(render: RenderSettings, camera: CameraDesc) -> SceneDescription {
    SceneDescription {
        file: PathBuf::from("test.toml"),
        render,
        camera,
        materials: vec![],
        shapes: vec![],
        point_lights: vec![],
        environment: None,
        environment_map: None,
    }
}

pub fn diffuse(r: f64) -> MaterialDesc {
    MaterialDesc::Diffuse {
        reflectance: TextureDesc::Constant(DVec3::splat(r)),
        one_sided: false,
    }
}

/// A conductor's (alpha_u, alpha_v, distribution); panics on any other
/// material.
pub fn conductor_microfacets(m: &MaterialDesc) -> (f64, f64, Distribution) {
    match *m {
        MaterialDesc::Conductor {
            alpha_u,
            alpha_v,
            distribution,
            ..
        } => (alpha_u, alpha_v, distribution),
        ref m => panic!("not a conductor: {m:?}"),
    }
}

pub fn add_material(d: &mut SceneDescription, m: MaterialDesc) -> usize {
    d.materials.push(m);
    d.materials.len() - 1
}

pub fn sphere(center: [f64; 3], radius: f64, material: usize, emission: Option<f64>) -> ShapeDesc {
    ShapeDesc {
        name: "sphere".into(),
        material,
        emission: emission.map(DVec3::splat),
        geometry: GeometryDesc::Sphere {
            center: DVec3::from(center),
            radius,
        },
    }
}

pub fn rectangle(transform: DMat4, material: usize, emission: Option<f64>) -> ShapeDesc {
    ShapeDesc {
        name: "rectangle".into(),
        material,
        emission: emission.map(DVec3::splat),
        geometry: GeometryDesc::Rectangle { transform },
    }
}

pub fn inline_mesh(
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    uvs: Option<Vec<DVec2>>,
    material: usize,
) -> ShapeDesc {
    let n = triangles.len();
    let (uvs, uv_triangles) = match uvs {
        Some(u) => (u, triangles.iter().map(|t| Some(*t)).collect()),
        None => (vec![], vec![None; 0]),
    };
    let _ = n;
    ShapeDesc {
        name: "mesh".into(),
        material,
        emission: None,
        geometry: GeometryDesc::Mesh {
            source: MeshSource::Inline(limn::geometry::mesh::MeshData {
                positions,
                triangles,
                uvs,
                uv_triangles,
                normals: vec![],
                normal_triangles: vec![],
            }),
            transform: DMat4::IDENTITY,
            normals: NormalsMode::Flat,
            subdivision: None,
        },
    }
}

pub fn build(d: &SceneDescription) -> Scene {
    build_scene(d).expect("test scene builds")
}

/// Render on the current rayon pool; returns the film.
pub fn render(scene: &Scene) -> Film {
    limn::render::render(scene, 0..scene.settings.spp, &|_, _, _| {}).0
}

/// The bits of every pixel's weighted sum and weight, for comparing films
/// exactly.
pub fn film_bits(film: &Film) -> Vec<u64> {
    (0..film.pixels.len())
        .flat_map(|i| {
            let (p, l) = (film.pixels[i], film.light_at(i));
            [
                p.weighted.x.to_bits(),
                p.weighted.y.to_bits(),
                p.weighted.z.to_bits(),
                p.weight.to_bits(),
                l.sum.x.to_bits(),
                l.sum.y.to_bits(),
                l.sum.z.to_bits(),
                l.sum_sq.x.to_bits(),
                l.batches,
            ]
        })
        .collect()
}

/// The mean of channel `c` over every sample of the film, and its standard
/// error (the camera's samples; light tracing's share is left out).
pub fn film_mean_and_se(film: &Film, c: usize) -> (f64, f64) {
    let (mut sum, mut sum_sq, mut n) = (0.0, 0.0, 0.0);
    for p in &film.pixels {
        sum += p.sum[c];
        sum_sq += p.sum_sq[c];
        n += p.count as f64;
    }
    let mean = sum / n;
    (mean, ((sum_sq / n - mean * mean).max(0.0) / n).sqrt())
}

/// Per-pixel mean and the standard error of that mean, from the film's sums.
pub fn pixel_mean_and_se(film: &Film, i: usize) -> (DVec3, DVec3) {
    let s = film.pixels[i];
    let n = s.count as f64;
    let mean = s.sum / n;
    let var = (s.sum_sq / n - mean * mean).max(DVec3::ZERO) * (n / (n - 1.0).max(1.0));
    // Light tracing's share of the pixel, independent of the camera's.
    let l = film.light_at(i);
    (
        mean + l.mean(),
        (var / n + l.mean_variance()).map(f64::sqrt),
    )
}

/// Read an RGB EXR: (width, height, pixels row by row from the top).
pub fn read_exr(path: &std::path::Path) -> (usize, usize, Vec<[f32; 3]>) {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| {
            (
                res.width(),
                res.height(),
                vec![[0.0f32; 3]; res.width() * res.height()],
            )
        },
        |(w, _, px): &mut (usize, usize, Vec<[f32; 3]>),
         pos,
         (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .expect("readable EXR");
    image.layer_data.channel_data.pixels
}

/// A fresh, empty scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("limn-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `../shared/meshes`, the public meshes the tests read. Absent, the tests
/// that need it fail, naming it, unless `LIMN_NO_SHARED_MESHES` is set:
/// then they say loudly that they are skipped (`.ci/run` sets it only where
/// the folder is missing, and prints that it did).
pub fn shared_meshes() -> Option<PathBuf> {
    shared_folder("meshes")
}

/// `../shared/mitsuba-scenes`, the public Mitsuba 3 scenes, as
/// [`shared_meshes`] (the same variable skips both).
pub fn shared_mitsuba_scenes() -> Option<PathBuf> {
    shared_folder("mitsuba-scenes")
}

fn shared_folder(name: &str) -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared")
        .join(name);
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("LIMN_NO_SHARED_MESHES").is_some() {
        eprintln!(
            "*** SKIPPED: {} is absent and LIMN_NO_SHARED_MESHES is set ***",
            dir.display()
        );
        return None;
    }
    panic!(
        "{} is absent: this test reads the shared files there (set LIMN_NO_SHARED_MESHES=1 \
         to skip such tests knowingly)",
        dir.display()
    );
}
