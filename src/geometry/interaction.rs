//! The full description of a ray's closest hit, computed once per hit.

use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceInteraction {
    pub p: Vec3,
    /// Absolute error bound of `p`, per axis; spawned rays offset by it.
    pub p_error: Vec3,
    /// Unit geometric normal on the surface's front side (outward for
    /// spheres, counter-clockwise winding for triangles).
    pub n: Vec3,
    /// Unit shading normal, on the same side as `n`.
    pub ns: Vec3,
    pub uv: Vec2,
    /// ∂p/∂u and ∂p/∂v: on triangles computed only when the scene uses
    /// differentials or the mesh's material is anisotropic (whose shading
    /// frame follows ∂p/∂u), zero otherwise.
    pub dpdu: Vec3,
    pub dpdv: Vec3,
    /// Derivatives of the shading normal `ns` along u and v: analytic on
    /// spheres; on smooth triangles from the vertex normals' interpolant,
    /// computed only when the scene uses differentials (zero otherwise
    /// and on flat triangles).
    pub dndu: Vec3,
    pub dndv: Vec3,
    /// Distance along the ray.
    pub t: f32,
    /// Index of the shape in the render scene.
    pub shape: u32,
}

/// The local geometry at a point of an analytic shape (a sphere or a disk),
/// before it becomes a [`SurfaceInteraction`] (whose shading normal is the
/// geometric one there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalGeometry {
    pub p: Vec3,
    pub p_error: Vec3,
    /// Unit normal on the front side (the side an area light emits to).
    pub n: Vec3,
    pub uv: Vec2,
    pub dpdu: Vec3,
    pub dpdv: Vec3,
    pub dndu: Vec3,
    pub dndv: Vec3,
}

impl LocalGeometry {
    /// Position, error bound and normal only, uv and partials zero.
    pub fn point(p: Vec3, p_error: Vec3, n: Vec3) -> Self {
        LocalGeometry {
            p,
            p_error,
            n,
            uv: Vec2::ZERO,
            dpdu: Vec3::ZERO,
            dpdv: Vec3::ZERO,
            dndu: Vec3::ZERO,
            dndv: Vec3::ZERO,
        }
    }

    /// The interaction of a hit at distance `t` on shape `shape`.
    pub fn interaction(self, t: f32, shape: u32) -> SurfaceInteraction {
        SurfaceInteraction {
            p: self.p,
            p_error: self.p_error,
            n: self.n,
            ns: self.n,
            uv: self.uv,
            dpdu: self.dpdu,
            dpdv: self.dpdv,
            dndu: self.dndu,
            dndv: self.dndv,
            t,
            shape,
        }
    }
}
