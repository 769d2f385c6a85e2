//! Ray differentials: the lecture notes' `(π∘τ)⁻¹` linearization, how the
//! surface coordinates change as the sample moves on the film.
//!
//! A ray carries two offset rays, the rays through film positions a small
//! step right and a small step down. At a hit they are intersected with the
//! tangent plane, which gives `∂p/∂x` and `∂p/∂y`; writing those in the
//! basis of `∂p/∂u`, `∂p/∂v` (least squares, as the 3×2 system is
//! overdetermined) gives `∂(u,v)/∂x` and `∂(u,v)/∂y`. Through a specular
//! reflection or refraction the offset rays are moved to the new direction
//! to first order, which needs how the shading normal changes across the
//! surface (`∂n/∂u`, `∂n/∂v`).
//!
//! Differentials are finite steps, not infinitesimals: every quantity here
//! is "per step", and the step is chosen by the camera (one pixel scaled by
//! `1/√spp`, see `Camera::generate_ray_differential`). The ratios are
//! frame-independent, so the render frame's scaling does not change them.

use glam::{DVec3, Vec2, Vec3};

/// The two offset rays of a ray: through the film position one step right
/// (`rx_…`) and one step down (`ry_…`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayDifferential {
    pub rx_origin: Vec3,
    pub rx_direction: Vec3,
    pub ry_origin: Vec3,
    pub ry_direction: Vec3,
    /// Where the footprint is centred, from the ray, in steps along x and
    /// y: the centre of the film cell the camera sample lies in
    /// (`Camera::cell_centre`), so that a texture is averaged over the
    /// sample's whole cell rather than over a cell-sized box about the
    /// sample. Kept through specular bounces (it is a film position).
    pub centre: Vec2,
    /// The camera's own rays through the film around the sample, for the
    /// exact footprint of its cell at the first hit; None after a specular
    /// bounce.
    pub camera: Option<CameraCell>,
}

/// A pinhole camera ray's neighbours: the ray through the film position
/// `(s, t)` steps from the sample runs from the eye along
/// `d + s·dx + t·dy` (unnormalized; `d` the ray's unit direction), the eye
/// lying `shift` behind the ray's origin along `d`. Exact, as the
/// unnormalized direction is linear in the film position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraCell {
    pub dx: Vec3,
    pub dy: Vec3,
    pub shift: f32,
}

impl CameraCell {
    /// How far from affine the map of the cell `centre` steps away, of a
    /// ray along `d`, onto a plane with normal `n` is: the relative change
    /// of `n·w` across the cell (`CellMap`'s `|da| + |db|`), for a few
    /// products.
    pub fn bend(&self, centre: Vec2, d: Vec3, n: Vec3) -> f32 {
        let d0 = n.dot(d + self.dx * centre.x + self.dy * centre.y);
        (n.dot(self.dx).abs() + n.dot(self.dy).abs()) / d0.abs()
    }
}

/// The map from a film cell to the surface coordinates it sees:
/// `(s, t) ∈ [−½, ½]²` steps from the cell's centre go to
/// `uv + (n0 + s·na + t·nb) / (1 + s·da + t·db)`, `uv` being the sample's
/// own surface coordinates. A plane seen through a pinhole maps the film
/// to it projectively, so the cells' maps tile the surface exactly, where
/// first-order footprints would overlap and leave gaps; elsewhere (after a
/// specular bounce) the map is the affine footprint (`da = db = 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellMap {
    pub n0: Vec2,
    pub na: Vec2,
    pub nb: Vec2,
    pub da: f32,
    pub db: f32,
}

impl CellMap {
    /// The affine footprint with sides `duvdx`, `duvdy` per step, whose
    /// cell's centre lies `centre` (in uv) from the sample.
    pub fn affine(centre: Vec2, duvdx: Vec2, duvdy: Vec2) -> Self {
        CellMap {
            n0: centre,
            na: duvdx,
            nb: duvdy,
            da: 0.0,
            db: 0.0,
        }
    }

