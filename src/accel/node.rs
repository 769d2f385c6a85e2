//! The traversal's node and the ray–node test.
//!
//! A node is obvhs's CWBVH node (its tree, its child order and its leaf
//! layout: Ylitie et al. 2017) with each child's box stored as the exact f32
//! bounds of its contents, instead of obvhs's 8-bit planes relative to the
//! node. obvhs quantizes to save memory (80 bytes a node, ours are 224), but
//! a quantized plane is `p + q·2^e`, not an f32: testing it robustly meant
//! decoding 48 bytes and carrying `p − o` as an exact two-float sum per node,
//! and obvhs's rounding of the planes needed a pass of f64 checks after the
//! build. With f32 planes the test is pbrt-v4's: per plane a subtraction
//! and a product, `t = (b − o)·inv`, correct to three roundings of itself
//! however far the plane is from the origin, and the far distance widened
//! by that bound; the boxes are as tight as their contents, so rays enter
//! fewer of them. docs/performance.md has the measurements.

use crate::geometry::primitive::Primitive;
use crate::geometry::ray::gamma;
use crate::geometry::Ray;
use crate::tuning::NodeTestChoice;
use glam::{Vec3, Vec3A};
use obvhs::cwbvh::node::extract_byte64;

/// Eight child boxes, `lo[axis][child]` and `hi[axis][child]`, and obvhs's
/// layout of the children: `meta` is its `child_meta` (per child: a leaf's
/// first primitive, relative to `primitive_base_idx`, and its unary count;
/// an internal child's slot + 24; 0 for an empty slot).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct WideNode {
    pub lo: [[f32; 8]; 3],
    pub hi: [[f32; 8]; 3],
    pub meta: [u8; 8],
    /// Index of the first internal child (they are stored contiguously).
    pub child_base_idx: u32,
    /// Index of the first leaf primitive, in BVH order.
    pub primitive_base_idx: u32,
    /// Which children are internal nodes.
    pub imask: u8,
}

impl WideNode {
    /// An empty slot's box is lo = +∞, hi = −∞: every ray misses it, without
    /// NaN (and the hit mask has no bits for it anyway).
    pub const EMPTY: WideNode = WideNode {
        lo: [[f32::INFINITY; 8]; 3],
        hi: [[f32::NEG_INFINITY; 8]; 3],
        meta: [0; 8],
        child_base_idx: 0,
        primitive_base_idx: 0,
        imask: 0,
    };

    pub fn is_empty(&self, child: usize) -> bool {
        self.meta[child] == 0
    }

    pub fn is_leaf(&self, child: usize) -> bool {
        self.imask & (1 << child) == 0
    }

    /// A leaf child's primitives: the first one's index and the count.
    pub fn child_primitives(&self, child: usize) -> (u32, u32) {
        let m = self.meta[child];
        (
            self.primitive_base_idx + (m & 0b1_1111) as u32,
            (m & 0b1110_0000).count_ones(),
        )
    }

    /// An internal child's node index: internal children are stored in the
    /// order of their slots (`meta` − 24), so it is the count of internal
    /// slots below its own.
    pub fn child_node(&self, child: usize) -> u32 {
        let slot = (self.meta[child] & 0b1_1111) as u32 - 24;
        let below = self.imask as u32 & ((1u32 << slot) - 1);
        self.child_base_idx + below.count_ones()
    }

    /// Per child, a byte each: the bits it sets in the hit mask, and the
    /// shift that puts them in place. A leaf child sets its primitives'
    /// bits (its unary count shifted by its first primitive's offset); an
    /// internal child sets bit 24 + its slot, the slot taken in the ray's
    /// octant order (`oct_inv4` flips the slot bits of the axes along which
    /// the ray runs positively) so that taking the highest bit first visits
    /// near children first.
    #[inline(always)]
    pub fn child_and_index_bits(&self, oct_inv4: u32) -> (u64, u64) {
        let meta = u64::from_le_bytes(self.meta);
        let oct = (oct_inv4 as u64) | (oct_inv4 as u64) << 32;
        // An internal child's byte is 0b0001_1sss (24 + slot): bits 3 and 4
        // both set, which a leaf's (offset < 24, count above) never has.
        let inner = (meta & (meta << 1)) & 0x1010_1010_1010_1010;
        let inner_bytes = (inner >> 4) * 0xff;
        let index = (meta ^ (oct & inner_bytes)) & 0x1f1f_1f1f_1f1f_1f1f;
        let bits = (meta >> 5) & 0x0707_0707_0707_0707;
        (bits, index)
    }
}

