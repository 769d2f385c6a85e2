//! The binary tree collapsed into the traversal's 8-wide one, in parallel.
//!
//! The cost model is Ylitie, Karras and Laine's ("Efficient Incoherent Ray
//! Traversal on GPUs Through Compressed Wide BVHs", HPG 2017, §4.1), as
//! obvhs applies it: for each binary node and each j = 0..6, the least
//! cost of representing its subtree as at most j + 1 children of one wide
//! node, where a child is a leaf of at most three primitives (cost 0.3 ×
//! primitives × area) or a wide node of its own (its area plus the cost of
//! its children). Children are then given slots by the direction from the
//! node's centre to theirs, so that a ray's octant orders them near to
//! far. The result is obvhs's `bvh2_to_cwbvh` tree link for link, node
//! order and primitive order included (the tests compare them), built on
//! every core: obvhs's conversion is one recursion on one core, more than
//! half of the whole build on a mesh of a million triangles
//! (docs/performance.md, "BVH build").

use super::node::NodeLinks;
use crate::prefetch::prefetch;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::Bvh2;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU16, AtomicU32, Ordering::Relaxed};

/// A primitive test's cost against a node test's (obvhs's constant: the
/// tree is to be obvhs's).
const PRIMITIVE_COST: f32 = 0.3;
/// At most this many primitives in a leaf child (three unary bits).
const LEAF_PRIMITIVES: u32 = 3;
/// The binary tree's levels whose two subtrees are costed in parallel.
const PARALLEL_COST_LEVELS: usize = 12;
/// The wide tree's levels whose children are emitted in parallel.
const PARALLEL_EMIT_LEVELS: usize = 2;

const LEAF: u8 = 0;
const INTERNAL: u8 = 1;
const DISTRIBUTE: u8 = 2;
const NONE: u32 = u32::MAX;
/// A node not written yet.
const UNSET: NodeLinks = NodeLinks {
    meta: [0; 8],
    child_base_idx: 0,
    primitive_base_idx: 0,
    imask: 0,
};

/// One entry of the cost table: the cost, and the choice: its kind, the
/// split of subtrees between the two children (left k, right k′) and the
/// kinds of the children's entries k and k′ (so that collecting a wide
/// node's children need not read theirs); with the subtree's primitives
/// (at most LEAF_PRIMITIVES + 1: all a leaf needs to know), the same in
/// every entry of a node.
#[derive(Clone, Copy)]
struct Entry {
    cost: f32,
    choice: u16,
    primitives: u16,
}

impl Entry {
    fn new(cost: f32, kind: u8, split: [(u32, u8); 2], primitives: u32) -> Self {
        let [(left, left_kind), (right, right_kind)] = split;
        Entry {
            cost,
            choice: (right_kind as u16) << 10
                | (left_kind as u16) << 8
                | (right as u16) << 5
                | (left as u16) << 2
                | kind as u16,
            primitives: primitives.min(LEAF_PRIMITIVES + 1) as u16,
        }
    }
    fn kind(self) -> u8 {
        (self.choice & 3) as u8
    }
    /// The left child's share and the kind of its entry for it.
    fn left(self) -> (u32, u8) {
        ((self.choice >> 2) as u32 & 7, (self.choice >> 8) as u8 & 3)
    }
    fn right(self) -> (u32, u8) {
        ((self.choice >> 5) as u32 & 7, (self.choice >> 10) as u8 & 3)
    }
}

/// A node's seven entries in 44 bytes. Atomics only so that the two
/// halves of the tree can be costed at once: each node is written once,
/// before anything reads it (a node after its children), and relaxed
/// loads and stores are plain moves.
#[derive(Default)]
struct NodeCosts {
    cost: [AtomicU32; 7],
    choice: [AtomicU16; 7],
    primitives: AtomicU16,
}

