//! Watertight ray–triangle intersection (Woop, Benthin and Wald 2013, with
//! pbrt-v4's conservative bound on t) and the triangle's parametrization.

use crate::geometry::ray::{gamma, Ray};
use glam::{DVec3, Vec2, Vec3};

/// A hit on a triangle: distance and barycentrics (b0 + b1 + b2 = 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    pub t: f32,
    pub b: [f32; 3],
}

/// The per-ray part of the watertight test: the axis permutation that
/// makes the direction's largest component z, and the shear that maps the
/// direction to +z. Computed once per ray, not once per triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearedRay {
    origin: Vec3,
    k: [usize; 3],
    shear: Vec3,
}

impl ShearedRay {
    /// None for a zero or non-finite direction (no triangle test is defined).
    pub fn new(ray: &Ray) -> Option<Self> {
        Self::defined(ray).then(|| Self::of(ray))
    }

    /// Whether `new` gives Some: a finite direction that is not zero (its
    /// largest component, the shear's divisor, is then not zero).
    #[inline]
    pub fn defined(ray: &Ray) -> bool {
        ray.direction.is_finite() && ray.direction != Vec3::ZERO
    }

    /// `new` for a ray that is `defined`.
    #[inline]
    fn of(ray: &Ray) -> Self {
        let ad = ray.direction.abs();
        let kz = if ad.x > ad.y {
            if ad.x > ad.z {
                0
            } else {
                2
            }
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let d = ray.direction.to_array();
        ShearedRay {
            origin: ray.origin,
            k: [kx, ky, kz],
            shear: Vec3::new(-d[kx] / d[kz], -d[ky] / d[kz], 1.0 / d[kz]),
        }
    }

    /// The ray's origin (unpermuted).
    #[inline]
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// The axes that become x, y and z (z: the direction's largest).
    #[inline]
    pub fn axes(&self) -> [usize; 3] {
        self.k
    }

    /// `(−d_x/d_z, −d_y/d_z, 1/d_z)` in the permuted axes.
    #[inline]
    pub fn shear(&self) -> Vec3 {
        self.shear
    }

    #[inline]
    fn permute(&self, v: Vec3) -> Vec3 {
        let a = v.to_array();
        Vec3::new(a[self.k[0]], a[self.k[1]], a[self.k[2]])
    }
}

/// A ray's `ShearedRay`, made the first time a triangle test asks for
/// it: a ray that meets only spheres, or nothing (a camera ray into the
/// sky), never pays for its three divisions (docs/performance.md,
/// "Where the time goes": the per-sample floor).
pub struct LazySheared<'a> {
    ray: &'a Ray,
    sheared: Option<ShearedRay>,
}

impl<'a> LazySheared<'a> {
    /// None where `ShearedRay::new` is None.
    #[inline]
    pub fn new(ray: &'a Ray) -> Option<Self> {
        ShearedRay::defined(ray).then_some(LazySheared { ray, sheared: None })
    }

    #[inline(always)]
    pub fn get(&mut self) -> &ShearedRay {
        let ray = self.ray;
        self.sheared.get_or_insert_with(|| ShearedRay::of(ray))
    }
}

/// `a*b - c*d` with one rounding: the f32 products are exact in f64. (An
/// FMA-based Kahan difference is as accurate, but without a hardware FMA in
/// the default x86-64 target it becomes a slow library call.)
#[inline]
fn difference_of_products(a: f32, b: f32, c: f32, d: f32) -> f32 {
    (a as f64 * b as f64 - c as f64 * d as f64) as f32
}

/// The three edge functions of the sheared corners (x_i, y_i) in f32.
/// Rounding is monotonic, so a·b > c·d implies fl(a·b) ≥ fl(c·d): a
/// nonzero value has the exact value's sign, which is all that
/// watertightness needs (two triangles sharing an edge compute its
/// function from the same two corners, negated), and the test's bound on t
/// is pbrt-v4's for f32 edge functions. A 0 may be a rounded nonzero value.
#[inline]
fn edge_functions_f32(x: [f32; 3], y: [f32; 3]) -> [f32; 3] {
    [
        x[1] * y[2] - y[1] * x[2],
        x[2] * y[0] - y[2] * x[0],
        x[0] * y[1] - y[0] * x[1],
    ]
}

