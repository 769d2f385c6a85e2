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
    let (uvs, tris) = refine_as(topo, uv, |t| t, [NONE; 3]);
    UvLevel { uvs, tris }
}

/// The last level, straight into the mesh's per-triangle options.
pub fn refine_last(topo: &Topology, uv: &UvLevel) -> (Vec<DVec2>, Vec<Option<[u32; 3]>>) {
    refine_as(topo, uv, Some, None)
}

/// A level's uv triangles as the mesh's per-triangle options.
pub fn finish(uv: UvLevel) -> (Vec<DVec2>, Vec<Option<[u32; 3]>>) {
    let mut t = Vec::new();
    uv.tris
        .par_iter()
        .map(|t| (t[0] != NONE).then_some(*t))
        .collect_into_vec(&mut t);
    (uv.uvs, t)
}

/// A level's uv triangles as `T`s: `wrap` for one with uvs, `none` else.
fn refine_as<T: Copy + Send + Sync>(
    topo: &Topology,
    uv: &UvLevel,
    wrap: impl Fn([u32; 3]) -> T + Sync,
    none: T,
) -> (Vec<DVec2>, Vec<T>) {
    let nf = uv.tris.len();
    // Does half-edge h share the new uv its twin made? Only the smaller of
    // the two makes it, and only if both sides have the same uvs at both
    // ends.
    let shares = |h: usize| -> bool {
        let t = topo.twin[h];
        if t == NONE || t as usize > h {
            return false;
        }
        let (ut, ug) = (uv.tris[h / 3], uv.tris[t as usize / 3]);
        let (c, d) = (h % 3, t as usize % 3);
        ug[0] != NONE && ut[c] == ug[(d + 1) % 3] && ut[(c + 1) % 3] == ug[d]
    };
    // Bit c: half-edge 3f + c makes a new uv.
    let mut makes = Vec::new();
    (0..nf)
        .into_par_iter()
        .with_min_len(MIN_LEN)
        .map(|f| {
            if uv.tris[f][0] == NONE {
                return 0u8;
            }
            (0..3).fold(0u8, |m, c| m | (u8::from(!shares(3 * f + c)) << c))
        })
        .collect_into_vec(&mut makes);
    // Each triangle's new uvs go in one run, in triangle order.
    let mut base = Vec::with_capacity(nf);
    let mut total = uv.uvs.len() as u32;
    for &m in &makes {
        base.push(total);
        total += m.count_ones();
    }
    let rank = |h: usize| base[h / 3] + (makes[h / 3] & ((1u8 << (h % 3)) - 1)).count_ones();
    let slot = |h: usize| -> u32 {
        if makes[h / 3] & (1 << (h % 3)) != 0 {
            rank(h)
        } else {
            rank(topo.twin[h] as usize)
        }
    };
    // New uvs, filled block by block of triangles in parallel.
    let mut uvs = vec![DVec2::ZERO; total as usize];
    uvs[..uv.uvs.len()].copy_from_slice(&uv.uvs);
    const BLOCK: usize = 4096;
    let mut blocks = Vec::with_capacity(nf / BLOCK + 1);
    let mut rest = &mut uvs[uv.uvs.len()..];
    for b in (0..nf).step_by(BLOCK) {
        let end = (b + BLOCK).min(nf);
        let len = if end < nf { base[end] } else { total } - base[b];
        let (head, tail) = rest.split_at_mut(len as usize);
        blocks.push((b, head));
        rest = tail;
    }
    blocks.into_par_iter().for_each(|(b, out)| {
        let mut k = 0;
        let end = (b + BLOCK).min(nf);
        for (ut, &m) in uv.tris[b..end].iter().zip(&makes[b..end]) {
            for c in 0..3 {
                if m & (1 << c) != 0 {
                    out[k] = 0.5 * (uv.uvs[ut[c] as usize] + uv.uvs[ut[(c + 1) % 3] as usize]);
                    k += 1;
                }
            }
        }
    });

    let mut tris = vec![none; 4 * nf];
    tris.par_chunks_mut(4)
        .enumerate()
        .with_min_len(MIN_LEN / 4)
        .for_each(|(f, out)| {
            let ut = uv.tris[f];
            if ut[0] == NONE {
                return;
            }
            let s = [slot(3 * f), slot(3 * f + 1), slot(3 * f + 2)];
            for c in 0..3 {
                out[c] = wrap([ut[c], s[c], s[(c + 2) % 3]]);
            }
            out[3] = wrap(s);
        });
    (uvs, tris)
}
