//! Loop subdivision: the mathematics (counts, invariances, masks, the
//! subdivision matrix's eigenvalues, limit positions and normals,
//! boundaries, creases, convergence), bad meshes, and the scene path.

// Index loops read like the formulas they check.
#![allow(clippy::needless_range_loop)]

mod common;
use common::shared_meshes;
use glam::{DMat3, DMat4, DVec3};
use limn::geometry::mesh::MeshData;
use limn::scene::description::{BetaRule, Crease, SubdivisionDesc};
use limn::subdivision::subdivide;
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

// ------------------------------------------------------------ helpers --

fn sub(levels: u32, limit: bool) -> SubdivisionDesc {
    SubdivisionDesc {
        levels,
        beta: BetaRule::Loop,
        limit,
        creases: vec![],
    }
}

fn with_creases(mut d: SubdivisionDesc, edges: &[[u32; 2]]) -> SubdivisionDesc {
    d.creases = edges
        .iter()
        .map(|&edge| Crease {
            edge,
            place: Default::default(),
        })
        .collect();
    d
}

#[track_caller]
fn run(mesh: &MeshData, d: &SubdivisionDesc) -> MeshData {
    match subdivide(mesh, d) {
        Ok(s) => s.mesh,
        Err(e) => panic!("subdivision failed: {e}"),
    }
}

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn load(path: &Path) -> MeshData {
    limn::io::meshfile::load_mesh(path).unwrap_or_else(|e| panic!("{e}"))
}

fn icosahedron() -> MeshData {
    load(&manifest().join("scenes/meshes/icosahedron.obj"))
}

fn mesh(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> MeshData {
    MeshData {
        positions,
        triangles,
        ..Default::default()
    }
}

/// A deterministic pseudo-random number in [-1, 1).
fn noise(i: u64) -> f64 {
    let mut x = i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    x ^= x >> 31;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 29;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn jitter(mut m: MeshData, amount: f64, seed: u64) -> MeshData {
    for (i, p) in m.positions.iter_mut().enumerate() {
        let s = seed * 1000 + 3 * i as u64;
        *p += amount * DVec3::new(noise(s), noise(s + 1), noise(s + 2));
    }
    m
}

/// An (n+1)² grid on the unit square, diagonals along (1, 1).
fn grid(n: u32) -> MeshData {
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            p.push(DVec3::new(i as f64 / n as f64, j as f64 / n as f64, 0.0));
        }
    }
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    mesh(p, t)
}

/// A hexagonal patch of the regular triangular lattice, of radius `r`.
fn hexagon(r: i32) -> MeshData {
    let inside = |i: i32, j: i32| i.abs().max(j.abs()).max((i + j).abs()) <= r;
    let mut index = HashMap::new();
    let mut p = Vec::new();
    for j in -r..=r {
        for i in -r..=r {
            if inside(i, j) {
                index.insert((i, j), p.len() as u32);
                p.push(DVec3::new(
                    i as f64 + 0.5 * j as f64,
                    j as f64 * 3f64.sqrt() / 2.0,
                    0.0,
                ));
            }
        }
    }
    let mut t = Vec::new();
    for j in -r..=r {
        for i in -r..=r {
            for tri in [
                [(i, j), (i + 1, j), (i, j + 1)],
                [(i + 1, j), (i + 1, j + 1), (i, j + 1)],
            ] {
                if tri.iter().all(|&(a, b)| inside(a, b)) {
                    t.push(tri.map(|k| index[&k]));
                }
            }
        }
    }
    mesh(p, t)
}

/// The cube [-1, 1]³, two triangles a face, counter-clockwise outside, and
/// its twelve edges (the face diagonals are not among them).
fn cube() -> (MeshData, Vec<[u32; 2]>) {
    let p: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 != 0 { 1.0 } else { -1.0 },
                if i & 2 != 0 { 1.0 } else { -1.0 },
                if i & 4 != 0 { 1.0 } else { -1.0 },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1], // z = -1
        [4, 5, 7, 6], // z = +1
        [0, 1, 5, 4], // y = -1
        [2, 6, 7, 3], // y = +1
        [0, 4, 6, 2], // x = -1
        [1, 3, 7, 5], // x = +1
    ];
    let mut t = Vec::new();
    for q in quads {
        t.push([q[0], q[1], q[2]]);
        t.push([q[0], q[2], q[3]]);
    }
    let mut edges = Vec::new();
    for a in 0..8u32 {
        for b in a + 1..8 {
            if (a ^ b).count_ones() == 1 {
                edges.push([a, b]);
            }
        }
    }
    (mesh(p, t), edges)
}

/// A fan of `m` triangles around vertex 0: closed (interior vertex of
/// valence m) or open (a half disc, boundary vertex with m triangles).
fn fan(m: usize, closed: bool) -> MeshData {
    let mut p = vec![DVec3::ZERO];
    let spokes = if closed { m } else { m + 1 };
    let span = if closed { 2.0 * PI } else { PI };
    for i in 0..spokes {
        let a = span * i as f64 / m as f64;
        p.push(DVec3::new(a.cos(), a.sin(), 0.0));
    }
    let t = (0..m as u32)
        .map(|i| [0, 1 + i, 1 + (i + 1) % spokes as u32])
        .collect();
    mesh(p, t)
}

/// Undirected edge → the directed half-edges over it.
fn edge_uses(m: &MeshData) -> HashMap<(u32, u32), Vec<(u32, u32)>> {
    let mut e: HashMap<(u32, u32), Vec<(u32, u32)>> = HashMap::new();
    for t in &m.triangles {
        for c in 0..3 {
            let (a, b) = (t[c], t[(c + 1) % 3]);
            e.entry((a.min(b), a.max(b))).or_default().push((a, b));
        }
    }
    e
}

fn used_vertices(m: &MeshData) -> usize {
    m.triangles.iter().flatten().collect::<HashSet<_>>().len()
}

fn area(m: &MeshData) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| m.positions[i as usize]);
            0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
        })
        .sum()
}

fn volume(m: &MeshData) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| m.positions[i as usize]);
            p[0].dot(p[1].cross(p[2])) / 6.0
        })
        .sum()
}

/// Area-weighted normal of the triangles at `v`.
fn fan_normal(m: &MeshData, v: u32) -> DVec3 {
    let mut n = DVec3::ZERO;
    for t in &m.triangles {
        if t.contains(&v) {
            let p = t.map(|i| m.positions[i as usize]);
            n += (p[1] - p[0]).cross(p[2] - p[0]);
        }
    }
    n.normalize()
}

/// The shading normal at corner `v` of some triangle holding it.
fn normal_at(m: &MeshData, v: u32) -> DVec3 {
    for (f, t) in m.triangles.iter().enumerate() {
        if let Some(c) = t.iter().position(|&i| i == v) {
            let nt = m.normal_triangles[f].expect("normals on every triangle");
            return m.normals[nt[c] as usize];
        }
    }
    panic!("vertex {v} is in no triangle");
}

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// The boundary loop of `m` through vertex `start`, in the direction of
/// its half-edges.
fn boundary_loop(m: &MeshData, start: u32) -> Vec<u32> {
    let uses = edge_uses(m);
    let mut next = HashMap::new();
    for u in uses.values() {
        if u.len() == 1 {
            next.insert(u[0].0, u[0].1);
        }
    }
    let mut out = vec![start];
    let mut v = next[&start];
    while v != start {
        out.push(v);
        v = next[&v];
    }
    out
}

