//! The BVH over all primitives: obvhs builds the binary tree (PLOC and
//! reinsertion), limn collapses it into obvhs's compressed wide tree
//! (CWBVH) on every core ([`crate::accel::collapse`]), keeps that tree with
//! f32 child boxes ([`WideNode`]) and reorders the primitives once into its
//! leaf order, so that the id a traversal reports indexes them directly.
//!
//! The traversal visits nodes in the order of obvhs's `traverse!` loop
//! (Ylitie et al. 2017), with our own node test
//! ([`NodeRay::intersect_node`]; all eight children at once with AVX2 where
//! the CPU has it, [`NodeTest`], bit for bit the same as the SSE2 baseline)
//! and, with AVX2, a node's leaf triangles eight at a time
//! ([`crate::accel::leaf`], the same hits as one at a time). obvhs's own
//! test clamps a box's near distance to an absolute 1e-4 (boxes wholly
//! within 1e-4 of a ray's origin are never entered), replaces direction
//! components below `f32::EPSILON` by `EPSILON` when it inverts them (a ray
//! nearly parallel to a slab leaves it too early), culls every box for a
//! direction component of −0.0 (it orders the planes by `d < 0` but inverts
//! −0 to a negative number), and its quantized planes are rounded relative
//! to the node's corner, not to the plane: rays through the edges of
//! axis-aligned meshes slip past their boxes. Ours has no absolute epsilon,
//! keeps the true inverse (clamped only where it would overflow), treats −0
//! as +0, tests exact f32 planes, each plane's distance correct to three
//! roundings of itself, and widens the far distance by that bound
//! (pbrt-v4's rule). So no box that the exact ray segment meets is culled
//! (`tests/bvh_extremes.rs`). docs/robustness.md has the measurements
//! (`examples/bvh_near.rs`).

use super::collapse::{collapse, WideTree};
#[cfg(target_arch = "x86_64")]
use crate::accel::leaf::intersect_block_avx2;
use crate::accel::leaf::{BlockHits, LaneHit, LeafBlocks};
use crate::accel::node::{tree_depth, wide_nodes, NodeLinks, NodeRay, NodeTest, WideNode};
use crate::geometry::primitive::{Primitive, PrimitiveHit};
use crate::geometry::triangle::LazySheared;
use crate::geometry::Ray;
use crate::tuning::BvhPreset;
use glam::{UVec2, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::ploc::PlocBuilder;
use obvhs::BvhBuildParams;
use rayon::prelude::*;

pub struct Bvh {
    /// obvhs's tree with f32 child boxes (`crate::accel::node`).
    nodes: Vec<WideNode>,
    /// Nodes on the longest path from the root to a leaf.
    depth: usize,
    /// In BVH order.
    pub primitives: Vec<Primitive>,
    /// Only ever a test this CPU can run (the AVX2 traversal relies on it).
    node_test: NodeTest,
    /// The leaf triangles in blocks of eight, for the AVX2 traversal
    /// (empty without AVX2 or with `LIMN_NODE_TEST=baseline`).
    leaves: LeafBlocks,
    /// Wall time of `Bvh::build`: the tree, the reordering, the nodes' f32
    /// boxes, the leaf blocks.
    pub build_seconds: f64,
    pub build_phases: BuildPhases,
    /// obvhs's preset the tree was built with (or, given as links, is
    /// said to have been).
    pub preset: BvhPreset,
}

/// The closest hit: the primitive's index in `Bvh::primitives` and its
/// local coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub primitive: u32,
    pub local: PrimitiveHit,
}

#[derive(Clone, Copy, Debug, PartialEq)]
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
    pub preset: BvhPreset,
}

/// Where `Bvh::build`'s time goes, in seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BuildPhases {
    /// obvhs: the primitives' boxes, PLOC and the CWBVH conversion (or
    /// the median-split fallback): the sum of the next three and the
    /// boxes and checks before them.
    pub tree: f64,
    /// Of `tree`, obvhs's PLOC (the binary tree).
    pub ploc: f64,
    /// Of `tree`, obvhs's reinsertion passes over the binary tree.
    pub reinsertion: f64,
    /// Of `tree`, the binary tree collapsed into the 8-wide one.
    pub wide: f64,
    /// The primitives copied into BVH order.
    pub reorder: f64,
    /// The traversal's nodes: every child's exact f32 box.
    pub nodes: f64,
    /// The leaf triangles copied into blocks of eight.
    pub leaf_blocks: f64,
}

