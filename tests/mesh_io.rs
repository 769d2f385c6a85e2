//! Mesh file loading: OBJ, glTF, PLY and Mitsuba serialized into `MeshData`.

mod common;
use glam::{DVec2, DVec3};
use limn::geometry::mesh::MeshData;
use limn::io::meshfile::load_mesh;
use limn::{Error, ErrorKind};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

// ------------------------------------------------------------ helpers ----

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn asset(name: &str) -> PathBuf {
    repo().join("scenes/meshes").join(name)
}

/// A fresh, unique file path in the system temp dir.
fn temp_path(name: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("limn-mesh-io-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write_temp(name: &str, contents: &[u8]) -> PathBuf {
    let path = temp_path(name);
    std::fs::write(&path, contents).unwrap();
    path
}

fn load_str(name: &str, contents: &str) -> Result<MeshData, Error> {
    load_mesh(&write_temp(name, contents.as_bytes()))
}

fn load_ok(name: &str, contents: &str) -> MeshData {
    match load_str(name, contents) {
        Ok(m) => m,
        Err(e) => panic!("expected {name} to load, got: {e}"),
    }
}

/// Expect an Input error at the given line (and column, if given); return
/// its message.
fn obj_err(contents: &str, line: usize, column: Option<usize>) -> String {
    let path = write_temp("bad.obj", contents.as_bytes());
    let e = load_mesh(&path).expect_err("expected an error");
    assert_eq!(e.kind, ErrorKind::Input, "{e}");
    assert_eq!(e.place.file.as_deref(), Some(path.as_path()), "{e}");
    assert_eq!(e.place.line, Some(line), "{e}");
    if let Some(c) = column {
        assert_eq!(e.place.column, Some(c), "{e}");
    }
    let shown = e.to_string();
    assert!(
        shown.starts_with(&format!("{}:{line}:", path.display())),
        "{shown}"
    );
    e.message
}

fn geometric_normal(m: &MeshData, t: usize) -> DVec3 {
    let [a, b, c] = m.triangles[t].map(|i| m.positions[i as usize]);
    (b - a).cross(c - a)
}

fn close(a: DVec3, b: DVec3, eps: f64) -> bool {
    (a - b).abs().max_element() <= eps
}

fn has_position(m: &MeshData, p: DVec3) -> bool {
    m.positions.iter().any(|&q| close(q, p, 1e-6))
}

fn assert_indices_valid(m: &MeshData) {
    for t in &m.triangles {
        assert!(t.iter().all(|&i| (i as usize) < m.positions.len()));
    }
    if !m.uv_triangles.is_empty() {
        assert_eq!(m.uv_triangles.len(), m.triangles.len());
        for t in m.uv_triangles.iter().flatten() {
            assert!(t.iter().all(|&i| (i as usize) < m.uvs.len()));
        }
    }
    if !m.normal_triangles.is_empty() {
        assert_eq!(m.normal_triangles.len(), m.triangles.len());
        for t in m.normal_triangles.iter().flatten() {
            assert!(t.iter().all(|&i| (i as usize) < m.normals.len()));
        }
    }
    // Positions are unique.
    let mut seen = std::collections::HashSet::new();
    for p in &m.positions {
        assert!(seen.insert([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]));
    }
}

fn uv_of(m: &MeshData, t: usize, k: usize) -> DVec2 {
    m.uvs[m.uv_triangles[t].expect("uvs")[k] as usize]
}

fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A one-mesh glTF document: `positions` (and optional u16 `indices`) in one
/// buffer, the mesh on node 0 whose JSON properties are `node_extra` (e.g.
/// `"scale": [-1, 1, 1]`). Returns (json, binary buffer); the buffer uri is
/// `uri` or, when `None`, an embedded base64 data URI.
fn small_gltf(
    positions: &[[f32; 3]],
    indices: Option<&[u16]>,
    mode: u32,
    node_extra: &str,
    uri: Option<&str>,
) -> (String, Vec<u8>) {
    gltf_with(positions, &[], indices, mode, node_extra, uri)
}

/// As [`small_gltf`], with further float attributes: (semantic, flat
/// values, component count).
fn gltf_with(
    positions: &[[f32; 3]],
    extra: &[(&str, &[f32], usize)],
    indices: Option<&[u16]>,
    mode: u32,
    node_extra: &str,
    uri: Option<&str>,
) -> (String, Vec<u8>) {
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut attributes = Vec::new();
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in positions {
        for k in 0..3 {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    }
    let flat: Vec<f32> = positions.iter().flatten().copied().collect();
    let mut all = vec![("POSITION", flat.as_slice(), 3)];
    all.extend_from_slice(extra);
    for (semantic, values, n) in all {
        let offset = bin.len();
        for v in values {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            values.len() * 4
        ));
        let ty = ["SCALAR", "VEC2", "VEC3", "VEC4"][n - 1];
        let bounds = if semantic == "POSITION" {
            format!(r#","min":{min:?},"max":{max:?}"#)
        } else {
            String::new()
        };
        accessors.push(format!(
            r#"{{"bufferView":{},"componentType":5126,"count":{},"type":"{ty}"{bounds}}}"#,
            views.len() - 1,
            values.len() / n
        ));
        attributes.push(format!(r#""{semantic}":{}"#, accessors.len() - 1));
    }
    let mut idx_part = String::new();
    if let Some(idx) = indices {
        let offset = bin.len();
        for i in idx {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            idx.len() * 2
        ));
        accessors.push(format!(
            r#"{{"bufferView":{},"componentType":5123,"count":{},"type":"SCALAR"}}"#,
            views.len() - 1,
            idx.len()
        ));
        idx_part = format!(r#","indices":{}"#, accessors.len() - 1);
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let uri = match uri {
        Some(u) => u.to_string(),
        None => format!("data:application/octet-stream;base64,{}", base64(&bin)),
    };
    let sep = if node_extra.is_empty() { "" } else { "," };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"mesh":0{sep}{node_extra}}}],
"meshes":[{{"name":"thing","primitives":[{{"attributes":{{{}}}{idx_part},"mode":{mode}}}]}}],
"accessors":[{}],
"bufferViews":[{}],
"buffers":[{{"byteLength":{},"uri":"{uri}"}}]}}"#,
        attributes.join(","),
        accessors.join(","),
        views.join(","),
        bin.len()
    );
    (json, bin)
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}

