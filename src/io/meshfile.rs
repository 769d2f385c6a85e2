//! OBJ and glTF files → [`MeshData`].
//!
//! What is read follows the "Meshes" section of the scene format: all of a
//! file's triangles form one mesh, positions are welded (exactly equal
//! positions become one index, so topology survives uv and normal seams),
//! and uvs and normals stay face-varying.
//!
//! No input can make these readers panic. The OBJ text is checked line by
//! line before `tobj` sees it (so errors name `file:line:column`, which
//! `tobj` cannot do, and so `tobj` never guesses: it reads index 0 or a
//! missing `vt` as "use the previous one" and `l a b c` as a triangle).
//! For glTF, the few inputs on which the `gltf` crate (1.4) panics are
//! checked first (a GLB length field below 12, a POSITION accessor index
//! out of range during its validation, a relative URI whose percent escapes
//! are not UTF-8), and accessors are read by bounds-checked code here rather
//! than by the crate's readers, which assert or slice without checks on
//! some malformed files.
//!
//! Positions no triangle uses are dropped (e.g. the Stanford bunny's
//! unreferenced `v` lines).

use crate::error::{Error, Result};
use crate::io::mesh::MeshData;
use glam::{DMat3, DMat4, DQuat, DVec2, DVec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Load a mesh file, choosing the reader by extension (`.obj`, `.ply`,
/// `.gltf`, `.glb`).
pub fn load_mesh(path: &Path) -> Result<MeshData> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("obj") => load_obj(path),
        Some("gltf") | Some("glb") => load_gltf(path),
        Some("ply") => crate::io::ply::load_ply(path, &read_file(path)?),
        _ => Err(Error::input(
            "unsupported mesh file type: expected a .obj, .ply, .gltf or .glb file",
        )
        .in_file(path)),
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    read_regular_file(path)
        .map_err(|e| Error::input(format!("cannot read mesh file: {e}")).in_file(path))
}

pub use crate::io::files::{read_regular_file, MAX_FILE_BYTES};

/// Merge exactly equal positions into one index (`-0.0` equals `0.0`) and
/// drop positions no triangle uses. The kept positions stay in their
/// original order; `triangles` are renumbered, uvs and normals (which are
/// face-varying) are untouched. Positions must not be NaN.
pub fn weld_positions(mesh: &mut MeshData) {
    let mut used = vec![false; mesh.positions.len()];
    for t in &mesh.triangles {
        for &i in t {
            if let Some(u) = used.get_mut(i as usize) {
                *u = true;
            }
        }
    }
    let mut first: HashMap<[u64; 3], u32> = HashMap::new();
    let mut remap = vec![u32::MAX; mesh.positions.len()];
    let mut kept = Vec::new();
    for (i, p) in mesh.positions.iter().enumerate() {
        if !used[i] {
            continue;
        }
        // Adding +0.0 turns -0.0 into +0.0, so the two weld.
        let key = [
            (p.x + 0.0).to_bits(),
            (p.y + 0.0).to_bits(),
            (p.z + 0.0).to_bits(),
        ];
        let next = kept.len() as u32;
        let index = *first.entry(key).or_insert_with(|| {
            kept.push(*p);
            next
        });
        remap[i] = index;
    }
    for t in &mut mesh.triangles {
        for i in t.iter_mut() {
            if let Some(&r) = remap.get(*i as usize) {
                *i = r;
            }
        }
    }
    mesh.positions = kept;
}

/// Empty the uv (normal) arrays when no triangle has uvs (normals), as
/// [`MeshData`] documents.
fn drop_absent_attributes(mesh: &mut MeshData) {
    if mesh.uv_triangles.iter().all(Option::is_none) {
        mesh.uvs.clear();
        mesh.uv_triangles.clear();
    }
    if mesh.normal_triangles.iter().all(Option::is_none) {
        mesh.normals.clear();
        mesh.normal_triangles.clear();
    }
}

// ---------------------------------------------------------------- OBJ ----

/// What the pre-scan learnt about one `f` statement.
struct ObjFace {
    corners: usize,
    has_uv: bool,
    has_normal: bool,
}

/// An error at a 1-based line and column of an OBJ file.
fn obj_error(path: &Path, line: usize, column: usize, message: impl Into<String>) -> Error {
    Error::input(message)
        .in_file(path)
        .at_line_col(line, column)
}

/// Whitespace-separated tokens of a line with their 1-based columns (in
/// characters).
fn tokens(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start: Option<(usize, usize)> = None; // (byte, column)
    let mut column = 0;
    for (byte, ch) in line.char_indices() {
        column += 1;
        if ch.is_whitespace() {
            if let Some((b, c)) = start.take() {
                out.push((c, &line[b..byte]));
            }
        } else if start.is_none() {
            start = Some((byte, column));
        }
    }
    if let Some((b, c)) = start {
        out.push((c, &line[b..]));
    }
    out
}

/// Statements of the OBJ format that are not read (free-form geometry,
/// grouping, display and rendering attributes).
const OBJ_IGNORED: &[&str] = &[
    "o",
    "g",
    "s",
    "usemtl",
    "mtllib",
    "l",
    "p",
    "vp",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "mg",
    "bevel",
    "c_interp",
    "d_interp",
    "lod",
    "shadow_obj",
    "trace_obj",
    "ctech",
    "stech",
    "maplib",
    "usemap",
    "call",
    "csh",
];

fn parse_finite(path: &Path, line: usize, (col, tok): (usize, &str), what: &str) -> Result<f64> {
    match tok.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(obj_error(
            path,
            line,
            col,
            format!("{what} `{tok}` is not a finite number"),
        )),
        Err(_) => Err(obj_error(
            path,
            line,
            col,
            format!("expected a number for {what}, found `{tok}`"),
        )),
    }
}

