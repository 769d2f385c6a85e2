//! The AVX2 node test computes what the baseline (SSE2) test computes, bit
//! for bit: the same slab intervals and hit masks for random nodes and
//! rays; the AVX2 leaf test (eight triangles of a block at once) accepts
//! the lanes the scalar watertight test accepts, with the same t and
//! barycentrics; the same hits through whole traversals, the same render.
//! On a CPU without AVX2 there is nothing to compare and the tests say so.

mod common;
use common::*;
use glam::{DMat4, DVec3, Vec3};
use limn::accel::{Bvh, NodeRay, NodeTest, Scratch, WideNode};
use limn::geometry::primitive::Primitive;
use limn::geometry::sphere::Sphere;
use limn::geometry::Ray;
use limn::tuning::BvhPreset;

/// SplitMix64: a fixed, seedable stream for the random cases.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }
    fn bytes(&mut self) -> [u8; 8] {
        self.next().to_le_bytes()
    }
    /// A direction component: ordinary, tiny, zero of either sign.
    fn component(&mut self) -> f32 {
        match self.next() % 8 {
            0 => 0.0,
            1 => -0.0,
            2 => self.range(-1.0, 1.0) * 1e-32,
            3 => self.range(-1.0, 1.0) * 1e-7,
            _ => self.range(-1.0, 1.0),
        }
    }
    fn ray(&mut self, scale: f32) -> Ray {
        let o = Vec3::new(
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
        );
        let d = Vec3::new(self.component(), self.component(), self.component());
        let t_max = match self.next() % 3 {
            0 => f32::INFINITY,
            1 => self.range(0.0, 4.0 * scale),
            _ => f32::MAX,
        };
        Ray::new(o * scale, d, t_max)
    }
}

fn avx2_or_skip() -> bool {
    if NodeTest::Avx2.available() {
        true
    } else {
        eprintln!("no AVX2 on this CPU: only the baseline node test exists here");
        false
    }
}

/// A random node about 2^k across near the origin: boxes anywhere in it,
/// some flat (lo = hi) or inside out on an axis, some slots empty.
fn random_node(rng: &mut Rng, k: i32) -> WideNode {
    let scale = 2f32.powi(k);
    let mut node = WideNode {
        meta: rng.bytes(),
        imask: rng.next() as u8,
        ..WideNode::EMPTY
    };
    for c in 0..8 {
        if rng.next().is_multiple_of(8) {
            continue; // an empty slot: lo = +∞, hi = −∞
        }
        for axis in 0..3 {
            let lo = rng.range(-2.0, 1.0) * scale;
            let hi = match rng.next() % 6 {
                0 => lo,                               // flat
                1 => lo - rng.range(0.0, 1.0) * scale, // inside out
                _ => lo + rng.range(0.0, 3.0) * scale,
            };
            node.lo[axis][c] = lo;
            node.hi[axis][c] = hi;
        }
    }
    node
}

/// Eight triangles around random rays, of every kind the scalar test must
/// get right: ordinary, hit through an edge or a corner (the ray aims at a
/// corner or an edge's midpoint), degenerate (repeated or collinear
/// corners), tiny and huge, behind the origin, with the origin in their
/// plane (t near 0, where the error bound decides), and lanes of NaN.
#[cfg(target_arch = "x86_64")]
fn random_block(rng: &mut Rng, ray: &Ray) -> limn::accel::leaf::TriangleBlock {
    let mut block = limn::accel::leaf::TriangleBlock {
        v: [[[f32::NAN; 8]; 3]; 3],
    };
    for lane in 0..8usize {
        let scale = 2f32.powi((rng.next() % 40) as i32 - 20);
        let t = match rng.next() % 4 {
            0 => rng.range(-1.0, 1.0) * scale * 1e-5,
            1 => -rng.range(0.0, 2.0) * scale,
            _ => rng.range(0.0, 4.0) * scale,
        };
        let d = ray.direction;
        let target = ray.origin + d * t;
        let mut r = |s: f32| {
            target
                + Vec3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                ) * s
        };
        let mut p = [r(scale), r(scale), r(scale)];
        match rng.next() % 8 {
            0 => p[0] = target,                      // through a corner
            1 => p[1] = 2.0 * target - p[0],         // through an edge's midpoint
            2 => p[2] = p[1],                        // degenerate: repeated corner
            3 => p[2] = p[0] + (p[1] - p[0]) * 0.5,  // degenerate: collinear
            4 if lane.is_multiple_of(3) => continue, // an empty (NaN) lane
            _ => {}
        }
        for (c, v) in p.iter().enumerate() {
            for axis in 0..3 {
                block.v[c][axis][lane] = v[axis];
            }
        }
    }
    block
}

