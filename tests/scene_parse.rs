//! Scene parsing and validation against `docs/scene-format.md`.

mod common;

use glam::{DMat4, DVec2, DVec3};
use limn::error::{Error, ErrorKind};
use limn::scene::description::{
    BetaRule, Distribution, FilterKind, FovAxis, GeometryDesc, IntegratorKind, LightSelection,
    MaterialDesc, MeshSource, NormalsMode, SamplerKind, SphereSampling, TextureDesc, TextureFilter,
    WrapMode, DEFAULT_LIGHT_PATHS, DEFAULT_TEXTURE_FILTER,
};
use limn::scene::{parse_scene_str, SceneDescription};
use std::path::{Path, PathBuf};

const SCENE: &str = "scenes/test.toml";

/// The lines joined, so that line `n` of the document is `lines[n - 1]`.
fn doc(lines: &[&str]) -> String {
    let mut s = lines.join("\n");
    s.push('\n');
    s
}

/// Four lines of camera, for scenes that need one.
const CAMERA: [&str; 4] = [
    "[camera]",
    "eye = [0, 0, 5]",
    "look_at = [0, 0, 0]",
    "fov = 40",
];

fn with_camera(rest: &[&str]) -> String {
    let mut lines: Vec<&str> = CAMERA.to_vec();
    lines.extend_from_slice(rest);
    doc(&lines)
}

/// `top` (top-level keys, which must come before any table header), then
/// the camera, then `rest`.
fn camera_after(top: &[&str], rest: &[&str]) -> String {
    let mut lines: Vec<&str> = top.to_vec();
    lines.extend_from_slice(&CAMERA);
    lines.extend_from_slice(rest);
    doc(&lines)
}

fn parse(text: &str) -> SceneDescription {
    match parse_scene_str(text, Path::new(SCENE)) {
        Ok(s) => s,
        Err(e) => panic!("unexpected error: {e}\n--- scene ---\n{text}"),
    }
}

fn fail(text: &str) -> Error {
    match parse_scene_str(text, Path::new(SCENE)) {
        Ok(s) => panic!("expected an error, got {s:?}\n--- scene ---\n{text}"),
        Err(e) => e,
    }
}

/// Parsing fails with an input error at exactly this key, line and column.
#[track_caller]
fn fails_at(text: &str, key: &str, line: usize, column: usize) -> Error {
    let e = fail(text);
    assert_eq!(e.kind, ErrorKind::Input, "{e}");
    assert_eq!(e.place.file.as_deref(), Some(Path::new(SCENE)), "{e}");
    assert_eq!(e.place.key.as_deref(), Some(key), "{e}");
    assert_eq!(
        (e.place.line, e.place.column),
        (Some(line), Some(column)),
        "{e}"
    );
    e
}

#[track_caller]
fn message_has(e: &Error, parts: &[&str]) {
    for p in parts {
        assert!(e.message.contains(p), "message {:?} lacks {p:?}", e.message);
    }
}

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).length() < 1e-12
}

fn shape_transform(s: &SceneDescription, i: usize) -> DMat4 {
    match &s.shapes[i].geometry {
        GeometryDesc::Rectangle { transform } | GeometryDesc::Mesh { transform, .. } => *transform,
        g => panic!("shape {i} has no transform: {g:?}"),
    }
}

fn rectangle_with(transform: &str) -> String {
    let t = format!("transform = {transform}");
    with_camera(&[
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"rectangle\"",
        "material = \"m\"",
        &t,
    ])
}

// ------------------------------------------------------------ defaults ----

#[test]
fn minimal_scene_gets_every_default() {
    let s = parse(&doc(&CAMERA));
    assert_eq!(s.file, PathBuf::from(SCENE));
    let r = &s.render;
    assert_eq!((r.width, r.height, r.spp), (512, 512, 64));
    assert_eq!((r.max_depth, r.rr_depth, r.seed), (8, 5, 0));
    assert_eq!(r.filter, FilterKind::Box);
    assert_eq!(r.integrator, IntegratorKind::Path);
    assert_eq!(r.sphere_sampling, SphereSampling::SolidAngle);
    assert_eq!(r.light_selection, LightSelection::Spatial);
    assert_eq!(r.texture_filter, DEFAULT_TEXTURE_FILTER);
    assert_eq!(r.sampler, SamplerKind::Sobol);
    assert_eq!(r.light_paths, DEFAULT_LIGHT_PATHS);
    assert_eq!(r.footprint_spp, None);
    assert!(!r.hide_emitters);
    let c = &s.camera;
    assert_eq!(c.eye, DVec3::new(0.0, 0.0, 5.0));
    assert_eq!(c.look_at, DVec3::ZERO);
    assert_eq!(c.up, DVec3::Y);
    assert_eq!(c.fov, 40.0);
    assert_eq!(c.fov_axis, FovAxis::X);
    assert!(s.materials.is_empty() && s.shapes.is_empty() && s.point_lights.is_empty());
    assert_eq!(s.environment, None);
}

#[test]
fn render_and_camera_keys_are_read() {
    let s = parse(&doc(&[
        "[render]",
        "width = 320",
        "height = 200",
        "spp = 16",
        "max_depth = -1",
        "rr_depth = 3",
        "seed = 42",
        "filter = \"gaussian\"",
        "integrator = \"normals\"",
        "sphere_sampling = \"area\"",
        "light_selection = \"power\"",
        "texture_filter = \"trilinear\"",
        "sampler = \"independent\"",
        "light_paths = 0.5",
        "footprint_spp = 256",
        "hide_emitters = true",
        "[camera]",
        "type = \"perspective\"",
        "eye = [1, 2, 3]",
        "look_at = [1, 2, 0]",
        "up = [0, 0.5, 0]",
        "fov = 30.5",
        "fov_axis = \"diagonal\"",
    ]));
    let r = &s.render;
    assert_eq!((r.width, r.height, r.spp), (320, 200, 16));
    assert_eq!((r.max_depth, r.rr_depth, r.seed), (-1, 3, 42));
    assert_eq!(r.filter, FilterKind::Gaussian);
    assert_eq!(r.integrator, IntegratorKind::Normals);
    assert_eq!(r.sphere_sampling, SphereSampling::Area);
    assert_eq!(r.light_selection, LightSelection::Power);
    assert_eq!(r.texture_filter, TextureFilter::Trilinear);
    assert_eq!(r.sampler, SamplerKind::Independent);
    assert_eq!(r.light_paths, 0.5);
    assert_eq!(r.footprint_spp, Some(256));
    assert!(r.hide_emitters);
    assert_eq!(s.camera.up, DVec3::new(0.0, 0.5, 0.0));
    assert_eq!(s.camera.fov, 30.5);
    assert_eq!(s.camera.fov_axis, FovAxis::Diagonal);
}