/// Camera samples per primitive below which a scene's tree is built with
/// obvhs's `very_fast_build` rather than `medium_build`. On Spot at level
/// 6 (1.5 M triangles, two threads, Zen 5) `very_fast_build` takes about
/// 0.17 s less (0.11 µs a primitive) and its tree costs about 4% more
/// traversal instructions (callgrind: +2% on Spot, +6% on the bunny), about
/// 2% of a mesh scene's render time, 0.015 µs a camera sample: the two
/// cost the same at about 7 samples a primitive (docs/performance.md,
/// "The build preset").
pub const VERY_FAST_SAMPLES_PER_PRIMITIVE: u64 = 8;

/// The build preset for a tree over `primitives` primitives that a render
/// of `samples` camera samples (the whole image's pixels × spp) traces:
/// the one [`crate::tuning`] forces, else the cheaper build where the
/// build costs more than its tree's slower tracing would.
pub fn preset_for(primitives: usize, samples: u64) -> BvhPreset {
    crate::tuning::get().bvh_preset.unwrap_or(
        if samples < VERY_FAST_SAMPLES_PER_PRIMITIVE.saturating_mul(primitives as u64) {
            BvhPreset::VeryFast
        } else {
            BvhPreset::Medium
        },
    )
}

impl Bvh {
    /// The tree with the preset [`crate::tuning`] forces, else
    /// `medium_build`'s.
    pub fn build(primitives: Vec<Primitive>) -> Self {
        let preset = crate::tuning::get().bvh_preset.unwrap_or(BvhPreset::Medium);
        Self::build_with(primitives, preset)
    }

    /// The tree with obvhs's `preset`.
    pub fn build_with(primitives: Vec<Primitive>, preset: BvhPreset) -> Self {
        Self::build_from(primitives.len(), |i| primitives[i], preset)
    }

    /// The tree over `count` primitives with obvhs's `preset`, primitive i
    /// being `primitive(i)` (asked for twice: for its box, and for its
    /// place in the tree's order), so that the caller need not hold them
    /// all in the input's order as well.
    pub fn build_from(
        count: usize,
        primitive: impl Fn(usize) -> Primitive + Sync,
        preset: BvhPreset,
    ) -> Self {
        let start = std::time::Instant::now();
        if count == 0 {
            return Self::assemble(Vec::new(), Vec::new(), 0, preset, start);
        }
        let aabbs: Vec<Aabb> = (0..count)
            .into_par_iter()
            .map(|i| {
                let (lo, hi) = primitive(i).bounds();
                Aabb::new(Vec3A::from(lo), Vec3A::from(hi))
            })
            .collect();
        // obvhs's PLOC builder turns a crowd of (nearly) coincident boxes
        // (duplicated geometry) into a chain: depth ~n/7, quadratic build
        // time, and more depth than its 32-entry traversal stack holds (its
        // push then overwrites the top: subtrees are silently skipped). Such
        // scenes get a balanced median-split tree instead. So do boxes that
        // all overlap (a fan of triangles around one apex): PLOC then merges
        // few pairs per pass, and its passes take quadratic time.
        let mut stages = [0.0; 3];
        let mut tree = if crowded(&aabbs) || overlapping(&aabbs) {
            median_split_tree(&aabbs)
        } else {
            ploc_tree(&aabbs, build_params(preset), &mut stages)
        };
        if tree.depth >= MAX_DEPTH {
            tree = median_split_tree(&aabbs);
        }
        let tree_seconds = start.elapsed().as_secs_f64();
        let (links, depth) = (tree.links, tree.depth);
        let ordered: Vec<Primitive> = tree
            .primitive_indices
            .par_iter()
            .map(|&i| primitive(i as usize))
            .collect();
        let mut bvh = Self::assemble(ordered, links, depth, preset, start);
        bvh.build_phases.reorder += bvh.build_phases.tree - tree_seconds;
        bvh.build_phases.tree = tree_seconds;
        [
            bvh.build_phases.ploc,
            bvh.build_phases.reinsertion,
            bvh.build_phases.wide,
        ] = stages;
        bvh
    }

