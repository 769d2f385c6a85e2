//! limn: a small, physically based path tracer.
//!
//! The pipeline runs one way: scene file → [`scene::description`] (validated
//! serde types) → [`scene::build`] (meshes, transforms, the numeric frame) →
//! [`accel`] (BVH) → [`integrator`] over the camera's tiles → [`render::film`]
//! → image files in [`io`].
//!
//! The API for programs that render: [`scene::load_scene`] (or
//! [`scene::parse_scene_str`]), [`scene::build_scene`], [`render::render`]
//! or [`render::render_request`], then [`io::output`] or the film's
//! `develop()`; [`compare`] and [`merge`] work on the images and pieces.
//! The other modules are public so that tests and benches can enter the
//! pipeline at any stage (a BSDF, a BVH, a sampler), from the bottom up:
//! [`settings`] and [`sampling`]; [`geometry`], [`camera`] and
//! [`subdivision`]; [`accel`], [`material`] and [`light`]; [`integrator`].

// `!(x > 0.0)` is how this code says "not positive, or NaN": the negated
// comparison is deliberate wherever it appears.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
pub mod io;
pub mod scene;
pub mod settings;

pub use error::{Error, ErrorKind, Result};
pub mod accel;
pub mod camera;
pub mod compare;
pub mod geometry;
pub mod integrator;
pub mod light;
pub mod material;
pub mod merge;
pub mod render;
pub mod sampling;
pub mod subdivision;
pub mod tuning;