/// A node's links without its boxes: what the tree is, apart from where
/// its primitives lie. The boxes follow from the primitives
/// ([`wide_nodes`]), so a stored tree ([`crate::build::geometry_cache`]) holds only
/// these.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NodeLinks {
    pub meta: [u8; 8],
    pub child_base_idx: u32,
    pub primitive_base_idx: u32,
    pub imask: u8,
}

impl NodeLinks {
    pub fn of(node: &WideNode) -> Self {
        NodeLinks {
            meta: node.meta,
            child_base_idx: node.child_base_idx,
            primitive_base_idx: node.primitive_base_idx,
            imask: node.imask,
        }
    }
}

/// Whether `links` is a tree the traversal can walk over `primitives`
/// primitives, and its depth if so: every child slot encoded as obvhs
/// encodes it (an internal child's byte is its own slot + 24 with a count
/// of one, its `imask` bit set; a leaf's first primitive and unary count
/// of 1–3 stay below bit 24), every node reached from the root exactly
/// once and stored after its parent, at most `max_depth` levels, and every primitive in exactly one
/// leaf. A tree read from a file is walked only after this holds, so a
/// damaged one cannot send the traversal out of bounds.
pub fn tree_depth(links: &[NodeLinks], primitives: usize, max_depth: usize) -> Option<usize> {
    if links.is_empty() {
        return (primitives == 0).then_some(0);
    }
    let mut seen = vec![false; links.len()];
    let mut covered = vec![false; primitives];
    let mut stack = vec![(0usize, 1usize)];
    seen[0] = true;
    let mut depth = 0;
    while let Some((n, d)) = stack.pop() {
        if d > max_depth {
            return None;
        }
        depth = depth.max(d);
        let node = &links[n];
        let internal = node.imask.count_ones() as usize;
        if node.child_base_idx as usize + internal > links.len() {
            return None;
        }
        for c in 0..8 {
            let m = node.meta[c];
            let is_internal = node.imask & (1 << c) != 0;
            if is_internal {
                if m != 0b0010_0000 | (24 + c as u8) {
                    return None;
                }
                let below = node.imask as u32 & ((1u32 << c) - 1);
                let child = (node.child_base_idx + below.count_ones()) as usize;
                if child <= n || std::mem::replace(&mut seen[child], true) {
                    return None;
                }
                stack.push((child, d + 1));
            } else if m != 0 {
                let (offset, unary) = ((m & 0b1_1111) as usize, m >> 5);
                let count = match unary {
                    0b001 => 1,
                    0b011 => 2,
                    0b111 => 3,
                    _ => return None,
                };
                if offset + count > 24 {
                    return None;
                }
                let start = node.primitive_base_idx as usize + offset;
                let leaf = covered.get_mut(start..start + count)?;
                if leaf.iter().any(|&c| c) {
                    return None;
                }
                leaf.fill(true);
            }
        }
    }
    (seen.iter().all(|&s| s) && covered.iter().all(|&c| c)).then_some(depth)
}

