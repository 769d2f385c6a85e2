//! The second half of a vertex (`PathState::finish_vertex`) for a diffuse
//! or rough conductor BSDF, eight paths at a time: the emitter sample's
//! point on a light's triangle, the BSDF value, MIS weight and shadow ray,
//! the BSDF sample, the continuation and Russian roulette, in loops over
//! structure-of-arrays lanes without early exits, which LLVM vectorizes
//! (for AVX2 where the CPU has it). Each BSDF kind has its own eight lanes
//! ([`DiffuseLanes`], [`ConductorLanes`]): the code is one generic over
//! [`LaneBsdf`], the BSDF's part split around its sample's sine and cosine.
//!
//! Every lane takes the scalar path's operations in the scalar path's order
//! (the same inlined functions, selects for its early returns), IEEE
//! arithmetic rounds the same in a vector register, and the sines and
//! cosines are `trig::sin_cos`'s plain arithmetic (no fused multiply-adds)
//! in both: so each path's numbers are
//! the scalar path's to the bit (`tests/wavefront.rs` checks it on every
//! scene). What comes before (the choice of light, textures, the random
//! numbers) stays scalar in `PathState::begin_vertex`.

use super::path::{power_heuristic, PathState, Shading, ShadowTest};
use super::RayCounts;
use crate::geometry::trig::sin_cos;
use crate::geometry::{offset_ray_origin, Frame, Ray};
use crate::light::{Emitter, LightPoint, LightSample, TrianglePick, NO_PRIMITIVE};
use crate::material::bsdf::{
    concentric_polar, diffuse_eval, diffuse_pdf, disk_to_hemisphere_z, rough_conductor_eval,
    rough_conductor_pdf, rough_conductor_reflect,
};
use crate::material::microfacet::{Ggx, VisibleStart};
use crate::material::Bsdf;
use crate::tuning::LaneChoice;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

pub const LANES: usize = 8;

type Lanes = [f32; LANES];

/// Eight vectors, one coordinate to an array.
#[derive(Clone, Copy, Debug, Default)]
struct Lanes3 {
    x: Lanes,
    y: Lanes,
    z: Lanes,
}

impl Lanes3 {
    #[inline(always)]
    fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    #[inline(always)]
    fn set(&mut self, k: usize, v: Vec3) {
        self.x[k] = v.x;
        self.y[k] = v.y;
        self.z[k] = v.z;
    }
}

#[inline(always)]
fn select(c: bool, a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(
        if c { a.x } else { b.x },
        if c { a.y } else { b.y },
        if c { a.z } else { b.z },
    )
}

/// A BSDF whose vertices the lanes finish: its parameters per lane, and
/// `Bsdf::eval`, `Bsdf::pdf` and `Bsdf::sample` with the sample split
/// around the sine and cosine of its angle. Parameters and the sample's
/// first half are kept one float to an array (`PARAMS` and `STARTS` at
/// most), as everything else in the lanes: arrays of structs would cost the
/// vectorized loops shuffles.
pub trait LaneBsdf: Copy + Default + std::fmt::Debug {
    /// What the sample's second half needs of its first.
    type Start: Copy;
    /// The lane's parameters, if `bsdf` is of this kind.
    fn from_bsdf(bsdf: &Bsdf) -> Option<Self>;
    fn store(&self, slots: &mut [Lanes; PARAMS], k: usize);
    fn load(slots: &[Lanes; PARAMS], k: usize) -> Self;
    fn store_start(s: &Self::Start, slots: &mut [Lanes; STARTS], k: usize);
    fn load_start(slots: &[Lanes; STARTS], k: usize) -> Self::Start;
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3;
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32;
    /// The sample up to its angle's sine and cosine: the angle.
    fn sample_start(&self, wo: Vec3, u: Vec2) -> (Self::Start, f32);
    /// The rest: whether there is a sample (`Bsdf::sample` is Some), its
    /// direction, weight and density.
    fn sample_end(&self, wo: Vec3, s: &Self::Start, cos: f32, sin: f32) -> (bool, Vec3, Vec3, f32);
}

/// Floats of a lane's BSDF parameters, at most.
const PARAMS: usize = 7;
/// Floats of a sample's first half, at most.
const STARTS: usize = 10;