const QUAD: [[f32; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
];

// ------------------------------------------------- generated assets ----

#[test]
fn icosahedron_asset() {
    let m = load_mesh(&asset("icosahedron.obj")).unwrap();
    assert_eq!(m.positions.len(), 12);
    assert_eq!(m.triangles.len(), 20);
    assert_indices_valid(&m);
    assert!(m.normals.is_empty() && m.normal_triangles.is_empty());
    assert_eq!(m.uv_triangles.len(), 20);
    assert!(m.uv_triangles.iter().all(Option::is_some));
    for p in &m.positions {
        assert!((p.length() - 1.0).abs() < 1e-5, "{p}");
    }
    for t in 0..20 {
        let [a, b, c] = m.triangles[t].map(|i| m.positions[i as usize]);
        let centroid = (a + b + c) / 3.0;
        assert!(
            geometric_normal(&m, t).dot(centroid) > 0.0,
            "triangle {t} winds inward"
        );
        // Each edge has the icosahedron's edge length.
        for (x, y) in [(a, b), (b, c), (c, a)] {
            assert!(((x - y).length() - 1.051462).abs() < 1e-5);
        }
    }
    for uv in &m.uvs {
        assert!(
            uv.y > 0.0 && uv.y < 1.0 && uv.x >= 0.0 && uv.x <= 1.5,
            "{uv}"
        );
    }
}

#[test]
fn knot_asset() {
    let m = load_mesh(&asset("knot.obj")).unwrap();
    assert_eq!(m.positions.len(), 120 * 10);
    assert_eq!(m.triangles.len(), 2 * 120 * 10); // quads fan-triangulated
    assert_eq!(m.uvs.len(), 121 * 11);
    assert_eq!(m.normals.len(), 120 * 10);
    assert_indices_valid(&m);
    assert!(m.uv_triangles.iter().all(Option::is_some));
    for t in 0..m.triangles.len() {
        let g = geometric_normal(&m, t).normalize();
        let n = m.normal_triangles[t].unwrap();
        for &k in &n {
            assert!(
                m.normals[k as usize].normalize().dot(g) > 0.8,
                "triangle {t}"
            );
        }
    }
}

#[test]
fn pillars_asset() {
    let m = load_mesh(&asset("pillars.gltf")).unwrap();
    assert_indices_valid(&m);
    // Three boxes (slab, two instances of the pillar), 24 glTF vertices each,
    // welded to 8 positions each.
    assert_eq!(m.triangles.len(), 36);
    assert_eq!(m.uvs.len(), 72);
    assert_eq!(m.normals.len(), 72);
    assert_eq!(m.positions.len(), 24);
    assert!(m.positions.len() < m.uvs.len());

    // Slab: scale [3, 0.1, 2], translate [0, 0.05, 0].
    assert!(has_position(&m, DVec3::new(1.5, 0.1, -1.0)));
    assert!(has_position(&m, DVec3::new(-1.5, 0.0, 1.0)));
    // Left pillar: parent translate [0, 0.1, -0.5], own translate [-1, 0, 0].
    assert!(has_position(&m, DVec3::new(-1.2, 2.1, -0.2)));
    assert!(has_position(&m, DVec3::new(-0.8, 0.1, -0.8)));
    // Right pillar: rotated 90° about +y: local (0.2, 2, 0.3) -> (0.3, 2, -0.2),
    // then + [1, 0, 0] + [0, 0.1, -0.5].
    assert!(has_position(&m, DVec3::new(1.3, 2.1, -0.7)));
    assert!(has_position(&m, DVec3::new(0.7, 0.1, -0.3)));
    // ... and not where it would be unrotated.
    assert!(!has_position(&m, DVec3::new(1.2, 2.1, -0.2)));

    for t in 0..m.triangles.len() {
        // File normals, carried by the inverse transpose, agree with the
        // (counter-clockwise) geometric normal.
        let g = geometric_normal(&m, t).normalize();
        let n = m.normal_triangles[t].unwrap();
        for &k in &n {
            let fnrm = m.normals[k as usize].normalize();
            assert!(fnrm.dot(g) > 0.999, "triangle {t}: {fnrm} vs {g}");
        }
        // Pillar side faces: glTF v = 0 at the top edge becomes v = 1.
        let ys: Vec<f64> = m.triangles[t]
            .iter()
            .map(|&i| m.positions[i as usize].y)
            .collect();
        let is_pillar = ys.iter().any(|&y| (y - 2.1).abs() < 1e-6);
        let is_side = ys.iter().any(|&y| (y - 0.1).abs() < 1e-6) && is_pillar;
        if is_side {
            for (k, &y) in ys.iter().enumerate() {
                let want = if (y - 2.1).abs() < 1e-6 { 1.0 } else { 0.0 };
                assert_eq!(uv_of(&m, t, k).y, want, "triangle {t} corner {k}");
            }
        }
    }
}

// ---------------------------------------------------------------- OBJ ----

#[test]
fn obj_negative_indices() {
    let m = load_ok(
        "neg.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         f -4/-4 -3/-3 -2/-2\nf -4/-4 -2/-2 -1/-1\n\
         v 5 5 5\nf -5 -4 -1\n",
    );
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 1, 4]]);
    assert_eq!(m.positions[4], DVec3::new(5.0, 5.0, 5.0));
    assert_eq!(uv_of(&m, 1, 2), DVec2::new(0.0, 1.0));
    assert_eq!(uv_of(&m, 0, 1), DVec2::new(1.0, 0.0));
    assert!(m.uv_triangles[2].is_none());
}

