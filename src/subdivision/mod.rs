//! Loop subdivision to the limit surface (scene format: `subdivision`).
//!
//! The topology comes from the welded positions, so uv and normal seams in
//! the file do not tear the surface. Each level splits every triangle into
//! four (V' = V + E, E' = 2E + 3F, F' = 4F) and moves the points by Loop's
//! masks, with Hoppe et al.'s boundary and crease rules; after the last
//! level, `limit` moves every vertex onto the limit surface and gives it the
//! limit normal. Rules and their checks: `docs/subdivision.md`.

pub mod limit;
pub mod masks;
pub mod topology;
pub mod uv;

use crate::error::{Error, Result};
use crate::geometry::mesh::MeshData;
use crate::settings::{BetaRule, SubdivisionDesc};
use glam::DVec3;
use rayon::prelude::*;
use topology::{prev, Topology, TopologyError, MIN_LEN, NONE};

/// The deepest level the scene format allows.
pub const MAX_LEVELS: u32 = crate::settings::MAX_SUBDIVISION_LEVELS;

/// A subdivided mesh and what was dropped on the way.
#[derive(Clone, Debug)]
pub struct Subdivided {
    /// Triangles that refer to one position twice were dropped, positions
    /// no triangle uses were dropped. The shading normals are the limit
    /// normals (`limit`) or the area-weighted ones of the last level.
    pub mesh: MeshData,
    /// One line per kind of problem that was repaired rather than refused.
    pub warnings: Vec<String>,
    pub input_triangles: usize,
}

/// Subdivide `mesh` as `desc` says. Errors are input errors whose message
/// names the offending edge or vertex by its position indices; crease
/// errors carry the place of the crease in the scene file.
pub fn subdivide(mesh: &MeshData, desc: &SubdivisionDesc) -> Result<Subdivided> {
    if desc.levels > MAX_LEVELS {
        return Err(Error::input(format!(
            "subdivision level {} is beyond the deepest allowed, {MAX_LEVELS}",
            desc.levels
        )));
    }
    let np = mesh.positions.len();
    let mut warnings = Vec::new();

    // Triangles that use one position twice have no edges to speak of.
    let mut faces: Vec<u32> = Vec::with_capacity(mesh.triangles.len());
    for (f, t) in mesh.triangles.iter().enumerate() {
        if let Some(&i) = t.iter().find(|&&i| i as usize >= np) {
            return Err(Error::input(format!(
                "triangle {f} refers to position {i}, but the mesh has {np} positions"
            )));
        }
        if t[0] != t[1] && t[1] != t[2] && t[2] != t[0] {
            faces.push(f as u32);
        }
    }
    let dropped = mesh.triangles.len() - faces.len();
    if dropped > 0 {
        warnings.push(format!(
            "{dropped} degenerate triangle(s) (two corners at one position) dropped before subdivision"
        ));
    }
    if faces.is_empty() {
        return Err(Error::input(
            "no triangle is left to subdivide once degenerate ones are dropped",
        ));
    }

    // Number the used positions compactly, in order; `orig` maps back.
    let mut used = vec![false; np];
    for &f in &faces {
        for &i in &mesh.triangles[f as usize] {
            used[i as usize] = true;
        }
    }
    let mut remap = vec![NONE; np];
    let mut orig = Vec::with_capacity(np);
    for (i, _) in used.iter().enumerate().filter(|(_, &u)| u) {
        remap[i] = orig.len() as u32;
        orig.push(i as u32);
    }
    let tris: Vec<[u32; 3]> = faces
        .iter()
        .map(|&f| mesh.triangles[f as usize].map(|i| remap[i as usize]))
        .collect();
    let isolated = np - orig.len();
    if isolated > 0 {
        warnings.push(format!(
            "{isolated} position(s) used by no triangle dropped before subdivision"
        ));
    }
    let positions: Vec<DVec3> = orig.iter().map(|&i| mesh.positions[i as usize]).collect();

    let mut topo = Topology::build(positions.len(), tris)
        .map_err(|e| topology_error(&e, &orig, &faces, &mesh.positions))?;

    for c in &desc.creases {
        let [a, b] = c.edge;
        if let Some(&i) = [a, b].iter().find(|&&i| i as usize >= np) {
            return Err(Error::input(format!(
                "crease [{a}, {b}]: position {i} is out of range: the mesh has {np} positions \
                 (indices are zero-based, after equal positions are merged)"
            ))
            .with_place(&c.place));
        }
        let (ra, rb) = (remap[a as usize], remap[b as usize]);
        if ra == NONE || rb == NONE || !topo.set_crease(ra, rb) {
            return Err(Error::input(format!(
                "crease [{a}, {b}]: positions {a} and {b} are not joined by an edge of the mesh"
            ))
            .with_place(&c.place));
        }
    }

    let has_uvs = mesh.uv_triangles.iter().any(|t| t.is_some());
    let uvl = has_uvs.then(|| uv::UvLevel {
        uvs: mesh.uvs.clone(),
        tris: faces
            .iter()
            .map(|&f| {
                mesh.uv_triangles
                    .get(f as usize)
                    .copied()
                    .flatten()
                    .unwrap_or([NONE; 3])
            })
            .collect(),
    });

    let betas: Vec<f64> = (0..64).map(|k| masks::beta(k, desc.beta)).collect();
    let mut pos = positions;
    let mut uvl = uvl;
    let mut last_uvs = None;
    for level in 0..desc.levels {
        let last = level + 1 == desc.levels;
        let (next_pos, (next_topo, next_uv)) = rayon::join(
            || smooth(&topo, &pos, &betas, desc.beta),
            || {
                rayon::join(
                    || topo.refine_with(!last),
                    || match &uvl {
                        Some(u) if last => Some(Err(uv::refine_last(&topo, u))),
                        Some(u) => Some(Ok(uv::refine(&topo, u))),
                        None => None,
                    },
                )
            },
        );
        pos = next_pos;
        topo = next_topo;
        match next_uv {
            Some(Ok(u)) => uvl = Some(u),
            Some(Err(done)) => {
                uvl = None;
                last_uvs = Some(done);
            }
            None => {}
        }
    }

    let fin = limit::finish(&topo, &pos, desc.limit, &betas, desc.beta);
    drop(pos);
    let (uvs, uv_triangles) = match (last_uvs, uvl) {
        (Some(done), _) => done,
        (None, Some(u)) => uv::finish(u),
        (None, None) => (Vec::new(), Vec::new()),
    };
    let normal_triangles = fin.normal_triangles;
    Ok(Subdivided {
        mesh: MeshData {
            positions: fin.positions,
            triangles: topo.tris,
            uvs,
            uv_triangles,
            normals: fin.normals,
            normal_triangles,
        },
        warnings,
        input_triangles: mesh.triangles.len(),
    })
}

