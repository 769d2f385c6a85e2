//! Measures the BVH traversal choices of docs/robustness.md: how many
//! closest hits each loses against brute force, and how fast it is.
//!
//! - `ours`: `Bvh::intersect`, obvhs's `traverse!` loop with limn's node
//!   test (no near clamp, true inverse, error-padded slabs).
//! - `obvhs`: obvhs's own `ray_traverse` as limn used it before (near
//!   distance clamped to 1e-4, `safe_inverse`).
//! - `scaled`: obvhs's own node test, handed a ray whose direction is
//!   scaled by 2^-40 (so its t-units make the 1e-4 clamp 1e-16 long) and
//!   whose inverse direction limn computes itself (obvhs's `safe_inverse`
//!   would clamp every scaled component).
//!
//! `cargo run --release --example bvh_near` (prints a Markdown table).

use glam::{DVec3, Vec2, Vec3, Vec3A};
use limn::accel::Bvh;
use limn::build::build_scene;
use limn::geometry::triangle::LazySheared;
use limn::geometry::{Frame, Ray};
use limn::integrator::path::spawn_ray;
use limn::sampling::sampler::Sampler;
use limn::scene::description::*;
use limn::scene::load_scene;
use limn::world::Scene;
use std::path::{Path, PathBuf};
use std::time::Instant;

type Closest = Option<(u32, f32)>;

/// limn's BVH, and obvhs's own tree over the same primitives (limn keeps
/// only its own nodes, with f32 boxes), built as limn builds it.
struct Subject<'a> {
    bvh: &'a Bvh,
    obvhs: obvhs::cwbvh::CwBvh,
}

impl<'a> Subject<'a> {
    fn new(bvh: &'a Bvh) -> Self {
        let aabbs: Vec<obvhs::aabb::Aabb> = bvh
            .primitives
            .iter()
            .map(|p| {
                let (lo, hi) = p.bounds();
                obvhs::aabb::Aabb::new(Vec3A::from(lo), Vec3A::from(hi))
            })
            .collect();
        let obvhs = obvhs::cwbvh::builder::build_cwbvh(
            &aabbs,
            obvhs::BvhBuildParams::medium_build(),
            &mut std::time::Duration::default(),
        );
        Subject { bvh, obvhs }
    }
}

fn ours(s: &Subject, ray: &Ray) -> Closest {
    s.bvh.intersect(ray).map(|h| (h.primitive, h.local.t))
}

fn obvhs_plain(s: &Subject, ray: &Ray) -> Closest {
    let mut sheared = LazySheared::new(ray)?;
    let mut best = None;
    let mut r = *ray;
    let mut hit = obvhs::ray::RayHit::none();
    s.obvhs.ray_traverse(
        obvhs::ray::Ray::new(
            Vec3A::from(ray.origin),
            Vec3A::from(ray.direction),
            0.0,
            ray.t_max,
        ),
        &mut hit,
        |_, slot| {
            let id = s.obvhs.primitive_indices[slot] as usize;
            match s.bvh.primitives[id].intersect(&r, &mut sheared) {
                Some(h) => {
                    r.t_max = h.t;
                    best = Some((id as u32, h.t));
                    h.t
                }
                None => f32::INFINITY,
            }
        },
    );
    best
}

const K: f32 = 1.0 / (1u64 << 40) as f32;

fn obvhs_scaled(s: &Subject, ray: &Ray) -> Closest {
    let mut sheared = LazySheared::new(ray)?;
    let d = Vec3A::from(ray.direction) + Vec3A::ZERO;
    let inv = (Vec3A::ONE / d) / K;
    let inv = Vec3A::select(
        inv.abs().cmple(Vec3A::splat(1e30)),
        inv,
        Vec3A::splat(1e30).copysign(d),
    );
    let oray = obvhs::ray::Ray {
        origin: Vec3A::from(ray.origin),
        direction: d * K,
        inv_direction: inv,
        tmin: 0.0,
        tmax: ray.t_max / K,
    };
    let mut best = None;
    let mut r = *ray;
    let mut hit = obvhs::ray::RayHit::none();
    s.obvhs.ray_traverse(oray, &mut hit, |_, slot| {
        let id = s.obvhs.primitive_indices[slot] as usize;
        match s.bvh.primitives[id].intersect(&r, &mut sheared) {
            Some(h) => {
                r.t_max = h.t;
                best = Some((id as u32, h.t));
                h.t / K
            }
            None => f32::INFINITY,
        }
    });
    best
}