#[test]
fn the_avx2_leaf_test_accepts_what_the_scalar_test_accepts_bit_for_bit() {
    #[cfg(target_arch = "x86_64")]
    {
        use limn::accel::leaf::{intersect_block_avx2, BlockHits};
        use limn::geometry::triangle::{intersect_triangle_sheared, ShearedRay};
        if !avx2_or_skip() {
            return;
        }
        let mut rng = Rng(5);
        let (mut accepted, mut rechecked, mut lanes_tested) = (0, 0, 0);
        for _ in 0..60_000 {
            let scale = 2f32.powi((rng.next() % 30) as i32 - 15);
            let mut ray = rng.ray(scale);
            if rng.next().is_multiple_of(4) {
                // Far from the origin: rounding of p − o dominates.
                ray.origin += Vec3::splat(1e5);
            }
            let Some(sr) = ShearedRay::new(&ray) else {
                continue;
            };
            let block = random_block(&mut rng, &ray);
            let lanes = (rng.next() as u32 & 0xff) | 1;
            let mut out = BlockHits::default();
            // SAFETY: AVX2 was detected above.
            let got = unsafe { intersect_block_avx2(&block, &sr, ray.t_max, lanes, &mut out) };
            // A smaller t_max, as after an earlier hit in the same node.
            let t_max2 = ray.t_max * rng.unit();
            for lane in 0..8 {
                let [p0, p1, p2] = block.triangle(lane);
                lanes_tested += 1;
                let want = intersect_triangle_sheared(&sr, ray.t_max, p0, p1, p2);
                let bit = got >> lane & 1 == 1;
                if lanes >> lane & 1 == 0 {
                    assert!(!bit, "lane {lane} accepted outside the lanes asked for");
                    continue;
                }
                assert_eq!(
                    bit,
                    want.is_some(),
                    "lane {lane}: {:?} {:?}",
                    ray,
                    block.triangle(lane)
                );
                // Alone in its block, the lane decides the block's early
                // return by itself.
                let mut alone = BlockHits::default();
                // SAFETY: AVX2 was detected above.
                let one =
                    unsafe { intersect_block_avx2(&block, &sr, ray.t_max, 1 << lane, &mut alone) };
                assert_eq!(
                    one == 1 << lane,
                    want.is_some(),
                    "lane {lane} alone: {:?} {:?}",
                    ray,
                    block.triangle(lane)
                );
                let Some(want) = want else { continue };
                accepted += 1;
                let h = out.lane(lane);
                assert_eq!(h.t.to_bits(), want.t.to_bits(), "t, lane {lane}");
                assert_eq!(
                    h.b.map(f32::to_bits),
                    want.b.map(f32::to_bits),
                    "b, lane {lane}"
                );
                // The re-check against the smaller t_max is the scalar test
                // run with it.
                let want2 = intersect_triangle_sheared(&sr, t_max2, p0, p1, p2);
                assert_eq!(
                    h.within(t_max2),
                    want2.is_some(),
                    "t_max {t_max2}, lane {lane}"
                );
                rechecked += want2.is_some() as usize;
            }
        }
        // The cases must exercise both answers often.
        assert!(
            accepted > 20_000 && rechecked > 5_000,
            "{accepted} accepted, {rechecked} within a smaller t_max, of {lanes_tested}"
        );
    }
}