/// Resolve one OBJ index (1-based, or negative counting back from the last
/// element declared so far) to a 1-based index, or fail naming the place.
fn resolve_index(
    path: &Path,
    line: usize,
    col: usize,
    text: &str,
    count: usize,
    what: &str,
) -> Result<usize> {
    let value: i64 = text.parse().map_err(|_| {
        obj_error(
            path,
            line,
            col,
            format!("expected a {what} index, found `{text}`"),
        )
    })?;
    let resolved = if value > 0 {
        usize::try_from(value).ok().filter(|&v| v <= count)
    } else if value < 0 {
        usize::try_from(value.unsigned_abs())
            .ok()
            .filter(|&back| back <= count)
            .map(|back| count - back + 1)
    } else {
        return Err(obj_error(
            path,
            line,
            col,
            format!("{what} index 0 is invalid (OBJ indices start at 1)"),
        ));
    };
    resolved.ok_or_else(|| {
        obj_error(
            path,
            line,
            col,
            format!(
                "{what} index {value} is out of range: {count} {} declared before this line",
                match (what, count) {
                    ("vertex", 1) => "vertex is".to_string(),
                    ("vertex", _) => "vertices are".to_string(),
                    (w, 1) => format!("{w} is"),
                    (w, _) => format!("{w}s are"),
                }
            ),
        )
    })
}

