//! Unidirectional path tracing with emitter sampling and BSDF sampling
//! combined by the power heuristic. `max_depth` and `rr_depth` mean what
//! they mean in Mitsuba 3's `path` integrator: depth counts path vertices
//! after the camera, so 1 sees emitters only and 2 is direct lighting.

use super::RayCounts;
use crate::accel::Scratch;
use crate::geometry::differentials::SpecularVertex;
use crate::geometry::{
    offset_ray_origin, CellMap, Frame, Ray, RayDifferential, SurfaceDifferentials,
    SurfaceInteraction,
};
use crate::light::{Emitter, ImportanceSum, LightSample, LightSampleContext, NO_PRIMITIVE};
use crate::material::checker::EXACT_CELL_BEND;
use crate::material::{Bsdf, Material, TexCoord, Texture};
use crate::sampling::sampler::Sampler;
use crate::settings::TextureFilter;
use crate::world::Scene;
use glam::{Vec2, Vec3};

#[inline(always)]
pub(super) fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2.is_infinite() {
        return 1.0;
    }
    if a2 + b2 == 0.0 {
        return 0.0;
    }
    a2 / (a2 + b2)
}

/// The vertex a BSDF-sampled ray left from, for weighting an emitter it hits.
#[derive(Clone, Copy, Debug)]
struct PrevVertex {
    /// The vertex as emitter sampling saw it, for the density with which
    /// it would have chosen a light the BSDF's ray hit.
    ctx: LightSampleContext,
    /// The lights' importance sum at `ctx`, from its light choice.
    importance_sum: ImportanceSum,
    bsdf_pdf: f32,
    delta: bool,
    /// The path so far is the camera, a smooth first hit and delta
    /// vertices only (this one among them, when `delta`): an emitter it
    /// hits next completes a light-traced path (`light_tracing`).
    light_traced: bool,
}

/// `ns` turned to the side a ray along `d` arrives from.
#[inline(always)]
fn facing(ns: Vec3, d: Vec3) -> Vec3 {
    if ns.dot(d) > 0.0 {
        -ns
    } else {
        ns
    }
}

/// The hit `si` of a ray along `d` as emitter sampling sees it: every
/// BSDF with a smooth lobe here reflects only, to the side the ray came
/// from (about the shading normal, as `Bsdf::eval` measures it).
#[inline(always)]
fn light_context(si: &SurfaceInteraction, d: Vec3) -> LightSampleContext {
    LightSampleContext::new(si.p, facing(si.ns, d))
}

/// The frame `bsdf` is evaluated in at `si`: about the shading normal,
/// its s axis along ∂p/∂u (projected onto the shading plane, as Mitsuba 3
/// builds its shading frame) where the BSDF is anisotropic. An isotropic
/// BSDF does not see the frame's turn about the normal, so there the
/// frame is the normal's alone, which needs no ∂p/∂u.
#[inline(always)]
pub(super) fn shading_frame(si: &SurfaceInteraction, bsdf: &Bsdf) -> Frame {
    if bsdf.is_anisotropic() {
        Frame::from_normal_and_tangent(si.ns, si.dpdu)
    } else {
        Frame::from_normal(si.ns)
    }
}

/// The exact map of a camera ray's film cell onto the surface at its hit
/// `si`, where the `box` filter reads it (`CellMap::through_camera`): for
/// an image always, for a checkerboard where the map is far enough from
/// affine to change its average (`checker::EXACT_CELL_BEND`); elsewhere a
/// checkerboard's first-order footprint is the same to second order.
#[inline]
pub(super) fn film_cell(
    filter: TextureFilter,
    material: &Material,
    ray: &Ray,
    rd: &RayDifferential,
    si: &SurfaceInteraction,
) -> Option<CellMap> {
    let cell = rd
        .camera
        .as_ref()
        .filter(|_| filter == TextureFilter::Box)?;
    if matches!(material.texture(), Some(Texture::Checkerboard { .. }))
        && !(cell.bend(rd.centre, ray.direction, si.n) >= EXACT_CELL_BEND)
    {
        return None;
    }
    CellMap::through_camera(
        cell,
        rd.centre,
        ray.origin,
        ray.direction,
        si.p,
        si.n,
        si.dpdu,
        si.dpdv,
    )
}

