//! Shapes in scene coordinates (f64): meshes loaded, transformed and given
//! the shading normals the scene asks for. Scene building moves this into
//! the render frame; the Mitsuba exporter writes it out as it is, so both
//! see exactly the same geometry.

use crate::error::{Error, Result};
use crate::geometry::mesh::MeshData;
use crate::scene::description::*;
use glam::{DMat3, DMat4, DVec3};
use std::collections::HashMap;

/// A shape's geometry once placed: a sphere or a disk in scene
/// coordinates (f64), or a mesh of type `M` (in scene coordinates as
/// [`WorldGeometry`]; in the render frame as the geometry cache holds it).
pub enum PlacedShape<M> {
    Sphere {
        center: DVec3,
        radius: f64,
    },
    /// `center + x·u + y·v` over the unit disk; the front is u × v, or
    /// its opposite where `flip` (a mirroring transform).
    Disk {
        center: DVec3,
        u: DVec3,
        v: DVec3,
        flip: bool,
    },
    Mesh(M),
}

impl<M> PlacedShape<M> {
    /// The same shape with its mesh (if it is one) made into another form.
    pub fn map_mesh<N>(self, f: impl FnOnce(M) -> N) -> PlacedShape<N> {
        match self {
            PlacedShape::Sphere { center, radius } => PlacedShape::Sphere { center, radius },
            PlacedShape::Disk { center, u, v, flip } => PlacedShape::Disk { center, u, v, flip },
            PlacedShape::Mesh(m) => PlacedShape::Mesh(f(m)),
        }
    }
}

/// A shape's geometry in scene coordinates. A mesh's `normals` are the
/// shading normals (empty for flat shading), already resolved from the
/// shape's `normals` mode.
pub type WorldGeometry = PlacedShape<MeshData>;

/// Load and place a shape's geometry in scene coordinates (f64). A mesh
/// may have at most `room` triangles once subdivided: the estimate is
/// checked before subdividing.
pub fn shape_geometry(sd: &ShapeDesc, room: u64) -> Result<WorldGeometry> {
    match &sd.geometry {
        GeometryDesc::Sphere { center, radius } => Ok(WorldGeometry::Sphere {
            center: *center,
            radius: *radius,
        }),
        GeometryDesc::Disk { transform } => Ok(WorldGeometry::Disk {
            center: transform.transform_point3(DVec3::ZERO),
            u: transform.transform_vector3(DVec3::X),
            v: transform.transform_vector3(DVec3::Y),
            // The inverse transpose carries +z to (u × v) / det.
            flip: transform.determinant() < 0.0,
        }),
        GeometryDesc::Rectangle { transform } => {
            let mut md = MeshData {
                positions: vec![
                    DVec3::new(-1.0, -1.0, 0.0),
                    DVec3::new(1.0, -1.0, 0.0),
                    DVec3::new(1.0, 1.0, 0.0),
                    DVec3::new(-1.0, 1.0, 0.0),
                ],
                triangles: vec![[0, 1, 2], [0, 2, 3]],
                uvs: vec![
                    glam::DVec2::new(0.0, 0.0),
                    glam::DVec2::new(1.0, 0.0),
                    glam::DVec2::new(1.0, 1.0),
                    glam::DVec2::new(0.0, 1.0),
                ],
                uv_triangles: vec![Some([0, 1, 2]), Some([0, 2, 3])],
                normals: vec![],
                normal_triangles: vec![],
            };
            // A rectangle's front is its local +z carried by the inverse
            // transpose; a mirroring transform would turn the winding
            // around, so wind the other way then.
            if transform.determinant() < 0.0 {
                for t in md
                    .triangles
                    .iter_mut()
                    .chain(md.uv_triangles.iter_mut().flatten())
                {
                    t.swap(1, 2);
                }
            }
            Ok(WorldGeometry::Mesh(transform_mesh(md, transform)))
        }
        GeometryDesc::Mesh {
            source,
            transform,
            subdivision,
            normals,
        } => {
            let md = match source {
                MeshSource::File { path, place } => {
                    crate::io::meshfile::load_mesh(path).map_err(|e| {
                        let mut e = e.with_place(place);
                        e.message = format!("shape '{}': {}", sd.name, e.message);
                        e
                    })?
                }
                MeshSource::Inline(md) => md.clone(),
            };
            let mut md = transform_mesh(md, transform);
            let levels = subdivision.as_ref().map_or(0, |s| s.levels);
            let key = match subdivision {
                Some(_) => format!("{}.subdivision.levels", sd.name),
                None => format!("{}.file", sd.name),
            };
            crate::scene::limits::check_triangles(subdivided_triangles(&md, levels), room)
                .map_err(|m| Error::input(format!("shape '{}': {m}", sd.name)).at_key(key))?;
            if let Some(sub) = subdivision {
                md = subdivided(md, sub, sd, source)?;
            }
            Ok(WorldGeometry::Mesh(with_normals(md, *normals)))
        }
    }
}