    /// The exact map of the cell `centre` steps from a camera ray (`o`,
    /// unit `d`) whose neighbours `cell` gives, onto the plane through its
    /// hit `p` with normal `n` and partials `dpdu`, `dpdv`. None where the
    /// plane is (nearly) edge-on somewhere in the cell, or the partials
    /// are degenerate.
    #[allow(clippy::too_many_arguments)]
    pub fn through_camera(
        cell: &CameraCell,
        centre: Vec2,
        o: Vec3,
        d: Vec3,
        p: Vec3,
        n: Vec3,
        dpdu: Vec3,
        dpdv: Vec3,
    ) -> Option<Self> {
        let ls = LeastSquares::new(dpdu, dpdv)?;
        // The cell's rays leave the eye, `dist` before p along d, along
        // w = d + Δ, Δ = (centre.x + s)·dx + (centre.y + t)·dy, and meet
        // the plane `dist·(n·d)/(n·w)` along w: their offset from p is
        // dist·((n·d)·Δ − (n·Δ)·d)/(n·w), written so that nothing as large
        // as the distance cancels. Its surface coordinates follow by M.
        let dist = (p - o).dot(d) + cell.shift;
        let nd = n.dot(d);
        let md = ls.solve(d);
        let part = |delta: Vec3| (ls.solve(delta) * nd - md * n.dot(delta)) * dist;
        let delta0 = cell.dx * centre.x + cell.dy * centre.y;
        let d0 = nd + n.dot(delta0);
        if d0 == 0.0 || !d0.is_finite() {
            return None;
        }
        let inv = 1.0 / d0;
        let map = CellMap {
            n0: part(delta0) * inv,
            na: part(cell.dx) * inv,
            nb: part(cell.dy) * inv,
            da: n.dot(cell.dx) * inv,
            db: n.dot(cell.dy) * inv,
        };
        // n·w keeps its sign over the cell (it is linear: its corners
        // bound it), with a margin that bounds the map's stretch.
        let low = 1.0 - 0.5 * (map.da.abs() + map.db.abs());
        (low > 0.25 && map.n0.is_finite() && map.na.is_finite() && map.nb.is_finite())
            .then_some(map)
    }

    /// The uv offset from the sample of film position `(s, t)` in the cell.
    #[inline(always)]
    pub fn at(&self, s: f32, t: f32) -> Vec2 {
        (self.n0 + self.na * s + self.nb * t) / (1.0 + self.da * s + self.db * t)
    }

    /// The map in texture coordinates `uv·scale + offset` (offsets scale
    /// with it).
    pub fn scaled(&self, scale: Vec2) -> Self {
        CellMap {
            n0: self.n0 * scale,
            na: self.na * scale,
            nb: self.nb * scale,
            ..*self
        }
    }
}

/// How the hit point and its surface coordinates change per film step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceDifferentials {
    pub dpdx: Vec3,
    pub dpdy: Vec3,
    /// (∂u/∂x, ∂v/∂x).
    pub duvdx: Vec2,
    /// (∂u/∂y, ∂v/∂y).
    pub duvdy: Vec2,
}

/// Where the ray (origin `o`, direction `d`) meets the plane through `p`
/// with normal `n`, in f64 (the offset from `p` is small against `p`).
fn plane_hit(o: Vec3, d: Vec3, p: DVec3, n: DVec3) -> Option<DVec3> {
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let denom = n.dot(d);
    if denom == 0.0 || !denom.is_finite() {
        return None;
    }
    let t = n.dot(p - o) / denom;
    let hit = o + d * t;
    hit.is_finite().then_some(hit)
}

/// Least-squares coordinates in the basis (`e0`, `e1`): the normal
/// equations of `a e0 + b e1 ≈ w`, their inverse computed once for both
/// film steps. f32 suffices here: the partials are f32 and the 2×2 system
/// of a non-degenerate basis is well conditioned.
struct LeastSquares {
    e0: Vec3,
    e1: Vec3,
    /// Rows of the inverse of [[e0·e0, e0·e1], [e0·e1, e1·e1]].
    inv: [Vec2; 2],
}

