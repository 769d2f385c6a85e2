//! Bad input, class by class, through the `render` binary: every failure
//! exits 2 with a message naming the file (and the key, line and column
//! where there is one), never panics, and leaves an existing output file
//! untouched and no temporary file behind. Plus the replay of every input
//! the fuzzers found (`tests/inputs/`): each must be an error, never a
//! panic.

mod common;
use common::cli::{run, stderr, GOOD, SPHERE};
use common::scratch;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// GOOD with its sphere replaced by `shape` (the lines after `type =`).
fn with_shape(shape: &str) -> String {
    GOOD.replace(SPHERE, shape)
}

/// GOOD with a texture on the material.
fn with_texture(file: &str) -> String {
    GOOD.replace(
        "type = \"diffuse\"",
        &format!("type = \"diffuse\"\nreflectance = {{ texture = \"image\", file = \"{file}\" }}"),
    )
}

/// GOOD lit by an environment map read from `file` (its `file` key is
/// on line 22).
fn with_envmap(file: &str) -> String {
    format!("{GOOD}\n[environment]\nfile = \"{file}\"\n")
}

struct Case {
    name: &'static str,
    scene: String,
    /// Other files beside the scene.
    files: Vec<(&'static str, Vec<u8>)>,
    /// What the message must contain.
    needles: Vec<&'static str>,
}

fn case(name: &'static str, scene: String, needles: &[&'static str]) -> Case {
    Case {
        name,
        scene,
        files: vec![],
        needles: needles.to_vec(),
    }
}