/// Triangles with an edge through the ray (within rounding), the size of
/// their distance from the origin: there the f32 estimate of that edge's
/// function is 0 for a few percent of the rays where the exact value is
/// not, and the block test's early f32 rejection must still give the
/// scalar test's answer. Each triangle is alone in its block, so it decides
/// the early return.
#[test]
fn the_avx2_leaf_test_agrees_on_triangles_whose_edge_the_ray_grazes() {
    #[cfg(target_arch = "x86_64")]
    {
        use limn::accel::leaf::{intersect_block_avx2, BlockHits, TriangleBlock};
        use limn::geometry::triangle::{intersect_triangle_sheared, ShearedRay};
        if !avx2_or_skip() {
            return;
        }
        let mut rng = Rng(9);
        let (mut flips, mut accepted) = (0, 0);
        for _ in 0..200_000 {
            let scale = 2f32.powi((rng.next() % 30) as i32 - 15);
            let o = Vec3::new(rng.unit(), rng.unit(), rng.unit()) * scale;
            let d = (Vec3::new(rng.unit(), rng.unit(), rng.unit()) - 0.5).normalize();
            let target = o + d * rng.range(0.1, 4.0) * scale;
            let off = |rng: &mut Rng| (Vec3::new(rng.unit(), rng.unit(), rng.unit()) - 0.5) * scale;
            let p0 = target + off(&mut rng);
            let p1 = 2.0 * target - p0;
            let p2 = target + off(&mut rng);
            let ray = Ray::new(o, d, f32::INFINITY);
            let sr = ShearedRay::new(&ray).unwrap();
            // The edge p0–p1's function, estimated in f32 and exactly.
            let [kx, ky, kz] = sr.axes();
            let (so, sh) = (sr.origin().to_array(), sr.shear());
            let xy = |p: Vec3| {
                let p = p.to_array();
                let z = p[kz] - so[kz];
                ((p[kx] - so[kx]) + sh.x * z, (p[ky] - so[ky]) + sh.y * z)
            };
            let (a, b) = (xy(p0), xy(p1));
            let estimate = a.0 * b.1 - a.1 * b.0;
            let exact = a.0 as f64 * b.1 as f64 - a.1 as f64 * b.0 as f64;
            flips += (estimate == 0.0 && exact != 0.0) as u32;
            let mut block = TriangleBlock {
                v: [[[f32::NAN; 8]; 3]; 3],
            };
            let lane = (rng.next() % 8) as usize;
            for (c, p) in [p0, p1, p2].iter().enumerate() {
                for axis in 0..3 {
                    block.v[c][axis][lane] = p[axis];
                }
            }
            let want = intersect_triangle_sheared(&sr, ray.t_max, p0, p1, p2);
            let mut out = BlockHits::default();
            // SAFETY: AVX2 was detected above.
            let got = unsafe { intersect_block_avx2(&block, &sr, ray.t_max, 1 << lane, &mut out) };
            assert_eq!(
                got == 1 << lane,
                want.is_some(),
                "{ray:?} {:?}",
                [p0, p1, p2]
            );
            accepted += want.is_some() as u32;
        }
        assert!(
            flips > 1_000 && accepted > 50_000,
            "{flips} f32 estimates of 0, {accepted} accepted"
        );
    }
}

fn bits(v: [f32; 8]) -> [u32; 8] {
    v.map(f32::to_bits)
}

#[test]
fn avx2_intervals_and_hit_masks_equal_the_baseline_bit_for_bit() {
    if !avx2_or_skip() {
        return;
    }
    let mut rng = Rng(7);
    let (mut hits, mut misses) = (0u64, 0u64);
    for case in 0..200_000 {
        let k = (case % 50) - 30;
        let node = random_node(&mut rng, k);
        let ray = rng.ray(2f32.powi(k));
        let Some(nr) = NodeRay::new(&ray) else {
            continue;
        };
        let base = nr
            .child_intervals(&node, ray.t_max, NodeTest::Baseline)
            .unwrap();
        let avx = nr
            .child_intervals(&node, ray.t_max, NodeTest::Avx2)
            .unwrap();
        assert_eq!(
            (bits(base.0), bits(base.1)),
            (bits(avx.0), bits(avx.1)),
            "case {case}: {node:?} {ray:?}"
        );
        let oct_inv4 = (rng.next() % 8) as u32 * 0x0101_0101;
        let m_base = nr.intersect_node(&node, ray.t_max, oct_inv4);
        // SAFETY: avx2_or_skip() checked that the CPU has AVX2.
        let m_avx = unsafe { nr.intersect_node_avx2(&node, ray.t_max, oct_inv4) };
        assert_eq!(m_base, m_avx, "case {case}: {node:?} {ray:?}");
        let n = (0..8).filter(|&c| base.0[c] <= base.1[c]).count() as u64;
        hits += n;
        misses += 8 - n;
    }
    // Both outcomes occur often enough for the mask comparison to mean
    // something (the intervals are compared on every lane).
    assert!(
        hits > 10_000 && misses > 10_000,
        "{hits} hits, {misses} misses"
    );
}