/// The traversal's nodes, one per link and in its order, every child's
/// box the exact bounds of the `prims` under it (each primitive's
/// conservative f32 box; `prims` in BVH order). `links` must be a tree
/// over `prims` ([`tree_depth`]).
pub fn wide_nodes(links: &[NodeLinks], prims: &[Primitive]) -> Vec<WideNode> {
    use rayon::prelude::*;
    // Leaf children first, node by node in parallel.
    let mut out: Vec<WideNode> = links
        .par_iter()
        .map(|l| {
            let mut wide = WideNode {
                meta: l.meta,
                child_base_idx: l.child_base_idx,
                primitive_base_idx: l.primitive_base_idx,
                imask: l.imask,
                ..WideNode::EMPTY
            };
            for c in 0..8 {
                if wide.is_empty(c) || !wide.is_leaf(c) {
                    continue;
                }
                let (start, count) = wide.child_primitives(c);
                let (lo, hi) = prims[start as usize..(start + count) as usize].iter().fold(
                    (Vec3::INFINITY, Vec3::NEG_INFINITY),
                    |(a, b), p| {
                        let (lo, hi) = p.bounds();
                        (a.min(lo), b.max(hi))
                    },
                );
                wide.set_child_box(c, lo, hi);
            }
            wide
        })
        .collect();
    // Then internal children, from the last node back: a node's children
    // come after it ([`tree_depth`] checks it), so theirs are complete. An
    // empty slot's box (+∞, −∞) leaves the union alone.
    for i in (0..out.len()).rev() {
        let mut wide = out[i];
        for c in 0..8 {
            if wide.is_empty(c) || wide.is_leaf(c) {
                continue;
            }
            let child = &out[wide.child_node(c) as usize];
            let mut lo = Vec3::INFINITY;
            let mut hi = Vec3::NEG_INFINITY;
            for k in 0..8 {
                lo = lo.min(Vec3::new(child.lo[0][k], child.lo[1][k], child.lo[2][k]));
                hi = hi.max(Vec3::new(child.hi[0][k], child.hi[1][k], child.hi[2][k]));
            }
            wide.set_child_box(c, lo, hi);
        }
        out[i] = wide;
    }
    out
}

impl WideNode {
    fn set_child_box(&mut self, c: usize, lo: Vec3, hi: Vec3) {
        for axis in 0..3 {
            self.lo[axis][c] = lo[axis];
            self.hi[axis][c] = hi[axis];
        }
    }
}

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

    /// AVX2 where the CPU has it, unless [`crate::tuning`] asks for the
    /// baseline (for measurements, and for checking that a render does not
    /// change with the node test).
    pub fn best() -> Self {
        let baseline = crate::tuning::get().node_test == NodeTestChoice::Baseline;
        if !baseline && NodeTest::Avx2.available() {
            NodeTest::Avx2
        } else {
            NodeTest::Baseline
        }
    }
}