    /// A BVH with a tree built before, with `preset`: `links` as
    /// [`Bvh::links`] gave them, over `ordered`, its primitives in its
    /// order. None where the links do not make a tree over them (checked in
    /// full: a damaged tree is never walked).
    pub fn from_ordered(
        ordered: Vec<Primitive>,
        links: Vec<NodeLinks>,
        preset: BvhPreset,
    ) -> Option<Self> {
        let start = std::time::Instant::now();
        let depth = tree_depth(&links, ordered.len(), MAX_DEPTH - 1)?;
        Some(Self::assemble(ordered, links, depth, preset, start))
    }

    /// The tree's links, node by node (its boxes follow from the primitives).
    pub fn links(&self) -> Vec<NodeLinks> {
        self.nodes.iter().map(NodeLinks::of).collect()
    }

    /// The traversal's nodes and leaf blocks for `ordered` (in BVH order)
    /// under `links`; the time since `start` before this is the tree's.
    fn assemble(
        ordered: Vec<Primitive>,
        links: Vec<NodeLinks>,
        depth: usize,
        preset: BvhPreset,
        start: std::time::Instant,
    ) -> Self {
        let mut phases = BuildPhases::default();
        let mut lap = start;
        let mut split = || {
            let now = std::time::Instant::now();
            let s = (now - lap).as_secs_f64();
            lap = now;
            s
        };
        phases.tree = split();
        let nodes = wide_nodes(&links, &ordered);
        phases.nodes = split();
        // Only the AVX2 traversal reads the blocks (and without them it
        // tests one triangle at a time): `LIMN_NODE_TEST=baseline` saves
        // their memory.
        let leaves = if NodeTest::best() == NodeTest::Avx2 && !ordered.is_empty() {
            LeafBlocks::build(&nodes, &ordered)
        } else {
            LeafBlocks::default()
        };
        phases.leaf_blocks = split();
        Bvh {
            nodes,
            depth,
            primitives: ordered,
            node_test: NodeTest::best(),
            leaves,
            build_seconds: start.elapsed().as_secs_f64(),
            build_phases: phases,
            preset,
        }
    }

    pub fn depth(&self) -> usize {
        self.depth
    }

    /// The traversal's nodes; the root is the first.
    pub fn nodes(&self) -> &[WideNode] {
        &self.nodes
    }

    pub fn stats(&self) -> BvhStats {
        BvhStats {
            nodes: self.nodes.len(),
            depth: self.depth(),
            primitives: self.primitives.len(),
            bytes: self.nodes.len() * std::mem::size_of::<WideNode>()
                + self.primitives.len() * std::mem::size_of::<Primitive>()
                + self.leaves.bytes(),
            leaf_block_bytes: self.leaves.bytes(),
            build_seconds: self.build_seconds,
            build_phases: self.build_phases,
            preset: self.preset,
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
        if self.nodes.is_empty() {
            return None;
        }
        match self.node_test {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `node_test` is Avx2 only where the CPU has AVX2
            // (`Bvh::build`, `Bvh::set_node_test`).
            NodeTest::Avx2 => unsafe { self.closest_avx2(ray) },
            _ => self.closest::<false>(ray, &mut Scratch::default()),
        }
    }

    /// `intersect` of each of `rays`, appended to `out` in their order: one
    /// call for a wavefront's rays, so that the AVX2 traversal is inlined
    /// into the loop instead of called (and dispatched) once per ray.
    pub fn intersect_each<'r>(
        &self,
        rays: impl Iterator<Item = &'r Ray>,
        out: &mut Vec<Option<Hit>>,
    ) {
        match self.node_test {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as in `intersect`.
            NodeTest::Avx2 if !self.nodes.is_empty() => unsafe {
                self.closest_each_avx2(rays, out)
            },
            _ => out.extend(rays.map(|r| self.intersect(r))),
        }
    }