#[test]
fn plastic_and_beckmann_keys() {
    let s = parse(&with_camera(&[
        "[materials.p]",
        "type = \"plastic\"",
        "[materials.q]",
        "type = \"plastic\"",
        "reflectance = [0.1, 0.2, 0.3]",
        "ior = 1.7",
        "ext_ior = 1.1",
        "roughness = 0.2",
        "distribution = \"beckmann\"",
        "specular_reflectance = 0.5",
        "nonlinear = true",
        "two_sided = false",
        "[materials.c]",
        "type = \"conductor\"",
        "eta = 1",
        "k = 3",
        "roughness = 0.1",
        "distribution = \"beckmann\"",
        "specular_reflectance = [0.9, 0.6, 0.3]",
    ]));
    assert_eq!(
        s.materials[0],
        MaterialDesc::Plastic {
            reflectance: TextureDesc::Constant(DVec3::splat(0.5)),
            ior: 1.5,
            ext_ior: 1.0,
            roughness: 0.0,
            distribution: Distribution::Ggx,
            specular_reflectance: DVec3::ONE,
            nonlinear: false,
            one_sided: false,
        }
    );
    assert_eq!(
        s.materials[1],
        MaterialDesc::Plastic {
            reflectance: TextureDesc::Constant(DVec3::new(0.1, 0.2, 0.3)),
            ior: 1.7,
            ext_ior: 1.1,
            roughness: 0.2,
            distribution: Distribution::Beckmann,
            specular_reflectance: DVec3::splat(0.5),
            nonlinear: true,
            one_sided: true,
        }
    );
    assert!(matches!(
        s.materials[2],
        MaterialDesc::Conductor {
            distribution: Distribution::Beckmann,
            specular_reflectance,
            ..
        } if specular_reflectance == DVec3::new(0.9, 0.6, 0.3)
    ));
    // A coating of the medium's own index, an unknown distribution and a
    // key plastic does not read are errors at their place.
    let e = fails_at(
        &with_camera(&["[materials.p]", "type = \"plastic\"", "ior = 1.0"]),
        "materials.p.ior",
        7,
        7,
    );
    assert!(e.to_string().contains("equals ext_ior"), "{e}");
    let e = fails_at(
        &with_camera(&[
            "[materials.c]",
            "type = \"conductor\"",
            "eta = 1",
            "k = 1",
            "distribution = \"phong\"",
        ]),
        "materials.c.distribution",
        9,
        16,
    );
    assert!(e.to_string().contains("ggx"), "{e}");
    let e = fail(&with_camera(&[
        "[materials.p]",
        "type = \"plastic\"",
        "eta = 1",
    ]));
    assert!(e.to_string().contains("eta"), "{e}");
}

#[test]
fn environment_map_keys() {
    let s = parse(&with_camera(&[
        "[environment]",
        "file = \"sky.exr\"",
        "scale = 2.5",
        "transform = { rotate = { axis = [0, 1, 0], angle = 90 }, translate = [1, 2, 3] }",
    ]));
    assert_eq!(s.environment, None);
    let e = s.environment_map.as_ref().expect("a map");
    assert_eq!(e.file, Path::new(SCENE).parent().unwrap().join("sky.exr"));
    assert_eq!(e.scale, 2.5);
    // A quarter turn about +y takes +x to −z; the translation is ignored.
    let x = e.to_world * DVec3::X;
    assert!(close(x, DVec3::new(0.0, 0.0, -1.0)), "{x}");
    assert!(s.input_files().contains(&e.file));
    // Defaults: scale 1, no turn.
    let s = parse(&with_camera(&["[environment]", "file = \"sky.exr\""]));
    let e = s.environment_map.unwrap();
    assert_eq!((e.scale, e.to_world), (1.0, glam::DMat3::IDENTITY));

    // A radiance beside a file, a scale without one, a negative scale and
    // a transform that is not a rotation are errors at their place.
    let e = fails_at(
        &with_camera(&["[environment]", "file = \"sky.exr\"", "radiance = 1"]),
        "environment.radiance",
        7,
        12,
    );
    message_has(&e, &["file"]);
    let e = fails_at(
        &with_camera(&["[environment]", "radiance = 1", "scale = 2"]),
        "environment.scale",
        7,
        9,
    );
    message_has(&e, &["file"]);
    fails_at(
        &with_camera(&["[environment]", "file = \"sky.exr\"", "scale = -1"]),
        "environment.scale",
        7,
        9,
    );
    let e = fail(&with_camera(&[
        "[environment]",
        "file = \"sky.exr\"",
        "transform = { scale = [1, 2, 1] }",
    ]));
    assert_eq!(e.place.key.as_deref(), Some("environment.transform"), "{e}");
    message_has(&e, &["rotation"]);
    let e = fail(&with_camera(&[
        "[environment]",
        "file = \"sky.exr\"",
        "transform = { scale = [-1, 1, 1] }",
    ]));
    message_has(&e, &["rotation"]);
    let e = fail(&with_camera(&["[environment]", "scale = 2"]));
    message_has(&e, &["file"]);
}

#[test]
fn material_and_shape_defaults() {
    let s = parse(&with_camera(&[
        "[materials.d]",
        "type = \"diffuse\"",
        "[materials.c]",
        "type = \"conductor\"",
        "eta = [0.2, 0.9, 1.1]",
        "k = 3",
        "[materials.g]",
        "type = \"dielectric\"",
        "[[shapes]]",
        "type = \"mesh\"",
        "material = \"g\"",
        "file = \"bunny.obj\"",
        "subdivision = { levels = 2 }",
        "[[shapes]]",
        "type = \"rectangle\"",
        "material = \"d\"",
        "name = \"floor\"",
    ]));
    assert_eq!(
        s.materials[0],
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(DVec3::splat(0.5)),
            one_sided: false,
        }
    );
    assert_eq!(
        s.materials[1],
        MaterialDesc::Conductor {
            eta: DVec3::new(0.2, 0.9, 1.1),
            k: DVec3::splat(3.0),
            alpha_u: 0.0,
            alpha_v: 0.0,
            distribution: Distribution::Ggx,
            specular_reflectance: DVec3::ONE,
            one_sided: false,
        }
    );
    assert_eq!(
        s.materials[2],
        MaterialDesc::Dielectric {
            ior: 1.5,
            ext_ior: 1.0
        }
    );
    assert_eq!(s.shapes[0].name, "shapes[0]");
    assert_eq!(s.shapes[0].material, 2);
    assert_eq!(s.shapes[0].emission, None);
    match &s.shapes[0].geometry {
        GeometryDesc::Mesh {
            transform,
            normals,
            subdivision,
            ..
        } => {
            assert_eq!(*transform, DMat4::IDENTITY);
            assert_eq!(*normals, NormalsMode::Auto);
            let sd = subdivision.as_ref().unwrap();
            assert_eq!((sd.levels, sd.beta, sd.limit), (2, BetaRule::Loop, true));
        }
        g => panic!("{g:?}"),
    }
    assert_eq!(s.shapes[1].name, "floor");
    assert_eq!(s.shapes[1].material, 0);
    assert_eq!(shape_transform(&s, 1), DMat4::IDENTITY);
}

#[test]
fn materials_are_indexed_in_file_order() {
    let s = parse(&with_camera(&[
        "[materials.zinc]",
        "type = \"conductor\"",
        "eta = 1",
        "k = 1",
        "[materials.amber]",
        "type = \"dielectric\"",
        "ior = 1.55",
        "[materials.matte]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"sphere\"",
        "material = \"matte\"",
        "center = [0, 0, 0]",
        "radius = 1",
        "[[shapes]]",
        "type = \"sphere\"",
        "material = \"zinc\"",
        "center = [0, 0, 0]",
        "radius = 1",
        "[[shapes]]",
        "type = \"sphere\"",
        "material = \"amber\"",
        "center = [0, 0, 0]",
        "radius = 1",
    ]));
    assert!(matches!(s.materials[0], MaterialDesc::Conductor { .. }));
    assert!(matches!(s.materials[1], MaterialDesc::Dielectric { ior, .. } if ior == 1.55));
    assert!(matches!(s.materials[2], MaterialDesc::Diffuse { .. }));
    let idx: Vec<usize> = s.shapes.iter().map(|s| s.material).collect();
    assert_eq!(idx, vec![2, 0, 1]);
}