/// Triangles and spheres at mixed scales, some touching, some far apart.
fn random_primitives(rng: &mut Rng, n: usize) -> Vec<Primitive> {
    (0..n)
        .map(|i| {
            let c = Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            let size = 2f32.powi(-((rng.next() % 16) as i32) - 2);
            if i % 10 == 0 {
                Primitive::Sphere {
                    sphere: Sphere::new(c, size),
                    shape: 0,
                }
            } else {
                let v = |rng: &mut Rng| {
                    c + Vec3::new(
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                    ) * size
                };
                Primitive::Triangle {
                    p: [v(rng), v(rng), v(rng)],
                    mesh: 0,
                    face: i as u32,
                }
            }
        })
        .collect()
}

/// The closest hit (primitive, bits of t and the barycentrics) and the
/// any-hit answer for one ray.
type Traced = (Option<(u32, [u32; 4])>, bool);

#[test]
fn whole_traversals_find_the_same_hits_with_either_node_test() {
    if !avx2_or_skip() {
        return;
    }
    let mut rng = Rng(11);
    let mut bvh = Bvh::build(random_primitives(&mut rng, 20_000));
    let rays: Vec<Ray> = (0..100_000).map(|_| rng.ray(1.5)).collect();
    let run = |bvh: &Bvh| -> Vec<Traced> {
        rays.iter()
            .map(|r| {
                let h = bvh.intersect(r).map(|h| {
                    let b = h.local.b.map(f32::to_bits);
                    (h.primitive, [h.local.t.to_bits(), b[0], b[1], b[2]])
                });
                (h, bvh.occluded(r))
            })
            .collect()
    };
    // The same rays in one batch, the traversal memory shared by all of
    // them (as a wavefront traces its rays).
    let batched = |bvh: &Bvh| -> Vec<Traced> {
        let mut hits = Vec::new();
        bvh.intersect_each(rays.iter(), &mut hits);
        let mut scratch = Scratch::default();
        hits.iter()
            .zip(&rays)
            .map(|(h, r)| {
                let h = h.map(|h| {
                    let b = h.local.b.map(f32::to_bits);
                    (h.primitive, [h.local.t.to_bits(), b[0], b[1], b[2]])
                });
                (h, bvh.occluded_except_in(r, u32::MAX, &mut scratch))
            })
            .collect()
    };
    assert!(bvh.set_node_test(NodeTest::Baseline));
    let base = run(&bvh);
    assert!(
        base == batched(&bvh),
        "baseline: a batch differs from one ray at a time"
    );
    assert!(bvh.set_node_test(NodeTest::Avx2));
    let avx = run(&bvh);
    assert!(
        avx == batched(&bvh),
        "AVX2: a batch differs from one ray at a time"
    );
    let hit = base.iter().filter(|(h, _)| h.is_some()).count();
    assert!(hit > 10_000 && hit < 90_000, "{hit} of 100000 rays hit");
    for (i, (b, a)) in base.iter().zip(&avx).enumerate() {
        assert_eq!(b, a, "ray {i}: {:?}", rays[i]);
        assert_eq!(b.0.is_some(), b.1, "ray {i}: closest and any hit disagree");
    }
}

