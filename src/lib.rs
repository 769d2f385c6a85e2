//! limn: a small, physically based path tracer.
//!
//! The pipeline runs one way: scene file → [`scene`] (the validated
//! description) → [`build`] (meshes read and subdivided, the numeric
//! frame, the BVH: the [`world`]) → [`integrator`] over the camera's tiles
//! in [`render`] → the film → image files in [`io`].
//!
//! The API for programs that render, re-exported here: [`load_scene`] (or
//! [`scene::parse_scene_str`]), [`build_scene`], [`render()`] or
//! [`render_request`], then [`io::output`] or the film's `develop()`;
//! [`compare`] and [`merge`] work on the images and pieces.
//!
//! The stages are public modules so that tests and benches can enter the
//! pipeline at any of them (a BSDF, a BVH, a sampler). From the bottom up,
//! each importing only from the layers below it:
//!
//! 1. [`error`], [`settings`], [`tuning`], [`files`], [`prefetch`];
//! 2. [`sampling`], [`geometry`], [`camera`], [`subdivision`];
//! 3. [`scene`] (the file and what it means);
//! 4. [`accel`], [`material`], [`light`];
//! 5. [`world`] (the built scene the integrators read);
//! 6. [`integrator`], then [`render`] (tiles, film);
//! 7. [`io`] (meshes and images read, images and films written);
//! 8. [`build`] (the world from a description, its cache, the Mitsuba
//!    exporter), [`compare`], [`merge`].

// `!(x > 0.0)` is how this code says "not positive, or NaN": the negated
// comparison is deliberate wherever it appears.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
pub mod files;
pub mod prefetch;
pub mod settings;
pub mod tuning;

pub mod camera;
pub mod geometry;
pub mod sampling;
pub mod subdivision;

pub mod scene;

pub mod accel;
pub mod light;
pub mod material;

pub mod world;

pub mod integrator;
pub mod render;

pub mod io;

pub mod build;
pub mod compare;
pub mod merge;

pub use build::build_scene;
pub use error::{Error, ErrorKind, Result};
pub use render::{render, render_request};
pub use scene::{load_scene, SceneDescription};
pub use world::Scene;
