//! The GGX (Trowbridge–Reitz) isotropic microfacet distribution, with
//! sampling of the visible normals (Heitz 2018).

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    pub alpha: f32,
}

impl Ggx {
    /// D(m), normalized so that ∫ D(m) cos θ_m dm = 1.
    #[inline(always)]
    pub fn d(&self, m: Vec3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let c2 = m.z * m.z;
        let t = c2 * (a2 - 1.0) + 1.0;
        a2 / (PI * t * t)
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
        2.0 / (1.0 + (1.0 + self.alpha * self.alpha * tan2).sqrt())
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
        let a = self.alpha;
        let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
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
        let a = self.alpha;
        let (vh, t1, t2, r) = (s.vh, s.t1, s.t2, s.r);
        let p1 = r * cos_phi;
        let mut p2 = r * sin_phi;
        let s = 0.5 * (1.0 + vh.z);
        p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-7)).normalize()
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
