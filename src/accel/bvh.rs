//! obvhs's compressed wide BVH (CWBVH) over our primitives, which are
//! reordered once into the BVH's leaf order so that the id a traversal
//! reports indexes them directly.
//!
//! obvhs builds the tree; the traversal visits nodes in the order of
//! obvhs's `traverse!` loop, with our own node test
//! ([`NodeRay::intersect_node`]; all eight children at once with AVX2 where
//! the CPU has it, [`NodeTest`], bit for bit the same as the SSE2 baseline)
//! and, with AVX2, a node's leaf triangles eight at a time
//! ([`crate::accel::leaf`], the same hits as one at a time). obvhs's own test
//! clamps a box's near distance to an absolute 1e-4 (boxes wholly within
//! 1e-4 of a ray's origin are never entered), replaces direction
//! components below `f32::EPSILON` by `EPSILON` when it inverts them (a ray
//! nearly parallel to a slab leaves it too early), culls every box for a
//! direction component of −0.0 (it orders the planes by `d < 0` but inverts
//! −0 to a negative number), and computes each plane's distance as
//! `q·(e·inv) + (p − o)·inv`, whose rounding is relative to the node's
//! corner `p`, not to the plane: rays through the edges of axis-aligned
//! meshes slip past their boxes. Ours has no absolute epsilon, keeps the
//! true inverse (clamped only where it would overflow), treats −0 as +0,
//! computes `p − o` exactly as a two-float sum so that each plane's
//! distance is correct to a few roundings of itself, and widens the far
//! distance by that bound (pbrt-v4's rule). After the build, every
//! quantized child box is checked in f64 and widened where obvhs's
//! quantization left it a rounding short of its contents. So no box that
//! the exact ray segment meets is culled. docs/robustness.md has the
//! measurements (`examples/bvh_near.rs`).

#[cfg(target_arch = "x86_64")]
use crate::accel::leaf::intersect_block_avx2;
use crate::accel::leaf::{BlockHits, LaneHit, LeafBlocks};
use crate::geometry::primitive::{Primitive, PrimitiveHit};
use crate::geometry::ray::gamma;
use crate::geometry::triangle::ShearedRay;
use crate::geometry::Ray;
use glam::{UVec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::cwbvh::node::{extract_byte64, CwBvhNode};
use obvhs::cwbvh::CwBvh;
use obvhs::BvhBuildParams;
use std::time::Duration;

pub struct Bvh {
    /// The tree as obvhs built it (read by the measurements in `examples/`).
    pub cwbvh: CwBvh,
    /// In BVH order.
    pub primitives: Vec<Primitive>,
    /// Only ever a test this CPU can run (the AVX2 traversal relies on it).
    node_test: NodeTest,
    /// The leaf triangles in blocks of eight, for the AVX2 traversal
    /// (empty without AVX2 or with `LIMN_NODE_TEST=baseline`).
    leaves: LeafBlocks,
    /// Wall time of `Bvh::build`: the tree, the reordering, the f64 checks,
    /// the leaf blocks.
    pub build_seconds: f64,
    pub build_phases: BuildPhases,
}

/// The closest hit: the primitive's index in `Bvh::primitives` and its
/// local coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub primitive: u32,
    pub local: PrimitiveHit,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BvhStats {
    pub nodes: usize,
    /// Levels of nodes from the root to the deepest (1 for a lone root).
    pub depth: usize,
    pub primitives: usize,
    pub bytes: usize,
    /// Of which the leaf blocks (AVX2 only).
    pub leaf_block_bytes: usize,
    pub build_seconds: f64,
    pub build_phases: BuildPhases,
}

/// Where `Bvh::build`'s time goes, in seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BuildPhases {
    /// obvhs: the primitives' boxes, PLOC and the CWBVH conversion (or
    /// the median-split fallback).
    pub tree: f64,
    /// The primitives copied into BVH order.
    pub reorder: f64,
    /// Every quantized child box checked in f64 and widened where short.
    pub conservative: f64,
    /// The leaf triangles copied into blocks of eight.
    pub leaf_blocks: f64,
}

/// Inverse direction components are clamped to this magnitude (reached only
/// for components below 1e-30, where the clamp moves the ray by less than
/// 1e-30 per unit of distance). It keeps every product in the node test
/// finite for coordinates up to ~1e7, so no NaN can arise from 0 × ∞.
const INV_MAX: f32 = 1e30;

/// Which node test the traversal runs. Both compute the same operations in
/// the same order on each child, so they give the same bits
/// (`tests/node_test.rs`); only the width differs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeTest {
    /// SSE2, four children at a time (x86-64's baseline, so any x86-64 runs
    /// it); one child at a time on other architectures.
    Baseline,
    /// AVX2, all eight children at once, including the hit mask; a node's
    /// leaf triangles in blocks of eight.
    Avx2,
}