#[test]
fn example_scene_from_the_spec_parses() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scene-format.md"))
            .unwrap();
    let start = text.find("## Example").unwrap();
    let body = &text[start..];
    let from = body.find("```toml\n").unwrap() + "```toml\n".len();
    let to = from + body[from..].find("```").unwrap();
    let s = parse(&body[from..to]);

    assert_eq!((s.render.width, s.render.height), (256, 256));
    assert_eq!((s.render.spp, s.render.max_depth), (64, 8));
    assert_eq!(s.camera.eye, DVec3::new(0.0, 1.0, 3.9));
    assert_eq!(s.camera.look_at, DVec3::new(0.0, 1.0, 0.0));
    assert_eq!(s.camera.fov, 39.3);
    assert_eq!(
        s.materials,
        vec![
            MaterialDesc::Diffuse {
                reflectance: TextureDesc::Constant(DVec3::splat(0.8)),
                one_sided: false,
            },
            MaterialDesc::Dielectric {
                ior: 1.5,
                ext_ior: 1.0
            },
        ]
    );
    assert_eq!(s.shapes.len(), 3);
    assert_eq!(s.shapes[0].emission, Some(DVec3::new(17.0, 12.0, 4.0)));
    let m = shape_transform(&s, 0);
    // Scale 0.25, +90° about x (local +y to world +z), up to y = 1.99.
    assert!(close(
        m.transform_point3(DVec3::new(1.0, 0.0, 0.0)),
        DVec3::new(0.25, 1.99, 0.0)
    ));
    assert!(close(
        m.transform_point3(DVec3::new(0.0, 1.0, 0.0)),
        DVec3::new(0.0, 1.99, 0.25)
    ));
    // The light faces down: local +z goes to world -y.
    assert!(close(
        m.transform_vector3(DVec3::Z),
        DVec3::new(0.0, -0.25, 0.0)
    ));
    assert_eq!(
        s.shapes[1].geometry,
        GeometryDesc::Sphere {
            center: DVec3::new(0.0, 0.5, 0.0),
            radius: 0.5
        }
    );
    assert_eq!(s.shapes[1].material, 1);
    match &s.shapes[2].geometry {
        GeometryDesc::Mesh {
            source: MeshSource::File { path, place },
            subdivision,
            ..
        } => {
            assert_eq!(path, &PathBuf::from("scenes/meshes/icosahedron.obj"));
            assert_eq!(place.key.as_deref(), Some("shapes[2].file"));
            assert_eq!(subdivision.as_ref().unwrap().levels, 3);
        }
        g => panic!("{g:?}"),
    }
}

// ------------------------------------------------------ values parsed ----

#[test]
fn single_number_colours_spread_to_rgb() {
    let s = parse(&with_camera(&[
        "[environment]",
        "radiance = 0.75",
        "[materials.m]",
        "type = \"diffuse\"",
        "reflectance = 0.25",
        "[[shapes]]",
        "type = \"sphere\"",
        "material = \"m\"",
        "center = [0, 0, 0]",
        "radius = 1",
        "emission = 3",
        "[[lights]]",
        "type = \"point\"",
        "position = [1, 2, 3]",
        "intensity = 10",
    ]));
    assert_eq!(s.environment, Some(DVec3::new(0.75, 0.75, 0.75)));
    assert_eq!(
        s.materials[0],
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(DVec3::new(0.25, 0.25, 0.25)),
            one_sided: false,
        }
    );
    assert_eq!(s.shapes[0].emission, Some(DVec3::new(3.0, 3.0, 3.0)));
    assert_eq!(s.point_lights.len(), 1);
    assert_eq!(s.point_lights[0].position, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(s.point_lights[0].intensity, DVec3::new(10.0, 10.0, 10.0));
}

#[test]
fn transform_scales_then_rotates_then_translates() {
    let s = parse(&rectangle_with(
        "{ translate = [0, 0, 5], rotate = { axis = [0, 0, 1], angle = 90 }, scale = [2, 1, 1] }",
    ));
    let m = shape_transform(&s, 0);
    // (1,0,0) -> scale (2,0,0) -> +90° about z (0,2,0) -> translate (0,2,5).
    assert!(close(
        m.transform_point3(DVec3::new(1.0, 0.0, 0.0)),
        DVec3::new(0.0, 2.0, 5.0)
    ));
    // (0,1,0) -> scale (0,1,0) -> rotate (-1,0,0) -> translate (-1,0,5).
    assert!(close(
        m.transform_point3(DVec3::new(0.0, 1.0, 0.0)),
        DVec3::new(-1.0, 0.0, 5.0)
    ));
}

#[test]
fn rotation_is_right_handed_and_axis_is_normalised() {
    // +90° about x takes +z to -y (the spec's example).
    let s = parse(&rectangle_with(
        "{ rotate = { axis = [1, 0, 0], angle = 90 } }",
    ));
    let m = shape_transform(&s, 0);
    assert!(close(
        m.transform_point3(DVec3::Z),
        DVec3::new(0.0, -1.0, 0.0)
    ));
    assert!(close(
        m.transform_point3(DVec3::Y),
        DVec3::new(0.0, 0.0, 1.0)
    ));
    // A long axis is the same axis: no scaling creeps in.
    let s = parse(&rectangle_with(
        "{ rotate = { axis = [0, 7, 0], angle = 90 } }",
    ));
    let m = shape_transform(&s, 0);
    // +90° about y takes +z to +x.
    assert!(close(
        m.transform_point3(DVec3::Z),
        DVec3::new(1.0, 0.0, 0.0)
    ));
    assert!(close(
        m.transform_point3(DVec3::X),
        DVec3::new(0.0, 0.0, -1.0)
    ));
}

#[test]
fn uniform_scale_and_translation_alone() {
    let s = parse(&rectangle_with("{ scale = 3, translate = [1, -2, 0.5] }"));
    let m = shape_transform(&s, 0);
    assert!(close(
        m.transform_point3(DVec3::new(1.0, 1.0, 1.0)),
        DVec3::new(4.0, 1.0, 3.5)
    ));
}

#[test]
fn matrix_is_row_major() {
    let s = parse(&rectangle_with(
        "{ matrix = [0, -1, 0, 7,  1, 0, 0, 8,  0, 0, 1, 9,  0, 0, 0, 1] }",
    ));
    let m = shape_transform(&s, 0);
    // Translation is the last column of the rows as written.
    assert!(close(
        m.transform_point3(DVec3::ZERO),
        DVec3::new(7.0, 8.0, 9.0)
    ));
    // Row-major [[0,-1,0],[1,0,0],[0,0,1]] takes +x to +y.
    assert!(close(
        m.transform_vector3(DVec3::X),
        DVec3::new(0.0, 1.0, 0.0)
    ));
    assert!(close(
        m.transform_vector3(DVec3::Y),
        DVec3::new(-1.0, 0.0, 0.0)
    ));
}

#[test]
fn a_disk_takes_a_transform_and_nothing_a_sphere_has() {
    let s = parse(&with_camera(&[
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"disk\"",
        "material = \"m\"",
        "transform = { scale = [2, 1, -1], translate = [0, 1, 0] }",
    ]));
    let GeometryDesc::Disk { transform } = s.shapes[0].geometry else {
        panic!("{:?}", s.shapes[0].geometry)
    };
    assert!(close(
        transform.transform_point3(DVec3::new(1.0, 1.0, 0.0)),
        DVec3::new(2.0, 2.0, 0.0)
    ));
    // The mirroring scale turns its front to −z.
    let g = limn::build::shapes::shape_geometry(&s.shapes[0], u64::MAX).unwrap();
    let limn::build::shapes::WorldGeometry::Disk { flip, .. } = g else {
        panic!("not a disk")
    };
    assert!(flip);
    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "[[shapes]]",
            "type = \"disk\"",
            "material = \"m\"",
            "radius = 2",
        ]),
        "shapes[0].radius",
        10,
        1,
    );
    message_has(&e, &["a disk"]);
}

#[test]
fn tiny_but_invertible_matrix_is_accepted() {
    let s = parse(&rectangle_with(
        "{ matrix = [1e-200, 0, 0, 0,  0, 1e-200, 0, 0,  0, 0, 1e-200, 0,  0, 0, 0, 1] }",
    ));
    let m = shape_transform(&s, 0);
    assert_eq!(m.x_axis.x, 1e-200);
}

#[test]
fn dotted_keys_and_sub_tables_work() {
    let s = parse(&camera_after(
        &["materials.m.type = \"diffuse\""],
        &[
            "[[shapes]]",
            "type = \"rectangle\"",
            "material = \"m\"",
            "transform.translate = [0, 0, 2]",
            "[[shapes]]",
            "type = \"rectangle\"",
            "material = \"m\"",
            "[shapes.transform]",
            "scale = 2",
        ],
    ));
    let t0 = shape_transform(&s, 0);
    assert!(close(
        t0.transform_point3(DVec3::ZERO),
        DVec3::new(0.0, 0.0, 2.0)
    ));
    let t1 = shape_transform(&s, 1);
    assert!(close(
        t1.transform_point3(DVec3::X),
        DVec3::new(2.0, 0.0, 0.0)
    ));
}