#[inline(always)]
fn store3(slots: &mut [Lanes], k: usize, v: Vec3) {
    slots[0][k] = v.x;
    slots[1][k] = v.y;
    slots[2][k] = v.z;
}

#[inline(always)]
fn load3(slots: &[Lanes], k: usize) -> Vec3 {
    Vec3::new(slots[0][k], slots[1][k], slots[2][k])
}

/// `Bsdf::Diffuse`.
#[derive(Clone, Copy, Debug, Default)]
pub struct DiffuseLane {
    reflectance: Vec3,
}

/// The concentric disk's radius, and whether the point is its centre.
#[derive(Clone, Copy, Debug)]
pub struct DiskStart {
    r: f32,
    centre: bool,
}

impl LaneBsdf for DiffuseLane {
    type Start = DiskStart;

    fn from_bsdf(bsdf: &Bsdf) -> Option<Self> {
        match *bsdf {
            Bsdf::Diffuse { reflectance } => Some(DiffuseLane { reflectance }),
            _ => None,
        }
    }

    #[inline(always)]
    fn store(&self, slots: &mut [Lanes; PARAMS], k: usize) {
        store3(slots, k, self.reflectance);
    }

    #[inline(always)]
    fn load(slots: &[Lanes; PARAMS], k: usize) -> Self {
        DiffuseLane {
            reflectance: load3(slots, k),
        }
    }

    #[inline(always)]
    fn store_start(s: &DiskStart, slots: &mut [Lanes; STARTS], k: usize) {
        slots[0][k] = s.r;
        slots[1][k] = if s.centre { 1.0 } else { 0.0 };
    }

    #[inline(always)]
    fn load_start(slots: &[Lanes; STARTS], k: usize) -> DiskStart {
        DiskStart {
            r: slots[0][k],
            centre: slots[1][k] != 0.0,
        }
    }

    #[inline(always)]
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        diffuse_eval(self.reflectance, wo, wi)
    }

    #[inline(always)]
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        diffuse_pdf(wo, wi)
    }

    #[inline(always)]
    fn sample_start(&self, _wo: Vec3, u: Vec2) -> (DiskStart, f32) {
        let (r, theta, centre) = concentric_polar(u);
        (DiskStart { r, centre }, theta)
    }

    /// `Bsdf::sample`'s diffuse arm from the disk point's polar form.
    #[inline(always)]
    fn sample_end(&self, wo: Vec3, s: &DiskStart, cos: f32, sin: f32) -> (bool, Vec3, Vec3, f32) {
        let d = if s.centre {
            Vec2::ZERO
        } else {
            Vec2::new(s.r * cos, s.r * sin)
        };
        let z = disk_to_hemisphere_z(d);
        let sampled = wo.z != 0.0 && !(z <= 0.0);
        let wi = Vec3::new(d.x, d.y, z * wo.z.signum());
        (sampled, wi, self.reflectance, FRAC_1_PI * z)
    }
}

/// `Bsdf::RoughConductor`, isotropic, without a tint.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConductorLane {
    eta: Vec3,
    k: Vec3,
    alpha: f32,
}

impl LaneBsdf for ConductorLane {
    type Start = VisibleStart;

    fn from_bsdf(bsdf: &Bsdf) -> Option<Self> {
        match *bsdf {
            // A tinted or anisotropic conductor is finished one at a time
            // (the lanes' slots hold no tint and one alpha, and their
            // frames are about the normal alone).
            Bsdf::RoughConductor {
                eta,
                k,
                alpha_u,
                alpha_v,
                tint,
            } if tint == Vec3::ONE && alpha_u == alpha_v => Some(ConductorLane {
                eta,
                k,
                alpha: alpha_u,
            }),
            _ => None,
        }
    }

    #[inline(always)]
    fn store(&self, slots: &mut [Lanes; PARAMS], k: usize) {
        store3(&mut slots[0..3], k, self.eta);
        store3(&mut slots[3..6], k, self.k);
        slots[6][k] = self.alpha;
    }

    #[inline(always)]
    fn load(slots: &[Lanes; PARAMS], k: usize) -> Self {
        ConductorLane {
            eta: load3(&slots[0..3], k),
            k: load3(&slots[3..6], k),
            alpha: slots[6][k],
        }
    }