/// One level of smoothing: even vertices first (index `v`), then one new
/// vertex per edge (index `V + e`).
pub fn smooth(topo: &Topology, pos: &[DVec3], betas: &[f64], rule: BetaRule) -> Vec<DVec3> {
    let mut out = Vec::new();
    (0..pos.len() as u32)
        .into_par_iter()
        .with_min_len(MIN_LEN)
        .map(|v| even(topo, pos, v, betas, rule))
        .chain(
            topo.edge_he
                .par_iter()
                .with_min_len(MIN_LEN)
                .map(|&h| odd(topo, pos, h)),
        )
        .collect_into_vec(&mut out);
    out
}

#[inline]
fn odd(topo: &Topology, pos: &[DVec3], h: u32) -> DVec3 {
    let t = topo.tris[(h / 3) as usize];
    let c = (h % 3) as usize;
    let a = pos[t[c] as usize];
    let b = pos[t[(c + 1) % 3] as usize];
    if topo.sharp(h) {
        return 0.5 * (a + b);
    }
    let w = topo.twin[h as usize];
    let left = pos[t[(c + 2) % 3] as usize];
    let right = pos[topo.tris[(w / 3) as usize][((w % 3 + 2) % 3) as usize] as usize];
    0.375 * (a + b) + 0.125 * (left + right)
}

#[inline]
fn even(topo: &Topology, pos: &[DVec3], v: u32, betas: &[f64], rule: BetaRule) -> DVec3 {
    let p = pos[v as usize];
    let s = topo.vert_he[v as usize];
    let mut h = s;
    let (mut sum, mut ends) = (DVec3::ZERO, DVec3::ZERO);
    let (mut k, mut sharp) = (0usize, 0usize);
    loop {
        let q = pos[topo.dest(h) as usize];
        sum += q;
        k += 1;
        if topo.sharp(h) {
            sharp += 1;
            ends += q;
        }
        let pr = prev(h);
        let t = topo.twin[pr as usize];
        if t == NONE {
            let q = pos[topo.origin(pr) as usize];
            sum += q;
            k += 1;
            sharp += 1;
            ends += q;
            break;
        }
        if t == s {
            break;
        }
        h = t;
    }
    match limit::kind(sharp) {
        limit::Kind::Smooth | limit::Kind::Dart => {
            let b = betas
                .get(k)
                .copied()
                .unwrap_or_else(|| masks::beta(k, rule));
            (1.0 - k as f64 * b) * p + b * sum
        }
        limit::Kind::Crease => 0.75 * p + 0.125 * ends,
        limit::Kind::Corner => p,
    }
}

fn topology_error(e: &TopologyError, orig: &[u32], faces: &[u32], pos: &[DVec3]) -> Error {
    let at = |v: u32| {
        let i = orig[v as usize];
        let p = pos[i as usize];
        (i, format!("[{}, {}, {}]", p.x, p.y, p.z))
    };
    let tri_list = |fs: &[u32]| {
        fs.iter()
            .map(|&f| faces[f as usize].to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    Error::input(match e {
        TopologyError::NonManifoldEdge { a, b, faces: fs } => {
            let ((ia, pa), (ib, pb)) = (at(*a), at(*b));
            format!(
                "not manifold: the edge between positions {ia} and {ib} (at {pa} and {pb}) \
                 is shared by {} triangles ({}); Loop subdivision needs every edge shared \
                 by at most two",
                fs.len(),
                tri_list(fs)
            )
        }
        TopologyError::InconsistentWinding { a, b, faces: fs } => {
            let ((ia, pa), (ib, pb)) = (at(*a), at(*b));
            format!(
                "not consistently wound: triangles {} both run from position {ia} to {ib} \
                 (at {pa} and {pb}); neighbouring triangles must wind the same way \
                 (or a triangle is duplicated)",
                tri_list(fs)
            )
        }
        TopologyError::NonManifoldVertex { v } => {
            let (i, p) = at(*v);
            format!(
                "not manifold: the triangles around position {i} (at {p}) do not form one \
                 fan; Loop subdivision needs every vertex's triangles to be one fan"
            )
        }
    })
}