#[test]
fn obj_polygons_fan_triangulated() {
    let m = load_ok(
        "quad.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n\
         f 1/1/1 2/2/1 3/3/1 4/4/1\n\
         f 1 2 3 4 5\n",
    );
    assert_eq!(
        m.triangles,
        vec![[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3], [0, 3, 4]]
    );
    // The quad's uvs follow the same fan.
    assert_eq!(uv_of(&m, 0, 2), DVec2::new(1.0, 1.0));
    assert_eq!(uv_of(&m, 1, 1), DVec2::new(1.0, 1.0));
    assert_eq!(uv_of(&m, 1, 2), DVec2::new(0.0, 1.0));
    assert_eq!(
        m.uv_triangles[2..].to_vec(),
        vec![None, None, None],
        "the pentagon has no uvs"
    );
    assert_eq!(m.normals, vec![DVec3::Z]);
    assert_eq!(m.normal_triangles[0], Some([0, 0, 0]));
    assert!(m.normal_triangles[4].is_none());
}

#[test]
fn obj_ignored_statements_and_models_concatenated() {
    let m = load_ok(
        "groups.obj",
        "# comment\nmtllib missing-materials.mtl\no first\ng part\ns 1\nusemtl red\n\
         v 0 0 0\nv 1 0 0\nv 0 1 0 # trailing comment\nf 1 2 3\n\
         o second\nusemtl\nv 0 0 1 1\nv 2 0 0 2\nl 1 2 3\np 1\nf 1 4 5\n\
         vp 0.5\n\n   \n",
    );
    // `l` and `p` add nothing; the second object's corner 1 is shared.
    // `v 2 0 0 2` is divided by its weight: (1, 0, 0), welded with vertex 2.
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.triangles.len(), 2);
    assert_eq!(m.triangles[0], [0, 1, 2]);
    assert_eq!(m.triangles[1][0], 0);
    assert_eq!(m.triangles[1][2], 1);
    assert_eq!(m.positions[m.triangles[1][1] as usize], DVec3::Z);
    assert!(m.uvs.is_empty() && m.uv_triangles.is_empty());
    assert!(m.normals.is_empty() && m.normal_triangles.is_empty());
}

