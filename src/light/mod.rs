//! Lights: area lights on spheres, disks and triangles, point lights, a constant
//! environment; chosen per shading point by the irradiance each gives it,
//! equally, or by power (`render.light_selection`).

pub mod distribution;
pub mod envmap;
pub mod importance;
pub mod tracing;

pub use distribution::Distribution1D;
pub use envmap::EnvironmentMap;
pub use importance::{ImportanceSum, LightBounds, LightSampleContext};
pub use tracing::{LightTracer, Target};

use crate::geometry::disk::Disk;
use crate::geometry::sphere::Sphere;
use crate::geometry::trig::sin_cos;
use crate::geometry::Frame;
use crate::settings::{LightSelection, SphereSampling};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;
use std::sync::Arc;

/// Luminance of linear Rec. 709 RGB.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// No BVH primitive (a point light, or one not known).
pub const NO_PRIMITIVE: u32 = u32::MAX;

#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    Sphere {
        shape: u32,
        sphere: Sphere,
        emission: Vec3,
        /// The sphere's index in the BVH's primitives (`NO_PRIMITIVE` until
        /// the scene is built), which shadow rays to it skip.
        primitive: u32,
    },
    /// An emitting disk, sampled uniformly by area.
    Disk {
        shape: u32,
        disk: Disk,
        emission: Vec3,
    },
    /// The emitting triangles of one shape, sampled by area
    /// ([`Light::triangles`] fills in the normals).
    Triangles {
        shape: u32,
        triangles: Vec<[Vec3; 3]>,
        /// Each triangle's unit geometric normal, once instead of per sample.
        normals: Vec<Vec3>,
        areas: Distribution1D,
        emission: Vec3,
    },
    Point {
        position: Vec3,
        intensity: Vec3,
    },
    Environment {
        radiance: Vec3,
    },
    /// An environment of radiance read from an image.
    EnvironmentMap(Arc<EnvironmentMap>),
}

/// A direction toward a light, from a reference point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the reference point to the light.
    pub wi: Vec3,
    /// Emitted radiance arriving along -wi (zero from a back face).
    pub radiance: Vec3,
    /// Solid-angle density of this sample, selection included; for a point
    /// light the selection probability alone.
    pub pdf: f32,
    pub delta: bool,
    /// The point on the light and what a shadow ray needs to end short of it:
    /// `None` for the environment (the shadow ray is unbounded).
    pub target: Option<LightPoint>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightPoint {
    pub p: Vec3,
    pub p_error: Vec3,
    /// Geometric normal there (zero for point lights).
    pub n: Vec3,
    /// The BVH primitive the point lies on (set for sphere lights), or
    /// `NO_PRIMITIVE`. A shadow ray to the point need not test it: a
    /// segment that ends on a sphere from the side it lights meets it
    /// nowhere else.
    pub primitive: u32,
}

impl Light {
    /// The emitting triangles of shape `shape`, chosen by `areas` (one
    /// weight per triangle).
    pub fn triangles(
        shape: u32,
        triangles: Vec<[Vec3; 3]>,
        areas: Distribution1D,
        emission: Vec3,
    ) -> Self {
        let normals = triangles
            .iter()
            .map(|t| (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero())
            .collect();
        Light::Triangles {
            shape,
            triangles,
            normals,
            areas,
            emission,
        }
    }

    /// Whether it is the environment (light from infinitely far away).
    pub fn is_environment(&self) -> bool {
        matches!(self, Light::Environment { .. } | Light::EnvironmentMap(_))
    }

    /// Radiance arriving along the unit direction `d` from an environment
    /// (zero from any other light).
    pub fn environment_radiance(&self, d: Vec3) -> Vec3 {
        match self {
            Light::Environment { radiance } => *radiance,
            Light::EnvironmentMap(map) => map.radiance(d),
            _ => Vec3::ZERO,
        }
    }

    /// Emitted power of a finite light (one-sided area lights: π·A·L),
    /// for choosing among lights; not defined for the environment (0).
    pub fn power(&self) -> f64 {
        let p = match self {
            Light::Sphere {
                sphere, emission, ..
            } => PI * sphere.area() * luminance(*emission),
            Light::Disk { disk, emission, .. } => PI * disk.area() * luminance(*emission),
            Light::Triangles {
                areas, emission, ..
            } => PI * areas.total() as f32 * luminance(*emission),
            Light::Point { intensity, .. } => 4.0 * PI * luminance(*intensity),
            Light::Environment { .. } | Light::EnvironmentMap(_) => 0.0,
        };
        p as f64
    }
}

/// Uniform direction on the unit sphere.
pub fn sample_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (sin, cos) = sin_cos(2.0 * PI * u.y);
    Vec3::new(r * cos, r * sin, z)
}

