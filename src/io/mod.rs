//! Reading meshes and images, writing images.

pub mod film_exr;
pub mod gltf_mesh;
pub mod image;
pub mod meshfile;
pub mod obj;
pub mod output;
pub mod ply;