#[test]
fn textures_are_read() {
    let s = parse(&with_camera(&[
        "[materials.chk]",
        "type = \"diffuse\"",
        "reflectance = { texture = \"checkerboard\", color0 = 0.1, color1 = [0.9, 0.8, 0.7], scale = [4, 2] }",
        "[materials.img]",
        "type = \"diffuse\"",
        "[materials.img.reflectance]",
        "texture = \"image\"",
        "file = \"tex/wood.png\"",
        "[materials.mirrored]",
        "type = \"diffuse\"",
        "reflectance = { texture = \"checkerboard\", color0 = 0, color1 = 1, scale = [4, -2], offset = [0.5, 2] }",
    ]));
    assert_eq!(
        s.materials[0],
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Checkerboard {
                color0: DVec3::splat(0.1),
                color1: DVec3::new(0.9, 0.8, 0.7),
                scale: DVec2::new(4.0, 2.0),
                offset: DVec2::ZERO,
            },
            one_sided: false,
        }
    );
    // limn extensions: a negative scale mirrors, `offset` shifts.
    assert!(matches!(
        s.materials[2],
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Checkerboard { scale, offset, .. },
            ..
        } if scale == DVec2::new(4.0, -2.0) && offset == DVec2::new(0.5, 2.0)
    ));
    let e = fail(&with_camera(&[
        "[materials.flat]",
        "type = \"diffuse\"",
        "reflectance = { texture = \"checkerboard\", color0 = 0, color1 = 1, scale = [4, 0] }",
    ]));
    assert!(e.to_string().contains("must not be 0"), "{e}");
    match &s.materials[1] {
        MaterialDesc::Diffuse {
            reflectance:
                TextureDesc::Image {
                    file,
                    place,
                    scale,
                    offset,
                    wrap,
                    raw,
                },
            one_sided: false,
        } => {
            assert_eq!(*offset, DVec2::ZERO);
            assert_eq!((*wrap, *raw), (WrapMode::Repeat, false));
            assert_eq!(file, &PathBuf::from("scenes/tex/wood.png"));
            assert_eq!(*scale, DVec2::ONE);
            assert_eq!(place.file.as_deref(), Some(Path::new(SCENE)));
            assert_eq!(place.key.as_deref(), Some("materials.img.reflectance.file"));
            assert_eq!((place.line, place.column), (Some(12), Some(8)));
        }
        m => panic!("{m:?}"),
    }
}

/// limn extensions on image textures: `wrap` (Mitsuba's `wrap_mode`) and
/// `raw`; both only on images, each value checked where it is written.
#[test]
fn image_wrap_and_raw_are_read_and_checked() {
    let image = |extra: &str| {
        with_camera(&[
            "[materials.img]",
            "type = \"diffuse\"",
            &format!("reflectance = {{ texture = \"image\", file = \"w.png\"{extra} }}"),
        ])
    };
    let read = |extra: &str| match &parse(&image(extra)).materials[0] {
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Image { wrap, raw, .. },
            ..
        } => (*wrap, *raw),
        m => panic!("{m:?}"),
    };
    assert_eq!(read(""), (WrapMode::Repeat, false));
    assert_eq!(read(", wrap = \"mirror\""), (WrapMode::Mirror, false));
    assert_eq!(
        read(", wrap = \"clamp\", raw = true"),
        (WrapMode::Clamp, true)
    );
    assert_eq!(
        read(", wrap = \"repeat\", raw = false"),
        (WrapMode::Repeat, false)
    );
    let line = CAMERA.len() + 3;
    let e = fails_at(
        &image(", wrap = \"border\""),
        "materials.img.reflectance.wrap",
        line,
        59,
    );
    assert!(e.to_string().contains("\"repeat\""), "{e}");
    fails_at(
        &image(", raw = 1"),
        "materials.img.reflectance.raw",
        line,
        58,
    );
    let e = fail(&with_camera(&[
        "[materials.chk]",
        "type = \"diffuse\"",
        "reflectance = { texture = \"checkerboard\", color0 = 0, color1 = 1, wrap = \"clamp\" }",
    ]));
    assert!(e.to_string().contains("wrap"), "{e}");
}

#[test]
fn mesh_file_is_resolved_against_the_scene_folder_with_its_place() {
    let text = with_camera(&[
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"mesh\"",
        "material = \"m\"",
        "file   =   \"../meshes/Teapot.OBJ\"",
        "normals = \"smooth\"",
        "subdivision = { levels = 0, beta = \"warren\", limit = false }",
    ]);
    let s = parse_scene_str(&text, Path::new("/data/scenes/a.toml")).unwrap();
    match &s.shapes[0].geometry {
        GeometryDesc::Mesh {
            source: MeshSource::File { path, place },
            normals,
            subdivision,
            ..
        } => {
            assert_eq!(path, &PathBuf::from("/data/scenes/../meshes/Teapot.OBJ"));
            assert_eq!(
                place.file.as_deref(),
                Some(Path::new("/data/scenes/a.toml"))
            );
            assert_eq!(place.key.as_deref(), Some("shapes[0].file"));
            assert_eq!((place.line, place.column), (Some(10), Some(12)));
            assert_eq!(*normals, NormalsMode::Smooth);
            let sd = subdivision.as_ref().unwrap();
            assert_eq!((sd.levels, sd.beta, sd.limit), (0, BetaRule::Warren, false));
        }
        g => panic!("{g:?}"),
    }
    // An absolute path stays as it is.
    let text = text.replace("../meshes/Teapot.OBJ", "/abs/m.glb");
    let s = parse(&text);
    match &s.shapes[0].geometry {
        GeometryDesc::Mesh {
            source: MeshSource::File { path, .. },
            ..
        } => assert_eq!(path, &PathBuf::from("/abs/m.glb")),
        g => panic!("{g:?}"),
    }
}

#[test]
fn inline_mesh_gives_mesh_data() {
    let s = parse(&with_camera(&[
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"mesh\"",
        "material = \"m\"",
        "positions = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]",
        "indices = [[0, 1, 2], [0, 2, 3]]",
        "uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]",
        "vertex_normals = [[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 2]]",
    ]));
    let GeometryDesc::Mesh {
        source: MeshSource::Inline(m),
        ..
    } = &s.shapes[0].geometry
    else {
        panic!("{:?}", s.shapes[0].geometry);
    };
    assert_eq!(m.positions[2], DVec3::new(1.0, 1.0, 0.0));
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.uvs[1], DVec2::new(1.0, 0.0));
    assert_eq!(m.uv_triangles, vec![Some([0, 1, 2]), Some([0, 2, 3])]);
    assert_eq!(m.normals[3], DVec3::new(0.0, 0.0, 2.0));
    assert_eq!(m.normal_triangles, vec![Some([0, 1, 2]), Some([0, 2, 3])]);
}

#[test]
fn inline_mesh_without_attributes_has_empty_attribute_arrays() {
    let s = parse(&with_camera(&[
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"mesh\"",
        "material = \"m\"",
        "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
        "indices = [[0, 1, 2]]",
    ]));
    let GeometryDesc::Mesh {
        source: MeshSource::Inline(m),
        ..
    } = &s.shapes[0].geometry
    else {
        panic!();
    };
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
    assert!(m.uvs.is_empty() && m.uv_triangles.is_empty());
    assert!(m.normals.is_empty() && m.normal_triangles.is_empty());
}

#[test]
fn inline_mesh_positions_at_the_same_place_are_one_vertex() {
    // Two triangles with their own copies of the shared edge (a uv seam).
    let s = parse(&with_camera(&[
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"mesh\"",
        "material = \"m\"",
        "positions = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, -0.0], [1, 1, 0], [0, 1, 0]]",
        "indices = [[0, 1, 2], [3, 4, 5]]",
        "uvs = [[0, 0], [1, 0], [1, 1], [0.5, 0], [1, 0.5], [0, 1]]",
    ]));
    let GeometryDesc::Mesh {
        source: MeshSource::Inline(m),
        ..
    } = &s.shapes[0].geometry
    else {
        panic!();
    };
    assert_eq!(
        m.positions,
        vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0)
        ]
    );
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    // Uvs stay per corner, as given.
    assert_eq!(m.uv_triangles, vec![Some([0, 1, 2]), Some([3, 4, 5])]);
    assert_eq!(m.uvs[3], DVec2::new(0.5, 0.0));
}

