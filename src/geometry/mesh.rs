//! A triangle mesh as loaded from a file or given inline, before any
//! transform: f64, indexed, with attributes kept face-varying so that the
//! topology (shared positions) survives uv and normal seams.

use glam::{DVec2, DVec3};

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
