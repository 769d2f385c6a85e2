//! The render-time scene: f32, in the well-conditioned render frame, with
//! flat geometry in BVH order. Built by `build`, read by the
//! integrators.

use crate::accel::{Bvh, Hit, Scratch};
use crate::camera::Camera;
use crate::geometry::differentials::shading_normal_partials;
use crate::geometry::primitive::Primitive;
use crate::geometry::triangle::{triangle_geometry, triangle_point};
use crate::geometry::{Ray, SurfaceInteraction};
use crate::light::{LightSet, LightTracer};
use crate::material::{Material, MipMap};
use crate::scene::description::RenderSettings;
use glam::{DVec3, Vec2, Vec3};

/// The map from scene coordinates to the render frame:
/// `render = (scene − center) · scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderFrame {
    pub center: DVec3,
    pub scale: f64,
}

impl RenderFrame {
    pub fn to_render(&self, p: DVec3) -> DVec3 {
        (p - self.center) * self.scale
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    pub name: String,
    pub material: u32,
    /// Radiance emitted from the front side.
    pub emission: Option<Vec3>,
    /// Index in `LightSet::lights` when the shape is a light.
    pub light: Option<u32>,
    /// Its material is black from behind (`MaterialDesc::Diffuse::one_sided`):
    /// a ray that meets the back of its shading normal ends there.
    pub one_sided: bool,
}

/// A triangle mesh in the render frame, with face-varying attributes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub shape: u32,
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub uvs: Vec<Vec2>,
    pub uv_triangles: Vec<Option<[u32; 3]>>,
    /// Unit shading normals; empty for flat shading.
    pub normals: Vec<Vec3>,
    pub normal_triangles: Vec<Option<[u32; 3]>>,
    /// Whether a hit with ray differentials needs ∂p/∂u, ∂p/∂v, ∂n/∂u and
    /// ∂n/∂v here: its material filters a texture or may bounce a ray
    /// specularly (which carries the differentials on). Elsewhere the
    /// differentials end at the hit unused.
    pub partials: bool,
    /// Whether every hit needs ∂p/∂u, with differentials or without: its
    /// material is anisotropic, and the shading frame follows ∂p/∂u.
    pub tangents: bool,
}

pub struct Scene {
    pub settings: RenderSettings,
    pub frame: RenderFrame,
    pub camera: Camera,
    pub materials: Vec<Material>,
    pub images: Vec<MipMap>,
    pub shapes: Vec<Shape>,
    pub meshes: Vec<Mesh>,
    pub bvh: Bvh,
    pub lights: LightSet,
    /// Index of the environment in `lights`, if any.
    pub environment: Option<u32>,
    /// Whether any material evaluates a texture (then uv is needed).
    pub has_textures: bool,
    /// Whether camera rays carry differentials (a footprint filter with a
    /// texture to filter, or the footprint AOV); then triangle hits also
    /// compute their shading normal's derivatives.
    pub differentials: bool,
    /// The film steps of the offset rays along x and y, in pixels: the
    /// sides of a sample's film cell.
    pub differential_step: Vec2,
    /// Whether hits need uv and ∂p/∂u, ∂p/∂v (textures, differentials, the
    /// uv AOV, an anisotropic material's shading frame); without, sphere
    /// hits skip their parametrization.
    pub parametric: bool,
    /// Light tracing for the paths it takes from the path tracer, where
    /// the scene has any (`integrator::light_tracing`).
    pub light_tracer: Option<LightTracer>,
    /// Whether the geometry came from a geometry cache
    /// (`build::geometry_cache`) instead of being built.
    pub geometry_cached: bool,
}

impl Scene {
    /// The closest hit along `ray`, with its full surface interaction.
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceInteraction> {
        self.intersect_for(ray, self.differentials)
    }

    /// The closest hit along `ray`; a triangle's partial derivatives (∂p/∂u,
    /// ∂p/∂v, ∂n/∂u, ∂n/∂v) only with `differentials`, for a ray that
    /// carries them (the rest of the interaction is the same either way).
    pub fn intersect_for(&self, ray: &Ray, differentials: bool) -> Option<SurfaceInteraction> {
        let hit = self.bvh.intersect(ray)?;
        Some(self.interaction_for(ray, &hit, differentials))
    }