/// The uniform periodic cubic B-spline of `ctrl` at parameter `t` (in
/// control-point units).
fn bspline(ctrl: &[DVec3], t: f64) -> DVec3 {
    let n = ctrl.len() as i64;
    let s = t.floor();
    let u = t - s;
    let s = s as i64;
    let at = |i: i64| ctrl[i.rem_euclid(n) as usize];
    let b = [
        (1.0 - u).powi(3) / 6.0,
        (3.0 * u * u * u - 6.0 * u * u + 4.0) / 6.0,
        (-3.0 * u * u * u + 3.0 * u * u + 3.0 * u + 1.0) / 6.0,
        u * u * u / 6.0,
    ];
    b[0] * at(s - 1) + b[1] * at(s) + b[2] * at(s + 1) + b[3] * at(s + 2)
}

fn transform(m: &MeshData, a: &DMat4) -> MeshData {
    let mut m = m.clone();
    for p in &mut m.positions {
        *p = a.transform_point3(*p);
    }
    m
}

// ---------------------------------------------- eigenvalues (no crate) --

/// Eigenvalues of a real matrix whose eigenvalues are real, by shifted QR
/// (Householder) with deflation; descending.
fn eigenvalues(a: &[Vec<f64>]) -> Vec<f64> {
    let mut a: Vec<Vec<f64>> = a.to_vec();
    let mut out = Vec::new();
    let mut m = a.len();
    let mut iterations = 0;
    while m > 0 {
        if m == 1 {
            out.push(a[0][0]);
            break;
        }
        let off: f64 = (0..m - 1).map(|j| a[m - 1][j].abs()).fold(0.0, f64::max);
        let scale = a[m - 1][m - 1].abs() + a[m - 2][m - 2].abs() + 1e-300;
        if off < 1e-15 * scale {
            out.push(a[m - 1][m - 1]);
            m -= 1;
            continue;
        }
        iterations += 1;
        assert!(iterations < 100_000, "QR did not converge");
        // Wilkinson shift from the trailing 2×2 (real part if complex).
        let (p, q, r, s) = (
            a[m - 2][m - 2],
            a[m - 2][m - 1],
            a[m - 1][m - 2],
            a[m - 1][m - 1],
        );
        let tr = 0.5 * (p + s);
        let disc = (0.5 * (p - s)).powi(2) + q * r;
        let mu = if disc >= 0.0 {
            let r1 = tr + disc.sqrt();
            let r2 = tr - disc.sqrt();
            if (r1 - s).abs() < (r2 - s).abs() {
                r1
            } else {
                r2
            }
        } else {
            tr
        };
        let mu = if iterations % 11 == 0 {
            mu * 1.01 + 1e-3
        } else {
            mu
        };
        for (i, row) in a.iter_mut().enumerate().take(m) {
            row[i] -= mu;
        }
        let mut vs = Vec::new();
        for k in 0..m - 1 {
            let x: Vec<f64> = (k..m).map(|i| a[i][k]).collect();
            let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm == 0.0 {
                vs.push(None);
                continue;
            }
            let alpha = if x[0] > 0.0 { -norm } else { norm };
            let mut v = x;
            v[0] -= alpha;
            let vn = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if vn == 0.0 {
                vs.push(None);
                continue;
            }
            v.iter_mut().for_each(|x| *x /= vn);
            for j in 0..m {
                let d: f64 = (0..v.len()).map(|i| v[i] * a[k + i][j]).sum();
                for i in 0..v.len() {
                    a[k + i][j] -= 2.0 * v[i] * d;
                }
            }
            vs.push(Some(v));
        }
        for (k, v) in vs.iter().enumerate() {
            let Some(v) = v else { continue };
            for row in a.iter_mut().take(m) {
                let d: f64 = (0..v.len()).map(|j| row[k + j] * v[j]).sum();
                for j in 0..v.len() {
                    row[k + j] -= 2.0 * d * v[j];
                }
            }
        }
        for (i, row) in a.iter_mut().enumerate().take(m) {
            row[i] += mu;
        }
    }
    out.sort_by(|x, y| y.partial_cmp(x).unwrap());
    out
}

#[test]
fn eigenvalue_solver_on_known_matrices() {
    // Triangular: the diagonal. Similar to it (by a fixed shear): same.
    let t = vec![
        vec![0.5, 1.0, -2.0],
        vec![0.0, 0.25, 3.0],
        vec![0.0, 0.0, 1.0],
    ];
    let e = eigenvalues(&t);
    for (a, b) in e.iter().zip([1.0, 0.5, 0.25]) {
        assert!((a - b).abs() < 1e-12, "{e:?}");
    }
    // A symmetric circulant: 3/8 + cos(2πj/5)/4 (the ring block's modes).
    let n = 5;
    let c: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| match (j + n - i) % n {
                    0 => 0.375,
                    1 | 4 => 0.125,
                    _ => 0.0,
                })
                .collect()
        })
        .collect();
    let mut want: Vec<f64> = (0..n)
        .map(|j| 0.375 + 0.25 * (2.0 * PI * j as f64 / n as f64).cos())
        .collect();
    want.sort_by(|x, y| y.partial_cmp(x).unwrap());
    for (a, b) in eigenvalues(&c).iter().zip(&want) {
        assert!((a - b).abs() < 1e-12);
    }
}

// ------------------------------------------------ counts and topology --

#[test]
fn counts_euler_and_closedness_per_level() {
    let ico = icosahedron();
    let (mut v, mut e, mut f) = (12usize, 30usize, 20usize);
    for level in 0..=5 {
        let m = run(&ico, &sub(level, false));
        let uses = edge_uses(&m);
        assert_eq!(m.triangles.len(), f, "F at level {level}");
        assert_eq!(m.positions.len(), v, "V at level {level}");
        assert_eq!(used_vertices(&m), v);
        assert_eq!(uses.len(), e, "E at level {level}");
        assert_eq!(v as i64 - e as i64 + f as i64, 2, "Euler characteristic");
        // Closed, manifold and consistently wound: every edge twice,
        // once each way.
        for (k, u) in &uses {
            assert_eq!(u.len(), 2, "edge {k:?} at level {level}");
            assert_ne!(u[0], u[1]);
        }
        // Still valid input for subdivision (manifold vertices).
        assert!(subdivide(&m, &sub(0, false)).is_ok());
        (v, e, f) = (v + e, 2 * e + 3 * f, 4 * f);
    }

    // An open grid: χ = 1, the boundary doubles each level.
    let g = grid(4);
    let (mut v, mut e, mut f, mut b) = (25usize, 56usize, 32usize, 16usize);
    for level in 0..=4 {
        let m = run(&g, &sub(level, true));
        let uses = edge_uses(&m);
        assert_eq!(
            (m.positions.len(), uses.len(), m.triangles.len()),
            (v, e, f)
        );
        assert_eq!(v as i64 - e as i64 + f as i64, 1);
        assert_eq!(uses.values().filter(|u| u.len() == 1).count(), b);
        assert!(uses.values().all(|u| u.len() <= 2));
        (v, e, f, b) = (v + e, 2 * e + 3 * f, 4 * f, 2 * b);
    }
}

#[test]
fn child_triangles_nest_in_their_parents() {
    // Child 4f + c of triangle f: level-L triangle i lies in input
    // triangle i >> 2L (docs/subdivision.md), which uv tests rely on.
    let g = jitter(grid(2), 0.05, 1);
    let m = run(&g, &sub(2, false));
    for (i, t) in m.triangles.iter().enumerate() {
        let parent = g.triangles[i >> 4];
        for &v in t {
            if (v as usize) < g.positions.len() {
                assert!(parent.contains(&v), "triangle {i} has corner {v}");
            }
        }
    }
}

// ------------------------------------------------------- invariances --

