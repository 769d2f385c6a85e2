//! The BVH at the extremes: boxes close to a ray's origin in the render
//! frame (obvhs's node test clamps the near distance to 1e-4), a direction
//! component of −0.0, tiny direction components.

mod common;
use common::*;
use glam::{DVec3, Vec3};
use limn::accel::Bvh;
use limn::geometry::primitive::Primitive;
use limn::geometry::sphere::Sphere;
use limn::geometry::Ray;
use limn::world::Scene;

/// A ray given in scene coordinates, moved into the render frame.
fn scene_ray(scene: &Scene, o: DVec3, d: DVec3) -> Ray {
    Ray::new(
        scene.frame.to_render(o).as_vec3(),
        d.normalize().as_vec3(),
        f32::INFINITY,
    )
}

fn ground_scene(ground_radius: f64) -> Scene {
    let mut d = empty_scene(
        settings(8, 8, 1),
        camera([0.0, 2.0, 8.0], [0.0, 0.8, 0.0], 45.0),
    );
    let m = add_material(&mut d, diffuse(0.5));
    d.shapes
        .push(sphere([0.0, -ground_radius, 0.0], ground_radius, m, None));
    d.shapes.push(sphere([0.0, 1.0, 0.0], 1.0, m, None));
    d.shapes.push(sphere([2.5, 0.5, 1.0], 0.5, m, None));
    build(&d)
}

#[test]
fn unit_spheres_on_a_huge_ground_are_hit_from_close_by() {
    // In the render frame of a 1e6 ground the unit spheres are ~1e-6 across:
    // every box of theirs lies within 1e-4 of the rays below.
    let scene = ground_scene(1e6);
    let s = scene.frame.scale;
    let mut lost = 0;
    let n = 200;
    for i in 0..n {
        let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        // From 3 units away, toward the unit sphere's centre.
        let o = DVec3::new(3.0 * a.cos(), 1.0, 3.0 * a.sin());
        let ray = scene_ray(&scene, o, DVec3::new(0.0, 1.0, 0.0) - o);
        match scene.intersect(&ray) {
            Some(si) if si.shape == 1 && ((si.t as f64 / s) - 2.0).abs() < 1e-3 => {}
            _ => lost += 1,
        }
        // From the ground next to the contact, up at the sphere's side.
        let o = DVec3::new(0.3 * a.cos(), 1e-3, 0.3 * a.sin());
        let ray = scene_ray(&scene, o, DVec3::new(0.0, 1.0, 0.0) - o);
        match scene.intersect(&ray) {
            Some(si) if si.shape == 1 => {}
            _ => lost += 1,
        }
        // And a shadow ray along the same segment is occluded.
        let mut r = ray;
        r.t_max = 1.0e-6f32.max((0.5 * s) as f32);
        if !scene.occluded(&r) {
            lost += 1;
        }
    }
    assert_eq!(lost, 0, "{lost} of {} hits lost", 3 * n);
}

#[test]
fn negative_zero_direction_components_still_hit() {
    let bvh = Bvh::build(
        (0..16)
            .map(|i| Primitive::Sphere {
                sphere: Sphere::new(Vec3::new(i as f32, 0.0, 0.0), 0.25),
                shape: i,
            })
            .collect(),
    );
    for i in 0..16 {
        for d in [
            Vec3::new(-0.0, -1.0, 0.0),
            Vec3::new(0.0, -1.0, -0.0),
            Vec3::new(-0.0, -1.0, -0.0),
        ] {
            let ray = Ray::new(Vec3::new(i as f32 + 0.1, 3.0, 0.1), d, f32::INFINITY);
            let hit = bvh.intersect(&ray);
            assert!(hit.is_some(), "direction {d:?} missed sphere {i}");
            assert!(
                bvh.occluded(&ray),
                "direction {d:?}: shadow ray missed sphere {i}"
            );
        }
    }
}

