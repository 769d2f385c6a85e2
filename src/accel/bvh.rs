//! obvhs's compressed wide BVH (CWBVH) over our primitives, which are
//! reordered once into the BVH's leaf order so that the id a traversal
//! reports indexes them directly.
//!
//! obvhs builds the tree; the traversal is obvhs's `traverse!` loop with
//! our own node test ([`NodeRay::intersect_node`]). obvhs's test clamps a
//! box's near distance to an absolute 1e-4 (so boxes wholly within 1e-4
//! of a ray's origin are never entered), replaces direction components
//! below `f32::EPSILON` by `EPSILON` when it inverts them (so a ray that
//! runs nearly parallel to a slab for a long way leaves it too early), and
//! culls every box for a direction component of −0.0 (it orders the slab
//! planes by `d < 0` but inverts −0 to a negative number). Ours has no
//! absolute epsilon, keeps the true inverse (clamped only where it would
//! overflow), treats −0 as +0, and widens each slab interval by a bound on
//! the rounding error of the test and of the quantized child boxes, so no
//! box that the exact ray segment touches is culled. See docs/robustness.md.

use crate::geometry::primitive::{Primitive, PrimitiveHit};
use crate::geometry::ray::gamma;
use crate::geometry::triangle::ShearedRay;
use crate::geometry::Ray;
use glam::{UVec2, Vec3A, Vec4};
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
    pub primitives: usize,
    pub bytes: usize,
}

/// Inverse direction components are clamped to this magnitude (reached only
/// for components below 1e-30, where the clamp moves the ray by less than
/// 1e-30 per unit of distance). It keeps every product in the node test
/// finite for coordinates up to ~1e7, so no NaN can arise from 0 × ∞.
const INV_MAX: f32 = 1e30;

/// Relative error bound of the node test: the slab distances
/// `q·(e·inv) + (p − o)·inv` (five roundings with the inverse), the
/// builder's quantization of the child boxes (one rounding of
/// `child − p` before the floor/ceil, and the 255-step clamp of an extent
/// rounded by `log2`), with margin.
const NODE_GAMMA: f32 = gamma(12);

/// The ray as the node test needs it.
#[derive(Clone, Copy, Debug)]
pub struct NodeRay {
    origin: Vec3A,
    /// Canonical direction (−0 replaced by +0), for the child order.
    direction: Vec3A,
    inv: Vec3A,
    neg: [bool; 3],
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

    /// The children of `node` whose boxes the ray meets in [0, t_max], as
    /// obvhs's hit mask (`CwBvhNode::intersect_ray`'s contract).
    #[inline(always)]
    pub fn intersect_node(&self, node: &CwBvhNode, t_max: f32, oct_inv4: u32) -> u32 {
        let ext = node.compute_extent();
        let po = Vec3A::from(node.p) - self.origin;
        // Slab distance of child plane q on axis i: q·a_i + b_i.
        let a = ext * self.inv;
        let b = po * self.inv;
        // Bound on its error, the same for every plane of the node: the
        // largest coordinate the computation sees, in t units per axis.
        let m = (po.abs() + ext * 255.0).max_element();
        let err = (m * NODE_GAMMA) * self.inv.abs();
        let b_near = b - err;
        let b_far = b + err;
        let t_max = t_max * (1.0 + 2.0 * NODE_GAMMA);

        let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
        let mut hit_mask = 0u32;
        #[inline(always)]
        fn q4(v: &[u8; 8], i: usize) -> Vec4 {
            Vec4::new(
                v[4 * i] as f32,
                v[4 * i + 1] as f32,
                v[4 * i + 2] as f32,
                v[4 * i + 3] as f32,
            )
        }
        #[inline(always)]
        fn slab(lo: Vec4, hi: Vec4, neg: bool, a: f32, b_near: f32, b_far: f32) -> (Vec4, Vec4) {
            let (near, far) = if neg { (hi, lo) } else { (lo, hi) };
            (
                near * Vec4::splat(a) + Vec4::splat(b_near),
                far * Vec4::splat(a) + Vec4::splat(b_far),
            )
        }
        for i in 0..2 {
            let (nx, fx) = slab(
                q4(&node.child_min_x, i),
                q4(&node.child_max_x, i),
                self.neg[0],
                a.x,
                b_near.x,
                b_far.x,
            );
            let (ny, fy) = slab(
                q4(&node.child_min_y, i),
                q4(&node.child_max_y, i),
                self.neg[1],
                a.y,
                b_near.y,
                b_far.y,
            );
            let (nz, fz) = slab(
                q4(&node.child_min_z, i),
                q4(&node.child_max_z, i),
                self.neg[2],
                a.z,
                b_near.z,
                b_far.z,
            );
            let t0 = nx.max(ny).max(nz).max(Vec4::ZERO);
            let t1 = fx.min(fy).min(fz).min(Vec4::splat(t_max));
            let mask = t0.cmple(t1).bitmask();
            for j in 0..4 {
                if mask & (1 << j) != 0 {
                    let child = i * 4 + j;
                    hit_mask |=
                        extract_byte64(child_bits8, child) << extract_byte64(bit_index8, child);
                }
            }
        }
        hit_mask
    }
}