/// Uniform point on a triangle, as barycentrics.
#[inline(always)]
pub fn sample_triangle(u: Vec2) -> [f32; 3] {
    let s = u.x.sqrt();
    let b1 = 1.0 - s;
    let b2 = u.y * s;
    [1.0 - b1 - b2, b1, b2]
}

/// A light chosen for an emitter sample (`LightSet::choose`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Emitter {
    /// No sample: no lights, or the chosen light gave none.
    None,
    /// The sample, selection probability included.
    Sampled(LightSample),
    /// A triangle of a light, the point on it still to be sampled.
    Triangle(TrianglePick),
}

/// `s` with the probability `pmf` of choosing its light folded into its
/// density; None where that density is not positive and finite.
#[inline(always)]
fn with_selection(mut s: LightSample, pmf: f32) -> Option<LightSample> {
    s.pdf *= pmf;
    if !(s.pdf > 0.0) || !s.pdf.is_finite() {
        return None;
    }
    Some(s)
}

impl Emitter {
    /// The sample from `p` (which `choose` was given).
    #[inline]
    pub fn sample(&self, p: Vec3) -> Option<LightSample> {
        match self {
            Emitter::None => None,
            Emitter::Sampled(s) => Some(*s),
            Emitter::Triangle(t) => t.sample(p),
        }
    }
}

/// One triangle of a light and the numbers that choose a point on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrianglePick {
    pub triangle: [Vec3; 3],
    /// The triangle's unit normal (zero if it is degenerate).
    pub n: Vec3,
    pub emission: Vec3,
    /// 1 / the light's whole area.
    pub pdf_area: f32,
    /// The probability of choosing the light.
    pub selection: f32,
    /// Uniform in [0, 1)², for the point.
    pub u: Vec2,
}

impl TrianglePick {
    /// The sample from `p`, selection probability included.
    #[inline(always)]
    pub fn sample(&self, p: Vec3) -> Option<LightSample> {
        with_selection(self.sample_area(p)?, self.selection)
    }

    /// Triangle `u.x` picks of a light's `triangles` (by `areas`), with `u`
    /// rescaled for the point on it.
    fn new(
        (triangles, normals, areas): (&[[Vec3; 3]], &[Vec3], &Distribution1D),
        emission: Vec3,
        u: Vec2,
        selection: f32,
    ) -> Self {
        let (t, _, ux) = areas.sample_remapped(u.x);
        TrianglePick {
            triangle: triangles[t],
            n: normals[t],
            emission,
            pdf_area: 1.0 / areas.total() as f32,
            selection,
            u: Vec2::new(ux, u.y),
        }
    }

    /// The sample from `p`, without the selection probability.
    #[inline(always)]
    fn sample_area(&self, p: Vec3) -> Option<LightSample> {
        let tri = self.triangle;
        let b = sample_triangle(self.u);
        let q = tri[0] * b[0] + tri[1] * b[1] + tri[2] * b[2];
        let p_error = crate::geometry::ray::gamma(7)
            * ((tri[0] * b[0]).abs() + (tri[1] * b[1]).abs() + (tri[2] * b[2]).abs());
        area_sample(p, q, self.n, p_error, self.emission, self.pdf_area)
    }
}

/// The most lights `LightSelection::Spatial` weighs at every shading
/// point (its cost grows with their number); with more, lights are chosen
/// by power.
pub const MAX_SPATIAL_LIGHTS: usize = 32;

/// All lights and the distribution that chooses among them.
#[derive(Clone, Debug, PartialEq)]
pub struct LightSet {
    pub lights: Vec<Light>,
    /// The choice where it does not depend on the point (and the fallback
    /// of the spatial one where every estimate is zero).
    choice: Option<Distribution1D>,
    /// Each light's bounds, where the choice is spatial.
    bounds: Vec<LightBounds>,
    pub sphere_sampling: SphereSampling,
}

