//! The Mitsuba 3 importer (`render scene.xml`): the format's rules as
//! Mitsuba documents them (transform order, parameters, includes,
//! references, defaults), the plugins it maps, the ones it refuses, PLY
//! meshes, one-sided BSDFs, and the public scenes in ../shared/mitsuba-scenes.

mod common;
use common::*;
use glam::{DMat4, DVec2, DVec3};
use limn::scene::description::*;
use limn::scene::mitsuba::load_mitsuba_scene;
use std::path::PathBuf;

/// Write `files` (name, text) into a fresh folder; the first is the scene.
fn write(test: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = scratch(test);
    for (name, text) in files {
        let p = dir.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    dir.join(files[0].0)
}

/// A scene around `body`: a sensor at +z looking at the origin.
fn scene(body: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/>
            <rfilter type="box"/></film>
        <sampler type="independent"><integer name="sample_count" value="8"/></sampler>
    </sensor>
{body}
</scene>"#
    )
}

fn load(test: &str, xml: &str) -> SceneDescription {
    let p = write(test, &[("scene.xml", xml)]);
    load_mitsuba_scene(&p, &[])
        .unwrap_or_else(|e| panic!("{e}"))
        .0
}

fn load_err(test: &str, xml: &str) -> String {
    let p = write(test, &[("scene.xml", xml)]);
    match load_mitsuba_scene(&p, &[]) {
        Ok(_) => panic!("{test}: the scene loaded"),
        Err(e) => {
            assert_eq!(e.exit_code(), 2, "{e}");
            e.to_string()
        }
    }
}

fn sphere_of(d: &SceneDescription, i: usize) -> (DVec3, f64) {
    match d.shapes[i].geometry {
        GeometryDesc::Sphere { center, radius } => (center, radius),
        ref g => panic!("not a sphere: {g:?}"),
    }
}

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).length() < 1e-9
}

#[test]
fn transforms_apply_in_the_order_written() {
    // Mitsuba: each element is applied after the ones before it.
    let d = load(
        "tf-order",
        &scene(
            r#"<shape type="sphere"><transform name="to_world"><translate x="1"/><scale value="2"/></transform></shape>
               <shape type="sphere"><transform name="to_world"><scale value="2"/><translate x="1"/></transform></shape>
               <shape type="sphere"><transform name="to_world"><translate x="1"/><rotate y="1" angle="90"/></transform></shape>
               <shape type="sphere"><transform name="to_world">
                   <matrix value="1 0 0 5  0 1 0 6  0 0 1 7  0 0 0 1"/></transform></shape>
               <shape type="sphere"><point name="center" x="1" y="0" z="0"/><float name="radius" value="0.5"/>
                   <transform name="to_world"><scale value="3"/></transform></shape>"#,
        ),
    );
    assert_eq!(sphere_of(&d, 0), (DVec3::new(2.0, 0.0, 0.0), 2.0));
    assert_eq!(sphere_of(&d, 1), (DVec3::new(1.0, 0.0, 0.0), 2.0));
    // A right-handed quarter turn about +y takes +x to −z.
    let (c, r) = sphere_of(&d, 2);
    assert!(
        close(c, DVec3::new(0.0, 0.0, -1.0)) && (r - 1.0).abs() < 1e-12,
        "{c} {r}"
    );
    // A matrix is written row by row.
    assert_eq!(sphere_of(&d, 3).0, DVec3::new(5.0, 6.0, 7.0));
    // to_world · T(center) · S(radius).
    assert_eq!(sphere_of(&d, 4), (DVec3::new(3.0, 0.0, 0.0), 1.5));
}

#[test]
fn the_camera_is_the_lookat() {
    let d = load(
        "camera",
        r#"<scene version="2.1.0"><sensor type="perspective">
            <float name="fov" value="30"/><string name="fov_axis" value="smaller"/>
            <transform name="to_world"><lookat origin="1, 2, 3" target="1, 2, 10" up="0, 0.5, 0"/></transform>
           </sensor></scene>"#,
    );
    let c = &d.camera;
    assert!(close(c.eye, DVec3::new(1.0, 2.0, 3.0)));
    assert!(close((c.look_at - c.eye).normalize(), DVec3::Z));
    assert!(close(c.up.normalize(), DVec3::Y));
    assert_eq!((c.fov, c.fov_axis), (30.0, FovAxis::Smaller));
    // Mitsuba's defaults without a film or sampler: hdrfilm 768 × 576 with
    // the gaussian filter, 4 samples; without an integrator its path
    // tracer, unbounded depth, Russian roulette from depth 5.
    let r = &d.render;
    assert_eq!((r.width, r.height, r.spp), (768, 576, 4));
    assert_eq!(r.filter, FilterKind::Gaussian);
    assert_eq!((r.max_depth, r.rr_depth), (-1, 5));
}