impl LeastSquares {
    /// None when the basis is degenerate.
    fn new(e0: Vec3, e1: Vec3) -> Option<Self> {
        let (a00, a01, a11) = (e0.dot(e0), e0.dot(e1), e1.dot(e1));
        let det = a00 * a11 - a01 * a01;
        if !(det > 1e-12 * a00 * a11) || !det.is_finite() {
            return None;
        }
        let k = 1.0 / det;
        Some(LeastSquares {
            e0,
            e1,
            inv: [Vec2::new(a11 * k, -a01 * k), Vec2::new(-a01 * k, a00 * k)],
        })
    }

    fn solve(&self, w: Vec3) -> Vec2 {
        let b = Vec2::new(self.e0.dot(w), self.e1.dot(w));
        let r = Vec2::new(self.inv[0].dot(b), self.inv[1].dot(b));
        if r.is_finite() {
            r
        } else {
            Vec2::ZERO
        }
    }
}

impl SurfaceDifferentials {
    /// The differentials at a hit at `p` with normal `n` (any side) and
    /// partials `dpdu`, `dpdv`, for a ray with offset rays `rd`. Zero (a
    /// point footprint) when an offset ray runs parallel to the tangent
    /// plane.
    pub fn at_hit(rd: &RayDifferential, p: Vec3, n: Vec3, dpdu: Vec3, dpdv: Vec3) -> Self {
        let (p64, n64) = (p.as_dvec3(), n.as_dvec3());
        let (Some(px), Some(py)) = (
            plane_hit(rd.rx_origin, rd.rx_direction, p64, n64),
            plane_hit(rd.ry_origin, rd.ry_direction, p64, n64),
        ) else {
            return SurfaceDifferentials::default();
        };
        let (dpdx, dpdy) = ((px - p64).as_vec3(), (py - p64).as_vec3());
        let (duvdx, duvdy) = match LeastSquares::new(dpdu, dpdv) {
            Some(ls) => (ls.solve(dpdx), ls.solve(dpdy)),
            None => (Vec2::ZERO, Vec2::ZERO),
        };
        SurfaceDifferentials {
            dpdx,
            dpdy,
            duvdx,
            duvdy,
        }
    }

    /// How far (u, v) moves, to first order, over `centre` steps along the
    /// film (a ray's `RayDifferential::centre`).
    pub fn uv_offset(&self, centre: Vec2) -> Vec2 {
        self.duvdx * centre.x + self.duvdy * centre.y
    }

    /// ∂n/∂x and ∂n/∂y by the chain rule.
    pub fn normal_derivatives(&self, dndu: Vec3, dndv: Vec3) -> (Vec3, Vec3) {
        (
            dndu * self.duvdx.x + dndv * self.duvdx.y,
            dndu * self.duvdy.x + dndv * self.duvdy.y,
        )
    }
}

/// The local surface a specular bounce happens at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpecularVertex {
    /// Origin of the continuing ray (the hit point, offset off the surface).
    pub origin: Vec3,
    /// Direction of the ray that arrived (unit).
    pub d: Vec3,
    /// Unit shading normal and its derivatives along u and v.
    pub ns: Vec3,
    pub dndu: Vec3,
    pub dndv: Vec3,
}

impl SpecularVertex {
    /// The offset rays after a mirror reflection into `wi`, to first order:
    /// `wi = −wo + 2(wo·n)n`, differentiated along each film step.
    pub fn reflect(
        &self,
        rd: &RayDifferential,
        sd: &SurfaceDifferentials,
        wi: Vec3,
    ) -> RayDifferential {
        let wo = -self.d;
        let n = self.ns;
        let (dndx, dndy) = sd.normal_derivatives(self.dndu, self.dndv);
        let step = |d_offset: Vec3, dndx: Vec3| {
            // d(wo) is minus the change of the arriving direction.
            let dwo = -(d_offset - self.d);
            let dcos = dwo.dot(n) + wo.dot(dndx);
            wi - dwo + 2.0 * (wo.dot(n) * dndx + dcos * n)
        };
        RayDifferential {
            rx_origin: self.origin + sd.dpdx,
            rx_direction: step(rd.rx_direction, dndx),
            ry_origin: self.origin + sd.dpdy,
            ry_direction: step(rd.ry_direction, dndy),
            centre: rd.centre,
            camera: None,
        }
    }

