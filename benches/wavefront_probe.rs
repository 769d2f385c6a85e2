//! A measurement, not a renderer: how much faster would limn's per-sample
//! work be as a wavefront, its shading 8 paths at a time in AVX2, with the
//! traversal left as it is (one ray at a time through limn's BVH, as
//! Embree does for the incoherent packets Mitsuba's `llvm_ad_rgb` hands
//! it)? docs/performance.md ("The wavefront probe") has the numbers and what they
//! mean for issue 7's goal.
//!
//! It renders scenes with only constant-reflectance diffuse materials,
//! triangle emitters and no environment (the Cornell box) with the path
//! tracer's estimator (emitter sampling and cosine-weighted BSDF sampling,
//! power heuristic, Russian roulette from `rr_depth`, two-sided diffuse,
//! one-sided emitters, lights chosen uniformly), with independent random
//! numbers of its own: the same expected image as
//! `render --sampler independent`, different noise. Paths run in waves of
//! 64×64 pixels, one sample each per wave; each bounce traces every live
//! path's ray, gathers its hit's data, shades all of them in loops over
//! structure-of-arrays that the compiler vectorizes (compiled for
//! AVX2+FMA, checked at run time), traces the shadow rays, then drops the
//! finished paths. It is also leaner than limn in ways that are not SIMD
//! (a hash per random number, no `Bsdf`/`Frame` dispatch, no variance
//! sums): docs/performance.md separates the two.
//!
//!   cargo bench --bench wavefront_probe -- [SCENE [SPP [OUT.exr]]]
//!
//! prints the render seconds (one thread, loading and BVH excluded) and,
//! with OUT.exr, writes the image. Defaults: scenes/cornell-box.toml at 64
//! spp, no image. Time `render SCENE --spp SPP --threads 1 --sampler
//! independent` beside it and compare both images with the reference
//! (`render compare`).

use glam::{DVec3, Vec2, Vec3};
use limn::geometry::primitive::Primitive;
use limn::geometry::{offset_ray_origin, Ray};
use limn::light::Light;
use limn::material::{Material, Texture};
use limn::render::film::Film;
use limn::world::Scene;
use std::f32::consts::PI;
use std::time::Instant;

const WAVE: u32 = 64;

/// Per BVH primitive: what shading a hit on it reads.
struct PrimData {
    p: Vec<[Vec3; 3]>,
    n: Vec<Vec3>,
    albedo: Vec<Vec3>,
    emission: Vec<Vec3>,
    /// Selection probability over the light's area (0: not a light).
    light_pdf_area: Vec<f32>,
}

fn prim_data(scene: &Scene) -> Result<PrimData, String> {
    let nl = scene.lights.lights.len() as f32;
    let mut d = PrimData {
        p: Vec::new(),
        n: Vec::new(),
        albedo: Vec::new(),
        emission: Vec::new(),
        light_pdf_area: Vec::new(),
    };
    for prim in &scene.bvh.primitives {
        let Primitive::Triangle { p, mesh, .. } = prim else {
            return Err("spheres are not supported".into());
        };
        let shape = &scene.shapes[scene.meshes[*mesh as usize].shape as usize];
        let Material::Diffuse {
            reflectance: Texture::Constant(albedo),
        } = scene.materials[shape.material as usize]
        else {
            return Err(format!("shape {}: only constant diffuse", shape.name));
        };
        let c = (p[1] - p[0]).cross(p[2] - p[0]);
        let n = if c.length_squared() > 0.0 {
            c.normalize()
        } else {
            Vec3::Z
        };
        let light_pdf_area = match shape.light.map(|l| &scene.lights.lights[l as usize]) {
            Some(Light::Triangles { areas, .. }) => 1.0 / (nl * areas.total() as f32),
            Some(_) => return Err("only triangle lights".into()),
            None => 0.0,
        };
        d.p.push(*p);
        d.n.push(n);
        d.albedo.push(albedo);
        d.emission.push(shape.emission.unwrap_or(Vec3::ZERO));
        d.light_pdf_area.push(light_pdf_area);
    }
    Ok(d)
}