#[test]
fn every_build_preset_makes_a_tree_that_finds_every_hit() {
    // A scene's tree is built with `medium_build` or, where its build
    // would cost more than the render (`limn::accel::bvh::preset_for`),
    // `very_fast_build`: another tree, the same hits.
    let mut rng = Rng(29);
    let prims = random_primitives(&mut rng, 20_000);
    let rays: Vec<Ray> = (0..50_000).map(|_| rng.ray(1.5)).collect();
    // The primitive itself (every tree orders them differently), the bits
    // of t and the barycentrics, and the any-hit answer.
    type Found = (Option<(Primitive, [u32; 4])>, bool);
    let trace = |preset: BvhPreset| -> Vec<Found> {
        let bvh = Bvh::build_with(prims.clone(), preset);
        assert_eq!(bvh.preset, preset);
        rays.iter()
            .map(|r| {
                let h = bvh.intersect(r).map(|h| {
                    let b = h.local.b.map(f32::to_bits);
                    (
                        bvh.primitives[h.primitive as usize],
                        [h.local.t.to_bits(), b[0], b[1], b[2]],
                    )
                });
                (h, bvh.occluded(r))
            })
            .collect()
    };
    let medium = trace(BvhPreset::Medium);
    let hit = medium.iter().filter(|(h, _)| h.is_some()).count();
    assert!(hit > 5_000 && hit < 45_000, "{hit} of 50000 rays hit");
    for preset in [BvhPreset::VeryFast, BvhPreset::Fast, BvhPreset::Slow] {
        let other = trace(preset);
        for (i, (m, o)) in medium.iter().zip(&other).enumerate() {
            assert_eq!(m, o, "{preset:?}, ray {i}: {:?}", rays[i]);
        }
    }
}

#[test]
fn a_render_does_not_change_with_the_node_test() {
    if !avx2_or_skip() {
        return;
    }
    // A closed mesh (an octahedron, whose edges the rays meet head on), a
    // sphere and a floor, with glass so paths pass through the mesh.
    let mut d = empty_scene(
        settings(48, 32, 8),
        camera([0.3, 1.2, 3.5], [0.0, 0.5, 0.0], 45.0),
    );
    let white = add_material(&mut d, diffuse(0.7));
    let glass = add_material(
        &mut d,
        limn::scene::description::MaterialDesc::Dielectric {
            ior: 1.5,
            ext_ior: 1.0,
        },
    );
    d.shapes.push(rectangle(
        DMat4::from_scale(DVec3::splat(3.0)) * DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2),
        white,
        None,
    ));
    let o = |x: f64, y: f64, z: f64| DVec3::new(x, y + 0.6, z) * 0.6;
    let positions = vec![
        o(1.0, 0.0, 0.0),
        o(-1.0, 0.0, 0.0),
        o(0.0, 1.0, 0.0),
        o(0.0, -1.0, 0.0),
        o(0.0, 0.0, 1.0),
        o(0.0, 0.0, -1.0),
    ];
    let faces = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    d.shapes.push(inline_mesh(positions, faces, None, glass));
    d.shapes.push(sphere([0.9, 0.3, -0.4], 0.3, white, None));
    d.shapes
        .push(sphere([0.0, 2.5, 1.0], 0.3, white, Some(10.0)));
    d.environment = Some(DVec3::splat(0.1));
    let mut scene = build(&d);
    assert!(scene.bvh.set_node_test(NodeTest::Baseline));
    let base = film_bits(&render(&scene));
    assert!(scene.bvh.set_node_test(NodeTest::Avx2));
    let avx = film_bits(&render(&scene));
    assert!(base.iter().any(|&b| b != 0));
    assert!(base == avx, "the image changed with the node test");
}

#[test]
fn the_baseline_is_always_available_and_avx2_only_where_detected() {
    assert!(NodeTest::Baseline.available());
    let mut bvh = Bvh::build(random_primitives(&mut Rng(3), 10));
    assert!(bvh.set_node_test(NodeTest::Baseline));
    assert_eq!(bvh.node_test(), NodeTest::Baseline);
    let avx2 = NodeTest::Avx2.available();
    assert_eq!(bvh.set_node_test(NodeTest::Avx2), avx2);
    let expect = if avx2 {
        NodeTest::Avx2
    } else {
        NodeTest::Baseline
    };
    assert_eq!(bvh.node_test(), expect);
}

