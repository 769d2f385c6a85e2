//! Light tracing for one class of paths: light that leaves an area light,
//! passes only mirrors and glass (delta BSDFs), and lands on the surface a
//! camera ray hits first (E D S+ L, read from the eye: caustics seen
//! directly). The path tracer finds these paths only when a BSDF sample
//! from that surface happens to reach the light through the chain, which
//! is most of the noise where a small light is seen in a mirror or through
//! glass (60% of `scenes/materials.toml`'s error without it;
//! docs/tradeoff.md, "Light tracing"). A light path finds them from the other
//! end and connects its first smooth vertex to the eye.
//!
//! The two estimators split the paths between them: the path tracer drops
//! exactly the emitter hits of this class (`PathState` marks them) and the
//! light tracer counts exactly them, so there is no weighting between the
//! two and the image they add to is the path tracer's in expectation.
//!
//! Light paths belong to sample indices: sample index s of a render has
//! `paths_per_sample` light paths, each with its own hashed numbers
//! ([`Sampler::light_path`]), so pieces (sample ranges, crops), resumed
//! renders and any thread count give the same sums. A light path's
//! contribution goes to the film's `light` sums (`PixelSums`), one batch
//! per sample index.
//!
//! Emission is aimed at the delta shapes: a direction uniform in the cone
//! of the bounding sphere of one of them, chosen equally, with the
//! mixture's density. A path whose first hit is not a delta surface does
//! not belong to the class, so no direction that could start one is left
//! out.

use super::path::{shading_frame, spawn_ray};
use super::RayCounts;
use crate::geometry::{offset_ray_origin, Frame, Ray, SurfaceDifferentials};
use crate::light::{sample_triangle, sample_uniform_sphere, Light, LightTracer};
use crate::material::TexCoord;
use crate::sampling::filter::Filter;
use crate::sampling::sampler::Sampler;
use crate::world::Scene;
use glam::{DVec3, Vec2, Vec3};

/// 1.03 in a build with the `mutate-light-tracing` feature: every
/// connection to the eye 3% too bright, so tests/light_tracing.rs can show
/// that its agreement checks catch a real error in the light tracer.
const MUTATION: f64 = if cfg!(feature = "mutate-light-tracing") {
    1.03
} else {
    1.0
};

/// A light path's share of the image: its film position and the radiance
/// it adds there, before the filter spreads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSplat {
    pub film: Vec2,
    pub value: Vec3,
}

/// No chain is followed further than this, whatever `max_depth` says: a
/// path with more delta vertices than this in a row (total internal
/// reflection in a mesh can keep one) is lost.
const CHAIN_CAP: u32 = 1024;

