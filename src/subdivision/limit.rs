//! Limit positions and normals, per vertex and per sector.
//!
//! A vertex's sectors are the runs of triangles between its sharp spokes
//! (boundary or crease edges); a smooth or dart vertex has one sector
//! spanning the whole ring. Each sector gets its own normal, so a crease
//! stays sharp in shading too.

use super::masks::{self, Trig};
use super::topology::{Ring, Topology};
use crate::prefetch::prefetch;
use glam::DVec3;

/// How the smoothing rules treat a vertex (Hoppe et al. 1994).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Interior, no sharp edge.
    Smooth,
    /// Interior, one crease edge: the smooth vertex rule, but the crease
    /// spoke takes the sharp edge rule.
    Dart,
    /// Two sharp edges (boundary or crease): the cubic B-spline rules.
    Crease,
    /// Three or more sharp edges: stays put.
    Corner,
}

/// A boundary vertex has two sharp spokes (its boundary edges) and more
/// with creases; one with a single triangle is a crease vertex too, as
/// the contract's boundary vertex rule (⅛, ¾, ⅛) applies to every
/// boundary vertex (OpenSubdiv's "edge and corner" option, which pins it,
/// is not what the contract says).
pub fn kind(sharp: usize) -> Kind {
    match sharp {
        0 => Kind::Smooth,
        1 => Kind::Dart,
        2 => Kind::Crease,
        _ => Kind::Corner,
    }
}

/// A run of triangles around a vertex: spokes `start … start + faces`
/// (mod the spoke count), triangles `start … start + faces − 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sector {
    pub start: usize,
    pub faces: usize,
}

/// The sectors of a ring, the one holding triangle 0 first.
pub fn sectors(r: &Ring, out: &mut Vec<Sector>) {
    out.clear();
    let n = r.faces();
    if r.boundary {
        let mut start = 0;
        for i in 1..n {
            if r.sharp[i] {
                out.push(Sector {
                    start,
                    faces: i - start,
                });
                start = i;
            }
        }
        out.push(Sector {
            start,
            faces: n - start,
        });
        return;
    }
    let cuts = || (0..n).filter(|&i| r.sharp[i]);
    let (Some(first), Some(last)) = (cuts().next(), cuts().next_back()) else {
        out.push(Sector { start: 0, faces: n });
        return;
    };
    if first == last {
        out.push(Sector { start: 0, faces: n });
        return;
    }
    // The sector that wraps past spoke 0 holds triangle 0, unless spoke 0
    // is itself a cut.
    let wrap = Sector {
        start: last,
        faces: n - last + first,
    };
    if first != 0 {
        out.push(wrap);
    }
    let mut start = first;
    for i in cuts().skip(1) {
        out.push(Sector {
            start,
            faces: i - start,
        });
        start = i;
    }
    if first == 0 {
        out.push(wrap);
    }
}

#[inline]
fn spoke(r: &Ring, pos: &[DVec3], i: usize) -> DVec3 {
    pos[r.nbrs[i % r.nbrs.len()] as usize]
}

/// The area-weighted normal of a sector's triangles.
pub fn fan_normal(r: &Ring, pos: &[DVec3], c: DVec3, s: Sector) -> DVec3 {
    let mut n = DVec3::ZERO;
    for i in s.start..s.start + s.faces {
        n += (spoke(r, pos, i) - c).cross(spoke(r, pos, i + 1) - c);
    }
    n
}

/// The limit normal of one sector of `v`'s ring at `c`; not normalised.
pub fn limit_sector_normal(
    r: &Ring,
    pos: &[DVec3],
    c: DVec3,
    kind: Kind,
    s: Sector,
    beta: f64,
    trig: &Trig,
) -> DVec3 {
    let n = match kind {
        Kind::Smooth => {
            let k = r.nbrs.len();
            let (mut t1, mut t2) = (DVec3::ZERO, DVec3::ZERO);
            for i in 0..k {
                let (co, si) = trig.cos_sin(i, k);
                let p = pos[r.nbrs[i] as usize] - c;
                t1 += co * p;
                t2 += si * p;
            }
            t1.cross(t2)
        }
        Kind::Dart => {
            // Subspace iteration keeps the orientation of its starting
            // pair, the counter-clockwise cosine and sine modes (the
            // pair's eigenvalues are positive, or complex conjugates).
            let (_, t1, t2) = dart_limit(r, pos, c, beta);
            t1.cross(t2)
        }
        Kind::Crease if s.faces >= 2 => {
            let m = s.faces;
            let a = masks::across(m);
            let p0 = spoke(r, pos, s.start);
            let pm = spoke(r, pos, s.start + m);
            let mut across = a.center * c + a.ends * (p0 + pm);
            for i in 1..m {
                let w = (i as f64 * std::f64::consts::PI / m as f64).sin();
                across += w * spoke(r, pos, s.start + i);
            }
            (p0 - pm).cross(across)
        }
        _ => DVec3::ZERO,
    };
    // Degenerate tangents (a flat-folded or collapsed ring): fall back to
    // the sector's own triangles.
    let scale = r
        .nbrs
        .iter()
        .map(|&i| (pos[i as usize] - c).length_squared())
        .fold(0.0, f64::max);
    if n.length_squared() > 1e-24 * scale * scale && n.is_finite() {
        n
    } else {
        fan_normal(r, pos, c, s)
    }
}