/// A ray from the surface toward `wi`, starting off the surface by its
/// error bound.
pub fn spawn_ray(si: &SurfaceInteraction, wi: Vec3) -> Ray {
    Ray::new(
        offset_ray_origin(si.p, si.p_error, si.n, wi),
        wi,
        f32::INFINITY,
    )
}

/// A shadow ray from the surface to a light sample, ending short of the
/// light by the light point's own error bound.
pub fn shadow_ray(si: &SurfaceInteraction, ls: &LightSample) -> Ray {
    let origin = offset_ray_origin(si.p, si.p_error, si.n, ls.wi);
    match ls.target {
        None => Ray::new(origin, ls.wi, f32::INFINITY),
        Some(lp) => {
            let target = if lp.n == Vec3::ZERO {
                lp.p
            } else {
                offset_ray_origin(lp.p, lp.p_error, lp.n, origin - lp.p)
            };
            let d = target - origin;
            let dist = d.length();
            Ray::new(origin, d / dist, dist * (1.0 - 4.0 * f32::EPSILON))
        }
    }
}

/// The offset rays after a specular bounce at `si` (off `material`) of
/// `ray` into the spawned ray `next`.
fn specular_differential(
    si: &SurfaceInteraction,
    material: &Material,
    ray: &Ray,
    rd: &RayDifferential,
    sd: &SurfaceDifferentials,
    next: &Ray,
) -> RayDifferential {
    let v = SpecularVertex {
        origin: next.origin,
        d: ray.direction,
        ns: si.ns,
        dndu: si.dndu,
        dndv: si.dndv,
    };
    let (cos_in, cos_out) = (ray.direction.dot(si.ns), next.direction.dot(si.ns));
    if cos_in * cos_out < 0.0 {
        return v.reflect(rd, sd, next.direction);
    }
    // Transmission: the ratio of indices, incident over transmitted
    // (`eta` is inside over outside, outside being where ns points).
    let eta = match material {
        Material::Dielectric { eta } if cos_in < 0.0 => 1.0 / *eta,
        Material::Dielectric { eta } => *eta,
        _ => 1.0,
    };
    v.refract(rd, sd, next.direction, eta)
}

/// A path between two of its vertices: the ray to trace next and what
/// the rest of the path needs of the vertices before.
///
/// In declaration order (`repr(C)`), so that the ray, which the camera
/// group hands over, is a field of its own: in Rust's order it followed
/// `prev`'s padding, and a new path's ray was copied together with those
/// bytes, through a store-forwarding stall (docs/performance.md,
/// "The wavefront and SIMD lanes").
#[derive(Clone, Debug)]
#[repr(C)]
pub struct PathState {
    pub ray: Ray,
    /// The ray's differentials (a camera ray in a scene that filters
    /// textures, or its specular continuation).
    pub rd: Option<RayDifferential>,
    pub sampler: Sampler,
    /// The radiance gathered so far.
    pub result: Vec3,
    pub(super) throughput: Vec3,
    pub(super) eta: f32,
    pub(super) depth: u32,
    prev: Option<PrevVertex>,
    /// The importance sum of the current vertex's light choice, for the
    /// `PrevVertex` it becomes.
    importance_sum: ImportanceSum,
}

/// A vertex between [`PathState::begin_vertex`] and
/// [`PathState::finish_vertex`].
#[derive(Clone, Debug)]
pub struct Shading<'m> {
    pub si: SurfaceInteraction,
    pub bsdf: Bsdf<'m>,
    /// The footprint of the ray's differentials, where a texture here was
    /// filtered over it.
    sd: Option<SurfaceDifferentials>,
    /// The light chosen for the emitter sample (`Emitter::None` where the
    /// BSDF is a delta).
    pub light: Emitter,
    pub u_bsdf: Vec2,
    /// Russian roulette's number (0 where the depth does not play it).
    pub u_rr: f32,
}

impl<'m> Shading<'m> {
    /// A vertex at `si` with BSDF `bsdf` and no texture footprint (for
    /// tests of `finish_vertex` and its lanes on chosen inputs).
    pub fn new(
        si: SurfaceInteraction,
        bsdf: Bsdf<'m>,
        light: Emitter,
        u_bsdf: Vec2,
        u_rr: f32,
    ) -> Self {
        Shading {
            si,
            bsdf,
            sd: None,
            light,
            u_bsdf,
            u_rr,
        }
    }
}