fn with_files(mut c: Case, files: Vec<(&'static str, Vec<u8>)>) -> Case {
    c.files = files;
    c
}

/// Each case in its own folder: exit 2, the needles in the message, no
/// panic, the old output untouched, nothing else left in the folder.
fn check(group: &str, cases: Vec<Case>) {
    let mut failures = Vec::new();
    for c in cases {
        let dir = scratch(&format!("{group}-{}", c.name));
        let scene = dir.join(format!("{}.toml", c.name));
        std::fs::write(&scene, &c.scene).unwrap();
        for (f, bytes) in &c.files {
            std::fs::write(dir.join(f), bytes).unwrap();
        }
        let out = dir.join("out.exr");
        std::fs::write(&out, b"precious").unwrap();
        let before: Vec<_> = listing(&dir);
        let o = run(&[
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        let msg = stderr(&o);
        let mut problems = Vec::new();
        if o.status.code() != Some(2) {
            problems.push(format!("exit {:?}", o.status.code()));
        }
        for n in &c.needles {
            if !msg.contains(n) {
                problems.push(format!("message lacks {n:?}"));
            }
        }
        if msg.contains("panicked") || msg.contains("internal failure") {
            problems.push("panicked".into());
        }
        if std::fs::read(&out).unwrap() != b"precious" {
            problems.push("output changed".into());
        }
        if listing(&dir) != before {
            problems.push(format!("files left behind: {:?}", listing(&dir)));
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {} — {}",
                c.name,
                problems.join(", "),
                msg.trim()
            ));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn toml_syntax_errors() {
    check(
        "syntax",
        vec![
            case(
                "equals",
                GOOD.replace("radius = 1", "radius = = 1"),
                &["equals.toml:17:"],
            ),
            case(
                "duplicate",
                GOOD.replace("radius = 1", "radius = 1\nradius = 2"),
                &["duplicate.toml:18:", "radius"],
            ),
            case(
                "string",
                GOOD.replace("type = \"diffuse\"", "type = \"diffuse"),
                &["string.toml:12:"],
            ),
            case(
                "header",
                GOOD.replace("[materials.white]", "[materials.white"),
                &["header.toml:11:"],
            ),
            case(
                "inline",
                with_shape("type = \"rectangle\"\ntransform = { scale = 2"),
                &["inline.toml:16:"],
            ),
            case(
                "truncated",
                GOOD[..GOOD.len() / 2].to_string() + "[[sha",
                &["truncated.toml:"],
            ),
        ],
    );
}

#[test]
fn unknown_keys() {
    check(
        "unknown",
        vec![
            case(
                "top",
                GOOD.replace("[camera]", "[camerra]"),
                &["top.toml:6:", "camerra"],
            ),
            case(
                "render",
                GOOD.replace("spp = 1", "spp = 1\nssp = 2"),
                &["render.toml:5:", "ssp"],
            ),
            case(
                "camera",
                GOOD.replace("fov = 40", "fov = 40\nfocus = 3"),
                &["camera.toml:10:", "focus"],
            ),
            case(
                "material",
                GOOD.replace("type = \"diffuse\"", "type = \"diffuse\"\nroughness = 0.1"),
                &["material.toml:13:", "roughness"],
            ),
            case(
                "shape",
                GOOD.replace("radius = 1", "radius = 1\nradiuss = 2"),
                &["shape.toml:18:", "radiuss"],
            ),
            case(
                "transform",
                with_shape("type = \"rectangle\"\ntransform = { scale = 2, shear = 1 }"),
                &["transform.toml:16:", "shear"],
            ),
        ],
    );
}

#[test]
fn wrong_types() {
    check(
        "types",
        vec![
            case(
                "spp",
                GOOD.replace("spp = 1", "spp = \"many\""),
                &["spp.toml:4:", "render.spp"],
            ),
            case(
                "float_spp",
                GOOD.replace("spp = 1", "spp = 1.5"),
                &["float_spp.toml:4:", "render.spp"],
            ),
            case(
                "center",
                GOOD.replace("center = [0, 0, 0]", "center = \"origin\""),
                &["center.toml:16:", "shapes[0].center"],
            ),
            case(
                "vector2",
                GOOD.replace("center = [0, 0, 0]", "center = [0, 0]"),
                &["vector2.toml:16:", "shapes[0].center"],
            ),
            case(
                "emission",
                GOOD.replace("emission = 1", "emission = { r = 1 }"),
                &["emission.toml:19:", "shapes[0].emission"],
            ),
            case(
                "shapes",
                GOOD.replace("[[shapes]]", "[shapes]"),
                &["shapes.toml:", "shapes"],
            ),
            case(
                "bool",
                GOOD.replace("radius = 1", "radius = true"),
                &["bool.toml:17:", "shapes[0].radius"],
            ),
        ],
    );
}

#[test]
fn out_of_range_and_non_finite_values() {
    check(
        "range",
        vec![
            case("nan", GOOD.replace("fov = 40", "fov = nan"), &["nan.toml:9:", "camera.fov"]),
            case("inf", GOOD.replace("radius = 1", "radius = inf"), &["inf.toml:17:", "shapes[0].radius"]),
            case("overflow", GOOD.replace("radius = 1", "radius = 1e999"), &["overflow.toml:17:", "shapes[0].radius"]),
            case("negative", GOOD.replace("radius = 1", "radius = -1"), &["negative.toml:17:", "shapes[0].radius"]),
            case("fov", GOOD.replace("fov = 40", "fov = 180"), &["fov.toml:9:", "camera.fov"]),
            case("width0", GOOD.replace("width = 8", "width = 0"), &["width0.toml:2:", "render.width"]),
            case(
                "width_u64",
                GOOD.replace("width = 8", "width = 99999999999999999999"),
                &["width_u64.toml:2:", "render.width"],
            ),
            case("width_u32", GOOD.replace("width = 8", "width = 5000000000"), &["width_u32.toml:2:", "render.width"]),
            case("depth", GOOD.replace("spp = 1", "spp = 1\nmax_depth = -2"), &["depth.toml:5:", "render.max_depth"]),
            case(
                "reflectance",
                GOOD.replace("type = \"diffuse\"", "type = \"diffuse\"\nreflectance = 1.5"),
                &["reflectance.toml:13:", "reflectance"],
            ),
            case(
                "reflectance_nan",
                GOOD.replace("type = \"diffuse\"", "type = \"diffuse\"\nreflectance = [nan, 0, 0]"),
                &["reflectance_nan.toml:13:", "reflectance[0]"],
            ),
            case("emission", GOOD.replace("emission = 1", "emission = -1"), &["emission.toml:19:", "shapes[0].emission"]),
            case(
                "eye",
                GOOD.replace("eye = [0, 0, 5]", "eye = [0, 0, 0]"),
                &["eye.toml:", "camera.look_at"],
            ),
            case("up", GOOD.replace("fov = 40", "fov = 40\nup = [0, 0, 1]"), &["up.toml:", "camera.up"]),
            // Finite, but beyond what the render frame can hold.
            case(
                "transform_overflow",
                with_shape(
                    "type = \"mesh\"\npositions = [[1e300,0,0],[0,1e300,0],[0,0,1e300]]\nindices = [[0,1,2]]\ntransform = { scale = 1e10 }",
                ),
                &["transform_overflow.toml", "shapes[0].transform"],
            ),
            case(
                "far_eye",
                GOOD.replace("eye = [0, 0, 5]", "eye = [0, 0, 1e20]"),
                &["far_eye.toml", "camera.eye"],
            ),
            case(
                "far_light",
                GOOD.to_string() + "\n[[lights]]\ntype = \"point\"\nposition = [1e200, 0, 0]\nintensity = 1\n",
                &["far_light.toml", "lights[0].position"],
            ),
        ],
    );
}

#[test]
fn unknown_material_names() {
    check(
        "material",
        vec![
            case(
                "shape",
                GOOD.replace("material = \"white\"", "material = \"whit\""),
                &["shape.toml:18:", "whit"],
            ),
            case(
                "type",
                GOOD.replace("type = \"diffuse\"", "type = \"difuse\""),
                &["type.toml:12:", "difuse"],
            ),
            case(
                "missing",
                GOOD.replace("material = \"white\"\n", ""),
                &["missing.toml", "material"],
            ),
        ],
    );
}

#[test]
fn missing_and_unreadable_files() {
    let dir = scratch("files-scene");
    let out = dir.join("out.exr");
    std::fs::write(&out, b"precious").unwrap();
    // The scene itself: missing, a folder, not UTF-8.
    for (scene, needle) in [
        (dir.join("absent.toml"), "absent.toml"),
        (dir.clone(), "files-scene"),
        (dir.join("binary.toml"), "binary.toml"),
    ] {
        std::fs::write(dir.join("binary.toml"), b"\x00\xff\xfe[render]").unwrap();
        let o = run(&[scene.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}: {msg}", scene.display());
        assert!(msg.contains(needle), "{msg}");
        assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    }
    check(
        "files",
        vec![
            case(
                "mesh",
                with_shape("type = \"mesh\"\nfile = \"absent.obj\""),
                &["mesh.toml:16:", "absent.obj"],
            ),
            case(
                "gltf",
                with_shape("type = \"mesh\"\nfile = \"absent.gltf\""),
                &["gltf.toml:16:", "absent.gltf"],
            ),
            case(
                "folder",
                with_shape("type = \"mesh\"\nfile = \".\""),
                &["folder.toml:16:", "shapes[0].file"],
            ),
            case(
                "extension",
                with_shape("type = \"mesh\"\nfile = \"mesh.ply\""),
                &["extension.toml:16:", "mesh.ply"],
            ),
            case(
                "texture",
                with_texture("absent.png"),
                &["texture.toml:13:", "absent.png"],
            ),
            with_files(
                case(
                    "gltf_buffer",
                    with_shape("type = \"mesh\"\nfile = \"m.gltf\""),
                    &["gltf_buffer.toml:16:", "m.gltf", "missing.bin"],
                ),
                vec![(
                    "m.gltf",
                    gltf_with_buffer_uri("missing.bin", 48).into_bytes(),
                )],
            ),
        ],
    );
}

/// A one-triangle glTF whose buffer is at `uri`.
fn gltf_with_buffer_uri(uri: &str, len: usize) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
"buffers":[{{"uri":"{uri}","byteLength":{len}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":12}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5125,"count":3,"type":"SCALAR"}}]}}"#
    )
}

/// The same with the buffer inline, indices `idx`.
fn gltf_inline(idx: [u32; 3], positions: [f32; 9]) -> String {
    let mut bytes: Vec<u8> = positions.iter().flat_map(|v| v.to_le_bytes()).collect();
    bytes.extend(idx.iter().flat_map(|v| v.to_le_bytes()));
    gltf_with_buffer_uri(
        &format!("data:application/octet-stream;base64,{}", base64(&bytes)),
        48,
    )
}

fn base64(b: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in b.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn mesh_file(
    name: &'static str,
    file: &'static str,
    bytes: Vec<u8>,
    needles: &[&'static str],
) -> Case {
    with_files(
        case(
            name,
            with_shape(&format!("type = \"mesh\"\nfile = \"{file}\"")),
            needles,
        ),
        vec![(file, bytes)],
    )
}

fn texture_file(
    name: &'static str,
    file: &'static str,
    bytes: Vec<u8>,
    needles: &[&'static str],
) -> Case {
    with_files(case(name, with_texture(file), needles), vec![(file, bytes)])
}

const TRIANGLE_OBJ: &[u8] = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

#[test]
fn corrupt_and_truncated_files() {
    let png =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/images/cornell-box.png"))
            .unwrap();
    let glb = {
        // A GLB whose declared length exceeds the file.
        let mut b = b"glTF".to_vec();
        b.extend(2u32.to_le_bytes());
        b.extend(4000u32.to_le_bytes());
        b.extend(b"\x10\x00\x00\x00JSON{\"asset\":");
        b
    };
    check(
        "corrupt",
        vec![
            mesh_file(
                "obj_truncated",
                "t.obj",
                TRIANGLE_OBJ[..20].to_vec(),
                &["t.obj:3:", "shapes[0].file"],
            ),
            mesh_file(
                "obj_binary",
                "b.obj",
                b"\x00\xff\xfe\x89PNG".to_vec(),
                &["b.obj", "UTF-8"],
            ),
            mesh_file("obj_empty", "e.obj", vec![], &["e.obj", "no faces"]),
            mesh_file(
                "obj_nan",
                "n.obj",
                b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
                &["n.obj:1:", "nan"],
            ),
            mesh_file(
                "obj_face",
                "f.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n".to_vec(),
                &["f.obj:4:"],
            ),
            mesh_file(
                "gltf_json",
                "j.gltf",
                b"{ not json".to_vec(),
                &["j.gltf:1:"],
            ),
            mesh_file(
                "gltf_empty",
                "e.gltf",
                b"{\"asset\":{\"version\":\"2.0\"}}".to_vec(),
                &["corrupt-gltf_empty", "e.gltf"],
            ),
            mesh_file("glb_truncated", "t.glb", glb, &["t.glb"]),
            mesh_file(
                "gltf_base64",
                "b.gltf",
                gltf_with_buffer_uri("data:application/octet-stream;base64,@@@@", 48).into_bytes(),
                &["b.gltf", "buffer 0"],
            ),
            mesh_file(
                "gltf_short",
                "s.gltf",
                gltf_with_buffer_uri("data:application/octet-stream;base64,AAAA", 3).into_bytes(),
                &["s.gltf"],
            ),
            mesh_file(
                "gltf_nan",
                "n.gltf",
                gltf_inline(
                    [0, 1, 2],
                    [f32::NAN, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                )
                .into_bytes(),
                &["n.gltf", "non-finite"],
            ),
            texture_file(
                "png_truncated",
                "t.png",
                png[..png.len() / 3].to_vec(),
                &["png_truncated.toml:13:", "t.png"],
            ),
            texture_file(
                "png_garbage",
                "g.png",
                b"\x89PNG\r\n\x1a\n\0\0\0\0".to_vec(),
                &["png_garbage.toml:13:", "g.png"],
            ),
            texture_file("png_header", "h.png", png[..40].to_vec(), &["h.png"]),
            texture_file(
                "jpeg_truncated",
                "t.jpg",
                b"\xff\xd8\xff\xe0\x00\x10JFIF".to_vec(),
                &["t.jpg"],
            ),
            texture_file(
                "exr_truncated",
                "t.exr",
                b"\x76\x2f\x31\x01\x02\x00\x00\x00".to_vec(),
                &["t.exr"],
            ),
            texture_file("exr_garbage", "g.exr", b"hello".to_vec(), &["g.exr"]),
            with_files(
                case(
                    "envmap_truncated",
                    with_envmap("sky.exr"),
                    &["envmap_truncated.toml:22:", "environment.file", "sky.exr"],
                ),
                vec![("sky.exr", b"\x76\x2f\x31\x01\x02\x00\x00\x00".to_vec())],
            ),
            with_files(
                case(
                    "envmap_huge",
                    with_envmap("big.exr"),
                    &["big.exr", "larger than"],
                ),
                vec![(
                    "big.exr",
                    std::fs::read(inputs().join("exr-header-claims-1e10-pixels.exr")).unwrap(),
                )],
            ),
            case(
                "envmap_absent",
                with_envmap("absent.hdr"),
                &["envmap_absent.toml:22:", "absent.hdr"],
            ),
            texture_file("huge_png", "big.png", huge_png(), &["big.png"]),
            texture_file(
                "huge_exr",
                "big.exr",
                std::fs::read(inputs().join("exr-header-claims-1e10-pixels.exr")).unwrap(),
                &["big.exr", "larger than"],
            ),
            case(
                "texture_device",
                with_texture("/dev/zero"),
                &["texture_device.toml:13:", "not a regular file"],
            ),
            mesh_file(
                "gltf_device",
                "d.gltf",
                gltf_with_buffer_uri("../../../../../../../../../../dev/zero", 48).into_bytes(),
                &["d.gltf", "not a regular file"],
            ),
            mesh_file(
                "gltf_file_uri",
                "f.gltf",
                gltf_with_buffer_uri("file:///dev/zero", 48).into_bytes(),
                &["f.gltf", "not supported"],
            ),
        ],
    );
}

/// A PNG whose header claims 100000 × 100000 pixels.
fn huge_png() -> Vec<u8> {
    fn crc(data: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let chunk = |t: &[u8], d: &[u8]| {
        let mut v = (d.len() as u32).to_be_bytes().to_vec();
        let mut td = t.to_vec();
        td.extend(d);
        v.extend(&td);
        v.extend(crc(&td).to_be_bytes());
        v
    };
    let mut ihdr = 100_000u32.to_be_bytes().to_vec();
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    png.extend(chunk(b"IEND", &[]));
    png
}

#[test]
fn indices_out_of_range() {
    check(
        "indices",
        vec![
            case(
                "inline",
                with_shape("type = \"mesh\"\npositions = [[0,0,0],[1,0,0],[0,1,0]]\nindices = [[0,1,3]]"),
                &["inline.toml:17:", "shapes[0].indices[0][2]"],
            ),
            case(
                "inline_negative",
                with_shape("type = \"mesh\"\npositions = [[0,0,0],[1,0,0],[0,1,0]]\nindices = [[0,-1,2]]"),
                &["inline_negative.toml:17:", "shapes[0].indices[0][1]"],
            ),
            case(
                "inline_uvs",
                with_shape(
                    "type = \"mesh\"\npositions = [[0,0,0],[1,0,0],[0,1,0]]\nindices = [[0,1,2]]\nuvs = [[0,0],[1,0]]",
                ),
                &["inline_uvs.toml:", "uvs"],
            ),
            mesh_file("obj", "i.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n".to_vec(), &["i.obj:4:"]),
            mesh_file("obj_negative", "n.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n".to_vec(), &["n.obj:4:"]),
            mesh_file("obj_zero", "z.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n".to_vec(), &["z.obj:4:"]),
            mesh_file(
                "obj_uv",
                "u.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/5 2/1 3/1\n".to_vec(),
                &["u.obj:5:"],
            ),
            mesh_file(
                "obj_huge",
                "h.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n".to_vec(),
                &["h.obj:4:"],
            ),
            mesh_file(
                "gltf",
                "i.gltf",
                gltf_inline([0, 1, 7], [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]).into_bytes(),
                &["i.gltf", "out of range"],
            ),
        ],
    );
}

#[test]
fn subdivision_levels_beyond_8() {
    check(
        "levels",
        vec![case(
            "nine",
            with_shape(
                "type = \"mesh\"\npositions = [[0,0,0],[1,0,0],[0,1,0]]\nindices = [[0,1,2]]\nsubdivision = { levels = 9 }",
            ),
            &["nine.toml:18:", "shapes[0].subdivision.levels"],
        )],
    );
}

#[test]
fn singular_transforms() {
    check(
        "singular",
        vec![
            case(
                "matrix",
                with_shape("type = \"rectangle\"\ntransform = { matrix = [1,0,0,0, 0,1,0,0, 0,0,0,0, 0,0,0,1] }"),
                &["matrix.toml:16:", "shapes[0].transform.matrix"],
            ),
            case(
                "scale",
                with_shape("type = \"rectangle\"\ntransform = { scale = [1, 0, 1] }"),
                &["scale.toml:16:", "shapes[0].transform.scale"],
            ),
            case(
                "axis",
                with_shape("type = \"rectangle\"\ntransform = { rotate = { axis = [0, 0, 0], angle = 10 } }"),
                &["axis.toml:16:", "shapes[0].transform.rotate.axis"],
            ),
            case(
                "mesh",
                with_shape(
                    "type = \"mesh\"\npositions = [[0,0,0],[1,0,0],[0,1,0]]\nindices = [[0,1,2]]\ntransform = { matrix = [1,2,3,0, 2,4,6,0, 0,0,1,0, 0,0,0,1] }",
                ),
                &["mesh.toml:", "shapes[0].transform.matrix"],
            ),
            mesh_file(
                "gltf_node",
                "s.gltf",
                gltf_inline([0, 1, 2], [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
                    .replace("\"nodes\":[{\"mesh\":0}]", "\"nodes\":[{\"mesh\":0,\"scale\":[1,0,1]}]")
                    .into_bytes(),
                &["s.gltf", "singular"],
            ),
        ],
    );
}

#[test]
fn huge_renders_are_refused_with_the_override_named() {
    use limn::scene::limits::{check_render_budget, check_render_budget_with};
    let dir = scratch("huge");
    for (name, body, key) in [
        (
            "film",
            GOOD.replace("width = 8\nheight = 8", "width = 60000\nheight = 60000"),
            "render.width",
        ),
        (
            "years",
            GOOD.replace(
                "width = 8\nheight = 8\nspp = 1",
                "width = 8192\nheight = 8192\nspp = 100000",
            ),
            "render.spp",
        ),
    ] {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, &body).unwrap();
        let desc = limn::scene::load_scene(&path).unwrap();
        let e = check_render_budget(&desc).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert_eq!(e.place.key.as_deref(), Some(key));
        let text = e.to_string();
        assert!(
            text.contains(&format!("{name}.toml"))
                && text.contains(key)
                && text.contains("--allow-huge"),
            "{text}"
        );
        check_render_budget_with(&desc, true).unwrap();
    }
}

fn inputs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/inputs")
}

/// Every file in tests/inputs/ (crashes and hangs the fuzzers found, and
/// hand-made cases) must load to an error, never a panic. Scenes are
/// parsed and built; meshes and images loaded by extension.
#[test]
fn replay_fuzz_inputs() {
    let dir = inputs();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e != "md"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no inputs in {}", dir.display());
    let mut failures = Vec::new();
    for f in &files {
        let ext = f
            .extension()
            .unwrap()
            .to_string_lossy()
            .to_ascii_lowercase();
        let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<(), String> {
            let r = match ext.as_str() {
                "toml" => limn::scene::load_scene(f)
                    .and_then(|d| limn::scene::limits::check_render_budget(&d).map(|_| d))
                    .and_then(|d| limn::build::build_scene(&d).map(|_| ())),
                "obj" | "gltf" | "glb" => limn::io::meshfile::load_mesh(f).map(|_| ()),
                "png" | "jpg" | "jpeg" | "exr" => {
                    limn::io::image::load_image_texture(f, &Default::default()).map(|_| ())
                }
                other => return Err(format!("unknown kind of input .{other}")),
            };
            match r {
                Err(e) if e.exit_code() == 2 => Ok(()),
                Err(e) => Err(format!("not an input error: {e}")),
                Ok(()) => Err("loaded without error".into()),
            }
        }));
        match outcome {
            Ok(Ok(())) => {}
            Ok(Err(m)) => failures.push(format!("{}: {m}", f.display())),
            Err(_) => failures.push(format!("{}: panicked", f.display())),
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

// ------------------------------------------------ hostile input ----

/// Run `render` with `args`, killed after `secs` seconds: `None` if it had
/// to be (it hung, or fell off a performance cliff).
fn run_within(args: &[&str], secs: u64) -> Option<std::process::Output> {
    use std::process::Stdio;
    let mut child = common::cli::render_bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("render runs");
    let start = std::time::Instant::now();
    while start.elapsed().as_secs() < secs {
        if child.try_wait().unwrap().is_some() {
            return Some(child.wait_with_output().unwrap());
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

/// Run `render` with its address space capped at `mib` MiB (`ulimit -v`),
/// so that a file that makes it allocate what it claims fails the test
/// (an allocation failure aborts: exit 134), not the machine.
fn run_capped(args: &[&str], mib: u64) -> std::process::Output {
    std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {}; exec \"$0\" \"$@\"", mib * 1024))
        .arg(env!("CARGO_BIN_EXE_render"))
        .args(args)
        .output()
        .expect("sh runs")
}

/// The address space `run_capped` allows: room for an ordinary render
/// (threads reserve stacks and allocator arenas), far below the bombs.
const CAP_MIB: u64 = 3072;

/// Exit 2, every needle in the message, no panic.
fn assert_refused(o: &std::process::Output, needles: &[&str]) {
    let msg = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    for n in needles {
        assert!(msg.contains(n), "message lacks {n:?}: {msg}");
    }
    assert!(!msg.contains("panicked"), "{msg}");
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn mkfifo(p: &Path) {
    let ok = std::process::Command::new("mkfifo")
        .arg(p)
        .status()
        .unwrap()
        .success();
    assert!(ok, "mkfifo {}", p.display());
}

#[test]
fn flags_out_of_range() {
    let dir = scratch("flags");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, GOOD).unwrap();
    let out = dir.join("out.png");
    std::fs::write(&out, b"precious").unwrap();
    for (flag, value) in [
        ("--exposure", "nan"),
        ("--exposure", "inf"),
        ("--exposure", "-inf"),
        ("--exposure", "1000"),
        ("--threads", "100000"),
        ("--threads", "0"),
    ] {
        let arg = format!("{flag}={value}");
        let o = run(&[s(&scene), "-o", s(&out), &arg, "--quiet"]);
        assert_refused(&o, &[flag]);
        assert_eq!(std::fs::read(&out).unwrap(), b"precious", "{flag} {value}");
    }
    assert_eq!(listing(&dir), ["out.png", "scene.toml"]);
}

#[test]
fn sample_indices_near_u32_max_finish() {
    let dir = scratch("samples-max");
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        GOOD.replace("width = 8\nheight = 8", "width = 2\nheight = 2"),
    )
    .unwrap();
    let out = dir.join("out.exr");
    for range in ["4294967290..4294967295", "4294967287..4294967295"] {
        let o = run_within(
            &[
                s(&scene),
                "-o",
                s(&out),
                "--samples",
                range,
                "--spp",
                "4294967295",
                "--quiet",
            ],
            30,
        )
        .unwrap_or_else(|| panic!("--samples {range} still running after 30 s"));
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let (film, meta) = limn::io::film_exr::read_film(&out).unwrap();
        let (a, b) = range.split_once("..").unwrap();
        assert_eq!(meta.samples, a.parse().unwrap()..b.parse().unwrap());
        let n = meta.samples.len() as u64;
        assert!(film.pixels.iter().all(|p| p.count == n));
    }
    // Past the render's spp, a range is refused, naming the flag.
    std::fs::write(&out, b"precious").unwrap();
    let o = run(&[
        s(&scene),
        "-o",
        s(&out),
        "--samples",
        "4..9",
        "--spp",
        "8",
        "--quiet",
    ]);
    assert_refused(&o, &["--samples 4..9", "8 spp"]);
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
}

/// A folder with GOOD textured by tex.png (and a glTF mesh whose buffer
/// is buf.png), for the tests of outputs.
fn textured_scene(name: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let png =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/images/cornell-box.png"))
            .unwrap();
    std::fs::write(dir.join("tex.png"), png).unwrap();
    let mut bytes: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    bytes.extend([0u32, 1, 2].iter().flat_map(|v| v.to_le_bytes()));
    std::fs::write(dir.join("buf.png"), bytes).unwrap();
    std::fs::write(dir.join("m.gltf"), gltf_with_buffer_uri("buf.png", 48)).unwrap();
    let scene = dir.join("scene.toml");
    let text = with_texture("tex.png")
        + "\n[[shapes]]\ntype = \"mesh\"\nfile = \"m.gltf\"\nmaterial = \"white\"\n";
    std::fs::write(&scene, text).unwrap();
    (dir, scene)
}

/// Every file of `dir` with its bytes, to show nothing changed.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    listing(dir)
        .into_iter()
        .map(|f| {
            let p = dir.join(&f);
            let bytes = if p.is_file() {
                std::fs::read(&p).unwrap()
            } else {
                vec![]
            };
            (f, bytes)
        })
        .collect()
}

#[test]
fn outputs_that_would_replace_inputs_are_refused() {
    let (dir, scene) = textured_scene("outputs-inputs");
    std::os::unix::fs::symlink(dir.join("tex.png"), dir.join("link.png")).unwrap();
    std::fs::hard_link(dir.join("tex.png"), dir.join("hard.png")).unwrap();
    let before = contents(&dir);
    let out = dir.join("out.exr");
    for (args, needles) in [
        (vec!["-o", s(&dir.join("tex.png"))], vec!["-o", "tex.png"]),
        (vec!["-o", s(&dir.join("link.png"))], vec!["-o", "tex.png"]),
        (vec!["-o", s(&dir.join("hard.png"))], vec!["-o", "tex.png"]),
        (vec!["-o", s(&dir.join("buf.png"))], vec!["-o", "buf.png"]),
        (
            vec!["-o", s(&out), "--stats", s(&scene)],
            vec!["--stats", "scene.toml"],
        ),
        (
            vec!["-o", s(&dir.join("tex.png")), "--checkpoint-every", "0.001"],
            vec!["-o", "tex.png"],
        ),
    ] {
        let mut a = vec![s(&scene), "--quiet"];
        a.extend(&args);
        let o = run(&a);
        assert_refused(&o, &needles);
        assert_eq!(contents(&dir), before, "{args:?}");
    }
    // The render itself is fine.
    let o = run(&[s(&scene), "-o", s(&out), "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn batch_outputs_that_collide_are_refused_up_front() {
    let dir = scratch("batch-collide");
    for sub in ["a", "b"] {
        std::fs::create_dir(dir.join(sub)).unwrap();
        std::fs::write(dir.join(sub).join("scene.toml"), GOOD).unwrap();
    }
    let out = dir.join("out");
    let (a, b) = (dir.join("a/scene.toml"), dir.join("b/scene.toml"));
    let o = run(&[s(&a), s(&b), "-o", &format!("{}/", s(&out)), "--quiet"]);
    assert_refused(&o, &["a/scene.toml", "b/scene.toml", "scene.exr"]);
    assert!(listing(&out).is_empty(), "{:?}", listing(&out));
}

#[test]
fn an_output_symlink_is_written_through() {
    let dir = scratch("output-symlink");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, GOOD).unwrap();
    std::fs::create_dir(dir.join("images")).unwrap();
    let target = dir.join("images/target.exr");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.join("link.exr");
    std::os::unix::fs::symlink("images/target.exr", &link).unwrap();
    let o = run(&[s(&scene), "-o", s(&link), "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(
        std::fs::read_link(&link).unwrap(),
        Path::new("images/target.exr")
    );
    let (w, h, _) = common::read_exr(&target);
    assert_eq!((w, h), (8, 8));
    assert_eq!(listing(&dir), ["images", "link.exr", "scene.toml"]);
    assert_eq!(listing(&dir.join("images")), ["target.exr"]);
}

#[test]
fn non_regular_and_unreachable_outputs_are_refused_before_rendering() {
    let dir = scratch("output-odd");
    // Far more samples than a test can wait for: a refusal must come first.
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, GOOD.replace("spp = 1", "spp = 100000000")).unwrap();
    mkfifo(&dir.join("fifo.exr"));
    std::os::unix::fs::symlink("/dev/null", dir.join("null.exr")).unwrap();
    let before = listing(&dir);
    let missing = dir.join("missing/out.exr");
    let ok_out = dir.join("out.exr");
    for (args, needles) in [
        (
            vec!["-o", s(&dir.join("fifo.exr"))],
            vec!["-o", "not a regular file"],
        ),
        (
            vec!["-o", s(&dir.join("null.exr"))],
            vec!["-o", "not a regular file"],
        ),
        (
            vec!["-o", s(&missing)],
            vec!["-o", "missing", "does not exist"],
        ),
        (
            vec!["-o", s(&missing), "--checkpoint-every", "1"],
            vec!["-o", "missing", "does not exist"],
        ),
        (
            vec!["-o", s(&ok_out), "--stats", s(&dir.join("missing/s.json"))],
            vec!["--stats", "missing", "does not exist"],
        ),
    ] {
        let mut a = vec![s(&scene), "--quiet"];
        a.extend(&args);
        let o = run_within(&a, 30).unwrap_or_else(|| panic!("{args:?}: still rendering at 30 s"));
        assert_refused(&o, &needles);
        assert_eq!(listing(&dir), before, "{args:?}");
    }
    assert!(std::fs::symlink_metadata(dir.join("fifo.exr"))
        .unwrap()
        .file_type()
        .is_fifo());
}

use std::os::unix::fs::FileTypeExt;

#[test]
fn fifos_are_never_opened() {
    let dir = scratch("fifo-inputs");
    mkfifo(&dir.join("f.obj"));
    mkfifo(&dir.join("f.png"));
    mkfifo(&dir.join("f.bin"));
    mkfifo(&dir.join("f.toml"));
    std::fs::write(dir.join("m.gltf"), gltf_with_buffer_uri("f.bin", 48)).unwrap();
    let scenes = [
        (
            "mesh.toml",
            with_shape("type = \"mesh\"\nfile = \"f.obj\""),
            "f.obj",
        ),
        ("texture.toml", with_texture("f.png"), "f.png"),
        (
            "buffer.toml",
            with_shape("type = \"mesh\"\nfile = \"m.gltf\""),
            "f.bin",
        ),
    ];
    for (name, text, _) in &scenes {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let out = dir.join("out.exr");
    let mut cases: Vec<(PathBuf, &str)> =
        scenes.iter().map(|(n, _, f)| (dir.join(n), *f)).collect();
    cases.push((dir.join("f.toml"), "f.toml"));
    for (scene, needle) in cases {
        let o = run_within(&[s(&scene), "-o", s(&out), "--quiet"], 20)
            .unwrap_or_else(|| panic!("{}: blocked on the FIFO", scene.display()));
        assert_refused(&o, &[needle, "not a regular file"]);
    }
}

#[test]
fn a_second_signal_ends_the_process_and_leaves_no_temporary_file() {
    let dir = scratch("two-signals");
    let scene = dir.join("scene.toml");
    // A render that runs far longer than the test, writing checkpoints
    // as often as it can, so signals land in and between writes.
    std::fs::write(
        &scene,
        GOOD.replace(
            "width = 8\nheight = 8\nspp = 1",
            "width = 256\nheight = 256\nspp = 1000000",
        ),
    )
    .unwrap();
    let out = dir.join("out.exr");
    for delay_ms in [300u64, 700, 1100] {
        let child = common::cli::render_bin()
            .args([
                s(&scene),
                "-o",
                s(&out),
                "--quiet",
                "--checkpoint-every",
                "0",
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        for _ in 0..2 {
            let _ = std::process::Command::new("kill")
                .args(["-INT", &child.id().to_string()])
                .status();
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let start = std::time::Instant::now();
        let o = child.wait_with_output().unwrap();
        assert!(
            start.elapsed().as_secs() < 20,
            "ran on after the second signal"
        );
        assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
        let left: Vec<String> = listing(&dir)
            .into_iter()
            .filter(|f| f.contains(".tmp-"))
            .collect();
        assert!(left.is_empty(), "left behind: {left:?}");
    }
}

#[test]
fn text_encodings() {
    let dir = scratch("encodings");
    let out = dir.join("out.exr");
    // A byte order mark, a Latin-1 comment, CRLF: all render.
    for (name, bytes) in [
        (
            "bom.obj",
            b"\xef\xbb\xbfv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
        ),
        (
            "latin1.obj",
            b"# caf\xe9 cr\xe8me\nv 0 0 0\nv 1 0 0 # \xff\nv 0 1 0\nf 1 2 3\n".to_vec(),
        ),
        (
            "crlf.obj",
            b"\xef\xbb\xbfv 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n".to_vec(),
        ),
    ] {
        std::fs::write(dir.join(name), bytes).unwrap();
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(
            &scene,
            with_shape(&format!("type = \"mesh\"\nfile = \"{name}\"")),
        )
        .unwrap();
        let o = run(&[s(&scene), "-o", s(&out), "--quiet"]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
    }
    // Outside a comment it matters: the line and column are named.
    check(
        "encodings",
        vec![mesh_file(
            "obj_latin1",
            "l.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0 # ok \xe9\nv 0 \xe9 0\nf 1 2 3\n".to_vec(),
            &["l.obj:4:5:", "UTF-8"],
        )],
    );
    // A scene must be UTF-8 throughout (TOML is); the error has the place.
    let scene = dir.join("latin1.toml");
    let mut b = GOOD.as_bytes().to_vec();
    let at = GOOD.find("[materials.white]").unwrap();
    b.splice(at..at, b"# caf\xe9\n".iter().copied());
    std::fs::write(&scene, b).unwrap();
    let o = run(&[s(&scene), "-o", s(&out), "--quiet"]);
    assert_refused(&o, &["latin1.toml:11:6:", "UTF-8"]);
}

/// A valid 8-bit grey PNG of `w` × `h` black pixels, small however large
/// it claims to be: its zlib stream is one fixed-Huffman block of a zero
/// literal and 258-byte copies of it.
fn black_png(w: u32, h: u32) -> Vec<u8> {
    struct Bits {
        out: Vec<u8>,
        acc: u64,
        n: u32,
    }
    impl Bits {
        /// `n` bits of `v`, least significant first (deflate's order).
        fn put(&mut self, v: u64, n: u32) {
            self.acc |= v << self.n;
            self.n += n;
            while self.n >= 8 {
                self.out.push(self.acc as u8);
                self.acc >>= 8;
                self.n -= 8;
            }
        }
        /// A Huffman code, most significant bit first.
        fn code(&mut self, c: u64, n: u32) {
            let rev = (0..n).fold(0, |r, i| r | ((c >> i) & 1) << (n - 1 - i));
            self.put(rev, n);
        }
    }
    let total = (w as u64 + 1) * h as u64; // a filter byte per row
    let mut b = Bits {
        out: vec![0x78, 0x01],
        acc: 0,
        n: 0,
    };
    b.put(1, 1); // final block
    b.put(1, 2); // fixed Huffman codes
    let mut left = total;
    while left > 0 {
        if left < 4 {
            b.code(0x30, 8); // literal 0
            left -= 1;
        } else {
            let n = (left - 1).min(258);
            if left == total || n < 3 {
                b.code(0x30, 8);
                left -= 1;
                continue;
            }
            // Length n (codes 257..285), then distance 1 (code 0).
            const BASE: [u64; 29] = [
                3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83,
                99, 115, 131, 163, 195, 227, 258,
            ];
            const EXTRA: [u32; 29] = [
                0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5,
                0,
            ];
            let k = BASE.iter().rposition(|&x| x <= n).unwrap();
            let sym = 257 + k as u64;
            if sym < 280 {
                b.code(sym - 256, 7);
            } else {
                b.code(0xc0 + sym - 280, 8);
            }
            b.put(n - BASE[k], EXTRA[k]);
            b.code(0, 5);
            left -= n;
        }
    }
    b.code(0, 7); // end of block
    if b.n > 0 {
        b.put(0, 8 - b.n);
    }
    let adler = ((total % 65521) << 16 | 1) as u32;
    b.out.extend(adler.to_be_bytes());
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(png_chunk(b"IHDR", &ihdr));
    png.extend(png_chunk(b"IDAT", &b.out));
    png.extend(png_chunk(b"IEND", &[]));
    png
}

fn png_chunk(t: &[u8], d: &[u8]) -> Vec<u8> {
    let mut td = t.to_vec();
    td.extend(d);
    let mut c = 0xffff_ffffu32;
    for &byte in &td {
        c ^= byte as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    let mut v = (d.len() as u32).to_be_bytes().to_vec();
    v.extend(&td);
    v.extend((!c).to_be_bytes());
    v
}

/// A glTF of `prims` primitives, each reading one sparse POSITION
/// accessor of `count` elements that has no buffer view (so only zeros
/// and one sparse value, from 16 bytes of data).
fn sparse_gltf(prims: usize, count: u32) -> String {
    let mut bytes = 0u32.to_le_bytes().to_vec();
    bytes.extend([0u32, 0, 0].iter().flat_map(|v| v.to_le_bytes()));
    let prim = r#"{"attributes":{"POSITION":0}}"#;
    let primitives = vec![prim; prims].join(",");
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{primitives}]}}],
"buffers":[{{"uri":"data:application/octet-stream;base64,{}","byteLength":16}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":4}},{{"buffer":0,"byteOffset":4,"byteLength":12}}],
"accessors":[{{"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[0,0,0],
"sparse":{{"count":1,"indices":{{"bufferView":0,"componentType":5125}},"values":{{"bufferView":1}}}}}}]}}"#,
        base64(&bytes)
    )
}

/// 2048 triangles: a 32 × 32 grid of quads.
fn grid_mesh() -> String {
    let n = 32;
    let mut pos = Vec::new();
    let mut idx = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            pos.push(format!(
                "[{},{},0]",
                i as f64 / n as f64,
                j as f64 / n as f64
            ));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            idx.push(format!("[{a},{b},{d}]"));
            idx.push(format!("[{a},{d},{c}]"));
        }
    }
    format!(
        "type = \"mesh\"\npositions = [{}]\nindices = [{}]",
        pos.join(","),
        idx.join(",")
    )
}

#[test]
fn memory_bombs_are_refused_before_allocating() {
    let dir = scratch("bombs");
    let out = dir.join("out.exr");
    std::fs::write(&out, b"precious").unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    // The cap leaves room for an ordinary render.
    let good = write("good.toml", GOOD);
    let o = run_capped(
        &[s(&good), "-o", s(&dir.join("good.exr")), "--quiet"],
        CAP_MIB,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::write(dir.join("big.png"), black_png(16384, 16384)).unwrap();
    std::fs::write(dir.join("sparse.gltf"), sparse_gltf(16, 16_777_215)).unwrap();
    let cases = [
        (
            write("png.toml", &with_texture("big.png")),
            vec!["png.toml:13:", "big.png", "16384 × 16384"],
        ),
        (
            write(
                "gltf.toml",
                &with_shape("type = \"mesh\"\nfile = \"sparse.gltf\""),
            ),
            vec!["gltf.toml:16:", "sparse.gltf", "without buffer views"],
        ),
        (
            write(
                "levels.toml",
                &with_shape(&(grid_mesh() + "\nsubdivision = { levels = 8 }")),
            ),
            vec![
                "levels.toml",
                "shapes[0].subdivision.levels",
                "134217728 triangles",
            ],
        ),
    ];
    for (scene, needles) in &cases {
        let o = run_capped(&[s(scene), "-o", s(&out), "--quiet"], CAP_MIB);
        assert_refused(&o, needles);
        assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    }
}

/// Time limits for inputs that once fell off a performance cliff: each
/// takes a second or two now, and minutes without the fix.
const CLIFF_SECONDS: u64 = 25;

#[test]
fn a_fan_of_triangles_builds_its_bvh_in_time() {
    // 2·10^5 triangles around one apex: every box overlaps every other.
    let n = 200_000;
    let mut obj = String::from("v 0 0 0\n");
    for i in 0..=n {
        let a = std::f64::consts::TAU * i as f64 / (n + 1) as f64;
        obj += &format!("v {} {} 0\n", a.cos(), a.sin());
    }
    for i in 0..n {
        obj += &format!("f 1 {} {}\n", i + 2, i + 3);
    }
    let dir = scratch("cliff-fan");
    std::fs::write(dir.join("fan.obj"), obj).unwrap();
    let scene = dir.join("fan.toml");
    std::fs::write(&scene, with_shape("type = \"mesh\"\nfile = \"fan.obj\"")).unwrap();
    let o = run_within(
        &[s(&scene), "-o", s(&dir.join("out.exr")), "--quiet"],
        CLIFF_SECONDS,
    )
    .unwrap_or_else(|| panic!("a fan of {n} triangles took over {CLIFF_SECONDS} s"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn many_materials_parse_in_time_and_long_names_are_clipped() {
    let dir = scratch("cliff-materials");
    let n = 100_000;
    let mut text = GOOD.replace("material = \"white\"", "material = \"absent\"");
    for i in 0..n {
        text += &format!("\n[materials.m{i}]\ntype = \"diffuse\"\n");
    }
    let scene = dir.join("many.toml");
    std::fs::write(&scene, text).unwrap();
    let o = run_within(
        &[s(&scene), "-o", s(&dir.join("out.exr")), "--quiet"],
        CLIFF_SECONDS,
    )
    .unwrap_or_else(|| panic!("{n} materials took over {CLIFF_SECONDS} s to parse"));
    assert_refused(&o, &["many.toml:18:", "absent", "\"m0\"", "more"]);
    assert!(o.stderr.len() < 1000, "{} bytes of message", o.stderr.len());
    // A 10 MiB key, name or number is quoted in part.
    let long = "k".repeat(10 << 20);
    for (name, text) in [
        (
            "key",
            GOOD.replace("spp = 1", &format!("spp = 1\n{long} = 2")),
        ),
        (
            "material",
            GOOD.replace("material = \"white\"", &format!("material = \"{long}\"")),
        ),
        (
            "number",
            GOOD.replace("radius = 1", &format!("radius = 1{}", "0".repeat(10 << 20))),
        ),
    ] {
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        let o = run(&[s(&scene), "-o", s(&dir.join("out.exr")), "--quiet"]);
        assert_refused(&o, &[&format!("{name}.toml:")]);
        assert!(
            o.stderr.len() < 1000,
            "{name}: {} bytes of message",
            o.stderr.len()
        );
    }
}

#[test]
fn crafted_pieces_are_refused_with_the_file_named() {
    use limn::io::film_exr::{read_film, write_film};
    let dir = scratch("pieces");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, GOOD).unwrap();
    let good = dir.join("good.exr");
    let o = run(&[
        s(&scene),
        "-o",
        s(&good),
        "--samples",
        "0..4",
        "--spp",
        "8",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let other = dir.join("other.exr");
    let o = run(&[
        s(&scene),
        "-o",
        s(&other),
        "--samples",
        "4..8",
        "--spp",
        "8",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (film, meta) = read_film(&good).unwrap();
    type Edit = fn(&mut limn::io::film_exr::FilmMeta);
    let edits: [(&str, Edit, &str); 5] = [
        (
            "wide.exr",
            |m| (m.width, m.height) = (65536, 65537),
            "limn:frame",
        ),
        (
            "huge.exr",
            |m| (m.width, m.height) = (20000, 20000),
            "limn:frame",
        ),
        (
            "widest.exr",
            |m| (m.width, m.height) = (u32::MAX, u32::MAX),
            "limn:frame",
        ),
        (
            "seconds.exr",
            |m| m.seconds = f64::NAN,
            "limn:render_seconds",
        ),
        ("samples.exr", |m| m.samples = 4..4, "limn:samples"),
    ];
    let merged = dir.join("merged.exr");
    std::fs::write(&merged, b"precious").unwrap();
    for (name, edit, needle) in edits {
        let mut m = meta.clone();
        edit(&mut m);
        let piece = dir.join(name);
        write_film(&piece, &film, &m, true, false).unwrap();
        for pieces in [vec![s(&piece)], vec![s(&other), s(&piece)]] {
            let mut args = vec!["merge"];
            args.extend(&pieces);
            args.extend(["-o", s(&merged)]);
            let o = run_capped(&args, CAP_MIB);
            assert_refused(&o, &[name, needle]);
            assert_eq!(std::fs::read(&merged).unwrap(), b"precious");
        }
    }
    // Nor may the merged image replace a piece.
    let o = run(&["merge", s(&good), s(&other), "-o", s(&good)]);
    assert_refused(&o, &["-o", "good.exr"]);
    assert_eq!(read_film(&good).unwrap().1, meta);
    // The untouched pieces merge.
    let o = run(&["merge", s(&good), s(&other), "-o", s(&merged)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn degenerate_cameras_render_as_at_unit_scale() {
    let dir = scratch("cameras");
    let render = |name: &str, text: String| {
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        let out = dir.join(format!("{name}.exr"));
        let o = run(&[s(&scene), "-o", s(&out), "--quiet"]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
        common::read_exr(&out).2
    };
    // The sphere ahead of an eye at the origin, looking down -z.
    let ahead = GOOD
        .replace("eye = [0, 0, 5]", "eye = [0, 0, 1e-200]")
        .replace("center = [0, 0, 0]", "center = [0, 0, -5]");
    let unit = render(
        "unit",
        ahead.replace("look_at = [0, 0, 0]", "look_at = [0, 0, -1]"),
    );
    assert!(
        unit.iter().any(|p| p[0] > 0.0),
        "the reference sees the sphere"
    );
    let near = render("near", ahead.clone());
    assert_eq!(near, unit, "look_at 1e-200 from the eye");
    let up = render(
        "up",
        ahead.replace("fov = 40", "fov = 40\nup = [0, 1e-200, 0]"),
    );
    assert_eq!(up, unit, "up = [0, 1e-200, 0]");
}

#[test]
fn shapes_the_render_frame_cannot_hold_are_refused() {
    let huge = |r: &str| {
        GOOD.to_string()
            + &format!(
                "\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, {r}]\nradius = {r}\nmaterial = \"white\"\n"
            )
    };
    check(
        "frame",
        vec![
            case("r3e38", huge("3e38"), &["r3e38.toml", "shapes[1].radius"]),
            case("r1e45", huge("1e45"), &["r1e45.toml", "shapes[1].radius"]),
            case(
                "r1e300",
                huge("1e300"),
                &["r1e300.toml", "shapes[1].radius"],
            ),
        ],
    );
}
