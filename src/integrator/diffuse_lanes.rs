//! The second half of a diffuse vertex (`PathState::finish_vertex` for a
//! `Bsdf::Diffuse`), eight paths at a time: the emitter sample's BSDF
//! value, MIS weight and shadow ray, the cosine-weighted continuation and
//! Russian roulette, in loops over structure-of-arrays lanes without
//! early exits, which LLVM vectorizes (for AVX2 where the CPU has it).
//!
//! Every lane takes the scalar path's operations in the scalar path's order
//! (the same inlined functions, selects for its early returns), IEEE
//! arithmetic rounds the same in a vector register, and the sine and cosine
//! come from libm one lane at a time: so each path's numbers are the scalar
//! path's to the bit (`tests/wavefront.rs` checks it on every scene). What
//! comes before (the emitter sample itself, textures, the random numbers)
//! stays scalar in `PathState::begin_vertex`.

use super::path::{power_heuristic, PathState, Shading, ShadowTest};
use super::RayCounts;
use crate::geometry::{offset_ray_origin, Frame, Ray};
use crate::light::{Emitter, LightPoint, LightSample, TrianglePick};
use crate::material::bsdf::{concentric_polar, diffuse_eval, diffuse_pdf, disk_to_hemisphere_z};
use crate::material::Bsdf;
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

/// Which code runs the lanes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiffuseKernel {
    /// Diffuse vertices go through `finish_vertex` like any other.
    Off,
    /// The lanes, compiled for the baseline target.
    Generic,
    /// The lanes, compiled for AVX2 (only where the CPU has it).
    Avx2,
}

impl DiffuseKernel {
    /// AVX2 where the CPU has it, else the generic lanes; `LIMN_DIFFUSE_LANES`
    /// = `off` or `generic` chooses those instead (read once; for measuring
    /// the three with one binary, as `LIMN_PATH_ENGINE` does for the
    /// wavefront).
    pub fn chosen() -> Self {
        static CHOSEN: std::sync::OnceLock<DiffuseKernel> = std::sync::OnceLock::new();
        *CHOSEN.get_or_init(|| match std::env::var("LIMN_DIFFUSE_LANES").as_deref() {
            Ok("off") => DiffuseKernel::Off,
            Ok("generic") => DiffuseKernel::Generic,
            _ => Self::detect(),
        })
    }

    /// AVX2 where the CPU has it, else the generic lanes.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return DiffuseKernel::Avx2;
        }
        DiffuseKernel::Generic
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

/// Up to eight diffuse vertices waiting for their second half.
#[derive(Clone, Debug)]
pub struct DiffuseLanes {
    kernel: DiffuseKernel,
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
    reflectance: Lanes3,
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
    // Or the triangle it chose (`TrianglePick`; its normal in `l_n`).
    t_vertex: [Lanes3; 3],
    t_emission: Lanes3,
    t_pdf_area: Lanes,
    t_selection: Lanes,
    t_u: [Lanes; 2],
    // Between the loops: the disk point's polar form and its sine and cosine.
    wo: Lanes3,
    disk_r: Lanes,
    theta: Lanes,
    centre: [u32; LANES],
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

impl Default for DiffuseLanes {
    fn default() -> Self {
        let z = Lanes3::default();
        let (l, u) = ([0.0; LANES], [0; LANES]);
        DiffuseLanes {
            kernel: DiffuseKernel::chosen(),
            len: 0,
            shaded: 0,
            path: u,
            p: z,
            p_error: z,
            n: z,
            ns: z,
            dir: z,
            reflectance: z,
            throughput: z,
            eta: l,
            rr: u,
            u_bsdf: [l, l],
            u_rr: l,
            light: u,
            l_wi: z,
            l_radiance: z,
            l_pdf: l,
            l_delta: u,
            l_p: z,
            l_p_error: z,
            l_n: z,
            t_vertex: [z; 3],
            t_emission: z,
            t_pdf_area: l,
            t_selection: l,
            t_u: [l, l],
            wo: z,
            disk_r: l,
            theta: l,
            centre: u,
            cos: l,
            sin: l,
            shadow: u,
            s_origin: z,
            s_dir: z,
            s_t_max: l,
            s_contribution: z,
            more: u,
            next_origin: z,
            next_dir: z,
            next_throughput: z,
            bsdf_pdf: l,
        }
    }
}

impl DiffuseLanes {
    pub fn kernel(&self) -> DiffuseKernel {
        self.kernel
    }

