//! glTF and GLB files → [`MeshData`]: every mesh of the default scene
//! (else the first scene), with the node hierarchy's transforms.
//!
//! No input can make this reader panic: the few inputs on which the `gltf`
//! crate (1.4) panics are checked first (a GLB length field below 12, a
//! POSITION accessor index out of range during its validation, a relative
//! URI whose percent escapes are not UTF-8), and accessors are read by
//! bounds-checked code here rather than by the crate's readers, which
//! assert or slice without checks on some malformed files.

use crate::error::{Error, Result};
use crate::files::read_regular_file;
use crate::geometry::mesh::MeshData;
use crate::io::meshfile::{drop_absent_attributes, read_file, weld_positions};
use glam::{DMat3, DMat4, DQuat, DVec2, DVec3};
use std::path::{Path, PathBuf};

fn gltf_error(path: &Path, message: impl Into<String>) -> Error {
    Error::input(message).in_file(path)
}

fn describe_mesh(mesh: &gltf::Mesh) -> String {
    match mesh.name() {
        Some(name) => format!("mesh {} (\"{name}\")", mesh.index()),
        None => format!("mesh {}", mesh.index()),
    }
}

/// Percent-decode a relative URI (the `gltf` crate's own decoding panics on
/// an escape that is not UTF-8).
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok();
            if let Some(v) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8(out).ok()
}

/// The files a glTF file's buffers are read from (relative URIs), for
/// checking that an output does not replace one. None for OBJ, and for a
/// file that cannot be read (loading it reports why).
pub fn buffer_files(path: &Path) -> Vec<PathBuf> {
    let Ok(bytes) = read_regular_file(path) else {
        return Vec::new();
    };
    let Ok(gltf) = gltf::Gltf::from_slice_without_validation(&bytes) else {
        return Vec::new();
    };
    let base = path.parent().unwrap_or(Path::new("."));
    gltf.document
        .as_json()
        .buffers
        .iter()
        .filter_map(|b| b.uri.as_deref())
        .filter(|uri| !uri.contains(':'))
        .filter_map(percent_decode)
        .map(|rel| base.join(rel))
        .collect()
}

fn load_buffers(
    path: &Path,
    document: &gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>> {
    let base = path.parent().unwrap_or(Path::new("."));
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let what = format!("buffer {}", buffer.index());
        let data = match buffer.source() {
            gltf::buffer::Source::Uri(uri) if !uri.contains(':') => {
                let rel = percent_decode(uri).ok_or_else(|| {
                    gltf_error(path, format!("{what}: the URI `{uri}` is not valid"))
                })?;
                let file = base.join(rel);
                read_regular_file(&file).map_err(|e| {
                    gltf_error(
                        path,
                        format!("{what}: cannot read `{}`: {e}", file.display()),
                    )
                })?
            }
            // Absolute URIs (file:, http:, ...) are not read: only data:
            // URIs, the GLB's own chunk and paths relative to the file.
            gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => {
                return Err(gltf_error(
                    path,
                    format!(
                        "{what}: the URI `{}` is not supported (only relative paths and data: URIs)",
                        uri.chars().take(80).collect::<String>()
                    ),
                ));
            }
            source => {
                gltf::buffer::Data::from_source_and_blob(source, Some(base), &mut blob)
                    .map_err(|e| gltf_error(path, format!("{what}: {e}")))?
                    .0
            }
        };
        if data.len() < buffer.length() {
            return Err(gltf_error(
                path,
                format!(
                    "{what} declares {} bytes but holds {}",
                    buffer.length(),
                    data.len()
                ),
            ));
        }
        buffers.push(data);
    }
    Ok(buffers)
}

fn component_size(t: gltf::accessor::DataType) -> usize {
    use gltf::accessor::DataType::*;
    match t {
        I8 | U8 => 1,
        I16 | U16 => 2,
        U32 | F32 => 4,
    }
}

