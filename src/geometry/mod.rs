//! Rays, shapes and their intersection, surface interactions.

pub mod differentials;
pub mod disk;
pub mod floor;
pub mod frame;
pub mod interaction;
pub mod mesh;
pub mod primitive;
pub mod ray;
pub mod sphere;
pub mod triangle;
pub mod trig;

pub use differentials::{CameraCell, CellMap, RayDifferential, SurfaceDifferentials};
pub use frame::Frame;
pub use interaction::SurfaceInteraction;
pub use ray::{offset_ray_origin, Ray};