    pub fn set_kernel(&mut self, kernel: DiffuseKernel) {
        #[cfg(target_arch = "x86_64")]
        let kernel = match kernel {
            DiffuseKernel::Avx2 if !std::arch::is_x86_feature_detected!("avx2") => {
                DiffuseKernel::Generic
            }
            k => k,
        };
        #[cfg(not(target_arch = "x86_64"))]
        let kernel = match kernel {
            DiffuseKernel::Avx2 => DiffuseKernel::Generic,
            k => k,
        };
        self.kernel = kernel;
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

    /// Take path `i`'s vertex into the next lane, if it is diffuse and the
    /// lanes are on (false: it was not taken).
    pub fn push(&mut self, i: u32, path: &PathState, sh: &Shading, rr_depth: u32) -> bool {
        let Bsdf::Diffuse { reflectance } = sh.bsdf else {
            return false;
        };
        if self.kernel == DiffuseKernel::Off {
            return false;
        }
        let k = self.len;
        self.len += 1;
        self.path[k] = i;
        let si = &sh.si;
        self.p.set(k, si.p);
        self.p_error.set(k, si.p_error);
        self.n.set(k, si.n);
        self.ns.set(k, si.ns);
        self.dir.set(k, path.ray.direction);
        self.reflectance.set(k, reflectance);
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
            // (`DiffuseKernel::detect`, which `chosen` falls back to, and
            // `set_kernel` check it at run time), which is all that
            // calling a function compiled for AVX2 requires.
            DiffuseKernel::Avx2 => unsafe { self.shade_avx2() },
            _ => self.shade(),
        }
        for k in 0..self.len {
            let i = self.path[k];
            if self.shadow[k] != 0 {
                counts.shadow += 1;
                let ray = Ray::new(self.s_origin.get(k), self.s_dir.get(k), self.s_t_max[k]);
                let contribution = self.s_contribution.get(k);
                shadows.push((i, ShadowTest { ray, contribution }));
            }
            let more = self.more[k] != 0;
            live[i as usize] = more;
            if more {
                paths[i as usize].continue_diffuse(
                    self.p.get(k),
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
    /// AVX2 has no FMA.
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
            self.cos[k] = self.theta[k].cos();
            self.sin[k] = self.theta[k].sin();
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

        let reflectance = self.reflectance.get(k);
        let l_wi = self.l_wi.get(k);
        let wi = frame.to_local(l_wi);
        let f = diffuse_eval(reflectance, wo, wi);
        let light = self.light[k];
        self.shadow[k] = (light != NO_LIGHT && f.max_element() > 0.0) as u32;
        let l_pdf = self.l_pdf[k];
        let w = if self.l_delta[k] != 0 {
            1.0
        } else {
            power_heuristic(l_pdf, diffuse_pdf(wo, wi))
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

        let (r, theta, centre) = concentric_polar(Vec2::new(self.u_bsdf[0][k], self.u_bsdf[1][k]));
        self.disk_r[k] = r;
        self.theta[k] = theta;
        self.centre[k] = centre as u32;
    }

    /// The rest of `Bsdf::sample` for a diffuse BSDF, the continuation ray
    /// and Russian roulette.
    #[inline(always)]
    fn continuation(&mut self, k: usize) {
        let r = self.disk_r[k];
        let d = if self.centre[k] != 0 {
            Vec2::ZERO
        } else {
            Vec2::new(r * self.cos[k], r * self.sin[k])
        };
        let z = disk_to_hemisphere_z(d);
        let wo = self.wo.get(k);
        let sampled = wo.z != 0.0 && z > 0.0;
        self.bsdf_pdf[k] = FRAC_1_PI * z;
        let wi = Vec3::new(d.x, d.y, z * wo.z.signum());
        let wi = Frame::from_normal(self.ns.get(k)).to_world(wi);
        let throughput = self.throughput.get(k) * self.reflectance.get(k);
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