impl NodeTest {
    /// Whether this CPU can run it.
    pub fn available(self) -> bool {
        match self {
            NodeTest::Baseline => true,
            NodeTest::Avx2 => avx2_detected(),
        }
    }

    /// AVX2 where the CPU has it, unless the environment variable
    /// `LIMN_NODE_TEST` is `baseline` (for measurements and for checking
    /// that a render does not change with the node test).
    pub fn best() -> Self {
        static BEST: std::sync::OnceLock<NodeTest> = std::sync::OnceLock::new();
        *BEST.get_or_init(|| {
            let forced = std::env::var("LIMN_NODE_TEST").is_ok_and(|v| v == "baseline");
            if !forced && NodeTest::Avx2.available() {
                NodeTest::Avx2
            } else {
                NodeTest::Baseline
            }
        })
    }
}

fn avx2_detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        has!("avx2") && has!("popcnt") && has!("lzcnt") && has!("bmi1") && has!("bmi2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The ray as the node test needs it.
#[derive(Clone, Copy, Debug)]
pub struct NodeRay {
    origin: Vec3A,
    /// Canonical direction (−0 replaced by +0), for the child order.
    direction: Vec3A,
    inv: Vec3A,
    neg: [bool; 3],
}

/// The node-relative part of the ray: the node's extent and `p − o` as an
/// exact two-float sum.
#[derive(Clone, Copy)]
struct NodeFrame {
    ext: Vec3A,
    hi: Vec3A,
    lo: Vec3A,
}

impl NodeRay {
    pub fn new(ray: &Ray) -> Option<Self> {
        if !ray.origin.is_finite() || !ray.direction.is_finite() {
            return None;
        }
        // −0.0 + 0.0 = +0.0: the sign used to order the slab planes and the
        // sign of the inverse then agree.
        let d = Vec3A::from(ray.direction) + Vec3A::ZERO;
        let inv = Vec3A::ONE / d;
        let inv = Vec3A::select(
            inv.abs().cmple(Vec3A::splat(INV_MAX)),
            inv,
            Vec3A::splat(INV_MAX).copysign(d),
        );
        Some(NodeRay {
            origin: Vec3A::from(ray.origin),
            direction: d,
            inv,
            neg: [d.x < 0.0, d.y < 0.0, d.z < 0.0],
        })
    }

    #[inline(always)]
    fn frame(&self, node: &CwBvhNode) -> NodeFrame {
        // p − o exactly, as hi + lo (Knuth's TwoSum): a child plane's
        // distance from the origin along the axis is then
        // `(q·ext + hi) + lo`, with q·ext exact, computed to a relative
        // error of 2 roundings of itself, however far p is from o.
        let p = Vec3A::from(node.p);
        let mo = -self.origin;
        let hi = p + mo;
        let pp = hi - mo;
        let op = hi - pp;
        let lo = (p - pp) + (mo - op);
        NodeFrame {
            ext: node.compute_extent(),
            hi,
            lo,
        }
    }

    /// The children of `node` whose boxes the ray meets in [0, t_max], as
    /// obvhs's hit mask (`CwBvhNode::intersect_ray`'s contract), by the
    /// baseline test.
    #[inline(always)]
    pub fn intersect_node(&self, node: &CwBvhNode, t_max: f32, oct_inv4: u32) -> u32 {
        let masks = slab_masks(node, self.neg, self.frame(node), self.inv, t_max);
        let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
        let mut hit_mask = 0u32;
        let mut m = masks;
        while m != 0 {
            let child = m.trailing_zeros() as usize;
            m &= m - 1;
            hit_mask |= extract_byte64(child_bits8, child) << extract_byte64(bit_index8, child);
        }
        hit_mask
    }

    /// The same hit mask by the AVX2 test.
    ///
    /// # Safety
    ///
    /// The CPU must have AVX2 (`NodeTest::Avx2.available()`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub fn intersect_node_avx2(&self, node: &CwBvhNode, t_max: f32, oct_inv4: u32) -> u32 {
        use std::arch::x86_64::*;
        let (t0, t1) = avx2_intervals(node, self.neg, self.frame(node), self.inv, t_max);
        let hit = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, t1));
        let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
        let bits = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(child_bits8 as i64));
        let index = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(bit_index8 as i64));
        // Each lane's `child_bits << bit_index` (bit_index < 32), kept
        // where the child is hit, then OR-ed across the lanes.
        let v = _mm256_and_si256(_mm256_sllv_epi32(bits, index), hit);
        let x = _mm_or_si128(_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v));
        let x = _mm_or_si128(x, _mm_shuffle_epi32::<0b01_00_11_10>(x));
        let x = _mm_or_si128(x, _mm_shuffle_epi32::<0b10_11_00_01>(x));
        _mm_cvtsi128_si32(x) as u32
    }

    /// Each child's slab interval `(t0, t1)`, as `test` computes it before
    /// comparing (`t0 <= t1` is a hit); None if `test` is not available.
    /// For checking that the node tests agree bit for bit.
    pub fn child_intervals(
        &self,
        node: &CwBvhNode,
        t_max: f32,
        test: NodeTest,
    ) -> Option<([f32; 8], [f32; 8])> {
        if !test.available() {
            return None;
        }
        let f = self.frame(node);
        match test {
            NodeTest::Baseline => Some(baseline_intervals(node, self.neg, f, self.inv, t_max)),
            #[cfg(target_arch = "x86_64")]
            NodeTest::Avx2 => {
                // SAFETY: `test.available()` checked above that this CPU
                // has AVX2.
                Some(unsafe { avx2_interval_arrays(node, self.neg, f, self.inv, t_max) })
            }
            #[cfg(not(target_arch = "x86_64"))]
            NodeTest::Avx2 => None,
        }
    }

    /// `intersect_node` (AVX2 false) or `intersect_node_avx2` (true).
    #[inline(always)]
    fn hits<const AVX2: bool>(&self, node: &CwBvhNode, t_max: f32, oct_inv4: u32) -> u32 {
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: the traversals instantiated with AVX2 = true are only
            // called when `Bvh::node_test` is `Avx2`, which `Bvh::build` and
            // `Bvh::set_node_test` allow only where `avx2_detected()`.
            return unsafe { self.intersect_node_avx2(node, t_max, oct_inv4) };
        }
        self.intersect_node(node, t_max, oct_inv4)
    }
}