    #[inline(always)]
    fn store_start(s: &VisibleStart, slots: &mut [Lanes; STARTS], k: usize) {
        store3(&mut slots[0..3], k, s.vh);
        store3(&mut slots[3..6], k, s.t1);
        store3(&mut slots[6..9], k, s.t2);
        slots[9][k] = s.r;
    }

    #[inline(always)]
    fn load_start(slots: &[Lanes; STARTS], k: usize) -> VisibleStart {
        VisibleStart {
            vh: load3(&slots[0..3], k),
            t1: load3(&slots[3..6], k),
            t2: load3(&slots[6..9], k),
            r: slots[9][k],
        }
    }

    #[inline(always)]
    fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        rough_conductor_eval(self.eta, self.k, self.alpha, wo, wi)
    }

    #[inline(always)]
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        rough_conductor_pdf(self.alpha, wo, wi)
    }

    #[inline(always)]
    fn sample_start(&self, wo: Vec3, u: Vec2) -> (VisibleStart, f32) {
        Ggx { alpha: self.alpha }.visible_start(wo * wo.z.signum(), u)
    }

    /// `Bsdf::sample`'s rough conductor arm from the visible normal's
    /// angle.
    #[inline(always)]
    fn sample_end(
        &self,
        wo: Vec3,
        s: &VisibleStart,
        cos: f32,
        sin: f32,
    ) -> (bool, Vec3, Vec3, f32) {
        let side = wo.z.signum();
        let m = Ggx { alpha: self.alpha }.visible_end(s, cos, sin);
        match rough_conductor_reflect(self.eta, self.k, self.alpha, wo * side, m) {
            Some((wi_up, weight, pdf)) => (wo.z != 0.0, wi_up * side, weight, pdf),
            None => (false, Vec3::ZERO, Vec3::ZERO, 0.0),
        }
    }
}

/// Diffuse vertices waiting to be finished eight at a time.
pub type DiffuseLanes = BsdfLanes<DiffuseLane>;
/// Rough conductor vertices waiting to be finished eight at a time.
pub type ConductorLanes = BsdfLanes<ConductorLane>;

/// Which code runs the lanes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneKernel {
    /// Every vertex goes through `finish_vertex`.
    Off,
    /// The lanes, compiled for the baseline target.
    Generic,
    /// The lanes, compiled for AVX2 (only where the CPU has it).
    Avx2,
}

impl LaneKernel {
    /// AVX2 where the CPU has it, else the generic lanes; or what
    /// [`crate::tuning`] asks for (for measuring the three with one
    /// binary, as its path engine does for the wavefront).
    pub fn chosen() -> Self {
        match crate::tuning::get().lanes {
            LaneChoice::Off => LaneKernel::Off,
            LaneChoice::Generic => LaneKernel::Generic,
            LaneChoice::Best => Self::detect(),
        }
    }

    /// AVX2 where the CPU has it, else the generic lanes.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return LaneKernel::Avx2;
        }
        LaneKernel::Generic
    }
}

/// New lanes run what [`LaneKernel::chosen`] says.
impl Default for LaneKernel {
    fn default() -> Self {
        Self::chosen()
    }
}

/// How a lane's emitter sample ends (`LightSample::target`).
const NO_LIGHT: u32 = 0;
/// No end: the environment (an unbounded shadow ray).
const TO_INFINITY: u32 = 1;
/// A point light: the shadow ray ends at the point itself.
const TO_POINT: u32 = 2;
/// A point on a surface: the ray ends short of it by its error bound.
const TO_SURFACE: u32 = 3;
/// A light's triangle, the point on it still to be sampled.
const TRIANGLE: u32 = 4;