    /// The surface interaction of `hit`, the closest hit of `ray` (as
    /// `intersect_for` gives it). Inlined: returned through memory, its
    /// fields were read back in other widths than they were written, and
    /// each read waited for the stores (docs/performance.md, "The wavefront and SIMD lanes").
    #[inline(always)]
    pub fn interaction_for(&self, ray: &Ray, hit: &Hit, differentials: bool) -> SurfaceInteraction {
        self.interaction(
            ray,
            &self.bvh.primitives[hit.primitive as usize],
            hit.local.t,
            hit.local.b,
            differentials && self.differentials,
        )
    }

    pub fn occluded(&self, ray: &Ray) -> bool {
        self.bvh.occluded(ray)
    }

    /// Whether a shape that emits nothing lies in (0, ray.t_max): the
    /// camera's view under `hide_emitters`, which sees through emitters.
    pub fn occluded_by_non_emitters(&self, ray: &Ray) -> bool {
        let mut r = *ray;
        while let Some(hit) = self.bvh.intersect(&r) {
            let si = self.interaction_for(&r, &hit, false);
            if self.shapes[si.shape as usize].emission.is_none() {
                return true;
            }
            let origin = crate::geometry::offset_ray_origin(si.p, si.p_error, si.n, r.direction);
            let left = r.t_max - (origin - r.origin).length();
            if !(left > 0.0) {
                return false;
            }
            r = Ray::new(origin, r.direction, left);
        }
        false
    }

    /// Whether anything but primitive `skip` lies in (0, ray.t_max).
    pub fn occluded_except(&self, ray: &Ray, skip: u32) -> bool {
        self.bvh.occluded_except(ray, skip)
    }

    /// `occluded_except` in the caller's traversal memory.
    pub fn occluded_except_in(&self, ray: &Ray, skip: u32, scratch: &mut Scratch) -> bool {
        self.bvh.occluded_except_in(ray, skip, scratch)
    }

    #[inline(always)]
    fn interaction(
        &self,
        ray: &Ray,
        prim: &Primitive,
        t: f32,
        b: [f32; 3],
        partials: bool,
    ) -> SurfaceInteraction {
        match *prim {
            Primitive::Sphere { sphere, shape } => sphere
                .geometry_at(ray, t, self.parametric)
                .interaction(t, shape),
            Primitive::Disk { disk, shape } => disk
                .geometry_at(ray, t, self.parametric)
                .interaction(t, shape),
            Primitive::Triangle { p, mesh, face } => {
                let m = &self.meshes[mesh as usize];
                let f = face as usize;
                // Without uvs, a triangle's corners get (0,0), (1,0), (0,1),
                // so uv = (b1, b2) as in Mitsuba.
                let uv = match m.uv_triangles.get(f).copied().flatten() {
                    Some(t) => [
                        m.uvs[t[0] as usize],
                        m.uvs[t[1] as usize],
                        m.uvs[t[2] as usize],
                    ],
                    None => [Vec2::ZERO, Vec2::X, Vec2::Y],
                };
                let partials = partials && m.partials;
                let g = if partials || m.tangents {
                    triangle_geometry(p, uv, b)
                } else {
                    triangle_point(p, uv, b)
                };
                let (mut dndu, mut dndv) = (Vec3::ZERO, Vec3::ZERO);
                let ns = match m.normal_triangles.get(f).copied().flatten() {
                    Some(t) => {
                        let nv = [
                            m.normals[t[0] as usize],
                            m.normals[t[1] as usize],
                            m.normals[t[2] as usize],
                        ];
                        let n = nv[0] * b[0] + nv[1] * b[1] + nv[2] * b[2];
                        let n = n.normalize_or_zero();
                        let flip = n.dot(g.n) < 0.0;
                        if partials && n != Vec3::ZERO {
                            let (du, dv) = shading_normal_partials(nv, uv, b);
                            (dndu, dndv) = if flip { (-du, -dv) } else { (du, dv) };
                        }
                        if n == Vec3::ZERO {
                            g.n
                        } else if flip {
                            -n
                        } else {
                            n
                        }
                    }
                    None => g.n,
                };
                SurfaceInteraction {
                    p: g.p,
                    p_error: g.p_error,
                    n: g.n,
                    ns,
                    uv: g.uv,
                    dpdu: g.dpdu,
                    dpdv: g.dpdv,
                    dndu,
                    dndv,
                    t,
                    shape: m.shape,
                }
            }
        }
    }
}