/// `t·(1 + FAR_SCALE)` bounds from above the exact distance of a slab
/// plane whose computed distance is t > 0 (four roundings: two sums, the
/// inverse and the product; pbrt-v4's rule for the far distance), and the
/// comparison with a near distance computed the same way.
const FAR_SCALE: f32 = 2.0 * gamma(5);

/// Children 4i..4i+4's slab intervals in SSE registers. Per child and
/// axis: `t = ((q·ext + hi) + lo)·inv`; `t0 = max(max(tx, ty), max(tz,
/// 0))`, `t1 = min(min(min(tx, ty), tz)·s, t_max·s)` with s = 1 +
/// FAR_SCALE. The AVX2 test repeats exactly these operations.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn sse_intervals(
    node: &CwBvhNode,
    i: usize,
    neg: [bool; 3],
    f: NodeFrame,
    inv: Vec3A,
    t_max: f32,
) -> (std::arch::x86_64::__m128, std::arch::x86_64::__m128) {
    use std::arch::x86_64::*;
    #[inline(always)]
    fn q4(v: &[u8; 8], i: usize) -> __m128 {
        let q = &v[4 * i..4 * i + 4];
        // SAFETY: SSE is part of the x86-64 baseline; no memory is touched.
        unsafe { _mm_set_ps(q[3] as f32, q[2] as f32, q[1] as f32, q[0] as f32) }
    }
    // SAFETY: SSE is part of the x86-64 baseline, and these intrinsics only
    // compute on registers.
    unsafe {
        let s = |x: f32| _mm_set1_ps(x);
        let (ex, ey, ez) = (s(f.ext.x), s(f.ext.y), s(f.ext.z));
        let (hx, hy, hz) = (s(f.hi.x), s(f.hi.y), s(f.hi.z));
        let (lx, ly, lz) = (s(f.lo.x), s(f.lo.y), s(f.lo.z));
        let (ix, iy, iz) = (s(inv.x), s(inv.y), s(inv.z));
        let t = |q: __m128, e: __m128, h: __m128, l: __m128, i: __m128| {
            _mm_mul_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(q, e), h), l), i)
        };
        let scale = s(1.0 + FAR_SCALE);
        let tm = s(t_max);
        let zero = _mm_setzero_ps();
        let (a, b) = (q4(&node.child_min_x, i), q4(&node.child_max_x, i));
        let (n, f) = if neg[0] { (b, a) } else { (a, b) };
        let (nx, fx) = (t(n, ex, hx, lx, ix), t(f, ex, hx, lx, ix));
        let (a, b) = (q4(&node.child_min_y, i), q4(&node.child_max_y, i));
        let (n, f) = if neg[1] { (b, a) } else { (a, b) };
        let (ny, fy) = (t(n, ey, hy, ly, iy), t(f, ey, hy, ly, iy));
        let (a, b) = (q4(&node.child_min_z, i), q4(&node.child_max_z, i));
        let (n, f) = if neg[2] { (b, a) } else { (a, b) };
        let (nz, fz) = (t(n, ez, hz, lz, iz), t(f, ez, hz, lz, iz));
        let t0 = _mm_max_ps(_mm_max_ps(nx, ny), _mm_max_ps(nz, zero));
        let t1 = _mm_mul_ps(_mm_min_ps(_mm_min_ps(fx, fy), fz), scale);
        let t1 = _mm_min_ps(t1, _mm_mul_ps(tm, scale));
        (t0, t1)
    }
}