    /// True if anything lies in (0, ray.t_max): stops at the first hit.
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_except(ray, u32::MAX)
    }

    /// True if anything but primitive `skip` (an index into `primitives`;
    /// one past them skips nothing) lies in (0, ray.t_max). A shadow ray
    /// skips the light it ends on.
    pub fn occluded_except(&self, ray: &Ray, skip: u32) -> bool {
        self.occluded_except_in(ray, skip, &mut Scratch::default())
    }

    /// `occluded_except` in the caller's working memory.
    pub fn occluded_except_in(&self, ray: &Ray, skip: u32, scratch: &mut Scratch) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        match self.node_test {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as in `intersect`.
            NodeTest::Avx2 => unsafe { self.any_hit_avx2(ray, skip, scratch) },
            _ => self.any_hit::<false>(ray, skip, scratch),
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
        self.closest::<true>(ray, &mut Scratch::default())
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt,lzcnt,bmi1,bmi2")]
    fn any_hit_avx2(&self, ray: &Ray, skip: u32, scratch: &mut Scratch) -> bool {
        self.any_hit::<true>(ray, skip, scratch)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt,lzcnt,bmi1,bmi2")]
    fn closest_each_avx2<'r>(
        &self,
        rays: impl Iterator<Item = &'r Ray>,
        out: &mut Vec<Option<Hit>>,
    ) {
        // One scratch for all the rays: zeroed once, not once a ray.
        let mut scratch = Scratch::default();
        for r in rays {
            out.push(self.closest::<true>(r, &mut scratch));
        }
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
        stack: &mut [UVec2; MAX_DEPTH + 2],
        mut leaf: impl FnMut(usize, u32, &mut f32) -> bool,
    ) {
        let d = node_ray.direction;
        let oct_inv4 = if d.x < 0.0 { 0 } else { 0x0404_0404 }
            | if d.y < 0.0 { 0 } else { 0x0202_0202 }
            | if d.z < 0.0 { 0 } else { 0x0101_0101 };
        // `stack` holds (first child's index, hit children << 24 | internal
        // children): one entry per level at most, and the depth is below
        // MAX_DEPTH. Entries are read only once pushed.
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
                let node = &self.nodes[index];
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
    /// gets the ray's shear to hand on to a triangle's own test, may lower
    /// `t_max`, and returns true to stop.
    #[inline(always)]
    fn leaf_primitives<const AVX2: bool>(
        &self,
        index: usize,
        prims: u32,
        t_max: &mut f32,
        sheared: &mut LazySheared,
        out: &mut BlockHits,
        mut hit: impl FnMut(u32, Option<LaneHit>, &mut f32, &mut LazySheared) -> bool,
    ) -> bool {
        let base = self.nodes[index].primitive_base_idx;
        if !AVX2 || self.leaves.first_block.is_empty() {
            let mut m = prims;
            while m != 0 {
                let bit = 31 - m.leading_zeros();
                m &= !(1 << bit);
                if hit(base + bit, None, t_max, sheared) {
                    return true;
                }
            }
            return false;
        }
        let first = self.leaves.first_block[index] as usize;
        let analytic = self
            .leaves
            .analytic_bits
            .get(index)
            .map_or(0, |s| s & prims);
        for k in (0..3).rev() {
            let lanes = (prims >> (8 * k)) & 0xff;
            if lanes == 0 {
                continue;
            }
            let analytic_lanes = (analytic >> (8 * k)) & 0xff;
            let triangle_lanes = lanes & !analytic_lanes;
            let block = &self.leaves.blocks[first + k];
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 = true only in the traversals that run when
            // `Bvh::node_test` is `Avx2`, which `Bvh::build` and
            // `Bvh::set_node_test` allow only where `avx2_detected()`.
            let triangles = if triangle_lanes == 0 {
                0
            } else {
                unsafe { intersect_block_avx2(block, sheared.get(), *t_max, triangle_lanes, out) }
            };
            #[cfg(not(target_arch = "x86_64"))]
            let triangles = {
                let _ = (block, triangle_lanes, &out);
                unreachable!("AVX2 traversals exist only on x86-64")
            };
            let mut m = triangles | analytic_lanes;
            while m != 0 {
                let lane = 31 - m.leading_zeros();
                m &= !(1 << lane);
                let id = base + 8 * k as u32 + lane;
                let lane_hit = (analytic_lanes >> lane & 1 == 0).then(|| out.lane(lane as usize));
                if hit(id, lane_hit, t_max, sheared) {
                    return true;
                }
            }
        }
        false
    }

    /// The leaf step of a closest-hit walk of `ray`: keeps the closest hit
    /// in `best` and lowers `t_max` to it.
    #[inline(always)]
    fn closest_leaf<'a, const AVX2: bool>(
        &'a self,
        ray: &'a Ray,
        sheared: &'a mut LazySheared<'a>,
        block: &'a mut BlockHits,
        best: &'a mut Option<Hit>,
    ) -> impl FnMut(usize, u32, &mut f32) -> bool + 'a {
        move |index, prims, t_max| {
            self.leaf_primitives::<AVX2>(
                index,
                prims,
                t_max,
                sheared,
                block,
                |id, lane, t_max, sheared| {
                    let h = match lane {
                        Some(l) => l.within(*t_max).then_some(PrimitiveHit { t: l.t, b: l.b }),
                        None => {
                            let r = Ray {
                                t_max: *t_max,
                                ..*ray
                            };
                            self.primitives[id as usize].intersect(&r, sheared)
                        }
                    };
                    if let Some(h) = h {
                        *t_max = h.t;
                        *best = Some(Hit {
                            primitive: id,
                            local: h,
                        });
                    }
                    false
                },
            )
        }
    }

    /// The leaf step of an any-hit walk of `ray`: sets `hit` and ends the
    /// walk at the first hit (t_max never shrinks). Primitive `skip` is
    /// left out.
    #[inline(always)]
    fn any_hit_leaf<'a, const AVX2: bool>(
        &'a self,
        ray: &'a Ray,
        sheared: &'a mut LazySheared<'a>,
        block: &'a mut BlockHits,
        skip: u32,
        hit: &'a mut bool,
    ) -> impl FnMut(usize, u32, &mut f32) -> bool + 'a {
        move |index, prims, t_max| {
            // `skip` is checked per candidate, not per leaf: a leaf's test
            // would cost every shadow ray (a leaf holding the light alone
            // is rare), a candidate's only those near it.
            *hit = self.leaf_primitives::<AVX2>(
                index,
                prims,
                t_max,
                sheared,
                block,
                |id, lane, _, sheared| {
                    id != skip
                        && (lane.is_some()
                            || self.primitives[id as usize]
                                .intersect(ray, sheared)
                                .is_some())
                },
            );
            *hit
        }
    }

    #[inline(always)]
    fn closest<const AVX2: bool>(&self, ray: &Ray, scratch: &mut Scratch) -> Option<Hit> {
        let mut sheared = LazySheared::new(ray)?;
        let node_ray = NodeRay::new(ray)?;
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        self.walk::<AVX2>(
            &node_ray,
            &mut t_max,
            &mut scratch.stack,
            self.closest_leaf::<AVX2>(ray, &mut sheared, &mut scratch.block, &mut best),
        );
        best
    }

    #[inline(always)]
    fn any_hit<const AVX2: bool>(&self, ray: &Ray, skip: u32, scratch: &mut Scratch) -> bool {
        let (Some(mut sheared), Some(node_ray)) = (LazySheared::new(ray), NodeRay::new(ray)) else {
            return false;
        };
        let mut t_max = ray.t_max;
        let mut hit = false;
        self.walk::<AVX2>(
            &node_ray,
            &mut t_max,
            &mut scratch.stack,
            self.any_hit_leaf::<AVX2>(ray, &mut sheared, &mut scratch.block, skip, &mut hit),
        );
        hit
    }
}