#[test]
fn obj_duplicate_positions_are_welded() {
    let m = load_ok(
        "dup.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 0 0\nv 1 1 0\nv -0 0 0\nvt 0 0\nvt 1 1\n\
         f 1/1 2/1 3/1\nf 4/2 5/2 6/2\n",
    );
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.triangles, vec![[0, 1, 2], [1, 3, 0]]);
    // uvs stay face-varying.
    assert_eq!(uv_of(&m, 1, 0), DVec2::new(1.0, 1.0));
    assert_eq!(uv_of(&m, 0, 0), DVec2::new(0.0, 0.0));
}

#[test]
fn obj_index_out_of_range() {
    let msg = obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n", 5, Some(7));
    assert!(msg.contains("out of range"), "{msg}");
    // A vertex declared after the face does not count.
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\nv 1 1 1\n", 4, Some(7));
    // Negative beyond the start.
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", 4, Some(9));
    // Index zero.
    let msg = obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4, Some(3));
    assert!(msg.contains("index 0"), "{msg}");
    // Texture coordinate and normal indices, also when none are declared.
    obj_err(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n",
        5,
        Some(7),
    );
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n", 4, Some(3));
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\n", 4, Some(3));
    obj_err(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n",
        4,
        Some(7),
    );
}

#[test]
fn obj_malformed_statements() {
    let msg = obj_err("v 0 0 0\nv 1 0\n", 2, Some(1));
    assert!(msg.contains("`v`"), "{msg}");
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 x 3\n", 4, Some(5));
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, Some(1));
    obj_err("vt a b\n", 1, Some(4));
    obj_err("vn 0 0\n", 1, Some(1));
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n", 5, Some(7));
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/ 2/ 3/\n", 4, Some(3));
    obj_err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n", 4, Some(3));
    let msg = obj_err("v 0 0 0\nfoo 1 2\n", 2, Some(1));
    assert!(msg.contains("foo"), "{msg}");
    let msg = obj_err("v 0 0 0\n  v 1 nan 0\n", 2, Some(7));
    assert!(msg.contains("finite"), "{msg}");
    obj_err("v 1e999 0 0\n", 1, Some(3));
    obj_err("v 0 0 0\nvn inf 0 0\n", 2, Some(4));
    obj_err("v 1 0 0 0\n", 1, Some(9)); // zero weight
    obj_err("v 0 0 0\r\nv 0 0\r\n", 2, Some(1)); // CRLF line ends
                                                 // Not UTF-8 outside a comment (comments may hold any bytes).
    let path = write_temp("latin1.obj", b"v 0 0 0\n# caf\xe9\nv 1 \xe9 0\n");
    let e = load_mesh(&path).unwrap_err();
    assert_eq!((e.place.line, e.place.column), (Some(3), Some(5)), "{e}");
}

#[test]
fn obj_without_faces_is_an_error() {
    let path = write_temp("nofaces.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n");
    let e = load_mesh(&path).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Input);
    assert_eq!(e.place.file.as_deref(), Some(path.as_path()));
    assert!(e.message.contains("no faces"), "{e}");
}

