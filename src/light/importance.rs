//! Where each light matters: a cheap estimate of the irradiance one light
//! gives a shading point, for choosing among lights point by point
//! (`render.light_selection = "spatial"`, the idea of pbrt-v4's light
//! bounds and its exhaustive light sampler).
//!
//! The estimate only steers the choice, so it need not be accurate; the
//! one thing it must get right is zero. It is zero only where the light
//! cannot reach the point's reflection hemisphere at all (every bound
//! below is widened by the cone the light's bounding sphere subtends), so
//! choosing by it stays unbiased.

use super::{luminance, Light};
use glam::Vec3;
use std::f32::consts::PI;

/// A shading point as emitter sampling sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSampleContext {
    pub p: Vec3,
    /// The unit normal of the hemisphere the BSDF there reflects into
    /// (the shading normal turned toward the outgoing direction); zero
    /// where any direction may count.
    pub n: Vec3,
}

impl LightSampleContext {
    pub fn new(p: Vec3, n: Vec3) -> Self {
        LightSampleContext { p, n }
    }

    /// A point with no preferred side.
    pub fn point(p: Vec3) -> Self {
        LightSampleContext { p, n: Vec3::ZERO }
    }
}

/// The sum of every light's importance at one shading point, as the light
/// choice there computed it; 0 where the choice there is the fixed one.
/// Kept with the vertex, so that the density of a light its BSDF-sampled
/// ray hits needs that one light's importance only.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImportanceSum(pub f32);

/// What the estimate needs of one light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightBounds {
    /// Emits nothing: never chosen.
    Dark,
    /// A constant environment of luminance `lum`: π·lum from a hemisphere.
    Environment { lum: f32 },
    /// An environment map of mean luminance `lum`.
    EnvironmentMap { lum: f32 },
    /// A point light of intensity luminance `lum`.
    Point { position: Vec3, lum: f32 },
    /// An area light inside the sphere (`center`, `radius`), whose normals
    /// lie within the angle (`cos_o`, `sin_o`) of `axis` (`cos_o` = −1: any
    /// normal), emitting luminance `lum` from one side, `power` = `lum` ×
    /// its area as seen face-on.
    Area {
        center: Vec3,
        radius: f32,
        axis: Vec3,
        cos_o: f32,
        sin_o: f32,
        power: f32,
        lum: f32,
    },
}

/// cos(a − b) from the cosines and sines of a and b, clamped to 1 where
/// a ≤ b (the angle cannot go below zero).
#[inline(always)]
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a >= cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

#[inline(always)]
fn sin_from_cos(c: f32) -> f32 {
    (1.0 - c * c).max(0.0).sqrt()
}

/// How much of a constant environment's irradiance counts. BSDF sampling
/// finds a constant environment at least as well as emitter sampling can
/// (its directions follow the BSDF, the environment's radiance is the
/// same everywhere), and MIS leans on it there; so emitter samples go to
/// the lights BSDF sampling finds badly, and to the environment mostly
/// where no finite light reaches. Measured in docs/tradeoff.md ("Light
/// selection").
pub const ENVIRONMENT_SHARE: f32 = 0.01;

/// A margin on the cosines that decide zero, so that rounding never
/// turns a light that reaches the point by a sliver into one that does
/// not (the sliver's share of the light is tiny either way).
const ZERO_MARGIN: f32 = 1e-3;