/// A lane the f32 edge functions put outside stays outside, also where the
/// f64 pass (taken because another edge is 0) would round a subnormal edge
/// to 0 and lose its sign: here the f32 edges are (0, 2^-149·0.2, −0.2),
/// the f64 ones (0, 0, −0.2). The exact signs say the ray misses; both
/// tests must say so (the scalar test hit at t = 1 when it looked only at
/// the f64 values, and the block test would accept the lane if the f64
/// values replaced its f32 rejection).
#[test]
fn a_lane_rejected_by_its_f32_signs_stays_rejected() {
    use limn::accel::leaf::{intersect_block_avx2, BlockHits, TriangleBlock};
    use limn::geometry::triangle::{intersect_triangle_sheared, ShearedRay};
    let s = f32::from_bits(1);
    let tri = [
        Vec3::new(1.4, 1.6, 1.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(s, s, 1.0),
    ];
    let ray = Ray::new(Vec3::ZERO, Vec3::Z, f32::INFINITY);
    let sr = ShearedRay::new(&ray).unwrap();
    assert_eq!(
        intersect_triangle_sheared(&sr, ray.t_max, tri[0], tri[1], tri[2]),
        None
    );
    if !avx2_or_skip() {
        return;
    }
    // Lane 0 is the triangle; lane 1 a triangle the ray meets at a
    // corner (two edge functions 0), so that the block takes its f64 pass.
    let inside = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, -1.0, 1.0),
        Vec3::new(1.0, 1.0, 1.0),
    ];
    let mut block = TriangleBlock {
        v: [[[f32::NAN; 8]; 3]; 3],
    };
    for (lane, t) in [tri, inside].iter().enumerate() {
        for (c, p) in t.iter().enumerate() {
            for a in 0..3 {
                block.v[c][a][lane] = p[a];
            }
        }
    }
    let mut out = BlockHits::default();
    // SAFETY: avx2_or_skip() returned true: this CPU has AVX2.
    let mask = unsafe { intersect_block_avx2(&block, &sr, ray.t_max, 0b11, &mut out) };
    let want_inside = intersect_triangle_sheared(&sr, ray.t_max, inside[0], inside[1], inside[2]);
    assert_eq!(mask & 1, 0, "the first lane must miss");
    assert!(want_inside.is_some(), "the corner is hit");
    assert_eq!(mask >> 1 & 1, 1);
}

#[test]
fn the_tree_finds_the_closest_hit_for_directions_of_any_length() {
    // The rays' directions are not unit vectors: a third of their
    // components are below 1e-31, some rays have all three so, and a
    // direction of 1e-32 reaches its hits at t ~ 1e32. Every closest hit
    // is the one a test of every primitive finds.
    use limn::geometry::triangle::LazySheared;
    let mut rng = Rng(29);
    let prims = random_primitives(&mut rng, 2_000);
    let bvh = Bvh::build(prims.clone());
    let (mut tiny, mut hit) = (0, 0);
    for i in 0..20_000 {
        let r = rng.ray(1.5);
        let Some(mut sheared) = LazySheared::new(&r) else {
            continue;
        };
        let nearest = prims
            .iter()
            .filter_map(|p| p.intersect(&r, &mut sheared))
            .map(|h| h.t)
            .min_by(f32::total_cmp);
        let found = bvh.intersect(&r).map(|h| h.local.t);
        assert_eq!(
            found.map(f32::to_bits),
            nearest.map(f32::to_bits),
            "ray {i}: {r:?}"
        );
        assert_eq!(bvh.occluded(&r), nearest.is_some(), "ray {i}: {r:?}");
        hit += nearest.is_some() as u32;
        tiny += (nearest.is_some() && r.direction.abs().max_element() < 1e-30) as u32;
    }
    assert!(hit > 2_000, "{hit} of 20000 rays hit");
    assert!(tiny > 50, "{tiny} rays of directions below 1e-30 hit");
}
