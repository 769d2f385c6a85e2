//! Reading meshes and images, writing images.

pub mod mesh;
pub mod meshfile;
pub mod image;
pub mod output;
