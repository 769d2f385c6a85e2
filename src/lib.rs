//! limn: a small, physically based path tracer.
//!
//! The pipeline runs one way: scene file → [`scene::description`] (validated
//! serde types) → [`scene::build`] (meshes, transforms, the numeric frame) →
//! [`accel`] (BVH) → [`integrator`] over the camera's tiles → [`render::film`]
//! → image files in [`io`].

pub mod error;
pub mod io;
pub mod scene;

pub use error::{Error, ErrorKind, Result};
