//! The path tracer over a batch of paths at once (a wavefront): every live
//! path's next ray is traced, then every path's vertex is shaded, then
//! every shadow ray is traced, bounce after bounce, until no path is left.
//!
//! Each path takes the same steps, with the same random numbers, as
//! [`li`](super::path::li) takes them one path at a time (both run
//! [`PathState::begin_vertex`], then [`PathState::finish_vertex`] or, for a
//! diffuse or rough conductor vertex here, its eight-lane twin in
//! [`bsdf_lanes`](super::bsdf_lanes)), so the
//! radiance is the same to the bit; only the order in which rays meet the
//! BVH and the shading changes. Each phase is one tight loop over the batch
//! instead of the whole path loop per ray (docs/performance.md,
//! "The wavefront and SIMD lanes").

use super::bsdf_lanes::{ConductorLanes, DiffuseLanes, LaneKernel};
use super::path::{PathState, ShadowTest};
use super::RayCounts;
use crate::accel::{Hit, Scratch};
use crate::world::Scene;

/// A batch of paths and the scratch space for tracing it; each render
/// thread keeps one and reuses it batch after batch instead of allocating
/// its buffers anew.
#[derive(Default)]
pub struct Wavefront {
    pub paths: Vec<PathState>,
    active: Vec<u32>,
    hits: Vec<Option<Hit>>,
    shadows: Vec<(u32, ShadowTest)>,
    /// Whether each path (by index) goes on after this bounce.
    live: Vec<bool>,
    /// Diffuse and rough conductor vertices waiting to be finished eight
    /// at a time.
    diffuse: DiffuseLanes,
    conductor: ConductorLanes,
    /// The shadow rays' traversal memory.
    scratch: Scratch,
}

impl Wavefront {
    /// Which code finishes diffuse and rough conductor vertices (tests
    /// compare them).
    pub fn set_lane_kernel(&mut self, kernel: LaneKernel) {
        self.diffuse.set_kernel(kernel);
        self.conductor.set_kernel(kernel);
    }

    /// Vertices finished in lanes so far (diffuse, conductor).
    pub fn lane_counts(&self) -> (u64, u64) {
        (self.diffuse.shaded(), self.conductor.shaded())
    }

    pub fn clear(&mut self) {
        self.paths.clear();
    }

    /// Trace every path in `paths` to its end; each one's radiance is then
    /// its `result`.
    pub fn run(&mut self, scene: &Scene, counts: &mut RayCounts) {
        self.active.clear();
        self.active.extend(0..self.paths.len() as u32);
        self.live.clear();
        self.live.resize(self.paths.len(), false);
        let rr_depth = scene.settings.rr_depth;
        while !self.active.is_empty() {
            self.trace(scene);
            self.shadows.clear();
            for k in 0..self.active.len() {
                let i = self.active[k];
                let path = &mut self.paths[i as usize];
                let si = self.hits[k]
                    .as_ref()
                    .map(|h| scene.interaction_for(&path.ray, h, path.rd.is_some()));
                let Some(sh) = path.begin_vertex(scene, si, counts) else {
                    self.live[i as usize] = false;
                    continue;
                };
                let in_lanes = self.diffuse.push(i, path, &sh, rr_depth)
                    || self.conductor.push(i, path, &sh, rr_depth);
                if !in_lanes {
                    let (shadow, more) = path.finish_vertex(scene, &sh, counts);
                    if let Some(st) = shadow {
                        self.shadows.push((i, st));
                    }
                    self.live[i as usize] = more;
                }
                self.finish_lanes(counts, false);
            }
            self.finish_lanes(counts, true);
            let live = &self.live;
            self.active.retain(|&i| live[i as usize]);
            // A path has at most one shadow test a bounce, and it is added
            // before the path's next vertex, as `li` adds it.
            for (i, st) in &self.shadows {
                self.paths[*i as usize].add_if_unoccluded_in(scene, st, &mut self.scratch);
            }
        }
    }

    /// Finish the diffuse and conductor lanes that are full (with
    /// `partial`, those that hold any vertex).
    fn finish_lanes(&mut self, counts: &mut RayCounts, partial: bool) {
        if self.diffuse.is_full() || (partial && !self.diffuse.is_empty()) {
            self.diffuse
                .finish(&mut self.paths, &mut self.shadows, &mut self.live, counts);
        }
        if self.conductor.is_full() || (partial && !self.conductor.is_empty()) {
            self.conductor
                .finish(&mut self.paths, &mut self.shadows, &mut self.live, counts);
        }
    }

    /// The closest hit of every active path's ray, into `hits` (in the
    /// order of `active`).
    fn trace(&mut self, scene: &Scene) {
        self.hits.clear();
        let paths = &self.paths;
        scene.bvh.intersect_each(
            self.active.iter().map(|&i| &paths[i as usize].ray),
            &mut self.hits,
        );
    }
}
