//! BSDFs in the local shading frame (normal = +z; for an anisotropic one
//! the s axis, x, follows the surface's ∂p/∂u). `eval` and `sample`
//! return the BSDF times |cos θ_i|, so a sample's `weight` is the Monte
//! Carlo weight `f·|cos θ_i| / pdf`.
//!
//! `Diffuse`, `Mirror`, the rough conductors and `Plastic` reflect on both
//! sides: a direction pair below the surface is mirrored to the upper side
//! first, through the origin. Mitsuba's `twosided` mirrors z alone; the
//! two differ by a half turn about the normal, which no BSDF here sees
//! (an anisotropic distribution is symmetric under (x, y) → (−x, −y)).

use crate::material::fresnel::{fresnel_conductor, fresnel_dielectric};
use crate::material::microfacet::{Anisotropic, Microfacet, MicrofacetKind, Roughness};
use crate::material::plastic::PlasticCoating;
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf<'m> {
    Diffuse {
        reflectance: Vec3,
    },
    /// A smooth conductor; every conductor's Fresnel reflectance is
    /// multiplied by its `tint` (Mitsuba's `specular_reflectance`, 1 for
    /// an untinted metal).
    Mirror {
        eta: Vec3,
        k: Vec3,
        tint: Vec3,
    },
    /// A rough conductor with GGX microfacets of roughness `alpha_u`
    /// along the shading frame's s axis and `alpha_v` along t (equal for
    /// an isotropic surface, the only kind the eight-lane kernel takes).
    RoughConductor {
        eta: Vec3,
        k: Vec3,
        alpha_u: f32,
        alpha_v: f32,
        tint: Vec3,
    },
    /// A rough conductor with Beckmann microfacets (GGX's has its own arm,
    /// which the eight-lane kernel takes).
    BeckmannConductor {
        eta: Vec3,
        k: Vec3,
        alpha_u: f32,
        alpha_v: f32,
        tint: Vec3,
    },
    /// Smooth dielectric; `eta` = η_inside / η_outside, outside being the
    /// side the shading normal points to.
    Dielectric {
        eta: f32,
    },
    /// A diffuse base of albedo `rho` under a dielectric coating.
    Plastic {
        rho: Vec3,
        coating: &'m PlasticCoating,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    pub wi: Vec3,
    /// f·|cos θ_i| / pdf.
    pub weight: Vec3,
    /// Solid-angle density, or the discrete probability for delta lobes.
    pub pdf: f32,
    pub delta: bool,
    /// Relative index of refraction crossed (1 for reflection), for
    /// Russian roulette (Mitsuba's `eta`).
    pub eta: f32,
}

/// Cosine-weighted hemisphere direction (Malley's method on a concentric
/// disk map).
pub fn sample_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = sample_concentric_disk(u);
    Vec3::new(d.x, d.y, disk_to_hemisphere_z(d))
}

/// The height above the unit disk's point `d` of the hemisphere's.
#[inline(always)]
pub fn disk_to_hemisphere_z(d: Vec2) -> f32 {
    (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt()
}

pub fn sample_concentric_disk(u: Vec2) -> Vec2 {
    let (r, theta, centre) = concentric_polar(u);
    if centre {
        return Vec2::ZERO;
    }
    let (sin, cos) = crate::geometry::trig::sin_cos(theta);
    Vec2::new(r * cos, r * sin)
}

/// The concentric map's point for `u` in polar form, (r, θ), before the
/// sine and cosine (`trig::sin_cos`, which the eight-lane diffuse kernel
/// takes for all its lanes at once); true at the disk's centre, where θ
/// is not defined and the point is 0.
#[inline(always)]
pub fn concentric_polar(u: Vec2) -> (f32, f32, bool) {
    let o = 2.0 * u - Vec2::ONE;
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, (PI / 4.0) * (o.y / o.x))
    } else {
        (o.y, PI / 2.0 - (PI / 4.0) * (o.x / o.y))
    };
    (r, theta, o.x == 0.0 && o.y == 0.0)
}

