//! Microfacet distributions: GGX (Trowbridge–Reitz), with sampling of the
//! visible normals (Heitz 2018), and Beckmann, with Smith's masking in the
//! rational approximation of Walter et al. (2007) and the visible normals
//! sampled by inverting their slope distribution (Heitz and d'Eon 2014)
//! numerically, as Mitsuba 3 defines both. Each is isotropic (one α, an
//! `f32`) or anisotropic ([`Anisotropic`]: α_u along the shading frame's s
//! axis, α_v along t); the anisotropic surface is the isotropic one of
//! unit roughness stretched by (α_u, α_v), which is how its masking and
//! sampling are computed.

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// A microfacet surface's roughness: one α (`f32`) or α_u, α_v
/// ([`Anisotropic`]). What differs between the two is here; the
/// distributions are written once over it. The isotropic forms are the
/// anisotropic ones at α_u = α_v in fewer operations (no azimuth, no
/// division by each α), and they are what the eight-lane kernel, which
/// takes isotropic surfaces only, computes to the bit.
pub trait Roughness: Copy + std::fmt::Debug + PartialEq {
    /// (α_u, α_v): the scales along s and t that stretch the surface of
    /// unit roughness into this one.
    fn stretch(self) -> (f32, f32);
    /// α(ω)², the roughness seen along `w`'s azimuth φ:
    /// cos²φ α_u² + sin²φ α_v².
    fn projected_alpha2(self, w: Vec3) -> f32;
    /// GGX's D(m) for m.z > 0.
    fn ggx_d(self, m: Vec3) -> f32;
    /// Beckmann's D(m) for m.z > 0.
    fn beckmann_d(self, m: Vec3) -> f32;
}

impl Roughness for f32 {
    #[inline(always)]
    fn stretch(self) -> (f32, f32) {
        (self, self)
    }

    #[inline(always)]
    fn projected_alpha2(self, _: Vec3) -> f32 {
        self * self
    }

    #[inline(always)]
    fn ggx_d(self, m: Vec3) -> f32 {
        let a2 = self * self;
        let c2 = m.z * m.z;
        let t = c2 * (a2 - 1.0) + 1.0;
        a2 / (PI * t * t)
    }

    #[inline(always)]
    fn beckmann_d(self, m: Vec3) -> f32 {
        let a2 = self * self;
        let c2 = m.z * m.z;
        (-(m.x * m.x + m.y * m.y) / (a2 * c2)).exp() / (PI * a2 * c2 * c2)
    }
}

/// Anisotropic roughness: α_u along the shading frame's s axis (∂p/∂u),
/// α_v along t, as Mitsuba's `alpha_u` and `alpha_v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anisotropic {
    pub alpha_u: f32,
    pub alpha_v: f32,
}

impl Roughness for Anisotropic {
    #[inline(always)]
    fn stretch(self) -> (f32, f32) {
        (self.alpha_u, self.alpha_v)
    }

    #[inline(always)]
    fn projected_alpha2(self, w: Vec3) -> f32 {
        let (x2, y2) = (w.x * w.x, w.y * w.y);
        let r2 = x2 + y2;
        if r2 == 0.0 {
            // Along the normal: no azimuth, and nothing is masked.
            return self.alpha_u * self.alpha_u;
        }
        (x2 * (self.alpha_u * self.alpha_u) + y2 * (self.alpha_v * self.alpha_v)) / r2
    }

    #[inline(always)]
    fn ggx_d(self, m: Vec3) -> f32 {
        let (x, y) = (m.x / self.alpha_u, m.y / self.alpha_v);
        let t = x * x + y * y + m.z * m.z;
        1.0 / (PI * self.alpha_u * self.alpha_v * t * t)
    }

    #[inline(always)]
    fn beckmann_d(self, m: Vec3) -> f32 {
        let (x, y) = (m.x / self.alpha_u, m.y / self.alpha_v);
        let c2 = m.z * m.z;
        (-(x * x + y * y) / c2).exp() / (PI * self.alpha_u * self.alpha_v * c2 * c2)
    }
}

