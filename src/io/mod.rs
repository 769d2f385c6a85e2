//! Reading meshes and images, writing images.

pub mod files;
pub mod film_exr;
pub mod geometry_cache;
pub mod gltf_mesh;
pub mod image;
pub mod meshfile;
pub mod mitsuba;
pub mod obj;
pub mod output;
pub mod ply;
pub mod serialized;