impl LightTracer {
    /// Light path `path` of sample index `sample_index`: where it lands on
    /// the film and what it adds there (already divided by
    /// `paths_per_sample`; the caller drops a value that is not finite), if
    /// it belongs to the class and reaches the eye.
    pub fn trace(
        &self,
        scene: &Scene,
        sample_index: u32,
        path: u32,
        counts: &mut RayCounts,
    ) -> Option<LightSplat> {
        let s = &scene.settings;
        let mut u = Sampler::light_path(s.sampler, s.seed, sample_index, path);
        let (k, pmf) = self.choice.sample(u.next_1d());
        let u_point = u.next_2d();
        let u_choice = u.next_1d();
        let u_dir = u.next_2d();
        // A point on the light, uniform by area: position, error bound,
        // outward normal, 1 / area and the emitted radiance.
        let (p, p_error, n, pdf_area, emission) = match &scene.lights.lights[self.lights[k]] {
            Light::Sphere {
                sphere, emission, ..
            } => {
                let local = sample_uniform_sphere(u_point).as_dvec3() * sphere.radius_f64();
                let g = sphere.point_from_local(local);
                (g.p, g.p_error, g.n, 1.0 / sphere.area() as f64, *emission)
            }
            Light::Disk { disk, emission, .. } => {
                let (q, err) = disk.point(crate::material::bsdf::sample_concentric_disk(u_point));
                (q, err, disk.normal(), 1.0 / disk.area() as f64, *emission)
            }
            Light::Triangles {
                triangles,
                normals,
                areas,
                emission,
                ..
            } => {
                let (t, _, ux) = areas.sample_remapped(u_point.x);
                let tri = triangles[t];
                let b = sample_triangle(Vec2::new(ux, u_point.y));
                let q = tri[0] * b[0] + tri[1] * b[1] + tri[2] * b[2];
                let err = crate::geometry::ray::gamma(7)
                    * ((tri[0] * b[0]).abs() + (tri[1] * b[1]).abs() + (tri[2] * b[2]).abs());
                (q, err, normals[t], 1.0 / areas.total(), *emission)
            }
            _ => return None,
        };
        let pd = p.as_dvec3();
        let d64 = self.sample_direction(pd, u_choice, u_dir);
        let cos_l = d64.dot(n.as_dvec3());
        if !(cos_l > 0.0) {
            return None;
        }
        let pdf_dir = self.direction_pdf(pd, d64);
        if !(pdf_dir > 0.0) {
            return None;
        }
        let d = d64.as_vec3();
        let mut beta = emission * (cos_l / (pmf as f64 * pdf_area * pdf_dir)) as f32;
        let mut ray = Ray::new(offset_ray_origin(p, p_error, n, d), d, f32::INFINITY);
        let mut chain = 0u32;
        let mut chain_weight = 1.0f32;
        let (si, material) = loop {
            counts.light += 1;
            let si = scene.intersect(&ray)?;
            let shape = &scene.shapes[si.shape as usize];
            let material = &scene.materials[shape.material as usize];
            if !material.is_delta() {
                break (si, material);
            }
            if shape.one_sided && si.ns.dot(ray.direction) >= 0.0 {
                return None;
            }
            if self.max_chain.is_some_and(|m| chain >= m) || chain >= CHAIN_CAP {
                return None;
            }
            let tc = TexCoord::point(si.uv);
            let bsdf = material.bsdf(&tc, &scene.images, scene.settings.texture_filter);
            let frame = Frame::from_normal(si.ns);
            let wo_w = -ray.direction;
            let bs = bsdf.sample(frame.to_local(wo_w), u.next_2d())?;
            let wi_w = frame.to_world(bs.wi);
            // Light carries importance's adjoint: no compression of
            // radiance on refraction (the sample's 1/η² undone), and the
            // correction for shading normals that makes the light side see
            // the BSDF the path tracer sees (pbrt-v4's importance mode).
            let (ng, ns) = (si.n, si.ns);
            let shading = (wo_w.dot(ns) * wi_w.dot(ng)).abs() / (wo_w.dot(ng) * wi_w.dot(ns)).abs();
            let w = bs.weight * (bs.eta * bs.eta * shading);
            beta *= w;
            chain_weight *= w.max_element();
            chain += 1;
            if self.max_chain.is_none() && chain >= self.rr_depth {
                let q = chain_weight.min(0.95);
                if !(u.next_1d() < q) {
                    return None;
                }
                beta /= q;
                chain_weight /= q;
            }
            ray = spawn_ray(&si, wi_w);
        };
        if chain == 0 {
            return None;
        }
        // The first smooth vertex: connect it to the eye.
        let cam = &scene.camera;
        let (film, cos_cam, dist) = cam.project(si.p)?;
        let to_eye = (cam.eye_f64() - si.p.as_dvec3()) / dist;
        let we = to_eye.as_vec3();
        if scene.shapes[si.shape as usize].one_sided && we.dot(si.ns) <= 0.0 {
            return None;
        }
        let origin = offset_ray_origin(si.p, si.p_error, si.n, we);
        let shadow = Ray::new(origin, we, (dist * (1.0 - 1e-5)) as f32);
        let footprint = (scene.differentials && material.uses_textures()).then(|| {
            let (_, rd) = cam.generate_ray_differential(film, scene.differential_step);
            let sd = SurfaceDifferentials::at_hit(&rd, si.p, si.n, si.dpdu, si.dpdv);
            (sd.duvdx, sd.duvdy)
        });
        // About the vertex itself: its film position is not a sample's.
        let tc = TexCoord {
            uv: si.uv,
            footprint,
            centre: Vec2::ZERO,
            cell: None,
        };
        let bsdf = material.bsdf(&tc, &scene.images, scene.settings.texture_filter);
        let frame = shading_frame(&si, &bsdf);
        let wl = -ray.direction;
        // What the path tracer computes at this vertex for a camera ray
        // from the eye and a BSDF sample toward the light: f·|cos| to the
        // light about the shading normal.
        let f = bsdf.eval(frame.to_local(we), frame.to_local(wl));
        if f.max_element() <= 0.0 {
            return None;
        }
        counts.light += 1;
        let hidden = scene.settings.hide_emitters;
        if hidden && scene.shapes[si.shape as usize].emission.is_some() {
            // Camera rays pass through emitters: this point is never seen.
            return None;
        }
        let blocked = if hidden {
            scene.occluded_by_non_emitters(&shadow)
        } else {
            scene.occluded(&shadow)
        };
        if blocked {
            return None;
        }
        // The eye's importance for a pinhole over one pixel, 1/(A cos³θ)
        // per unit plane area, with the connection's geometry: |cos| at
        // the surface (geometric normal) over d². The ratio of the light
        // side's cosines (shading over geometric) is the path tracer's
        // shading-normal cosine in place of the geometric one.
        let cos_s = we.dot(si.n).abs() as f64;
        let cos_in = wl.dot(si.n).abs() as f64;
        if !(cos_in > 0.0) {
            return None;
        }
        let g = MUTATION * cos_s
            / cos_in
            / (cam.pixel_area() * cos_cam * cos_cam * cos_cam * dist * dist)
            / self.paths_per_sample as f64;
        Some(LightSplat {
            film,
            value: beta * f * g as f32,
        })
    }