#[test]
fn tiny_direction_components_keep_far_hits() {
    // obvhs replaces a direction component below f32::EPSILON by EPSILON
    // when it inverts it, so a ray that stays inside a slab for a long way
    // is taken to leave it too early. A sphere of radius 0.01 whose box
    // spans x in [0, 0.02], 1000 units away; rays starting at x = 1e-6
    // that drift by −5e-10 per unit stay in that slab all the way, but
    // with the drift taken as −1.2e-7 they would leave it after 8 units.
    let mut prims: Vec<Primitive> = (0..64)
        .map(|i| Primitive::Sphere {
            sphere: Sphere::new(Vec3::new(1.0, 0.0, -15.0 * i as f32), 0.25),
            shape: i,
        })
        .collect();
    prims.push(Primitive::Sphere {
        sphere: Sphere::new(Vec3::new(0.01, 0.0, -1000.0), 0.01),
        shape: 64,
    });
    let bvh = Bvh::build(prims);
    let mut lost = 0;
    for i in 0..64 {
        let drift = -5e-10 * (1.0 + i as f32 / 64.0);
        let d = Vec3::new(drift, 0.0, -1.0).normalize();
        let ray = Ray::new(Vec3::new(1e-6, 0.0, 5.0), d, f32::INFINITY);
        match bvh.intersect(&ray) {
            Some(h) if (h.local.t - 1005.0).abs() < 0.01 => {}
            _ => lost += 1,
        }
    }
    assert_eq!(lost, 0, "{lost} of 64 far hits lost");
}

#[test]
fn node_child_boxes_contain_their_contents() {
    // Awkward coordinates, far from the origin and on no grid.
    let mut state = 7u64;
    let mut next = || {
        state = limn::sampling::sampler::mix64(state.wrapping_add(0x9E37_79B9_7F4A_7C15));
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut prims = Vec::new();
    for i in 0..5000u32 {
        let c = Vec3::new(next(), next(), next()) * 3.7 + Vec3::new(1234.567, -89.1, 0.3);
        let p = [0, 1, 2].map(|_| c + Vec3::new(next(), next(), next()) * 0.01);
        prims.push(Primitive::Triangle {
            p,
            mesh: 0,
            face: i,
        });
    }
    let bvh = Bvh::build(prims);
    // Every primitive lies inside every box on its way down, and every
    // primitive is under exactly one leaf.
    fn check(bvh: &Bvh, node: usize, seen: &mut [u32]) -> (Vec3, Vec3) {
        let n = &bvh.nodes()[node];
        let mut all = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for c in 0..8 {
            if n.is_empty(c) {
                continue;
            }
            let (lo, hi) = if n.is_leaf(c) {
                let (start, count) = n.child_primitives(c);
                let range = start as usize..(start + count) as usize;
                for s in &mut seen[range.clone()] {
                    *s += 1;
                }
                bvh.primitives[range]
                    .iter()
                    .map(|p| p.bounds())
                    .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |a, b| {
                        (a.0.min(b.0), a.1.max(b.1))
                    })
            } else {
                check(bvh, n.child_node(c) as usize, seen)
            };
            for a in 0..3 {
                assert!(
                    n.lo[a][c] <= lo[a] && n.hi[a][c] >= hi[a],
                    "node {node} child {c} axis {a}: box [{}, {}], contents [{}, {}]",
                    n.lo[a][c],
                    n.hi[a][c],
                    lo[a],
                    hi[a]
                );
            }
            all = (all.0.min(lo), all.1.max(hi));
        }
        all
    }
    let mut seen = vec![0; bvh.primitives.len()];
    check(&bvh, 0, &mut seen);
    assert!(
        seen.iter().all(|&s| s == 1),
        "a primitive is under no leaf or two"
    );
}

