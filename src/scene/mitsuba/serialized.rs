//! Mitsuba's `.serialized` meshes, versions 3 and 4 (what Mitsuba 0.5–3
//! write): one or more zlib-compressed triangle meshes one after the other,
//! with a table of where each starts at the end of the file. Each mesh is a
//! flag word, (version 4) its name, its vertex and face counts, then
//! positions, optional normals, texture coordinates and colours (single or
//! double precision, little-endian) and three u32 indices per face. The
//! counts are checked against the file's and the scene's budgets before
//! anything is decompressed past them.

use crate::error::{Error, Result};
use crate::geometry::mesh::MeshData;
use glam::{DVec2, DVec3};
use std::path::Path;

const MAGIC: u16 = 0x041C;
const HAS_NORMALS: u32 = 0x0001;
const HAS_TEXCOORDS: u32 = 0x0002;
const HAS_COLORS: u32 = 0x0008;
const DOUBLE_PRECISION: u32 = 0x2000;

/// Mesh `index` of the serialized file `data` (read from `path`), with at
/// most `max_triangles` triangles.
pub fn load_serialized(
    path: &Path,
    data: &[u8],
    index: u32,
    max_triangles: u64,
) -> Result<MeshData> {
    let fail = |m: String| Error::input(m).in_file(path);
    let u16_at = |at: usize| {
        data.get(at..at + 2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
    };
    let u32_at = |at: usize| {
        data.get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let u64_at = |at: usize| {
        data.get(at..at + 8)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    };
    if u16_at(0) != Some(MAGIC) {
        return Err(fail(
            "not a Mitsuba serialized mesh (no 0x041C header)".into(),
        ));
    }
    let version = u16_at(2).unwrap_or(0);
    if !(version == 3 || version == 4) {
        return Err(fail(format!(
            "serialized mesh version {version} is not supported (versions 3 and 4 are, \
             as in Mitsuba 3.9.1; version 5 is the packed layout Mitsuba's sources adopted after 3.9.1)"
        )));
    }
    // The end-of-file table: each mesh's offset (u32 in version 3, u64 in
    // 4), then the number of meshes.
    let n = data.len();
    let count = n
        .checked_sub(4)
        .and_then(u32_at)
        .ok_or_else(|| fail("the file is too short for its mesh table".into()))?;
    if index >= count {
        return Err(fail(format!(
            "shape_index {index} is out of range: the file holds {count} mesh(es)"
        )));
    }
    let width = if version == 3 { 4 } else { 8 };
    let table = (count as usize)
        .checked_mul(width)
        .and_then(|t| n.checked_sub(4 + t))
        .ok_or_else(|| {
            fail(format!(
                "the file is too short for a table of {count} meshes"
            ))
        })?;
    let offset_of = |i: u32| -> Option<usize> {
        let at = table + i as usize * width;
        let v = if version == 3 {
            u32_at(at)? as u64
        } else {
            u64_at(at)?
        };
        usize::try_from(v).ok()
    };
    let start = offset_of(index).ok_or_else(|| fail("a bad mesh table".into()))?;
    let end = if index + 1 < count {
        offset_of(index + 1).ok_or_else(|| fail("a bad mesh table".into()))?
    } else {
        table
    };
    if !(start + 4 <= end && end <= table) {
        return Err(fail(format!(
            "mesh {index} lies at bytes {start}..{end}, outside the file's {table} bytes of meshes"
        )));
    }
    if u16_at(start) != Some(MAGIC) {
        return Err(fail(format!(
            "mesh {index} does not start with a 0x041C header"
        )));
    }
    let stream = &data[start + 4..end];

    // The flag word, the name (version 4) and the counts come first: read
    // them alone, then decompress exactly what they promise.
    let head = inflate(stream, 4 + 4096 + 16).map_err(&fail)?;
    let mut at = 4;
    let flags = u32::from_le_bytes(
        head.get(0..4)
            .and_then(|b| b.try_into().ok())
            .ok_or_else(|| fail(format!("mesh {index} ends in its header")))?,
    );
    if version == 4 {
        let nul = head[at..]
            .iter()
            .position(|&b| b == 0)
            .ok_or_else(|| fail(format!("mesh {index}'s name has no end")))?;
        at += nul + 1;
    }
    let counts = head
        .get(at..at + 16)
        .ok_or_else(|| fail(format!("mesh {index} ends in its header")))?;
    let vertices = u64::from_le_bytes(counts[0..8].try_into().unwrap_or([0; 8]));
    let faces = u64::from_le_bytes(counts[8..16].try_into().unwrap_or([0; 8]));
    at += 16;
    let max_triangles = max_triangles.min(u32::MAX as u64);
    if faces > max_triangles {
        return Err(fail(format!(
            "mesh {index} claims {faces} triangles, more than the scene may hold ({max_triangles})"
        )));
    }
    let scalar: usize = if flags & DOUBLE_PRECISION != 0 { 8 } else { 4 };
    let mut per_vertex: u64 = 3;
    for (flag, k) in [(HAS_NORMALS, 3), (HAS_TEXCOORDS, 2), (HAS_COLORS, 3)] {
        if flags & flag != 0 {
            per_vertex += k;
        }
    }
    if vertices > max_triangles.saturating_mul(3) {
        return Err(fail(format!(
            "mesh {index} claims {vertices} vertices, more than the scene may hold \
             (3 per triangle, {max_triangles} triangles)"
        )));
    }
    // The deflate stream expands at most 1032:1: a count past that is a lie.
    let body = vertices
        .checked_mul(per_vertex * scalar as u64)
        .and_then(|v| faces.checked_mul(12).and_then(|f| v.checked_add(f)))
        .filter(|&b| b <= 1032 * stream.len() as u64 + 64)
        .ok_or_else(|| {
            fail(format!(
                "mesh {index} claims {vertices} vertices and {faces} faces, more than its {} \
                 compressed bytes can hold",
                stream.len()
            ))
        })?;
    let total = at + body as usize;
    let raw = inflate(stream, total).map_err(&fail)?;
    if raw.len() < total {
        return Err(fail(format!(
            "mesh {index} ends after {} of its {total} bytes",
            raw.len()
        )));
    }
    let v = vertices as usize;
    let mut read = |k: usize| -> Result<Vec<f64>> {
        let len = v * k;
        let mut out = Vec::with_capacity(len);
        for i in 0..len {
            let x = if scalar == 8 {
                f64::from_le_bytes(raw[at + 8 * i..at + 8 * i + 8].try_into().unwrap_or([0; 8]))
            } else {
                f32::from_le_bytes(raw[at + 4 * i..at + 4 * i + 4].try_into().unwrap_or([0; 4]))
                    as f64
            };
            if !x.is_finite() {
                return Err(fail(format!(
                    "mesh {index} holds a value that is not finite"
                )));
            }
            out.push(x);
        }
        at += len * scalar;
        Ok(out)
    };
    let p = read(3)?;
    let normals = if flags & HAS_NORMALS != 0 {
        read(3)?
    } else {
        Vec::new()
    };
    let uvs = if flags & HAS_TEXCOORDS != 0 {
        read(2)?
    } else {
        Vec::new()
    };
    if flags & HAS_COLORS != 0 {
        read(3)?;
    }
    let mut mesh = MeshData {
        positions: p
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect(),
        ..MeshData::default()
    };
    mesh.triangles.reserve(faces as usize);
    for f in 0..faces as usize {
        let mut t = [0u32; 3];
        for (c, x) in t.iter_mut().enumerate() {
            let o = at + 12 * f + 4 * c;
            *x = u32::from_le_bytes(raw[o..o + 4].try_into().unwrap_or([0; 4]));
            if *x as usize >= v {
                return Err(fail(format!(
                    "mesh {index}'s face {f} refers to vertex {x}, but there are {v}"
                )));
            }
        }
        mesh.triangles.push(t);
    }
    if mesh.triangles.is_empty() {
        return Err(fail(format!("mesh {index} has no faces")));
    }
    if !normals.is_empty() {
        mesh.normals = normals
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect();
        mesh.normal_triangles = mesh.triangles.iter().map(|&t| Some(t)).collect();
    }
    if !uvs.is_empty() {
        mesh.uvs = uvs
            .chunks_exact(2)
            .map(|c| DVec2::new(c[0], c[1]))
            .collect();
        mesh.uv_triangles = mesh.triangles.iter().map(|&t| Some(t)).collect();
    }
    crate::geometry::mesh::weld_positions(&mut mesh);
    Ok(mesh)
}

/// Up to `limit` bytes of the zlib stream `data` (fewer where it ends).
fn inflate(data: &[u8], limit: usize) -> std::result::Result<Vec<u8>, String> {
    use miniz_oxide::inflate::{decompress_to_vec_zlib_with_limit, TINFLStatus};
    match decompress_to_vec_zlib_with_limit(data, limit) {
        Ok(v) => Ok(v),
        Err(e) if e.status == TINFLStatus::HasMoreOutput => Ok(e.output),
        Err(e) => Err(format!(
            "the mesh's zlib stream is corrupt ({:?})",
            e.status
        )),
    }
}