/// (wo, wi) turned to the upper side where wo is below it.
#[inline(always)]
pub(crate) fn flip_up(wo: Vec3, wi: Vec3) -> (Vec3, Vec3) {
    if wo.z < 0.0 {
        (-wo, -wi)
    } else {
        (wo, wi)
    }
}

/// The mirror direction of `wo` about the normal.
pub(crate) fn reflect(wo: Vec3) -> Vec3 {
    Vec3::new(-wo.x, -wo.y, wo.z)
}

/// The diffuse BSDF's f(wo, wi)·|cos θ_i| (`Bsdf::eval`).
#[inline(always)]
pub fn diffuse_eval(reflectance: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
    let (wo, wi) = flip_up(wo, wi);
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return Vec3::ZERO;
    }
    reflectance * (FRAC_1_PI * wi.z)
}

/// The diffuse BSDF's sampling density (`Bsdf::pdf`).
#[inline(always)]
pub fn diffuse_pdf(wo: Vec3, wi: Vec3) -> f32 {
    let (wo, wi) = flip_up(wo, wi);
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    FRAC_1_PI * wi.z
}

/// The rough (GGX) conductor's f(wo, wi)·|cos θ_i| (`Bsdf::eval`).
#[inline(always)]
pub fn rough_conductor_eval(eta: Vec3, k: Vec3, alpha: f32, wo: Vec3, wi: Vec3) -> Vec3 {
    microfacet_conductor_eval(eta, k, ggx(alpha), wo, wi)
}

/// The rough (GGX) conductor's sampling density (`Bsdf::pdf`).
#[inline(always)]
pub fn rough_conductor_pdf(alpha: f32, wo: Vec3, wi: Vec3) -> f32 {
    microfacet_conductor_pdf(ggx(alpha), wo, wi)
}

/// The rest of the rough (GGX) conductor's `Bsdf::sample` once the
/// visible normal `m` is sampled for `wo_up` (wo turned to the upper
/// side): the reflected direction (upper side), the weight f·|cos θ_i|/pdf
/// and the density; None where the sample fails.
#[inline(always)]
pub fn rough_conductor_reflect(
    eta: Vec3,
    k: Vec3,
    alpha: f32,
    wo_up: Vec3,
    m: Vec3,
) -> Option<(Vec3, Vec3, f32)> {
    microfacet_conductor_reflect(eta, k, ggx(alpha), wo_up, m)
}

/// A rough conductor's f·|cos θ_i| for either microfacet distribution.
#[inline(always)]
fn microfacet_conductor_eval<R: Roughness>(
    eta: Vec3,
    k: Vec3,
    mf: Microfacet<R>,
    wo: Vec3,
    wi: Vec3,
) -> Vec3 {
    let (wo, wi) = flip_up(wo, wi);
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return Vec3::ZERO;
    }
    let m = (wo + wi).normalize();
    let f = fresnel_conductor(wo.dot(m), eta, k);
    f * (mf.d(m) * (mf.g1(wo, m) * mf.g1(wi, m)) / (4.0 * wo.z))
}

#[inline(always)]
fn microfacet_conductor_pdf<R: Roughness>(mf: Microfacet<R>, wo: Vec3, wi: Vec3) -> f32 {
    let (wo, wi) = flip_up(wo, wi);
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let m = (wo + wi).normalize();
    let d = wo.dot(m);
    if d <= 0.0 {
        return 0.0;
    }
    mf.pdf_visible(wo, m) / (4.0 * d)
}

#[inline(always)]
fn microfacet_conductor_reflect<R: Roughness>(
    eta: Vec3,
    k: Vec3,
    mf: Microfacet<R>,
    wo_up: Vec3,
    m: Vec3,
) -> Option<(Vec3, Vec3, f32)> {
    let d = wo_up.dot(m);
    if d <= 0.0 {
        return None;
    }
    let wi_up = 2.0 * d * m - wo_up;
    if wi_up.z <= 0.0 {
        return None;
    }
    let pdf = mf.pdf_visible(wo_up, m) / (4.0 * d);
    if !(pdf > 0.0) {
        return None;
    }
    let f = fresnel_conductor(d, eta, k);
    Some((wi_up, f * mf.g1(wi_up, m), pdf))
}

