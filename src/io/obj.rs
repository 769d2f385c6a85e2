//! OBJ files → [`MeshData`], read by one parser that checks every
//! statement, so that an error names `file:line:column` and nothing is
//! guessed (index 0, a missing `vt`, `l a b c` and `usemtl` without a name
//! are errors or ignored, never read as something else).

use crate::error::{Error, Result};
use crate::geometry::mesh::MeshData;
use crate::io::meshfile::{drop_absent_attributes, read_file, weld_positions};
use glam::{DVec2, DVec3};
use std::path::Path;

/// One `f` statement's corners: 0-based position, uv and normal indices
/// (every corner of a face has the same form).
struct ObjFace {
    corners: Vec<[u32; 3]>,
    has_uv: bool,
    has_normal: bool,
}

/// What an OBJ file holds: its vertex data and its faces, in file order.
#[derive(Default)]
struct ObjContents {
    positions: Vec<DVec3>,
    uvs: Vec<DVec2>,
    normals: Vec<DVec3>,
    faces: Vec<ObjFace>,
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

/// Read every statement of an OBJ text, checking each (an error names its
/// line and column): vertex data as written (`v x y z w` is divided by
/// its weight, `vt u` is `(u, 0)`), face indices resolved (negative ones
/// count back from the last element declared before the face), statements
/// that carry no geometry ignored.
fn read_obj(path: &Path, text: &str) -> Result<ObjContents> {
    let mut obj = ObjContents::default();
    for (i, raw) in text.split('\n').enumerate() {
        let line_no = i + 1;
        let content = match raw.find('#') {
            Some(k) => &raw[..k],
            None => raw,
        };
        let toks = tokens(content);
        let Some(&(kcol, keyword)) = toks.first() else {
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
                    // Homogeneous coordinates.
                    xyz = xyz.map(|x| x / w);
                }
                obj.positions.push(DVec3::from_array(xyz));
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
                let mut uv = [0.0; 2];
                for (k, &a) in args.iter().enumerate() {
                    let x = parse_finite(path, line_no, a, "a texture coordinate")?;
                    if k < 2 {
                        uv[k] = x;
                    }
                }
                obj.uvs.push(DVec2::from_array(uv));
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
                let mut n = [0.0; 3];
                for (k, &a) in args.iter().enumerate() {
                    n[k] = parse_finite(path, line_no, a, "a normal component")?;
                }
                obj.normals.push(DVec3::from_array(n));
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
                let mut corners = Vec::with_capacity(args.len());
                let (nv, nvt, nvn) = (obj.positions.len(), obj.uvs.len(), obj.normals.len());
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
                    let t = if has_uv {
                        resolve_index(path, line_no, col, parts[1], nvt, "texture coordinate")?
                    } else {
                        1
                    };
                    let n = if has_normal {
                        resolve_index(path, line_no, col, parts[2], nvn, "normal")?
                    } else {
                        1
                    };
                    // 1-based and at most the count so far, so these fit.
                    corners.push([v, t, n].map(|i| (i - 1) as u32));
                }
                let (has_uv, has_normal) = form.unwrap_or((false, false));
                obj.faces.push(ObjFace {
                    corners,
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
    }
    Ok(obj)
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

/// An OBJ file as one mesh: its polygons fanned into triangles from their
/// first corner, in file order, positions welded.
pub fn load_obj(path: &Path) -> Result<MeshData> {
    let text = obj_text(path, &read_file(path)?)?;
    let obj = read_obj(path, &text)?;
    let mut mesh = MeshData {
        positions: obj.positions,
        uvs: obj.uvs,
        normals: obj.normals,
        ..MeshData::default()
    };
    for f in &obj.faces {
        for k in 1..f.corners.len() - 1 {
            let corner = |i: usize| [f.corners[0][i], f.corners[k][i], f.corners[k + 1][i]];
            mesh.triangles.push(corner(0));
            mesh.uv_triangles.push(f.has_uv.then(|| corner(1)));
            mesh.normal_triangles.push(f.has_normal.then(|| corner(2)));
        }
    }
    if mesh.triangles.is_empty() {
        return Err(Error::input("the OBJ file has no faces (`f` statements)").in_file(path));
    }
    weld_positions(&mut mesh);
    drop_absent_attributes(&mut mesh);
    Ok(mesh)
}
