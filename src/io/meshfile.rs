//! Mesh files → [`MeshData`]: the reader chosen by extension (OBJ in
//! [`crate::io::obj`], glTF in [`crate::io::gltf_mesh`], PLY in
//! [`crate::io::ply`]), and what they share.
//!
//! What is read follows the "Meshes" section of the scene format: all of a
//! file's triangles form one mesh, positions are welded (exactly equal
//! positions become one index, so topology survives uv and normal seams),
//! and uvs and normals stay face-varying. No input can make a reader panic.
//!
//! Positions no triangle uses are dropped (e.g. the Stanford bunny's
//! unreferenced `v` lines).

use crate::error::{Error, Result};
use crate::geometry::mesh::MeshData;
use std::path::Path;

/// Load a mesh file, choosing the reader by extension (`.obj`, `.ply`,
/// `.gltf`, `.glb`).
pub fn load_mesh(path: &Path) -> Result<MeshData> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("obj") => crate::io::obj::load_obj(path),
        Some("gltf") | Some("glb") => crate::io::gltf_mesh::load_gltf(path),
        Some("ply") => crate::io::ply::load_ply(path, &read_file(path)?),
        _ => Err(Error::input(
            "unsupported mesh file type: expected a .obj, .ply, .gltf or .glb file",
        )
        .in_file(path)),
    }
}

pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    read_regular_file(path)
        .map_err(|e| Error::input(format!("cannot read mesh file: {e}")).in_file(path))
}

pub use crate::files::{read_regular_file, MAX_FILE_BYTES};
pub use crate::geometry::mesh::weld_positions;

/// Empty the uv (normal) arrays when no triangle has uvs (normals), as
/// [`MeshData`] documents.
pub(crate) fn drop_absent_attributes(mesh: &mut MeshData) {
    if mesh.uv_triangles.iter().all(Option::is_none) {
        mesh.uvs.clear();
        mesh.uv_triangles.clear();
    }
    if mesh.normal_triangles.iter().all(Option::is_none) {
        mesh.normals.clear();
        mesh.normal_triangles.clear();
    }
}
