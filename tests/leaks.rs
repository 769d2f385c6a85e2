//! Leak tests: rays aimed exactly at the edges and vertices of closed
//! meshes (an icosphere, a finely tessellated UV sphere, a cube), from
//! outside and from inside, near the origin and far from it, must always
//! hit the mesh. A ray that passes between two triangles of a closed mesh
//! is a leak.
//!
//! The default tests trace about 3 million rays in all; the ignored
//! `many_rays_*` test traces 60 million (`cargo test --release --test leaks
//! -- --ignored`).

mod common;
use common::*;
use glam::{DMat4, DVec3, Vec3};
use limn::accel::Bvh;
use limn::geometry::primitive::Primitive;
use limn::geometry::Ray;
use limn::sampling::sampler::mix64;
use limn::world::Scene;

/// A closed, outward-wound triangle mesh in f64.
#[derive(Clone)]
struct ClosedMesh {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
}

impl ClosedMesh {
    fn edges(&self) -> Vec<(u32, u32)> {
        let mut e: Vec<(u32, u32)> = self
            .triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        e.sort_unstable();
        e.dedup();
        e
    }

    fn transformed(&self, m: DMat4) -> ClosedMesh {
        ClosedMesh {
            positions: self
                .positions
                .iter()
                .map(|p| m.transform_point3(*p))
                .collect(),
            triangles: self.triangles.clone(),
        }
    }
}

