//! obvhs's compressed wide BVH (CWBVH) over our primitives, which are
//! reordered once into the BVH's leaf order so that the id a traversal
//! reports indexes them directly.

use crate::geometry::primitive::{Primitive, PrimitiveHit};
use crate::geometry::triangle::ShearedRay;
use crate::geometry::Ray;
use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::RayHit;
use obvhs::BvhBuildParams;
use std::time::Duration;

pub struct Bvh {
    cwbvh: CwBvh,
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
    /// Levels of nodes from the root to the deepest (1 for a lone root).
    pub depth: usize,
    pub primitives: usize,
    pub bytes: usize,
}

fn to_obvhs(ray: &Ray) -> obvhs::ray::Ray {
    obvhs::ray::Ray::new(
        Vec3A::from(ray.origin),
        Vec3A::from(ray.direction),
        0.0,
        ray.t_max,
    )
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
            depth: self.depth(),
            primitives: self.primitives.len(),
            bytes: self.cwbvh.nodes.len() * std::mem::size_of::<obvhs::cwbvh::node::CwBvhNode>()
                + self.primitives.len() * std::mem::size_of::<Primitive>(),
        }
    }

    /// Depth of the node tree: a node's inner children are the
    /// `imask.count_ones()` nodes from `child_base_idx` on.
    pub fn depth(&self) -> usize {
        let nodes = &self.cwbvh.nodes;
        if nodes.is_empty() {
            return 0;
        }
        let mut depth = 0;
        let mut level = vec![0usize];
        while !level.is_empty() && depth <= nodes.len() {
            depth += 1;
            level = level
                .iter()
                .flat_map(|&n| {
                    let node = &nodes[n];
                    let base = node.child_base_idx as usize;
                    (base..base + node.imask.count_ones() as usize).filter(|&c| c < nodes.len())
                })
                .collect();
        }
        depth
    }

    /// The closest hit in (0, ray.t_max).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if self.primitives.is_empty() {
            return None;
        }
        let sheared = ShearedRay::new(ray)?;
        let mut best: Option<Hit> = None;
        let mut ray_hit = RayHit::none();
        let mut r = *ray;
        self.cwbvh
            .ray_traverse(to_obvhs(ray), &mut ray_hit, |_, id| {
                match self.primitives[id].intersect(&r, &sheared) {
                    Some(h) => {
                        r.t_max = h.t;
                        best = Some(Hit {
                            primitive: id as u32,
                            local: h,
                        });
                        h.t
                    }
                    None => f32::INFINITY,
                }
            });
        best
    }

    /// True if anything lies in (0, ray.t_max): stops at the first hit.
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.primitives.is_empty() {
            return false;
        }
        let Some(sheared) = ShearedRay::new(ray) else {
            return false;
        };
        !self.cwbvh.ray_traverse_miss(to_obvhs(ray), |_, id| {
            match self.primitives[id].intersect(ray, &sheared) {
                Some(h) => h.t,
                None => f32::INFINITY,
            }
        })
    }
}