impl NodeCosts {
    fn get(&self, j: u32) -> Entry {
        Entry {
            cost: f32::from_bits(self.cost[j as usize].load(Relaxed)),
            choice: self.choice[j as usize].load(Relaxed),
            primitives: self.primitives.load(Relaxed),
        }
    }
    fn set(&self, entries: &[Entry; 7]) {
        for (j, e) in entries.iter().enumerate() {
            self.cost[j].store(e.cost.to_bits(), Relaxed);
            self.choice[j].store(e.choice, Relaxed);
        }
        self.primitives.store(entries[0].primitives, Relaxed);
    }
}

/// The 8-wide tree (or, while it is emitted, one of its subtrees, indices
/// relative to its own start): links in node order (the root first), the
/// input's primitive indices in leaf order, and the number of levels.
pub struct WideTree {
    pub links: Vec<NodeLinks>,
    pub primitive_indices: Vec<u32>,
    pub depth: usize,
}

struct Collapse<'a> {
    bvh2: &'a Bvh2,
    /// Seven entries per internal binary node, at half its first child's
    /// index (the pairs of children are disjoint, so no two internal nodes
    /// share a slot). A leaf's entries follow from the leaf alone
    /// ([`leaf_entry`]) and are not stored: half the nodes are leaves.
    table: Vec<NodeCosts>,
}

/// A leaf's entry, the same for every j: its primitives' cost.
fn leaf_entry(node: &Bvh2Node) -> Entry {
    let cost = node.aabb.half_area() * node.prim_count as f32 * PRIMITIVE_COST;
    Entry::new(cost, LEAF, [(0, LEAF); 2], node.prim_count)
}

/// `bvh2` (leaves of one primitive or more, every inner node's children
/// at `first_index` and `first_index + 1`) as an 8-wide tree.
pub fn collapse(bvh2: &Bvh2) -> WideTree {
    if bvh2.nodes.is_empty() {
        return WideTree {
            links: Vec::new(),
            primitive_indices: Vec::new(),
            depth: 0,
        };
    }
    let table = (0..bvh2.nodes.len() / 2 + 1)
        .into_par_iter()
        .map(|_| Default::default())
        .collect();
    let c = Collapse { bvh2, table };
    c.cost(0, 0);
    c.emit(0, 1)
}