#[test]
fn planar_mesh_stays_planar_with_the_plane_normal() {
    let n = DVec3::new(0.3, -0.2, 1.0).normalize();
    let (u, w) = (n.any_orthonormal_pair().0, n.any_orthonormal_pair().1);
    let mut h = hexagon(3);
    for (i, p) in h.positions.iter_mut().enumerate() {
        let (x, y) = (
            p.x + 0.2 * noise(2 * i as u64),
            p.y + 0.2 * noise(2 * i as u64 + 1),
        );
        *p = DVec3::new(0.5, 1.0, -2.0) + x * u + y * w;
    }
    let front = u.cross(w);
    for limit in [false, true] {
        let m = run(&h, &sub(3, limit));
        let d0 = m.positions[0].dot(front);
        for p in &m.positions {
            assert!((p.dot(front) - d0).abs() < 1e-12, "off the plane");
        }
        for nn in &m.normals {
            assert!((*nn - front).length() < 1e-9, "normal {nn} vs {front}");
        }
    }
}

#[test]
fn affine_maps_commute_with_subdivision() {
    let a = DMat4::from_cols_array_2d(&[
        [1.3, 0.2, -0.4, 0.0],
        [0.1, 0.7, 0.3, 0.0],
        [0.5, -0.2, 1.1, 0.0],
        [2.0, -1.0, 0.5, 1.0],
    ]);
    assert!(DMat3::from_mat4(a).determinant() > 0.0);
    let (cube, edges) = cube();
    let cases = [
        (jitter(icosahedron(), 0.1, 2), sub(3, true)),
        (jitter(grid(3), 0.1, 3), sub(3, true)),
        (
            jitter(cube.clone(), 0.1, 4),
            with_creases(sub(2, true), &edges[..5]),
        ),
        (jitter(icosahedron(), 0.1, 5), sub(2, false)),
    ];
    let mirror = DMat4::from_scale(DVec3::new(1.0, -1.0, 1.0)) * a;
    for ((m, d), a) in cases.iter().zip([a, a, mirror, mirror]) {
        let lin = DMat3::from_mat4(a);
        let cof = lin.inverse().transpose();
        let lhs = run(&transform(m, &a), d);
        let rhs = transform(&run(m, d), &a);
        for (p, q) in lhs.positions.iter().zip(&rhs.positions) {
            assert!((*p - *q).length() < 1e-12, "{p} vs {q}");
        }
        if d.limit {
            // Limit normals are cross products of tangents: they follow
            // the inverse transpose.
            // A mirroring map turns the counter-clockwise side over too.
            let base = run(m, d);
            for (nl, nb) in lhs.normals.iter().zip(&base.normals) {
                let want = (lin.determinant().signum() * (cof * *nb)).normalize();
                assert!((*nl - want).length() < 1e-9, "{nl} vs {want}");
            }
        }
    }
}

/// On the regular lattice, one level maps a unit impulse to the mask of
/// the quartic box spline M_{222}: the coefficients of
/// (1 + x)²(1 + y)²(1 + xy)² / 16 on the finer lattice.
#[test]
fn regular_patch_reproduces_the_quartic_box_spline_mask() {
    let n = 8;
    let mut g = grid(n);
    // Lattice coordinates (i, j): the three directions (1,0), (0,1), (1,1).
    for p in &mut g.positions {
        *p = DVec3::new(p.x * n as f64, p.y * n as f64, 0.0);
    }
    let centre = (4 * (n + 1) + 4) as usize;
    g.positions[centre].z = 1.0;
    let m = run(&g, &sub(1, false));
    let mut poly = [[0.0f64; 5]; 5];
    for a in 0..3 {
        for b in 0..3 {
            for c in 0..3 {
                let binom = [1.0, 2.0, 1.0];
                poly[a + c][b + c] += binom[a] * binom[b] * binom[c] / 16.0;
            }
        }
    }
    let mut seen = 0;
    // Away from the grid's boundary, where the boundary rules apply.
    for p in m
        .positions
        .iter()
        .filter(|p| p.x.min(p.y) > 1.9 && p.x.max(p.y) < 6.1)
    {
        let (fi, fj) = (2.0 * p.x - 8.0, 2.0 * p.y - 8.0);
        let (i, j) = (fi.round() as i64, fj.round() as i64);
        assert!((fi - i as f64).abs() < 1e-12 && (fj - j as f64).abs() < 1e-12);
        let want = if i.abs() <= 2 && j.abs() <= 2 {
            seen += 1;
            poly[(i + 2) as usize][(j + 2) as usize]
        } else {
            0.0
        };
        assert!(
            (p.z - want).abs() < 1e-14,
            "at ({i}, {j}): {} vs {want}",
            p.z
        );
    }
    assert_eq!(seen, 25);
}

// ---------------------------------------------- the subdivision matrix --

/// The matrix mapping vertex 0's ring to the next level's, built by
/// subdividing unit impulses through the implementation. Rows and columns:
/// vertex 0, then its spokes counter-clockwise from the +x axis.
fn ring_matrix(m: &MeshData, beta: BetaRule) -> Vec<Vec<f64>> {
    let n = m.positions.len();
    let mut cols = Vec::new();
    let mut order: Option<Vec<u32>> = None;
    for j in 0..n {
        let mut mm = m.clone();
        for (i, p) in mm.positions.iter_mut().enumerate() {
            p.z = if i == j { 1.0 } else { 0.0 };
        }
        let d = SubdivisionDesc {
            beta,
            ..sub(1, false)
        };
        let out = run(&mm, &d);
        let ring = order.get_or_insert_with(|| {
            let mut nb: Vec<u32> = out
                .triangles
                .iter()
                .filter(|t| t.contains(&0))
                .flatten()
                .copied()
                .filter(|&v| v != 0)
                .collect::<HashSet<_>>()
                .into_iter()
                .collect();
            let ang = |v: u32| {
                let p = out.positions[v as usize];
                let a = p.y.atan2(p.x);
                if a < -1e-9 {
                    a + 2.0 * PI
                } else {
                    a.max(0.0)
                }
            };
            nb.sort_by(|&a, &b| ang(a).partial_cmp(&ang(b)).unwrap());
            let mut all = vec![0];
            all.extend(nb);
            all
        });
        assert_eq!(ring.len(), n, "the ring keeps its size");
        cols.push(
            ring.iter()
                .map(|&v| out.positions[v as usize].z)
                .collect::<Vec<_>>(),
        );
    }
    (0..n)
        .map(|r| (0..n).map(|c| cols[c][r]).collect())
        .collect()
}