fn brute(s: &Subject, ray: &Ray) -> Closest {
    let bvh = s.bvh;
    let mut sheared = LazySheared::new(ray)?;
    let mut r = *ray;
    let mut best = None;
    for (i, p) in bvh.primitives.iter().enumerate() {
        if let Some(h) = p.intersect(&r, &mut sheared) {
            r.t_max = h.t;
            best = Some((i as u32, h.t));
        }
    }
    best
}

/// Camera rays through every pixel and, from each camera hit, one bounce
/// ray in a cosine-ish direction: the two kinds of ray a render traces.
fn rays(scene: &Scene, w: u32, h: u32) -> Vec<Ray> {
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let mut s = Sampler::new(1, x, y, 0);
            let film = Vec2::new(
                (x as f32 + s.next_1d()) * scene.settings.width as f32 / w as f32,
                (y as f32 + s.next_1d()) * scene.settings.height as f32 / h as f32,
            );
            let ray = scene.camera.generate_ray(film);
            out.push(ray);
            if let Some(si) = scene.intersect(&ray) {
                let u = s.next_2d();
                let r = u.x.sqrt();
                let phi = 2.0 * std::f32::consts::PI * u.y;
                let local = Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u.x).max(0.0).sqrt());
                let n = if si.n.dot(ray.direction) < 0.0 {
                    si.n
                } else {
                    -si.n
                };
                out.push(spawn_ray(&si, Frame::from_normal(n).to_world(local)));
            }
        }
    }
    out
}

fn ground_scene() -> Scene {
    let mut shapes = vec![ShapeDesc {
        name: "ground".into(),
        material: 0,
        emission: None,
        geometry: GeometryDesc::Sphere {
            center: DVec3::new(0.0, -1e6, 0.0),
            radius: 1e6,
        },
    }];
    for i in 0..25 {
        let (x, z) = ((i % 5) as f64 * 2.5 - 5.0, (i / 5) as f64 * 2.5 - 8.0);
        shapes.push(ShapeDesc {
            name: format!("ball{i}"),
            material: 0,
            emission: None,
            geometry: GeometryDesc::Sphere {
                center: DVec3::new(x, 1.0, z),
                radius: 1.0,
            },
        });
    }
    let d = SceneDescription {
        file: PathBuf::from("ground.toml"),
        render: RenderSettings {
            width: 256,
            height: 256,
            spp: 1,
            ..RenderSettings::default()
        },
        camera: CameraDesc {
            eye: DVec3::new(0.0, 3.0, 8.0),
            look_at: DVec3::new(0.0, 0.5, -3.0),
            up: DVec3::Y,
            fov: 60.0,
            fov_axis: FovAxis::X,
            clip: None,
        },
        materials: vec![MaterialDesc::Diffuse {
            reflectance: TextureDesc::Constant(DVec3::splat(0.5)),
            one_sided: false,
        }],
        shapes,
        point_lights: vec![],
        environment: None,
        environment_map: None,
    };
    build_scene(&d).unwrap()
}

