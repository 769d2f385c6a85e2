//! Half-edge topology over flat arrays. Half-edge `h = 3f + c` runs from
//! corner `c` of triangle `f` to corner `c + 1`. The first level is built
//! (and checked) from the triangles; every finer level is derived from the
//! one above it by index arithmetic alone, so refinement costs time linear
//! in its output and never searches.

use rayon::prelude::*;

/// "No half-edge": the twin of a boundary half-edge.
pub const NONE: u32 = u32::MAX;

/// Rayon work items below this are not worth splitting further.
pub(crate) const MIN_LEN: usize = 4096;

#[derive(Clone, Debug, Default)]
pub struct Topology {
    pub tris: Vec<[u32; 3]>,
    /// Per half-edge: the opposite half-edge, or [`NONE`] on a boundary.
    pub twin: Vec<u32>,
    /// Per half-edge: its undirected edge.
    pub edge_of: Vec<u32>,
    /// Per edge: its owner half-edge, the smaller of the two (so the owner
    /// is `h` exactly when `twin[h] == NONE || h < twin[h]`).
    pub edge_he: Vec<u32>,
    /// Per vertex: an outgoing half-edge; for a boundary vertex the one on
    /// the boundary, so that walking counter-clockwise from it visits the
    /// whole fan.
    pub vert_he: Vec<u32>,
    /// Per edge: tagged as a crease. Empty when the mesh has none.
    pub crease: Vec<bool>,
}

/// Why a triangle set has no manifold, consistently wound topology.
/// Indices are vertex and triangle indices of the input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TopologyError {
    /// More than two triangles share the edge `a`–`b`.
    NonManifoldEdge { a: u32, b: u32, faces: Vec<u32> },
    /// Two triangles run along `a`→`b` in the same direction.
    InconsistentWinding { a: u32, b: u32, faces: [u32; 2] },
    /// The triangles around vertex `v` do not form one fan.
    NonManifoldVertex { v: u32 },
}

#[inline]
pub fn next(h: u32) -> u32 {
    if h % 3 == 2 {
        h - 2
    } else {
        h + 1
    }
}

#[inline]
pub fn prev(h: u32) -> u32 {
    if h.is_multiple_of(3) {
        h + 2
    } else {
        h - 1
    }
}

impl Topology {
    #[inline]
    pub fn origin(&self, h: u32) -> u32 {
        self.tris[(h / 3) as usize][(h % 3) as usize]
    }

    #[inline]
    pub fn dest(&self, h: u32) -> u32 {
        self.origin(next(h))
    }

    pub fn vertex_count(&self) -> usize {
        self.vert_he.len()
    }

    pub fn edge_count(&self) -> usize {
        self.edge_he.len()
    }

    /// Boundary or crease: an edge the smooth rules do not cross.
    #[inline]
    pub fn sharp(&self, h: u32) -> bool {
        self.twin[h as usize] == NONE
            || (!self.crease.is_empty() && self.crease[self.edge_of[h as usize] as usize])
    }