/// The traversal stack holds one entry per level; obvhs's holds 32.
const MAX_DEPTH: usize = 30;

/// A traversal's working memory: its stack and a leaf block's results.
/// Both are read only where written first, so a batch of rays shares one
/// (`intersect_each`, a wavefront's shadow rays through
/// `occluded_except_in`) instead of zeroing 448 bytes a ray.
#[derive(Default)]
pub struct Scratch {
    stack: [UVec2; MAX_DEPTH + 2],
    block: BlockHits,
}

/// More box centres than this in one grid cell make a crowd.
const CROWD: usize = 48;

/// Whether more than [`CROWD`] box centres share one cell of a
/// 2^16-per-axis grid over the centres' bounds: the input that makes PLOC
/// build a chain.
fn crowded(aabbs: &[Aabb]) -> bool {
    aabbs.len() > CROWD && maybe_crowded(aabbs) && crowded_exactly(aabbs)
}

/// The bits of [`crowded`]'s count table's index for `n` boxes: about four
/// slots a box, at most 2^22.
fn slot_bits(n: usize) -> u32 {
    (4 * n).next_power_of_two().trailing_zeros().min(22)
}

/// Cell `key`'s slot of a count table of 2^`bits` slots.
fn slot(key: u64, bits: u32) -> usize {
    (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - bits)) as usize
}