#[test]
fn a_focal_length_is_the_diagonal_of_a_35mm_frame() {
    for (f, mm) in [
        ("", 50.0),
        (r#"<string name="focal_length" value="25mm"/>"#, 25.0),
    ] {
        let d = load(
            "focal",
            &format!(r#"<scene version="3.0.0"><sensor type="perspective">{f}</sensor></scene>"#),
        );
        let want = 2.0 * (43.266_615_305_567_87f64 / (2.0 * mm)).atan().to_degrees();
        assert!(
            (d.camera.fov - want).abs() < 1e-9,
            "{} vs {want}",
            d.camera.fov
        );
        assert_eq!(d.camera.fov_axis, FovAxis::Diagonal);
    }
}

#[test]
fn parameters_come_from_defines_then_defaults() {
    let xml = r#"<scene version="3.0.0">
        <default name="spp" value="16"/>
        <default name="spp_max" value="99"/>
        <default name="res" value="20"/>
        <sensor type="perspective"><float name="fov" value="40"/>
            <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$spp_max"/></film>
            <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        </sensor>
        <shape type="sphere"><string name="not_a_param" value="\$spp"/></shape>
    </scene>"#;
    let p = write("params", &[("scene.xml", xml)]);
    // `\$` stays a literal `$`, which the sphere then refuses as an
    // unknown parameter: the substitution did not touch it.
    let e = load_mitsuba_scene(&p, &[]).unwrap_err().to_string();
    assert!(e.contains("not_a_param"), "{e}");
    let xml = xml.replace(
        r#"<shape type="sphere"><string name="not_a_param" value="\$spp"/></shape>"#,
        "",
    );
    let p = write("params", &[("scene.xml", &xml)]);
    let (d, warnings) = load_mitsuba_scene(&p, &[]).unwrap();
    // The longer name is substituted first: $spp_max is not $spp + "_max".
    assert_eq!(
        (d.render.spp, d.render.width, d.render.height),
        (16, 20, 99)
    );
    assert!(warnings.is_empty());
    let defs = [
        ("spp".to_string(), "32".to_string()),
        ("nothing".to_string(), "1".to_string()),
    ];
    let (d, warnings) = load_mitsuba_scene(&p, &defs).unwrap();
    assert_eq!(d.render.spp, 32);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("nothing"), "{warnings:?}");
    let e = load_err(
        "undefined",
        r#"<scene version="3.0.0">
<sensor type="perspective"><float name="fov" value="$fov"/></sensor></scene>"#,
    );
    assert!(
        e.contains("scene.xml:2:") && e.contains("undefined parameter $fov"),
        "{e}"
    );
}

#[test]
fn includes_and_references_resolve() {
    let p = write(
        "include",
        &[
            (
                "scene.xml",
                &scene(
                    r#"<include filename="parts/bsdfs.xml"/>
                       <emitter type="area" id="glow"><rgb name="radiance" value="1, 2, 3"/></emitter>
                       <shape type="rectangle"><ref id="red"/><ref id="glow"/></shape>
                       <shape type="rectangle"><ref name="bsdf" id="red"/></shape>
                       <shape type="sphere"><ref id="glass"/></shape>"#,
                ),
            ),
            (
                "parts/bsdfs.xml",
                r#"<scene version="3.0.0">
                    <bsdf type="twosided" id="red"><bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0, 0"/></bsdf></bsdf>
                    <bsdf type="dielectric" id="glass"><string name="int_ior" value="water"/></bsdf>
                   </scene>"#,
            ),
        ],
    );
    let d = load_mitsuba_scene(&p, &[])
        .unwrap_or_else(|e| panic!("{e}"))
        .0;
    // One material per BSDF object, however many shapes refer to it.
    assert_eq!(d.shapes[0].material, d.shapes[1].material);
    assert_eq!(d.materials.len(), 2);
    assert_eq!(
        d.materials[d.shapes[0].material],
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(DVec3::new(0.5, 0.0, 0.0)),
            one_sided: false
        }
    );
    assert_eq!(d.shapes[0].emission, Some(DVec3::new(1.0, 2.0, 3.0)));
    assert_eq!(d.shapes[1].emission, None);
    // Named indices of refraction; the outside is Mitsuba's default, air.
    assert_eq!(
        d.materials[d.shapes[2].material],
        MaterialDesc::Dielectric {
            ior: 1.3330,
            ext_ior: 1.000277
        }
    );

    let e = load_err(
        "bad-ref",
        &scene(r#"<shape type="sphere"><ref id="nope"/></shape>"#),
    );
    assert!(e.contains("no object has the id \"nope\""), "{e}");
    let p = write(
        "cycle",
        &[
            (
                "scene.xml",
                r#"<scene version="3.0.0"><include filename="a.xml"/></scene>"#,
            ),
            (
                "a.xml",
                r#"<scene version="3.0.0"><include filename="scene.xml"/></scene>"#,
            ),
        ],
    );
    let e = load_mitsuba_scene(&p, &[]).unwrap_err().to_string();
    assert!(e.contains("includes itself"), "{e}");
}

#[test]
fn bsdfs_get_mitsubas_defaults_and_sides() {
    let d = load(
        "bsdfs",
        &scene(
            r#"<shape type="sphere"/>
               <shape type="sphere"><bsdf type="conductor"/></shape>
               <shape type="sphere"><bsdf type="twosided"><bsdf type="roughconductor">
                   <string name="distribution" value="ggx"/><float name="alpha" value="0.3"/>
                   <rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/></bsdf></bsdf></shape>
               <shape type="sphere"><bsdf type="dielectric"/></shape>
               <shape type="sphere"><emitter type="area"><rgb name="radiance" value="2"/></emitter></shape>"#,
        ),
    );
    let m = |i: usize| d.materials[d.shapes[i].material].clone();
    // An emitter with no BSDF reflects nothing.
    assert_eq!(
        m(4),
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(DVec3::ZERO),
            one_sided: true
        }
    );
    // No BSDF: a one-sided diffuse of reflectance 0.5.
    assert_eq!(
        m(0),
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(DVec3::splat(0.5)),
            one_sided: true
        }
    );
    // The default conductor is a perfect mirror (eta 0, k 1), one-sided.
    assert_eq!(
        m(1),
        MaterialDesc::Conductor {
            eta: DVec3::ZERO,
            k: DVec3::ONE,
            alpha_u: 0.0,
            alpha_v: 0.0,
            distribution: Distribution::Ggx,
            specular_reflectance: DVec3::ONE,
            one_sided: true
        }
    );
    assert!(
        matches!(m(2), MaterialDesc::Conductor { alpha_u, alpha_v, one_sided: false, .. } if (alpha_u, alpha_v) == (0.3, 0.3))
    );
    // A named preset: the values Mitsuba 3.9.1 loads for gold.
    let d = load(
        "preset",
        &scene(
            r#"<shape type="sphere"><bsdf type="conductor"><string name="material" value="Au"/></bsdf></shape>
                  <shape type="sphere"><bsdf type="conductor"><rgb name="eta" value="0.5"/></bsdf></shape>"#,
        ),
    );
    let MaterialDesc::Conductor { eta, k, .. } = d.materials[0] else {
        panic!()
    };
    assert!(
        (eta - DVec3::new(0.143036, 0.3753071, 1.442045))
            .abs()
            .max_element()
            < 1e-6,
        "{eta}"
    );
    assert!(
        (k - DVec3::new(3.982997, 2.385556, 1.603359))
            .abs()
            .max_element()
            < 1e-6,
        "{k}"
    );
    // eta alone: k keeps its default, 1.
    assert!(matches!(d.materials[1], MaterialDesc::Conductor { k, .. } if k == DVec3::ONE));
    // A tint (`specular_reflectance`) on either conductor; a negative one
    // is refused where it is written.
    let d = load(
        "tinted",
        &scene(
            r#"<shape type="sphere"><bsdf type="conductor"><rgb name="specular_reflectance" value="0.9, 0.6, 0.3"/></bsdf></shape>
                  <shape type="sphere"><bsdf type="roughconductor"><float name="specular_reflectance" value="0.5"/></bsdf></shape>"#,
        ),
    );
    let tint = |i: usize| match d.materials[i] {
        MaterialDesc::Conductor {
            specular_reflectance,
            ..
        } => specular_reflectance,
        ref m => panic!("{m:?}"),
    };
    assert_eq!(
        (tint(0), tint(1)),
        (DVec3::new(0.9, 0.6, 0.3), DVec3::splat(0.5))
    );
    let e = load_err(
        "tinted-negative",
        &scene(
            r#"<shape type="sphere"><bsdf type="conductor"><rgb name="specular_reflectance" value="-0.1, 0.5, 0.5"/></bsdf></shape>"#,
        ),
    );
    assert!(
        e.contains("specular_reflectance") && e.contains(":9:"),
        "{e}"
    );
    // bk7 inside, air outside.
    assert_eq!(
        m(3),
        MaterialDesc::Dielectric {
            ior: 1.5046,
            ext_ior: 1.000277
        }
    );
}

