//! Reading meshes and images, writing images.

pub mod mesh;
pub mod meshfile;