#[test]
fn coincident_primitives_get_a_shallow_tree_and_are_all_found() {
    // obvhs's builder chains coincident boxes (depth ~n/7, quadratic build
    // time), deeper than its 32-entry traversal stack, which then silently
    // drops subtrees. 20000 copies of one triangle, and 20000 copies
    // jittered by 1e-7, among ordinary geometry.
    for jitter in [0.0f32, 1e-7] {
        let mut prims = Vec::new();
        for i in 0..20000u32 {
            let j = Vec3::splat(jitter * (i % 97) as f32);
            prims.push(Primitive::Triangle {
                p: [j, Vec3::X + j, Vec3::Y + j],
                mesh: 0,
                face: i,
            });
        }
        for i in 0..200u32 {
            prims.push(Primitive::Sphere {
                sphere: Sphere::new(Vec3::new(3.0 + i as f32, 0.0, 0.0), 0.4),
                shape: i,
            });
        }
        let start = std::time::Instant::now();
        let bvh = Bvh::build(prims);
        assert!(
            start.elapsed().as_secs_f64() < 5.0,
            "build took {:?}",
            start.elapsed()
        );
        assert!(bvh.depth() < 30, "depth {}", bvh.depth());
        let r = Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, f32::INFINITY);
        assert!(bvh.intersect(&r).is_some());
        for i in 0..200 {
            let r = Ray::new(Vec3::new(3.0 + i as f32, 0.0, 2.0), -Vec3::Z, f32::INFINITY);
            assert!(bvh.intersect(&r).is_some(), "sphere {i} lost");
        }
    }
}

/// Whether the ray `o + t·d`, t in [0, t_max], meets the box, in f64 (the
/// f32 inputs' differences are exact there and each quotient rounds once,
/// 2^-53, far below the f32 test's bound of a few 2^-24).
fn exact_slab_hit(o: Vec3, d: Vec3, t_max: f32, lo: [f32; 3], hi: [f32; 3]) -> bool {
    let (mut t0, mut t1) = (0.0f64, t_max as f64);
    for a in 0..3 {
        let (o, d, lo, hi) = (o[a] as f64, d[a] as f64, lo[a] as f64, hi[a] as f64);
        if d == 0.0 {
            if o < lo || o > hi {
                return false;
            }
            continue;
        }
        let (ta, tb) = ((lo - o) / d, (hi - o) / d);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    t0 <= t1
}

#[test]
fn the_node_test_never_misses_a_box_the_exact_ray_meets() {
    use limn::accel::{NodeRay, NodeTest, WideNode};
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = limn::sampling::sampler::mix64(self.0.wrapping_add(0x9E37_79B9_7F4A_7C15));
            self.0
        }
        fn unit(&mut self) -> f32 {
            (self.next() >> 40) as f32 / (1u64 << 24) as f32
        }
    }
    let mut rng = Rng(11);
    let (mut exact_hits, mut grazing) = (0u64, 0u64);
    for case in 0..100_000u64 {
        // Boxes 2^k across, at the origin or 1e3 or 1e5 of their sizes
        // away from it (the render frame keeps a scene near the origin,
        // but a small object far from the frame's centre is this).
        let scale = 2f32.powi((case % 40) as i32 - 20);
        let centre = Vec3::splat([0.0, 1e3, 1e5][(case % 3) as usize] * scale);
        let mut node = WideNode::EMPTY;
        let mut boxes = [([0f32; 3], [0f32; 3]); 8];
        for (c, b) in boxes.iter_mut().enumerate() {
            for a in 0..3 {
                let lo = centre[a] + (rng.unit() * 2.0 - 1.0) * scale;
                // Flat on some axes, as an axis-aligned triangle's box is.
                let hi = if rng.unit() < 0.2 {
                    lo
                } else {
                    lo + rng.unit() * scale
                };
                node.lo[a][c] = lo;
                node.hi[a][c] = hi;
                *b = {
                    let mut b = *b;
                    b.0[a] = lo;
                    b.1[a] = hi;
                    b
                };
            }
        }
        // Aim at a box's corner, an edge or a face (its planes' exact
        // coordinates), from a point that sometimes lies in a plane.
        let (lo, hi) = boxes[(rng.next() % 8) as usize];
        let pick = |a: usize, r: u64, u: f32| match r % 3 {
            0 => lo[a],
            1 => hi[a],
            _ => lo[a] + (hi[a] - lo[a]) * u,
        };
        let target = Vec3::new(
            pick(0, rng.next(), rng.unit()),
            pick(1, rng.next(), rng.unit()),
            pick(2, rng.next(), rng.unit()),
        );
        let mut o =
            centre + Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5) * 6.0 * scale;
        if rng.next().is_multiple_of(4) {
            o.x = lo[0];
        }
        let Some(d) = (target - o).try_normalize() else {
            continue;
        };
        let t_max = match rng.next() % 3 {
            0 => f32::INFINITY,
            1 => (target - o).length(),
            _ => (target - o).length() * rng.unit(),
        };
        let ray = Ray::new(o, d, t_max);
        let nr = NodeRay::new(&ray).unwrap();
        for test in [NodeTest::Baseline, NodeTest::Avx2] {
            let Some((t0, t1)) = nr.child_intervals(&node, t_max, test) else {
                continue;
            };
            for (c, (lo, hi)) in boxes.iter().enumerate() {
                if exact_slab_hit(o, d, t_max, *lo, *hi) {
                    exact_hits += 1;
                    // Inside the widening: an unwidened test could go either way.
                    grazing += (t0[c] * (1.0 + 5e-7) > t1[c]) as u64;
                    assert!(
                        t0[c] <= t1[c],
                        "case {case}, {test:?}: child {c} [{lo:?}, {hi:?}] missed by {ray:?}: \
                         t0 {} > t1 {}",
                        t0[c],
                        t1[c]
                    );
                }
            }
        }
    }
    // The cases reach the bound: many exact hits are within rounding of a
    // miss.
    assert!(
        exact_hits > 100_000 && grazing > 1_000,
        "{exact_hits} exact hits, {grazing} grazing"
    );
}