/// The limit position of a vertex from its ring at the last level.
pub fn limit_position(r: &Ring, pos: &[DVec3], c: DVec3, kind: Kind, beta: f64) -> DVec3 {
    match kind {
        Kind::Smooth => {
            let k = r.nbrs.len();
            let w = masks::limit_omega(k, beta);
            let sum: DVec3 = r.nbrs.iter().map(|&i| pos[i as usize]).sum();
            (1.0 - k as f64 * w) * c + w * sum
        }
        Kind::Dart => dart_limit(r, pos, c, beta).0,
        Kind::Crease => {
            let mut ends = DVec3::ZERO;
            for (i, &s) in r.sharp.iter().enumerate() {
                if s {
                    ends += pos[r.nbrs[i] as usize];
                }
            }
            (4.0 * c + ends) / 6.0
        }
        Kind::Corner => c,
    }
}

/// The (k+1)×(k+1) matrix, row-major, that maps a dart's ring (centre,
/// then spokes in order) to the next level's.
fn dart_matrix(r: &Ring, beta: f64) -> Vec<f64> {
    let k = r.nbrs.len();
    let n = k + 1;
    let mut s = vec![0.0; n * n];
    s[0] = 1.0 - k as f64 * beta;
    for i in 0..k {
        s[1 + i] = beta;
        let row = (1 + i) * n;
        if r.sharp[i] {
            s[row] = 0.5;
            s[row + 1 + i] = 0.5;
        } else {
            s[row] = 0.375;
            s[row + 1 + i] += 0.375;
            s[row + 1 + (i + 1) % k] += 0.125;
            s[row + 1 + (i + k - 1) % k] += 0.125;
        }
    }
    s
}

/// A dart's limit position and two limit tangents, from the dominant left
/// eigenvectors of its ring matrix, found by iteration: the mask is not
/// rotationally symmetric there, so there is no closed form to use.
fn dart_limit(r: &Ring, pos: &[DVec3], c: DVec3, beta: f64) -> (DVec3, DVec3, DVec3) {
    let k = r.nbrs.len();
    let n = k + 1;
    let s = dart_matrix(r, beta);
    let step = |l: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|j| (0..n).map(|i| l[i] * s[i * n + j]).sum())
            .collect()
    };
    let mut l0 = vec![0.0; n];
    l0[0] = 1.0;
    for _ in 0..200 {
        l0 = step(&l0);
    }
    // Vectors whose weights sum to zero stay so (the rows sum to one) and
    // hold every eigenvalue but 1: subspace iteration there finds the
    // tangent plane's pair.
    let mut a: Vec<f64> = (0..n)
        .map(|i| if i == 0 { 0.0 } else { masks_cos(i - 1, k) })
        .collect();
    let mut b: Vec<f64> = (0..n)
        .map(|i| if i == 0 { 0.0 } else { masks_sin(i - 1, k) })
        .collect();
    // Rounding leaks a little of eigenvalue 1 back in; take it out.
    let deflate = |v: &mut Vec<f64>| {
        let leak: f64 = v.iter().sum();
        v.iter_mut().zip(&l0).for_each(|(x, l)| *x -= leak * l);
    };
    for _ in 0..200 {
        a = step(&a);
        b = step(&b);
        deflate(&mut a);
        deflate(&mut b);
        let na = a.iter().map(|x| x * x).sum::<f64>().sqrt();
        a.iter_mut().for_each(|x| *x /= na);
        let d: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        b.iter_mut().zip(&a).for_each(|(y, x)| *y -= d * x);
        let nb = b.iter().map(|x| x * x).sum::<f64>().sqrt();
        b.iter_mut().for_each(|y| *y /= nb);
    }
    let apply = |w: &[f64]| -> DVec3 {
        let mut p = w[0] * c;
        for i in 0..k {
            p += w[1 + i] * pos[r.nbrs[i] as usize];
        }
        p
    };
    (apply(&l0), apply(&a), apply(&b))
}