/// False where no cell can hold more than [`CROWD`] box centres: the
/// cells are counted in hashed tables of saturating counts, one per core
/// (and per 2^18 boxes at least, so that many cores do not zero and add
/// more table than there are keys), added up. Cells that share a slot only
/// add to its count, so where no slot passes CROWD no cell does, and that
/// is the answer for nearly every scene at a few ms for a million boxes.
/// True (a crowd, or cells that collide) sends [`crowded`] to sorting.
fn maybe_crowded(aabbs: &[Aabb]) -> bool {
    let cell = cell_key(aabbs);
    let bits = slot_bits(aabbs.len());
    let tables = rayon::current_num_threads().min(aabbs.len().div_ceil(1 << 18));
    let chunk = aabbs.len().div_ceil(tables.max(1));
    let counts = aabbs
        .par_chunks(chunk)
        .map(|boxes| {
            let mut table = vec![0u8; 1 << bits];
            for a in boxes {
                let s = &mut table[slot(cell(a), bits)];
                *s = s.saturating_add(1);
            }
            table
        })
        .reduce_with(|mut a, b| {
            a.iter_mut()
                .zip(&b)
                .for_each(|(x, y)| *x = x.saturating_add(*y));
            a
        })
        .unwrap_or_default();
    counts.iter().any(|&c| c as usize > CROWD)
}

/// [`crowded`] by sorting every centre's cell key: a crowd is a long run.
fn crowded_exactly(aabbs: &[Aabb]) -> bool {
    let cell = cell_key(aabbs);
    let mut keys: Vec<u64> = aabbs.par_iter().map(cell).collect();
    keys.par_sort_unstable();
    keys.chunk_by(|a, b| a == b).any(|run| run.len() > CROWD)
}

/// A box's centre's cell of the 2^16-per-axis grid over all centres, as
/// one key.
fn cell_key(aabbs: &[Aabb]) -> impl Fn(&Aabb) -> u64 + Sync {
    let centre = |a: &Aabb| (a.min + a.max) * 0.5;
    let (mut lo, mut hi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
    for a in aabbs {
        lo = lo.min(centre(a));
        hi = hi.max(centre(a));
    }
    let scale = Vec3A::splat(65535.0) / (hi - lo).max(Vec3A::splat(f32::MIN_POSITIVE));
    move |a: &Aabb| {
        let q = ((centre(a) - lo) * scale).clamp(Vec3A::ZERO, Vec3A::splat(65535.0));
        (q.x as u64) << 32 | (q.y as u64) << 16 | q.z as u64
    }
}

/// obvhs's parameters for `preset`.
fn build_params(preset: BvhPreset) -> BvhBuildParams {
    match preset {
        BvhPreset::VeryFast => BvhBuildParams::very_fast_build(),
        BvhPreset::Fast => BvhBuildParams::fast_build(),
        BvhPreset::Medium => BvhBuildParams::medium_build(),
        BvhPreset::Slow => BvhBuildParams::slow_build(),
    }
}

/// obvhs's `build_cwbvh` with the wide conversion done on every core
/// ([`collapse`], the same tree), its stages timed into `stages` (PLOC,
/// reinsertion, the wide conversion).
fn ploc_tree(aabbs: &[Aabb], params: BvhBuildParams, stages: &mut [f64; 3]) -> WideTree {
    let mut lap = std::time::Instant::now();
    let mut split = || {
        let now = std::time::Instant::now();
        let s = (now - lap).as_secs_f64();
        lap = now;
        s
    };
    let mut bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
        params.ploc_search_distance,
        aabbs,
        (0..aabbs.len() as u32).collect(),
        params.sort_precision,
        params.search_depth_threshold,
    );
    stages[0] = split();
    ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
    stages[1] = split();
    let tree = collapse(&bvh2);
    stages[2] = split();
    tree
}

