//! Plastic: a diffuse base under a dielectric coating, smooth or rough, as
//! Mitsuba 3's `plastic` and `roughplastic` define it.
//!
//! Light enters the coating (1 − F on the way in), scatters diffusely in
//! the base, and leaves (1 − F on the way out). What the coating reflects
//! back into the base is not traced: the base's albedo ρ is divided by
//! 1 − R_int (or 1 − ρ·R_int when `nonlinear`), R_int being the coating's
//! reflectance from inside averaged over a diffuse hemisphere. Radiance
//! leaving the denser medium spreads over a wider cone: 1/η².
//!
//! The smooth coating's F is Fresnel's; its R_int is the fit of Egan and
//! Hilgeman (1973) for η < 1 and of d'Eon and Irving (2011) for η > 1. The
//! rough coating's transmittance through a microfacet interface, and its
//! R_int, are integrated once per material by Gauss–Legendre quadrature
//! over the visible normals ([`RoughCoating::new`]) and read back by linear
//! interpolation in cos θ, at the resolution Mitsuba uses (64 cosines), so
//! that both renderers make the same approximation.
//!
//! Functions take (wo, wi) in the shading frame as `Bsdf` does and return
//! f·|cos θ_i|; a pair below the surface is mirrored to the upper side.

use crate::material::bsdf::{flip_up, reflect, sample_cosine_hemisphere};
use crate::material::fresnel::fresnel_dielectric;
use crate::material::microfacet::Microfacet;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::FRAC_1_PI;

/// Cosines at which the rough coating's transmittance is tabulated.
pub const TRANSMITTANCE_RES: usize = 64;

/// What a plastic material's coating is, computed once per material.
#[derive(Clone, Debug, PartialEq)]
pub struct PlasticCoating {
    /// η_inside / η_outside.
    pub eta: f32,
    /// Multiplies the specular reflection (Mitsuba's `specular_reflectance`).
    pub specular: Vec3,
    pub nonlinear: bool,
    /// The share of samples given to the specular lobe before Fresnel
    /// weighs it: s̄ / (ρ̄ + s̄) over the channel means.
    pub specular_weight: f32,
    /// Reflectance of the coating from inside over a diffuse hemisphere.
    pub internal_reflectance: f32,
    /// None for a smooth coating.
    pub rough: Option<RoughCoating>,
}

/// A rough coating's microfacets and its tabulated transmittance.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughCoating {
    pub microfacet: Microfacet,
    /// Transmittance into the coating at cos θ = i / 63 (the first at 1e-6).
    pub transmittance: [f32; TRANSMITTANCE_RES],
}

impl PlasticCoating {
    /// `diffuse_mean` is the mean of the base albedo's channels (over the
    /// texture, if it is one); `roughness` None for a smooth coating.
    pub fn new(
        eta: f32,
        specular: Vec3,
        nonlinear: bool,
        diffuse_mean: f32,
        roughness: Option<Microfacet>,
    ) -> Self {
        let s_mean = (specular.x + specular.y + specular.z) / 3.0;
        let specular_weight = if diffuse_mean + s_mean > 0.0 {
            s_mean / (diffuse_mean + s_mean)
        } else {
            0.5
        };
        let (internal_reflectance, rough) = match roughness {
            None => (fresnel_diffuse_reflectance(1.0 / eta), None),
            Some(m) => {
                let m = Microfacet::new(m.kind, m.alpha.max(1e-4));
                let r = RoughCoating::new(m, eta);
                (rough_internal_reflectance(m, eta), Some(r))
            }
        };
        PlasticCoating {
            eta,
            specular,
            nonlinear,
            specular_weight,
            internal_reflectance,
            rough,
        }
    }

    /// The diffuse base's albedo after the coating's internal reflections.
    #[inline]
    fn base(&self, rho: Vec3) -> Vec3 {
        let r = self.internal_reflectance;
        if self.nonlinear {
            rho / (Vec3::ONE - rho * r)
        } else {
            rho / (1.0 - r)
        }
    }

    /// Transmittance into the coating from a direction of cosine `cos`.
    #[inline]
    fn transmittance(&self, cos: f32) -> f32 {
        match &self.rough {
            None => 1.0 - fresnel_dielectric(cos, self.eta).0,
            Some(r) => r.transmittance_at(cos),
        }
    }

