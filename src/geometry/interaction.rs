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