fn read_component(b: &[u8], t: gltf::accessor::DataType, normalized: bool) -> f64 {
    use gltf::accessor::DataType::*;
    match t {
        I8 => {
            let v = b[0] as i8 as f64;
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
        U8 => {
            let v = b[0] as f64;
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        I16 => {
            let v = i16::from_le_bytes([b[0], b[1]]) as f64;
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        U16 => {
            let v = u16::from_le_bytes([b[0], b[1]]) as f64;
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        U32 => {
            let v = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64;
            if normalized {
                v / 4294967295.0
            } else {
                v
            }
        }
        F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    }
}

/// Read `count` elements of `n` components each from a buffer view,
/// bounds-checked.
#[allow(clippy::too_many_arguments)]
fn read_view(
    view: &gltf::buffer::View,
    offset: usize,
    count: usize,
    stride: Option<usize>,
    n: usize,
    t: gltf::accessor::DataType,
    normalized: bool,
    buffers: &[Vec<u8>],
) -> std::result::Result<Vec<f64>, String> {
    let csize = component_size(t);
    let esize = csize * n;
    let stride = stride.unwrap_or(esize);
    if stride < esize {
        return Err(format!(
            "buffer view {} has a stride of {stride} bytes, less than the {esize} bytes of an element",
            view.index()
        ));
    }
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer view {} names a missing buffer", view.index()))?;
    let data = view
        .offset()
        .checked_add(view.length())
        .and_then(|end| buffer.get(view.offset()..end))
        .ok_or_else(|| {
            format!(
                "buffer view {} runs past the end of buffer {}",
                view.index(),
                view.buffer().index()
            )
        })?;
    if count == 0 {
        return Ok(Vec::new());
    }
    let end = (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(offset))
        .and_then(|x| x.checked_add(esize));
    if end.is_none_or(|e| e > data.len()) {
        return Err(format!(
            "reads past the end of buffer view {} ({} bytes)",
            view.index(),
            data.len()
        ));
    }
    let mut out = Vec::with_capacity(count * n);
    for i in 0..count {
        let start = offset + i * stride;
        for c in 0..n {
            let s = start + c * csize;
            out.push(read_component(&data[s..s + csize], t, normalized));
        }
    }
    Ok(out)
}

/// The most elements read from accessors without a buffer view, in all
/// of a file: their zeros are backed by no bytes of it.
const MAX_VIEWLESS_ELEMENTS: usize = 1 << 24;

/// Peak bytes of a glTF vertex and index as read (f64 values, the mesh's
/// positions, welding), for [`check_claims`].
const BYTES_PER_GLTF_VERTEX: u64 = 128;
const BYTES_PER_GLTF_INDEX: u64 = 32;

/// Budget what the scene's primitives claim before reading any of them:
/// accessors may be shared by many primitives and meshes by many nodes,
/// and sparse accessors need no data at all, so a small file can claim
/// any number of vertices. Nodes reached twice are left to the reader.
fn check_claims(path: &Path, scene: &gltf::Scene) -> Result<()> {
    let (mut vertices, mut indices, mut viewless) = (0u64, 0u64, 0u64);
    let mut seen = std::collections::HashSet::new();
    let mut stack: Vec<gltf::Node> = scene.nodes().collect();
    while let Some(node) = stack.pop() {
        if !seen.insert(node.index()) {
            continue;
        }
        stack.extend(node.children());
        for prim in node.mesh().iter().flat_map(|m| m.primitives()) {
            let accessors = prim.attributes().map(|(_, a)| a).chain(prim.indices());
            for acc in accessors {
                if acc.view().is_none() {
                    viewless = viewless.saturating_add(acc.count() as u64);
                }
            }
            if let Some(p) = prim.get(&gltf::Semantic::Positions) {
                vertices = vertices.saturating_add(p.count() as u64);
            }
            if let Some(i) = prim.indices() {
                indices = indices.saturating_add(i.count() as u64);
            }
        }
    }
    if viewless > MAX_VIEWLESS_ELEMENTS as u64 {
        return Err(gltf_error(
            path,
            format!(
                "the scene's accessors without buffer views claim {viewless} elements \
                 (at most {MAX_VIEWLESS_ELEMENTS} are read)"
            ),
        ));
    }
    let bytes = vertices
        .saturating_mul(BYTES_PER_GLTF_VERTEX)
        .saturating_add(indices.saturating_mul(BYTES_PER_GLTF_INDEX));
    let max = crate::scene::limits::MAX_GEOMETRY_BYTES;
    if bytes > max {
        return Err(gltf_error(
            path,
            format!(
                "the scene's primitives claim {vertices} vertices and {indices} indices, \
                 about {} GiB once read (at most {} GiB)",
                bytes >> 30,
                max >> 30
            ),
        ));
    }
    Ok(())
}

/// Read an accessor as `n`-component elements in f64 (dense or sparse),
/// with every range checked. `what` names it in messages.
fn read_accessor(
    acc: &gltf::Accessor,
    n: usize,
    buffers: &[Vec<u8>],
) -> std::result::Result<Vec<f64>, String> {
    use gltf::accessor::Dimensions;
    let dims = acc.dimensions();
    let got = match dims {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 => 4,
        _ => 0,
    };
    if got != n {
        return Err(format!("has type {dims:?}, expected {n} components"));
    }
    let t = acc.data_type();
    let count = acc.count();
    let len = count
        .checked_mul(n)
        .filter(|&l| l <= isize::MAX as usize / 8)
        .ok_or_else(|| "has too many elements".to_string())?;
    let mut values = match acc.view() {
        Some(view) => read_view(
            &view,
            acc.offset(),
            count,
            view.stride(),
            n,
            t,
            acc.normalized(),
            buffers,
        )?,
        // Only a sparse accessor may lack a view; its zeros cost memory
        // that no file size bounds, so cap them.
        None if count <= MAX_VIEWLESS_ELEMENTS => vec![0.0; len],
        None => {
            return Err(format!(
                "has no buffer view and {count} elements (at most {MAX_VIEWLESS_ELEMENTS} are read)"
            ))
        }
    };
    if let Some(sparse) = acc.sparse() {
        let k = sparse.count();
        let indices = sparse.indices();
        let it = match indices.index_type() {
            gltf::accessor::sparse::IndexType::U8 => gltf::accessor::DataType::U8,
            gltf::accessor::sparse::IndexType::U16 => gltf::accessor::DataType::U16,
            gltf::accessor::sparse::IndexType::U32 => gltf::accessor::DataType::U32,
        };
        let idx = read_view(
            &indices.view(),
            indices.offset(),
            k,
            None,
            1,
            it,
            false,
            buffers,
        )
        .map_err(|e| format!("sparse indices {e}"))?;
        let vals = sparse.values();
        let v = read_view(
            &vals.view(),
            vals.offset(),
            k,
            None,
            n,
            t,
            acc.normalized(),
            buffers,
        )
        .map_err(|e| format!("sparse values {e}"))?;
        for (j, &i) in idx.iter().enumerate() {
            let i = i as usize;
            if i >= count {
                return Err(format!(
                    "has sparse index {i}, out of range for {count} elements"
                ));
            }
            values[i * n..i * n + n].copy_from_slice(&v[j * n..j * n + n]);
        }
    }
    if let Some(k) = values.iter().position(|x| !x.is_finite()) {
        return Err(format!("has a non-finite value in element {}", k / n));
    }
    Ok(values)
}

fn node_matrix(node: &gltf::Node) -> DMat4 {
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)))
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let r = rotation.map(f64::from);
            let q = DQuat::from_xyzw(r[0], r[1], r[2], r[3]);
            let len = q.length();
            // A zero quaternion is no rotation; leave it to the finite check.
            let q = if len > 0.0 { q / len } else { q };
            DMat4::from_scale_rotation_translation(
                DVec3::from_array(scale.map(f64::from)),
                q,
                DVec3::from_array(translation.map(f64::from)),
            )
        }
    }
}