/// A light chosen from a distribution: its index, probability and the
/// number that chose it, rescaled to [0, 1) within the light's share.
type Choice = (usize, f32, f32);

impl LightSet {
    /// Finite lights are chosen in proportion to their power. An
    /// environment's power grows with the scene's bounding radius, which
    /// says little about how much of it reaches a given point (a large floor
    /// would starve every other light), so when there are finite lights too
    /// the environment gets a fixed half of the choices, as infinite lights
    /// do in pbrt-v4's light BVH.
    pub fn new(lights: Vec<Light>, sphere_sampling: SphereSampling) -> Self {
        Self::with_selection(lights, sphere_sampling, LightSelection::Power)
    }

    /// With `Uniform`, every light that emits anything is chosen equally
    /// often (Mitsuba 3's rule): worse where powers differ a lot, better
    /// where a weak light dominates what most points see (a one-sided
    /// emitter facing the wall it lights, say).
    pub fn with_selection(
        lights: Vec<Light>,
        sphere_sampling: SphereSampling,
        selection: LightSelection,
    ) -> Self {
        let finite: f64 = lights
            .iter()
            .filter(|l| !l.is_environment())
            .map(Light::power)
            .filter(|p| p.is_finite() && *p > 0.0)
            .sum();
        let emits = |l: &Light| match l {
            Light::Environment { radiance } => radiance.max_element() > 0.0,
            // A map that emits nothing is not built.
            _ => true,
        };
        let n_env = lights
            .iter()
            .filter(|l| l.is_environment() && emits(l))
            .count() as f64;
        let weights: Vec<f64> = lights
            .iter()
            .map(|l| match l {
                l if l.is_environment() && emits(l) => {
                    if finite > 0.0 {
                        finite / n_env
                    } else {
                        1.0
                    }
                }
                l if l.is_environment() => 0.0,
                l => l.power(),
            })
            .map(|w| match selection {
                LightSelection::Power | LightSelection::Spatial => w,
                LightSelection::Uniform if w.is_finite() && w > 0.0 => 1.0,
                LightSelection::Uniform => 0.0,
            })
            .collect();
        let choice = Distribution1D::new(&weights);
        let spatial = selection == LightSelection::Spatial
            && lights.len() > 1
            && lights.len() <= MAX_SPATIAL_LIGHTS;
        let bounds = if spatial {
            // A light the power rule never picks (it emits nothing) the
            // spatial one does not pick either.
            lights
                .iter()
                .enumerate()
                .map(|(i, l)| match &choice {
                    Some(c) if c.pmf(i) > 0.0 => LightBounds::of(l),
                    _ => LightBounds::Dark,
                })
                .collect()
        } else {
            Vec::new()
        };
        LightSet {
            lights,
            choice,
            bounds,
            sphere_sampling,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.choice.is_none()
    }

    /// Whether the choice depends on the shading point.
    pub fn is_spatial(&self) -> bool {
        !self.bounds.is_empty()
    }

    /// The probability of choosing `light` from `ctx`.
    pub fn selection_pmf(&self, light: usize, ctx: &LightSampleContext) -> f32 {
        self.selection_pmf_given(light, ctx, self.importance_sum(ctx))
    }

    /// The sum of every light's importance at `ctx`, as the choice there
    /// computes it (0 where the choice does not depend on the point, or
    /// falls back to the fixed one).
    pub fn importance_sum(&self, ctx: &LightSampleContext) -> ImportanceSum {
        if !self.is_spatial() {
            return ImportanceSum(0.0);
        }
        let mut w = [0.0f32; MAX_SPATIAL_LIGHTS];
        ImportanceSum(self.importances(ctx, &mut w))
    }

    /// [`selection_pmf`](Self::selection_pmf) with the importance sum at
    /// `ctx` already known (from [`choose`](Self::choose) there): one
    /// light's importance to evaluate instead of every light's.
    #[inline]
    pub fn selection_pmf_given(
        &self,
        light: usize,
        ctx: &LightSampleContext,
        sum: ImportanceSum,
    ) -> f32 {
        if sum.0 > 0.0 && self.is_spatial() {
            return self.bounds[light].importance(ctx) / sum.0;
        }
        self.choice.as_ref().map_or(0.0, |c| c.pmf(light))
    }

    /// Each light's importance at `ctx` into `w`, and their sum (zero, or
    /// not finite: use the fixed choice instead).
    #[inline]
    fn importances(&self, ctx: &LightSampleContext, w: &mut [f32; MAX_SPATIAL_LIGHTS]) -> f32 {
        let mut total = 0.0f32;
        for (wi, b) in w.iter_mut().zip(&self.bounds) {
            *wi = b.importance(ctx);
            total += *wi;
        }
        if total.is_finite() {
            total
        } else {
            0.0
        }
    }

    /// The light `u` chooses from `ctx`, and the importance sum there.
    #[inline]
    fn choose_light(&self, ctx: &LightSampleContext, u: f32) -> (Option<Choice>, ImportanceSum) {
        if self.is_spatial() {
            let mut w = [0.0f32; MAX_SPATIAL_LIGHTS];
            let total = self.importances(ctx, &mut w);
            if total > 0.0 {
                let n = self.bounds.len();
                let target = u * total;
                let (mut i, mut below) = (0, 0.0f32);
                // The last light with any importance takes what rounding
                // leaves above the sum.
                let last = (0..n).rev().find(|&k| w[k] > 0.0).unwrap_or(0);
                while i < last && below + w[i] <= target {
                    below += w[i];
                    i += 1;
                }
                let ux = ((target - below) / w[i]).clamp(0.0, 1.0 - f32::EPSILON / 2.0);
                return (Some((i, w[i] / total, ux)), ImportanceSum(total));
            }
        }
        (
            self.choice.as_ref().map(|c| c.sample_remapped(u)),
            ImportanceSum(0.0),
        )
    }

    /// Choose a light and sample a direction to it from `p`. `u.x` makes
    /// the choice and, rescaled within the chosen light's interval, the
    /// point on it too (as Mitsuba does): so the stratification of the 2D
    /// draw carries over to each light's share of it, which an independent
    /// 1D number for the choice would break up.
    pub fn sample(&self, ctx: &LightSampleContext, u: Vec2) -> Option<LightSample> {
        self.choose(ctx, u).0.sample(ctx.p)
    }

    /// The first half of [`sample`](Self::sample): the light chosen, and for
    /// a light made of triangles, the triangle, leaving the point on it and
    /// everything after to [`Emitter::sample`] (whose triangle part,
    /// [`TrianglePick::sample`], the BSDF lanes run eight at a time).
    /// Also the importance sum at `ctx`, for
    /// [`pdf_given`](Self::pdf_given) at the same point.
    #[inline]
    pub fn choose(&self, ctx: &LightSampleContext, u: Vec2) -> (Emitter, ImportanceSum) {
        let (choice, sum) = self.choose_light(ctx, u.x);
        let Some((i, pmf, ux)) = choice else {
            return (Emitter::None, sum);
        };
        let p = ctx.p;
        if let Light::Triangles {
            triangles,
            normals,
            areas,
            emission,
            ..
        } = &self.lights[i]
        {
            // One number picks the triangle and, rescaled, the point.
            let lists = (&triangles[..], &normals[..], areas);
            let pick = TrianglePick::new(lists, *emission, Vec2::new(ux, u.y), pmf);
            return (Emitter::Triangle(pick), sum);
        }
        let emitter = match self
            .sample_light(i, p, Vec2::new(ux, u.y))
            .and_then(|s| with_selection(s, pmf))
        {
            Some(s) => Emitter::Sampled(s),
            None => Emitter::None,
        };
        (emitter, sum)
    }

    /// Sample light `i` from `p`; pdf without the selection probability.
    pub fn sample_light(&self, i: usize, p: Vec3, u: Vec2) -> Option<LightSample> {
        match &self.lights[i] {
            Light::Point {
                position,
                intensity,
            } => {
                let d = *position - p;
                let dist2 = d.length_squared();
                if !(dist2 > 0.0) {
                    return None;
                }
                Some(LightSample {
                    wi: d / dist2.sqrt(),
                    radiance: *intensity / dist2,
                    pdf: 1.0,
                    delta: true,
                    target: Some(LightPoint {
                        p: *position,
                        p_error: Vec3::ZERO,
                        n: Vec3::ZERO,
                        primitive: NO_PRIMITIVE,
                    }),
                })
            }
            Light::EnvironmentMap(map) => {
                let (wi, radiance, pdf) = map.sample(u)?;
                Some(LightSample {
                    wi,
                    radiance,
                    pdf,
                    delta: false,
                    target: None,
                })
            }
            Light::Environment { radiance } => {
                let wi = sample_uniform_sphere(u);
                Some(LightSample {
                    wi,
                    radiance: *radiance,
                    pdf: 1.0 / (4.0 * PI),
                    delta: false,
                    target: None,
                })
            }
            Light::Triangles {
                triangles,
                normals,
                areas,
                emission,
                ..
            } => TrianglePick::new((&triangles[..], &normals[..], areas), *emission, u, 1.0)
                .sample_area(p),
            Light::Disk { disk, emission, .. } => {
                let (q, p_error) = disk.point(crate::material::bsdf::sample_concentric_disk(u));
                area_sample(p, q, disk.normal(), p_error, *emission, 1.0 / disk.area())
            }
            Light::Sphere {
                sphere,
                emission,
                primitive,
                ..
            } => {
                let mut s = if self.sphere_sampling == SphereSampling::Area || sphere.contains(p) {
                    let local = sample_uniform_sphere(u).as_dvec3() * sphere.radius_f64();
                    let g = sphere.point_from_local(local);
                    area_sample(p, g.p, g.n, g.p_error, *emission, 1.0 / sphere.area())
                } else {
                    sample_sphere_cone(sphere, p, u, *emission)
                }?;
                if let Some(t) = &mut s.target {
                    t.primitive = *primitive;
                }
                Some(s)
            }
        }
    }

    /// Solid-angle density with which `sample` (selection included) picks
    /// the direction from `ctx` to `q` on light `i`, whose normal there is
    /// `n`; for an environment, `q` is the unit direction toward it.
    pub fn pdf(&self, i: usize, ctx: &LightSampleContext, q: Vec3, n: Vec3) -> f32 {
        self.pdf_given(i, ctx, self.importance_sum(ctx), q, n)
    }

    /// [`pdf`](Self::pdf) with the importance sum at `ctx` already known.
    pub fn pdf_given(
        &self,
        i: usize,
        ctx: &LightSampleContext,
        sum: ImportanceSum,
        q: Vec3,
        n: Vec3,
    ) -> f32 {
        let sel = self.selection_pmf_given(i, ctx, sum);
        if sel == 0.0 {
            return 0.0;
        }
        let p = ctx.p;
        sel * match &self.lights[i] {
            Light::Point { .. } => 0.0,
            Light::Environment { .. } => 1.0 / (4.0 * PI),
            // For an environment `q` is the direction toward it.
            Light::EnvironmentMap(map) => map.pdf(q),
            Light::Triangles { areas, .. } => {
                area_to_solid_angle(p, q, n, 1.0 / (areas.total() as f32))
            }
            Light::Disk { disk, .. } => area_to_solid_angle(p, q, n, 1.0 / disk.area()),
            Light::Sphere { sphere, .. } => {
                if self.sphere_sampling == SphereSampling::Area || sphere.contains(p) {
                    area_to_solid_angle(p, q, n, 1.0 / sphere.area())
                } else {
                    1.0 / (2.0 * PI * cone_one_minus_cos_max(sphere, p))
                }
            }
        }
    }
}

#[inline(always)]
fn area_to_solid_angle(p: Vec3, q: Vec3, n: Vec3, pdf_area: f32) -> f32 {
    let d = q - p;
    let dist2 = d.length_squared();
    let cos = (d.dot(n) / dist2.sqrt()).abs();
    if cos == 0.0 || dist2 == 0.0 {
        return 0.0;
    }
    pdf_area * dist2 / cos
}

#[inline(always)]
fn area_sample(
    p: Vec3,
    q: Vec3,
    n: Vec3,
    p_error: Vec3,
    emission: Vec3,
    pdf_area: f32,
) -> Option<LightSample> {
    let d = q - p;
    let dist2 = d.length_squared();
    if !(dist2 > 0.0) {
        return None;
    }
    let wi = d / dist2.sqrt();
    let pdf = area_to_solid_angle(p, q, n, pdf_area);
    if !(pdf > 0.0) || !pdf.is_finite() {
        return None;
    }
    // One-sided: the light emits toward the side its normal faces.
    let radiance = if n.dot(-wi) > 0.0 {
        emission
    } else {
        Vec3::ZERO
    };
    Some(LightSample {
        wi,
        radiance,
        pdf,
        delta: false,
        target: Some(LightPoint {
            p: q,
            p_error,
            n,
            primitive: NO_PRIMITIVE,
        }),
    })
}

/// 1 − cos θ_max of the cone a sphere subtends from outside point `p`,
/// accurate for small cones too.
fn cone_one_minus_cos_max(sphere: &Sphere, p: Vec3) -> f32 {
    let dc2 = (p.as_dvec3() - sphere.center_f64()).length_squared();
    let r2 = sphere.radius_f64().powi(2);
    let sin2 = r2 / dc2;
    // 1 − √(1 − s) = s / (1 + √(1 − s)), no cancellation for small s.
    (sin2 / (1.0 + (1.0 - sin2).max(0.0).sqrt())) as f32
}

/// Sample the cone of directions a sphere subtends from outside point `p`
/// uniformly, and find where the direction meets the sphere (the visible
/// cap). The direction comes straight from its angles and the distance
/// from them in closed form, so that no step waits on a point projected
/// onto the sphere and then on the direction back to it (the f64 square
/// roots and divisions in a row were most of this function's time).
fn sample_sphere_cone(sphere: &Sphere, p: Vec3, u: Vec2, emission: Vec3) -> Option<LightSample> {
    let c = sphere.center_f64();
    let pd = p.as_dvec3();
    let f = pd - c;
    let dc2 = f.length_squared();
    let dc = dc2.sqrt();
    let r = sphere.radius_f64();
    let r2 = r * r;
    let sin2_max = r2 / dc2;
    let inv_sin2_max = dc2 / r2;
    let one_minus_cos_max = sin2_max / (1.0 + (1.0 - sin2_max).max(0.0).sqrt());
    // cos θ uniform in [cos θ_max, 1]; written via sin²θ so tiny cones keep digits.
    let one_minus_cos = u.x as f64 * one_minus_cos_max;
    let sin2_theta = one_minus_cos * (2.0 - one_minus_cos);
    let cos_theta = 1.0 - one_minus_cos;
    let sin_theta = sin2_theta.sqrt();
    // The near hit along the direction: t = dc cos θ − √(r² − dc² sin²θ),
    // with r² − dc² sin²θ = r² (1 − sin²θ / sin²θmax), and written as
    // (dc² − r²) / (dc cos θ + √…) so that it does not cancel.
    let s = sin2_theta * inv_sin2_max;
    let t = (dc - r) * (dc + r) / (dc * cos_theta + r * (1.0 - s).max(0.0).sqrt());
    let (sin_phi, cos_phi) = sin_cos(2.0 * PI * u.y);
    let frame = Frame::from_normal((f * (-1.0 / dc)).as_vec3());
    let wi = frame.to_world(Vec3::new(
        (sin_theta * cos_phi as f64) as f32,
        (sin_theta * sin_phi as f64) as f32,
        cos_theta as f32,
    ));
    if !(t > 0.0) || !t.is_finite() || !wi.is_finite() {
        return None;
    }
    let q = pd + wi.as_dvec3() * t;
    let point = q.as_vec3();
    // `point` is the f64 point rounded once (γ(2)|point| bounds that), and
    // that lies off the sphere by the f32 direction's few roundings times
    // the distance (γ(16)·t, with margin); the shadow ray ends short of it
    // by this bound.
    let p_error = crate::geometry::ray::gamma(2) * point.abs()
        + Vec3::splat((crate::geometry::ray::gamma(16) as f64 * t) as f32);
    let n = ((q - c) * (1.0 / r)).as_vec3();
    let pdf = (1.0 / (2.0 * std::f64::consts::PI * one_minus_cos_max)) as f32;
    if !(pdf.is_finite() && pdf > 0.0) {
        return None;
    }
    Some(LightSample {
        wi,
        radiance: emission,
        pdf,
        delta: false,
        target: Some(LightPoint {
            p: point,
            p_error,
            n,
            primitive: NO_PRIMITIVE,
        }),
    })
}