impl Bvh {
    pub fn build(primitives: Vec<Primitive>) -> Self {
        if primitives.is_empty() {
            return Bvh {
                cwbvh: CwBvh::default(),
                primitives,
            };
        }
        let aabbs: Vec<Aabb> = primitives
            .iter()
            .map(|p| {
                let (lo, hi) = p.bounds();
                Aabb::new(Vec3A::from(lo), Vec3A::from(hi))
            })
            .collect();
        let cwbvh = build_cwbvh(
            &aabbs,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let ordered = cwbvh
            .primitive_indices
            .iter()
            .map(|&i| primitives[i as usize])
            .collect();
        Bvh {
            cwbvh,
            primitives: ordered,
        }
    }

    pub fn stats(&self) -> BvhStats {
        BvhStats {
            nodes: self.cwbvh.nodes.len(),
            primitives: self.primitives.len(),
            bytes: self.cwbvh.nodes.len() * std::mem::size_of::<CwBvhNode>()
                + self.primitives.len() * std::mem::size_of::<Primitive>(),
        }
    }

    /// The closest hit in (0, ray.t_max).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if self.cwbvh.nodes.is_empty() {
            return None;
        }
        let sheared = ShearedRay::new(ray)?;
        let node_ray = NodeRay::new(ray)?;
        let mut best: Option<Hit> = None;
        let mut r = *ray;
        let mut state = self.cwbvh.new_traversal(node_ray.direction);
        let mut node;
        obvhs::traverse!(
            self.cwbvh,
            node,
            state,
            node_ray.intersect_node(node, r.t_max, state.oct_inv4),
            {
                let id = state.primitive_id as usize;
                if let Some(h) = self.primitives[id].intersect(&r, &sheared) {
                    r.t_max = h.t;
                    best = Some(Hit {
                        primitive: id as u32,
                        local: h,
                    });
                }
            }
        );
        best
    }

    /// True if anything lies in (0, ray.t_max): stops at the first hit.
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.cwbvh.nodes.is_empty() {
            return false;
        }
        let (Some(sheared), Some(node_ray)) = (ShearedRay::new(ray), NodeRay::new(ray)) else {
            return false;
        };
        let mut state = self.cwbvh.new_traversal(node_ray.direction);
        let mut node;
        let mut hit = false;
        'outer: {
            obvhs::traverse!(
                self.cwbvh,
                node,
                state,
                node_ray.intersect_node(node, ray.t_max, state.oct_inv4),
                {
                    if self.primitives[state.primitive_id as usize]
                        .intersect(ray, &sheared)
                        .is_some()
                    {
                        hit = true;
                        break 'outer;
                    }
                }
            );
        }
        hit
    }
}