/// Whether the boxes cover the scene's bounds more than 256 times over
/// on average (by surface area), with enough of them for a quadratic
/// build to matter: the input on which PLOC's passes merge few pairs.
/// Meshes of any density cover their bounds a few times over.
fn overlapping(aabbs: &[Aabb]) -> bool {
    if aabbs.len() <= 4096 {
        return false;
    }
    let mut bounds = Aabb::empty();
    let mut total = 0.0f64;
    for a in aabbs {
        bounds = bounds.union(a);
        total += a.half_area() as f64;
    }
    total > 256.0 * bounds.half_area() as f64
}

/// A binary tree by object median along the longest axis of the centres
/// (ties broken by index, so coincident boxes split evenly), collapsed
/// into the wide tree. Depth ~log2(n), whatever the input.
fn median_split_tree(aabbs: &[Aabb]) -> WideTree {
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
    collapse(&bvh2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Boxes around random centres in the unit cube, with `crowd` more
    /// whose centres share one point.
    fn boxes(n: usize, crowd: usize, seed: u64) -> Vec<Aabb> {
        let mut state = seed;
        let mut unit = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut out: Vec<Aabb> = (0..n)
            .map(|_| {
                let c = Vec3A::new(unit(), unit(), unit());
                Aabb::new(c - 0.001, c + 0.001)
            })
            .collect();
        let c = Vec3A::splat(0.5);
        out.extend((0..crowd).map(|k| Aabb::new(c - 0.001 * k as f32, c + 0.001 * k as f32)));
        out
    }

    #[test]
    fn the_hashed_count_finds_a_crowd_exactly_where_sorting_does() {
        for (n, crowd, seed) in [
            (200_000, 0, 1),
            (200_000, CROWD, 2),
            (200_000, CROWD + 1, 3),
            (1_000, CROWD + 1, 4),
            (60, 0, 5),
            (0, CROWD + 1, 6),
            (0, CROWD, 7),
        ] {
            let aabbs = boxes(n, crowd, seed);
            let exact = crowded_exactly(&aabbs);
            assert_eq!(exact, crowd > CROWD, "{n} boxes, a crowd of {crowd}");
            assert_eq!(crowded(&aabbs), exact, "{n} boxes, a crowd of {crowd}");
        }
    }

    #[test]
    fn cells_that_share_a_slot_are_not_taken_for_a_crowd() {
        // Two boxes fix the centres' bounds to the unit cube, so a centre
        // at grid point g / 65535 is in cell g; pick CROWD + 1 distinct
        // cells whose keys share one slot of the table for the whole input.
        let n = CROWD + 3;
        let bits = slot_bits(n);
        let at = |g: [u64; 3]| {
            let c = Vec3A::new(g[0] as f32, g[1] as f32, g[2] as f32) / 65535.0;
            Aabb::new(c, c)
        };
        let mut aabbs = vec![at([0, 0, 0]), at([65535; 3])];
        let key = |g: [u64; 3]| g[0] << 32 | g[1] << 16 | g[2];
        let target = slot(key([7, 7, 7]), bits);
        let mut g = 0u64;
        while aabbs.len() < n {
            g += 1;
            let cell = [g % 251 + 3, g / 251 % 251 + 3, g / 63001 + 3];
            if slot(key(cell), bits) == target {
                aabbs.push(at(cell));
            }
        }
        // The cells are the ones meant (the grid as `crowded` computes it).
        let cell = cell_key(&aabbs);
        let mut keys: Vec<u64> = aabbs[2..].iter().map(&cell).collect();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), CROWD + 1, "distinct cells");
        assert!(keys.iter().all(|&k| slot(k, bits) == target));
        assert!(maybe_crowded(&aabbs), "the counts alone cannot tell");
        assert!(!crowded_exactly(&aabbs));
        assert!(!crowded(&aabbs));
    }
}