/// The GGX distribution of roughness `alpha`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx<R: Roughness = f32> {
    pub alpha: R,
}

impl<R: Roughness> Ggx<R> {
    /// D(m), normalized so that ∫ D(m) cos θ_m dm = 1.
    #[inline(always)]
    pub fn d(&self, m: Vec3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        self.alpha.ggx_d(m)
    }

    /// Smith's masking G1(v, m).
    #[inline(always)]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f32 {
        if v.dot(m) * v.z <= 0.0 {
            return 0.0;
        }
        let c2 = v.z * v.z;
        if c2 >= 1.0 {
            return 1.0;
        }
        let tan2 = (1.0 - c2) / c2;
        2.0 / (1.0 + (1.0 + self.alpha.projected_alpha2(v) * tan2).sqrt())
    }

    /// Separable shadowing-masking G1(wi)·G1(wo), as Mitsuba 3 uses.
    #[inline(always)]
    pub fn g(&self, wo: Vec3, wi: Vec3, m: Vec3) -> f32 {
        self.g1(wo, m) * self.g1(wi, m)
    }

    /// Density of visible normals seen from `wo` (wo.z > 0).
    #[inline(always)]
    pub fn pdf_visible(&self, wo: Vec3, m: Vec3) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo, m) * wo.dot(m).max(0.0) * self.d(m) / wo.z
    }

    /// Sample a visible normal from `wo` (wo.z > 0).
    #[inline(always)]
    pub fn sample_visible(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let (start, phi) = self.visible_start(wo, u);
        let (sin, cos) = crate::geometry::trig::sin_cos(phi);
        self.visible_end(&start, cos, sin)
    }

    /// `sample_visible` up to the sine and cosine of its angle φ, which it
    /// returns with the rest's inputs (the eight-lane kernel takes them for
    /// all its lanes at once between the two halves).
    #[inline(always)]
    pub fn visible_start(&self, wo: Vec3, u: Vec2) -> (VisibleStart, f32) {
        let (au, av) = self.alpha.stretch();
        let vh = Vec3::new(au * wo.x, av * wo.y, wo.z).normalize();
        let lensq = vh.x * vh.x + vh.y * vh.y;
        let t1 = if lensq > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        (VisibleStart { vh, t1, t2, r }, phi)
    }

    /// The rest of `sample_visible`, from cos φ and sin φ.
    #[inline(always)]
    pub fn visible_end(&self, s: &VisibleStart, cos_phi: f32, sin_phi: f32) -> Vec3 {
        let (au, av) = self.alpha.stretch();
        let (vh, t1, t2, r) = (s.vh, s.t1, s.t2, s.r);
        let p1 = r * cos_phi;
        let mut p2 = r * sin_phi;
        let s = 0.5 * (1.0 + vh.z);
        p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        Vec3::new(au * nh.x, av * nh.y, nh.z.max(1e-7)).normalize()
    }
}

/// What `Ggx::visible_end` needs of `visible_start`: the view direction in
/// the hemisphere configuration, a frame about it, the disk radius.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VisibleStart {
    pub vh: Vec3,
    pub t1: Vec3,
    pub t2: Vec3,
    pub r: f32,
}

/// Which microfacet distribution a rough surface has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetKind {
    Ggx,
    Beckmann,
}

/// The Beckmann distribution of roughness `alpha` (the RMS slope, along
/// s and t apart for an anisotropic surface).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beckmann<R: Roughness = f32> {
    pub alpha: R,
}

impl<R: Roughness> Beckmann<R> {
    /// D(m) = exp(−tan²θ (cos²φ/α_u² + sin²φ/α_v²)) / (π α_u α_v cos⁴θ),
    /// normalized so that ∫ D(m) cos θ_m dm = 1.
    #[inline]
    pub fn d(&self, m: Vec3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let r = self.alpha.beckmann_d(m);
        // Mitsuba drops densities too small to matter elsewhere.
        if r * m.z > 1e-20 {
            r
        } else {
            0.0
        }
    }