/// Up to eight vertices with BSDFs of kind `B` waiting for their second
/// half.
#[derive(Clone, Debug, Default)]
pub struct BsdfLanes<B: LaneBsdf> {
    bsdf_kind: std::marker::PhantomData<B>,
    kernel: LaneKernel,
    len: usize,
    /// Vertices shaded in lanes so far (for tests: that they ran).
    shaded: u64,
    /// Each lane's path (an index into the wavefront's paths).
    path: [u32; LANES],
    // The vertex.
    p: Lanes3,
    p_error: Lanes3,
    n: Lanes3,
    ns: Lanes3,
    dir: Lanes3,
    bsdf: [Lanes; PARAMS],
    throughput: Lanes3,
    eta: Lanes,
    rr: [u32; LANES],
    u_bsdf: [Lanes; 2],
    u_rr: Lanes,
    // Its emitter sample.
    light: [u32; LANES],
    l_wi: Lanes3,
    l_radiance: Lanes3,
    l_pdf: Lanes,
    l_delta: [u32; LANES],
    l_p: Lanes3,
    l_p_error: Lanes3,
    l_n: Lanes3,
    /// `LightPoint::primitive` (the shadow ray's `skip`).
    l_primitive: [u32; LANES],
    // Or the triangle it chose (`TrianglePick`; its normal in `l_n`).
    t_vertex: [Lanes3; 3],
    t_emission: Lanes3,
    t_pdf_area: Lanes,
    t_selection: Lanes,
    t_u: [Lanes; 2],
    // Between the loops: the BSDF sample's first half, its angle's sine
    // and cosine.
    wo: Lanes3,
    start: [Lanes; STARTS],
    angle: Lanes,
    cos: Lanes,
    sin: Lanes,
    // Out: the shadow test, the continuation.
    shadow: [u32; LANES],
    s_origin: Lanes3,
    s_dir: Lanes3,
    s_t_max: Lanes,
    s_contribution: Lanes3,
    more: [u32; LANES],
    next_origin: Lanes3,
    next_dir: Lanes3,
    next_throughput: Lanes3,
    bsdf_pdf: Lanes,
}

impl<B: LaneBsdf> BsdfLanes<B> {
    pub fn kernel(&self) -> LaneKernel {
        self.kernel
    }

    /// Run `kernel` from now on (AVX2 only where the CPU has it: the
    /// generic lanes otherwise).
    pub fn set_kernel(&mut self, kernel: LaneKernel) {
        self.kernel = if kernel == LaneKernel::Avx2 {
            LaneKernel::detect()
        } else {
            kernel
        };
    }