/// A rough conductor's sample for `wo` on either side: the direction (on
/// wo's side), the weight f·|cos θ_i|/pdf and the density.
#[inline(always)]
fn microfacet_conductor_sample<R: Roughness>(
    eta: Vec3,
    k: Vec3,
    mf: Microfacet<R>,
    wo: Vec3,
    u: Vec2,
) -> Option<(Vec3, Vec3, f32)> {
    let side = wo.z.signum();
    let wo_up = wo * side;
    let m = mf.sample_visible(wo_up, u);
    let (wi_up, weight, pdf) = microfacet_conductor_reflect(eta, k, mf, wo_up, m)?;
    Some((wi_up * side, weight, pdf))
}

/// A rough conductor's microfacets: isotropic where α_u = α_v, so that
/// such a surface takes the isotropic formulas (the eight-lane kernel's)
/// and rounds as they do.
#[derive(Clone, Copy, Debug)]
enum ConductorMicrofacets {
    Isotropic(Microfacet),
    Anisotropic(Microfacet<Anisotropic>),
}

impl ConductorMicrofacets {
    #[inline(always)]
    fn new(kind: MicrofacetKind, alpha_u: f32, alpha_v: f32) -> Self {
        if alpha_u == alpha_v {
            Self::Isotropic(Microfacet::new(kind, alpha_u))
        } else {
            Self::Anisotropic(Microfacet::new(kind, Anisotropic { alpha_u, alpha_v }))
        }
    }

    #[inline(always)]
    fn eval(self, eta: Vec3, k: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
        match self {
            Self::Isotropic(mf) => microfacet_conductor_eval(eta, k, mf, wo, wi),
            Self::Anisotropic(mf) => microfacet_conductor_eval(eta, k, mf, wo, wi),
        }
    }

