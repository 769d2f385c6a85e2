//! What the BVH holds: triangles, spheres and disks in one flat array.

use crate::geometry::disk::Disk;
use crate::geometry::sphere::Sphere;
use crate::geometry::triangle::{intersect_triangle_sheared, LazySheared};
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
    Disk {
        disk: Disk,
        shape: u32,
    },
}

/// Local coordinates of a hit: distance and barycentrics (unused for spheres
/// and disks).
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
                // From the f64 centre and radius, widened by a few ulps so
                // the rounded box still contains the sphere.
                let c = sphere.center_f64();
                let r = sphere.radius_f64();
                let (lo, hi) = ((c - r).as_vec3(), (c + r).as_vec3());
                let pad = |v: Vec3| v.abs() * (2.0 * f32::EPSILON) + Vec3::splat(f32::MIN_POSITIVE);
                (lo - pad(lo), hi + pad(hi))
            }
            Primitive::Disk { disk, .. } => disk.bounds(),
        }
    }

    /// The shape an analytic primitive (sphere or disk) belongs to; None
    /// for a triangle, whose shape is its mesh's.
    pub fn analytic_shape(&self) -> Option<u32> {
        match *self {
            Primitive::Triangle { .. } => None,
            Primitive::Sphere { shape, .. } | Primitive::Disk { shape, .. } => Some(shape),
        }
    }

    /// Intersect with `ray`, whose watertight-test setup `sheared` makes
    /// (only a triangle asks for it).
    #[inline]
    pub fn intersect(&self, ray: &Ray, sheared: &mut LazySheared) -> Option<PrimitiveHit> {
        match self {
            Primitive::Triangle { p, .. } => {
                intersect_triangle_sheared(sheared.get(), ray.t_max, p[0], p[1], p[2])
                    .map(|h| PrimitiveHit { t: h.t, b: h.b })
            }
            Primitive::Sphere { sphere, .. } => sphere
                .intersect(ray)
                .map(|t| PrimitiveHit { t, b: [0.0; 3] }),
            Primitive::Disk { disk, .. } => {
                disk.intersect(ray).map(|t| PrimitiveHit { t, b: [0.0; 3] })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    /// A disk fits in the room a triangle takes: adding it costs the
    /// triangle-only scenes no memory.
    #[test]
    fn a_primitive_is_as_large_as_a_triangle() {
        assert_eq!(std::mem::size_of::<super::Primitive>(), 48);
    }
}