/// An emitter sample's share of a path's radiance, due when `ray` (to the
/// light) is unoccluded.
#[derive(Clone, Copy, Debug)]
pub struct ShadowTest {
    pub ray: Ray,
    pub contribution: Vec3,
    /// The BVH primitive the ray ends on (`NO_PRIMITIVE`: none), which it
    /// need not test (`LightPoint::primitive`).
    pub skip: u32,
}

impl PathState {
    pub fn new(ray: Ray, rd: Option<RayDifferential>, sampler: Sampler) -> Self {
        PathState {
            ray,
            rd,
            sampler,
            result: Vec3::ZERO,
            throughput: Vec3::ONE,
            eta: 1.0,
            depth: 0,
            prev: None,
            importance_sum: ImportanceSum(0.0),
        }
    }

    /// The vertex at `si`, the closest hit of `self.ray` (None: the ray left
    /// the scene): counts the ray, adds the emission it found, samples an
    /// emitter (returned as its shadow test: the caller passes it to
    /// `add_if_unoccluded` before the next vertex) and the BSDF, and sets
    /// `ray` to the continuation. False when the path ends here.
    pub fn vertex(
        &mut self,
        scene: &Scene,
        si: Option<SurfaceInteraction>,
        counts: &mut RayCounts,
    ) -> (Option<ShadowTest>, bool) {
        match self.begin_vertex(scene, si, counts) {
            Some(sh) => self.finish_vertex(scene, &sh, counts),
            None => (None, false),
        }
    }

