//! What the BVH holds: triangles and spheres in one flat array.

use crate::geometry::sphere::Sphere;
use crate::geometry::triangle::{intersect_triangle_sheared, ShearedRay};
use crate::geometry::Ray;
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primitive {
    Triangle {
        p: [Vec3; 3],
        /// Index of the mesh in the render scene and of the face in it.
        mesh: u32,
        face: u32,
    },
    Sphere {
        sphere: Sphere,
        shape: u32,
    },
}

/// Local coordinates of a hit: distance and barycentrics (unused for spheres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimitiveHit {
    pub t: f32,
    pub b: [f32; 3],
}

impl Primitive {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            Primitive::Triangle { p, .. } => (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2])),
            Primitive::Sphere { sphere, .. } => {
                // Widen by a few ulps so the rounded box still contains the sphere.
                let r = Vec3::splat(sphere.radius) * (1.0 + 4.0 * f32::EPSILON)
                    + sphere.center.abs() * (4.0 * f32::EPSILON);
                (sphere.center - r, sphere.center + r)
            }
        }
    }

    /// Intersect with `ray`, whose watertight-test setup is `sheared`.
    #[inline]
    pub fn intersect(&self, ray: &Ray, sheared: &ShearedRay) -> Option<PrimitiveHit> {
        match self {
            Primitive::Triangle { p, .. } => {
                intersect_triangle_sheared(sheared, ray.t_max, p[0], p[1], p[2])
                    .map(|h| PrimitiveHit { t: h.t, b: h.b })
            }
            Primitive::Sphere { sphere, .. } => sphere
                .intersect(ray)
                .map(|t| PrimitiveHit { t, b: [0.0; 3] }),
        }
    }
}