#[test]
fn plastics_and_rough_conductors_get_mitsubas_defaults() {
    let d = load(
        "plastics",
        &scene(
            r#"<shape type="sphere"><bsdf type="plastic"/></shape>
               <shape type="sphere"><bsdf type="roughplastic"/></shape>
               <shape type="sphere"><bsdf type="twosided"><bsdf type="roughplastic">
                   <string name="distribution" value="ggx"/><float name="alpha" value="0.25"/>
                   <rgb name="diffuse_reflectance" value="0.1, 0.2, 0.3"/>
                   <rgb name="specular_reflectance" value="0.9"/>
                   <string name="int_ior" value="bk7"/><float name="ext_ior" value="1.1"/>
                   <boolean name="nonlinear" value="true"/></bsdf></bsdf></shape>
               <shape type="sphere"><bsdf type="roughconductor"/></shape>"#,
        ),
    );
    let m = |i: usize| d.materials[d.shapes[i].material].clone();
    // Polypropylene (1.49) in air, a base of 0.5, a white coating,
    // linear, one-sided; smooth.
    let smooth = MaterialDesc::Plastic {
        reflectance: TextureDesc::Constant(DVec3::splat(0.5)),
        ior: 1.49,
        ext_ior: 1.000277,
        roughness: 0.0,
        distribution: Distribution::Ggx,
        specular_reflectance: DVec3::ONE,
        nonlinear: false,
        one_sided: true,
    };
    assert_eq!(m(0), smooth);
    // roughplastic: Beckmann of alpha 0.1 unless told.
    let MaterialDesc::Plastic {
        roughness,
        distribution,
        ..
    } = m(1)
    else {
        panic!("{:?}", m(1))
    };
    assert_eq!((roughness, distribution), (0.1, Distribution::Beckmann));
    assert_eq!(
        m(2),
        MaterialDesc::Plastic {
            reflectance: TextureDesc::Constant(DVec3::new(0.1, 0.2, 0.3)),
            ior: 1.5046,
            ext_ior: 1.1,
            roughness: 0.25,
            distribution: Distribution::Ggx,
            specular_reflectance: DVec3::splat(0.9),
            nonlinear: true,
            one_sided: false,
        }
    );
    // roughconductor's default distribution is Beckmann's too.
    assert!(matches!(
        m(3),
        MaterialDesc::Conductor {
            alpha_u,
            alpha_v,
            distribution: Distribution::Beckmann,
            ..
        } if (alpha_u, alpha_v) == (0.1, 0.1)
    ));
}