fn icosphere(levels: u32) -> ClosedMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut positions: Vec<DVec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| DVec3::from(*p).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<DVec3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                positions.push(((positions[a as usize] + positions[b as usize]) * 0.5).normalize());
                positions.len() as u32 - 1
            })
        };
        for t in &triangles {
            let ab = midpoint(t[0], t[1], &mut positions);
            let bc = midpoint(t[1], t[2], &mut positions);
            let ca = midpoint(t[2], t[0], &mut positions);
            next.extend([[t[0], ab, ca], [t[1], bc, ab], [t[2], ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    ClosedMesh {
        positions,
        triangles,
    }
}

/// A UV sphere: `rings` latitude bands, `segments` around, fans at the poles.
fn uv_sphere(rings: u32, segments: u32) -> ClosedMesh {
    let mut positions = vec![DVec3::Z];
    for i in 1..rings {
        let v = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let u = 2.0 * std::f64::consts::PI * j as f64 / segments as f64;
            positions.push(DVec3::new(v.sin() * u.cos(), v.sin() * u.sin(), v.cos()));
        }
    }
    positions.push(-DVec3::Z);
    let south = positions.len() as u32 - 1;
    let ring = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
    let mut triangles = Vec::new();
    for j in 0..segments {
        triangles.push([0, ring(1, j), ring(1, j + 1)]);
        triangles.push([south, ring(rings - 1, j + 1), ring(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j),
                ring(i + 1, j + 1),
            );
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    ClosedMesh {
        positions,
        triangles,
    }
}

/// The cube [-1,1]³, each face split into n×n quads of two triangles.
fn cube(n: u32) -> ClosedMesh {
    let mut positions = Vec::new();
    let mut index = std::collections::HashMap::new();
    let mut triangles = Vec::new();
    let mut vertex = |p: DVec3, positions: &mut Vec<DVec3>| -> u32 {
        let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        *index.entry(key).or_insert_with(|| {
            positions.push(p);
            positions.len() as u32 - 1
        })
    };
    for axis in 0..3 {
        for side in [-1.0, 1.0] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let at = |i: u32, j: u32| {
                let mut p = [0.0; 3];
                p[axis] = side;
                p[u] = -1.0 + 2.0 * i as f64 / n as f64;
                p[v] = -1.0 + 2.0 * j as f64 / n as f64;
                DVec3::from(p)
            };
            for i in 0..n {
                for j in 0..n {
                    let a = vertex(at(i, j), &mut positions);
                    let b = vertex(at(i + 1, j), &mut positions);
                    let c = vertex(at(i + 1, j + 1), &mut positions);
                    let d = vertex(at(i, j + 1), &mut positions);
                    // Outward: (u, v, axis) is right-handed.
                    if side > 0.0 {
                        triangles.push([a, b, c]);
                        triangles.push([a, c, d]);
                    } else {
                        triangles.push([a, c, b]);
                        triangles.push([a, d, c]);
                    }
                }
            }
        }
    }
    ClosedMesh {
        positions,
        triangles,
    }
}

/// A deterministic stream of uniform numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        (mix64(self.0) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn direction(&mut self) -> DVec3 {
        let z = 1.0 - 2.0 * self.next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * std::f64::consts::PI * self.next();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

/// A point on an edge (at a random parameter or its midpoint) or at a
/// vertex, in the frame the rays are traced in, with the unit normals of
/// the faces that meet there.
struct Target {
    p: Vec3,
    normals: Vec<DVec3>,
}

fn targets(
    mesh: &ClosedMesh,
    to_frame: &dyn Fn(DVec3) -> Vec3,
    n: usize,
    rng: &mut Rng,
) -> Vec<Target> {
    let edges = mesh.edges();
    let normal = |t: &[u32; 3]| {
        let p = t.map(|i| mesh.positions[i as usize]);
        (p[1] - p[0]).cross(p[2] - p[0]).normalize()
    };
    let mut faces_of = vec![Vec::new(); mesh.positions.len()];
    for (f, t) in mesh.triangles.iter().enumerate() {
        for &v in t {
            faces_of[v as usize].push(f);
        }
    }

    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let k = (rng.next() * (edges.len() + mesh.positions.len()) as f64) as usize;
        if k < edges.len() {
            // The f32 edge endpoints, and a point on the segment between them
            // as f32 rounds it: a ray through it passes within rounding of
            // the shared edge, where the two triangles must agree. (Not too
            // near an endpoint, which rounding could move it onto: vertices
            // are aimed at on their own.)
            let (a, b) = edges[k];
            let (pa, pb) = (
                to_frame(mesh.positions[a as usize]),
                to_frame(mesh.positions[b as usize]),
            );
            let s = if rng.next() < 0.25 {
                0.5
            } else {
                0.05 + 0.9 * rng.next() as f32
            };
            let normals = faces_of[a as usize]
                .iter()
                .filter(|f| faces_of[b as usize].contains(f))
                .map(|&f| normal(&mesh.triangles[f]))
                .collect();
            out.push(Target {
                p: pa + (pb - pa) * s,
                normals,
            });
        } else {
            let v = (k - edges.len()) as u32;
            out.push(Target {
                p: to_frame(mesh.positions[v as usize]),
                normals: faces_of[v as usize]
                    .iter()
                    .map(|&f| normal(&mesh.triangles[f]))
                    .collect(),
            });
        }
    }
    out
}

#[derive(Debug, Default)]
struct Tally {
    rays: usize,
    leaks: usize,
}

/// Trace rays at every target from inside (origins near the centre of the
/// convex mesh: every such ray must leave through the surface) and from
/// outside (origins `far` away, in directions on the outer side of every
/// face that meets at the target, by at least cos = 0.1: such a ray must
/// enter there; a grazing ray may pass outside, since the target is the
/// f32 rounding of a point on the surface). Each must hit something no
/// further than its target, up to that rounding.
fn shoot(
    intersect: &dyn Fn(&Ray) -> Option<f32>,
    center: Vec3,
    inside_radius: f32,
    far: f32,
    targets: &[Target],
    rng: &mut Rng,
) -> Tally {
    let mut tally = Tally::default();
    for target in targets {
        let t = target.p;
        for from_inside in [false, true] {
            let o = if from_inside {
                center + (rng.direction() * (inside_radius as f64 * rng.next())).as_vec3()
            } else {
                let enters = |w: DVec3| target.normals.iter().all(|n| w.dot(*n) >= 0.1);
                let mut w = rng.direction();
                for _ in 0..200 {
                    if enters(w) {
                        break;
                    }
                    w = rng.direction();
                }
                if !enters(w) {
                    w = target.normals.iter().sum::<DVec3>().normalize();
                    assert!(enters(w), "no direction enters at {t:?}");
                }
                t + (w * far as f64).as_vec3()
            };
            let d = t - o;
            let dist = d.length();
            if dist.is_nan() || dist <= 0.0 {
                continue;
            }
            let ray = Ray::new(o, d / dist, f32::INFINITY);
            tally.rays += 1;
            // The target is the f32 rounding of a point on the surface.
            let tol = dist * 1e-4 + 8.0 * f32::EPSILON * t.abs().max(o.abs()).max_element();
            match intersect(&ray) {
                Some(hit) if hit <= dist + tol => {}
                h => {
                    if tally.leaks < 5 && std::env::var("LEAK_DEBUG").is_ok() {
                        eprintln!(
                            "leak: inside={from_inside} o={o:?} t={t:?} dist={dist} hit={h:?}"
                        );
                    }
                    tally.leaks += 1
                }
            }
        }
    }
    tally
}

fn mesh_scene(mesh: &ClosedMesh) -> Scene {
    let mut d = empty_scene(
        settings(8, 8, 1),
        camera([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 40.0),
    );
    let m = add_material(&mut d, diffuse(0.5));
    d.shapes.push(inline_mesh(
        mesh.positions.clone(),
        mesh.triangles.clone(),
        None,
        m,
    ));
    // The camera must not pull the render frame away from the mesh.
    d.camera.eye = mesh.positions[0] * 3.0;
    d.camera.look_at = DVec3::ZERO;
    build(&d)
}

/// Through the public scene API: the mesh placed by `m` in scene
/// coordinates, rays traced in the render frame.
fn leaks_through_scene(mesh: &ClosedMesh, m: DMat4, n_targets: usize, seed: u64) -> Tally {
    let placed = mesh.transformed(m);
    let scene = mesh_scene(&placed);
    let frame = scene.frame;
    let to_frame = |p: DVec3| frame.to_render(p).as_vec3();
    let center = to_frame(m.transform_point3(DVec3::ZERO));
    // Half the radius of the inscribed sphere of the unit cube / sphere.
    let unit = (m.transform_vector3(DVec3::X).length() * frame.scale) as f32;
    let mut rng = Rng(seed);
    let t = targets(&placed, &to_frame, n_targets, &mut rng);
    shoot(
        &|r| scene.intersect(r).map(|si| si.t),
        center,
        0.4 * unit,
        10.0 * unit,
        &t,
        &mut rng,
    )
}

/// Straight into the BVH, in raw f32 coordinates (no render frame): the
/// mesh scaled by `scale` and moved by `offset`.
fn leaks_raw(mesh: &ClosedMesh, scale: f64, offset: DVec3, n_targets: usize, seed: u64) -> Tally {
    let m = DMat4::from_translation(offset) * DMat4::from_scale(DVec3::splat(scale));
    let placed = mesh.transformed(m);
    let p32: Vec<Vec3> = placed.positions.iter().map(|p| p.as_vec3()).collect();
    let prims = placed
        .triangles
        .iter()
        .enumerate()
        .map(|(f, t)| Primitive::Triangle {
            p: t.map(|i| p32[i as usize]),
            mesh: 0,
            face: f as u32,
        })
        .collect();
    let bvh = Bvh::build(prims);
    let mut rng = Rng(seed);
    let t = targets(&placed, &|p| p.as_vec3(), n_targets, &mut rng);
    shoot(
        &|r| bvh.intersect(r).map(|h| h.local.t),
        offset.as_vec3(),
        (0.4 * scale) as f32,
        (10.0 * scale) as f32,
        &t,
        &mut rng,
    )
}

fn meshes() -> Vec<(&'static str, ClosedMesh)> {
    vec![
        ("icosphere(4)", icosphere(4)),
        ("uv_sphere(96x48)", uv_sphere(48, 96)),
        ("cube(1)", cube(1)),
        ("cube(16)", cube(16)),
    ]
}

fn run(n_targets: usize) {
    let mut total = Tally::default();
    let mut report = Vec::new();
    for (name, mesh) in meshes() {
        let cases: Vec<(String, Tally)> = vec![
            (
                "scene, at the origin".into(),
                leaks_through_scene(&mesh, DMat4::IDENTITY, n_targets, 1),
            ),
            (
                "scene, rotated, ×1e3, moved by 1e5".into(),
                leaks_through_scene(
                    &mesh,
                    DMat4::from_translation(DVec3::new(1e5, -2e5, 3e5))
                        * DMat4::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7)
                        * DMat4::from_scale(DVec3::splat(1e3)),
                    n_targets,
                    2,
                ),
            ),
            (
                "scene, ×1e-4".into(),
                leaks_through_scene(&mesh, DMat4::from_scale(DVec3::splat(1e-4)), n_targets, 3),
            ),
            (
                "raw f32, unit size".into(),
                leaks_raw(&mesh, 1.0, DVec3::ZERO, n_targets, 4),
            ),
            (
                "raw f32, unit size at 1e4".into(),
                leaks_raw(&mesh, 1.0, DVec3::new(1e4, 2e4, -3e4), n_targets, 5),
            ),
            (
                // f32 steps are 1e-6 here: 80 of them along an icosphere edge.
                "raw f32, ×1e-3 at 10".into(),
                leaks_raw(&mesh, 1e-3, DVec3::new(10.0, 0.0, 0.0), n_targets, 6),
            ),
        ];
        for (case, t) in cases {
            total.rays += t.rays;
            total.leaks += t.leaks;
            if t.leaks > 0 {
                report.push(format!(
                    "{name}, {case}: {} leaks in {} rays",
                    t.leaks, t.rays
                ));
            }
        }
    }
    eprintln!("{} rays, {} leaks", total.rays, total.leaks);
    assert!(total.leaks == 0, "leaks:\n{}", report.join("\n"));
}

#[test]
fn no_ray_passes_between_the_triangles_of_a_closed_mesh() {
    // 4 meshes × 6 placements × 2 (outside, inside) × 60k ≈ 2.9M rays.
    run(60_000);
}

#[test]
#[ignore = "60 million rays: run with --ignored"]
fn many_rays_no_ray_passes_between_the_triangles_of_a_closed_mesh() {
    run(1_250_000);
}