#[test]
fn missing_file_and_unknown_extension() {
    for name in ["absent.obj", "absent.gltf", "absent.glb", "absent.ply"] {
        let path = temp_path(name);
        let e = load_mesh(&path).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Input);
        assert_eq!(e.place.file.as_deref(), Some(path.as_path()));
        assert!(e.message.contains("cannot read"), "{e}");
    }
    let path = write_temp("mesh.stl", b"solid\n");
    let e = load_mesh(&path).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Input);
    assert_eq!(e.place.file.as_deref(), Some(path.as_path()));
    assert!(e.message.contains(".obj"), "{e}");
    // A PLY without a header is refused as one.
    let path = write_temp("mesh.ply", b"ply\n");
    let e = load_mesh(&path).unwrap_err();
    assert_eq!(e.place.file.as_deref(), Some(path.as_path()));
    assert!(e.message.contains("end_header"), "{e}");
    // Extensions are matched case-insensitively.
    let m = load_mesh(&write_temp(
        "UPPER.OBJ",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    ))
    .unwrap();
    assert_eq!(m.triangles.len(), 1);
}

// --------------------------------------------------------------- glTF ----

#[test]
fn gltf_non_indexed_and_mirrored() {
    let tri = [QUAD[0], QUAD[1], QUAD[2], QUAD[0], QUAD[2], QUAD[3]];
    let (json, _) = small_gltf(&tri, None, 4, "", None);
    let m = load_ok("plain.gltf", &json);
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert!(geometric_normal(&m, 0).z > 0.0);
    assert!(m.uvs.is_empty() && m.uv_triangles.is_empty());

    // A mirroring node flips the winding so the front stays the front.
    let (json, _) = small_gltf(&tri, None, 4, r#""scale": [-1, 1, 1]"#, None);
    let m = load_ok("mirror.gltf", &json);
    assert_eq!(m.triangles, vec![[0, 2, 1], [0, 3, 2]]);
    assert_eq!(m.positions[1], DVec3::new(-1.0, 0.0, 0.0));
    assert!(geometric_normal(&m, 0).z > 0.0);
}

#[test]
fn gltf_normals_uvs_and_non_uniform_scale() {
    // A triangle in the plane x + y = 1 with its normal (1, 1, 0), scaled
    // by 2 in x: the normal must follow the inverse transpose, (1/2, 1, 0).
    let tri = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]];
    let normals = [1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0];
    let uvs = [0.25, 0.125, 1.0, 0.0, 0.0, 1.0];
    let (json, _) = gltf_with(
        &tri,
        &[("NORMAL", &normals, 3), ("TEXCOORD_0", &uvs, 2)],
        Some(&[0, 1, 2]),
        4,
        r#""scale": [2, 1, 1]"#,
        None,
    );
    let m = load_ok("scaled.gltf", &json);
    assert_eq!(m.positions[0], DVec3::new(2.0, 0.0, 0.0));
    let n = m.normals[m.normal_triangles[0].unwrap()[0] as usize];
    assert!(
        close(n.normalize(), DVec3::new(0.5, 1.0, 0.0).normalize(), 1e-12),
        "{n}"
    );
    assert!(n.normalize().dot(geometric_normal(&m, 0).normalize()) > 0.999);
    // glTF's v runs down from the top of the image; ours up from the bottom.
    assert_eq!(uv_of(&m, 0, 0), DVec2::new(0.25, 0.875));
    assert_eq!(uv_of(&m, 0, 1), DVec2::new(1.0, 1.0));
    assert_eq!(uv_of(&m, 0, 2), DVec2::new(0.0, 0.0));
}

#[test]
fn gltf_matrix_transform_external_buffer_and_glb() {
    let idx = [0u16, 1, 2, 0, 2, 3];
    // Column-major: translate by (10, 20, 30), scale x by 2.
    let matrix = r#""matrix": [2,0,0,0, 0,1,0,0, 0,0,1,0, 10,20,30,1]"#;
    let (json, bin) = small_gltf(&QUAD, Some(&idx), 4, matrix, Some("quad%20data.bin"));
    let path = write_temp("ext.gltf", json.as_bytes());
    std::fs::write(path.with_file_name("quad data.bin"), &bin).unwrap();
    let m = load_mesh(&path).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.positions[2], DVec3::new(12.0, 21.0, 30.0));

    // The same as a .glb with the buffer in its BIN chunk.
    let (json, bin) = small_gltf(&QUAD, Some(&idx), 4, matrix, None);
    let json = json.replace(
        &format!(
            r#","uri":"data:application/octet-stream;base64,{}""#,
            base64(&bin)
        ),
        "",
    );
    let m2 = load_mesh(&write_temp("quad.glb", &glb(&json, &bin))).unwrap();
    assert_eq!(m2, m);
}