    /// The probability of sampling the specular lobe, seen from `wo`.
    #[inline]
    fn specular_probability(&self, t_o: f32) -> f32 {
        let ps = (1.0 - t_o) * self.specular_weight;
        let pd = t_o * (1.0 - self.specular_weight);
        if ps + pd > 0.0 {
            ps / (ps + pd)
        } else {
            0.0
        }
    }

    /// f(wo, wi)·|cos θ_i|; for a smooth coating the diffuse part only
    /// (its mirror reflection is a delta, drawn by `sample` alone).
    pub fn eval(&self, rho: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
        let (wo, wi) = flip_up(wo, wi);
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        let (t_o, t_i) = (self.transmittance(wo.z), self.transmittance(wi.z));
        let diffuse = self.base(rho) * (FRAC_1_PI / (self.eta * self.eta) * wi.z * t_o * t_i);
        match &self.rough {
            None => diffuse,
            Some(r) => {
                let m = (wo + wi).normalize();
                let mf = r.microfacet;
                let f = fresnel_dielectric(wo.dot(m), self.eta).0;
                let g = mf.g1(wo, m) * mf.g1(wi, m);
                diffuse + self.specular * (f * mf.d(m) * g / (4.0 * wo.z))
            }
        }
    }

    /// The solid-angle density with which `sample` draws wi (for a smooth
    /// coating, of its diffuse lobe).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let (wo, wi) = flip_up(wo, wi);
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let p_spec = self.specular_probability(self.transmittance(wo.z));
        let diffuse = (1.0 - p_spec) * FRAC_1_PI * wi.z;
        match &self.rough {
            None => diffuse,
            Some(r) => {
                let m = (wo + wi).normalize();
                let mf = r.microfacet;
                diffuse + p_spec * mf.d(m) * mf.g1(wo, m) / (4.0 * wo.z)
            }
        }
    }

    /// A direction for `wo`: `u.x` below the specular probability takes
    /// the coating's reflection (rescaled, it draws the microfacet normal
    /// with `u.y`), above it the base's cosine-weighted lobe. Returns (wi,
    /// f·|cos θ_i|/pdf, pdf, delta).
    pub fn sample(&self, rho: Vec3, wo: Vec3, u: Vec2) -> Option<(Vec3, Vec3, f32, bool)> {
        let side = wo.z.signum();
        let wo_up = wo * side;
        if wo_up.z <= 0.0 {
            return None;
        }
        let t_o = self.transmittance(wo_up.z);
        let p_spec = self.specular_probability(t_o);
        let specular = u.x < p_spec;
        let u = if specular {
            Vec2::new(u.x / p_spec, u.y)
        } else {
            Vec2::new(((u.x - p_spec) / (1.0 - p_spec)).min(ONE_BELOW), u.y)
        };
        match &self.rough {
            None if specular => {
                let wi = reflect(wo);
                let f = 1.0 - t_o;
                Some((wi, self.specular * (f / p_spec), p_spec, true))
            }
            None => {
                let wi_up = sample_cosine_hemisphere(u);
                if wi_up.z <= 0.0 {
                    return None;
                }
                let pdf = (1.0 - p_spec) * FRAC_1_PI * wi_up.z;
                let f = self.eval(rho, wo_up, wi_up);
                Some((wi_up * side, f / pdf, pdf, false))
            }
            Some(r) => {
                let wi_up = if specular {
                    let m = r.microfacet.sample_visible(wo_up, u);
                    2.0 * wo_up.dot(m) * m - wo_up
                } else {
                    sample_cosine_hemisphere(u)
                };
                if wi_up.z <= 0.0 {
                    return None;
                }
                let pdf = self.pdf(wo_up, wi_up);
                if !(pdf > 0.0) {
                    return None;
                }
                let f = self.eval(rho, wo_up, wi_up);
                Some((wi_up * side, f / pdf, pdf, false))
            }
        }
    }
}

/// The largest f32 below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

