//! A triangle mesh as loaded from a file or given inline, before any
//! transform: f64, indexed, with attributes kept face-varying so that the
//! topology (shared positions) survives uv and normal seams.

use glam::{DVec2, DVec3};
use std::collections::HashMap;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Unique positions; vertices at the same position share one index.
    pub positions: Vec<DVec3>,
    /// Counter-clockwise triangles, indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates in the scene's convention ((0,0) bottom-left).
    pub uvs: Vec<DVec2>,
    /// Per triangle corner, indices into `uvs`; `None` where a triangle has
    /// no uvs. Empty when the mesh has no uvs at all.
    pub uv_triangles: Vec<Option<[u32; 3]>>,
    /// Vertex normals as the file gives them (not necessarily unit).
    pub normals: Vec<DVec3>,
    /// Per triangle corner, indices into `normals`; `None` where a triangle
    /// has no normals. Empty when the mesh has no normals at all.
    pub normal_triangles: Vec<Option<[u32; 3]>>,
}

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