fn masks_cos(i: usize, k: usize) -> f64 {
    (2.0 * std::f64::consts::PI * i as f64 / k as f64).cos()
}

fn masks_sin(i: usize, k: usize) -> f64 {
    (2.0 * std::f64::consts::PI * i as f64 / k as f64).sin()
}

/// Limit positions and face-varying limit (or, with `limit` false,
/// area-weighted) normals for every vertex of the last level.
pub struct VertexNormals {
    pub positions: Vec<DVec3>,
    pub normals: Vec<DVec3>,
    pub normal_triangles: Vec<Option<[u32; 3]>>,
}

pub fn finish(
    topo: &Topology,
    pos: &[DVec3],
    limit: bool,
    betas: &[f64],
    rule: crate::settings::BetaRule,
) -> VertexNormals {
    use rayon::prelude::*;
    let nv = topo.vertex_count();
    let trig = Trig::new();
    let beta_of = |k: usize| {
        betas
            .get(k)
            .copied()
            .unwrap_or_else(|| masks::beta(k, rule))
    };
    let mut positions = vec![DVec3::ZERO; nv];
    let mut normals = vec![DVec3::ZERO; nv];
    let mut multi = vec![false; nv];
    const CHUNK: usize = 1024;
    positions
        .par_chunks_mut(CHUNK)
        .zip(normals.par_chunks_mut(CHUNK))
        .zip(multi.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each_init(
            || (Ring::default(), Vec::new()),
            |(r, secs), (chunk, ((ps, ns), ms))| {
                let first = chunk * CHUNK;
                for (i, ((p, n), m)) in ps.iter_mut().zip(ns.iter_mut()).zip(ms).enumerate() {
                    let v = first + i;
                    // The rings are scattered through the half-edge arrays;
                    // ask for the next ones early.
                    if let Some(&h) = topo.vert_he.get(v + 8) {
                        prefetch(&topo.twin[h as usize]);
                        prefetch(&topo.tris[h as usize / 3]);
                    }
                    let c = pos[v];
                    if let Some((q, nn)) =
                        smooth_vertex(topo, v as u32, pos, c, limit, betas, &trig)
                    {
                        (*p, *n) = (q, nn.normalize_or_zero());
                        continue;
                    }
                    topo.ring(v as u32, r);
                    sectors(r, secs);
                    let kd = kind(r.sharp_count());
                    let beta = beta_of(r.nbrs.len());
                    *m = secs.len() > 1;
                    let (q, nn) = if limit {
                        (
                            limit_position(r, pos, c, kd, beta),
                            limit_sector_normal(r, pos, c, kd, secs[0], beta, &trig),
                        )
                    } else {
                        (c, fan_normal(r, pos, c, secs[0]))
                    };
                    (*p, *n) = (q, nn.normalize_or_zero());
                }
            },
        );
    let multi: Vec<u32> = multi
        .par_iter()
        .enumerate()
        .filter(|(_, &m)| m)
        .map(|(v, _)| v as u32)
        .collect();

    let mut normal_triangles = Vec::new();
    topo.tris
        .par_iter()
        .map(|t| Some(*t))
        .collect_into_vec(&mut normal_triangles);
    let mut r = Ring::default();
    let mut secs = Vec::new();
    for v in multi {
        topo.ring(v, &mut r);
        sectors(&r, &mut secs);
        let c = pos[v as usize];
        let kd = kind(r.sharp_count());
        let beta = beta_of(r.nbrs.len());
        for s in &secs[1..] {
            let n = if limit {
                limit_sector_normal(&r, pos, c, kd, *s, beta, &trig)
            } else {
                fan_normal(&r, pos, c, *s)
            };
            let idx = normals.len() as u32;
            normals.push(n.normalize_or_zero());
            for i in s.start..s.start + s.faces {
                let h = r.hes[i % r.faces()];
                if let Some(t) = &mut normal_triangles[(h / 3) as usize] {
                    t[(h % 3) as usize] = idx;
                }
            }
        }
    }
    VertexNormals {
        positions,
        normals,
        normal_triangles,
    }
}

/// A smooth interior vertex of valence at most 16, the common case, in
/// one pass over its ring, without the general path's bookkeeping: the
/// limit position and normal, or (without `limit`) the position as it is
/// and the area-weighted normal. `None` for any other vertex.
#[inline]
fn smooth_vertex(
    topo: &Topology,
    v: u32,
    pos: &[DVec3],
    c: DVec3,
    limit: bool,
    betas: &[f64],
    trig: &Trig,
) -> Option<(DVec3, DVec3)> {
    let mut ring = [0u32; 16];
    let mut k = 0;
    let s = topo.vert_he[v as usize];
    if topo.twin[s as usize] == super::topology::NONE {
        return None;
    }
    let creased = !topo.crease.is_empty();
    let mut h = s;
    loop {
        // Every other spoke was reached through its twin, so only a crease
        // can make it sharp.
        if k == 16 || (creased && topo.sharp(h)) {
            return None;
        }
        ring[k] = topo.dest(h);
        k += 1;
        let t = topo.twin[super::topology::prev(h) as usize];
        if t == super::topology::NONE {
            return None;
        }
        if t == s {
            break;
        }
        h = t;
    }
    let ring = &ring[..k];
    if !limit {
        let mut n = DVec3::ZERO;
        let mut prev = pos[ring[k - 1] as usize] - c;
        for &i in ring {
            let q = pos[i as usize] - c;
            n += prev.cross(q);
            prev = q;
        }
        return Some((c, n));
    }
    let (mut sum, mut t1, mut t2) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    let mut scale: f64 = 0.0;
    for (i, &j) in ring.iter().enumerate() {
        let q = pos[j as usize];
        let d = q - c;
        let (co, si) = trig.cos_sin(i, k);
        sum += q;
        t1 += co * d;
        t2 += si * d;
        scale = scale.max(d.length_squared());
    }
    let w = masks::limit_omega(k, betas[k]);
    let p = (1.0 - k as f64 * w) * c + w * sum;
    let n = t1.cross(t2);
    if n.length_squared() > 1e-24 * scale * scale && n.is_finite() {
        return Some((p, n));
    }
    let mut fan = DVec3::ZERO;
    let mut prev = pos[ring[k - 1] as usize] - c;
    for &i in ring {
        let q = pos[i as usize] - c;
        fan += prev.cross(q);
        prev = q;
    }
    Some((p, fan))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(sharp: &[bool], boundary: bool) -> Ring {
        let n = sharp.len();
        let faces = if boundary { n - 1 } else { n };
        Ring {
            nbrs: (0..n as u32).collect(),
            sharp: sharp.to_vec(),
            hes: (0..faces as u32).collect(),
            boundary,
        }
    }

    #[test]
    fn sectors_split_at_sharp_spokes() {
        let mut s = Vec::new();
        sectors(&ring(&[false; 6], false), &mut s);
        assert_eq!(s, vec![Sector { start: 0, faces: 6 }]);
        // A dart: one sector.
        sectors(&ring(&[false, false, true, false, false], false), &mut s);
        assert_eq!(s, vec![Sector { start: 0, faces: 5 }]);
        // A crease through spokes 1 and 4: triangle 0 is in the sector
        // that wraps around.
        sectors(
            &ring(&[false, true, false, false, true, false], false),
            &mut s,
        );
        assert_eq!(
            s,
            vec![Sector { start: 4, faces: 3 }, Sector { start: 1, faces: 3 }]
        );
        // Spoke 0 itself sharp.
        sectors(&ring(&[true, false, true, false], false), &mut s);
        assert_eq!(
            s,
            vec![Sector { start: 0, faces: 2 }, Sector { start: 2, faces: 2 }]
        );
        // A boundary vertex with a crease spoke: two sectors.
        sectors(&ring(&[true, false, true, false, true], true), &mut s);
        assert_eq!(
            s,
            vec![Sector { start: 0, faces: 2 }, Sector { start: 2, faces: 2 }]
        );
    }

    #[test]
    fn vertex_kinds() {
        assert_eq!(kind(0), Kind::Smooth);
        assert_eq!(kind(1), Kind::Dart);
        assert_eq!(kind(2), Kind::Crease);
        assert_eq!(kind(3), Kind::Corner);
        assert_eq!(kind(4), Kind::Corner);
    }
}
