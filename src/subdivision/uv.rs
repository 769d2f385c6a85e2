//! Face-varying texture coordinates, subdivided linearly within each
//! triangle: a new uv is the midpoint of its edge's two uvs on that side.
//! The two triangles at an edge share the new uv where they share both
//! ends' uvs; across a seam each side keeps its own.

use super::topology::{Topology, MIN_LEN, NONE};
use glam::DVec2;
use rayon::prelude::*;

/// Uvs and, per triangle, indices into them (`[NONE; 3]` where the
/// triangle has none).
#[derive(Clone, Debug, Default)]
pub struct UvLevel {
    pub uvs: Vec<DVec2>,
    pub tris: Vec<[u32; 3]>,
}

pub fn refine(topo: &Topology, uv: &UvLevel) -> UvLevel {
    let nh = topo.twin.len();
    let mut slot = vec![NONE; nh];
    let mut uvs = Vec::with_capacity(uv.uvs.len() + nh / 2 + 1);
    uvs.extend_from_slice(&uv.uvs);
    for h in 0..nh {
        let (f, c) = (h / 3, h % 3);
        let ut = uv.tris[f];
        if ut[0] == NONE {
            continue;
        }
        let t = topo.twin[h];
        // The owner (smaller index) made the slot first.
        let shared = t != NONE && (t as usize) < h && {
            let ug = uv.tris[t as usize / 3];
            let d = t as usize % 3;
            ug[0] != NONE && ut[c] == ug[(d + 1) % 3] && ut[(c + 1) % 3] == ug[d]
        };
        slot[h] = if shared {
            slot[t as usize]
        } else {
            uvs.push(0.5 * (uv.uvs[ut[c] as usize] + uv.uvs[ut[(c + 1) % 3] as usize]));
            (uvs.len() - 1) as u32
        };
    }
    let mut tris = vec![[NONE; 3]; 4 * uv.tris.len()];
    tris.par_chunks_mut(4)
        .enumerate()
        .with_min_len(MIN_LEN / 4)
        .for_each(|(f, out)| {
            let ut = uv.tris[f];
            if ut[0] == NONE {
                return;
            }
            let s = [slot[3 * f], slot[3 * f + 1], slot[3 * f + 2]];
            for c in 0..3 {
                out[c] = [ut[c], s[c], s[(c + 2) % 3]];
            }
            out[3] = s;
        });
    UvLevel { uvs, tris }
}