pub fn load_gltf(path: &Path) -> Result<MeshData> {
    let bytes = read_file(path)?;
    let binary = bytes.starts_with(b"glTF");
    if binary {
        // The gltf crate subtracts 12 from the declared length unchecked.
        let declared = bytes
            .get(8..12)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        if declared.is_none_or(|l| l < 12) {
            return Err(gltf_error(path, "invalid GLB header"));
        }
    }
    let gltf = gltf::Gltf::from_slice_without_validation(&bytes)
        .and_then(|g| {
            // The gltf crate's validation indexes the accessors with the
            // POSITION attribute's index unchecked; check it first.
            let json = g.document.as_json();
            let positions = gltf::json::validation::Checked::Valid(gltf::Semantic::Positions);
            for (mi, m) in json.meshes.iter().enumerate() {
                for (pi, prim) in m.primitives.iter().enumerate() {
                    if let Some(acc) = prim.attributes.get(&positions) {
                        if acc.value() >= json.accessors.len() {
                            return Ok(Err(gltf_error(
                                path,
                                format!(
                                    "invalid glTF: mesh {mi}, primitive {pi}: POSITION names accessor {}, which does not exist",
                                    acc.value()
                                ),
                            )));
                        }
                    }
                }
            }
            let gltf::Gltf { document, blob } = g;
            gltf::Document::from_json(document.into_json())
                .map(|document| Ok(gltf::Gltf { document, blob }))
        })
        .map_err(|e| match e {
        gltf::Error::Deserialize(ref j) if !binary => {
            gltf_error(path, format!("invalid glTF JSON: {e}")).at_line_col(j.line(), j.column())
        }
        gltf::Error::Validation(ref list) => {
            let mut msg = String::from("invalid glTF:");
            for (p, err) in list.iter().take(5) {
                msg.push_str(&format!(" {p}: {err};"));
            }
            if list.len() > 5 {
                msg.push_str(&format!(" and {} more", list.len() - 5));
            }
            gltf_error(path, msg)
        }
        _ => gltf_error(path, format!("invalid glTF: {e}")),
    })??;
    let gltf::Gltf { document, blob } = gltf;
    let buffers = load_buffers(path, &document, blob)?;

    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| gltf_error(path, "the glTF file has no scene"))?;
    check_claims(path, &scene)?;

    // Raw, unwelded vertices of all primitives; welded at the end.
    let mut mesh = MeshData::default();
    let mut visited = vec![false; document.nodes().len()];
    let mut stack: Vec<(gltf::Node, DMat4)> = scene.nodes().map(|n| (n, DMat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        let ni = node.index();
        if std::mem::replace(&mut visited[ni], true) {
            return Err(gltf_error(
                path,
                format!("node {ni} is reached twice in the scene's node hierarchy (glTF requires a tree)"),
            ));
        }
        let world = parent * node_matrix(&node);
        if !world.is_finite() {
            return Err(gltf_error(
                path,
                format!("node {ni} has a non-finite world transform"),
            ));
        }
        let mut children: Vec<_> = node.children().map(|c| (c, world)).collect();
        children.reverse();
        stack.extend(children);
        if let Some(gmesh) = node.mesh() {
            add_gltf_mesh(path, &gmesh, ni, &world, &buffers, &mut mesh)?;
        }
    }

    if mesh.triangles.is_empty() {
        return Err(gltf_error(path, "the glTF file's scene has no triangles"));
    }
    weld_positions(&mut mesh);
    drop_absent_attributes(&mut mesh);
    Ok(mesh)
}