    /// The first half of [`vertex`](Self::vertex): the ray's count, the
    /// emission it found, the depth limit, the BSDF there, the light chosen
    /// for the emitter sample (for a light's triangles the triangle; the
    /// point on it is `finish_vertex`'s) and every random number the rest of
    /// the vertex uses. None when the path ends here.
    #[inline(always)]
    pub fn begin_vertex<'s>(
        &mut self,
        scene: &'s Scene,
        si: Option<SurfaceInteraction>,
        counts: &mut RayCounts,
    ) -> Option<Shading<'s>> {
        if self.depth == 0 && scene.settings.hide_emitters {
            return self.begin_camera_vertex_past_emitters(scene, si, counts);
        }
        self.begin_vertex_at(scene, si, counts)
    }

    /// `hide_emitters`' first vertex: the camera ray goes on through every
    /// emitting shape it meets (as Mitsuba's `skip_area_emitters` does),
    /// and adds nothing if it then meets nothing (the environment is not
    /// seen directly either). Out of line: the common path stays as it is.
    #[cold]
    #[inline(never)]
    fn begin_camera_vertex_past_emitters<'s>(
        &mut self,
        scene: &'s Scene,
        mut si: Option<SurfaceInteraction>,
        counts: &mut RayCounts,
    ) -> Option<Shading<'s>> {
        while let Some(s) = si.filter(|s| scene.shapes[s.shape as usize].emission.is_some()) {
            counts.bounce += 1;
            si = scene.intersect_for(&spawn_ray(&s, self.ray.direction), self.rd.is_some());
        }
        si?;
        self.begin_vertex_at(scene, si, counts)
    }

    #[inline(always)]
    fn begin_vertex_at<'s>(
        &mut self,
        scene: &'s Scene,
        si: Option<SurfaceInteraction>,
        counts: &mut RayCounts,
    ) -> Option<Shading<'s>> {
        // The camera ray is counted where it is made.
        if self.depth > 0 {
            counts.bounce += 1;
        }
        let settings = &scene.settings;
        let lights = &scene.lights;
        let mis = |prev: &Option<PrevVertex>, light_pdf: f32| match prev {
            Some(pv) if !pv.delta => power_heuristic(pv.bsdf_pdf, light_pdf),
            _ => 1.0,
        };
        let ray = self.ray;
        let Some(si) = si else {
            if let Some(env) = scene.environment {
                let light_pdf = match &self.prev {
                    Some(pv) if !pv.delta => lights.pdf_given(
                        env as usize,
                        &pv.ctx,
                        pv.importance_sum,
                        ray.direction,
                        Vec3::ZERO,
                    ),
                    _ => 0.0,
                };
                let radiance = lights.lights[env as usize].environment_radiance(ray.direction);
                self.result += self.throughput * radiance * mis(&self.prev, light_pdf);
            }
            return None;
        };
        let shape = &scene.shapes[si.shape as usize];
        if let Some(e) = shape.emission {
            if si.n.dot(ray.direction) < 0.0 {
                let light_pdf = match (&self.prev, shape.light) {
                    (Some(pv), Some(l)) if !pv.delta => {
                        lights.pdf_given(l as usize, &pv.ctx, pv.importance_sum, si.p, si.n)
                    }
                    _ => 0.0,
                };
                // The light tracer counts this path where it runs.
                let traced = scene.light_tracer.is_some()
                    && self.prev.is_some_and(|pv| pv.delta && pv.light_traced);
                if !traced {
                    self.result += self.throughput * e * mis(&self.prev, light_pdf);
                }
            }
        }
        if settings.max_depth >= 0 && self.depth + 1 >= settings.max_depth as u32 {
            return None;
        }
        if shape.one_sided && si.ns.dot(ray.direction) >= 0.0 {
            return None;
        }

        let material = &scene.materials[shape.material as usize];
        // The footprint where a texture is filtered over it here; a
        // specular bounce (`finish_vertex`) computes it if this did not.
        let sd = self
            .rd
            .as_ref()
            .filter(|_| material.uses_textures())
            .map(|rd| SurfaceDifferentials::at_hit(rd, si.p, si.n, si.dpdu, si.dpdv));
        // The footprint is the sample's film cell, about the cell's centre.
        let tc = match (&sd, &self.rd) {
            (Some(sd), Some(rd)) => TexCoord::over(si.uv, sd, rd.centre).with_cell(film_cell(
                settings.texture_filter,
                material,
                &ray,
                rd,
                &si,
            )),
            _ => TexCoord::point(si.uv),
        };
        let bsdf = material.bsdf(&tc, &scene.images, settings.texture_filter);

        // The vertex's numbers are those of its depth, whatever the path
        // did before (`Sampler::vertex_2d`): the light sample stratified
        // together with the draw that led here, the BSDF sample with the
        // next vertex's light sample.
        let (u_light, u_bsdf) = self.sampler.vertex_2d(self.depth);
        let light = if bsdf.is_delta() {
            self.importance_sum = ImportanceSum(0.0);
            Emitter::None
        } else {
            let (light, sum) = lights.choose(&light_context(&si, ray.direction), u_light);
            self.importance_sum = sum;
            light
        };
        let u_rr = if self.depth + 1 >= settings.rr_depth {
            self.sampler.rr_1d(self.depth)
        } else {
            0.0
        };
        Some(Shading {
            si,
            bsdf,
            sd,
            light,
            u_bsdf,
            u_rr,
        })
    }

    /// The second half of [`vertex`](Self::vertex): the emitter sample's
    /// shadow test, the BSDF sample, the continuation ray and Russian
    /// roulette.
    #[inline]
    pub fn finish_vertex(
        &mut self,
        scene: &Scene,
        sh: &Shading,
        counts: &mut RayCounts,
    ) -> (Option<ShadowTest>, bool) {
        let (si, bsdf) = (&sh.si, &sh.bsdf);
        let ray = self.ray;
        let frame = shading_frame(si, bsdf);
        let wo = frame.to_local(-ray.direction);

        let mut shadow = None;
        let light = sh.light.sample(si.p);
        if let Some(ls) = light.filter(|ls| ls.radiance.max_element() > 0.0) {
            let wi = frame.to_local(ls.wi);
            let f = bsdf.eval(wo, wi);
            if f.max_element() > 0.0 {
                counts.shadow += 1;
                let w = if ls.delta {
                    1.0
                } else {
                    power_heuristic(ls.pdf, bsdf.pdf(wo, wi))
                };
                shadow = Some(ShadowTest {
                    ray: shadow_ray(si, &ls),
                    contribution: self.throughput * f * ls.radiance * (w / ls.pdf),
                    skip: ls.target.map_or(NO_PRIMITIVE, |t| t.primitive),
                });
            }
        }

        let Some(bs) = bsdf.sample(wo, sh.u_bsdf) else {
            return (shadow, false);
        };
        let wi = frame.to_world(bs.wi);
        self.throughput *= bs.weight;
        self.eta *= bs.eta;
        let next = spawn_ray(si, wi);
        self.rd = match &self.rd {
            Some(rd) if bs.delta => {
                let sd = sh.sd.unwrap_or_else(|| {
                    SurfaceDifferentials::at_hit(rd, si.p, si.n, si.dpdu, si.dpdv)
                });
                let material = &scene.materials[scene.shapes[si.shape as usize].material as usize];
                Some(specular_differential(si, material, &ray, rd, &sd, &next))
            }
            _ => None,
        };
        self.ray = next;
        // The light tracer goes on through BSDFs that are delta as a whole
        // only: a plastic's mirror lobe ends its chain.
        let light_traced = if bs.delta {
            bsdf.is_delta() && self.depth > 0 && self.prev.is_some_and(|pv| pv.light_traced)
        } else {
            self.depth == 0
        };
        self.prev = Some(PrevVertex {
            ctx: light_context(si, ray.direction),
            importance_sum: self.importance_sum,
            bsdf_pdf: bs.pdf,
            delta: bs.delta,
            light_traced,
        });
        self.depth += 1;

        let t_max = self.throughput.max_element();
        if !(t_max > 0.0) {
            return (shadow, false);
        }
        if self.depth >= scene.settings.rr_depth {
            let q = (t_max * self.eta * self.eta).min(0.95);
            if sh.u_rr >= q {
                return (shadow, false);
            }
            self.throughput /= q;
        }
        (shadow, true)
    }

    /// What `finish_vertex` leaves after a diffuse or rough conductor
    /// vertex at `p` that the path survives (`bsdf_lanes` computed the
    /// rest).
    pub(super) fn continue_smooth(
        &mut self,
        p: Vec3,
        ns: Vec3,
        next: Ray,
        throughput: Vec3,
        bsdf_pdf: f32,
    ) {
        let ctx = LightSampleContext::new(p, facing(ns, self.ray.direction));
        self.ray = next;
        self.rd = None;
        self.throughput = throughput;
        self.prev = Some(PrevVertex {
            ctx,
            importance_sum: self.importance_sum,
            bsdf_pdf,
            delta: false,
            light_traced: self.depth == 0,
        });
        self.depth += 1;
    }

    /// A shadow test's contribution, if its ray reaches the light.
    pub fn add_if_unoccluded(&mut self, scene: &Scene, st: &ShadowTest) {
        self.add_if_unoccluded_in(scene, st, &mut Scratch::default());
    }

    /// `add_if_unoccluded` in the caller's traversal memory.
    #[inline]
    pub fn add_if_unoccluded_in(&mut self, scene: &Scene, st: &ShadowTest, scratch: &mut Scratch) {
        if !scene.occluded_except_in(&st.ray, st.skip, scratch) {
            self.result += st.contribution;
        }
    }
}

/// The radiance along `ray`, one vertex after the other. With
/// differentials `rd` (a camera ray in a scene that filters textures),
/// textures at the first hit, and after each specular bounce, are filtered
/// over the footprint; a diffuse or rough bounce spreads the path over far
/// more than the footprint, so the differentials are dropped there and
/// later hits are point-sampled (docs/textures.md). The path's numbers
/// are indexed by its vertices (`Sampler::vertex_2d`); `sampler`'s
/// sequential draws are left as they were.
pub fn li(
    scene: &Scene,
    ray: Ray,
    rd: Option<RayDifferential>,
    sampler: &mut Sampler,
    counts: &mut RayCounts,
) -> Vec3 {
    let mut path = PathState::new(ray, rd, sampler.clone());
    loop {
        let si = scene.intersect_for(&path.ray, path.rd.is_some());
        let (shadow, more) = path.vertex(scene, si, counts);
        if let Some(st) = shadow {
            path.add_if_unoccluded(scene, &st);
        }
        if !more {
            break;
        }
    }
    *sampler = path.sampler;
    path.result
}