    /// The offset rays after a refraction into `wi`, where `eta` is the
    /// ratio of the indices of refraction, incident side over transmitted
    /// side. With n on wo's side, c = wo·n and cos θt = −wi·n,
    /// `wi = −η wo + μ n` with `μ = η c − cos θt`; since
    /// cos²θt = 1 − η²(1 − c²), `dμ = (η − η² c / cos θt) dc`,
    /// `dc = dwo·n + wo·dn`, and `dwi = −η dwo + μ dn + dμ n`.
    pub fn refract(
        &self,
        rd: &RayDifferential,
        sd: &SurfaceDifferentials,
        wi: Vec3,
        eta: f32,
    ) -> RayDifferential {
        let wo = -self.d;
        let (dndx, dndy) = sd.normal_derivatives(self.dndu, self.dndv);
        // The formulas want n on wo's side; flipping n flips its derivatives.
        let sign = if wo.dot(self.ns) < 0.0 { -1.0 } else { 1.0 };
        let n = self.ns * sign;
        let c = wo.dot(n);
        let cos_t = (-wi.dot(n)).max(1e-6);
        let mu = eta * c - cos_t;
        let step = |d_offset: Vec3, dn: Vec3| {
            let dn = dn * sign;
            let dwo = -(d_offset - self.d);
            let dc = dwo.dot(n) + wo.dot(dn);
            let dmu = (eta - eta * eta * c / cos_t) * dc;
            wi - eta * dwo + mu * dn + dmu * n
        };
        RayDifferential {
            rx_origin: self.origin + sd.dpdx,
            rx_direction: step(rd.rx_direction, dndx),
            ry_origin: self.origin + sd.dpdy,
            ry_direction: step(rd.ry_direction, dndy),
            centre: rd.centre,
            camera: None,
        }
    }
}

/// ∂n/∂u and ∂n/∂v of a triangle's shading normal, the normalized linear
/// interpolant of its vertex normals `nv` (as the notes say: fit the linear
/// interpolant, take its derivative). The interpolant's derivatives solve
/// the same 2×2 system as the position partials,
/// `(n_i − n_2) = (u_i − u_2) ∂n/∂u + (v_i − v_2) ∂n/∂v`; normalizing
/// removes their component along the normal and divides by its length.
/// `b` are the hit's barycentrics. Zero when the uvs are degenerate.
pub fn shading_normal_partials(nv: [Vec3; 3], uv: [Vec2; 3], b: [f32; 3]) -> (Vec3, Vec3) {
    let duv02 = (uv[0] - uv[2]).as_dvec2();
    let duv12 = (uv[1] - uv[2]).as_dvec2();
    let det = duv02.x * duv12.y - duv02.y * duv12.x;
    let scale = duv02.abs().max_element().max(duv12.abs().max_element());
    if !(det.abs() > 1e-12 * scale * scale) || !det.is_finite() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let dn02 = (nv[0] - nv[2]).as_dvec3();
    let dn12 = (nv[1] - nv[2]).as_dvec3();
    let inv = 1.0 / det;
    let dndu = (dn02 * duv12.y - dn12 * duv02.y) * inv;
    let dndv = (dn12 * duv02.x - dn02 * duv12.x) * inv;
    let n = (nv[0] * b[0] + nv[1] * b[1] + nv[2] * b[2]).as_dvec3();
    let len = n.length();
    if !(len > 0.0) {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let ns = n / len;
    let project = |d: DVec3| ((d - ns * ns.dot(d)) / len).as_vec3();
    (project(dndu), project(dndv))
}