    /// Build and check the topology of `tris` over `vertex_count` vertices.
    /// Every vertex must be used and no triangle may repeat a vertex.
    pub fn build(vertex_count: usize, tris: Vec<[u32; 3]>) -> Result<Topology, TopologyError> {
        let nh = tris.len() * 3;
        let origin = |h: usize| tris[h / 3][h % 3];
        let dest = |h: usize| tris[h / 3][(h % 3 + 1) % 3];

        // Outgoing half-edges of each vertex, in CSR form.
        let mut start = vec![0u32; vertex_count + 1];
        for t in &tris {
            for &v in t {
                start[v as usize + 1] += 1;
            }
        }
        for v in 0..vertex_count {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut out = vec![0u32; nh];
        for h in 0..nh {
            let v = origin(h) as usize;
            out[fill[v] as usize] = h as u32;
            fill[v] += 1;
        }
        let outgoing = |v: u32| &out[start[v as usize] as usize..start[v as usize + 1] as usize];

        let mut twin = vec![NONE; nh];
        for (h, tw) in twin.iter_mut().enumerate() {
            let (a, b) = (origin(h), dest(h));
            let same: Vec<u32> = outgoing(a)
                .iter()
                .copied()
                .filter(|&g| dest(g as usize) == b)
                .collect();
            let opposite: Vec<u32> = outgoing(b)
                .iter()
                .copied()
                .filter(|&g| dest(g as usize) == a)
                .collect();
            if same.len() + opposite.len() > 2 {
                let mut faces: Vec<u32> = same.iter().chain(&opposite).map(|g| g / 3).collect();
                faces.sort_unstable();
                return Err(TopologyError::NonManifoldEdge {
                    a: a.min(b),
                    b: a.max(b),
                    faces,
                });
            }
            if same.len() == 2 {
                return Err(TopologyError::InconsistentWinding {
                    a,
                    b,
                    faces: [same[0] / 3, same[1] / 3],
                });
            }
            if let Some(&g) = opposite.first() {
                *tw = g;
            }
        }

        let mut edge_of = vec![0u32; nh];
        let mut edge_he = Vec::with_capacity(nh / 2 + 1);
        for h in 0..nh {
            let t = twin[h];
            if t == NONE || (h as u32) < t {
                edge_of[h] = edge_he.len() as u32;
                edge_he.push(h as u32);
            } else {
                edge_of[h] = edge_of[t as usize];
            }
        }

        let mut topo = Topology {
            tris,
            twin,
            edge_of,
            edge_he,
            vert_he: vec![NONE; vertex_count],
            crease: Vec::new(),
        };
        for v in 0..vertex_count as u32 {
            let outs = outgoing(v);
            let mut boundary = outs.iter().filter(|&&h| topo.twin[h as usize] == NONE);
            let first = boundary.next().copied();
            if boundary.next().is_some() {
                return Err(TopologyError::NonManifoldVertex { v });
            }
            let Some(&any) = outs.first() else {
                continue;
            };
            let s = first.unwrap_or(any);
            topo.vert_he[v as usize] = s;
            // One fan visits every triangle at the vertex.
            let mut faces = 0usize;
            let mut h = s;
            loop {
                faces += 1;
                let t = topo.twin[prev(h) as usize];
                if t == NONE || t == s || faces > outs.len() {
                    break;
                }
                h = t;
            }
            if faces != outs.len() {
                return Err(TopologyError::NonManifoldVertex { v });
            }
        }
        Ok(topo)
    }

    /// Mark the edge `a`–`b` as a crease; false if it is not an edge.
    pub fn set_crease(&mut self, a: u32, b: u32) -> bool {
        let Some(h) = self
            .find_half_edge(a, b)
            .or_else(|| self.find_half_edge(b, a))
        else {
            return false;
        };
        if self.crease.is_empty() {
            self.crease = vec![false; self.edge_count()];
        }
        self.crease[self.edge_of[h as usize] as usize] = true;
        true
    }

    /// The half-edge `a`→`b`, found by walking around `a`.
    pub fn find_half_edge(&self, a: u32, b: u32) -> Option<u32> {
        let s = *self.vert_he.get(a as usize)?;
        if s == NONE {
            return None;
        }
        let mut h = s;
        loop {
            if self.dest(h) == b {
                return Some(h);
            }
            let t = self.twin[prev(h) as usize];
            if t == NONE || t == s {
                return None;
            }
            h = t;
        }
    }

    /// The next level: every triangle split into four through its edge
    /// midpoints. Vertex `v` keeps its index; the new vertex on edge `e` is
    /// `vertex_count + e`. Child `4f + c` (c < 3) is the corner triangle at
    /// corner `c` of `f`, child `4f + 3` the middle one.
    pub fn refine(&self) -> Topology {
        self.refine_with(true)
    }

    /// [`Topology::refine`], leaving out the child's edges (`edge_of`,
    /// `edge_he`) unless `edges` or creases need them: the last level
    /// walks rings, which takes only twins.
    pub fn refine_with(&self, edges: bool) -> Topology {
        let edges = edges || !self.crease.is_empty();
        let nv = self.vertex_count() as u32;
        let ne = self.edge_count();
        let nf = self.tris.len();
        let owner = |h: u32| {
            let t = self.twin[h as usize];
            t == NONE || h < t
        };
        // The child half-edge on the first (second) half of parent `h`.
        let first_half_twin = |h: u32| -> u32 {
            let t = self.twin[h as usize];
            if t == NONE {
                return NONE;
            }
            let (g, d) = (t / 3, t % 3);
            3 * (4 * g + (d + 1) % 3) + 2
        };
        let second_half_twin = |h: u32| -> u32 {
            let t = self.twin[h as usize];
            if t == NONE {
                return NONE;
            }
            let (g, d) = (t / 3, t % 3);
            3 * (4 * g + d)
        };

        let mut tris = vec![[0u32; 3]; 4 * nf];
        let mut twin = vec![0u32; 12 * nf];
        let mut edge_of = vec![0u32; if edges { 12 * nf } else { 0 }];
        let interior_base = 2 * ne as u32;
        let fill = |(f, (ct, ctw)): (usize, (&mut [[u32; 3]], &mut [u32])), ce: &mut [u32]| {
            let f = f as u32;
            let t = self.tris[f as usize];
            let h = [3 * f, 3 * f + 1, 3 * f + 2];
            let e = h.map(|h| self.edge_of[h as usize]);
            let m = e.map(|e| nv + e);
            for c in 0..3usize {
                let cp = (c + 2) % 3;
                ct[c] = [t[c], m[c], m[cp]];
                // v_c → m_c: first half of h[c].
                ctw[3 * c] = first_half_twin(h[c]);
                ce[3 * c] = 2 * e[c] + u32::from(!owner(h[c]));
                // m_c → m_{c-1}: shared with the middle triangle.
                ctw[3 * c + 1] = 3 * (4 * f + 3) + cp as u32;
                ce[3 * c + 1] = interior_base + 3 * f + c as u32;
                // m_{c-1} → v_c: second half of h[c-1].
                ctw[3 * c + 2] = second_half_twin(h[cp]);
                ce[3 * c + 2] = 2 * e[cp] + u32::from(owner(h[cp]));
            }
            ct[3] = [m[0], m[1], m[2]];
            for j in 0..3usize {
                let cn = (j + 1) % 3;
                ctw[9 + j] = 3 * (4 * f + cn as u32) + 1;
                ce[9 + j] = interior_base + 3 * f + cn as u32;
            }
        };
        let faces = tris
            .par_chunks_mut(4)
            .zip(twin.par_chunks_mut(12))
            .enumerate()
            .with_min_len(MIN_LEN / 4);
        if edges {
            faces
                .zip(edge_of.par_chunks_mut(12))
                .for_each(|(face, ce)| fill(face, ce));
        } else {
            faces.for_each_init(|| [0u32; 12], |ce, face| fill(face, ce));
        }

        let mut edge_he = vec![0u32; if edges { 2 * ne + 3 * nf } else { 0 }];
        let (split, inner) = edge_he.split_at_mut(if edges { 2 * ne } else { 0 });
        split
            .par_chunks_mut(2)
            .zip(self.edge_he.par_iter())
            .with_min_len(MIN_LEN)
            .for_each(|(out, &h0)| {
                let (f, c) = (h0 / 3, h0 % 3);
                out[0] = 3 * (4 * f + c);
                out[1] = 3 * (4 * f + (c + 1) % 3) + 2;
            });
        inner
            .par_chunks_mut(3)
            .enumerate()
            .with_min_len(MIN_LEN / 3)
            .for_each(|(f, out)| {
                let f = f as u32;
                for c in 0..3u32 {
                    out[c as usize] = 3 * (4 * f + c) + 1;
                }
            });

        let mut vert_he = vec![0u32; nv as usize + ne];
        let (even, odd) = vert_he.split_at_mut(nv as usize);
        even.par_iter_mut()
            .zip(self.vert_he.par_iter())
            .with_min_len(MIN_LEN)
            .for_each(|(out, &h)| {
                let (f, c) = (h / 3, h % 3);
                *out = 3 * (4 * f + c);
            });
        odd.par_iter_mut()
            .zip(self.edge_he.par_iter())
            .with_min_len(MIN_LEN)
            .for_each(|(out, &h0)| {
                let (f, c) = (h0 / 3, h0 % 3);
                // m → v_{c+1}, the second half of the owner: on a boundary
                // it has no twin, as a fan start must.
                *out = 3 * (4 * f + (c + 1) % 3) + 2;
            });

        let crease = if self.crease.is_empty() {
            Vec::new()
        } else {
            let mut c = vec![false; 2 * ne + 3 * nf];
            for (e, &s) in self.crease.iter().enumerate() {
                c[2 * e] = s;
                c[2 * e + 1] = s;
            }
            c
        };

        Topology {
            tris,
            twin,
            edge_of,
            edge_he,
            vert_he,
            crease,
        }
    }
}

/// One vertex's neighbourhood in counter-clockwise order: spoke `i` runs
/// to `nbrs[i]`; triangle `i` (outgoing half-edge `hes[i]`) lies between
/// spokes `i` and `i + 1`. A boundary vertex with `n` triangles has `n + 1`
/// spokes, the first and last on the boundary; an interior one has `n`.
#[derive(Clone, Debug, Default)]
pub struct Ring {
    pub nbrs: Vec<u32>,
    pub sharp: Vec<bool>,
    pub hes: Vec<u32>,
    pub boundary: bool,
}

impl Ring {
    pub fn faces(&self) -> usize {
        self.hes.len()
    }