#[test]
fn what_limn_does_not_model_is_refused_by_name_and_place() {
    let cases = [
        (
            r#"<shape type="sphere"><bsdf type="principled"/></shape>"#,
            "principled bsdf",
        ),
        (
            r#"<shape type="sphere"><bsdf type="roughconductor"><string name="distribution" value="phong"/></bsdf></shape>"#,
            "unknown distribution \"phong\"",
        ),
        (
            r#"<shape type="sphere"><bsdf type="roughplastic"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.2"/></bsdf></shape>"#,
            "anisotropic roughness",
        ),
        (
            r#"<shape type="sphere"><bsdf type="roughconductor"><float name="alpha_v" value="-0.2"/></bsdf></shape>"#,
            "alpha_v must be a finite number ≥ 0",
        ),
        (
            r#"<shape type="sphere"><bsdf type="plastic"><float name="int_ior" value="1"/><float name="ext_ior" value="1"/></bsdf></shape>"#,
            "must differ",
        ),
        (
            r#"<shape type="sphere"><bsdf type="plastic"><float name="alpha" value="0.1"/></bsdf></shape>"#,
            "alpha",
        ),
        (
            r#"<emitter type="envmap"><string name="filename" value="x.exr"/><boolean name="mis_compensation" value="true"/></emitter>"#,
            "mis_compensation",
        ),
        (
            r#"<emitter type="envmap"><string name="filename" value="x.exr"/><transform name="to_world"><scale value="2"/></transform></emitter>"#,
            "must be a rotation",
        ),
        (
            r#"<emitter type="envmap"><string name="filename" value="x.exr"/></emitter><emitter type="constant"/>"#,
            "one environment",
        ),
        (r#"<emitter type="envmap"/>"#, "needs a filename"),
        (r#"<emitter type="spot"/>"#, "spot emitter"),
        (r#"<shape type="cylinder"/>"#, "cylinder shape"),
        // Instancing: a shape group and its instances.
        (
            r#"<shape type="shapegroup" id="g"><shape type="sphere"/></shape><shape type="instance"><ref id="g"/></shape>"#,
            "shapegroup shape",
        ),
        (r#"<shape type="instance"/>"#, "instance shape"),
        (
            r#"<shape type="serialized"><string name="filename" value="a.serialized"/></shape>"#,
            "cannot read the serialized mesh",
        ),
        (
            r#"<shape type="sphere"><float name="radius" value="1"/><float name="radiuss" value="1"/></shape>"#,
            "radiuss",
        ),
        (
            r#"<shape type="sphere"><bsdf type="diffuse"><spectrum name="reflectance" value="400:0.1, 700:0.5"/></bsdf></shape>"#,
            "RGB",
        ),
        (
            r#"<shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"/></bsdf></shape>"#,
            "the bitmap texture needs a filename",
        ),
        (
            r#"<shape type="sphere"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance"><transform name="to_uv"><rotate z="1" angle="30"/></transform></texture></bsdf></shape>"#,
            "rotates, shears",
        ),
        (
            r#"<shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="a.png"/><string name="wrap_mode" value="border"/></texture></bsdf></shape>"#,
            "unknown wrap_mode \"border\"",
        ),
        (
            r#"<shape type="sphere"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance"/><rgb name="reflectance" value="0.5"/></bsdf></shape>"#,
            "both as a value and as a texture",
        ),
        (
            r#"<shape type="sphere"><bsdf type="diffuse"><texture type="noise" name="reflectance"/></bsdf></shape>"#,
            "noise texture is not supported",
        ),
        (
            r#"<texture type="checkerboard" id="tex"/><shape type="sphere"><bsdf type="roughplastic"><ref name="alpha" id="tex"/></bsdf></shape>"#,
            "reads a texture only for diffuse_reflectance",
        ),
        (
            r#"<shape type="cube"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance"/></bsdf></shape>"#,
            "textured cube",
        ),
        (
            r#"<shape type="sphere"><bsdf type="conductor"><texture type="checkerboard" name="eta"/></bsdf></shape>"#,
            "reads no texture",
        ),
        (
            r#"<emitter type="point"><bsdf type="diffuse"/></emitter>"#,
            "holds no bsdf",
        ),
        (
            r#"<shape type="sphere"><medium type="homogeneous" name="interior"/></shape>"#,
            "participating media",
        ),
        (r#"<integrator type="volpath"/>"#, "volpath integrator"),
        (
            r#"<emitter type="area"><rgb name="radiance" value="1"/></emitter>"#,
            "inside a <shape>",
        ),
        (
            r#"<shape type="sphere"><bsdf type="dielectric"><string name="int_ior" value="unobtainium"/></bsdf></shape>"#,
            "unobtainium",
        ),
        (
            r#"<shape type="sphere"><bsdf type="conductor"><string name="material" value="Unobtainium"/></bsdf></shape>"#,
            "unknown conductor preset",
        ),
        (
            r#"<shape type="sphere"><bsdf type="conductor"><string name="material" value="Cu"/><rgb name="k" value="1"/></bsdf></shape>"#,
            "not both",
        ),
        (
            r#"<shape type="sphere"><transform name="to_world"><scale x="1" y="2"/></transform></shape>"#,
            "scale all axes alike",
        ),
        (
            r#"<shepe type="sphere"/>"#,
            "unsupported XML element <shepe>",
        ),
    ];
    for (i, (body, want)) in cases.iter().enumerate() {
        let e = load_err(&format!("refuse-{i}"), &scene(body));
        // The body starts on line 9 of the file.
        assert!(
            e.contains(want) && e.contains("scene.xml:9:"),
            "{body}\n-> {e}"
        );
    }
    let e = load_err("old", r#"<scene version="0.6.0"/>"#);
    assert!(e.contains("versions 2.x and 3.x"), "{e}");
    let e = load_err(
        "no-sensor",
        r#"<scene version="3.0.0"><shape type="sphere"/></scene>"#,
    );
    assert!(e.contains("no <sensor>"), "{e}");
    let e = load_err(
        "not-xml",
        "<scene version=\"3.0.0\">\n  <shape type=\"sphere\">\n</scene>",
    );
    assert!(
        e.contains("scene.xml:3:") && e.contains("not a valid XML file"),
        "{e}"
    );
}

/// `hide_emitters` on `path` and `direct` is `render.hide_emitters`
/// (default false); the exporter writes it back only where it is set.
#[test]
fn hide_emitters_is_read_from_the_path_and_direct_integrators() {
    for (integrator, depth) in [("path", -1), ("direct", 2)] {
        let body = format!(
            r#"<integrator type="{integrator}"><boolean name="hide_emitters" value="true"/></integrator>
    <shape type="sphere"><bsdf type="diffuse"/></shape>"#
        );
        let d = load(&format!("hide-{integrator}"), &scene(&body));
        assert!(d.render.hide_emitters, "{integrator}");
        assert_eq!(d.render.max_depth, depth, "{integrator}");
    }
    let d = load(
        "hide-default",
        &scene(r#"<integrator type="path"/><shape type="sphere"><bsdf type="diffuse"/></shape>"#),
    );
    assert!(!d.render.hide_emitters);
    let dir = scratch("hide-export");
    let xml = limn::build::export_mitsuba::export_mitsuba(&d, &dir).unwrap();
    assert!(!std::fs::read_to_string(&xml)
        .unwrap()
        .contains("hide_emitters"));
}

/// Mitsuba's disk is the unit disk at z = 0 placed by to_world, facing
/// the inverse transpose of +z; flip_normals mirrors its local z.
#[test]
fn a_disk_is_placed_by_to_world_and_turned_over_by_flip_normals() {
    let body = r#"<shape type="disk"><transform name="to_world">
        <scale x="2" y="0.5" z="3"/><rotate x="1" angle="90"/><translate x="1" y="2" z="3"/>
    </transform>BOOL</shape>"#;
    let room = u64::MAX;
    for (flip, bool) in [
        (false, ""),
        (true, r#"<boolean name="flip_normals" value="true"/>"#),
    ] {
        let d = load(&format!("disk-{flip}"), &scene(&body.replace("BOOL", bool)));
        let GeometryDesc::Disk { .. } = d.shapes[0].geometry else {
            panic!("{:?}", d.shapes[0].geometry)
        };
        let g = limn::build::shapes::shape_geometry(&d.shapes[0], room).unwrap();
        let limn::build::shapes::WorldGeometry::Disk {
            center,
            u,
            v,
            flip: f,
        } = g
        else {
            panic!("not a disk")
        };
        // +90° about x takes y to z and z to −y.
        assert!(close(center, DVec3::new(1.0, 2.0, 3.0)), "{center}");
        assert!(close(u, DVec3::new(2.0, 0.0, 0.0)), "{u}");
        assert!(close(v, DVec3::new(0.0, 0.0, 0.5)), "{v}");
        // u × v = (0, −1, 0): the front is −y, the image of +z, unless flipped.
        assert_eq!(f, flip);
    }
    let e = load_err(
        "disk-singular",
        &scene(
            r#"<shape type="disk"><transform name="to_world"><scale z="0"/></transform></shape>"#,
        ),
    );
    assert!(e.contains("invertible") && e.contains(":9:"), "{e}");
}

#[test]
fn a_cube_faces_outward() {
    let d = load("cube", &scene(r#"<shape type="cube"/>"#));
    let GeometryDesc::Mesh {
        source: MeshSource::Inline(m),
        normals: NormalsMode::Flat,
        ..
    } = &d.shapes[0].geometry
    else {
        panic!("{:?}", d.shapes[0].geometry)
    };
    assert_eq!(m.triangles.len(), 12);
    for t in &m.triangles {
        let p = t.map(|i| m.positions[i as usize]);
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        let c = (p[0] + p[1] + p[2]) / 3.0;
        assert!(n.dot(c) > 0.0, "triangle {t:?} faces inward");
    }
}

const PLY_ASCII: &str =
    "ply\nformat ascii 1.0\ncomment a unit square, as a quad\nelement vertex 4\n\
property float x\nproperty float y\nproperty float z\nproperty float u\nproperty float v\n\
element face 1\nproperty list uchar int vertex_indices\nend_header\n\
0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n4 0 1 2 3\n";

fn ply_binary(big: bool) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat {} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         property float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
        if big { "binary_big_endian" } else { "binary_little_endian" }
    )
    .into_bytes();
    let f = |b: &mut Vec<u8>, x: f32| {
        b.extend(if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        })
    };
    for v in [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0, 1.0, 1.0],
        [0.0, 1.0, 0.0, 0.0, 1.0],
    ] {
        for x in v {
            f(&mut b, x);
        }
    }
    b.push(4);
    for i in [0i32, 1, 2, 3] {
        b.extend(if big {
            i.to_be_bytes()
        } else {
            i.to_le_bytes()
        });
    }
    b
}

#[test]
fn ply_meshes_read_alike_in_every_format() {
    let dir = scratch("ply");
    let ascii = dir.join("a.ply");
    std::fs::write(&ascii, PLY_ASCII).unwrap();
    let want = limn::io::meshfile::load_mesh(&ascii).unwrap_or_else(|e| panic!("{e}"));
    // The quad is a fan of two triangles, counter-clockwise, with its uvs.
    assert_eq!(want.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(want.uvs.len(), 4);
    for big in [false, true] {
        let p = dir.join(format!("b{big}.ply"));
        std::fs::write(&p, ply_binary(big)).unwrap();
        assert_eq!(
            limn::io::meshfile::load_mesh(&p).unwrap_or_else(|e| panic!("{e}")),
            want
        );
    }
    // A header that claims more than the file holds is refused before
    // anything is allocated.
    let p = dir.join("bomb.ply");
    std::fs::write(
        &p,
        PLY_ASCII.replace("element face 1", "element face 4000000000"),
    )
    .unwrap();
    let e = limn::io::meshfile::load_mesh(&p).unwrap_err().to_string();
    assert!(e.contains("more than the file"), "{e}");
    let p = dir.join("short.ply");
    std::fs::write(&p, &ply_binary(false)[..ply_binary(false).len() - 3]).unwrap();
    let e = limn::io::meshfile::load_mesh(&p).unwrap_err().to_string();
    assert!(e.contains("ends before"), "{e}");
    let p = dir.join("nan.ply");
    std::fs::write(&p, PLY_ASCII.replace("1 1 0 1 1", "1 nan 0 1 1")).unwrap();
    let e = limn::io::meshfile::load_mesh(&p).unwrap_err().to_string();
    assert!(e.contains("not finite"), "{e}");
    let p = dir.join("index.ply");
    std::fs::write(&p, PLY_ASCII.replace("4 0 1 2 3", "4 0 1 2 9")).unwrap();
    let e = limn::io::meshfile::load_mesh(&p).unwrap_err().to_string();
    assert!(e.contains("refers to vertex 9"), "{e}");
}

/// A quad facing +z, lit from +z, seen from +z (front) or −z (back).
fn one_sided_render(one_sided: bool, from_back: bool) -> f64 {
    let mut d = empty_scene(
        settings(8, 8, 16),
        camera(
            [0.0, 0.0, if from_back { -3.0 } else { 3.0 }],
            [0.0; 3],
            60.0,
        ),
    );
    let m = add_material(
        &mut d,
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(DVec3::splat(0.8)),
            one_sided,
        },
    );
    d.shapes.push(rectangle(DMat4::IDENTITY, m, None));
    d.environment = Some(DVec3::ONE);
    let film = render(&build(&d));
    film.develop()
        .iter()
        .map(|p| p.as_dvec3().element_sum())
        .sum::<f64>()
}

#[test]
fn a_one_sided_bsdf_is_black_from_behind() {
    let front = one_sided_render(true, false);
    let back_two = one_sided_render(false, true);
    let back_one = one_sided_render(true, true);
    assert!(front > 0.0 && back_two > 0.0);
    // Seen from behind it reflects nothing; the environment around the
    // quad is what is left.
    let env_only = {
        let mut d = empty_scene(settings(8, 8, 16), camera([0.0, 0.0, -3.0], [0.0; 3], 60.0));
        d.environment = Some(DVec3::ONE);
        let m = add_material(&mut d, diffuse(0.0));
        d.shapes.push(rectangle(DMat4::IDENTITY, m, None));
        render(&build(&d))
            .develop()
            .iter()
            .map(|p| p.as_dvec3().element_sum())
            .sum::<f64>()
    };
    assert!(
        (back_one - env_only).abs() < 1e-9 * env_only,
        "{back_one} vs {env_only}"
    );
    // From the front, one-sided and two-sided are the same BSDF.
    assert_eq!(front, one_sided_render(false, false));
    assert!(back_two > env_only * 1.2, "{back_two} vs {env_only}");
}

#[test]
fn two_sided_false_is_a_toml_key_and_exports_bare() {
    let dir = scratch("two-sided-key");
    let toml = dir.join("s.toml");
    std::fs::write(
        &toml,
        r#"[camera]
eye = [0, 0, 5]
look_at = [0, 0, 0]
fov = 40
[materials.back]
type = "diffuse"
two_sided = false
[materials.front]
type = "diffuse"
[[shapes]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "back"
[[shapes]]
type = "sphere"
center = [3, 0, 0]
radius = 1
material = "front"
"#,
    )
    .unwrap();
    let d = limn::scene::load_scene(&toml).unwrap();
    assert!(matches!(
        d.materials[0],
        MaterialDesc::Diffuse {
            one_sided: true,
            ..
        }
    ));
    assert!(matches!(
        d.materials[1],
        MaterialDesc::Diffuse {
            one_sided: false,
            ..
        }
    ));
    let xml = limn::build::export_mitsuba::export_mitsuba(&d, &dir.join("out")).unwrap();
    let text = std::fs::read_to_string(&xml).unwrap();
    assert!(
        text.contains(r#"<bsdf id="mat0" type="diffuse">"#),
        "{text}"
    );
    assert!(
        text.contains(r#"<bsdf type="twosided" id="mat1"><bsdf type="diffuse">"#),
        "{text}"
    );
}

fn shared(rel: &str) -> Option<PathBuf> {
    shared_mitsuba_scenes().map(|d| d.join(rel))
}

fn defs(d: &[(&str, &str)]) -> Vec<(String, String)> {
    d.iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

#[test]
fn the_public_mitsuba_scenes_load_or_say_what_is_missing() {
    let Some(cbox) = shared("mi-cbox/scenes/cbox/cbox-rgb.xml") else {
        return;
    };
    let (d, _) = load_mitsuba_scene(&cbox, &defs(&[("res", "64"), ("spp", "16")]))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        (
            d.render.width,
            d.render.height,
            d.render.spp,
            d.render.max_depth
        ),
        (64, 64, 16, 6)
    );
    assert_eq!(d.shapes.len(), 8);
    assert_eq!(d.shapes.iter().filter(|s| s.emission.is_some()).count(), 1);
    assert_eq!(d.render.filter, FilterKind::Box);
    let scene = build(&d);
    assert!(scene.shapes.iter().all(|s| s.one_sided));

    let simple = shared("tut-simple/simple.xml").unwrap();
    let (d, _) = load_mitsuba_scene(&simple, &[]).unwrap_or_else(|e| panic!("{e}"));
    // `direct` is the path tracer at depth 2; two point lights; the PLY teapot.
    assert_eq!(d.render.max_depth, 2);
    assert_eq!(d.point_lights.len(), 2);
    let GeometryDesc::Mesh {
        source: MeshSource::File { path, .. },
        normals,
        ..
    } = &d.shapes[0].geometry
    else {
        panic!()
    };
    assert_eq!(*normals, NormalsMode::FileElseAngleWeighted);
    let mesh = limn::io::meshfile::load_mesh(path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(mesh.triangles.len(), 2256);

    let tut = shared("tut-cbox/cbox.xml").unwrap();
    let (d, _) = load_mitsuba_scene(&tut, &[]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(d.render.filter, FilterKind::Tent);
    // A mirror and a glass sphere placed by to_world.
    let spheres: Vec<_> = d
        .shapes
        .iter()
        .filter(|s| matches!(s.geometry, GeometryDesc::Sphere { .. }))
        .collect();
    assert_eq!(spheres.len(), 2);
    assert!(
        matches!(d.materials[spheres[1].material], MaterialDesc::Dielectric { ior, .. } if ior == 1.5046)
    );

    // matpreview's envmap: scale 3, turned by a rotate and a matrix.
    let rel = "mi-matpreview/scenes/matpreview/matpreview.xml";
    let (d, _) = load_mitsuba_scene(&shared(rel).unwrap(), &[]).unwrap_or_else(|e| panic!("{e}"));
    let e = d.environment_map.expect("matpreview's envmap");
    assert!(e.file.ends_with("envmap.exr") && e.file.exists());
    assert_eq!(e.scale, 3.0);
    assert!(limn::scene::description::is_rotation(&e.to_world));
    assert_eq!(d.environment, None);
}

#[test]
fn an_envmap_reads_mitsubas_parameters_and_order_of_transforms() {
    let xml = scene(
        r#"<emitter type="envmap">
             <string name="filename" value="sky.exr"/>
             <float name="scale" value="0.5"/>
             <transform name="to_world">
               <rotate y="1" angle="90"/>
               <rotate x="1" angle="90"/>
             </transform>
           </emitter>"#,
    );
    let d = load("envmap-params", &xml);
    let e = d.environment_map.expect("an envmap");
    assert_eq!(e.scale, 0.5);
    assert!(e.file.ends_with("sky.exr"));
    // Applied in the order written: a quarter turn about y takes +x to −z,
    // and one about x then takes −z to +y (the other order gives −z).
    let x = e.to_world * DVec3::X;
    assert!(close(x, DVec3::Y), "{x}");
    // Defaults: scale 1, no turn.
    let d = load(
        "envmap-defaults",
        &scene(r#"<emitter type="envmap"><string name="filename" value="sky.exr"/></emitter>"#),
    );
    let e = d.environment_map.unwrap();
    assert_eq!((e.scale, e.to_world), (1.0, glam::DMat3::IDENTITY));
}

/// A bitmap's `wrap_mode` and `raw` become the image's `wrap` and `raw`
/// (Mitsuba's defaults: repeat, not raw).
#[test]
fn a_bitmaps_wrap_mode_and_raw_are_read() {
    let bitmap = |params: &str| {
        scene(&format!(
            r#"<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance">
                 <string name="filename" value="a.png"/>{params}</texture></bsdf></shape>"#
        ))
    };
    let read = |test: &str, params: &str| match load(test, &bitmap(params)).materials[0].texture() {
        Some(TextureDesc::Image { wrap, raw, .. }) => (*wrap, *raw),
        t => panic!("{t:?}"),
    };
    assert_eq!(read("bitmap-defaults", ""), (WrapMode::Repeat, false));
    let cases = [
        (
            r#"<string name="wrap_mode" value="mirror"/>"#,
            (WrapMode::Mirror, false),
        ),
        (
            r#"<string name="wrap_mode" value="clamp"/><boolean name="raw" value="true"/>"#,
            (WrapMode::Clamp, true),
        ),
        (
            r#"<string name="wrap_mode" value="repeat"/>"#,
            (WrapMode::Repeat, false),
        ),
    ];
    for (i, (params, want)) in cases.into_iter().enumerate() {
        assert_eq!(read(&format!("bitmap-wrap-{i}"), params), want, "{params}");
    }
}

#[test]
fn an_xml_scene_renders_from_the_command_line() {
    let p = write(
        "cli",
        &[(
            "scene.xml",
            &scene(
                r#"<default name="r" value="0.5"/>
                   <shape type="sphere"><bsdf type="diffuse"><rgb name="reflectance" value="$r"/></bsdf></shape>
                   <emitter type="constant"/>"#,
            ),
        )],
    );
    let out = p.with_file_name("out.exr");
    let o = cli::render_bin()
        .arg(&p)
        .arg("-o")
        .arg(&out)
        .args(["--define", "r=0.25", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, px) = read_exr(&out);
    assert_eq!((w, h), (32, 24));
    // The sphere (reflectance 0.25 under a white sky) is darker than the sky.
    let centre = px[12 * 32 + 16];
    assert!(centre[0] < 0.5 && px[0][0] > 0.9, "{centre:?} {:?}", px[0]);
    // --set is for TOML scenes.
    let o = cli::render_bin()
        .arg(&p)
        .arg("-o")
        .arg(&out)
        .args(["--set", "render.spp=4", "--quiet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--define"));
}

/// `--lenient`: what limn refuses becomes its closest model or is left
/// out, with one warning per substitution naming its line; without it the
/// same scene is refused (exit 2), and from the command line the render
/// goes through with the warnings on standard error.
#[test]
fn lenient_substitutes_what_limn_does_not_model_and_says_where() {
    let xml = scene(
        r#"<medium type="homogeneous" id="fog"/>
    <shape type="sphere"><bsdf type="principled"><rgb name="base_color" value="0.2, 0.4, 0.6"/></bsdf></shape>
    <shape type="sphere"><point name="center" x="2" y="0" z="0"/>
        <bsdf type="roughdielectric"><float name="alpha" value="0.1"/><float name="int_ior" value="1.33"/></bsdf></shape>
    <shape type="sphere"><point name="center" x="-2" y="0" z="0"/><bsdf type="roughconductor"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.4"/></bsdf></shape>
    <shape type="cylinder"/>
    <emitter type="spot"/>
    <emitter type="constant"/>"#,
    );
    let e = load_err("lenient-strict", &xml);
    assert!(e.contains("medium"), "{e}");
    let p = write("lenient", &[("scene.xml", &xml)]);
    let (d, warnings) = limn::scene::mitsuba::load_mitsuba_scene_lenient(&p, &[], true)
        .unwrap_or_else(|e| panic!("{e}"));
    for w in &warnings {
        eprintln!("{w}");
    }
    assert_eq!(warnings.len(), 5, "{warnings:#?}");
    // Each names its place (the body starts on line 9, after the sensor);
    // the anisotropic conductor on line 13 is no substitution.
    for (w, (line, what)) in warnings.iter().zip([
        (9, "medium"),
        (10, "principled"),
        (12, "roughdielectric"),
        (14, "cylinder"),
        (15, "spot"),
    ]) {
        assert!(
            w.contains(&format!(":{line}:")) && w.contains(what) && w.contains("--lenient"),
            "{w}"
        );
    }
    assert_eq!(d.shapes.len(), 3, "the cylinder is left out");
    assert!(d.point_lights.is_empty() && d.environment.is_some());
    match &d.materials[d.shapes[0].material] {
        MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(c),
            ..
        } => assert_eq!(*c, DVec3::new(0.2, 0.4, 0.6)),
        m => panic!("principled became {m:?}"),
    }
    // A rough dielectric becomes the smooth one of its indices.
    assert_eq!(
        d.materials[d.shapes[1].material],
        MaterialDesc::Dielectric {
            ior: 1.33,
            ext_ior: 1.000277
        }
    );
    // Anisotropic roughness is imported as it is.
    match d.materials[d.shapes[2].material] {
        MaterialDesc::Conductor {
            alpha_u, alpha_v, ..
        } => assert_eq!((alpha_u, alpha_v), (0.1, 0.4)),
        ref m => panic!("{m:?}"),
    }
    let out = p.with_file_name("out.exr");
    let run = |lenient: bool| {
        let mut c = cli::render_bin();
        c.arg(&p).arg("-o").arg(&out).arg("--quiet");
        if lenient {
            c.arg("--lenient");
        }
        c.output().unwrap()
    };
    let o = run(false);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
    let o = run(true);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert_eq!(stderr.matches("--lenient").count(), 5, "{stderr}");
    assert!(out.exists());
}

fn rel_close(a: DVec3, b: DVec3, scale: f64) -> bool {
    (a - b).length() <= 1e-6 * scale.max(1.0)
}

/// What a scene means to both renderers, compared after TOML → export →
/// import: the film, depth and filter; the camera's eye, direction and up;
/// materials, emission and lights; and each shape's geometry in scene
/// coordinates (PLY holds f32, so positions, normals and uvs agree to f32
/// rounding). limn's own extensions (sampler, light selection, ...) have no
/// Mitsuba meaning and are not compared.
/// A material with its image's path and place cleared (an exported
/// scene's image is a copy elsewhere).
fn without_files(m: &MaterialDesc) -> MaterialDesc {
    let mut m = m.clone();
    if let Some(TextureDesc::Image { file, place, .. }) = m.texture_mut() {
        *file = PathBuf::new();
        *place = Default::default();
    }
    m
}

fn assert_same_meaning(a: &SceneDescription, b: &SceneDescription, what: &str) {
    let (ra, rb) = (&a.render, &b.render);
    assert_eq!(
        (
            ra.width,
            ra.height,
            ra.spp,
            ra.max_depth,
            ra.rr_depth,
            ra.seed,
            ra.filter,
            ra.hide_emitters
        ),
        (
            rb.width,
            rb.height,
            rb.spp,
            rb.max_depth,
            rb.rr_depth,
            rb.seed,
            rb.filter,
            rb.hide_emitters
        ),
        "{what}: render settings"
    );
    let (ca, cb) = (&a.camera, &b.camera);
    assert!(
        rel_close(ca.eye, cb.eye, ca.eye.length()),
        "{what}: eye {} vs {}",
        ca.eye,
        cb.eye
    );
    let dir = |c: &CameraDesc| (c.look_at - c.eye).normalize();
    assert!(
        (dir(ca) - dir(cb)).length() < 1e-9,
        "{what}: view direction"
    );
    // Up only matters orthogonalised against the view.
    let up = |c: &CameraDesc| {
        let d = dir(c);
        (c.up - d * c.up.dot(d)).normalize()
    };
    assert!((up(ca) - up(cb)).length() < 1e-9, "{what}: up");
    assert!(
        (ca.fov - cb.fov).abs() < 1e-9 && ca.fov_axis == cb.fov_axis,
        "{what}: fov"
    );
    assert_eq!(a.point_lights, b.point_lights, "{what}: point lights");
    assert_eq!(a.environment, b.environment, "{what}: environment");
    assert_eq!(
        a.environment_map.is_some(),
        b.environment_map.is_some(),
        "{what}: environment map"
    );
    if let (Some(ea), Some(eb)) = (&a.environment_map, &b.environment_map) {
        assert_eq!(ea.scale, eb.scale, "{what}: environment map scale");
        let turn = (ea.to_world - eb.to_world).to_cols_array();
        assert!(
            turn.iter().all(|x| x.abs() < 1e-12),
            "{what}: environment map turn"
        );
        assert_eq!(
            std::fs::read(&ea.file).unwrap(),
            std::fs::read(&eb.file).unwrap(),
            "{what}: environment map image"
        );
    }
    assert_eq!(a.shapes.len(), b.shapes.len(), "{what}: shape count");
    let room = u64::MAX;
    for (sa, sb) in a.shapes.iter().zip(&b.shapes) {
        let here = format!("{what}, shape {}", sa.name);
        assert_eq!(
            without_files(&a.materials[sa.material]),
            without_files(&b.materials[sb.material]),
            "{here}: material"
        );
        // The exported scene's image is a copy of ours.
        if let (
            Some(TextureDesc::Image { file: fa, .. }),
            Some(TextureDesc::Image { file: fb, .. }),
        ) = (
            a.materials[sa.material].texture(),
            b.materials[sb.material].texture(),
        ) {
            assert_eq!(
                std::fs::read(fa).unwrap(),
                std::fs::read(fb).unwrap(),
                "{here}: image"
            );
        }
        assert_eq!(
            sa.emission.filter(|e| e.max_element() > 0.0),
            sb.emission,
            "{here}: emission"
        );
        let ga = limn::build::shapes::shape_geometry(sa, room).unwrap();
        let gb = limn::build::shapes::shape_geometry(sb, room).unwrap();
        use limn::build::shapes::WorldGeometry as G;
        match (ga, gb) {
            (
                G::Sphere {
                    center: c1,
                    radius: r1,
                },
                G::Sphere {
                    center: c2,
                    radius: r2,
                },
            ) => {
                assert_eq!((c1, r1), (c2, r2), "{here}: sphere");
            }
            (G::Mesh(m1), G::Mesh(m2)) => {
                assert_eq!(m1.triangles.len(), m2.triangles.len(), "{here}: triangles");
                let size = m1
                    .positions
                    .iter()
                    .fold(0.0f64, |s, p| s.max(p.abs().max_element()));
                for (t1, t2) in m1.triangles.iter().zip(&m2.triangles) {
                    for c in 0..3 {
                        let (p1, p2) = (m1.positions[t1[c] as usize], m2.positions[t2[c] as usize]);
                        assert!(rel_close(p1, p2, size), "{here}: corner {p1} vs {p2}");
                    }
                }
                assert_eq!(
                    m1.normals.is_empty(),
                    m2.normals.is_empty(),
                    "{here}: normals"
                );
                // The uvs orient an anisotropic BSDF's tangents as well as
                // the textures; a triangle without uvs means corners at
                // (0, 0), (1, 0), (0, 1), which the PLY states.
                let uv = |m: &limn::geometry::mesh::MeshData, f: usize, c: usize| {
                    m.uv_triangles
                        .get(f)
                        .copied()
                        .flatten()
                        .map_or([DVec2::ZERO, DVec2::X, DVec2::Y][c], |t| {
                            m.uvs[t[c] as usize]
                        })
                };
                for f in 0..m1.triangles.len() {
                    for c in 0..3 {
                        let (a, b) = (uv(&m1, f, c), uv(&m2, f, c));
                        assert!(
                            (a - b).abs().max_element() <= 1e-6 * a.abs().max_element().max(1.0),
                            "{here}: uv {a} vs {b}"
                        );
                    }
                }
            }
            (
                G::Disk {
                    center: c1,
                    u: u1,
                    v: v1,
                    flip: f1,
                },
                G::Disk {
                    center: c2,
                    u: u2,
                    v: v2,
                    flip: f2,
                },
            ) => {
                let size = c1.abs().max_element().max(u1.length()).max(v1.length());
                for (a, b) in [(c1, c2), (u1, u2), (v1, v2)] {
                    assert!(rel_close(a, b, size), "{here}: disk {a} vs {b}");
                }
                assert_eq!(f1, f2, "{here}: which way the disk faces");
            }
            _ => panic!("{here}: a shape became another kind of shape"),
        }
    }
}

#[test]
fn toml_to_mitsuba_and_back_means_the_same_scene() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = ["scenes", "tests/scenes"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let (mut same, mut refused) = (0, 0);
    for f in &files {
        let what = f.file_name().unwrap().to_string_lossy().into_owned();
        let a = limn::scene::load_scene(f).unwrap_or_else(|e| panic!("{e}"));
        let dir = scratch(&format!("roundtrip-{what}"));
        let xml = match limn::build::export_mitsuba::export_mitsuba(&a, &dir) {
            Ok(x) => x,
            // Integrators Mitsuba has no counterpart for.
            Err(e) => {
                assert!(e.to_string().contains("Mitsuba 3 has no"), "{what}: {e}");
                continue;
            }
        };
        match load_mitsuba_scene(&xml, &[]) {
            Ok((b, _)) => {
                assert!(
                    a.render.integrator == IntegratorKind::Path,
                    "{what} imported"
                );
                assert_same_meaning(&a, &b, &what);
                same += 1;
            }
            Err(e) => {
                // What the importer does not read: AOV integrators.
                let e = e.to_string();
                assert!(e.contains("aov integrator"), "{what}: {e}");
                refused += 1;
            }
        }
    }
    eprintln!("round trip: {same} scenes the same, {refused} refused (AOVs)");
    assert!(same > 0);
}

/// The mean red of a render: a black unit sphere 5 from the eye (its
/// surface 4 to 6 away)
/// under a white sky.
fn clipped_mean(test: &str, clip: &str) -> f64 {
    let xml = format!(
        r#"<scene version="3.0.0">
    <sensor type="perspective"><float name="fov" value="30"/>{clip}
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/>
            <rfilter type="box"/></film>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    </sensor>
    <shape type="sphere"><float name="radius" value="1"/><bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf></shape>
    <emitter type="constant"/>
</scene>"#
    );
    let d = load(test, &xml);
    let film = render(&build(&d));
    let px = film.develop();
    px.iter().map(|p| p.x as f64).sum::<f64>() / px.len() as f64
}

#[test]
fn clipping_planes_hide_what_lies_outside_them() {
    let seen = clipped_mean("clip-none", "");
    // The sphere (black) covers part of the view; the sky is 1.
    assert!(seen > 0.2 && seen < 0.9, "{seen}");
    // Nearer than near_clip, or beyond far_clip, it is gone.
    for clip in [
        r#"<float name="near_clip" value="6.5"/>"#,
        r#"<float name="far_clip" value="3.5"/>"#,
    ] {
        let m = clipped_mean("clip", clip);
        assert!((m - 1.0).abs() < 1e-6, "{clip}: {m}");
    }
    // Planes that leave it whole change nothing.
    let m = clipped_mean(
        "clip-wide",
        r#"<float name="near_clip" value="0.5"/><float name="far_clip" value="100"/>"#,
    );
    assert!((m - seen).abs() < 1e-6, "{m} vs {seen}");
}

/// Mitsuba's checkerboard at its uv: color0 (true) where frac(u') > ½
/// and frac(v') > ½ agree, uv' = to_uv · uv.
fn mitsuba_checker(u: f64, v: f64, s: DVec2, t: DVec2) -> bool {
    let (x, y) = (s.x * u + t.x, s.y * v + t.y);
    (x - x.floor() > 0.5) == (y - y.floor() > 0.5)
}

#[test]
fn textures_map_onto_limns_uv_as_mitsuba_reads_them() {
    // One checkerboard and one bitmap, each with a to_uv of scale and
    // translation, on a sphere (uvs as they are) and an OBJ (Mitsuba flips
    // its v by default), and on an OBJ with flip_tex_coords off.
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
    let (s, t) = (DVec2::new(3.0, 5.0), DVec2::new(0.3, -0.15));
    let bsdfs = r#"
        <bsdf type="diffuse" id="chk"><texture type="checkerboard" name="reflectance">
            <rgb name="color0" value="0.9"/><rgb name="color1" value="0.1"/>
            <transform name="to_uv"><scale x="3" y="5"/><translate x="0.3" y="-0.15"/></transform>
        </texture></bsdf>
        <texture type="bitmap" id="img"><string name="filename" value="t.png"/>
            <transform name="to_uv"><scale x="3" y="5"/><translate x="0.3" y="-0.15"/></transform>
        </texture>
        <bsdf type="diffuse" id="bmp"><ref name="reflectance" id="img"/></bsdf>
        <bsdf type="diffuse" id="plain"><rgb name="reflectance" value="0.3"/></bsdf>"#;
    let shapes = r#"
        <shape type="sphere"><ref id="chk"/></shape>
        <shape type="obj"><string name="filename" value="t.obj"/><ref id="chk"/></shape>
        <shape type="obj"><string name="filename" value="t.obj"/><boolean name="flip_tex_coords" value="false"/><ref id="chk"/></shape>
        <shape type="sphere"><ref id="bmp"/></shape>
        <shape type="obj"><string name="filename" value="t.obj"/><ref id="bmp"/></shape>
        <shape type="sphere"><ref id="plain"/></shape>
        <shape type="obj"><string name="filename" value="t.obj"/><ref id="plain"/></shape>"#;
    let p = write(
        "texture-maps",
        &[
            ("scene.xml", &scene(&format!("{bsdfs}{shapes}"))),
            ("t.obj", obj),
        ],
    );
    let (d, _) = load_mitsuba_scene(&p, &[]).unwrap_or_else(|e| panic!("{e}"));
    let tex = |i: usize| d.materials[d.shapes[i].material].texture().unwrap().clone();
    // The sphere and the unflipped OBJ share a material; the flipped OBJ
    // has its own.
    assert_eq!(d.shapes[0].material, d.shapes[2].material);
    assert_ne!(d.shapes[0].material, d.shapes[1].material);
    // Untextured, a BSDF is one material whatever the shapes' flips.
    assert_eq!(d.shapes[5].material, d.shapes[6].material);
    let mut i = 0;
    let mut next = || {
        i += 1;
        limn::sampling::sampler::Sampler::new(7, i, 0, 0).next_1d() as f64
    };
    for (shape, flipped) in [(0, false), (1, true), (2, false)] {
        let TextureDesc::Checkerboard {
            scale,
            offset,
            color0,
            ..
        } = tex(shape)
        else {
            panic!("{:?}", tex(shape))
        };
        assert_eq!(color0, DVec3::splat(0.9));
        for _ in 0..2000 {
            let (u, v) = (next(), next());
            // limn: color0 where floor(u·su + ou) + floor(v·sv + ov) is even.
            let (x, y) = (u * scale.x + offset.x, v * scale.y + offset.y);
            let ours = (x.floor() + y.floor()).rem_euclid(2.0) == 0.0;
            let v_mitsuba = if flipped { 1.0 - v } else { v };
            assert_eq!(
                ours,
                mitsuba_checker(u, v_mitsuba, s, t),
                "shape {shape} at ({u}, {v})"
            );
        }
    }
    for (shape, flipped) in [(3, false), (4, true)] {
        let TextureDesc::Image { scale, offset, .. } = tex(shape) else {
            panic!("{:?}", tex(shape))
        };
        for _ in 0..100 {
            let (u, v) = (next(), next());
            let vm = if flipped { 1.0 - v } else { v };
            // Mitsuba reads the image at uv' = to_uv · uv with v' = 0 its top
            // row; limn at uv·scale + offset with v = 0 its bottom row.
            let (xm, ym) = (s.x * u + t.x, 1.0 - (s.y * vm + t.y));
            let (xl, yl) = (u * scale.x + offset.x, v * scale.y + offset.y);
            // Equal, not only modulo 1: mirror and clamp read texels past
            // the edges by where the coordinate is.
            assert!(
                (xm - xl).abs() < 1e-9 && (ym - yl).abs() < 1e-9,
                "shape {shape} at ({u}, {v})"
            );
        }
    }
}

/// roughconductor's `alpha_u` and `alpha_v` become the conductor's, floored
/// at 1e-4 as Mitsuba floors them; what Mitsuba refuses (one without the
/// other, both with `alpha`, anisotropic roughplastic) and what limn's
/// shapes cannot orient as Mitsuba's do (a cube, which has no uvs here; a
/// sphere whose z axis is turned) are refused at their place.
#[test]
fn roughconductor_anisotropy_maps_through() {
    let d = load(
        "anisotropic",
        &scene(
            r#"<shape type="sphere"><bsdf type="roughconductor"><string name="distribution" value="ggx"/>
                   <float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.4"/></bsdf></shape>
               <shape type="sphere"><transform name="to_world"><rotate z="1" angle="30"/></transform>
                   <bsdf type="roughconductor"><float name="alpha_u" value="0.3"/><float name="alpha_v" value="0"/></bsdf></shape>
               <shape type="sphere"><bsdf type="roughconductor"><float name="alpha_u" value="0.2"/><float name="alpha_v" value="0.2"/></bsdf></shape>"#,
        ),
    );
    let alphas: Vec<_> = (0..3)
        .map(|i| conductor_microfacets(&d.materials[d.shapes[i].material]))
        .collect();
    assert_eq!(
        alphas,
        [
            (0.05, 0.4, Distribution::Ggx),
            (0.3, 1e-4, Distribution::Beckmann),
            (0.2, 0.2, Distribution::Beckmann),
        ]
    );
    let bsdf = |alphas: &str| format!(r#"<bsdf type="roughconductor">{alphas}</bsdf>"#);
    let aniso = bsdf(r#"<float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/>"#);
    let cases = [
        (
            format!(
                "<shape type=\"sphere\">{}</shape>",
                bsdf(r#"<float name="alpha_u" value="0.1"/>"#)
            ),
            "give both alpha_u and alpha_v",
        ),
        (
            format!(
                "<shape type=\"sphere\">{}</shape>",
                bsdf(
                    r#"<float name="alpha" value="0.1"/><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/>"#
                )
            ),
            "either alpha or alpha_u and alpha_v",
        ),
        (
            format!("<shape type=\"cube\">{aniso}</shape>"),
            "anisotropic BSDF on a cube",
        ),
        (
            format!(
                "<shape type=\"sphere\"><transform name=\"to_world\"><rotate x=\"1\" angle=\"90\"/></transform>{aniso}</shape>"
            ),
            "must keep its z axis",
        ),
    ];
    for (body, says) in cases {
        let e = load_err("anisotropic-refused", &scene(&body));
        assert!(e.contains(says) && e.contains(":9:"), "{e}");
    }
}
