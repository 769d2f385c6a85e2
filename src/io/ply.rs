//! Stanford PLY meshes (ASCII and binary, either byte order): the vertex
//! element's `x y z`, optional `nx ny nz` and `u v` (or `s t`,
//! `texture_u texture_v`), and the face element's index list, polygons cut
//! into triangle fans. Other elements and properties are skipped. Counts
//! are checked against the file's size before anything is allocated.

use crate::error::{clip, Error, Result, MAX_QUOTED};
use crate::geometry::mesh::MeshData;
use glam::{DVec2, DVec3};
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Format {
    Ascii,
    Little,
    Big,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    /// For a list: the count's type.
    list: Option<Scalar>,
    scalar: Scalar,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

/// Reads values one after the other from the body.
struct Body<'a> {
    data: &'a [u8],
    at: usize,
    format: Format,
}

impl Body<'_> {
    /// The next value, which must be finite (no property limn reads
    /// means anything infinite, and a NaN normal would shade black).
    fn value(&mut self, s: Scalar) -> std::result::Result<f64, String> {
        let x = self.raw(s)?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(format!(
                "a value before byte {} is not finite ({x})",
                self.at
            ))
        }
    }

    fn raw(&mut self, s: Scalar) -> std::result::Result<f64, String> {
        if self.format == Format::Ascii {
            while self.at < self.data.len() && self.data[self.at].is_ascii_whitespace() {
                self.at += 1;
            }
            let start = self.at;
            while self.at < self.data.len() && !self.data[self.at].is_ascii_whitespace() {
                self.at += 1;
            }
            if start == self.at {
                return Err("the file ends before its elements do".into());
            }
            let t = std::str::from_utf8(&self.data[start..self.at]).unwrap_or("");
            return t
                .parse::<f64>()
                .map_err(|_| format!("\"{}\" is not a number", clip(t, MAX_QUOTED)));
        }
        let n = s.size();
        let b = self
            .data
            .get(self.at..self.at + n)
            .ok_or("the file ends before its elements do")?;
        self.at += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.format == Format::Big {
            a[..n].reverse();
        }
        Ok(match s {
            Scalar::I8 => a[0] as i8 as f64,
            Scalar::U8 => a[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }
}

pub fn load_ply(path: &Path, data: &[u8]) -> Result<MeshData> {
    let fail = |m: String| Error::input(m).in_file(path);
    // The header is ASCII lines up to `end_header`.
    let end = find(data, b"end_header")
        .ok_or_else(|| fail("not a PLY file: no `end_header` line".into()))?;
    let mut body_start = end + b"end_header".len();
    if data.get(body_start) == Some(&b'\r') {
        body_start += 1;
    }
    if data.get(body_start) == Some(&b'\n') {
        body_start += 1;
    }
    let header = std::str::from_utf8(&data[..end])
        .map_err(|_| fail("the PLY header is not ASCII text".into()))?;
    let mut lines = header.lines().enumerate();
    match lines.next() {
        Some((_, l)) if l.trim() == "ply" => {}
        _ => return Err(fail("not a PLY file: the first line is not `ply`".into())),
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in lines {
        let line_no = i + 1;
        let at = |m: String| fail(m).at_line_col(line_no, 1);
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, v] => {
                if *v != "1.0" {
                    return Err(at(format!(
                        "PLY version {} is not supported (1.0 is)",
                        clip(v, MAX_QUOTED)
                    )));
                }
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Little,
                    "binary_big_endian" => Format::Big,
                    _ => return Err(at(format!("unknown PLY format `{}`", clip(f, MAX_QUOTED)))),
                });
            }
            ["element", name, count] => {
                let count = count.parse::<usize>().map_err(|_| {
                    at(format!(
                        "element count `{}` is not a number",
                        clip(count, MAX_QUOTED)
                    ))
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", c, s, name] => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| at("a property before any element".into()))?;
                let (c, s) = (Scalar::parse(c), Scalar::parse(s));
                let (Some(c), Some(s)) = (c, s) else {
                    return Err(at("unknown property type".into()));
                };
                if matches!(c, Scalar::F32 | Scalar::F64) {
                    return Err(at("a list's count must be an integer type".into()));
                }
                e.props.push(Property {
                    name: name.to_string(),
                    list: Some(c),
                    scalar: s,
                });
            }
            ["property", s, name] => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| at("a property before any element".into()))?;
                let s = Scalar::parse(s).ok_or_else(|| {
                    at(format!("unknown property type `{}`", clip(s, MAX_QUOTED)))
                })?;
                e.props.push(Property {
                    name: name.to_string(),
                    list: None,
                    scalar: s,
                });
            }
            _ => {
                return Err(at(format!(
                    "unexpected PLY header line `{}`",
                    clip(line, MAX_QUOTED)
                )))
            }
        }
    }
    let format = format.ok_or_else(|| fail("the PLY header has no `format` line".into()))?;
    let body = &data[body_start..];
    // Budget: every element record takes at least one byte (binary: its
    // fixed size; ASCII: a value and a separator per property).
    let mut need = 0u128;
    for e in &elements {
        let per: usize = match format {
            Format::Ascii => 2 * e.props.len().max(1),
            _ => e
                .props
                .iter()
                .map(|p| p.list.map_or(p.scalar.size(), |c| c.size()))
                .sum::<usize>()
                .max(1),
        };
        need += e.count as u128 * per as u128;
    }
    if need > body.len() as u128 {
        return Err(fail(format!(
            "the header claims {} elements, more than the file's {} bytes can hold",
            elements.iter().map(|e| e.count as u128).sum::<u128>(),
            body.len()
        )));
    }
    let mut b = Body {
        data: body,
        at: 0,
        format,
    };
    let mut mesh = MeshData::default();
    let mut uvs = Vec::new();
    let mut normals = Vec::new();
    let mut seen_vertex = false;
    for e in &elements {
        let idx = |names: &[&str]| {
            e.props
                .iter()
                .position(|p| names.contains(&p.name.as_str()) && p.list.is_none())
        };
        match e.name.as_str() {
            "vertex" => {
                seen_vertex = true;
                let pos = [idx(&["x"]), idx(&["y"]), idx(&["z"])];
                let nrm = [idx(&["nx"]), idx(&["ny"]), idx(&["nz"])];
                let uv = [
                    idx(&["u", "s", "texture_u", "texture_s"]),
                    idx(&["v", "t", "texture_v", "texture_t"]),
                ];
                if pos.iter().any(Option::is_none) {
                    return Err(fail("the vertex element has no x, y and z".into()));
                }
                let has_n = nrm.iter().all(Option::is_some);
                let has_uv = uv.iter().all(Option::is_some);
                mesh.positions.reserve(e.count);
                let mut row = vec![0.0f64; e.props.len()];
                for _ in 0..e.count {
                    for (k, p) in e.props.iter().enumerate() {
                        row[k] = match p.list {
                            None => b.value(p.scalar).map_err(&fail)?,
                            Some(c) => {
                                let n = b.value(c).map_err(&fail)?;
                                for _ in 0..(n.max(0.0) as usize) {
                                    b.value(p.scalar).map_err(&fail)?;
                                }
                                0.0
                            }
                        };
                    }
                    let g = |i: Option<usize>| row[i.unwrap_or(0)];
                    mesh.positions
                        .push(DVec3::new(g(pos[0]), g(pos[1]), g(pos[2])));
                    if has_n {
                        normals.push(DVec3::new(g(nrm[0]), g(nrm[1]), g(nrm[2])));
                    }
                    if has_uv {
                        uvs.push(DVec2::new(g(uv[0]), g(uv[1])));
                    }
                }
            }
            "face" => {
                let list = e
                    .props
                    .iter()
                    .position(|p| {
                        p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index")
                    })
                    .ok_or_else(|| fail("the face element has no vertex_indices list".into()))?;
                if !seen_vertex {
                    return Err(fail(
                        "the face element comes before the vertex element".into(),
                    ));
                }
                let nv = mesh.positions.len();
                let mut corners = Vec::new();
                for f in 0..e.count {
                    for (k, p) in e.props.iter().enumerate() {
                        match p.list {
                            None => {
                                b.value(p.scalar).map_err(&fail)?;
                            }
                            Some(c) => {
                                let n = b.value(c).map_err(&fail)?;
                                if !(n >= 0.0) || n > 1024.0 {
                                    return Err(fail(format!("face {f} has {n} corners")));
                                }
                                corners.clear();
                                for _ in 0..n as usize {
                                    corners.push(b.value(p.scalar).map_err(&fail)?);
                                }
                                if k != list {
                                    continue;
                                }
                                if corners.len() < 3 {
                                    return Err(fail(format!("face {f} has fewer than 3 corners")));
                                }
                                let mut ids = Vec::with_capacity(corners.len());
                                for &c in &corners {
                                    if !(c >= 0.0 && c < nv as f64 && c.fract() == 0.0) {
                                        return Err(fail(format!(
                                            "face {f} refers to vertex {c}, but there are {nv}"
                                        )));
                                    }
                                    ids.push(c as u32);
                                }
                                for j in 1..ids.len() - 1 {
                                    mesh.triangles.push([ids[0], ids[j], ids[j + 1]]);
                                }
                            }
                        }
                    }
                }
            }
            _ => {
                for _ in 0..e.count {
                    for p in &e.props {
                        match p.list {
                            None => {
                                b.value(p.scalar).map_err(&fail)?;
                            }
                            Some(c) => {
                                let n = b.value(c).map_err(&fail)?;
                                if !(n >= 0.0) || n as usize > body.len() {
                                    return Err(fail(format!(
                                        "a list in element {} is too long",
                                        clip(&e.name, MAX_QUOTED)
                                    )));
                                }
                                for _ in 0..n as usize {
                                    b.value(p.scalar).map_err(&fail)?;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    if mesh.triangles.is_empty() {
        return Err(fail("the PLY file has no faces".into()));
    }
    // Normals and uvs are per vertex: each triangle's corners index them
    // as they index the positions.
    if !normals.is_empty() {
        mesh.normal_triangles = mesh.triangles.iter().map(|&t| Some(t)).collect();
        mesh.normals = normals;
    }
    if !uvs.is_empty() {
        mesh.uv_triangles = mesh.triangles.iter().map(|&t| Some(t)).collect();
        mesh.uvs = uvs;
    }
    super::meshfile::weld_positions(&mut mesh);
    Ok(mesh)
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    // The header is short; a body may hold those bytes too, so take the
    // first occurrence at the start of a line.
    hay.windows(needle.len())
        .enumerate()
        .find(|(i, w)| *w == needle && (*i == 0 || hay[i - 1] == b'\n'))
        .map(|(i, _)| i)
}