#[test]
fn interior_subdivision_matrix_eigenvalues() {
    for beta in [BetaRule::Loop, BetaRule::Warren] {
        for k in 3..=12 {
            let s = ring_matrix(&fan(k, true), beta);
            let e = eigenvalues(&s);
            let b = limn::subdivision::masks::beta(k, beta);
            let l1 = 0.375 + 0.25 * (2.0 * PI / k as f64).cos();
            let mut want = vec![1.0, 0.625 - k as f64 * b];
            want.extend((1..k).map(|j| 0.375 + 0.25 * (2.0 * PI * j as f64 / k as f64).cos()));
            want.sort_by(|x, y| y.partial_cmp(x).unwrap());
            for (got, w) in e.iter().zip(&want) {
                assert!((got - w).abs() < 1e-9, "{beta:?} k={k}: {e:?} vs {want:?}");
            }
            assert!((e[0] - 1.0).abs() < 1e-12);
            assert!((e[1] - l1).abs() < 1e-9 && (e[2] - l1).abs() < 1e-9);
            assert!(
                1.0 > e[1] && e[2] > e[3].abs() + 1e-6,
                "{beta:?} k={k}: {e:?}"
            );
            if beta == BetaRule::Loop {
                // Loop's β makes the symmetric mode λ₁² (C² in the regular
                // case and bounded curvature elsewhere).
                assert!((0.625 - k as f64 * b - l1 * l1).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn boundary_subdivision_matrix_and_the_across_tangent() {
    use limn::subdivision::masks::across;
    for m in 2..=9 {
        let s = ring_matrix(&fan(m, false), BetaRule::Loop);
        let e = eigenvalues(&s);
        let mut want = vec![1.0, 0.5, 0.25];
        want.extend((1..m).map(|j| 0.375 + 0.25 * (PI * j as f64 / m as f64).cos()));
        want.sort_by(|x, y| y.partial_cmp(x).unwrap());
        // At m = 6 the across mode j = 2 has eigenvalue ½, like the
        // boundary tangent, and the matrix is defective there (no left
        // eigenvector of ½ is symmetric or antisymmetric with a sine
        // interior): QR then finds the pair only to √ε, but their sum
        // to ε.
        let double = m == 6;
        for (i, (got, w)) in e.iter().zip(&want).enumerate() {
            let paired = double && (w - 0.5).abs() < 1e-12;
            let tol = if paired { 1e-7 } else { 1e-9 };
            assert!((got - w).abs() < tol, "m={m}: {e:?} vs {want:?}");
            if paired && (want[i + 1] - 0.5).abs() < 1e-12 {
                assert!((got + e[i + 1] - 1.0).abs() < 1e-12);
            }
        }
        // The across weights are a left eigenvector of the matrix the
        // implementation applies.
        let a = across(m);
        let n = m + 2;
        let mut l = vec![0.0; n];
        l[0] = a.center;
        l[1] = a.ends;
        l[n - 1] = a.ends;
        for i in 1..m {
            l[1 + i] = (PI * i as f64 / m as f64).sin();
        }
        for j in 0..n {
            let ls: f64 = (0..n).map(|i| l[i] * s[i][j]).sum();
            assert!((ls - a.lambda * l[j]).abs() < 1e-12, "m={m} column {j}");
        }
        // The boundary tangent p_m − p_0: eigenvalue ½.
        for j in 0..n {
            let ls = s[n - 1][j] - s[1][j];
            let lj = if j == n - 1 {
                1.0
            } else if j == 1 {
                -1.0
            } else {
                0.0
            };
            assert!((ls - 0.5 * lj).abs() < 1e-12);
        }
    }
}

// ------------------------------------------------- limit positions --

/// Where vertex `v` is at each of levels L+1 … L+n (it keeps its index).
fn trajectory(m: &MeshData, level: u32, n: u32, v: u32) -> Vec<DVec3> {
    (1..=n)
        .map(|i| run(m, &sub(level + i, false)).positions[v as usize])
        .collect()
}

#[test]
fn limit_positions_are_where_finer_levels_converge() {
    let ico = jitter(icosahedron(), 0.15, 7);
    let base = run(&ico, &sub(1, false));
    let lim = run(&ico, &sub(1, true));
    // Vertex 0 has valence 5 (an icosahedron vertex); vertex 12 is new at
    // level 1, valence 6.
    for (v, k) in [(0u32, 5usize), (3, 5), (12, 6), (20, 6)] {
        let ring: HashSet<u32> = base
            .triangles
            .iter()
            .filter(|t| t.contains(&v))
            .flatten()
            .copied()
            .filter(|&i| i != v)
            .collect();
        assert_eq!(ring.len(), k);
        let path = trajectory(&ico, 1, 6, v);
        let target = lim.positions[v as usize];
        let err: Vec<f64> = path.iter().map(|p| (*p - target).length()).collect();
        // The vertex's own sequence converges with the eigenvalue of the
        // symmetric mode, 5/8 − kβ (for Loop's β that is λ₁²); the
        // tangent modes do not move it.
        let b = limn::subdivision::masks::beta(k, BetaRule::Loop);
        let rate = 0.625 - k as f64 * b;
        let l1 = limn::subdivision::masks::subdominant(k);
        assert!((rate - l1 * l1).abs() < 1e-12);
        for w in err.windows(2) {
            assert!(
                (w[1] / w[0] - rate).abs() < 1e-6,
                "v{v}: ratio {} vs {rate}; errors {err:?}",
                w[1] / w[0]
            );
        }
        // Its neighbours close in with λ₁: the ring's size shrinks by it.
        let spread = |level: u32| {
            let m = run(&ico, &sub(level, false));
            let c = m.positions[v as usize];
            let mut r = 0.0f64;
            for t in m.triangles.iter().filter(|t| t.contains(&v)) {
                for &i in t {
                    r = r.max((m.positions[i as usize] - c).length());
                }
            }
            r
        };
        let (s5, s6) = (spread(5), spread(6));
        assert!(
            (s6 / s5 - l1).abs() < 0.02,
            "v{v}: {} vs λ₁ = {l1}",
            s6 / s5
        );
    }
}

#[test]
fn limit_normals_agree_with_fine_levels() {
    let ico = jitter(icosahedron(), 0.15, 8);
    let lim = run(&ico, &sub(1, true));
    for v in [0u32, 5, 12, 30] {
        let want = normal_at(&lim, v);
        let errs: Vec<f64> = (3..=7)
            .map(|l| angle(fan_normal(&run(&ico, &sub(l, false)), v), want))
            .collect();
        // By about 1/4 (valence 6) and 1/7 (valence 5) a level.
        for w in errs.windows(2) {
            assert!(w[1] < 0.3 * w[0], "v{v}: {errs:?}");
        }
        assert!(errs[4] < 2e-3, "v{v}: {errs:?}");
    }
}

#[test]
fn normals_face_the_counter_clockwise_side() {
    let ico = jitter(icosahedron(), 0.1, 9);
    let (cube, edges) = cube();
    for (m, d) in [
        (ico.clone(), sub(2, true)),
        (ico.clone(), sub(2, false)),
        (cube.clone(), with_creases(sub(2, true), &edges[..5])),
        (cube.clone(), with_creases(sub(2, true), &edges)),
        (cube.clone(), sub(2, true)),
    ] {
        let out = run(&m, &d);
        for (f, t) in out.triangles.iter().enumerate() {
            let nt = out.normal_triangles[f].unwrap();
            let p = t.map(|i| out.positions[i as usize]);
            let geo = (p[1] - p[0]).cross(p[2] - p[0]);
            let centre = (p[0] + p[1] + p[2]) / 3.0;
            assert!(geo.dot(centre) > 0.0, "outward winding");
            for c in 0..3 {
                let n = out.normals[nt[c] as usize];
                assert!((n.length() - 1.0).abs() < 1e-9);
                assert!(n.dot(geo) > 0.0, "normal {n} against triangle {f}");
            }
        }
        // Turning every triangle over turns the normals.
        let mut flipped = m.clone();
        for t in &mut flipped.triangles {
            t.swap(1, 2);
        }
        let back = run(&flipped, &d);
        // The same surface (new vertices are numbered in another order).
        let key = |p: DVec3| (p * 1e9).round().as_i64vec3().to_array();
        let normals: HashMap<[i64; 3], DVec3> = (0..out.positions.len() as u32)
            .map(|v| (key(out.positions[v as usize]), normal_at(&out, v)))
            .collect();
        assert_eq!(normals.len(), out.positions.len());
        for v in 0..back.positions.len() as u32 {
            let n = normals[&key(back.positions[v as usize])];
            assert!((normal_at(&back, v) + n).length() < 1e-9);
        }
    }
}

// -------------------------------------------------------- boundaries --

#[test]
fn boundaries_follow_the_cubic_bspline_of_the_boundary_polygon() {
    let mut h = hexagon(2);
    for (i, p) in h.positions.iter_mut().enumerate() {
        *p += 0.2
            * DVec3::new(
                noise(3 * i as u64),
                noise(3 * i as u64 + 1),
                noise(3 * i as u64 + 2),
            );
    }
    let start = boundary_loop(&h, 0)[0];
    let ctrl: Vec<DVec3> = boundary_loop(&h, start)
        .iter()
        .map(|&v| h.positions[v as usize])
        .collect();
    assert_eq!(ctrl.len(), 12);
    for level in 0..=4u32 {
        let m = run(&h, &sub(level, true));
        let lp = boundary_loop(&m, start);
        assert_eq!(lp.len(), 12 << level);
        for (j, &v) in lp.iter().enumerate() {
            let t = j as f64 / (1u64 << level) as f64;
            let want = bspline(&ctrl, t);
            let got = m.positions[v as usize];
            assert!(
                (got - want).length() < 1e-12,
                "level {level}, t = {t}: {got} vs {want}"
            );
        }
    }
}

/// The boundary's limit mask is the cubic B-spline's (1/6, 2/3, 1/6):
/// finer levels close in on it, by ¼ a level, while pbrt-v4's
/// `loopsubdiv` limit mask (1/5, 3/5, 1/5) stays a fixed distance off.
#[test]
fn boundary_limit_mask_is_one_sixth_not_one_fifth() {
    let mut h = hexagon(2);
    for (i, p) in h.positions.iter_mut().enumerate() {
        p.z = 0.3 * noise(i as u64 + 77);
    }
    let lp = boundary_loop(&h, boundary_loop(&h, 0)[0]);
    let (a, v, b) = (lp[lp.len() - 1], lp[0], lp[1]);
    let p = |i: u32| h.positions[i as usize];
    let sixth = (p(a) + 4.0 * p(v) + p(b)) / 6.0;
    let fifth = (p(a) + 3.0 * p(v) + p(b)) / 5.0;
    assert!((sixth - fifth).length() > 1e-2);
    let path = trajectory(&h, 0, 8, v);
    let to_sixth: Vec<f64> = path.iter().map(|q| (*q - sixth).length()).collect();
    let to_fifth: Vec<f64> = path.iter().map(|q| (*q - fifth).length()).collect();
    for w in to_sixth.windows(2) {
        assert!((w[1] / w[0] - 0.25).abs() < 1e-6, "{to_sixth:?}");
    }
    assert!(to_sixth[7] < 1e-5);
    assert!(to_fifth[7] > 0.5 * (sixth - fifth).length(), "{to_fifth:?}");
    // And the implementation's own limit agrees with the 1/6 mask.
    let lim = run(&h, &sub(0, true));
    assert!((lim.positions[v as usize] - sixth).length() < 1e-14);
}

/// Boundary normals: the boundary tangent crossed with the across tangent
/// (docs/subdivision.md). The fine triangles at the vertex along the
/// boundary converge to it for every valence; all of the vertex's fine
/// triangles do for m ≤ 5 triangles at the vertex (beyond, the second
/// across mode, 3/8 + cos(2π/m)/4 ≥ ½, outgrows the boundary tangent's ½).
#[test]
fn boundary_normals_converge_to_the_limit_normal() {
    for m in 2..=9usize {
        let f = jitter(fan(m, false), 0.15, m as u64);
        let want = normal_at(&run(&f, &sub(0, true)), 0);
        let mut along = Vec::new();
        let mut whole = Vec::new();
        for l in [2u32, 4, 6, 8] {
            let fine = run(&f, &sub(l, false));
            let uses = edge_uses(&fine);
            let mut worst: f64 = 0.0;
            for t in fine.triangles.iter().filter(|t| t.contains(&0)) {
                let on_boundary = t
                    .iter()
                    .filter(|&&i| i != 0)
                    .any(|&i| uses[&(0, i)].len() == 1);
                if on_boundary {
                    let p = t.map(|i| fine.positions[i as usize]);
                    worst = worst.max(angle((p[1] - p[0]).cross(p[2] - p[0]), want));
                }
            }
            along.push(worst);
            whole.push(angle(fan_normal(&fine, 0), want));
        }
        // At least as fast as the ratio of the across tangent's
        // eigenvalue λ to the largest competing one (the second across
        // mode, or the boundary tangent's ½ via its 1/4 partner), six
        // levels from L2 to L8.
        let lambda = |j: usize| 0.375 + 0.25 * (PI * j as f64 / m as f64).cos();
        let rho = if m <= 3 {
            0.5
        } else {
            lambda(2).max(0.5) / lambda(1)
        };
        for w in along.windows(2) {
            assert!(w[1] < 0.95 * w[0], "m = {m}: {along:?}");
        }
        assert!(
            along[3] < 1.2 * rho.powi(6) * along[0],
            "m = {m}: {along:?}, ρ = {rho}"
        );
        if m <= 5 {
            // (For m = 2 the fan's normal is the limit normal at every
            // level: (p₀ − p₂) × (p₁ − v) either way.)
            for w in whole.windows(2) {
                assert!(w[1] <= 0.85 * w[0] || w[1] < 1e-12, "m = {m}: {whole:?}");
            }
            assert!(whole[3] < 0.03, "m = {m}: {whole:?}");
        }
    }
}

/// The contract's boundary vertex rule (⅛, ¾, ⅛) holds at every
/// boundary vertex, one with a single triangle too: one level moves it to
/// ¾ of itself and ⅛ of each boundary neighbour, and its limit is the
/// cubic B-spline's point (p₋ + 4p + p₊)/6 of the control boundary.
#[test]
fn a_boundary_vertex_of_one_triangle_follows_the_boundary_rule() {
    // The grid's corners (1, 0) and (0, 1) have one triangle each; their
    // boundary neighbours are (2/3, 0) and (1, 1/3), and (0, 2/3) and
    // (1/3, 1).
    let g = jitter(grid(3), 0.05, 10);
    let p = |i: u32| g.positions[i as usize];
    for (v, a, b) in [(3u32, 2u32, 7u32), (12, 8, 13)] {
        let once = run(&g, &sub(1, false)).positions[v as usize];
        let want = 0.75 * p(v) + 0.125 * (p(a) + p(b));
        assert!(
            (once - want).length() < 1e-14,
            "vertex {v}: {once} against {want}"
        );
        for levels in [1, 3] {
            let limit = run(&g, &sub(levels, true)).positions[v as usize];
            let want = (p(a) + 4.0 * p(v) + p(b)) / 6.0;
            assert!(
                (limit - want).length() < 1e-12,
                "vertex {v}, {levels} levels: {limit} against {want}"
            );
        }
    }
}

// ---------------------------------------------------------- creases --

#[test]
fn a_cube_with_every_edge_creased_stays_a_cube() {
    let (c, edges) = cube();
    for limit in [false, true] {
        let m = run(&c, &with_creases(sub(3, limit), &edges));
        assert_eq!(m.triangles.len(), 12 * 64);
        for p in &m.positions {
            assert!(
                (p.abs().max_element() - 1.0).abs() < 1e-12,
                "{p} off the cube"
            );
        }
        let a = area(&m);
        assert!((a - 24.0).abs() < 1e-10, "area {a}");
        assert!((volume(&m) - 8.0).abs() < 1e-10);
        // Each triangle's shading normals are its face's normal.
        for (f, t) in m.triangles.iter().enumerate() {
            let p = t.map(|i| m.positions[i as usize]);
            let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            let nt = m.normal_triangles[f].unwrap();
            for c in 0..3 {
                assert!((m.normals[nt[c] as usize] - face).length() < 1e-9);
            }
        }
    }
    // Without creases it rounds off.
    let m = run(&c, &sub(3, true));
    assert!(volume(&m) < 7.0);
}

/// A closed loop of crease edges on a smooth mesh is a crease curve: the
/// periodic cubic B-spline of the loop's polygon, as a boundary would be.
#[test]
fn a_crease_loop_is_the_bspline_of_its_polygon() {
    let ico = jitter(icosahedron(), 0.1, 11);
    // A cycle of edges: the five neighbours of vertex 0, in order.
    let ring: Vec<u32> = {
        let m = run(&ico, &sub(0, false));
        let mut next = HashMap::new();
        for t in m.triangles.iter().filter(|t| t.contains(&0)) {
            let c = t.iter().position(|&i| i == 0).unwrap();
            next.insert(t[(c + 1) % 3], t[(c + 2) % 3]);
        }
        let s = *next.keys().min().unwrap();
        let mut out = vec![s];
        let mut v = next[&s];
        while v != s {
            out.push(v);
            v = next[&v];
        }
        out
    };
    assert_eq!(ring.len(), 5);
    let creases: Vec<[u32; 2]> = (0..5).map(|i| [ring[i], ring[(i + 1) % 5]]).collect();
    let ctrl: Vec<DVec3> = ring.iter().map(|&v| ico.positions[v as usize]).collect();
    let level = 3;
    let m = run(&ico, &with_creases(sub(level, true), &creases));
    // Walk the refined loop: from ring[0], along edges whose both ends are
    // on the crease (the level-3 crease vertices are the ones on it).
    let lim0 = run(&ico, &with_creases(sub(0, true), &creases));
    for (i, &v) in ring.iter().enumerate() {
        let want = bspline(&ctrl, i as f64);
        assert!((lim0.positions[v as usize] - want).length() < 1e-12);
        assert!((m.positions[v as usize] - want).length() < 1e-12);
    }
    // Every refined vertex on the crease lies on the curve: the loop at
    // level L has 5·2^L vertices at parameters j/2^L.
    let samples: Vec<DVec3> = (0..5 << level)
        .map(|j| bspline(&ctrl, j as f64 / (1 << level) as f64))
        .collect();
    let on_curve = m
        .positions
        .iter()
        .filter(|p| samples.iter().any(|s| (**p - *s).length() < 1e-12))
        .count();
    assert_eq!(on_curve, 5 << level);
    // Across the crease the two sides keep their own normals.
    let sides: HashSet<u32> = m
        .triangles
        .iter()
        .enumerate()
        .filter(|(_, t)| t.contains(&ring[0]))
        .map(|(f, t)| {
            let c = t.iter().position(|&i| i == ring[0]).unwrap();
            m.normal_triangles[f].unwrap()[c]
        })
        .collect();
    assert_eq!(sides.len(), 2);
}

// ------------------------------------------------------ convergence --

#[test]
fn area_and_volume_converge_geometrically() {
    let ico = icosahedron();
    let stats: Vec<(f64, f64)> = (0..=6)
        .map(|l| {
            let m = run(&ico, &sub(l, false));
            (area(&m), volume(&m))
        })
        .collect();
    let lim: Vec<(f64, f64)> = (0..=6)
        .map(|l| {
            let m = run(&ico, &sub(l, true));
            (area(&m), volume(&m))
        })
        .collect();
    let da: Vec<f64> = stats.windows(2).map(|w| (w[1].0 - w[0].0).abs()).collect();
    let dv: Vec<f64> = stats.windows(2).map(|w| (w[1].1 - w[0].1).abs()).collect();
    for d in [&da, &dv] {
        for w in d.windows(2) {
            assert!(w[1] < 0.5 * w[0], "{d:?}");
        }
    }
    // Projected onto the limit surface, the level-L polyhedra close in on
    // the same area and volume, from the other side (the control
    // polyhedron lies outside this convex surface, the inscribed one
    // inside), by about 1/4 a level.
    let reference = run(&ico, &sub(8, true));
    let (a_inf, v_inf) = (area(&reference), volume(&reference));
    for l in 2..6 {
        for (seq, inside) in [(&stats, false), (&lim, true)] {
            let (e, e1) = (seq[l].1 - v_inf, seq[l + 1].1 - v_inf);
            assert_eq!(e < 0.0, inside, "level {l}");
            assert!(
                (e1 / e) > 0.2 && (e1 / e) < 0.3,
                "level {l}: ratio {}",
                e1 / e
            );
            let (e, e1) = (seq[l].0 - a_inf, seq[l + 1].0 - a_inf);
            assert!(
                (e1 / e) > 0.2 && (e1 / e) < 0.3,
                "level {l}: area ratio {}",
                e1 / e
            );
        }
    }
    assert!((stats[6].1 - v_inf).abs() < 1e-3 * v_inf);
    // The open grid's area, bent out of its plane.
    let mut g = grid(4);
    for (i, p) in g.positions.iter_mut().enumerate() {
        p.z = 0.3 * noise(i as u64 + 5);
    }
    let areas: Vec<f64> = (0..=6).map(|l| area(&run(&g, &sub(l, false)))).collect();
    let d: Vec<f64> = areas.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    for w in d[1..].windows(2) {
        assert!(w[1] < 0.5 * w[0], "{areas:?}");
    }
}

#[test]
fn level_l_vertices_approach_the_limit_positions() {
    for m in [jitter(icosahedron(), 0.1, 12), jitter(grid(3), 0.1, 13)] {
        let lim = run(&m, &sub(0, true));
        let n = m.positions.len();
        let err = |l: u32| {
            let f = run(&m, &sub(l, false));
            (0..n)
                .map(|v| (f.positions[v] - lim.positions[v]).length())
                .fold(0.0, f64::max)
        };
        let e: Vec<f64> = (1..=6).map(err).collect();
        for w in e.windows(2) {
            assert!(w[1] < 0.35 * w[0], "{e:?}");
        }
        // And the limit of the refined mesh is the same surface.
        let lim3 = run(&m, &sub(3, true));
        for v in 0..n {
            assert!((lim3.positions[v] - lim.positions[v]).length() < 1e-12);
        }
    }
}

// ------------------------------------------------------- bad meshes --

#[test]
fn suzanne_is_refused_as_not_manifold() {
    let Some(dir) = shared_meshes() else { return };
    let path = dir.join("suzanne.obj");
    let scene = format!(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [materials.m]\ntype = \"diffuse\"\n\
         [[shapes]]\nname = \"suzanne\"\ntype = \"mesh\"\nfile = {:?}\nmaterial = \"m\"\n\
         subdivision = {{ levels = 1 }}\n",
        path.display().to_string()
    );
    let desc = limn::scene::parse_scene_str(&scene, Path::new("test.toml")).unwrap();
    let Err(e) = limn::build::build_scene(&desc) else {
        panic!("suzanne subdivided")
    };
    let msg = e.to_string();
    assert_eq!(e.exit_code(), 2);
    assert!(msg.contains("suzanne.obj"), "{msg}");
    assert!(msg.contains("shape 'suzanne'"), "{msg}");
    assert!(msg.contains("the edge between positions"), "{msg}");
    assert!(msg.contains("is shared by 4 triangles"), "{msg}");
    // Without subdivision it loads.
    let plain = scene.replace("subdivision = { levels = 1 }\n", "");
    let desc = limn::scene::parse_scene_str(&plain, Path::new("test.toml")).unwrap();
    assert!(limn::build::build_scene(&desc).is_ok());
}

#[test]
fn spot_subdivides_closed_with_its_uv_seams_intact() {
    let Some(dir) = shared_meshes() else { return };
    let spot = load(&dir.join("spot_control_mesh.obj"));
    assert_eq!(spot.triangles.len(), 372);
    // The file's vertex records are split at uv seams; positions are not.
    assert!(spot.uvs.len() > spot.positions.len());
    let m = run(&spot, &sub(2, true));
    assert_eq!(m.triangles.len(), 372 * 16);
    for u in edge_uses(&m).values() {
        assert_eq!(u.len(), 2, "the surface tore open");
    }
    let (v, e) = (m.positions.len() as i64, edge_uses(&m).len() as i64);
    assert_eq!(v - e + m.triangles.len() as i64, 2, "a sphere");
    // Linear uvs: each corner's uv is in its control triangle's uv
    // triangle (level-2 triangle i lies in control triangle i >> 4).
    for (i, t) in m.uv_triangles.iter().enumerate() {
        let t = t.expect("uvs everywhere");
        let pt = spot.uv_triangles[i >> 4]
            .unwrap()
            .map(|k| spot.uvs[k as usize]);
        for k in t {
            let q = m.uvs[k as usize];
            let (e1, e2, d) = (pt[1] - pt[0], pt[2] - pt[0], q - pt[0]);
            let det = e1.perp_dot(e2);
            let (b1, b2) = (d.perp_dot(e2) / det, e1.perp_dot(d) / det);
            let b0 = 1.0 - b1 - b2;
            for b in [b0, b1, b2] {
                assert!(b > -1e-9, "uv outside its control triangle");
                // Dyadic: quarters at level 2.
                assert!((4.0 * b - (4.0 * b).round()).abs() < 1e-9);
            }
        }
    }
    // Across a uv seam the two sides keep different uvs.
    let mut seams = 0;
    let mut corner_uv: HashMap<(u32, usize), u32> = HashMap::new();
    for (f, t) in m.triangles.iter().enumerate() {
        for c in 0..3 {
            corner_uv.insert((t[c], f), m.uv_triangles[f].unwrap()[c]);
        }
    }
    let mut per_vertex: HashMap<u32, HashSet<u32>> = HashMap::new();
    for ((v, _), uv) in &corner_uv {
        per_vertex.entry(*v).or_default().insert(*uv);
    }
    for s in per_vertex.values() {
        if s.len() > 1 {
            seams += 1;
        }
    }
    assert!(seams > 0);
}

#[test]
fn bad_topology_is_an_error_naming_the_place() {
    // Two triangles of the icosahedron's fan at vertex 0 turned over.
    let mut ico = icosahedron();
    let f = ico.triangles.iter().position(|t| t.contains(&0)).unwrap();
    ico.triangles[f].swap(1, 2);
    let e = subdivide(&ico, &sub(1, true)).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(
        e.message.contains("not consistently wound"),
        "{}",
        e.message
    );
    assert!(e.message.contains("from position"), "{}", e.message);

    // Two tetrahedra touching at one vertex: a non-manifold vertex.
    let tet = |o: DVec3| vec![o, o + DVec3::X, o + DVec3::Y, o + DVec3::Z];
    let mut p = tet(DVec3::ZERO);
    p.extend(tet(DVec3::ZERO)[1..].iter().map(|q| -*q));
    let faces = |a: u32, b: u32, c: u32, d: u32| vec![[a, c, b], [a, b, d], [a, d, c], [b, c, d]];
    let mut t = faces(0, 1, 2, 3);
    t.extend(faces(0, 4, 5, 6).iter().map(|f| [f[0], f[2], f[1]]));
    let m = mesh(p, t);
    let e = subdivide(&m, &sub(1, true)).unwrap_err();
    assert!(e.message.contains("around position 0"), "{}", e.message);
    assert!(e.message.contains("one fan"), "{}", e.message);

    // Three triangles on one edge.
    let m = mesh(
        vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, -DVec3::Y],
        vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]],
    );
    let e = subdivide(&m, &sub(1, true)).unwrap_err();
    assert!(e.message.contains("positions 0 and 1"), "{}", e.message);
    assert!(
        e.message.contains("shared by 3 triangles (0, 1, 2)"),
        "{}",
        e.message
    );

    // Too deep.
    let e = subdivide(&icosahedron(), &sub(9, true)).unwrap_err();
    assert!(e.message.contains("level 9"), "{}", e.message);
}

#[test]
fn degenerate_triangles_and_isolated_positions_are_dropped_with_warnings() {
    let mut g = grid(2);
    g.positions.push(DVec3::new(5.0, 5.0, 5.0)); // used by nothing
    g.triangles.push([0, 1, 1]);
    let s = subdivide(&g, &sub(1, true)).unwrap();
    assert_eq!(s.mesh.triangles.len(), 8 * 4);
    assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
    assert!(s.warnings[0].contains("1 degenerate triangle"));
    assert!(s.warnings[1].contains("1 position(s) used by no triangle"));
    let clean = run(&grid(2), &sub(1, true));
    assert_eq!(s.mesh.positions, clean.positions);
}

#[test]
fn crease_errors_name_the_key() {
    let scene = |creases: &str| {
        format!(
            "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
             [materials.m]\ntype = \"diffuse\"\n\
             [[shapes]]\ntype = \"mesh\"\nmaterial = \"m\"\n\
             positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]\n\
             indices = [[0, 1, 2], [1, 3, 2]]\n\
             subdivision = {{ levels = 1, creases = {creases} }}\n"
        )
    };
    let build = |c: &str| {
        let d = limn::scene::parse_scene_str(&scene(c), Path::new("t.toml"))?;
        limn::build::build_scene(&d).map(|_| ())
    };
    assert!(build("[[1, 2]]").is_ok());
    assert!(build("[[2, 1], [0, 1]]").is_ok());
    let e = build("[[1, 2], [0, 7]]").unwrap_err();
    assert_eq!(
        e.place.key.as_deref(),
        Some("shapes[0].subdivision.creases[1]")
    );
    assert_eq!(e.place.line, Some(12));
    assert!(e.message.contains("out of range"), "{e}");
    let e = build("[[0, 3]]").unwrap_err();
    assert_eq!(
        e.place.key.as_deref(),
        Some("shapes[0].subdivision.creases[0]")
    );
    assert!(e.message.contains("not joined by an edge"), "{e}");
    let e = build("[[1, 1]]").unwrap_err();
    assert_eq!(
        e.place.key.as_deref(),
        Some("shapes[0].subdivision.creases[0]")
    );
    let e = build("[[1, -2]]").unwrap_err();
    assert_eq!(
        e.place.key.as_deref(),
        Some("shapes[0].subdivision.creases[0][1]")
    );
    let e = build("[1, 2]").unwrap_err();
    assert_eq!(
        e.place.key.as_deref(),
        Some("shapes[0].subdivision.creases[0]")
    );
    let e = build("[[1, 2, 3]]").unwrap_err();
    assert_eq!(
        e.place.key.as_deref(),
        Some("shapes[0].subdivision.creases[0]")
    );
}

// ------------------------------------------------------ the scene path --

fn ico_scene(levels: u32, extra: &str) -> String {
    format!(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [materials.m]\ntype = \"diffuse\"\n\
         [[shapes]]\nname = \"ico\"\ntype = \"mesh\"\nfile = {:?}\nmaterial = \"m\"\n\
         subdivision = {{ levels = {levels}{extra} }}\n",
        manifest()
            .join("scenes/meshes/icosahedron.obj")
            .display()
            .to_string()
    )
}

#[test]
fn a_subdivided_mesh_builds_and_renders() {
    for levels in [0u32, 1, 3] {
        let desc =
            limn::scene::parse_scene_str(&ico_scene(levels, ""), Path::new("t.toml")).unwrap();
        let scene = limn::build::build_scene(&desc).unwrap();
        assert_eq!(scene.meshes[0].triangles.len(), 20 << (2 * levels));
        assert_eq!(scene.bvh.primitives.len(), 20 << (2 * levels));
        // An 8-wide tree with at most 3 primitives a leaf is at least
        // log₈(n/3) deep.
        let b = scene.bvh.stats();
        let n = b.primitives as f64;
        let least = (n / 3.0).log(8.0).ceil().max(1.0) as usize;
        assert!(b.depth >= least && b.depth <= b.nodes, "{b:?}");
        assert_eq!(
            scene.meshes[0].normals.len(),
            scene.meshes[0].positions.len()
        );
        // A camera ray through the centre hits the limit surface, which
        // lies inside the icosahedron (circumradius 1) and outside its
        // insphere's shrunken copy.
        let mut settings = desc.render.clone();
        settings.width = 8;
        settings.height = 8;
        settings.spp = 1;
        let mut d = desc.clone();
        d.render = settings;
        let s = limn::build::build_scene(&d).unwrap();
        let (film, _) = limn::render::render(&s, 0..1, &|_, _, _| {});
        assert_eq!(film.width, 8);
    }
}

#[test]
fn the_cli_overrides_levels_and_info_reports_them() {
    let dir = std::env::temp_dir().join(format!("limn-subdiv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ico.toml");
    std::fs::write(&path, ico_scene(1, ", limit = false")).unwrap();
    let info = |args: &[&str]| {
        let o = common::cli::render_bin()
            .arg("info")
            .arg(&path)
            .args(args)
            .output()
            .unwrap();
        let text =
            String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        (o.status.code(), text)
    };
    let (code, text) = info(&[]);
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("ico: 20 → 80 triangles (Loop subdivision, 1 level)"),
        "{text}"
    );
    assert!(text.contains("depth"), "{text}");
    let (code, text) = info(&["--subdiv-levels", "3"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("ico: 20 → 1280 triangles (Loop subdivision, 3 levels)"),
        "{text}"
    );
    let (code, text) = info(&["--subdiv-levels", "9"]);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("--subdiv-levels"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ------------------------------------------ an independent implementation --

/// For each of `ours`' positions, the index of the position in `theirs`
/// within `tol` of it; panics unless that pairs the two one to one.
fn match_positions(ours: &[DVec3], theirs: &[DVec3], tol: f64) -> Vec<u32> {
    let cell = |p: DVec3| (p / (4.0 * tol)).floor().as_i64vec3();
    let mut grid: HashMap<glam::I64Vec3, Vec<u32>> = HashMap::new();
    for (i, &p) in theirs.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i as u32);
    }
    let mut taken = vec![false; theirs.len()];
    let map: Vec<u32> = ours
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let c = cell(p);
            let mut found = None;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        for &j in grid
                            .get(&(c + glam::I64Vec3::new(dx, dy, dz)))
                            .into_iter()
                            .flatten()
                        {
                            if theirs[j as usize].distance(p) <= tol {
                                assert!(
                                    found.is_none(),
                                    "two of libigl's positions within {tol:e} of our {i}"
                                );
                                found = Some(j);
                            }
                        }
                    }
                }
            }
            let j = found.unwrap_or_else(|| {
                panic!("our position {i} at {p} is not libigl's (within {tol:e})")
            });
            assert!(
                !taken[j as usize],
                "libigl's position {j} matches two of ours"
            );
            taken[j as usize] = true;
            j
        })
        .collect();
    assert_eq!(ours.len(), theirs.len(), "vertex counts differ");
    map
}