/// A 32-bit hash of (pixel, sample, dimension) mapped to [0, 1). Not
/// limn's `Sampler`: its hashes multiply in 64 bits, which AVX2 has no
/// instruction for, and this one must vectorize in the shading loop.
#[inline(always)]
fn rand(pixel: u32, sample: u32, dim: u32) -> f32 {
    let mut h = pixel.wrapping_mul(0x9e37_79b9)
        ^ sample.wrapping_mul(0x85eb_ca6b).rotate_left(7)
        ^ dim.wrapping_mul(0xc2b2_ae35).rotate_left(13);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    ((h >> 8) as i32) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// sin and cos of 2π·u, branch-free (vectorizable): the quadrant by
/// rounding 4u, then polynomials on [−π/4, π/4] (errors below 4e-7).
#[inline(always)]
fn sincos_turns(u: f32) -> (f32, f32) {
    let q = (4.0 * u).round();
    let a = 2.0 * PI * (u - 0.25 * q);
    let a2 = a * a;
    let s = a * (1.0 + a2 * (-1.0 / 6.0 + a2 * (1.0 / 120.0 + a2 * (-1.0 / 5040.0))));
    let c = 1.0 + a2 * (-0.5 + a2 * (1.0 / 24.0 + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40320.0))));
    let k = (q as i32) & 3;
    let (s1, c1) = if k & 1 == 1 { (c, -s) } else { (s, c) };
    if k & 2 == 2 {
        (-s1, -c1)
    } else {
        (s1, c1)
    }
}

/// Eight paths' state, each field lane by lane (an array of structures of
/// arrays): the shading loop over the lanes of one chunk reads and writes
/// only this struct's fixed-size arrays, which LLVM vectorizes (separate
/// `Vec`s per field it did not: it cannot rule out their aliasing).
#[derive(Clone, Copy, Default)]
struct Chunk {
    pixel: [u32; 8],
    o: [[f32; 8]; 3],
    d: [[f32; 8]; 3],
    thr: [[f32; 8]; 3],
    prev_pdf: [f32; 8],
    alive: [u32; 8],
    // The hit and its primitive's data, gathered.
    hit: [u32; 8],
    t: [f32; 8],
    b: [[f32; 8]; 3],
    v0: [[f32; 8]; 3],
    v1: [[f32; 8]; 3],
    v2: [[f32; 8]; 3],
    n: [[f32; 8]; 3],
    albedo: [[f32; 8]; 3],
    emit: [[f32; 8]; 3],
    lpa: [f32; 8],
    // The emitter sample, picked.
    lq: [[f32; 8]; 3],
    lerr: [[f32; 8]; 3],
    ln: [[f32; 8]; 3],
    lpdf_area: [f32; 8],
    lemit: [[f32; 8]; 3],
    // Emitted radiance reached here; the shadow ray and what it carries if
    // unoccluded (st = 0: none).
    l: [[f32; 8]; 3],
    so: [[f32; 8]; 3],
    sd: [[f32; 8]; 3],
    st: [f32; 8],
    sc: [[f32; 8]; 3],
}

#[derive(Default)]
struct Paths {
    len: usize,
    c: Vec<Chunk>,
}

impl Paths {
    fn resize(&mut self, n: usize) {
        self.len = n;
        self.c.resize(n.div_ceil(8), Chunk::default());
        // Lanes past the end are dead: nothing to shade, nothing to add.
        if !n.is_multiple_of(8) {
            let last = self.c.last_mut().unwrap();
            for k in n % 8..8 {
                last.hit[k] = 0;
                last.alive[k] = 0;
            }
        }
    }
    fn lane(&mut self, i: usize) -> (&mut Chunk, usize) {
        (&mut self.c[i / 8], i % 8)
    }
}

#[inline(always)]
fn get(a: &[[f32; 8]; 3], k: usize) -> Vec3 {
    Vec3::new(a[0][k], a[1][k], a[2][k])
}

#[inline(always)]
fn set(a: &mut [[f32; 8]; 3], k: usize, v: Vec3) {
    a[0][k] = v.x;
    a[1][k] = v.y;
    a[2][k] = v.z;
}

#[inline(always)]
fn sel(c: bool, a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(
        if c { a.x } else { b.x },
        if c { a.y } else { b.y },
        if c { a.z } else { b.z },
    )
}

struct Ctx<'a> {
    scene: &'a Scene,
    prims: &'a PrimData,
    max_depth: u32,
    rr_depth: u32,
}

/// Shade every slot's hit: emission (MIS-weighted), the emitter sample's
/// shadow ray and contribution, the cosine-sampled continuation, Russian
/// roulette. Branch-free lane by lane (selects, no early exits, no
/// scattered writes) so that LLVM vectorizes the loop; the data-dependent
/// reads were gathered before, the film is written after.
#[inline(always)]
fn shade(ctx: &Ctx, paths: &mut Paths, depth: u32, sample: u32) {
    for ch in paths.c.iter_mut() {
        shade_chunk(ctx, ch, depth, sample);
    }
}