/// Bit c set when child c's slab interval meets [0, t_max].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn slab_masks(node: &CwBvhNode, neg: [bool; 3], f: NodeFrame, inv: Vec3A, t_max: f32) -> u32 {
    use std::arch::x86_64::*;
    let mut masks = 0u32;
    for i in 0..2 {
        let (t0, t1) = sse_intervals(node, i, neg, f, inv, t_max);
        // SAFETY: SSE is part of the x86-64 baseline; registers only.
        masks |= unsafe { _mm_movemask_ps(_mm_cmple_ps(t0, t1)) as u32 } << (4 * i);
    }
    masks
}

#[cfg(target_arch = "x86_64")]
fn baseline_intervals(
    node: &CwBvhNode,
    neg: [bool; 3],
    f: NodeFrame,
    inv: Vec3A,
    t_max: f32,
) -> ([f32; 8], [f32; 8]) {
    use std::arch::x86_64::*;
    let (mut t0, mut t1) = ([0.0f32; 8], [0.0f32; 8]);
    for i in 0..2 {
        let (a, b) = sse_intervals(node, i, neg, f, inv, t_max);
        // SAFETY: each destination is 4 writable f32s (a subslice of
        // length 4 of an [f32; 8]); _mm_storeu_ps needs no alignment.
        unsafe {
            _mm_storeu_ps(t0[4 * i..4 * i + 4].as_mut_ptr(), a);
            _mm_storeu_ps(t1[4 * i..4 * i + 4].as_mut_ptr(), b);
        }
    }
    (t0, t1)
}

/// All eight children's slab intervals: `sse_intervals`'s operations, in
/// its order, eight lanes wide. No FMA: the `avx2` target feature does not
/// enable it, and Rust never contracts a multiply and an add.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn avx2_intervals(
    node: &CwBvhNode,
    neg: [bool; 3],
    f: NodeFrame,
    inv: Vec3A,
    t_max: f32,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    // Eight u8 planes to eight exact f32s, from a register (no memory
    // access).
    let q8 = |v: &[u8; 8]| {
        _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_cvtsi64_si128(
            u64::from_le_bytes(*v) as i64,
        )))
    };
    let s = _mm256_set1_ps;
    let t = |q: __m256, e: f32, h: f32, l: f32, i: f32| {
        _mm256_mul_ps(
            _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(q, s(e)), s(h)), s(l)),
            s(i),
        )
    };
    let pick = |neg: bool, lo: &[u8; 8], hi: &[u8; 8]| {
        let (a, b) = (q8(lo), q8(hi));
        if neg {
            (b, a)
        } else {
            (a, b)
        }
    };
    let (n, fa) = pick(neg[0], &node.child_min_x, &node.child_max_x);
    let (nx, fx) = (
        t(n, f.ext.x, f.hi.x, f.lo.x, inv.x),
        t(fa, f.ext.x, f.hi.x, f.lo.x, inv.x),
    );
    let (n, fa) = pick(neg[1], &node.child_min_y, &node.child_max_y);
    let (ny, fy) = (
        t(n, f.ext.y, f.hi.y, f.lo.y, inv.y),
        t(fa, f.ext.y, f.hi.y, f.lo.y, inv.y),
    );
    let (n, fa) = pick(neg[2], &node.child_min_z, &node.child_max_z);
    let (nz, fz) = (
        t(n, f.ext.z, f.hi.z, f.lo.z, inv.z),
        t(fa, f.ext.z, f.hi.z, f.lo.z, inv.z),
    );
    let scale = s(1.0 + FAR_SCALE);
    let t0 = _mm256_max_ps(
        _mm256_max_ps(nx, ny),
        _mm256_max_ps(nz, _mm256_setzero_ps()),
    );
    let t1 = _mm256_mul_ps(_mm256_min_ps(_mm256_min_ps(fx, fy), fz), scale);
    let t1 = _mm256_min_ps(t1, _mm256_mul_ps(s(t_max), scale));
    (t0, t1)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn avx2_interval_arrays(
    node: &CwBvhNode,
    neg: [bool; 3],
    f: NodeFrame,
    inv: Vec3A,
    t_max: f32,
) -> ([f32; 8], [f32; 8]) {
    use std::arch::x86_64::*;
    let (a, b) = avx2_intervals(node, neg, f, inv, t_max);
    let (mut t0, mut t1) = ([0.0f32; 8], [0.0f32; 8]);
    // SAFETY: each destination is an [f32; 8], 32 writable bytes;
    // _mm256_storeu_ps needs no alignment.
    unsafe {
        _mm256_storeu_ps(t0.as_mut_ptr(), a);
        _mm256_storeu_ps(t1.as_mut_ptr(), b);
    }
    (t0, t1)
}