/// Check every statement of an OBJ text, returning the faces found and a
/// sanitised copy for `tobj`: same line count, only `v`, `vt`, `vn` and `f`
/// kept, numbers as written, face indices made absolute, `vt u` completed to
/// `vt u 0`, comments and vertex colours dropped. `tobj` then cannot fail or
/// misread anything (it would otherwise silently turn index 0 or a missing
/// `vt` into a guessed one, read `l a b c` as a triangle, and fail on
/// `usemtl` without a name).
fn scan_obj(path: &Path, text: &str) -> Result<(Vec<ObjFace>, String)> {
    let mut faces = Vec::new();
    let mut out = String::with_capacity(text.len());
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    for (i, raw) in text.split('\n').enumerate() {
        let line_no = i + 1;
        let content = match raw.find('#') {
            Some(k) => &raw[..k],
            None => raw,
        };
        let toks = tokens(content);
        let Some(&(kcol, keyword)) = toks.first() else {
            out.push('\n');
            continue;
        };
        let args = &toks[1..];
        match keyword {
            "v" => {
                if !matches!(args.len(), 3 | 4 | 6) {
                    return Err(obj_error(
                        path,
                        line_no,
                        kcol,
                        format!(
                            "`v` needs 3 coordinates (optionally a weight or an RGB colour), found {} values",
                            args.len()
                        ),
                    ));
                }
                let mut xyz = [0.0; 3];
                for (k, &a) in args.iter().enumerate() {
                    let x = parse_finite(path, line_no, a, "a vertex coordinate")?;
                    if k < 3 {
                        xyz[k] = x;
                    }
                }
                out.push('v');
                for a in &args[..3] {
                    out.push(' ');
                    out.push_str(a.1);
                }
                if args.len() == 4 {
                    let w = parse_finite(path, line_no, args[3], "a vertex weight")?;
                    if w == 0.0 || xyz.iter().any(|x| !(x / w).is_finite()) {
                        return Err(obj_error(
                            path,
                            line_no,
                            args[3].0,
                            "vertex weight gives a non-finite position",
                        ));
                    }
                    out.push(' ');
                    out.push_str(args[3].1);
                }
                nv += 1;
            }
            "vt" => {
                if args.is_empty() || args.len() > 3 {
                    return Err(obj_error(
                        path,
                        line_no,
                        kcol,
                        format!(
                            "`vt` needs 1 to 3 texture coordinates, found {}",
                            args.len()
                        ),
                    ));
                }
                for &a in args {
                    parse_finite(path, line_no, a, "a texture coordinate")?;
                }
                out.push_str("vt ");
                out.push_str(args[0].1);
                out.push(' ');
                out.push_str(args.get(1).map_or("0", |a| a.1));
                nvt += 1;
            }
            "vn" => {
                if args.len() != 3 {
                    return Err(obj_error(
                        path,
                        line_no,
                        kcol,
                        format!("`vn` needs 3 components, found {}", args.len()),
                    ));
                }
                out.push_str("vn");
                for &a in args {
                    parse_finite(path, line_no, a, "a normal component")?;
                    out.push(' ');
                    out.push_str(a.1);
                }
                nvn += 1;
            }
            "f" => {
                if args.len() < 3 {
                    return Err(obj_error(
                        path,
                        line_no,
                        kcol,
                        format!("a face needs at least 3 corners, found {}", args.len()),
                    ));
                }
                let mut form: Option<(bool, bool)> = None;
                out.push('f');
                for &(col, corner) in args {
                    let parts: Vec<&str> = corner.split('/').collect();
                    let (has_uv, has_normal) = match parts.as_slice() {
                        [_] => (false, false),
                        [_, t] if !t.is_empty() => (true, false),
                        [_, t, n] if !n.is_empty() => (!t.is_empty(), true),
                        _ => {
                            return Err(obj_error(
                                path,
                                line_no,
                                col,
                                format!(
                                    "malformed face corner `{corner}`: expected v, v/vt, v//vn or v/vt/vn"
                                ),
                            ))
                        }
                    };
                    match form {
                        None => form = Some((has_uv, has_normal)),
                        Some(f) if f != (has_uv, has_normal) => {
                            return Err(obj_error(
                                path,
                                line_no,
                                col,
                                format!(
                                    "face corner `{corner}` does not have the same form as the face's first corner"
                                ),
                            ))
                        }
                        Some(_) => {}
                    }
                    let v = resolve_index(path, line_no, col, parts[0], nv, "vertex")?;
                    out.push(' ');
                    out.push_str(&v.to_string());
                    if has_uv || has_normal {
                        out.push('/');
                    }
                    if has_uv {
                        let t =
                            resolve_index(path, line_no, col, parts[1], nvt, "texture coordinate")?;
                        out.push_str(&t.to_string());
                    }
                    if has_normal {
                        let n = resolve_index(path, line_no, col, parts[2], nvn, "normal")?;
                        out.push('/');
                        out.push_str(&n.to_string());
                    }
                }
                let (has_uv, has_normal) = form.unwrap_or((false, false));
                faces.push(ObjFace {
                    corners: args.len(),
                    has_uv,
                    has_normal,
                });
            }
            k if OBJ_IGNORED.contains(&k) => {}
            k => {
                return Err(obj_error(
                    path,
                    line_no,
                    kcol,
                    format!("unknown OBJ statement `{k}`"),
                ))
            }
        }
        out.push('\n');
    }
    Ok((faces, out))
}