/// The edge functions with one rounding each (exact products in f64).
#[inline]
fn edge_functions_f64(x: [f32; 3], y: [f32; 3]) -> [f32; 3] {
    [
        difference_of_products(x[1], y[2], y[1], x[2]),
        difference_of_products(x[2], y[0], y[2], x[0]),
        difference_of_products(x[0], y[1], y[0], x[1]),
    ]
}

/// Whether the values have both signs: the ray passes outside.
#[inline]
fn outside(e: [f32; 3]) -> bool {
    (e[0] < 0.0 || e[1] < 0.0 || e[2] < 0.0) && (e[0] > 0.0 || e[1] > 0.0 || e[2] > 0.0)
}

/// `f`, the f32 edge functions of (x, y), where none is 0; otherwise all
/// three again with one rounding each, which gives the exact sign unless
/// the exact value is below f32's range (then 0: on the edge).
#[inline]
fn exact_where_zero(x: [f32; 3], y: [f32; 3], f: [f32; 3]) -> [f32; 3] {
    if f[0] != 0.0 && f[1] != 0.0 && f[2] != 0.0 {
        f
    } else {
        edge_functions_f64(x, y)
    }
}

/// The edge functions as the test uses them (pbrt-v4's rule): in f32, and
/// where one of them is 0, all three with one rounding each. The test
/// rejects on the f32 signs first, so a triangle the f32 values already
/// put outside stays outside.
#[inline]
pub fn edge_functions(x: [f32; 3], y: [f32; 3]) -> [f32; 3] {
    exact_where_zero(x, y, edge_functions_f32(x, y))
}

/// Intersect `ray` with the triangle (p0, p1, p2).
pub fn intersect_triangle(ray: &Ray, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<TriangleHit> {
    intersect_triangle_sheared(&ShearedRay::new(ray)?, ray.t_max, p0, p1, p2)
}

/// The watertight test for a prepared ray. Rays through a shared edge or
/// vertex of a closed mesh hit at least one of its triangles: the edge
/// functions are evaluated in the ray-aligned frame with the exact value's
/// sign ([`edge_functions`]), so neighbours agree on which side of their
/// edge a ray passes.
#[inline]
pub fn intersect_triangle_sheared(
    sr: &ShearedRay,
    t_max: f32,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
) -> Option<TriangleHit> {
    let mut p0t = sr.permute(p0 - sr.origin);
    let mut p1t = sr.permute(p1 - sr.origin);
    let mut p2t = sr.permute(p2 - sr.origin);
    let (sx, sy, sz) = (sr.shear.x, sr.shear.y, sr.shear.z);
    p0t.x += sx * p0t.z;
    p0t.y += sy * p0t.z;
    p1t.x += sx * p1t.z;
    p1t.y += sy * p1t.z;
    p2t.x += sx * p2t.z;
    p2t.y += sy * p2t.z;

    let (x, y) = ([p0t.x, p1t.x, p2t.x], [p0t.y, p1t.y, p2t.y]);
    let f = edge_functions_f32(x, y);
    if outside(f) {
        return None;
    }
    let e = exact_where_zero(x, y, f);
    if outside(e) {
        return None;
    }
    let [e0, e1, e2] = e;
    let det = e0 + e1 + e2;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    p0t.z *= sz;
    p1t.z *= sz;
    p2t.z *= sz;
    let t_scaled = e0 * p0t.z + e1 * p1t.z + e2 * p2t.z;
    if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
        return None;
    }
    if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
        return None;
    }
    let inv_det = 1.0 / det;
    let b = [e0 * inv_det, e1 * inv_det, e2 * inv_det];
    let t = t_scaled * inv_det;
    if !(t < t_max) {
        return None;
    }

    // Reject t unless it is certainly positive, given the rounding error of
    // everything above (pbrt-v4, section 6.8.6).
    let max_zt = Vec3::new(p0t.z, p1t.z, p2t.z).abs().max_element();
    let delta_z = gamma(3) * max_zt;
    let max_xt = Vec3::new(p0t.x, p1t.x, p2t.x).abs().max_element();
    let max_yt = Vec3::new(p0t.y, p1t.y, p2t.y).abs().max_element();
    let delta_x = gamma(5) * (max_xt + max_zt);
    let delta_y = gamma(5) * (max_yt + max_zt);
    let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = Vec3::new(e0, e1, e2).abs().max_element();
    let delta_t =
        3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
    if t <= delta_t {
        return None;
    }
    Some(TriangleHit { t, b })
}