// -------------------------------------------------------------- errors ----

#[test]
fn error_display_has_file_line_column_key_and_message() {
    let e = fails_at(&doc(&["[render]", "width = 0"]), "render.width", 2, 9);
    assert_eq!(
        e.to_string(),
        "scenes/test.toml:2:9: render.width: must be >= 1, got 0"
    );
    assert_eq!(e.exit_code(), 2);
}

#[test]
fn a_bad_texture_filter_names_its_key_line_and_column() {
    let e = fails_at(
        &with_camera(&["[render]", "texture_filter = \"mipmap\""]),
        "render.texture_filter",
        6,
        18,
    );
    message_has(
        &e,
        &[
            "one of \"none\", \"bilinear\", \"trilinear\", \"ewa\", \"box\"",
            "mipmap",
        ],
    );
    assert_eq!(e.exit_code(), 2);
    fails_at(
        &with_camera(&["[render]", "texture_filter = 2"]),
        "render.texture_filter",
        6,
        18,
    );
}

#[test]
fn a_hide_emitters_that_is_not_a_boolean_names_its_key_line_and_column() {
    let e = fails_at(
        &with_camera(&["[render]", "hide_emitters = \"yes\""]),
        "render.hide_emitters",
        6,
        17,
    );
    message_has(&e, &["expected true or false", "yes"]);
    assert_eq!(e.exit_code(), 2);
}

#[test]
fn syntax_errors_have_line_and_column() {
    let e = fail(&doc(&["[camera", "fov = 1"]));
    assert_eq!(e.kind, ErrorKind::Input);
    assert_eq!((e.place.line, e.place.column), (Some(1), Some(8)));
    message_has(&e, &["invalid TOML"]);

    // A malformed number: the key and the start of the value.
    let e = fails_at(
        &with_camera(&["[render]", "spp = 1.2.3"]),
        "render.spp",
        6,
        7,
    );
    message_has(&e, &["invalid TOML"]);

    let e = fail(&with_camera(&["[render]", "width = 1", "width = 2"]));
    assert_eq!((e.place.line, e.place.column), (Some(7), Some(1)));
    assert_eq!(e.place.key.as_deref(), Some("render.width"));
    message_has(&e, &["duplicate key"]);
}

#[test]
fn unknown_keys_are_named_with_the_allowed_ones() {
    let e = fails_at(
        &doc(&["[render]", "width = 10", "sampels = 4"]),
        "render.sampels",
        3,
        1,
    );
    message_has(&e, &["unknown key `sampels`", "`spp`", "`sphere_sampling`"]);

    let e = fails_at(
        &with_camera(&["[output]", "file = \"a.png\""]),
        "output",
        5,
        2,
    );
    message_has(&e, &["unknown key `output`", "`camera`", "`shapes`"]);
    // The unknown key is `output`, not the `output.png` table under it.
    fails_at(
        &with_camera(&["[output.png]", "file = \"a.png\""]),
        "output",
        5,
        2,
    );

    let e = fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
            "  fov = 40",
            "  zoom = 2",
        ]),
        "camera.zoom",
        5,
        3,
    );
    message_has(&e, &["`fov_axis`"]);

    let e = fails_at(
        &rectangle_with("{ scale = 2, rotation = { axis = [1, 0, 0], angle = 9 } }"),
        "shapes[0].transform.rotation",
        10,
        26,
    );
    message_has(&e, &["`rotate`", "`matrix`"]);

    let e = fails_at(
        &rectangle_with("{ rotate = { axis = [1, 0, 0], degrees = 9 } }"),
        "shapes[0].transform.rotate.degrees",
        10,
        44,
    );
    message_has(&e, &["`angle`"]);

    let e = fails_at(
        &with_camera(&[
            "[[lights]]",
            "type = \"point\"",
            "position = [0, 0, 0]",
            "power = 3",
        ]),
        "lights[0].power",
        8,
        1,
    );
    message_has(&e, &["`intensity`"]);
}

#[test]
fn keys_of_another_type_are_rejected() {
    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "[[shapes]]",
            "type = \"rectangle\"",
            "material = \"m\"",
            "radius = 2",
        ]),
        "shapes[0].radius",
        10,
        1,
    );
    message_has(&e, &["a rectangle", "transform"]);

    let e = fails_at(
        &with_camera(&[
            "[materials.glass]",
            "type = \"dielectric\"",
            "roughness = 0.1",
        ]),
        "materials.glass.roughness",
        7,
        1,
    );
    message_has(&e, &["a dielectric material", "ior, ext_ior"]);

    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "reflectance = { texture = \"image\", file = \"a.png\", color0 = 1 }",
        ]),
        "materials.m.reflectance.color0",
        7,
        52,
    );
    message_has(&e, &["an image texture"]);
}

#[test]
fn wrong_types_name_what_was_expected_and_given() {
    let e = fails_at(&doc(&["[render]", "width = \"big\""]), "render.width", 2, 9);
    message_has(&e, &["expected an integer", "got \"big\""]);

    let e = fails_at(&doc(&["[render]", "spp = 16.0"]), "render.spp", 2, 7);
    message_has(&e, &["expected an integer", "got 16.0"]);

    let e = fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
            "fov = \"wide\"",
        ]),
        "camera.fov",
        4,
        7,
    );
    message_has(&e, &["expected a number", "got \"wide\""]);

    let e = fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, 0]",
            "look_at = [0, 0, 0]",
            "fov = 40",
        ]),
        "camera.eye",
        2,
        7,
    );
    message_has(&e, &["[x, y, z]", "2 elements"]);

    let e = fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, \"a\", 5]",
            "look_at = [0, 0, 0]",
            "fov = 40",
        ]),
        "camera.eye[1]",
        2,
        11,
    );
    message_has(&e, &["expected a number"]);

    let e = fails_at(
        &doc(&["[render]", "light_selection = \"nearest\""]),
        "render.light_selection",
        2,
        19,
    );
    message_has(&e, &["\"power\"", "\"uniform\""]);

    let e = fails_at(
        &doc(&["[render]", "sampler = \"halton\""]),
        "render.sampler",
        2,
        11,
    );
    message_has(&e, &["\"sobol\"", "\"independent\""]);

    for (bad, says) in [
        ("-0.1", "a number from 0 to 64, got -0.1"),
        ("65", "a number from 0 to 64, got 65"),
        ("\"many\"", "expected a number"),
    ] {
        let e = fails_at(
            &doc(&["[render]", &format!("light_paths = {bad}")]),
            "render.light_paths",
            2,
            15,
        );
        message_has(&e, &[says]);
    }

    let e = fails_at(
        &doc(&["[render]", "filter = \"mitchell\""]),
        "render.filter",
        2,
        10,
    );
    message_has(&e, &["\"box\", \"gaussian\", \"tent\"", "got \"mitchell\""]);

    let e = fails_at(&rectangle_with("7"), "shapes[0].transform", 10, 13);
    message_has(&e, &["expected a transform table", "got integer `7`"]);

    // Serde would fill a struct from an array, in field order: not here.
    let e = fails_at(
        &rectangle_with("{ rotate = [[1, 0, 0], 90] }"),
        "shapes[0].transform.rotate",
        10,
        24,
    );
    message_has(&e, &["expected a rotation table", "got an array"]);
    let e = fails_at(
        &doc(&[
            "[[camera]]",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
            "fov = 40",
        ]),
        "camera",
        1,
        1,
    );
    message_has(&e, &["expected a [camera] table", "got an array"]);

    let e = fails_at(&camera_after(&["shapes = 3"], &[]), "shapes", 1, 10);
    message_has(&e, &["expected an array", "got integer `3`"]);

    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "reflectance = \"red\"",
        ]),
        "materials.m.reflectance",
        7,
        15,
    );
    message_has(&e, &["colour", "texture", "got \"red\""]);

    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "[[shapes]]",
            "type = \"sphere\"",
            "material = \"m\"",
            "center = [0, 0, 0]",
            "radius = 1",
            "emission = [1, 2]",
        ]),
        "shapes[0].emission",
        12,
        12,
    );
    message_has(&e, &["colour"]);

    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "[[shapes]]",
            "type = \"mesh\"",
            "material = \"m\"",
            "file = \"a.obj\"",
            "subdivision = { levels = 1, limit = \"yes\" }",
        ]),
        "shapes[0].subdivision.limit",
        11,
        37,
    );
    message_has(&e, &["true or false"]);

    let e = fails_at(
        &with_camera(&["[render]", "seed = 1979-05-27"]),
        "render.seed",
        6,
        8,
    );
    message_has(&e, &["expected an integer", "1979-05-27"]);
}