    /// Smith's masking G1(v, m), by the rational fit in a = 1/(α(v) tan θ)
    /// (within 0.35% of the exact (erf-based) function; 1 from a = 1.6).
    #[inline]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f32 {
        if v.dot(m) * v.z <= 0.0 {
            return 0.0;
        }
        let xy = self.alpha.projected_alpha2(v) * (v.x * v.x + v.y * v.y);
        if xy == 0.0 {
            return 1.0;
        }
        let a = (v.z * v.z / xy).sqrt();
        if a >= 1.6 {
            return 1.0;
        }
        (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a)
    }

    /// Density of the normals visible from `wo` (wo.z > 0).
    #[inline]
    pub fn pdf_visible(&self, wo: Vec3, m: Vec3) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo, m) * wo.dot(m).abs() * self.d(m) / wo.z
    }

    /// A normal visible from `wo` (wo.z > 0): the view stretched to unit
    /// roughness, a slope drawn from the unit distribution of slopes seen
    /// from it, rotated to the view's azimuth and unstretched.
    pub fn sample_visible(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let (au, av) = self.alpha.stretch();
        let w = Vec3::new(au * wo.x, av * wo.y, wo.z).normalize();
        let sin_theta = (1.0 - w.z * w.z).max(0.0).sqrt();
        let (cos_phi, sin_phi) = if sin_theta == 0.0 {
            (1.0, 0.0)
        } else {
            (
                (w.x / sin_theta).clamp(-1.0, 1.0),
                (w.y / sin_theta).clamp(-1.0, 1.0),
            )
        };
        let s = beckmann_unit_slope(w.z, u);
        let sx = (cos_phi * s.x - sin_phi * s.y) * au;
        let sy = (sin_phi * s.x + cos_phi * s.y) * av;
        Vec3::new(-sx, -sy, 1.0).normalize()
    }
}

/// A slope of the unit-roughness Beckmann surface seen from a direction of
/// cosine `cos_theta`, distributed as the visible slopes are: the x slope
/// by inverting its CDF in the erf domain (three Newton steps from the
/// exact solution at grazing view), the y slope a Gaussian.
fn beckmann_unit_slope(cos_theta: f32, u: Vec2) -> Vec2 {
    let tan_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt() / cos_theta;
    let cot_theta = 1.0 / tan_theta;
    let max = erf(cot_theta);
    let u = u.clamp(Vec2::splat(1e-6), Vec2::splat(1.0 - 1e-6));
    let mut x = max - (max + 1.0) * erf((-u.x.ln()).sqrt());
    let inv_sqrt_pi = 0.564_189_6_f32;
    let target = u.x * (1.0 + max + inv_sqrt_pi * tan_theta * (-cot_theta * cot_theta).exp());
    for _ in 0..3 {
        let slope = erfinv(x);
        let value = 1.0 + x + inv_sqrt_pi * tan_theta * (-slope * slope).exp() - target;
        let derivative = 1.0 - slope * tan_theta;
        x -= value / derivative;
    }
    Vec2::new(erfinv(x), erfinv(2.0 * u.y - 1.0))
}

/// The error function, within 1.5e-7 (Abramowitz and Stegun 7.1.26).
pub fn erf(x: f32) -> f32 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let p = t
        * (0.254_829_6
            + t * (-0.284_496_74 + t * (1.421_413_7 + t * (-1.453_152 + t * 1.061_405_4))));
    let y = 1.0 - p * (-x * x).exp();
    y.copysign(x)
}