/// The triangles `levels` of Loop subdivision make of `md` (each level
/// splits a triangle in four), saturating.
pub fn subdivided_triangles(md: &MeshData, levels: u32) -> u64 {
    let factor = 4u64.checked_pow(levels).unwrap_or(u64::MAX);
    (md.triangles.len() as u64).saturating_mul(factor)
}

/// How many triangles a mesh source has as loaded (for `render info`).
pub fn source_triangles(source: &MeshSource) -> Result<usize> {
    Ok(match source {
        MeshSource::File { path, place } => crate::io::meshfile::load_mesh(path)
            .map_err(|e| e.with_place(place))?
            .triangles
            .len(),
        MeshSource::Inline(md) => md.triangles.len(),
    })
}

/// Loop-subdivide a mesh in scene coordinates; its normals become the
/// limit normals (or, without `limit`, the last level's smooth ones).
fn subdivided(
    md: MeshData,
    sub: &SubdivisionDesc,
    sd: &ShapeDesc,
    source: &MeshSource,
) -> Result<MeshData> {
    let out = crate::subdivision::subdivide(&md, sub).map_err(|mut e| {
        if e.place.key.is_some() {
            e.message = format!("shape '{}': {}", sd.name, e.message);
            return e;
        }
        match source {
            MeshSource::File { path, place } => {
                e.message = format!(
                    "shape '{}': cannot subdivide {}: {}",
                    sd.name,
                    path.display(),
                    e.message
                );
                e.with_place(place)
            }
            MeshSource::Inline(_) => {
                e.message = format!("shape '{}': cannot subdivide: {}", sd.name, e.message);
                e.at_key(format!("{}.subdivision", sd.name))
            }
        }
    })?;
    for w in &out.warnings {
        eprintln!("warning: shape '{}': {w}", sd.name);
    }
    Ok(out.mesh)
}

/// Resolve a mesh's shading normals: the file's (`auto`, on the triangles
/// whose corners all have one), none (`flat`) or computed (`smooth`).
fn with_normals(mut md: MeshData, mode: NormalsMode) -> MeshData {
    match mode {
        NormalsMode::Auto => {}
        NormalsMode::Flat => {
            md.normals.clear();
            md.normal_triangles.clear();
        }
        NormalsMode::Smooth => {
            let (n, t) = smooth_normals(&md);
            md.normals = n;
            md.normal_triangles = t;
        }
        NormalsMode::FileElseAngleWeighted if md.normals.is_empty() => {
            md.normals = angle_weighted_normals(&md);
            md.normal_triangles = md.triangles.iter().map(|&t| Some(t)).collect();
        }
        NormalsMode::FileElseAngleWeighted => {}
    }
    md
}

fn transform_mesh(mut md: MeshData, m: &DMat4) -> MeshData {
    if *m == DMat4::IDENTITY {
        return md;
    }
    for p in &mut md.positions {
        *p = m.transform_point3(*p);
    }
    let nm = DMat3::from_mat4(*m).inverse().transpose();
    for n in &mut md.normals {
        *n = nm * *n;
    }
    md
}

/// Vertex normals as the sum of the unit face normals around each
/// position, each weighted by the triangle's angle at that corner
/// (Thürmer and Wüthrich's rule, which Mitsuba 3 uses); degenerate
/// triangles count for nothing.
fn angle_weighted_normals(md: &MeshData) -> Vec<DVec3> {
    let mut sums = vec![DVec3::ZERO; md.positions.len()];
    for t in &md.triangles {
        let p = t.map(|i| md.positions[i as usize]);
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        if n == DVec3::ZERO {
            continue;
        }
        for k in 0..3 {
            let a = (p[(k + 1) % 3] - p[k]).normalize_or_zero();
            let b = (p[(k + 2) % 3] - p[k]).normalize_or_zero();
            let angle = a.dot(b).clamp(-1.0, 1.0).acos();
            sums[t[k] as usize] += n * angle;
        }
    }
    sums.iter().map(|n| n.normalize_or_zero()).collect()
}

/// Vertex normals as the sum of the unnormalized face normals around each
/// position (area-weighted), vertices at the same position counting as one.
fn smooth_normals(md: &MeshData) -> (Vec<DVec3>, Vec<Option<[u32; 3]>>) {
    let mut welded: HashMap<[u64; 3], u32> = HashMap::new();
    let ids: Vec<u32> = md
        .positions
        .iter()
        .map(|p| {
            let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
            let next = welded.len() as u32;
            *welded.entry(key).or_insert(next)
        })
        .collect();
    let mut sums = vec![DVec3::ZERO; welded.len()];
    for t in &md.triangles {
        let p = t.map(|i| md.positions[i as usize]);
        let c = (p[1] - p[0]).cross(p[2] - p[0]);
        for &i in t {
            sums[ids[i as usize] as usize] += c;
        }
    }
    let normals = sums.iter().map(|n| n.normalize_or_zero()).collect();
    let tris = md
        .triangles
        .iter()
        .map(|t| Some(t.map(|i| ids[i as usize])))
        .collect();
    (normals, tris)
}