impl LightBounds {
    pub fn of(light: &Light) -> Self {
        match light {
            Light::Environment { radiance } => match luminance(*radiance) {
                lum if lum > 0.0 => LightBounds::Environment { lum },
                _ => LightBounds::Dark,
            },
            // A map's bright spots are small: BSDF sampling finds them
            // badly, so it counts in full.
            Light::EnvironmentMap(map) => match map.mean_luminance() {
                lum if lum > 0.0 => LightBounds::EnvironmentMap { lum },
                _ => LightBounds::Dark,
            },
            Light::Point {
                position,
                intensity,
            } => match luminance(*intensity) {
                lum if lum > 0.0 => LightBounds::Point {
                    position: *position,
                    lum,
                },
                _ => LightBounds::Dark,
            },
            Light::Sphere {
                sphere, emission, ..
            } => {
                let r = sphere.radius;
                area_or_dark(sphere.center, r, Vec3::Z, -1.0, PI * r * r, *emission)
            }
            Light::Disk { disk, emission, .. } => {
                let radius = (disk.u.length_squared() + disk.v.length_squared()).sqrt();
                area_or_dark(
                    disk.center,
                    radius,
                    disk.normal(),
                    1.0,
                    disk.area(),
                    *emission,
                )
            }
            Light::Triangles {
                triangles,
                normals,
                areas,
                emission,
                ..
            } => {
                let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
                for t in triangles {
                    for v in t {
                        lo = lo.min(*v);
                        hi = hi.max(*v);
                    }
                }
                // The normal cone: around the area-weighted mean normal,
                // as wide as the farthest triangle's normal.
                let total = areas.total() as f32;
                let mean: Vec3 = normals
                    .iter()
                    .enumerate()
                    .map(|(i, n)| *n * areas.pmf(i))
                    .sum();
                let axis = mean.normalize_or_zero();
                let cos_o = if axis == Vec3::ZERO {
                    -1.0
                } else {
                    normals
                        .iter()
                        .filter(|n| **n != Vec3::ZERO)
                        .map(|n| n.dot(axis))
                        .fold(1.0f32, f32::min)
                };
                // The whole area bounds what any point sees of a curved
                // light too.
                let area = total;
                let center = (lo + hi) * 0.5;
                let radius = (hi - lo).length() * 0.5;
                area_or_dark(center, radius, axis, cos_o, area, *emission)
            }
        }
    }

    /// The estimate of the irradiance this light gives `ctx`; zero only
    /// where it gives none.
    #[inline]
    pub fn importance(&self, ctx: &LightSampleContext) -> f32 {
        match *self {
            LightBounds::Dark => 0.0,
            LightBounds::Environment { lum } => ENVIRONMENT_SHARE * PI * lum,
            LightBounds::EnvironmentMap { lum } => PI * lum,
            LightBounds::Point { position, lum } => {
                let d = position - ctx.p;
                let d2 = d.length_squared();
                if !(d2 > 0.0) {
                    return 0.0;
                }
                let cos = if ctx.n == Vec3::ZERO {
                    1.0
                } else {
                    // Exact: a point light has no extent to widen by.
                    ctx.n.dot(d) / d2.sqrt()
                };
                if cos <= 0.0 {
                    return 0.0;
                }
                lum * cos / d2
            }
            LightBounds::Area {
                center,
                radius,
                axis,
                cos_o,
                sin_o,
                power,
                lum,
            } => {
                let d = center - ctx.p;
                let d2 = d.length_squared();
                // Irradiance from a source of radiance L never exceeds πL.
                let cap = PI * lum;
                if !(d2 > radius * radius) {
                    return cap;
                }
                let inv_d = 1.0 / d2.sqrt();
                let wi = d * inv_d;
                // The half-angle of the cone the bounding sphere subtends.
                let sin_b = (radius * inv_d).min(1.0);
                let cos_b = sin_from_cos(sin_b);
                // At the light: the smallest angle between a normal in the
                // cone and the direction to the point, over the sphere.
                let cos_l = if cos_o <= -1.0 {
                    1.0
                } else {
                    let cos_w = -axis.dot(wi);
                    if cos_w >= cos_o {
                        1.0
                    } else {
                        let sin_w = sin_from_cos(cos_w);
                        let cos_x = cos_w * cos_o + sin_w * sin_o;
                        let sin_x = sin_w * cos_o - cos_w * sin_o;
                        cos_sub_clamped(sin_x, cos_x, sin_b, cos_b)
                    }
                };
                if cos_l <= -ZERO_MARGIN {
                    return 0.0;
                }
                // At the point: the same for its normal.
                let cos_r = if ctx.n == Vec3::ZERO {
                    1.0
                } else {
                    let cos_i = ctx.n.dot(wi);
                    cos_sub_clamped(sin_from_cos(cos_i), cos_i, sin_b, cos_b)
                };
                if cos_r <= -ZERO_MARGIN {
                    return 0.0;
                }
                let e = power * cos_l.max(ZERO_MARGIN) * cos_r.max(ZERO_MARGIN) * (inv_d * inv_d);
                e.min(cap)
            }
        }
    }
}

fn area_or_dark(
    center: Vec3,
    radius: f32,
    axis: Vec3,
    cos_o: f32,
    area: f32,
    e: Vec3,
) -> LightBounds {
    let lum = luminance(e);
    if !(lum > 0.0 && area > 0.0 && center.is_finite() && radius.is_finite()) {
        return LightBounds::Dark;
    }
    LightBounds::Area {
        center,
        radius,
        axis,
        cos_o,
        sin_o: sin_from_cos(cos_o),
        power: lum * area,
        lum,
    }
}