/// The geometry of a triangle at a point, from its corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleGeometry {
    pub p: Vec3,
    pub p_error: Vec3,
    /// Unit geometric normal, `(p1 − p0) × (p2 − p0)`: the side from which
    /// the corners wind counter-clockwise.
    pub n: Vec3,
    pub uv: Vec2,
    pub dpdu: Vec3,
    pub dpdv: Vec3,
}

/// Position, error bound, normal, uv and the constant partials `dpdu`,
/// `dpdv` from the notes' 2×2 system
/// `(p_i − p_2) = (u_i − u_2) ∂p/∂u + (v_i − v_2) ∂p/∂v`, i = 0, 1.
/// When the uv determinant vanishes (degenerate or missing uvs), the
/// partials are any orthogonal pair spanning the triangle's plane.
pub fn triangle_geometry(p: [Vec3; 3], uv: [Vec2; 3], b: [f32; 3]) -> TriangleGeometry {
    let mut g = triangle_point(p, uv, b);
    (g.dpdu, g.dpdv) = triangle_partials(p, uv, g.n);
    g
}

/// [`triangle_geometry`] without the partials (left zero): for hits that
/// have no use for them (no ray differentials, and an isotropic BSDF,
/// whose shading frame needs only the normal).
pub fn triangle_point(p: [Vec3; 3], uv: [Vec2; 3], b: [f32; 3]) -> TriangleGeometry {
    let pos = p[0] * b[0] + p[1] * b[1] + p[2] * b[2];
    let p_error = gamma(7) * ((p[0] * b[0]).abs() + (p[1] * b[1]).abs() + (p[2] * b[2]).abs());
    let cross = (p[1] - p[0]).cross(p[2] - p[0]);
    let len2 = cross.length_squared();
    let n = if len2 > f32::MIN_POSITIVE && len2.is_finite() {
        cross / len2.sqrt()
    } else {
        // Tiny or huge triangles: f64 does not underflow or overflow here.
        let c = area_vector(p);
        if c.length_squared() > 0.0 {
            c.normalize().as_vec3()
        } else {
            Vec3::Z
        }
    };
    let uv_hit = uv[0] * b[0] + uv[1] * b[1] + uv[2] * b[2];
    TriangleGeometry {
        p: pos,
        p_error,
        n,
        uv: uv_hit,
        dpdu: Vec3::ZERO,
        dpdv: Vec3::ZERO,
    }
}

/// ∂p/∂u and ∂p/∂v of the linear parametrization fixed by the corners.
pub fn triangle_partials(p: [Vec3; 3], uv: [Vec2; 3], n: Vec3) -> (Vec3, Vec3) {
    let duv02 = (uv[0] - uv[2]).as_dvec2();
    let duv12 = (uv[1] - uv[2]).as_dvec2();
    let dp02: DVec3 = (p[0] - p[2]).as_dvec3();
    let dp12: DVec3 = (p[1] - p[2]).as_dvec3();
    let det = duv02.x * duv12.y - duv02.y * duv12.x;
    let scale = duv02.abs().max_element().max(duv12.abs().max_element());
    if det.abs() > 1e-12 * scale * scale && det.is_finite() {
        let inv = 1.0 / det;
        let dpdu = (dp02 * duv12.y - dp12 * duv02.y) * inv;
        let dpdv = (dp12 * duv02.x - dp02 * duv12.x) * inv;
        if dpdu.cross(dpdv).length_squared() > 0.0 && dpdu.is_finite() && dpdv.is_finite() {
            return (dpdu.as_vec3(), dpdv.as_vec3());
        }
    }
    let f = crate::geometry::Frame::from_normal(n);
    (f.s, f.t)
}

/// Twice the area's vector: `(p1 − p0) × (p2 − p0)`, computed in f64.
pub fn area_vector(p: [Vec3; 3]) -> DVec3 {
    (p[1] - p[0]).as_dvec3().cross((p[2] - p[0]).as_dvec3())
}