#[test]
fn gltf_non_triangle_mode_is_an_error() {
    for mode in [0, 1, 5, 6] {
        let (json, _) = small_gltf(&QUAD[..3], None, mode, "", None);
        let path = write_temp("lines.gltf", json.as_bytes());
        let e = load_mesh(&path).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Input);
        assert_eq!(e.place.file.as_deref(), Some(path.as_path()));
        assert!(
            e.message.contains("mesh 0 (\"thing\"), primitive 0") && e.message.contains("mode"),
            "{e}"
        );
    }
}

#[test]
fn gltf_bad_files_are_errors() {
    let expect_err = |name: &str, contents: &[u8], needle: &str| {
        let path = write_temp(name, contents);
        let e = load_mesh(&path).expect_err(needle);
        assert_eq!(e.kind, ErrorKind::Input);
        assert_eq!(e.place.file.as_deref(), Some(path.as_path()));
        assert!(e.message.contains(needle), "{e} (wanted {needle:?})");
        e
    };
    // Index out of range.
    let (json, _) = small_gltf(&QUAD, Some(&[0, 1, 4]), 4, "", None);
    expect_err("idx.gltf", json.as_bytes(), "out of range");
    // Index count not a multiple of 3.
    let (json, _) = small_gltf(&QUAD, Some(&[0, 1, 2, 3]), 4, "", None);
    expect_err("idx4.gltf", json.as_bytes(), "multiple of 3");
    // NaN coordinate.
    let (json, _) = small_gltf(&[[0.0, f32::NAN, 0.0], QUAD[1], QUAD[2]], None, 4, "", None);
    let json = json.replace("NaN", "0"); // min/max must be valid JSON
    expect_err("nan.gltf", json.as_bytes(), "non-finite");
    // Accessor past the end of its view.
    let (json, _) = small_gltf(&QUAD[..3], None, 4, "", None);
    let json = json.replacen(r#""count":3"#, r#""count":4"#, 1);
    expect_err("short.gltf", json.as_bytes(), "past the end");
    // Syntax error: line and column of the JSON.
    let e = expect_err(
        "syntax.gltf",
        b"{\n  \"asset\": {\"version\": \"2.0\"},\n  oops\n}",
        "JSON",
    );
    assert_eq!(e.place.line, Some(3), "{e}");
    // Valid JSON, invalid glTF.
    expect_err(
        "noasset.gltf",
        b"{\"scenes\": [{\"nodes\": [3]}]}",
        "invalid glTF",
    );
    // No scene, or a scene without triangles.
    expect_err(
        "noscene.gltf",
        br#"{"asset":{"version":"2.0"}}"#,
        "no scene",
    );
    expect_err(
        "empty.gltf",
        br#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{}]}"#,
        "no triangles",
    );
    // Node cycle.
    expect_err(
        "cycle.gltf",
        br#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"children":[1]},{"children":[0]}]}"#,
        "twice",
    );
    // Singular transform.
    let (json, _) = small_gltf(&QUAD[..3], None, 4, r#""scale": [1, 0, 1]"#, None);
    expect_err("flat.gltf", json.as_bytes(), "singular");
    // Missing external buffer; buffer shorter than declared.
    let (json, _) = small_gltf(&QUAD[..3], None, 4, "", Some("nowhere.bin"));
    expect_err("nobin.gltf", json.as_bytes(), "cannot read");
    let (json, bin) = small_gltf(&QUAD[..3], None, 4, "", None);
    let json = json.replace(
        &format!(r#""byteLength":{},"uri""#, bin.len()),
        &format!(r#""byteLength":{},"uri""#, bin.len() + 4),
    );
    expect_err("long.gltf", json.as_bytes(), "declares");
    // Bad percent escape in a relative URI.
    let (json, _) = small_gltf(&QUAD[..3], None, 4, "", Some("%FF.bin"));
    expect_err("pct.gltf", json.as_bytes(), "not valid");
    // A GLB header whose length is too small.
    let mut g = b"glTF".to_vec();
    g.extend_from_slice(&2u32.to_le_bytes());
    g.extend_from_slice(&4u32.to_le_bytes());
    expect_err("tiny.glb", &g, "GLB");
}

/// No truncation or byte corruption of a valid file makes the readers panic.
#[test]
fn corrupted_files_never_panic() {
    let gltf = std::fs::read(asset("pillars.gltf")).unwrap();
    let obj = std::fs::read(asset("icosahedron.obj")).unwrap();
    let (json, bin) = small_gltf(&QUAD, Some(&[0, 1, 2, 0, 2, 3]), 4, "", None);
    let json = json.replace(
        &format!(
            r#","uri":"data:application/octet-stream;base64,{}""#,
            base64(&bin)
        ),
        "",
    );
    let glb_bytes = glb(&json, &bin);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rand = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    for (name, data) in [("c.gltf", &gltf), ("c.obj", &obj), ("c.glb", &glb_bytes)] {
        let path = temp_path(name);
        for cut in (0..data.len()).step_by((data.len() / 97).max(1)) {
            std::fs::write(&path, &data[..cut]).unwrap();
            let _ = load_mesh(&path);
        }
        for _ in 0..150 {
            let mut d = data.clone();
            for _ in 0..1 + rand() % 4 {
                let at = (rand() as usize) % d.len();
                d[at] = if rand() % 2 == 0 {
                    rand() as u8
                } else {
                    b"0123456789-/ .e\n"[(rand() % 16) as usize]
                };
            }
            std::fs::write(&path, &d).unwrap();
            let _ = load_mesh(&path);
        }
    }
}

// --------------------------------------------------- shared test models --

fn shared_mesh(name: &str) -> Option<PathBuf> {
    common::shared_meshes().map(|d| d.join(name))
}

#[test]
fn shared_spot_control_mesh() {
    let Some(path) = shared_mesh("spot_control_mesh.obj") else {
        return;
    };
    let m = load_mesh(&path).unwrap();
    assert_indices_valid(&m);
    assert_eq!(m.triangles.len(), 372);
    assert_eq!(m.positions.len(), 188);
    assert_eq!(m.uvs.len(), 267);
    assert!(m.uv_triangles.iter().all(Option::is_some));
    assert!(m.normals.is_empty());
}

#[test]
fn shared_stanford_bunny() {
    let Some(path) = shared_mesh("stanford-bunny.obj") else {
        return;
    };
    let m = load_mesh(&path).unwrap();
    assert_indices_valid(&m);
    assert_eq!(m.triangles.len(), 69451);
    // 35947 `v` lines, of which 34834 are used by faces (the rest are dropped).
    assert_eq!(m.positions.len(), 34834);
    assert!(m.uvs.is_empty() && m.normals.is_empty());
}

#[test]
fn shared_suzanne() {
    let Some(path) = shared_mesh("suzanne.obj") else {
        return;
    };
    let m = load_mesh(&path).unwrap();
    assert_indices_valid(&m);
    assert_eq!(m.triangles.len(), 968);
    // 507 `v` lines, two of which repeat a position: welded.
    assert_eq!(m.positions.len(), 505);
    assert_eq!(m.normals.len(), 507);
    assert!(m.normal_triangles.iter().all(Option::is_some));
    assert!(m.uvs.is_empty());
}

/// One version 3 serialized mesh: header, zlib stream of flags, counts,
/// positions (f32 or f64), optional normals and uvs, faces.
fn serialized_mesh(
    positions: &[[f64; 3]],
    normals: Option<&[[f64; 3]]>,
    uvs: Option<&[[f64; 2]]>,
    faces: &[[u32; 3]],
    double: bool,
) -> Vec<u8> {
    let mut flags = 0u32;
    if normals.is_some() {
        flags |= 1;
    }
    if uvs.is_some() {
        flags |= 2;
    }
    if double {
        flags |= 0x2000;
    }
    let mut raw = Vec::new();
    raw.extend(flags.to_le_bytes());
    raw.extend((positions.len() as u64).to_le_bytes());
    raw.extend((faces.len() as u64).to_le_bytes());
    let put = |x: f64, raw: &mut Vec<u8>| {
        if double {
            raw.extend(x.to_le_bytes())
        } else {
            raw.extend((x as f32).to_le_bytes())
        }
    };
    for p in positions {
        p.iter().for_each(|&x| put(x, &mut raw));
    }
    for n in normals.unwrap_or(&[]) {
        n.iter().for_each(|&x| put(x, &mut raw));
    }
    for t in uvs.unwrap_or(&[]) {
        t.iter().for_each(|&x| put(x, &mut raw));
    }
    for f in faces {
        f.iter().for_each(|i| raw.extend(i.to_le_bytes()));
    }
    let mut out = vec![0x1c, 0x04, 0x03, 0x00];
    out.extend(miniz_oxide::deflate::compress_to_vec_zlib(&raw, 6));
    out
}

/// Meshes one after the other and the table of their offsets.
fn serialized_file(meshes: &[Vec<u8>]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    for m in meshes {
        offsets.push(out.len() as u32);
        out.extend(m);
    }
    for o in &offsets {
        out.extend(o.to_le_bytes());
    }
    out.extend((meshes.len() as u32).to_le_bytes());
    out
}

#[test]
fn serialized_meshes_are_read_by_index() {
    use limn::scene::mitsuba::serialized::load_serialized;
    let quad = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let a = serialized_mesh(
        &quad,
        Some(&[[0.0, 0.0, 1.0]; 4]),
        Some(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
        &[[0, 1, 2], [0, 2, 3]],
        false,
    );
    let b = serialized_mesh(
        &[[0.0, 0.0, 2.0], [0.5, 0.0, 2.0], [0.0, 0.25, 2.0]],
        None,
        None,
        &[[0, 1, 2]],
        true,
    );
    let file = serialized_file(&[a.clone(), b]);
    let path = write_temp("two.serialized", &file);
    let m0 = load_serialized(&path, &file, 0, 1000).unwrap();
    assert_eq!(m0.triangles.len(), 2);
    assert_eq!(m0.positions.len(), 4);
    assert!(has_position(&m0, DVec3::new(1.0, 1.0, 0.0)));
    assert_eq!(m0.normals.len(), 4);
    assert_eq!(uv_of(&m0, 1, 1), DVec2::new(1.0, 1.0));
    assert_indices_valid(&m0);
    let m1 = load_serialized(&path, &file, 1, 1000).unwrap();
    assert_eq!(m1.triangles.len(), 1);
    assert!(has_position(&m1, DVec3::new(0.0, 0.25, 2.0)));
    assert!(m1.normals.is_empty() && m1.uvs.is_empty());

    // Out of range, over the triangle budget, a face past the vertices,
    // a truncated stream, a bad magic number: errors, no panic.
    let err = |data: &[u8], index: u32, max: u64| {
        load_serialized(&path, data, index, max)
            .unwrap_err()
            .to_string()
    };
    assert!(err(&file, 2, 1000).contains("out of range"));
    assert!(err(&file, 0, 1).contains("more than the scene may hold"));
    let bad_face = serialized_file(&[serialized_mesh(&quad, None, None, &[[0, 1, 9]], false)]);
    assert!(err(&bad_face, 0, 1000).contains("refers to vertex 9"));
    let mut short = a.clone();
    short.truncate(a.len() - 8);
    let short = serialized_file(&[short]);
    let e = err(&short, 0, 1000);
    assert!(e.contains("ends") || e.contains("corrupt"), "{e}");
    let mut magic = file.clone();
    magic[0] = 0;
    assert!(err(&magic, 0, 1000).contains("0x041C"));
    // Counts that the compressed bytes cannot hold are refused before
    // anything that large is made.
    let mut raw = Vec::new();
    raw.extend(0u32.to_le_bytes());
    raw.extend((3u64 << 30).to_le_bytes());
    raw.extend((1u64 << 30).to_le_bytes());
    let mut liar = vec![0x1c, 0x04, 0x03, 0x00];
    liar.extend(miniz_oxide::deflate::compress_to_vec_zlib(&raw, 6));
    let liar = serialized_file(&[liar]);
    let e = err(&liar, 0, u64::MAX);
    assert!(e.contains("compressed bytes can hold"), "{e}");
}

#[test]
fn the_matpreview_serialized_meshes_load() {
    let Some(dir) = common::shared_mitsuba_scenes() else {
        return;
    };
    let dir = dir.join("mi-matpreview/scenes/matpreview");
    let path = dir.join("matpreview.serialized");
    let data = std::fs::read(&path).unwrap();
    for i in 0..3 {
        let m = limn::scene::mitsuba::serialized::load_serialized(&path, &data, i, 10_000_000)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(m.triangles.len() > 100, "mesh {i}: {}", m.triangles.len());
        assert_indices_valid(&m);
    }
}