/// A ray with no direction (zero, either sign) or a non-finite one meets
/// nothing and is blocked by nothing, from inside a box of triangles
/// around a sphere, in both node tests: the traversal checks this up
/// front, since the shear the triangle test needs is made only when a
/// leaf first has a triangle to test.
#[test]
fn rays_without_a_usable_direction_meet_nothing() {
    use limn::accel::NodeTest;
    let mut d = empty_scene(
        settings(8, 8, 1),
        camera([0.0, 0.0, 0.5], [0.0, 0.0, 0.0], 45.0),
    );
    let m = add_material(&mut d, diffuse(0.5));
    d.shapes.push(sphere([0.0, 0.0, 0.0], 0.25, m, None));
    // The six faces of the cube [-1, 1]³, as rectangles (two triangles each).
    let faces = [
        glam::DMat4::from_translation(DVec3::new(0.0, 0.0, 1.0)),
        glam::DMat4::from_translation(DVec3::new(0.0, 0.0, -1.0)),
        glam::DMat4::from_translation(DVec3::new(1.0, 0.0, 0.0))
            * glam::DMat4::from_rotation_y(std::f64::consts::FRAC_PI_2),
        glam::DMat4::from_translation(DVec3::new(-1.0, 0.0, 0.0))
            * glam::DMat4::from_rotation_y(std::f64::consts::FRAC_PI_2),
        glam::DMat4::from_translation(DVec3::new(0.0, 1.0, 0.0))
            * glam::DMat4::from_rotation_x(std::f64::consts::FRAC_PI_2),
        glam::DMat4::from_translation(DVec3::new(0.0, -1.0, 0.0))
            * glam::DMat4::from_rotation_x(std::f64::consts::FRAC_PI_2),
    ];
    for f in faces {
        d.shapes.push(rectangle(f, m, None));
    }
    let mut scene = build(&d);
    let inside = scene.frame.to_render(DVec3::new(0.5, 0.5, 0.5)).as_vec3();
    // A usable direction from the same point hits a face or the sphere.
    let sane = Ray::new(inside, Vec3::new(0.3, -0.2, 0.9).normalize(), f32::INFINITY);
    let bad = [
        Vec3::ZERO,
        Vec3::new(-0.0, 0.0, -0.0),
        Vec3::new(f32::NAN, 0.0, 1.0),
        Vec3::new(0.0, f32::INFINITY, 0.0),
        Vec3::new(1.0, 0.0, f32::NEG_INFINITY),
    ];
    for test in [NodeTest::Baseline, NodeTest::Avx2] {
        if !scene.bvh.set_node_test(test) {
            continue;
        }
        assert!(scene.bvh.intersect(&sane).is_some(), "{test:?}");
        assert!(scene.bvh.occluded(&sane), "{test:?}");
        for dir in bad {
            let ray = Ray::new(inside, dir, f32::INFINITY);
            assert!(scene.bvh.intersect(&ray).is_none(), "{test:?} {dir:?}");
            assert!(!scene.bvh.occluded(&ray), "{test:?} {dir:?}");
        }
    }
}