    /// How many vertices the lanes have shaded.
    pub fn shaded(&self) -> u64 {
        self.shaded
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn is_full(&self) -> bool {
        self.len == LANES
    }

    /// Take path `i`'s vertex into the next lane, if its BSDF is of kind `B`
    /// and the lanes are on (false: it was not taken). The lanes must not be
    /// full (`finish` empties them).
    pub fn push(&mut self, i: u32, path: &PathState, sh: &Shading, rr_depth: u32) -> bool {
        let Some(bsdf) = B::from_bsdf(&sh.bsdf) else {
            return false;
        };
        if self.kernel == LaneKernel::Off {
            return false;
        }
        debug_assert!(self.len < LANES, "finish full lanes before pushing");
        let k = self.len;
        self.len += 1;
        self.path[k] = i;
        let si = &sh.si;
        self.p.set(k, si.p);
        self.p_error.set(k, si.p_error);
        self.n.set(k, si.n);
        self.ns.set(k, si.ns);
        self.dir.set(k, path.ray.direction);
        bsdf.store(&mut self.bsdf, k);
        self.throughput.set(k, path.throughput);
        self.eta[k] = path.eta;
        self.rr[k] = (path.depth + 1 >= rr_depth) as u32;
        self.u_bsdf[0][k] = sh.u_bsdf.x;
        self.u_bsdf[1][k] = sh.u_bsdf.y;
        self.u_rr[k] = sh.u_rr;
        self.light[k] = match &sh.light {
            Emitter::None => NO_LIGHT,
            Emitter::Sampled(ls) if ls.radiance.max_element() > 0.0 => self.set_sample(k, ls),
            Emitter::Sampled(_) => NO_LIGHT,
            Emitter::Triangle(t) => {
                for (v, c) in t.triangle.iter().enumerate() {
                    self.t_vertex[v].set(k, *c);
                }
                self.l_n.set(k, t.n);
                self.t_emission.set(k, t.emission);
                self.t_pdf_area[k] = t.pdf_area;
                self.t_selection[k] = t.selection;
                self.t_u[0][k] = t.u.x;
                self.t_u[1][k] = t.u.y;
                TRIANGLE
            }
        };
        true
    }

    /// Lane `k`'s emitter sample is `ls`; returns how its shadow ray ends.
    #[inline(always)]
    fn set_sample(&mut self, k: usize, ls: &LightSample) -> u32 {
        self.l_wi.set(k, ls.wi);
        self.l_radiance.set(k, ls.radiance);
        self.l_pdf[k] = ls.pdf;
        self.l_delta[k] = ls.delta as u32;
        self.l_primitive[k] = ls.target.map_or(NO_PRIMITIVE, |t| t.primitive);
        match ls.target {
            None => TO_INFINITY,
            Some(lp) => {
                self.l_p.set(k, lp.p);
                self.l_p_error.set(k, lp.p_error);
                self.l_n.set(k, lp.n);
                if lp.n == Vec3::ZERO {
                    TO_POINT
                } else {
                    TO_SURFACE
                }
            }
        }
    }

    /// Shade the filled lanes and hand each path its results: its shadow
    /// test to `shadows`, whether it goes on to `live` (by path index).
    pub fn finish(
        &mut self,
        paths: &mut [PathState],
        shadows: &mut Vec<(u32, ShadowTest)>,
        live: &mut [bool],
        counts: &mut RayCounts,
    ) {
        match self.kernel {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `kernel` is Avx2 only where the CPU has AVX2
            // (`LaneKernel::detect`, which `chosen` falls back to, and
            // `set_kernel` check it at run time), which is all that
            // calling a function compiled for AVX2 requires.
            LaneKernel::Avx2 => unsafe { self.shade_avx2() },
            _ => self.shade(),
        }
        for k in 0..self.len {
            let i = self.path[k];
            if self.shadow[k] != 0 {
                counts.shadow += 1;
                let ray = Ray::new(self.s_origin.get(k), self.s_dir.get(k), self.s_t_max[k]);
                let contribution = self.s_contribution.get(k);
                let skip = self.l_primitive[k];
                shadows.push((
                    i,
                    ShadowTest {
                        ray,
                        contribution,
                        skip,
                    },
                ));
            }
            let more = self.more[k] != 0;
            live[i as usize] = more;
            if more {
                paths[i as usize].continue_smooth(
                    self.p.get(k),
                    self.ns.get(k),
                    Ray::new(self.next_origin.get(k), self.next_dir.get(k), f32::INFINITY),
                    self.next_throughput.get(k),
                    self.bsdf_pdf[k],
                );
            }
        }
        self.shaded += self.len as u64;
        self.len = 0;
    }

    /// Whatever LLVM inlines into this rounds as the baseline build does:
    /// IEEE operations round alike in any register, and Rust never fuses
    /// a multiply and an add unasked (nothing here calls `mul_add`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn shade_avx2(&mut self) {
        self.shade()
    }

    /// All eight lanes (those past `len` compute on stale data, unread).
    #[inline(always)]
    fn shade(&mut self) {
        for k in 0..LANES {
            self.triangle_sample(k);
        }
        for k in 0..LANES {
            self.emitter_and_polar(k);
        }
        for k in 0..LANES {
            (self.sin[k], self.cos[k]) = sin_cos(self.angle[k]);
        }
        for k in 0..LANES {
            self.continuation(k);
        }
    }