/// A triangle as its corners from the smallest index on, keeping the
/// orientation.
fn canonical(t: [u32; 3]) -> [u32; 3] {
    let k = (0..3).min_by_key(|&k| t[k]).unwrap();
    [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
}

/// `control` refined `levels` times (no limit projection, Warren's weights)
/// against libigl's `igl.loop` of the same control mesh
/// (`scripts/independent_subdivision.py`, its output committed beside the
/// control mesh): the same positions to rounding, and the same triangles
/// with the same orientation.
fn check_against_libigl(control: &MeshData, levels: u32, reference: &Path) {
    let ours = run(
        control,
        &SubdivisionDesc {
            beta: BetaRule::Warren,
            ..sub(levels, false)
        },
    );
    let theirs = load(reference);
    let extent = theirs
        .positions
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let tol = 1e-10 * (extent.1 - extent.0).length();
    let map = match_positions(&ours.positions, &theirs.positions, tol);
    let mut our_triangles: Vec<[u32; 3]> = ours
        .triangles
        .iter()
        .map(|t| canonical(t.map(|i| map[i as usize])))
        .collect();
    let mut their_triangles: Vec<[u32; 3]> =
        theirs.triangles.iter().map(|&t| canonical(t)).collect();
    our_triangles.sort_unstable();
    their_triangles.sort_unstable();
    assert_eq!(
        our_triangles.len(),
        their_triangles.len(),
        "triangle counts differ"
    );
    assert!(
        our_triangles == their_triangles,
        "the triangles differ from libigl's"
    );
}

fn libigl_reference(name: &str) -> PathBuf {
    manifest().join("tests/data/subdivision").join(name)
}

/// An open surface: boundary edges, boundary vertices and the grid's four
/// corners (a boundary vertex with one triangle), every rule of the
/// contract's boundary.
#[test]
fn refinement_of_an_open_grid_matches_libigl() {
    let control = load(&libigl_reference("bumpy-grid.obj"));
    check_against_libigl(&control, 3, &libigl_reference("bumpy-grid.libigl-3.obj"));
}

/// A closed, real control mesh with vertices of valence 3 to 7.
#[test]
fn refinement_of_spot_matches_libigl() {
    let Some(dir) = shared_meshes() else { return };
    let control = load(&dir.join("spot_control_mesh.obj"));
    check_against_libigl(
        &control,
        2,
        &libigl_reference("spot_control_mesh.libigl-2.obj"),
    );
}

/// Every control vertex of valence 5, where Loop's and Warren's weights
/// differ most.
#[test]
fn refinement_of_the_icosahedron_matches_libigl() {
    check_against_libigl(
        &icosahedron(),
        2,
        &libigl_reference("icosahedron.libigl-2.obj"),
    );
}

/// The comparison sees a wrong rule: Loop's weights in place of Warren's,
/// on the icosahedron.
#[test]
#[should_panic(expected = "is not libigl's")]
fn the_libigl_comparison_sees_another_beta() {
    let ours = run(&icosahedron(), &sub(2, false));
    let theirs = load(&libigl_reference("icosahedron.libigl-2.obj"));
    match_positions(&ours.positions, &theirs.positions, 1e-9);
}

/// ... and the rule the contract replaced: a boundary vertex with one
/// triangle kept in place, here the grid's four corners moved back to
/// their control positions.
#[test]
#[should_panic(expected = "is not libigl's")]
fn the_libigl_comparison_sees_corners_kept_in_place() {
    let control = load(&libigl_reference("bumpy-grid.obj"));
    let mut ours = run(
        &control,
        &SubdivisionDesc {
            beta: BetaRule::Warren,
            ..sub(3, false)
        },
    );
    let corners = [0, 6, 42, 48].map(|i| control.positions[i]);
    assert!(corners
        .iter()
        .all(|c| (c.x == 0.0 || c.x == 1.0) && (c.y == 0.0 || c.y == 1.0)));
    for c in corners {
        let nearest = (0..ours.positions.len())
            .min_by(|&a, &b| {
                ours.positions[a]
                    .distance(c)
                    .total_cmp(&ours.positions[b].distance(c))
            })
            .unwrap();
        ours.positions[nearest] = c;
    }
    let theirs = load(&libigl_reference("bumpy-grid.libigl-3.obj"));
    match_positions(&ours.positions, &theirs.positions, 1e-9);
}