    #[inline(always)]
    fn pdf(self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Self::Isotropic(mf) => microfacet_conductor_pdf(mf, wo, wi),
            Self::Anisotropic(mf) => microfacet_conductor_pdf(mf, wo, wi),
        }
    }

    #[inline(always)]
    fn sample(self, eta: Vec3, k: Vec3, tint: Vec3, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        let (wi, weight, pdf) = match self {
            Self::Isotropic(mf) => microfacet_conductor_sample(eta, k, mf, wo, u),
            Self::Anisotropic(mf) => microfacet_conductor_sample(eta, k, mf, wo, u),
        }?;
        Some(BsdfSample {
            wi,
            weight: weight * tint,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }
}

impl Bsdf<'_> {
    /// True if the BSDF has no smooth component (emitter sampling is useless).
    pub fn is_delta(&self) -> bool {
        matches!(self, Bsdf::Mirror { .. } | Bsdf::Dielectric { .. })
    }

    /// True if the BSDF changes when turned about the normal (a rough
    /// conductor with α_u ≠ α_v): its shading frame must follow the
    /// surface's tangent.
    pub fn is_anisotropic(&self) -> bool {
        match *self {
            Bsdf::RoughConductor {
                alpha_u, alpha_v, ..
            }
            | Bsdf::BeckmannConductor {
                alpha_u, alpha_v, ..
            } => alpha_u != alpha_v,
            _ => false,
        }
    }

    /// f(wo, wi)·|cos θ_i|; zero for delta lobes.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        match *self {
            Bsdf::Diffuse { reflectance } => diffuse_eval(reflectance, wo, wi),
            Bsdf::RoughConductor {
                eta,
                k,
                alpha_u,
                alpha_v,
                tint,
            } => {
                ConductorMicrofacets::new(MicrofacetKind::Ggx, alpha_u, alpha_v)
                    .eval(eta, k, wo, wi)
                    * tint
            }
            Bsdf::BeckmannConductor {
                eta,
                k,
                alpha_u,
                alpha_v,
                tint,
            } => {
                ConductorMicrofacets::new(MicrofacetKind::Beckmann, alpha_u, alpha_v)
                    .eval(eta, k, wo, wi)
                    * tint
            }
            Bsdf::Plastic { rho, coating } => coating.eval(rho, wo, wi),
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => Vec3::ZERO,
        }
    }

    /// Solid-angle density with which `sample` picks `wi`; zero for delta lobes.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match *self {
            Bsdf::Diffuse { .. } => diffuse_pdf(wo, wi),
            Bsdf::RoughConductor {
                alpha_u, alpha_v, ..
            } => ConductorMicrofacets::new(MicrofacetKind::Ggx, alpha_u, alpha_v).pdf(wo, wi),
            Bsdf::BeckmannConductor {
                alpha_u, alpha_v, ..
            } => ConductorMicrofacets::new(MicrofacetKind::Beckmann, alpha_u, alpha_v).pdf(wo, wi),
            Bsdf::Plastic { coating, .. } => coating.pdf(wo, wi),
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => 0.0,
        }
    }

    /// Sample an incident direction for outgoing `wo`.
    /// The smooth dielectric's two directions are fixed, so `u.x` chooses
    /// between them; plastic's `u.x` chooses its lobe and is rescaled to
    /// draw within it. One 2D draw is all a bounce needs.
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let side = wo.z.signum();
        match *self {
            Bsdf::Diffuse { reflectance } => {
                let mut wi = sample_cosine_hemisphere(u);
                if wi.z <= 0.0 {
                    return None;
                }
                let pdf = FRAC_1_PI * wi.z;
                wi.z *= side;
                Some(BsdfSample {
                    wi,
                    weight: reflectance,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Bsdf::Mirror { eta, k, tint } => {
                let wi = reflect(wo);
                Some(BsdfSample {
                    wi,
                    weight: fresnel_conductor(wo.z.abs(), eta, k) * tint,
                    pdf: 1.0,
                    delta: true,
                    eta: 1.0,
                })
            }
            Bsdf::RoughConductor {
                eta,
                k,
                alpha_u,
                alpha_v,
                tint,
            } => ConductorMicrofacets::new(MicrofacetKind::Ggx, alpha_u, alpha_v)
                .sample(eta, k, tint, wo, u),
            Bsdf::BeckmannConductor {
                eta,
                k,
                alpha_u,
                alpha_v,
                tint,
            } => ConductorMicrofacets::new(MicrofacetKind::Beckmann, alpha_u, alpha_v)
                .sample(eta, k, tint, wo, u),
            Bsdf::Plastic { rho, coating } => {
                let (wi, weight, pdf, delta) = coating.sample(rho, wo, u)?;
                Some(BsdfSample {
                    wi,
                    weight,
                    pdf,
                    delta,
                    eta: 1.0,
                })
            }
            Bsdf::Dielectric { eta } => {
                let (f, cos_t) = fresnel_dielectric(wo.z, eta);
                if u.x < f {
                    Some(BsdfSample {
                        wi: reflect(wo),
                        weight: Vec3::ONE,
                        pdf: f,
                        delta: true,
                        eta: 1.0,
                    })
                } else {
                    // η of the side entered over η of the side left.
                    let eta_t = if wo.z > 0.0 { eta } else { 1.0 / eta };
                    let wi = Vec3::new(-wo.x / eta_t, -wo.y / eta_t, -side * cos_t);
                    Some(BsdfSample {
                        wi: wi.normalize(),
                        // Radiance is compressed into a narrower cone on
                        // entering a denser medium.
                        weight: Vec3::splat(1.0 / (eta_t * eta_t)),
                        pdf: 1.0 - f,
                        delta: true,
                        eta: eta_t,
                    })
                }
            }
        }
    }
}

#[inline(always)]
fn ggx(alpha: f32) -> Microfacet {
    Microfacet::new(MicrofacetKind::Ggx, alpha)
}