/// The inverse error function on (−1, 1) (Giles 2010, single precision).
pub fn erfinv(x: f32) -> f32 {
    let w = -((1.0 - x) * (1.0 + x)).ln();
    let p = if w < 5.0 {
        let w = w - 2.5;
        let mut p = 2.810_226_4e-8;
        p = 3.432_739_4e-7 + p * w;
        p = -3.523_387_7e-6 + p * w;
        p = -4.391_506_5e-6 + p * w;
        p = 2.185_808_7e-4 + p * w;
        p = -1.253_725e-3 + p * w;
        p = -4.177_681_6e-3 + p * w;
        p = 2.466_407_3e-1 + p * w;
        1.501_409_4 + p * w
    } else {
        let w = w.sqrt() - 3.0;
        let mut p = -2.002_142_6e-4;
        p = 1.009_505_6e-4 + p * w;
        p = 1.349_343_2e-3 + p * w;
        p = -3.673_428_4e-3 + p * w;
        p = 5.739_507_7e-3 + p * w;
        p = -7.622_461_3e-3 + p * w;
        p = 9.438_870_5e-3 + p * w;
        p = 1.001_674 + p * w;
        2.832_976_8 + p * w
    };
    p * x
}

/// A microfacet distribution of either kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet<R: Roughness = f32> {
    pub kind: MicrofacetKind,
    pub alpha: R,
}

impl<R: Roughness> Microfacet<R> {
    pub fn new(kind: MicrofacetKind, alpha: R) -> Self {
        Microfacet { kind, alpha }
    }

    #[inline]
    pub fn d(&self, m: Vec3) -> f32 {
        match self.kind {
            MicrofacetKind::Ggx => Ggx { alpha: self.alpha }.d(m),
            MicrofacetKind::Beckmann => Beckmann { alpha: self.alpha }.d(m),
        }
    }