/// The same test, one child at a time, where SSE is not available.
#[cfg(not(target_arch = "x86_64"))]
fn baseline_intervals(
    node: &CwBvhNode,
    neg: [bool; 3],
    f: NodeFrame,
    inv: Vec3A,
    t_max: f32,
) -> ([f32; 8], [f32; 8]) {
    let (mut t0, mut t1) = ([0.0f32; 8], [0.0f32; 8]);
    for c in 0..8 {
        let qlo = Vec3A::new(
            node.child_min_x[c] as f32,
            node.child_min_y[c] as f32,
            node.child_min_z[c] as f32,
        );
        let qhi = Vec3A::new(
            node.child_max_x[c] as f32,
            node.child_max_y[c] as f32,
            node.child_max_z[c] as f32,
        );
        let pick = |a: Vec3A, b: Vec3A| {
            Vec3A::new(
                if neg[0] { b.x } else { a.x },
                if neg[1] { b.y } else { a.y },
                if neg[2] { b.z } else { a.z },
            )
        };
        let t = |q: Vec3A| (((q * f.ext) + f.hi) + f.lo) * inv;
        t0[c] = t(pick(qlo, qhi)).max_element().max(0.0);
        t1[c] =
            (t(pick(qhi, qlo)).min_element() * (1.0 + FAR_SCALE)).min(t_max * (1.0 + FAR_SCALE));
    }
    (t0, t1)
}

#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn slab_masks(node: &CwBvhNode, neg: [bool; 3], f: NodeFrame, inv: Vec3A, t_max: f32) -> u32 {
    let (t0, t1) = baseline_intervals(node, neg, f, inv, t_max);
    (0..8)
        .filter(|&c| t0[c] <= t1[c])
        .fold(0, |m, c| m | 1 << c)
}

impl Bvh {
    pub fn build(primitives: Vec<Primitive>) -> Self {
        let start = std::time::Instant::now();
        if primitives.is_empty() {
            return Bvh {
                cwbvh: CwBvh::default(),
                primitives,
                node_test: NodeTest::best(),
                leaves: LeafBlocks::default(),
                build_seconds: 0.0,
                build_phases: BuildPhases::default(),
            };
        }
        let aabbs: Vec<Aabb> = primitives
            .iter()
            .map(|p| {
                let (lo, hi) = p.bounds();
                Aabb::new(Vec3A::from(lo), Vec3A::from(hi))
            })
            .collect();
        // obvhs's PLOC builder turns a crowd of (nearly) coincident boxes
        // (duplicated geometry) into a chain: depth ~n/7, quadratic build
        // time, and more depth than its 32-entry traversal stack holds (its
        // push then overwrites the top: subtrees are silently skipped). Such
        // scenes get a balanced median-split tree instead.
        let mut cwbvh = if crowded(&aabbs) {
            median_split_cwbvh(&aabbs)
        } else {
            build_cwbvh(
                &aabbs,
                BvhBuildParams::medium_build(),
                &mut Duration::default(),
            )
        };
        if cwbvh_depth(&cwbvh) >= MAX_DEPTH {
            cwbvh = median_split_cwbvh(&aabbs);
        }
        let mut phases = BuildPhases::default();
        let mut lap = start;
        let mut split = || {
            let now = std::time::Instant::now();
            let s = (now - lap).as_secs_f64();
            lap = now;
            s
        };
        phases.tree = split();
        let ordered: Vec<Primitive> = cwbvh
            .primitive_indices
            .iter()
            .map(|&i| primitives[i as usize])
            .collect();
        phases.reorder = split();
        let bounds: Vec<(Vec3, Vec3)> = ordered.iter().map(|p| p.bounds()).collect();
        make_conservative(&mut cwbvh, 0, &bounds);
        phases.conservative = split();
        // Only the AVX2 traversal reads the blocks (and without them it
        // tests one triangle at a time): `LIMN_NODE_TEST=baseline` saves
        // their memory.
        let leaves = if NodeTest::best() == NodeTest::Avx2 {
            LeafBlocks::build(&cwbvh, &ordered)
        } else {
            LeafBlocks::default()
        };
        phases.leaf_blocks = split();
        Bvh {
            cwbvh,
            primitives: ordered,
            node_test: NodeTest::best(),
            leaves,
            build_seconds: start.elapsed().as_secs_f64(),
            build_phases: phases,
        }
    }

    /// Nodes on the longest path from the root to a leaf.
    pub fn depth(&self) -> usize {
        if self.cwbvh.nodes.is_empty() {
            0
        } else {
            cwbvh_depth(&self.cwbvh)
        }
    }

    pub fn stats(&self) -> BvhStats {
        BvhStats {
            nodes: self.cwbvh.nodes.len(),
            depth: self.depth(),
            primitives: self.primitives.len(),
            bytes: self.cwbvh.nodes.len() * std::mem::size_of::<CwBvhNode>()
                + self.primitives.len() * std::mem::size_of::<Primitive>()
                + self.leaves.bytes(),
            leaf_block_bytes: self.leaves.bytes(),
            build_seconds: self.build_seconds,
            build_phases: self.build_phases,
        }
    }

    pub fn node_test(&self) -> NodeTest {
        self.node_test
    }