impl RoughCoating {
    /// Tabulates the transmittance into the coating at `TRANSMITTANCE_RES`
    /// cosines μ_i = i/63 (μ_0 = 1e-6): ∫ G1(wt, m)(1 − F) over the normals
    /// visible from wi, wt the refracted direction.
    pub fn new(microfacet: Microfacet, eta: f32) -> Self {
        let mut transmittance = [0.0; TRANSMITTANCE_RES];
        transmittance.par_iter_mut().enumerate().for_each(|(i, t)| {
            let wi = view_at(i);
            *t = visible_normal_integral(microfacet, wi, eta, |m| {
                let c = wi.dot(m);
                let (f, cos_t) = fresnel_dielectric(c, eta);
                let e = if c > 0.0 { 1.0 / eta } else { eta };
                let wt = -e * wi + (e * c - cos_t.copysign(c)) * m;
                if wt.z * wi.z >= 0.0 {
                    return 0.0;
                }
                microfacet.g1(wt, m) * (1.0 - f)
            });
        });
        RoughCoating {
            microfacet,
            transmittance,
        }
    }

    /// The tabulated transmittance at cosine `cos`, linearly interpolated.
    #[inline]
    pub fn transmittance_at(&self, cos: f32) -> f32 {
        let x = cos * (TRANSMITTANCE_RES - 1) as f32;
        let i = (x.max(0.0) as usize).min(TRANSMITTANCE_RES - 2);
        let (a, b) = (self.transmittance[i], self.transmittance[i + 1]);
        a + (b - a) * (x - i as f32)
    }
}

/// The view direction of table entry `i`, in the xz plane.
fn view_at(i: usize) -> Vec3 {
    let mu = (i as f32 / (TRANSMITTANCE_RES - 1) as f32).max(1e-6);
    Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu)
}

/// ∫ g(m) over the normals visible from `wi`, by the Gauss–Legendre rule
/// on the square of the visible-normal sampling's inputs (32 nodes a side
/// for η > 1, 128 below, where total internal reflection makes g jump).
fn visible_normal_integral(
    microfacet: Microfacet,
    wi: Vec3,
    eta: f32,
    g: impl Fn(Vec3) -> f32,
) -> f32 {
    let (nodes, weights) = gauss_legendre(if eta > 1.0 { 32 } else { 128 });
    let mut sum = 0.0f64;
    for (y, wy) in nodes.iter().zip(&weights) {
        for (x, wx) in nodes.iter().zip(&weights) {
            let u = Vec2::new(0.5 * *x as f32 + 0.5, 0.5 * *y as f32 + 0.5);
            let m = microfacet.sample_visible(wi, u);
            sum += g(m) as f64 * wx * wy * 0.25;
        }
    }
    sum as f32
}

/// The rough coating's reflectance from inside, 2∫R(μ)μ dμ, as the mean
/// of R(μ_i)μ_i over the table's cosines (R by `visible_normal_integral`
/// with η⁻¹, the reflected direction kept above the surface).
fn rough_internal_reflectance(microfacet: Microfacet, eta: f32) -> f32 {
    let inv = 1.0 / eta;
    let sum: f32 = (0..TRANSMITTANCE_RES)
        .into_par_iter()
        .map(|i| {
            let wi = view_at(i);
            let r = visible_normal_integral(microfacet, wi, inv, |m| {
                let c = wi.dot(m);
                let wo = 2.0 * c * m - wi;
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return 0.0;
                }
                microfacet.g1(wo, m) * fresnel_dielectric(c, inv).0
            });
            r * wi.z
        })
        .sum();
    2.0 * sum / TRANSMITTANCE_RES as f32
}

/// The hemispherical average of Fresnel reflectance, 2∫F(μ)μ dμ, for
/// relative index `eta`: Egan and Hilgeman's fit below 1, d'Eon and
/// Irving's polynomial in 1/η above.
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        0.0636 * inv + eta * (eta * -1.4399 + 0.7099) + 0.6681
    } else {
        let c = [0.919317, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881];
        c.iter().rev().fold(0.0, |acc, &k| acc * inv + k)
    }
}

/// Nodes and weights of the n-point Gauss–Legendre rule on [−1, 1]
/// (Newton's method on Pₙ from Tricomi's initial guesses).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    let nf = n as f64;
    for i in 0..n.div_ceil(2) {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            // P_n(x) and P_n'(x) by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let p = if n == 0 { 1.0 } else { p1 };
            let prev = if n == 1 { 1.0 } else { p0 };
            dp = nf * (x * p - prev) / (x * x - 1.0);
            let dx = p / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        nodes[i] = -x;
        nodes[n - 1 - i] = x;
        weights[i] = w;
        weights[n - 1 - i] = w;
    }
    (nodes, weights)
}