#[test]
fn missing_required_keys_point_at_their_table() {
    let e = fails_at(
        &doc(&[
            "[render]",
            "spp = 4",
            "",
            "[camera]",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
        ]),
        "camera.fov",
        4,
        1,
    );
    message_has(&e, &["missing required key `fov`"]);

    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "",
            "[[shapes]]",
            "type = \"sphere\"",
            "material = \"m\"",
            "center = [0, 0, 0]",
        ]),
        "shapes[0].radius",
        8,
        1,
    );
    message_has(&e, &["missing required key `radius`"]);

    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "[[shapes]]",
            "material = \"m\"",
        ]),
        "shapes[0].type",
        7,
        1,
    );
    message_has(&e, &["\"sphere\", \"rectangle\", \"disk\" or \"mesh\""]);

    let e = fails_at(
        &with_camera(&["[materials.m]", "type = \"conductor\"", "eta = 1"]),
        "materials.m.k",
        5,
        1,
    );
    message_has(&e, &["missing required key `k`"]);

    let e = fails_at(
        &rectangle_with("{ rotate = { angle = 30 } }"),
        "shapes[0].transform.rotate.axis",
        10,
        24,
    );
    message_has(&e, &["missing required key `axis`"]);

    fails_at(
        &with_camera(&["[environment]"]),
        "environment.radiance",
        5,
        1,
    );
    fails_at(
        &with_camera(&["[[lights]]", "type = \"point\"", "position = [0, 1, 0]"]),
        "lights[0].intensity",
        5,
        1,
    );

    // No [camera] at all: the key, but no line to point at.
    let e = fail(&doc(&["[render]", "spp = 4"]));
    assert_eq!(e.kind, ErrorKind::Input);
    assert_eq!(e.place.key.as_deref(), Some("camera"));
    message_has(&e, &["[camera]"]);
}

#[test]
fn out_of_range_render_values() {
    let cases: &[(&str, &str, usize)] = &[
        ("width = 0", "render.width", 9),
        ("height = -1", "render.height", 10),
        ("spp = 0", "render.spp", 7),
        ("max_depth = 0", "render.max_depth", 13),
        ("max_depth = -2", "render.max_depth", 13),
        ("rr_depth = 0", "render.rr_depth", 12),
        ("seed = -1", "render.seed", 8),
        ("width = 4294967296", "render.width", 9),
    ];
    for &(line, key, col) in cases {
        fails_at(&with_camera(&["", "[render]", line]), key, 7, col);
    }
    let e = fails_at(
        &with_camera(&["[render]", "max_depth = 0"]),
        "render.max_depth",
        6,
        13,
    );
    message_has(&e, &["-1", "got 0"]);
}

#[test]
fn out_of_range_camera_values() {
    for fov in ["0", "180", "200.5", "-3"] {
        let e = fails_at(
            &doc(&[
                "[camera]",
                "eye = [0, 0, 5]",
                "look_at = [0, 0, 0]",
                &format!("fov = {fov}"),
            ]),
            "camera.fov",
            4,
            7,
        );
        message_has(&e, &["(0, 180)", &format!("got {fov}")]);
    }
}

#[test]
fn out_of_range_material_values() {
    let e = fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "reflectance = [0.5, 1.5, 0]",
        ]),
        "materials.m.reflectance[1]",
        7,
        21,
    );
    message_has(&e, &["in [0, 1]", "got 1.5"]);

    fails_at(
        &with_camera(&["[materials.m]", "type = \"diffuse\"", "reflectance = -0.1"]),
        "materials.m.reflectance",
        7,
        15,
    );
    fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"conductor\"",
            "eta = 1",
            "k = 1",
            "roughness = -0.5",
        ]),
        "materials.m.roughness",
        9,
        13,
    );
    let e = fails_at(
        &with_camera(&["[materials.glass]", "type = \"dielectric\"", "ior = 0"]),
        "materials.glass.ior",
        7,
        7,
    );
    message_has(&e, &["must be > 0, got 0"]);
    fails_at(
        &with_camera(&["[materials.glass]", "type = \"dielectric\"", "ext_ior = -1"]),
        "materials.glass.ext_ior",
        7,
        11,
    );
    fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "reflectance = { texture = \"checkerboard\", color0 = 0, color1 = 1, scale = [2, 0] }",
        ]),
        "materials.m.reflectance.scale[1]",
        7,
        79,
    );
    fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "reflectance = { texture = \"checkerboard\", color0 = 0, color1 = 2 }",
        ]),
        "materials.m.reflectance.color1",
        7,
        64,
    );
}

fn sphere_scene(extra: &[&str]) -> String {
    let mut lines = vec![
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"sphere\"",
        "material = \"m\"",
        "center = [0, 0, 0]",
    ];
    lines.extend_from_slice(extra);
    with_camera(&lines)
}

#[test]
fn out_of_range_shape_and_light_values() {
    let e = fails_at(&sphere_scene(&["radius = -1"]), "shapes[0].radius", 11, 10);
    assert_eq!(e.message, "must be > 0, got -1");
    fails_at(&sphere_scene(&["radius = 0"]), "shapes[0].radius", 11, 10);
    let e = fails_at(
        &sphere_scene(&["radius = 1", "emission = [1, -2, 0]"]),
        "shapes[0].emission[1]",
        12,
        16,
    );
    message_has(&e, &[">= 0", "got -2"]);
    fails_at(
        &with_camera(&[
            "[[lights]]",
            "type = \"point\"",
            "position = [0, 1, 0]",
            "intensity = -5",
        ]),
        "lights[0].intensity",
        8,
        13,
    );
    fails_at(
        &with_camera(&["[environment]", "radiance = [0, 0, -0.5]"]),
        "environment.radiance[2]",
        6,
        19,
    );
    let e = fails_at(
        &with_camera(&[
            "[[lights]]",
            "type = \"spot\"",
            "position = [0, 1, 0]",
            "intensity = 1",
        ]),
        "lights[0].type",
        6,
        8,
    );
    message_has(&e, &["\"point\""]);
}

#[test]
fn subdivision_levels_range() {
    for (levels, col) in [("9", 26), ("-1", 26), ("1.5", 26)] {
        let sub = format!("subdivision = {{ levels = {levels} }}");
        fails_at(
            &with_camera(&[
                "[materials.m]",
                "type = \"diffuse\"",
                "[[shapes]]",
                "type = \"mesh\"",
                "material = \"m\"",
                "file = \"a.obj\"",
                &sub,
            ]),
            "shapes[0].subdivision.levels",
            11,
            col,
        );
    }
    let s = parse(&with_camera(&[
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"mesh\"",
        "material = \"m\"",
        "file = \"a.obj\"",
        "subdivision = { levels = 8 }",
    ]));
    assert!(matches!(
        &s.shapes[0].geometry,
        GeometryDesc::Mesh { subdivision: Some(sd), .. } if sd.levels == 8
    ));
}

