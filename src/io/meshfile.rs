//! OBJ and glTF files → [`MeshData`].

use crate::error::{Error, Result};
use crate::io::mesh::MeshData;
use std::path::Path;

/// Load a mesh file, choosing the reader by extension (`.obj`, `.gltf`, `.glb`).
pub fn load_mesh(path: &Path) -> Result<MeshData> {
    Err(Error::input("mesh loading is not written yet").in_file(path))
}
