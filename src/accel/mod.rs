//! The BVH over all primitives, triangles, spheres and disks together.

pub mod bvh;
pub mod collapse;
pub mod leaf;
pub mod node;

pub use bvh::{BuildPhases, Bvh, BvhStats, Hit, Scratch};
pub use node::{NodeRay, NodeTest, WideNode};