#[test]
fn non_finite_and_overflowing_numbers_are_errors_naming_the_key() {
    let e = fails_at(&sphere_scene(&["radius = nan"]), "shapes[0].radius", 11, 10);
    message_has(&e, &["finite", "got nan"]);
    fails_at(&sphere_scene(&["radius = inf"]), "shapes[0].radius", 11, 10);
    fails_at(
        &sphere_scene(&["radius = +inf"]),
        "shapes[0].radius",
        11,
        10,
    );

    // toml 0.8 rejects 1e999 as a syntax error; the key is still found.
    let e = fails_at(
        &sphere_scene(&["radius = 1e999"]),
        "shapes[0].radius",
        11,
        10,
    );
    message_has(&e, &["1e999", "finite"]);
    // ...but reads -1e999 as -inf.
    let e = fails_at(
        &sphere_scene(&["radius = -1e999"]),
        "shapes[0].radius",
        11,
        10,
    );
    message_has(&e, &["finite", "got -1e999"]);

    let e = fails_at(
        &with_camera(&["[render]", "seed = 99999999999999999999"]),
        "render.seed",
        6,
        8,
    );
    message_has(&e, &["99999999999999999999", "64 bits"]);

    let e = fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, 1e999, 5]",
            "look_at = [0, 0, 0]",
            "fov = 40",
        ]),
        "camera.eye[1]",
        2,
        11,
    );
    message_has(&e, &["1e999"]);

    fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
            "fov = nan",
        ]),
        "camera.fov",
        4,
        7,
    );
    fails_at(
        &with_camera(&["[environment]", "radiance = inf"]),
        "environment.radiance",
        6,
        12,
    );
    fails_at(
        &rectangle_with("{ matrix = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, nan, 1] }"),
        "shapes[0].transform.matrix[14]",
        10,
        67,
    );
}

#[test]
fn unknown_material_names_the_shape_and_lists_materials() {
    let e = fails_at(
        &with_camera(&[
            "[materials.white]",
            "type = \"diffuse\"",
            "[materials.glass]",
            "type = \"dielectric\"",
            "[[shapes]]",
            "name = \"ball\"",
            "type = \"sphere\"",
            "material = \"gold\"",
            "center = [0, 0, 0]",
            "radius = 1",
        ]),
        "shapes[0].material",
        12,
        12,
    );
    message_has(&e, &["`ball`", "\"gold\"", "\"white\", \"glass\""]);

    let e = fails_at(
        &with_camera(&[
            "[[shapes]]",
            "type = \"sphere\"",
            "material = \"gold\"",
            "center = [0, 0, 0]",
            "radius = 1",
        ]),
        "shapes[0].material",
        7,
        12,
    );
    message_has(&e, &["`shapes[0]`", "no materials"]);
}

#[test]
fn degenerate_cameras_are_errors() {
    let e = fails_at(
        &doc(&[
            "[camera]",
            "type = \"orthographic\"",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
            "fov = 40",
        ]),
        "camera.type",
        2,
        8,
    );
    message_has(&e, &["\"perspective\"", "got \"orthographic\""]);
    let e = fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
            "fov = 40",
            "fov_axis = \"z\"",
        ]),
        "camera.fov_axis",
        5,
        12,
    );
    message_has(&e, &["\"smaller\"", "got \"z\""]);

    let e = fails_at(
        &doc(&[
            "[camera]",
            "eye = [1, 2, 3]",
            "look_at = [1, 2, 3]",
            "fov = 40",
        ]),
        "camera.look_at",
        3,
        11,
    );
    message_has(&e, &["camera.eye"]);

    let e = fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
            "up = [0, 0, -2]",
            "fov = 40",
        ]),
        "camera.up",
        4,
        6,
    );
    message_has(&e, &["parallel"]);

    fails_at(
        &doc(&[
            "[camera]",
            "eye = [0, 0, 5]",
            "look_at = [0, 0, 0]",
            "up = [0, 0, 0]",
            "fov = 40",
        ]),
        "camera.up",
        4,
        6,
    );

    // Looking straight down with the default up: points at [camera].
    let e = fails_at(
        &doc(&[
            "",
            "[camera]",
            "eye = [0, 5, 0]",
            "look_at = [0, 0, 0]",
            "fov = 40",
        ]),
        "camera.up",
        2,
        1,
    );
    message_has(&e, &["parallel", "default"]);
}

#[test]
fn bad_transforms_are_errors() {
    let e = fails_at(
        &rectangle_with("{ scale = 0 }"),
        "shapes[0].transform.scale",
        10,
        23,
    );
    message_has(&e, &["zero"]);
    fails_at(
        &rectangle_with("{ scale = [1, 0, 2] }"),
        "shapes[0].transform.scale",
        10,
        23,
    );
    let e = fails_at(
        &rectangle_with("{ rotate = { axis = [0, 0, 0], angle = 45 } }"),
        "shapes[0].transform.rotate.axis",
        10,
        33,
    );
    message_has(&e, &["zero vector"]);
    let e = fails_at(
        &rectangle_with("{ matrix = [1, 2, 3, 0,  2, 4, 6, 0,  0, 0, 1, 0,  0, 0, 0, 1] }"),
        "shapes[0].transform.matrix",
        10,
        24,
    );
    message_has(&e, &["invertible"]);
    fails_at(
        &rectangle_with("{ matrix = [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 0, 0,  0, 0, 0, 1] }"),
        "shapes[0].transform.matrix",
        10,
        24,
    );
    let e = fails_at(
        &rectangle_with("{ matrix = [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0] }"),
        "shapes[0].transform.matrix",
        10,
        24,
    );
    message_has(&e, &["16 numbers", "15 elements"]);
    let e = fails_at(
        &rectangle_with(
            "{ translate = [1, 2, 3], matrix = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1] }",
        ),
        "shapes[0].transform.matrix",
        10,
        47,
    );
    message_has(&e, &["alone"]);
}

fn mesh_scene(extra: &[&str]) -> String {
    let mut lines = vec![
        "[materials.m]",
        "type = \"diffuse\"",
        "[[shapes]]",
        "type = \"mesh\"",
        "material = \"m\"",
    ];
    lines.extend_from_slice(extra);
    with_camera(&lines)
}

#[test]
fn bad_meshes_are_errors() {
    let e = fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
            "indices = [[0, 1, 2]]",
            "file = \"a.obj\"",
        ]),
        "shapes[0].file",
        12,
        8,
    );
    message_has(&e, &["not both"]);

    let e = fails_at(&mesh_scene(&["normals = \"flat\""]), "shapes[0]", 7, 1);
    message_has(&e, &["`file`", "`positions`"]);

    let e = fails_at(
        &mesh_scene(&["positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]"]),
        "shapes[0].indices",
        7,
        1,
    );
    message_has(&e, &["missing required key `indices`"]);

    let e = fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
            "indices = [[0, 1, 2],",
            "           [2, 1, 3]]",
        ]),
        "shapes[0].indices[1][2]",
        12,
        19,
    );
    message_has(&e, &["index 3 is out of range", "3 positions"]);

    fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
            "indices = [[0, -1, 2]]",
        ]),
        "shapes[0].indices[0][1]",
        11,
        16,
    );

    let e = fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]",
            "indices = [[0, 1, 2, 3]]",
        ]),
        "shapes[0].indices[0]",
        11,
        12,
    );
    message_has(&e, &["triangle"]);
    fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
            "indices = [0, 1, 2]",
        ]),
        "shapes[0].indices[0]",
        11,
        12,
    );
    fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
            "indices = []",
        ]),
        "shapes[0].indices",
        11,
        11,
    );

    let e = fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
            "indices = [[0, 1, 2]]",
            "uvs = [[0, 0], [1, 0]]",
        ]),
        "shapes[0].uvs",
        12,
        7,
    );
    message_has(&e, &["(3)", "got 2"]);
    fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
            "indices = [[0, 1, 2]]",
            "vertex_normals = [[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1]]",
        ]),
        "shapes[0].vertex_normals",
        12,
        18,
    );
    fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
            "indices = [[0, 1, 2]]",
            "uvs = [[0, 0], [1, 0], [1, 1, 1]]",
        ]),
        "shapes[0].uvs[2]",
        12,
        24,
    );
    fails_at(
        &mesh_scene(&[
            "positions = [[0, 0, 0], [1, 0], [0, 1, 0]]",
            "indices = [[0, 1, 2]]",
        ]),
        "shapes[0].positions[1]",
        10,
        25,
    );

    let e = fails_at(
        &mesh_scene(&["file = \"bunny.ply\""]),
        "shapes[0].file",
        10,
        8,
    );
    message_has(&e, &[".obj, .gltf or .glb", "bunny.ply"]);
    fails_at(&mesh_scene(&["file = \"bunny\""]), "shapes[0].file", 10, 8);
    fails_at(&mesh_scene(&["file = \"\""]), "shapes[0].file", 10, 8);

    let e = fails_at(
        &mesh_scene(&["file = \"a.obj\"", "normals = \"phong\""]),
        "shapes[0].normals",
        11,
        11,
    );
    message_has(&e, &["one of \"auto\", \"flat\", \"smooth\""]);
}