    pub fn sharp_count(&self) -> usize {
        self.sharp.iter().filter(|&&s| s).count()
    }
}

impl Topology {
    /// Collect the ring of `v` into `r`.
    pub fn ring(&self, v: u32, r: &mut Ring) {
        r.nbrs.clear();
        r.sharp.clear();
        r.hes.clear();
        r.boundary = false;
        let s = self.vert_he[v as usize];
        let mut h = s;
        loop {
            r.nbrs.push(self.dest(h));
            r.sharp.push(self.sharp(h));
            r.hes.push(h);
            let p = prev(h);
            let t = self.twin[p as usize];
            if t == NONE {
                r.nbrs.push(self.origin(p));
                r.sharp.push(true);
                r.boundary = true;
                return;
            }
            if t == s {
                return;
            }
            h = t;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An octahedron with one face missing: interior and boundary vertices.
    fn open_octahedron() -> Vec<[u32; 3]> {
        vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
        ]
    }

    /// Everything `refine` derives by arithmetic agrees with what `build`
    /// finds by searching the refined triangles.
    fn check_against_build(t: &Topology) {
        let nv = t.vertex_count();
        let b = Topology::build(nv, t.tris.clone()).expect("refined mesh is manifold");
        assert_eq!(t.twin, b.twin);
        for h in 0..t.twin.len() as u32 {
            let w = t.twin[h as usize];
            if w != NONE {
                assert_eq!(t.twin[w as usize], h);
                assert_eq!(t.origin(h), t.dest(w));
            }
            if !t.edge_of.is_empty() {
                let e = t.edge_of[h as usize];
                let o = t.edge_he[e as usize];
                assert!(o == h || o == w, "half-edge {h} is not on edge {e}");
                assert!(
                    w == NONE || o == h.min(w),
                    "edge {e}: owner is not the smaller"
                );
            }
        }
        let mut a = t.edge_he.clone();
        a.sort_unstable();
        if !t.edge_of.is_empty() {
            assert_eq!(a, b.edge_he);
        }
        for v in 0..nv as u32 {
            let h = t.vert_he[v as usize];
            assert_eq!(t.origin(h), v);
            // A boundary vertex starts on the boundary, as `build` does.
            assert_eq!(
                t.twin[h as usize] == NONE,
                b.twin[b.vert_he[v as usize] as usize] == NONE
            );
        }
    }

    #[test]
    fn refinement_matches_a_fresh_build() {
        let mut t = Topology::build(6, open_octahedron()).unwrap();
        for level in 0..4 {
            let next = t.refine();
            assert_eq!(next.tris.len(), 4 * t.tris.len());
            assert_eq!(next.vertex_count(), t.vertex_count() + t.edge_count());
            assert_eq!(next.edge_count(), 2 * t.edge_count() + 3 * t.tris.len());
            check_against_build(&next);
            let last = t.refine_with(false);
            assert_eq!(last.twin, next.twin);
            assert_eq!(last.vert_he, next.vert_he);
            assert!(last.edge_of.is_empty(), "level {level}");
            t = next;
        }
    }

    #[test]
    fn creases_split_into_both_halves() {
        let mut t = Topology::build(6, open_octahedron()).unwrap();
        assert!(t.set_crease(0, 4));
        assert!(t.set_crease(4, 1) && !t.set_crease(0, 1));
        let next = t.refine();
        let sharp_interior = (0..next.twin.len() as u32)
            .filter(|&h| next.twin[h as usize] != NONE && next.sharp(h))
            .count();
        // Two crease edges, each now two edges of two half-edges.
        assert_eq!(sharp_interior, 8);
        // Even with creases the last level keeps its edges.
        assert!(!t.refine_with(false).edge_of.is_empty());
    }

    #[test]
    fn bad_topology_is_found() {
        let flipped = vec![[0, 1, 2], [0, 2, 3], [0, 4, 3]];
        assert!(matches!(
            Topology::build(5, flipped),
            Err(TopologyError::InconsistentWinding { a: 3, b: 0, .. })
        ));
        let fin = vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]];
        assert!(matches!(
            Topology::build(5, fin),
            Err(TopologyError::NonManifoldEdge { a: 0, b: 1, .. })
        ));
        // Two fans meeting at vertex 0 (a bow tie).
        let bowtie = vec![[0, 1, 2], [0, 3, 4]];
        assert_eq!(
            Topology::build(5, bowtie).unwrap_err(),
            TopologyError::NonManifoldVertex { v: 0 }
        );
    }

    #[test]
    fn rings_run_counter_clockwise_from_the_boundary() {
        let t = Topology::build(6, open_octahedron()).unwrap();
        let mut r = Ring::default();
        // Vertex 0 is on the hole (the missing face [0, 3, 5]): its ring
        // starts on the boundary half-edge 0 → 5 and turns through the
        // triangles [0, 5, 2], [0, 2, 4], [0, 4, 3] as they wind.
        t.ring(0, &mut r);
        assert!(r.boundary);
        assert_eq!(r.faces(), 3);
        assert_eq!(r.nbrs, vec![5, 2, 4, 3]);
        assert_eq!(r.sharp, vec![true, false, false, true]);
        t.ring(4, &mut r);
        assert!(!r.boundary);
        assert_eq!(r.nbrs.len(), 4);
        assert_eq!(r.sharp_count(), 0);
    }
}