    /// Add `splat` to `acc`, the pixels of window `(x0, y0, x1, y1)`, as
    /// the filter spreads it (each pixel's weight over its normalization),
    /// recording each pixel first touched in `touched`.
    pub fn spread(
        &self,
        splat: &LightSplat,
        (x0, y0, x1, y1): (u32, u32, u32, u32),
        acc: &mut [DVec3],
        touched: &mut Vec<u32>,
    ) {
        let m = self.filter.margin() as i64;
        let w = self.norm_x.len() as i64;
        let h = self.norm_y.len() as i64;
        let px = (splat.film.x.floor() as i64).clamp(0, w - 1);
        let py = (splat.film.y.floor() as i64).clamp(0, h - 1);
        let v = splat.value.as_dvec3();
        if v == DVec3::ZERO {
            return;
        }
        let tw = (x1 - x0) as usize;
        // The box filter's weight is 1 in the pixel the splat lands in
        // (whose centre it may lie exactly half a pixel from).
        let weight = |pos: f32, i: i64| match self.filter {
            Filter::Box => 1.0,
            f => f.eval_1d(pos - (i as f32 + 0.5)) as f64,
        };
        for y in (py - m).max(y0 as i64)..=(py + m).min(y1 as i64 - 1) {
            let wy = weight(splat.film.y, y);
            if wy == 0.0 {
                continue;
            }
            for x in (px - m).max(x0 as i64)..=(px + m).min(x1 as i64 - 1) {
                let wx = weight(splat.film.x, x);
                if wx == 0.0 {
                    continue;
                }
                let k = (y as u32 - y0) as usize * tw + (x as u32 - x0) as usize;
                if acc[k] == DVec3::ZERO {
                    touched.push(k as u32);
                }
                acc[k] += v * (wx * wy / (self.norm_x[x as usize] * self.norm_y[y as usize]));
            }
        }
    }
}