    #[inline]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f32 {
        match self.kind {
            MicrofacetKind::Ggx => Ggx { alpha: self.alpha }.g1(v, m),
            MicrofacetKind::Beckmann => Beckmann { alpha: self.alpha }.g1(v, m),
        }
    }

    #[inline]
    pub fn pdf_visible(&self, wo: Vec3, m: Vec3) -> f32 {
        match self.kind {
            MicrofacetKind::Ggx => Ggx { alpha: self.alpha }.pdf_visible(wo, m),
            MicrofacetKind::Beckmann => Beckmann { alpha: self.alpha }.pdf_visible(wo, m),
        }
    }

    #[inline]
    pub fn sample_visible(&self, wo: Vec3, u: Vec2) -> Vec3 {
        match self.kind {
            MicrofacetKind::Ggx => Ggx { alpha: self.alpha }.sample_visible(wo, u),
            MicrofacetKind::Beckmann => Beckmann { alpha: self.alpha }.sample_visible(wo, u),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2 as FRAC_PI_2_F32;
    use std::f64::consts::{FRAC_PI_2, PI as PI64};

    /// ∫ over the upper hemisphere of `f`, by the midpoint rule in (s, φ)
    /// with θ = (π/2) s², dense about the normal where the narrow lobes
    /// are, and many azimuths for lobes narrow in φ.
    fn hemisphere_integral(f: impl Fn(Vec3) -> f64) -> f64 {
        let (ns, np) = (1500, 1536);
        let mut sum = 0.0;
        for i in 0..ns {
            let s = (i as f64 + 0.5) / ns as f64;
            let theta = FRAC_PI_2 * s * s;
            // dθ = π s ds; dω = sin θ dθ dφ.
            let weight = theta.sin() * PI64 * s;
            let (sin_t, cos_t) = theta.sin_cos();
            for j in 0..np {
                let phi = 2.0 * PI64 * (j as f64 + 0.5) / np as f64;
                let v = Vec3::new(
                    (sin_t * phi.cos()) as f32,
                    (sin_t * phi.sin()) as f32,
                    cos_t as f32,
                );
                sum += f(v) * weight;
            }
        }
        sum * (2.0 * PI64 / np as f64) / ns as f64
    }

    fn direction(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    const ANISOTROPIC: [Anisotropic; 2] = [
        Anisotropic {
            alpha_u: 0.05,
            alpha_v: 0.4,
        },
        Anisotropic {
            alpha_u: 0.3,
            alpha_v: 0.12,
        },
    ];

    /// ∫ D(m) cos θ_m dm = 1 (the microfacets project onto the surface's
    /// area) and ∫ G1(ω, m) max(0, ω·m) D(m) dm = cos θ_ω (the visible
    /// normals project onto the surface seen from ω), the identities that
    /// make D a distribution of normals and G1 its Smith masking. GGX's
    /// G1 is exact; Beckmann's is a rational fit within 0.35% of Smith's,
    /// which bounds its second integral's error. The quadrature itself is
    /// good to about 1e-7 here.
    #[test]
    fn anisotropic_distributions_project_to_the_surface_and_mask_as_smith() {
        for kind in [MicrofacetKind::Ggx, MicrofacetKind::Beckmann] {
            let fit = match kind {
                MicrofacetKind::Ggx => 0.0,
                MicrofacetKind::Beckmann => 0.0035,
            };
            for alpha in ANISOTROPIC {
                let mf = Microfacet::new(kind, alpha);
                let area = hemisphere_integral(|m| mf.d(m) as f64 * m.z as f64);
                assert!(
                    (area - 1.0).abs() < 1e-5,
                    "{kind:?} {alpha:?}: ∫D cos = {area}"
                );
                for theta in [0.4f32, 1.2] {
                    for phi in [0.0f32, FRAC_PI_2_F32, 2.3] {
                        let w = direction(theta, phi);
                        let seen = hemisphere_integral(|m| {
                            (mf.g1(w, m) * w.dot(m).max(0.0) * mf.d(m)) as f64
                        });
                        let ratio = seen / w.z as f64;
                        assert!(
                            (ratio - 1.0).abs() < fit + 1e-5,
                            "{kind:?} {alpha:?} θ {theta} φ {phi}: ∫G1 ω·m D / cos θ = {ratio}"
                        );
                    }
                }
            }
        }
    }

    /// α_u is the roughness along s (x), α_v along t (y): with α_u < α_v
    /// the normals spread less along s, and a view tilted along s is
    /// masked less than one tilted as far along t.
    #[test]
    fn alpha_u_is_the_roughness_along_s() {
        let alpha = ANISOTROPIC[0];
        for kind in [MicrofacetKind::Ggx, MicrofacetKind::Beckmann] {
            let mf = Microfacet::new(kind, alpha);
            let (along_s, along_t) = (direction(0.2, 0.0), direction(0.2, FRAC_PI_2_F32));
            assert!(mf.d(along_s) < 0.1 * mf.d(along_t), "{kind:?}");
            let (view_s, view_t) = (direction(1.45, 0.0), direction(1.45, FRAC_PI_2_F32));
            assert!(
                mf.g1(view_s, Vec3::Z) > mf.g1(view_t, Vec3::Z) + 0.1,
                "{kind:?}"
            );
        }
    }

    /// At α_u = α_v the anisotropic formulas are the isotropic ones (to
    /// rounding: they are computed another way).
    #[test]
    fn equal_alphas_give_the_isotropic_distribution() {
        for kind in [MicrofacetKind::Ggx, MicrofacetKind::Beckmann] {
            for a in [0.05f32, 0.3, 0.9] {
                let iso = Microfacet::new(kind, a);
                let aniso = Microfacet::new(
                    kind,
                    Anisotropic {
                        alpha_u: a,
                        alpha_v: a,
                    },
                );
                for (i, (theta, phi)) in [(0.0f32, 0.0f32), (0.1, 0.7), (0.6, 2.0), (1.3, -1.1)]
                    .into_iter()
                    .enumerate()
                {
                    let m = direction(theta, phi);
                    let w = direction(0.2 + 0.4 * i as f32, 1.0 - phi);
                    let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * x.abs().max(1e-3);
                    assert!(close(iso.d(m), aniso.d(m)), "{kind:?} α {a}: D");
                    assert!(close(iso.g1(w, m), aniso.g1(w, m)), "{kind:?} α {a}: G1");
                }
            }
        }
    }
}
