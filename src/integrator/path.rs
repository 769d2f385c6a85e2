//! Unidirectional path tracing with emitter sampling and BSDF sampling
//! combined by the power heuristic. `max_depth` and `rr_depth` mean what
//! they mean in Mitsuba 3's `path` integrator: depth counts path vertices
//! after the camera, so 1 sees emitters only and 2 is direct lighting.

use super::RayCounts;
use crate::geometry::differentials::SpecularVertex;
use crate::geometry::{
    offset_ray_origin, Frame, Ray, RayDifferential, SurfaceDifferentials, SurfaceInteraction,
};
use crate::light::LightSample;
use crate::material::{Material, TexCoord};
use crate::render::sampler::Sampler;
use crate::scene::Scene;
use glam::Vec3;

fn power_heuristic(a: f32, b: f32) -> f32 {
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
struct PrevVertex {
    p: Vec3,
    bsdf_pdf: f32,
    delta: bool,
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

/// The radiance along `ray`. With differentials `rd` (a camera ray in a
/// scene that filters textures), textures at the first hit, and after each
/// specular bounce, are filtered over the footprint; a diffuse or rough
/// bounce spreads the path over far more than the footprint, so the
/// differentials are dropped there and later hits are point-sampled
/// (docs/textures.md).
pub fn li(
    scene: &Scene,
    mut ray: Ray,
    mut rd: Option<RayDifferential>,
    sampler: &mut Sampler,
    counts: &mut RayCounts,
) -> Vec3 {
    let settings = &scene.settings;
    let lights = &scene.lights;
    let mut result = Vec3::ZERO;
    let mut throughput = Vec3::ONE;
    let mut eta = 1.0f32;
    let mut depth: u32 = 0;
    let mut prev: Option<PrevVertex> = None;

    let mis = |prev: &Option<PrevVertex>, light_pdf: f32| match prev {
        Some(pv) if !pv.delta => power_heuristic(pv.bsdf_pdf, light_pdf),
        _ => 1.0,
    };

    loop {
        if depth > 0 {
            counts.bounce += 1;
        }
        let Some(si) = scene.intersect_for(&ray, rd.is_some()) else {
            if let Some(env) = scene.environment {
                let light_pdf = match &prev {
                    Some(pv) if !pv.delta => lights.pdf(env as usize, pv.p, Vec3::ZERO, Vec3::ZERO),
                    _ => 0.0,
                };
                result += throughput * scene.environment_radiance * mis(&prev, light_pdf);
            }
            break;
        };
        let shape = &scene.shapes[si.shape as usize];
        if let Some(e) = shape.emission {
            if si.n.dot(ray.direction) < 0.0 {
                let light_pdf = match (&prev, shape.light) {
                    (Some(pv), Some(l)) if !pv.delta => lights.pdf(l as usize, pv.p, si.p, si.n),
                    _ => 0.0,
                };
                result += throughput * e * mis(&prev, light_pdf);
            }
        }
        if settings.max_depth >= 0 && depth + 1 >= settings.max_depth as u32 {
            break;
        }

        let material = &scene.materials[shape.material as usize];
        // The footprint where a texture is filtered over it here; a
        // specular bounce (below) computes it if this did not.
        let footprint =
            |rd: &RayDifferential| SurfaceDifferentials::at_hit(rd, si.p, si.n, si.dpdu, si.dpdv);
        let sd = rd
            .as_ref()
            .filter(|_| material.uses_textures())
            .map(footprint);
        let tc = TexCoord {
            uv: si.uv,
            footprint: sd.map(|sd| (sd.duvdx, sd.duvdy)),
        };
        let bsdf = material.bsdf(&tc, &scene.images, settings.texture_filter);
        // Every BSDF here is isotropic, so the frame's rotation about the
        // normal does not matter: skip aligning it with dpdu.
        let frame = Frame::from_normal(si.ns);
        let wo = frame.to_local(-ray.direction);

        // Emitter sampling (the sampler's dimensions are taken either way, so
        // each bounce uses the same ones whatever the BSDF).
        let u_light = sampler.next_2d();
        if !bsdf.is_delta() {
            if let Some(ls) = lights.sample(si.p, u_light) {
                if ls.radiance.max_element() > 0.0 {
                    let wi = frame.to_local(ls.wi);
                    let f = bsdf.eval(wo, wi);
                    if f.max_element() > 0.0 {
                        counts.shadow += 1;
                        if !scene.occluded(&shadow_ray(&si, &ls)) {
                            let w = if ls.delta {
                                1.0
                            } else {
                                power_heuristic(ls.pdf, bsdf.pdf(wo, wi))
                            };
                            result += throughput * f * ls.radiance * (w / ls.pdf);
                        }
                    }
                }
            }
        }

        // BSDF sampling.
        let u_bsdf = sampler.next_2d();
        let Some(bs) = bsdf.sample(wo, u_bsdf) else {
            break;
        };
        let wi = frame.to_world(bs.wi);
        throughput *= bs.weight;
        eta *= bs.eta;
        let next = spawn_ray(&si, wi);
        rd = match &rd {
            Some(rd) if bs.delta => {
                let sd = sd.unwrap_or_else(|| footprint(rd));
                Some(specular_differential(&si, material, &ray, rd, &sd, &next))
            }
            _ => None,
        };
        ray = next;
        prev = Some(PrevVertex {
            p: si.p,
            bsdf_pdf: bs.pdf,
            delta: bs.delta,
        });
        depth += 1;

        let t_max = throughput.max_element();
        if !(t_max > 0.0) {
            break;
        }
        let u_rr = sampler.next_1d_if(depth >= settings.rr_depth);
        if depth >= settings.rr_depth {
            let q = (t_max * eta * eta).min(0.95);
            if u_rr >= q {
                break;
            }
            throughput /= q;
        }
    }
    result
}