    /// Run `test` from now on; false (and no change) if this CPU cannot.
    pub fn set_node_test(&mut self, test: NodeTest) -> bool {
        if test.available() {
            self.node_test = test;
        }
        test.available()
    }

    /// The closest hit in (0, ray.t_max).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if self.cwbvh.nodes.is_empty() {
            return None;
        }
        match self.node_test {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `node_test` is Avx2 only where the CPU has AVX2
            // (`Bvh::build`, `Bvh::set_node_test`).
            NodeTest::Avx2 => unsafe { self.closest_avx2(ray) },
            _ => self.closest::<false>(ray),
        }
    }

    /// True if anything lies in (0, ray.t_max): stops at the first hit.
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.cwbvh.nodes.is_empty() {
            return false;
        }
        match self.node_test {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as in `intersect`.
            NodeTest::Avx2 => unsafe { self.any_hit_avx2(ray) },
            _ => self.any_hit::<false>(ray),
        }
    }

    /// The whole traversal loop compiled for AVX2, with the bit-counting
    /// instructions every AVX2 CPU also has (POPCNT, LZCNT, BMI1/2: the
    /// baseline target emulates `count_ones` with multiplies). Whatever
    /// LLVM inlines into it rounds as in the baseline build: none of these
    /// includes FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt,lzcnt,bmi1,bmi2")]
    fn closest_avx2(&self, ray: &Ray) -> Option<Hit> {
        self.closest::<true>(ray)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt,lzcnt,bmi1,bmi2")]
    fn any_hit_avx2(&self, ray: &Ray) -> bool {
        self.any_hit::<true>(ray)
    }

    /// obvhs's CWBVH traversal (Ylitie et al. 2017: children in the order
    /// of the ray's octant, a stack of node groups), in the order of its
    /// `traverse!` loop, with our node test. `leaf` gets a node's index and
    /// the bits of its hit leaf primitives (relative to its
    /// `primitive_base_idx`) right after the node's test, and may lower
    /// `t_max`; returning true ends the walk.
    #[inline(always)]
    fn walk<const AVX2: bool>(
        &self,
        node_ray: &NodeRay,
        t_max: &mut f32,
        mut leaf: impl FnMut(usize, u32, &mut f32) -> bool,
    ) {
        let d = node_ray.direction;
        let oct_inv4 = if d.x < 0.0 { 0 } else { 0x0404_0404 }
            | if d.y < 0.0 { 0 } else { 0x0202_0202 }
            | if d.z < 0.0 { 0 } else { 0x0101_0101 };
        let nodes = &self.cwbvh.nodes;
        // (first child's index, hit children << 24 | internal children):
        // one entry per level at most, and the depth is below MAX_DEPTH.
        let mut stack = [UVec2::ZERO; MAX_DEPTH + 2];
        let mut sp = 0;
        let mut group = UVec2::new(0, 0x8000_0000);
        loop {
            if group.y & 0xff00_0000 != 0 {
                let hits = group.y;
                let bit = 31 - hits.leading_zeros();
                group.y &= !(1 << bit);
                if group.y & 0xff00_0000 != 0 {
                    stack[sp] = group;
                    sp += 1;
                }
                let slot = (bit - 24) ^ (oct_inv4 & 0xff);
                // Internal children are stored contiguously: the index is
                // the count of internal children before this slot.
                let index = (group.x + (hits & !(u32::MAX << slot)).count_ones()) as usize;
                let node = &nodes[index];
                let mask = node_ray.hits::<AVX2>(node, *t_max, oct_inv4);
                group = UVec2::new(
                    node.child_base_idx,
                    (mask & 0xff00_0000) | node.imask as u32,
                );
                let prims = mask & 0x00ff_ffff;
                if prims != 0 && leaf(index, prims, t_max) {
                    return;
                }
            }
            if group.y & 0xff00_0000 == 0 {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                group = stack[sp];
            }
        }
    }

    /// Node `index`'s hit leaf primitives `prims`, handed to `hit` one by
    /// one in the scalar loop's order (highest bit first) as their index
    /// and, where the AVX2 block test has already tested a triangle and
    /// accepted it against the block's starting `t_max`, its lane's values
    /// (None: `hit` tests the primitive itself). Triangles the block test
    /// rejects are skipped: they would fail the scalar test too. `hit`
    /// may lower `t_max`, and returns true to stop.
    #[inline(always)]
    fn leaf_primitives<const AVX2: bool>(
        &self,
        index: usize,
        prims: u32,
        t_max: &mut f32,
        sheared: &ShearedRay,
        mut hit: impl FnMut(u32, Option<LaneHit>, &mut f32) -> bool,
    ) -> bool {
        let base = self.cwbvh.nodes[index].primitive_base_idx;
        if !AVX2 || self.leaves.first_block.is_empty() {
            let mut m = prims;
            while m != 0 {
                let bit = 31 - m.leading_zeros();
                m &= !(1 << bit);
                if hit(base + bit, None, t_max) {
                    return true;
                }
            }
            return false;
        }
        let first = self.leaves.first_block[index] as usize;
        let spheres = self.leaves.sphere_bits.get(index).map_or(0, |s| s & prims);
        let mut out = BlockHits::default();
        for k in (0..3).rev() {
            let lanes = (prims >> (8 * k)) & 0xff;
            if lanes == 0 {
                continue;
            }
            let sphere_lanes = (spheres >> (8 * k)) & 0xff;
            let triangle_lanes = lanes & !sphere_lanes;
            let block = &self.leaves.blocks[first + k];
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 = true only in the traversals that run when
            // `Bvh::node_test` is `Avx2`, which `Bvh::build` and
            // `Bvh::set_node_test` allow only where `avx2_detected()`.
            let triangles = if triangle_lanes == 0 {
                0
            } else {
                unsafe { intersect_block_avx2(block, sheared, *t_max, triangle_lanes, &mut out) }
            };
            #[cfg(not(target_arch = "x86_64"))]
            let triangles = {
                let _ = (block, triangle_lanes, &mut out);
                unreachable!("AVX2 traversals exist only on x86-64")
            };
            let mut m = triangles | sphere_lanes;
            while m != 0 {
                let lane = 31 - m.leading_zeros();
                m &= !(1 << lane);
                let id = base + 8 * k as u32 + lane;
                let lane_hit = (sphere_lanes >> lane & 1 == 0).then(|| out.lane(lane as usize));
                if hit(id, lane_hit, t_max) {
                    return true;
                }
            }
        }
        false
    }

    #[inline(always)]
    fn closest<const AVX2: bool>(&self, ray: &Ray) -> Option<Hit> {
        let sheared = ShearedRay::new(ray)?;
        let node_ray = NodeRay::new(ray)?;
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        self.walk::<AVX2>(&node_ray, &mut t_max, |index, prims, t_max| {
            self.leaf_primitives::<AVX2>(index, prims, t_max, &sheared, |id, lane, t_max| {
                let h = match lane {
                    Some(l) => l.within(*t_max).then_some(PrimitiveHit { t: l.t, b: l.b }),
                    None => {
                        let r = Ray {
                            t_max: *t_max,
                            ..*ray
                        };
                        self.primitives[id as usize].intersect(&r, &sheared)
                    }
                };
                if let Some(h) = h {
                    *t_max = h.t;
                    best = Some(Hit {
                        primitive: id,
                        local: h,
                    });
                }
                false
            })
        });
        best
    }

    #[inline(always)]
    fn any_hit<const AVX2: bool>(&self, ray: &Ray) -> bool {
        let (Some(sheared), Some(node_ray)) = (ShearedRay::new(ray), NodeRay::new(ray)) else {
            return false;
        };
        // t_max never shrinks here: the first hit ends the walk.
        let mut t_max = ray.t_max;
        let mut hit = false;
        self.walk::<AVX2>(&node_ray, &mut t_max, |index, prims, t_max| {
            hit = self.leaf_primitives::<AVX2>(index, prims, t_max, &sheared, |id, lane, _| {
                lane.is_some()
                    || self.primitives[id as usize]
                        .intersect(ray, &sheared)
                        .is_some()
            });
            hit
        });
        hit
    }
}