fn add_gltf_mesh(
    path: &Path,
    gmesh: &gltf::Mesh,
    node_index: usize,
    world: &DMat4,
    buffers: &[Vec<u8>],
    mesh: &mut MeshData,
) -> Result<()> {
    let linear = DMat3::from_mat4(*world);
    let det = linear.determinant();
    if det == 0.0 || !det.is_finite() {
        return Err(gltf_error(
            path,
            format!(
                "node {node_index} (with {}) has a singular world transform",
                describe_mesh(gmesh)
            ),
        ));
    }
    let normal_matrix = linear.inverse().transpose();
    let flip = det < 0.0;

    for prim in gmesh.primitives() {
        let here = format!("{}, primitive {}", describe_mesh(gmesh), prim.index());
        let fail = |msg: String| gltf_error(path, format!("{here}: {msg}"));
        let mode = prim.mode();
        if mode != gltf::mesh::Mode::Triangles {
            return Err(fail(format!(
                "primitive mode {mode:?} is not supported (only triangles)"
            )));
        }
        let read = |semantic: gltf::Semantic, name: &str, n: usize| -> Result<Option<Vec<f64>>> {
            prim.get(&semantic)
                .map(|acc| {
                    read_accessor(&acc, n, buffers)
                        .map_err(|e| fail(format!("{name} accessor {} {e}", acc.index())))
                })
                .transpose()
        };
        let positions = read(gltf::Semantic::Positions, "POSITION", 3)?
            .ok_or_else(|| fail("has no POSITION attribute".to_string()))?;
        let nvert = positions.len() / 3;
        let normals = read(gltf::Semantic::Normals, "NORMAL", 3)?;
        let uvs = read(gltf::Semantic::TexCoords(0), "TEXCOORD_0", 2)?;
        if normals.as_ref().is_some_and(|v| v.len() / 3 != nvert)
            || uvs.as_ref().is_some_and(|v| v.len() / 2 != nvert)
        {
            return Err(fail(
                "its attributes have different numbers of vertices".to_string(),
            ));
        }
        let indices: Vec<u32> = match prim.indices() {
            Some(acc) => {
                use gltf::accessor::DataType::*;
                if !matches!(acc.data_type(), U8 | U16 | U32) || acc.normalized() {
                    return Err(fail(format!(
                        "indices accessor {} is not of an unsigned integer type",
                        acc.index()
                    )));
                }
                let raw = read_accessor(&acc, 1, buffers)
                    .map_err(|e| fail(format!("indices accessor {} {e}", acc.index())))?;
                let mut out = Vec::with_capacity(raw.len());
                for (k, &i) in raw.iter().enumerate() {
                    if i >= nvert as f64 {
                        return Err(fail(format!(
                            "index {i} (element {k}) is out of range for {nvert} vertices"
                        )));
                    }
                    out.push(i as u32);
                }
                out
            }
            None => {
                let n =
                    u32::try_from(nvert).map_err(|_| fail("has too many vertices".to_string()))?;
                (0..n).collect()
            }
        };
        if !indices.len().is_multiple_of(3) {
            return Err(fail(format!(
                "has {} {}, not a multiple of 3",
                indices.len(),
                if prim.indices().is_some() {
                    "indices"
                } else {
                    "vertices"
                }
            )));
        }

        let too_many = || fail("the mesh has too many vertices".to_string());
        let pbase = u32::try_from(mesh.positions.len()).map_err(|_| too_many())?;
        u32::try_from(mesh.positions.len() + nvert).map_err(|_| too_many())?;
        for (k, c) in positions.chunks_exact(3).enumerate() {
            let p = world.transform_point3(DVec3::new(c[0], c[1], c[2]));
            if !p.is_finite() {
                return Err(fail(format!(
                    "vertex {k} is not finite after the node transform"
                )));
            }
            mesh.positions.push(p);
        }
        let nbase = mesh.normals.len() as u32;
        if let Some(ns) = &normals {
            for (k, c) in ns.chunks_exact(3).enumerate() {
                let n = normal_matrix * DVec3::new(c[0], c[1], c[2]);
                if !n.is_finite() {
                    return Err(fail(format!(
                        "normal {k} is not finite after the node transform"
                    )));
                }
                mesh.normals.push(n);
            }
        }
        let uvbase = mesh.uvs.len() as u32;
        if let Some(ts) = &uvs {
            // glTF's uv origin is the top-left of the image; ours bottom-left.
            mesh.uvs
                .extend(ts.chunks_exact(2).map(|c| DVec2::new(c[0], 1.0 - c[1])));
        }
        for t in indices.chunks_exact(3) {
            let t = if flip {
                [t[0], t[2], t[1]]
            } else {
                [t[0], t[1], t[2]]
            };
            mesh.triangles.push(t.map(|i| i + pbase));
            mesh.uv_triangles
                .push(uvs.as_ref().map(|_| t.map(|i| i + uvbase)));
            mesh.normal_triangles
                .push(normals.as_ref().map(|_| t.map(|i| i + nbase)));
        }
    }
    Ok(())
}