#[inline(always)]
fn shade_chunk(ctx: &Ctx, p_: &mut Chunk, depth: u32, sample: u32) {
    let last = depth + 1 >= ctx.max_depth;
    let rr = depth + 1 >= ctx.rr_depth;
    let g7 = limn::geometry::ray::gamma(7);
    for i in 0..8 {
        let hit = p_.hit[i] != 0;
        let (v0, v1, v2) = (get(&p_.v0, i), get(&p_.v1, i), get(&p_.v2, i));
        let n = get(&p_.n, i);
        let albedo = get(&p_.albedo, i);
        let emit = get(&p_.emit, i);
        let dir = get(&p_.d, i);
        let thr = get(&p_.thr, i);
        let t = p_.t[i];
        let (b0, b1, b2) = (p_.b[0][i], p_.b[1][i], p_.b[2][i]);
        let p = v0 * b0 + v1 * b1 + v2 * b2;
        let err = ((v0 * b0).abs() + (v1 * b1).abs() + (v2 * b2).abs()) * g7;
        let cos_hit = n.dot(dir);
        // Emission, weighted against the BSDF sample that found it.
        let light_pdf = p_.lpa[i] * t * t / (-cos_hit);
        let a2 = p_.prev_pdf[i] * p_.prev_pdf[i];
        let w = if depth == 0 {
            1.0
        } else {
            a2 / (a2 + light_pdf * light_pdf)
        };
        let l = sel(hit && cos_hit < 0.0, thr * emit * w, Vec3::ZERO);
        set(&mut p_.l, i, l);
        let ns = sel(cos_hit > 0.0, -n, n);
        let f = albedo * (1.0 / PI);
        // Emitter sample.
        let q = get(&p_.lq, i);
        let lerr = get(&p_.lerr, i);
        let ln = get(&p_.ln, i);
        let to = q - p;
        let dist2 = to.length_squared();
        let dist = dist2.sqrt();
        let wi = to / dist;
        let cos_l = -ln.dot(wi);
        let cos_s = ns.dot(wi);
        let lpdf = p_.lpdf_area[i] * dist2 / cos_l;
        let bpdf = cos_s * (1.0 / PI);
        let wl = lpdf * lpdf / (lpdf * lpdf + bpdf * bpdf);
        let c = thr * f * get(&p_.lemit, i) * (cos_s * wl / lpdf);
        let origin = offset_ray_origin(p, err, n, wi);
        let target = offset_ray_origin(q, lerr, ln, origin - q);
        let sdv = target - origin;
        let sl = sdv.length();
        let shadow = hit && !last && cos_l > 0.0 && cos_s > 0.0 && dist2 > 0.0;
        set(&mut p_.so, i, origin);
        set(&mut p_.sd, i, sdv / sl);
        p_.st[i] = if shadow {
            sl * (1.0 - 4.0 * f32::EPSILON)
        } else {
            0.0
        };
        set(&mut p_.sc, i, c);
        // Cosine-weighted continuation (Frisvad/Duff frame about ns).
        let pix = p_.pixel[i];
        let u1 = rand(pix, sample, 5 * depth + 3);
        let u2 = rand(pix, sample, 5 * depth + 4);
        let r = u1.sqrt();
        let (s, c) = sincos_turns(u2);
        let z = (1.0 - u1).max(0.0).sqrt();
        let sign = 1.0f32.copysign(ns.z);
        let a = -1.0 / (sign + ns.z);
        let bb = ns.x * ns.y * a;
        let tx = Vec3::new(1.0 + sign * ns.x * ns.x * a, sign * bb, -sign * ns.x);
        let ty = Vec3::new(bb, sign + ns.y * ns.y * a, -ns.y);
        let wo = (tx * (r * c) + ty * (r * s) + ns * z).normalize();
        let thr = thr * albedo;
        p_.prev_pdf[i] = z * (1.0 / PI);
        set(&mut p_.o, i, offset_ray_origin(p, err, n, wo));
        set(&mut p_.d, i, wo);
        let tm = thr.max_element();
        let qrr = tm.min(0.95);
        let urr = rand(pix, sample, 5 * depth + 5);
        let alive = hit && !last && tm > 0.0 && z > 0.0 && (!rr || urr < qrr);
        set(&mut p_.thr, i, if rr { thr / qrr } else { thr });
        p_.alive[i] = alive as u32;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn shade_avx2(ctx: &Ctx, paths: &mut Paths, depth: u32, sample: u32) {
    shade(ctx, paths, depth, sample)
}

fn render(ctx: &Ctx, spp: u32, avx2: bool) -> Vec<Vec3> {
    let scene = ctx.scene;
    let (w, h) = (scene.settings.width, scene.settings.height);
    let mut film = vec![Vec3::ZERO; (w * h) as usize];
    let lights = &scene.lights.lights;
    let mut paths = Paths::default();
    for y0 in (0..h).step_by(WAVE as usize) {
        for x0 in (0..w).step_by(WAVE as usize) {
            for sample in 0..spp {
                // Camera rays.
                let (x1, y1) = ((x0 + WAVE).min(w), (y0 + WAVE).min(h));
                let n = ((x1 - x0) * (y1 - y0)) as usize;
                paths.resize(n);
                let mut i = 0;
                for y in y0..y1 {
                    for x in x0..x1 {
                        let pix = y * w + x;
                        let u = Vec2::new(rand(pix, sample, 0), rand(pix, sample, 1));
                        let ray = scene.camera.generate_ray(Vec2::new(x as f32, y as f32) + u);
                        let (ch, k) = paths.lane(i);
                        ch.pixel[k] = pix;
                        set(&mut ch.o, k, ray.origin);
                        set(&mut ch.d, k, ray.direction);
                        set(&mut ch.thr, k, Vec3::ONE);
                        ch.prev_pdf[k] = 0.0;
                        i += 1;
                    }
                }
                let mut depth = 0;
                while paths.len > 0 {
                    let m = paths.len;
                    // Trace, one ray at a time, and gather what shading reads.
                    for i in 0..m {
                        let (ch, k) = paths.lane(i);
                        let ray = Ray::new(get(&ch.o, k), get(&ch.d, k), f32::INFINITY);
                        let (hit, prim, t, b) = match scene.bvh.intersect(&ray) {
                            Some(hit) => (1, hit.primitive as usize, hit.local.t, hit.local.b),
                            None => (0, 0, 0.0, [0.0; 3]),
                        };
                        ch.hit[k] = hit;
                        ch.t[k] = t;
                        for (row, b) in ch.b.iter_mut().zip(b) {
                            row[k] = b;
                        }
                        let d = ctx.prims;
                        let v = d.p[prim];
                        set(&mut ch.v0, k, v[0]);
                        set(&mut ch.v1, k, v[1]);
                        set(&mut ch.v2, k, v[2]);
                        set(&mut ch.n, k, d.n[prim]);
                        set(&mut ch.albedo, k, d.albedo[prim]);
                        set(&mut ch.emit, k, d.emission[prim]);
                        ch.lpa[k] = d.light_pdf_area[prim];
                        // Pick the emitter sample (a search per lane).
                        let pix = ch.pixel[k];
                        let ul = rand(pix, sample, 5 * depth + 2);
                        let uy = rand(pix, sample, 5 * depth + 6);
                        let s = ul * lights.len() as f32;
                        let li = (s as usize).min(lights.len() - 1);
                        let Light::Triangles {
                            triangles,
                            normals,
                            areas,
                            emission,
                            ..
                        } = &lights[li]
                        else {
                            unreachable!()
                        };
                        let (t, _, ux) = areas.sample_remapped(s - li as f32);
                        let tri = triangles[t];
                        let sq = ux.sqrt();
                        let (b1, b2) = (1.0 - sq, uy * sq);
                        let b0 = 1.0 - b1 - b2;
                        let q = tri[0] * b0 + tri[1] * b1 + tri[2] * b2;
                        let err = ((tri[0] * b0).abs() + (tri[1] * b1).abs() + (tri[2] * b2).abs())
                            * limn::geometry::ray::gamma(7);
                        set(&mut ch.lq, k, q);
                        set(&mut ch.lerr, k, err);
                        set(&mut ch.ln, k, normals[t]);
                        ch.lpdf_area[k] = 1.0 / (lights.len() as f32 * areas.total() as f32);
                        set(&mut ch.lemit, k, *emission);
                    }
                    #[cfg(target_arch = "x86_64")]
                    if avx2 {
                        // SAFETY: `avx2` is true only where the CPU has
                        // AVX2 and FMA (checked in main).
                        unsafe { shade_avx2(ctx, &mut paths, depth, sample) };
                    } else {
                        shade(ctx, &mut paths, depth, sample);
                    }
                    #[cfg(not(target_arch = "x86_64"))]
                    shade(ctx, &mut paths, depth, sample);
                    // Emission reached, then shadow rays one at a time.
                    for i in 0..m {
                        let (ch, k) = paths.lane(i);
                        let mut l = get(&ch.l, k);
                        let st = ch.st[k];
                        if st > 0.0 {
                            let ray = Ray::new(get(&ch.so, k), get(&ch.sd, k), st);
                            if !scene.bvh.occluded(&ray) {
                                l += get(&ch.sc, k);
                            }
                        }
                        // As limn drops a non-finite sample.
                        if l.is_finite() {
                            film[ch.pixel[k] as usize] += l;
                        }
                    }
                    // Keep the live paths.
                    let mut j = 0;
                    for i in 0..m {
                        let (ci, k) = (i / 8, i % 8);
                        if paths.c[ci].alive[k] != 0 {
                            let src = &paths.c[ci];
                            let (pix, pdf) = (src.pixel[k], src.prev_pdf[k]);
                            let (o, d, thr) = (get(&src.o, k), get(&src.d, k), get(&src.thr, k));
                            let (dst, kj) = paths.lane(j);
                            dst.pixel[kj] = pix;
                            set(&mut dst.o, kj, o);
                            set(&mut dst.d, kj, d);
                            set(&mut dst.thr, kj, thr);
                            dst.prev_pdf[kj] = pdf;
                            j += 1;
                        }
                    }
                    paths.resize(j);
                    depth += 1;
                }
            }
        }
    }
    film
}

fn main() {
    // `cargo bench` adds `--bench`.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let default_scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-box.toml");
    let (scene_path, spp, out) = match &args[..] {
        [] => (default_scene, "64", None),
        [scene] => (scene.as_str(), "64", None),
        [scene, spp] => (scene.as_str(), spp.as_str(), None),
        [scene, spp, out] => (scene.as_str(), spp.as_str(), Some(out)),
        _ => {
            eprintln!("usage: wavefront_probe [SCENE [SPP [OUT.exr]]]");
            std::process::exit(2);
        }
    };
    let spp: u32 = spp.parse().expect("SPP is a number");
    let desc = limn::scene::load_scene(scene_path.as_ref()).unwrap_or_else(|e| panic!("{e}"));
    let scene = limn::build::build_scene(&desc).unwrap_or_else(|e| panic!("{e}"));
    if scene.environment.is_some() {
        eprintln!("wavefront_probe: scenes without an environment only");
        std::process::exit(2);
    }
    let prims = prim_data(&scene).unwrap_or_else(|e| {
        eprintln!("wavefront_probe: {e}");
        std::process::exit(2)
    });
    let ctx = Ctx {
        scene: &scene,
        prims: &prims,
        // −1: no limit.
        max_depth: u32::try_from(scene.settings.max_depth).unwrap_or(u32::MAX),
        rr_depth: scene.settings.rr_depth,
    };
    #[cfg(target_arch = "x86_64")]
    let avx2 = is_x86_feature_detected!("avx2")
        && is_x86_feature_detected!("fma")
        && std::env::var("PROBE_SCALAR").is_err();
    #[cfg(not(target_arch = "x86_64"))]
    let avx2 = false;
    let start = Instant::now();
    let image = render(&ctx, spp, avx2);
    let secs = start.elapsed().as_secs_f64();
    let (w, h) = (scene.settings.width, scene.settings.height);
    let mut film = Film::window(w, h, 0, 0, w, h);
    for (px, l) in film.pixels.iter_mut().zip(&image) {
        let l = l.as_dvec3();
        px.weighted = l;
        px.weight = spp as f64;
        px.sum = l;
        px.sum_sq = DVec3::ZERO;
        px.count = spp as u64;
    }
    let meta = limn::io::film_exr::FilmMeta {
        width: w,
        height: h,
        samples: 0..spp,
        crop: limn::render::Crop {
            x0: 0,
            y0: 0,
            x1: w,
            y1: h,
        },
        seed: 0,
        scene_hash: 0,
        seconds: secs,
        integrator: "wavefront_probe".into(),
        footprint_spp: None,
    };
    if let Some(out) = out {
        limn::io::film_exr::write_film(out.as_ref(), &film, &meta, false, false)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    println!(
        "{scene_path}: {spp} spp in {secs:.3} s ({:.2} Msamples/s, one thread, {})",
        (w * h * spp) as f64 / secs / 1e6,
        if avx2 {
            "AVX2+FMA shading"
        } else {
            "baseline shading"
        }
    );
}