/// Make node `index`'s quantized child boxes contain the exact child boxes
/// (checked in f64, where `p + q·2^k` is exact), and return the node's exact
/// box. obvhs quantizes `child − p` after rounding it to f32 and may round
/// an extent's exponent down through `log2`, so a child plane can lie a
/// rounding inside its box; the node test then only has to bound its own
/// arithmetic.
fn make_conservative(cwbvh: &mut CwBvh, index: usize, prims: &[(Vec3, Vec3)]) -> (Vec3, Vec3) {
    let node = cwbvh.nodes[index];
    let mut boxes = [None; 8];
    for (c, slot) in boxes.iter_mut().enumerate() {
        if node.is_child_empty(c) {
            continue;
        }
        *slot = Some(if node.is_leaf(c) {
            let (start, count) = node.child_primitives(c);
            let mut lo = Vec3::splat(f32::INFINITY);
            let mut hi = Vec3::splat(f32::NEG_INFINITY);
            for (a, b) in &prims[start as usize..(start + count) as usize] {
                lo = lo.min(*a);
                hi = hi.max(*b);
            }
            (lo, hi)
        } else {
            make_conservative(cwbvh, node.child_node_index(c) as usize, prims)
        });
    }
    let node = &mut cwbvh.nodes[index];
    let mut lo_all = Vec3::splat(f32::INFINITY);
    let mut hi_all = Vec3::splat(f32::NEG_INFINITY);
    for (lo, hi) in boxes.iter().flatten() {
        lo_all = lo_all.min(*lo);
        hi_all = hi_all.max(*hi);
    }
    for axis in 0..3 {
        let p = node.p[axis] as f64;
        let (qlo, qhi) = match axis {
            0 => (&mut node.child_min_x, &mut node.child_max_x),
            1 => (&mut node.child_min_y, &mut node.child_max_y),
            _ => (&mut node.child_min_z, &mut node.child_max_z),
        };
        loop {
            let ext = f32::from_bits((node.e[axis] as u32) << 23) as f64;
            let mut fits = true;
            for (c, b) in boxes.iter().enumerate() {
                let Some((lo, hi)) = b else { continue };
                let (lo, hi) = (lo[axis] as f64, hi[axis] as f64);
                while qlo[c] > 0 && p + qlo[c] as f64 * ext > lo {
                    qlo[c] -= 1;
                }
                while qhi[c] < 255 && p + (qhi[c] as f64) * ext < hi {
                    qhi[c] += 1;
                }
                fits &= p + qlo[c] as f64 * ext <= lo && p + qhi[c] as f64 * ext >= hi;
            }
            if fits || node.e[axis] >= 254 {
                break;
            }
            // The extent's exponent came out one too small: double it and
            // quantize this axis again.
            node.e[axis] += 1;
            let ext = f32::from_bits((node.e[axis] as u32) << 23) as f64;
            for (c, b) in boxes.iter().enumerate() {
                let Some((lo, hi)) = b else { continue };
                qlo[c] = ((lo[axis] as f64 - p) / ext).floor().clamp(0.0, 255.0) as u8;
                qhi[c] = ((hi[axis] as f64 - p) / ext).ceil().clamp(0.0, 255.0) as u8;
            }
        }
    }
    (lo_all, hi_all)
}