/// The text of an OBJ file, without a UTF-8 byte order mark and without
/// its comments, which are ignored and so may be in any encoding; the
/// rest must be UTF-8 (an error names the line and column where not).
fn obj_text(path: &Path, bytes: &[u8]) -> Result<String> {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let mut text = String::with_capacity(bytes.len());
    for (i, line) in bytes.split(|&b| b == b'\n').enumerate() {
        if i > 0 {
            text.push('\n');
        }
        // `#` is ASCII, so never inside a multi-byte character.
        let content = match line.iter().position(|&b| b == b'#') {
            Some(k) => &line[..k],
            None => line,
        };
        match std::str::from_utf8(content) {
            Ok(t) => text.push_str(t),
            Err(e) => {
                let valid = &content[..e.valid_up_to()];
                let column = String::from_utf8_lossy(valid).chars().count() + 1;
                return Err(obj_error(
                    path,
                    i + 1,
                    column,
                    "the file is not valid UTF-8 text",
                ));
            }
        }
    }
    Ok(text)
}

fn load_obj(path: &Path) -> Result<MeshData> {
    let text = obj_text(path, &read_file(path)?)?;
    let (faces, clean) = scan_obj(path, &text)?;

    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // The sanitised text has no `mtllib`, so the material loader is never
    // called; materials are ignored anyway.
    let (models, _materials) = tobj::load_obj_buf(&mut clean.as_bytes(), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| Error::input(format!("cannot read OBJ file: {e}")).in_file(path))?;

    let internal = |what: &str| {
        Error::runtime(format!(
            "internal error reading OBJ file: {what} disagrees with the pre-scan"
        ))
        .in_file(path)
    };

    // Per triangle: does it have uvs / normals (fan triangulation gives
    // corners - 2 triangles per face, in face order, as tobj does).
    let mut tri_flags = Vec::new();
    for f in &faces {
        for _ in 2..f.corners {
            tri_flags.push((f.has_uv, f.has_normal));
        }
    }

    let mut mesh = MeshData::default();
    let mut t = 0usize; // triangle counter across models
    for model in &models {
        let m = &model.mesh;
        if !m.indices.len().is_multiple_of(3) || !m.face_arities.is_empty() {
            return Err(internal("face layout"));
        }
        let ntri = m.indices.len() / 3;
        let pbase = mesh.positions.len() as u32;
        let uvbase = mesh.uvs.len() as u32;
        let nbase = mesh.normals.len() as u32;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2])),
        );
        mesh.uvs
            .extend(m.texcoords.chunks_exact(2).map(|c| DVec2::new(c[0], c[1])));
        mesh.normals.extend(
            m.normals
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2])),
        );
        let triple = |idx: &[u32], k: usize, base: u32| -> Option<[u32; 3]> {
            let s = idx.get(3 * k..3 * k + 3)?;
            Some([s[0] + base, s[1] + base, s[2] + base])
        };
        for k in 0..ntri {
            let &(has_uv, has_normal) =
                tri_flags.get(t).ok_or_else(|| internal("triangle count"))?;
            t += 1;
            mesh.triangles
                .push(triple(&m.indices, k, pbase).ok_or_else(|| internal("positions"))?);
            mesh.uv_triangles.push(if has_uv {
                Some(triple(&m.texcoord_indices, k, uvbase).ok_or_else(|| internal("uvs"))?)
            } else {
                None
            });
            mesh.normal_triangles.push(if has_normal {
                Some(triple(&m.normal_indices, k, nbase).ok_or_else(|| internal("normals"))?)
            } else {
                None
            });
        }
    }
    if t != tri_flags.len() {
        return Err(internal("triangle count"));
    }
    let bounds_ok = |tris: &[Option<[u32; 3]>], len: usize| {
        tris.iter().flatten().flatten().all(|&i| (i as usize) < len)
    };
    if !mesh
        .triangles
        .iter()
        .flatten()
        .all(|&i| (i as usize) < mesh.positions.len())
        || !bounds_ok(&mesh.uv_triangles, mesh.uvs.len())
        || !bounds_ok(&mesh.normal_triangles, mesh.normals.len())
    {
        return Err(internal("an index"));
    }
    if mesh.triangles.is_empty() {
        return Err(Error::input("the OBJ file has no faces (`f` statements)").in_file(path));
    }
    weld_positions(&mut mesh);
    drop_absent_attributes(&mut mesh);
    Ok(mesh)
}

// --------------------------------------------------------------- glTF ----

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

fn load_gltf(path: &Path) -> Result<MeshData> {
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
