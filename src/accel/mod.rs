//! The BVH over all primitives, spheres and triangles together.

pub mod bvh;
pub mod leaf;

pub use bvh::{BuildPhases, Bvh, BvhStats, Hit, NodeTest};