/// The traversal stack holds one entry per level; obvhs's holds 32.
const MAX_DEPTH: usize = 30;

fn cwbvh_depth(cwbvh: &CwBvh) -> usize {
    let mut stack = vec![(0usize, 1usize)];
    let mut depth = 0;
    while let Some((n, d)) = stack.pop() {
        depth = depth.max(d);
        let node = &cwbvh.nodes[n];
        for c in 0..8 {
            if !node.is_child_empty(c) && !node.is_leaf(c) {
                stack.push((node.child_node_index(c) as usize, d + 1));
            }
        }
    }
    depth
}

/// Whether more than 48 box centres share one cell of a 2^16-per-axis grid
/// over the centres' bounds: the input that makes PLOC build a chain.
fn crowded(aabbs: &[Aabb]) -> bool {
    if aabbs.len() <= 48 {
        return false;
    }
    let centre = |a: &Aabb| (a.min + a.max) * 0.5;
    let (mut lo, mut hi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
    for a in aabbs {
        lo = lo.min(centre(a));
        hi = hi.max(centre(a));
    }
    let scale = Vec3A::splat(65535.0) / (hi - lo).max(Vec3A::splat(f32::MIN_POSITIVE));
    let mut cells: std::collections::HashMap<[u16; 3], u32> = std::collections::HashMap::new();
    for a in aabbs {
        let q = ((centre(a) - lo) * scale).clamp(Vec3A::ZERO, Vec3A::splat(65535.0));
        let n = cells
            .entry([q.x as u16, q.y as u16, q.z as u16])
            .or_insert(0);
        *n += 1;
        if *n > 48 {
            return true;
        }
    }
    false
}

/// A binary tree by object median along the longest axis of the centres
/// (ties broken by index, so coincident boxes split evenly), converted by
/// obvhs to its wide form. Depth ~log2(n), whatever the input.
fn median_split_cwbvh(aabbs: &[Aabb]) -> CwBvh {
    use obvhs::bvh2::node::Bvh2Node;
    use obvhs::bvh2::Bvh2;
    let centre = |i: u32| (aabbs[i as usize].min + aabbs[i as usize].max) * 0.5;
    let mut indices: Vec<u32> = (0..aabbs.len() as u32).collect();
    let mut nodes = vec![Bvh2Node::default(); 1];
    let mut work = vec![(0usize, 0usize, aabbs.len())];
    while let Some((node, start, end)) = work.pop() {
        let mut bounds = Aabb::empty();
        let (mut clo, mut chi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
        for &i in &indices[start..end] {
            bounds = bounds.union(&aabbs[i as usize]);
            clo = clo.min(centre(i));
            chi = chi.max(centre(i));
        }
        if end - start == 1 {
            nodes[node] = Bvh2Node::new(bounds, 1, start as u32);
            continue;
        }
        let ext = chi - clo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = (start + end) / 2;
        indices[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
            centre(a)[axis].total_cmp(&centre(b)[axis]).then(a.cmp(&b))
        });
        let first = nodes.len();
        nodes.push(Bvh2Node::default());
        nodes.push(Bvh2Node::default());
        nodes[node] = Bvh2Node::new(bounds, 0, first as u32);
        work.push((first, start, mid));
        work.push((first + 1, mid, end));
    }
    let bvh2 = Bvh2 {
        nodes,
        primitive_indices: indices,
        ..Bvh2::default()
    };
    obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh(&bvh2, 3, true, false)
}