    /// `TrianglePick::sample` and the radiance test of `finish_vertex`,
    /// for the lanes that chose a light's triangle.
    #[inline(always)]
    fn triangle_sample(&mut self, k: usize) {
        let pick = TrianglePick {
            triangle: [
                self.t_vertex[0].get(k),
                self.t_vertex[1].get(k),
                self.t_vertex[2].get(k),
            ],
            n: self.l_n.get(k),
            emission: self.t_emission.get(k),
            pdf_area: self.t_pdf_area[k],
            selection: self.t_selection[k],
            u: Vec2::new(self.t_u[0][k], self.t_u[1][k]),
        };
        if self.light[k] != TRIANGLE {
            return;
        }
        let none = LightPoint {
            p: Vec3::ZERO,
            p_error: Vec3::ZERO,
            n: Vec3::ZERO,
            primitive: NO_PRIMITIVE,
        };
        let (found, ls) = match pick.sample(self.p.get(k)) {
            Some(ls) => (ls.radiance.max_element() > 0.0, ls),
            None => (
                false,
                LightSample {
                    wi: Vec3::ZERO,
                    radiance: Vec3::ZERO,
                    pdf: 0.0,
                    delta: false,
                    target: Some(none),
                },
            ),
        };
        let lp = ls.target.unwrap_or(none);
        self.l_wi.set(k, ls.wi);
        self.l_radiance.set(k, ls.radiance);
        self.l_pdf[k] = ls.pdf;
        self.l_delta[k] = 0;
        self.l_p.set(k, lp.p);
        self.l_p_error.set(k, lp.p_error);
        self.l_primitive[k] = lp.primitive;
        self.light[k] = match (found, lp.n == Vec3::ZERO) {
            (false, _) => NO_LIGHT,
            (true, true) => TO_POINT,
            (true, false) => TO_SURFACE,
        };
    }

    /// `finish_vertex` up to the BSDF sample's sine and cosine.
    #[inline(always)]
    fn emitter_and_polar(&mut self, k: usize) {
        let frame = Frame::from_normal(self.ns.get(k));
        let wo = frame.to_local(-self.dir.get(k));
        self.wo.set(k, wo);

        let bsdf = B::load(&self.bsdf, k);
        let l_wi = self.l_wi.get(k);
        let wi = frame.to_local(l_wi);
        let f = bsdf.eval(wo, wi);
        let light = self.light[k];
        self.shadow[k] = (light != NO_LIGHT && f.max_element() > 0.0) as u32;
        let l_pdf = self.l_pdf[k];
        let w = if self.l_delta[k] != 0 {
            1.0
        } else {
            power_heuristic(l_pdf, bsdf.pdf(wo, wi))
        };
        let contribution = self.throughput.get(k) * f * self.l_radiance.get(k) * (w / l_pdf);
        self.s_contribution.set(k, contribution);
        // `shadow_ray`.
        let origin = offset_ray_origin(self.p.get(k), self.p_error.get(k), self.n.get(k), l_wi);
        let lp = self.l_p.get(k);
        let target = offset_ray_origin(lp, self.l_p_error.get(k), self.l_n.get(k), origin - lp);
        let target = select(light == TO_POINT, lp, target);
        let d = target - origin;
        let dist = d.length();
        let bounded = light != TO_INFINITY;
        self.s_origin.set(k, origin);
        self.s_dir.set(k, select(bounded, d / dist, l_wi));
        self.s_t_max[k] = if bounded {
            dist * (1.0 - 4.0 * f32::EPSILON)
        } else {
            f32::INFINITY
        };

        let u = Vec2::new(self.u_bsdf[0][k], self.u_bsdf[1][k]);
        let (start, angle) = bsdf.sample_start(wo, u);
        B::store_start(&start, &mut self.start, k);
        self.angle[k] = angle;
    }

    /// The rest of `Bsdf::sample`, the continuation ray and Russian
    /// roulette.
    #[inline(always)]
    fn continuation(&mut self, k: usize) {
        let wo = self.wo.get(k);
        let start = B::load_start(&self.start, k);
        let (sampled, wi, weight, pdf) =
            B::load(&self.bsdf, k).sample_end(wo, &start, self.cos[k], self.sin[k]);
        self.bsdf_pdf[k] = pdf;
        let wi = Frame::from_normal(self.ns.get(k)).to_world(wi);
        let throughput = self.throughput.get(k) * weight;
        self.next_dir.set(k, wi);
        self.next_origin.set(
            k,
            offset_ray_origin(self.p.get(k), self.p_error.get(k), self.n.get(k), wi),
        );
        let t_max = throughput.max_element();
        let eta = self.eta[k];
        let q = (t_max * eta * eta).min(0.95);
        let rr = self.rr[k] != 0;
        self.more[k] = (sampled && t_max > 0.0 && !(rr && self.u_rr[k] >= q)) as u32;
        self.next_throughput
            .set(k, select(rr, throughput / q, throughput));
    }
}