impl Collapse<'_> {
    /// The seven entries of `n`.
    fn entries(&self, n: u32) -> [Entry; 7] {
        let node = &self.bvh2.nodes[n as usize];
        if node.prim_count != 0 {
            return [leaf_entry(node); 7];
        }
        let costs = &self.table[node.first_index as usize / 2];
        std::array::from_fn(|k| costs.get(k as u32))
    }

    /// Fills the table for the subtree under `n`, children before parents.
    fn cost(&self, n: u32, level: usize) {
        let node = &self.bvh2.nodes[n as usize];
        if node.prim_count == 0 && level < PARALLEL_COST_LEVELS {
            let first = node.first_index;
            rayon::join(
                || self.cost(first, level + 1),
                || self.cost(first + 1, level + 1),
            );
            self.fill(n);
            return;
        }
        // Post-order without recursion: a deep binary tree cannot run a
        // worker's stack out.
        let mut stack = vec![(n, false)];
        while let Some((m, ready)) = stack.pop() {
            let node = &self.bvh2.nodes[m as usize];
            if node.prim_count != 0 || ready {
                self.fill(m);
            } else {
                stack.push((m, true));
                stack.push((node.first_index + 1, false));
                stack.push((node.first_index, false));
            }
        }
    }

    /// The seven entries of internal node `n` (a leaf's are not stored), its
    /// children's being filled.
    fn fill(&self, n: u32) {
        let node = &self.bvh2.nodes[n as usize];
        if node.prim_count != 0 {
            return;
        }
        let area = node.aabb.half_area();
        let out = &self.table[node.first_index as usize / 2];
        let (l, r) = (node.first_index, node.first_index + 1);
        let left = self.entries(l);
        let right = self.entries(r);
        let primitives = (left[0].primitives + right[0].primitives) as u32;
        let split =
            |k: usize, k2: usize| [(k as u32, left[k].kind()), (k2 as u32, right[k2].kind())];
        // j = 0: this node is one child of its wide parent, a leaf or a
        // wide node whose eight children the two subtrees share.
        let (mut share, mut best) = (0, f32::INFINITY);
        for k in 0..7 {
            let c = left[k].cost + right[6 - k].cost;
            if c < best {
                (share, best) = (k, c);
            }
        }
        let internal = best + area;
        let leaf = if primitives <= LEAF_PRIMITIVES {
            primitives as f32 * area * PRIMITIVE_COST
        } else {
            f32::INFINITY
        };
        let mut entries = [if leaf < internal {
            Entry::new(leaf, LEAF, split(share, 6 - share), primitives)
        } else {
            Entry::new(internal, INTERNAL, split(share, 6 - share), primitives)
        }; 7];
        // j ≥ 1: up to j + 1 children of the parent's wide node, shared
        // between the two subtrees, or as many as j - 1 allows.
        for j in 1..7 {
            let mut best = entries[j - 1].cost;
            let mut choice = None;
            for k in 0..j {
                let c = left[k].cost + right[j - 1 - k].cost;
                if c < best {
                    best = c;
                    choice = Some(k);
                }
            }
            entries[j] = match choice {
                Some(k) => Entry::new(best, DISTRIBUTE, split(k, j - 1 - k), primitives),
                None => entries[j - 1],
            };
        }
        out.set(&entries);
    }

    /// The children of `n`'s wide node and whether each is a leaf: the
    /// subtrees its entry `j` hands out, followed through every node that
    /// distributes its share.
    fn gather(&self, n: u32, j: u32, out: &mut [(u32, bool); 8], count: &mut usize) {
        let node = &self.bvh2.nodes[n as usize];
        if node.prim_count != 0 {
            out[*count] = (n, true);
            *count += 1;
            return;
        }
        let e = self.entries(n)[j as usize];
        for (child, (k, kind)) in [
            (node.first_index, e.left()),
            (node.first_index + 1, e.right()),
        ] {
            if kind == DISTRIBUTE {
                self.gather(child, k, out, count);
            } else {
                out[*count] = (child, kind == LEAF);
                *count += 1;
            }
        }
    }

    /// The children in their slots: slot s holds the child whose centre
    /// lies furthest along direction s (the signs of its three bits) from
    /// the node's centre, taken greedily cheapest first (the paper's
    /// auction is barely better).
    fn slots(&self, n: u32, children: &[(u32, bool); 8], count: usize) -> [(u32, bool); 8] {
        let centre = self.bvh2.nodes[n as usize].aabb.center();
        let mut cost = [[f32::MAX; 8]; 8];
        for (c, row) in cost.iter_mut().enumerate().take(count) {
            let v = self.bvh2.nodes[children[c].0 as usize].aabb.center() - centre;
            for (s, x) in row.iter_mut().enumerate() {
                *x = direction(s).dot(v);
            }
        }
        // Each (child, slot) pair as one key that orders by cost, then by
        // scan order (child, then slot): the least key among the pairs
        // whose child and slot are both free is the greedy's next pick,
        // the first-found cheapest of a scan (a cost of f32::MAX or NaN is
        // never picked, as a scan's `cost < best` from f32::MAX never
        // takes it; -0 and +0 tie, as they compare equal).
        let mut keys = [u64::MAX; 64];
        for (c, row) in cost.iter().enumerate().take(count) {
            for (s, &x) in row.iter().enumerate() {
                if x < f32::MAX {
                    let bits = (x + 0.0).to_bits();
                    let ordered = if bits >> 31 == 1 {
                        !bits
                    } else {
                        bits | 1 << 31
                    };
                    keys[8 * c + s] = u64::from(ordered) << 32 | (8 * c + s) as u64;
                }
            }
        }
        let mut slot_of = [usize::MAX; 8];
        for _ in 0..count {
            let least = keys.iter().copied().min().unwrap_or(u64::MAX);
            if least == u64::MAX {
                break;
            }
            let (c, s) = ((least as usize & 63) / 8, least as usize & 7);
            slot_of[c] = s;
            keys[8 * c..8 * c + 8].fill(u64::MAX);
            for r in 0..count {
                keys[8 * r + s] = u64::MAX;
            }
        }
        let mut slots = [(NONE, false); 8];
        for c in 0..count {
            slots[slot_of[c]] = children[c];
        }
        slots
    }

    /// The input's primitives under `n`, left to right.
    fn push_primitives(&self, n: u32, out: &mut Vec<u32>) -> u32 {
        let node = &self.bvh2.nodes[n as usize];
        if node.prim_count != 0 {
            let first = node.first_index as usize;
            out.extend_from_slice(
                &self.bvh2.primitive_indices[first..first + node.prim_count as usize],
            );
            return node.prim_count;
        }
        self.push_primitives(node.first_index, out)
            + self.push_primitives(node.first_index + 1, out)
    }

    /// `n`'s wide node, its leaf children's primitives appended to
    /// `primitives` and room for its internal children appended to
    /// `links`; returns the node and those children in slot order.
    fn node(
        &self,
        n: u32,
        links: &mut Vec<NodeLinks>,
        primitives: &mut Vec<u32>,
    ) -> (NodeLinks, [u32; 8], usize) {
        let (mut children, mut count) = ([(NONE, false); 8], 0);
        self.gather(n, 0, &mut children, &mut count);
        let slots = self.slots(n, &children, count);
        let mut node = NodeLinks {
            meta: [0; 8],
            child_base_idx: links.len() as u32,
            primitive_base_idx: primitives.len() as u32,
            imask: 0,
        };
        let (mut internal, mut inner) = ([NONE; 8], 0);
        for (i, &(c, leaf)) in slots.iter().enumerate() {
            if c == NONE {
                continue;
            }
            if leaf {
                let offset = primitives.len() as u32 - node.primitive_base_idx;
                let count = self.push_primitives(c, primitives);
                debug_assert!(count <= LEAF_PRIMITIVES && offset + count <= 24);
                node.meta[i] = offset as u8 | (((1u8 << count) - 1) << 5);
            } else {
                node.imask |= 1 << i;
                node.meta[i] = (24 + i as u8) | 0b0010_0000;
                internal[inner] = c;
                inner += 1;
            }
        }
        links.resize(links.len() + inner, node);
        (node, internal, inner)
    }

    /// `n`'s wide subtree, in obvhs's order: a node's internal children
    /// together, then each one's descendants in turn.
    fn emit(&self, n: u32, level: usize) -> WideTree {
        let mut links = vec![UNSET];
        let mut primitives = Vec::new();
        if level > PARALLEL_EMIT_LEVELS {
            let depth = self.emit_into(n, 0, &mut links, &mut primitives, 1);
            return WideTree {
                links,
                primitive_indices: primitives,
                depth,
            };
        }
        let (node, internal, inner) = self.node(n, &mut links, &mut primitives);
        links[0] = node;
        let subtrees: Vec<WideTree> = internal[..inner]
            .par_iter()
            .map(|&c| self.emit(c, level + 1))
            .collect();
        let mut depth = 1;
        for (k, sub) in subtrees.into_iter().enumerate() {
            // The child's own node goes to its slot among the children,
            // its descendants after everything before them.
            let (at, base) = (links.len() as u32, primitives.len() as u32);
            let shift = |mut l: NodeLinks| {
                l.child_base_idx = l.child_base_idx + at - 1;
                l.primitive_base_idx += base;
                l
            };
            links[node.child_base_idx as usize + k] = shift(sub.links[0]);
            links.extend(sub.links[1..].iter().map(|&l| shift(l)));
            primitives.extend(sub.primitive_indices);
            depth = depth.max(1 + sub.depth);
        }
        WideTree {
            links,
            primitive_indices: primitives,
            depth,
        }
    }

    /// `n`'s wide subtree written in place, its node at `links[at]`; returns
    /// its levels.
    fn emit_into(
        &self,
        n: u32,
        at: usize,
        links: &mut Vec<NodeLinks>,
        primitives: &mut Vec<u32>,
        depth: usize,
    ) -> usize {
        let (node, internal, inner) = self.node(n, links, primitives);
        links[at] = node;
        // What each child's gather reads first: its entries and its
        // children, all at once rather than one miss after another.
        for &c in &internal[..inner] {
            let first = self.bvh2.nodes[c as usize].first_index as usize;
            prefetch(&self.table[first / 2]);
            prefetch(&self.bvh2.nodes[first]);
            prefetch(&self.bvh2.nodes[first + 1]);
        }
        let mut deepest = depth;
        for (k, &c) in internal[..inner].iter().enumerate() {
            let d = self.emit_into(
                c,
                node.child_base_idx as usize + k,
                links,
                primitives,
                depth + 1,
            );
            deepest = deepest.max(d);
        }
        deepest
    }
}