/// Rays from inside the cube [-1,1]³ (16×16 quads a face) through points
/// on its edges and vertices: each must hit it. Returns the misses.
fn cube_leaks(f: fn(&Subject, &Ray) -> Closest, n: usize) -> (usize, usize) {
    let m = 16;
    let mut prims = Vec::new();
    let grid = |i: u32| -1.0 + 2.0 * i as f32 / m as f32;
    for axis in 0..3 {
        for side in [-1.0f32, 1.0] {
            for i in 0..m {
                for j in 0..m {
                    let at = |a: u32, b: u32| {
                        let mut p = [0.0; 3];
                        p[axis] = side;
                        p[(axis + 1) % 3] = grid(a);
                        p[(axis + 2) % 3] = grid(b);
                        Vec3::from(p)
                    };
                    let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                    for t in [[a, b, c], [a, c, d]] {
                        prims.push(limn::geometry::primitive::Primitive::Triangle {
                            p: t,
                            mesh: 0,
                            face: prims.len() as u32,
                        });
                    }
                }
            }
        }
    }
    let bvh = Bvh::build(prims);
    let bvh = Subject::new(&bvh);
    let mut state = 1u64;
    let mut next = || {
        state = limn::sampling::sampler::mix64(state.wrapping_add(0x9E37_79B9_7F4A_7C15));
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut leaks = 0;
    for _ in 0..n {
        // A point on a grid line of a face (an edge of two triangles).
        let axis = (next() * 3.0) as usize % 3;
        let mut t = [0.0f32; 3];
        t[axis] = if next() < 0.5 { -1.0 } else { 1.0 };
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let (line, along) = if next() < 0.5 { (u, v) } else { (v, u) };
        t[line] = grid((next() * (m + 1) as f32) as u32 % (m + 1));
        t[along] = -1.0 + 2.0 * next();
        let t = Vec3::from(t);
        let o = Vec3::new(next(), next(), next()) * 0.8 - 0.4;
        let d = t - o;
        let ray = Ray::new(o, d / d.length(), f32::INFINITY);
        if f(&bvh, &ray).is_none() {
            leaks += 1;
        }
    }
    (leaks, n)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenes: Vec<(String, Scene)> = vec![
        (
            "cornell-box".into(),
            build_scene(&load_scene(&root.join("scenes/cornell-box.toml")).unwrap()).unwrap(),
        ),
        (
            "mesh-knot".into(),
            build_scene(&load_scene(&root.join("scenes/mesh-knot.toml")).unwrap()).unwrap(),
        ),
        ("unit balls on a 1e6 ground".into(), ground_scene()),
    ];
    type Variant = (&'static str, fn(&Subject, &Ray) -> Closest);
    let variants: [Variant; 3] = [
        ("ours", ours),
        ("obvhs", obvhs_plain),
        ("scaled", obvhs_scaled),
    ];
    println!("| traversal | rays from inside a cube(16) through its edges that escape |");
    println!("|---|---|");
    for (vname, f) in variants {
        let (l, n) = cube_leaks(f, 1_000_000);
        println!("| {vname} | {l} of {n} |");
    }
    println!();
    println!("| scene | rays | traversal | lost hits (vs brute force, sample) | wrong closest | Mrays/s (median of 9, one thread) |");
    println!("|---|---|---|---|---|---|");
    for (name, scene) in &scenes {
        let rays = rays(scene, 400, 400);
        let subject = Subject::new(&scene.bvh);
        let sample: Vec<&Ray> = rays.iter().step_by(16).collect();
        let reference: Vec<Closest> = sample.iter().map(|r| brute(&subject, r)).collect();
        // Timing rounds interleave the variants, so a noisy neighbour on a
        // shared machine slows them alike; medians over the rounds.
        let mut speeds = vec![Vec::new(); variants.len()];
        for _ in 0..9 {
            for (k, (_, f)) in variants.iter().enumerate() {
                let start = Instant::now();
                let mut n = 0usize;
                for r in &rays {
                    n += f(&subject, r).is_some() as usize;
                }
                std::hint::black_box(n);
                speeds[k].push(rays.len() as f64 / start.elapsed().as_secs_f64() / 1e6);
            }
        }
        for ((vname, f), sp) in variants.iter().zip(speeds) {
            let (mut lost, mut wrong) = (0, 0);
            for (r, want) in sample.iter().zip(&reference) {
                let got = f(&subject, r);
                match (want, got) {
                    (Some(_), None) => lost += 1,
                    (Some((_, a)), Some((_, b))) if (a - b).abs() > 1e-6 * a.abs() => wrong += 1,
                    _ => {}
                }
            }
            println!(
                "| {name} | {} | {vname} | {lost} of {} | {wrong} | {:.2} |",
                rays.len(),
                sample.len(),
                median(sp)
            );
        }
    }
}