pub(crate) fn avx2_detected() -> bool {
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

/// Inverse direction components are clamped to this magnitude, reached
/// only for subnormal components (below 2.9e-39), where the clamp moves
/// a ray whose largest component is above 1e-9 by less than 1e-30 of its
/// length per unit of distance. A lower clamp turns short directions:
/// at 1e30, a direction whose components are all ~1e-32 is clamped in
/// every component and misses boxes it meets (`tests/node_test.rs`,
/// directions of any length). A product `(b − o)·inv` may overflow to
/// ±∞, which is the right side to fail on (a plane beyond f32's range);
/// it is never NaN, since neither factor is ever 0 × ∞ (`inv` is finite
/// and never 0, `b − o` is infinite only for an empty slot's planes).
const INV_MAX: f32 = f32::MAX;

/// `t·(1 + FAR_SCALE)` bounds from above the exact distance of a slab plane
/// whose computed distance is t > 0 (three roundings: `b − o`, the inverse
/// and the product), with the widening's own rounding, so that a near
/// distance computed the same way never exceeds it where the exact slabs
/// overlap: (1 + γ3) ≤ (1 − γ3)(1 − u)(1 + 2γ4).
const FAR_SCALE: f32 = 2.0 * gamma(4);

/// The ray as the node test needs it.
#[derive(Clone, Copy, Debug)]
pub struct NodeRay {
    /// The origin the near planes' distances are taken from, and the far
    /// planes'. Both are the origin, except along an axis the ray runs
    /// parallel to (d = 0), where they are the next floats above and below
    /// it: there `(b − o)·inv` is 0 for a plane through the origin, and a
    /// far distance of 0 would cull a box whose face the ray runs along
    /// (and may hit an edge in). Moved by an ulp, such a face's slab spans
    /// the whole line, as it exactly does.
    o_near: Vec3A,
    o_far: Vec3A,
    /// Canonical direction (−0 replaced by +0), for the child order.
    pub(crate) direction: Vec3A,
    inv: Vec3A,
    neg: [bool; 3],
}

impl NodeRay {
    #[inline]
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
        let o = Vec3A::from(ray.origin);
        let parallel = d.cmpeq(Vec3A::ZERO);
        let (o_near, o_far) = if parallel.any() {
            let up = Vec3A::from_array(o.to_array().map(f32::next_up));
            let down = Vec3A::from_array(o.to_array().map(f32::next_down));
            (
                Vec3A::select(parallel, up, o),
                Vec3A::select(parallel, down, o),
            )
        } else {
            (o, o)
        };
        Some(NodeRay {
            o_near,
            o_far,
            direction: d,
            inv,
            neg: [d.x < 0.0, d.y < 0.0, d.z < 0.0],
        })
    }

    /// The children of `node` whose boxes the ray meets in [0, t_max], as
    /// the CWBVH hit mask (internal children's bits at 24 + their slot in
    /// octant order, leaf children's primitives' bits below), by the
    /// baseline test.
    #[inline(always)]
    pub fn intersect_node(&self, node: &WideNode, t_max: f32, oct_inv4: u32) -> u32 {
        let masks = slab_masks(node, self.neg, (self.o_near, self.o_far), self.inv, t_max);
        let (child_bits8, bit_index8) = node.child_and_index_bits(oct_inv4);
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
    pub fn intersect_node_avx2(&self, node: &WideNode, t_max: f32, oct_inv4: u32) -> u32 {
        use std::arch::x86_64::*;
        let (t0, t1) = avx2_intervals(node, self.neg, (self.o_near, self.o_far), self.inv, t_max);
        let hit_ps = _mm256_cmp_ps::<_CMP_LE_OQ>(t0, t1);
        // No child hit (a ray into the sky at the root, most often): the
        // mask is 0 without its bit-building.
        if _mm256_movemask_ps(hit_ps) == 0 {
            return 0;
        }
        let hit = _mm256_castps_si256(hit_ps);
        let (child_bits8, bit_index8) = node.child_and_index_bits(oct_inv4);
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
        node: &WideNode,
        t_max: f32,
        test: NodeTest,
    ) -> Option<([f32; 8], [f32; 8])> {
        if !test.available() {
            return None;
        }
        let (o, inv) = ((self.o_near, self.o_far), self.inv);
        match test {
            NodeTest::Baseline => Some(baseline_intervals(node, self.neg, o, inv, t_max)),
            #[cfg(target_arch = "x86_64")]
            NodeTest::Avx2 => {
                // SAFETY: `test.available()` checked above that this CPU
                // has AVX2.
                Some(unsafe { avx2_interval_arrays(node, self.neg, o, inv, t_max) })
            }
            #[cfg(not(target_arch = "x86_64"))]
            NodeTest::Avx2 => None,
        }
    }

    /// `intersect_node` (AVX2 false) or `intersect_node_avx2` (true).
    #[inline(always)]
    pub(crate) fn hits<const AVX2: bool>(&self, node: &WideNode, t_max: f32, oct_inv4: u32) -> u32 {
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

/// Children 4i..4i+4's slab intervals in SSE registers. Per child and
/// axis: `t = (b − o)·inv` (o: `o.0` for near planes, `o.1` for far); `t0 = max(max(tx, ty), max(tz, 0))`, `t1 =
/// min(min(min(tx, ty), tz)·s, t_max·s)` with s = 1 + FAR_SCALE. The AVX2
/// test repeats exactly these operations.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn sse_intervals(
    node: &WideNode,
    i: usize,
    neg: [bool; 3],
    o: (Vec3A, Vec3A),
    inv: Vec3A,
    t_max: f32,
) -> (std::arch::x86_64::__m128, std::arch::x86_64::__m128) {
    use std::arch::x86_64::*;
    // SAFETY: SSE is part of the x86-64 baseline; each load reads 4 f32s of
    // an [f32; 8] (i < 2), and loadu needs no alignment.
    unsafe {
        let s = |x: f32| _mm_set1_ps(x);
        let load = |row: &[f32; 8]| _mm_loadu_ps(row[4 * i..4 * i + 4].as_ptr());
        let slab = |axis: usize| {
            let (n, f) = if neg[axis] {
                (&node.hi[axis], &node.lo[axis])
            } else {
                (&node.lo[axis], &node.hi[axis])
            };
            let ia = s(inv[axis]);
            (
                _mm_mul_ps(_mm_sub_ps(load(n), s(o.0[axis])), ia),
                _mm_mul_ps(_mm_sub_ps(load(f), s(o.1[axis])), ia),
            )
        };
        let (nx, fx) = slab(0);
        let (ny, fy) = slab(1);
        let (nz, fz) = slab(2);
        let scale = s(1.0 + FAR_SCALE);
        let t0 = _mm_max_ps(_mm_max_ps(nx, ny), _mm_max_ps(nz, _mm_setzero_ps()));
        let t1 = _mm_mul_ps(_mm_min_ps(_mm_min_ps(fx, fy), fz), scale);
        let t1 = _mm_min_ps(t1, _mm_mul_ps(s(t_max), scale));
        (t0, t1)
    }
}

/// Bit c set when child c's slab interval meets [0, t_max].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn slab_masks(node: &WideNode, neg: [bool; 3], o: (Vec3A, Vec3A), inv: Vec3A, t_max: f32) -> u32 {
    use std::arch::x86_64::*;
    let mut masks = 0u32;
    for i in 0..2 {
        let (t0, t1) = sse_intervals(node, i, neg, o, inv, t_max);
        // SAFETY: SSE is part of the x86-64 baseline; registers only.
        masks |= unsafe { _mm_movemask_ps(_mm_cmple_ps(t0, t1)) as u32 } << (4 * i);
    }
    masks
}

#[cfg(target_arch = "x86_64")]
fn baseline_intervals(
    node: &WideNode,
    neg: [bool; 3],
    o: (Vec3A, Vec3A),
    inv: Vec3A,
    t_max: f32,
) -> ([f32; 8], [f32; 8]) {
    use std::arch::x86_64::*;
    let (mut t0, mut t1) = ([0.0f32; 8], [0.0f32; 8]);
    for i in 0..2 {
        let (a, b) = sse_intervals(node, i, neg, o, inv, t_max);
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
    node: &WideNode,
    neg: [bool; 3],
    o: (Vec3A, Vec3A),
    inv: Vec3A,
    t_max: f32,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let s = _mm256_set1_ps;
    // SAFETY: `row` is an [f32; 8], 32 readable bytes; loadu needs no
    // alignment.
    let load = |row: &[f32; 8]| unsafe { _mm256_loadu_ps(row.as_ptr()) };
    let slab = |axis: usize| {
        let (n, f) = if neg[axis] {
            (&node.hi[axis], &node.lo[axis])
        } else {
            (&node.lo[axis], &node.hi[axis])
        };
        let ia = s(inv[axis]);
        (
            _mm256_mul_ps(_mm256_sub_ps(load(n), s(o.0[axis])), ia),
            _mm256_mul_ps(_mm256_sub_ps(load(f), s(o.1[axis])), ia),
        )
    };
    let (nx, fx) = slab(0);
    let (ny, fy) = slab(1);
    let (nz, fz) = slab(2);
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
    node: &WideNode,
    neg: [bool; 3],
    o: (Vec3A, Vec3A),
    inv: Vec3A,
    t_max: f32,
) -> ([f32; 8], [f32; 8]) {
    use std::arch::x86_64::*;
    let (a, b) = avx2_intervals(node, neg, o, inv, t_max);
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
    node: &WideNode,
    neg: [bool; 3],
    o: (Vec3A, Vec3A),
    inv: Vec3A,
    t_max: f32,
) -> ([f32; 8], [f32; 8]) {
    let (mut t0, mut t1) = ([0.0f32; 8], [0.0f32; 8]);
    for c in 0..8 {
        let lo = Vec3A::new(node.lo[0][c], node.lo[1][c], node.lo[2][c]);
        let hi = Vec3A::new(node.hi[0][c], node.hi[1][c], node.hi[2][c]);
        let pick = |a: Vec3A, b: Vec3A| {
            Vec3A::new(
                if neg[0] { b.x } else { a.x },
                if neg[1] { b.y } else { a.y },
                if neg[2] { b.z } else { a.z },
            )
        };
        t0[c] = ((pick(lo, hi) - o.0) * inv).max_element().max(0.0);
        t1[c] = (((pick(hi, lo) - o.1) * inv).min_element() * (1.0 + FAR_SCALE))
            .min(t_max * (1.0 + FAR_SCALE));
    }
    (t0, t1)
}

#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn slab_masks(node: &WideNode, neg: [bool; 3], o: (Vec3A, Vec3A), inv: Vec3A, t_max: f32) -> u32 {
    let (t0, t1) = baseline_intervals(node, neg, o, inv, t_max);
    (0..8)
        .filter(|&c| t0[c] <= t1[c])
        .fold(0, |m, c| m | 1 << c)
}