/// Direction s: the signs of x, y and z are bits 2, 1 and 0 (set: −).
fn direction(s: usize) -> glam::Vec3A {
    let sign = |bit: usize| if s & bit != 0 { -1.0 } else { 1.0 };
    glam::Vec3A::new(sign(4), sign(2), sign(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::cwbvh::CwBvh;

    /// obvhs's tree as links, in its node order.
    fn cwbvh_links(cwbvh: &CwBvh) -> Vec<NodeLinks> {
        cwbvh
            .nodes
            .iter()
            .map(|n| NodeLinks {
                meta: n.child_meta,
                child_base_idx: n.child_base_idx,
                primitive_base_idx: n.primitive_base_idx,
                imask: n.imask,
            })
            .collect()
    }
    use glam::Vec3A;
    use obvhs::aabb::Aabb;
    use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
    use obvhs::ploc::{PlocBuilder, PlocSearchDistance, SortPrecision};

    fn boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut s = seed;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let c = Vec3A::new(next(), next(), next()) * 100.0;
                let e = Vec3A::new(next(), next(), next()) * 2.0;
                Aabb::new(c, c + e)
            })
            .collect()
    }

    fn ploc(aabbs: &[Aabb]) -> Bvh2 {
        PlocBuilder::with_capacity(aabbs.len()).build(
            PlocSearchDistance::Medium,
            aabbs,
            (0..aabbs.len() as u32).collect(),
            SortPrecision::U64,
            3,
        )
    }

    fn assert_same_as_obvhs(bvh2: &Bvh2) {
        let ours = collapse(bvh2);
        let theirs = bvh2_to_cwbvh(bvh2, 3, true, false);
        assert_eq!(ours.primitive_indices, theirs.primitive_indices);
        assert_eq!(ours.links, cwbvh_links(&theirs));
        let depth = crate::accel::node::tree_depth(&ours.links, bvh2.primitive_indices.len(), 64);
        assert_eq!(Some(ours.depth), depth);
    }

    #[test]
    fn the_tree_is_obvhs_tree_link_for_link() {
        for (n, seed) in [(1, 1), (2, 2), (9, 3), (100, 4), (5000, 5), (60_000, 6)] {
            assert_same_as_obvhs(&ploc(&boxes(n, seed)));
        }
    }

    #[test]
    fn flat_and_coincident_boxes_collapse_as_obvhs_does() {
        // Equal costs everywhere: ties must be broken as obvhs breaks them.
        let mut flat = boxes(3000, 7);
        for b in &mut flat {
            b.max.y = b.min.y;
        }
        assert_same_as_obvhs(&ploc(&flat));
        let same = vec![Aabb::new(Vec3A::ZERO, Vec3A::ONE); 40];
        assert_same_as_obvhs(&ploc(&same));
    }
}