#[test]
fn errors_in_dotted_and_sub_tables_have_their_lines() {
    fails_at(
        &camera_after(
            &["materials.m.type = \"diffuse\""],
            &[
                "[[shapes]]",
                "type = \"rectangle\"",
                "material = \"m\"",
                "transform.scale = 0",
            ],
        ),
        "shapes[0].transform.scale",
        9,
        19,
    );
    fails_at(
        &camera_after(
            &["materials.m.type = \"diffuse\""],
            &[
                "[[shapes]]",
                "type = \"rectangle\"",
                "material = \"m\"",
                "[[shapes]]",
                "type = \"rectangle\"",
                "material = \"m\"",
                "[shapes.transform]",
                "scale = [1, 1, 1]",
                "spin = 3",
            ],
        ),
        "shapes[1].transform.spin",
        14,
        1,
    );
    fails_at(
        &with_camera(&[
            "[materials.m]",
            "type = \"diffuse\"",
            "reflectance.texture = \"wood\"",
        ]),
        "materials.m.reflectance.texture",
        7,
        23,
    );
    // A material name that needs quoting in a key path.
    fails_at(
        &with_camera(&[
            "[materials.\"old glass\"]",
            "type = \"dielectric\"",
            "ior = -1",
        ]),
        "materials.\"old glass\".ior",
        7,
        7,
    );
}

#[test]
fn columns_count_characters_not_bytes() {
    let e = fails_at(
        &camera_after(
            &["shapes = [{ name = \"☀☀☀\", type = \"sphere\", material = \"m\", center = [0, 0, 0], radius = -1 }]"],
            &["[materials.m]", "type = \"diffuse\""],
        ),
        "shapes[0].radius",
        1,
        89,
    );
    assert_eq!(e.message, "must be > 0, got -1");
}

#[test]
fn no_input_panics() {
    let inputs = [
        "",
        "\u{feff}",
        "x",
        "= 1",
        "[camera]\neye = [[[[[[[[1]]]]]]]]\n",
        "camera = { eye = 1979-05-27T07:32:00Z }",
        "camera = []",
        "[[camera]]\n",
        "render = 1",
        "materials = 5",
        "materials = { m = 5 }",
        "materials.m.reflectance = 1979-05-27",
        "[materials.m]\ntype = \"diffuse\"\nreflectance = 1979-05-27\n",
        "[materials.m]\ntype = \"diffuse\"\nreflectance = { texture = 1979-05-27 }\n",
        "shapes = [1, 2]",
        "shapes = [{}]",
        "[[shapes]]\ntype = [\"sphere\"]\n",
        "lights = [[]]",
        "environment = 3",
        "[render]\nwidth = 1e999999999999999999\n",
        "[render]\nwidth = 0x7fffffffffffffffff\n",
        "[render]\nwidth = -9223372036854775808\n",
        "[render]\nmax_depth = 9223372036854775807\n",
        "\"\\u0000\" = 1",
        "a.b.c.d.e.f = 1",
        "[camera]\neye = [1e308, 0, 0]\nlook_at = [-1e308, 0, 0]\nfov = 1\n",
        "[camera]\neye = [1e-300, 0, 0]\nlook_at = [0, 0, 0]\nfov = 1\n",
    ];
    for text in inputs {
        if let Err(e) = parse_scene_str(text, Path::new(SCENE)) {
            assert_eq!(e.kind, ErrorKind::Input, "{text:?}: {e}");
        }
    }
    // Every prefix of a full scene either parses or fails with an input error.
    let full =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scene-format.md"))
            .unwrap();
    let full = &full[full.find("```toml\n").unwrap() + 8..];
    for (i, _) in full.char_indices() {
        if let Err(e) = parse_scene_str(&full[..i], Path::new(SCENE)) {
            assert_eq!(e.kind, ErrorKind::Input);
        }
    }
}

#[test]
fn tiny_camera_distances_are_fine() {
    // Scale invariance: a scene a million million times smaller is valid.
    let s = parse(&doc(&[
        "[camera]",
        "eye = [0, 0, 5e-200]",
        "look_at = [0, 0, 0]",
        "up = [0, 1e-200, 0]",
        "fov = 40",
    ]));
    assert_eq!(s.camera.eye.z, 5e-200);
}

/// A conductor's anisotropic roughness (limn extension `alpha_u`,
/// `alpha_v`): the pair in place of `roughness`, which sets both; the two
/// forms together, half of the pair, one of them 0 without the other, or a
/// negative one are errors at the key.
#[test]
fn a_conductor_takes_alpha_u_and_alpha_v_in_place_of_roughness() {
    let metal = ["type = \"conductor\"", "eta = 1", "k = 3"];
    let material = |name: &'static str, keys: &[&'static str]| {
        let mut v = vec![name];
        v.extend_from_slice(&metal);
        v.extend_from_slice(keys);
        v
    };
    let mut lines = material("[materials.a]", &["alpha_u = 0.05", "alpha_v = 0.4"]);
    lines.extend(material(
        "[materials.b]",
        &[
            "alpha_u = 0.3",
            "alpha_v = 0.1",
            "distribution = \"beckmann\"",
        ],
    ));
    lines.extend(material("[materials.c]", &["alpha_u = 0", "alpha_v = 0"]));
    lines.extend(material("[materials.d]", &["roughness = 0.2"]));
    let s = parse(&with_camera(&lines));
    let alphas: Vec<_> = s
        .materials
        .iter()
        .map(common::conductor_microfacets)
        .collect();
    assert_eq!(
        alphas,
        [
            (0.05, 0.4, Distribution::Ggx),
            (0.3, 0.1, Distribution::Beckmann),
            (0.0, 0.0, Distribution::Ggx),
            (0.2, 0.2, Distribution::Ggx),
        ]
    );
    // Line 9 is the first key after the conductor's type, eta and k.
    let cases: [(&[&str], &str, usize, usize, &str); 6] = [
        (
            &["roughness = 0.2", "alpha_u = 0.1", "alpha_v = 0.3"],
            "alpha_u",
            10,
            11,
            "not both",
        ),
        (&["alpha_v = 0.3"], "alpha_v", 9, 11, "needs `alpha_u`"),
        (&["alpha_u = 0.3"], "alpha_u", 9, 11, "needs `alpha_v`"),
        (
            &["alpha_u = 0", "alpha_v = 0.3"],
            "alpha_u",
            9,
            11,
            "both 0 is a mirror",
        ),
        (
            &["alpha_u = 0.2", "alpha_v = 0"],
            "alpha_v",
            10,
            11,
            "both 0 is a mirror",
        ),
        (
            &["alpha_u = 0.2", "alpha_v = -0.1"],
            "alpha_v",
            10,
            11,
            ">= 0",
        ),
    ];
    for (keys, key, line, column, says) in cases {
        let e = fails_at(
            &with_camera(&material("[materials.m]", keys)),
            &format!("materials.m.{key}"),
            line,
            column,
        );
        message_has(&e, &[says]);
    }
    // Plastic's coating is isotropic.
    let e = fail(&with_camera(&[
        "[materials.p]",
        "type = \"plastic\"",
        "alpha_u = 0.1",
    ]));
    message_has(&e, &["`alpha_u` is not a key of a plastic material"]);
}
