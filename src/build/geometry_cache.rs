//! The geometry cache: a scene's built geometry (its meshes subdivided and
//! placed in the render frame, its spheres, and the BVH's tree) in one file,
//! so that the pieces of a farm render build it once instead of once each.
//!
//! A cache file is named by the scene's geometry hash
//! (`scene::hash::geometry_hash`: shapes, materials, the camera's eye, the
//! mesh files' bytes; not the spp or other settings) and holds a key of
//! that hash, the running executable's version, size and modification
//! time: a file another scene or another limn binary wrote is never read
//! as this one's. It also records the preset its tree was built with,
//! which a render uses only where it would build with the same
//! (`accel::bvh::preset_for`: its samples, or `LIMN_BVH_BUILD`). It is
//! written atomically after a
//! build and read back only when its key, its length claims (checked
//! against the file's size before anything is allocated), its checksum and
//! its structure (every index in range, the tree a tree over exactly the
//! scene's primitives) all hold. A file that fails any of these is not an
//! error: the scene is built as without a cache, with a warning, and the
//! file is rewritten. The BVH's boxes are not stored: they are recomputed
//! from the primitives, exact as after a build, so the render is the same
//! bit for bit with or without the cache (`tests/geometry_cache.rs`).

use crate::accel::node::NodeLinks;
use crate::geometry::primitive::Primitive;
use crate::scene::hash::WordHash;
use crate::tuning::BvhPreset;
use crate::world::{Mesh, RenderFrame};
use glam::{DVec3, Vec2, Vec3};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"LIMNGEO2";
/// The count that stands for "each face's own triangle indices".
const SAME_AS_TRIANGLES: u64 = u64::MAX;

/// Where a scene's geometry is cached, and the key its file must hold.
#[derive(Clone, Debug)]
pub struct GeometryCache {
    pub file: PathBuf,
    key: [u64; 2],
}

/// A shape's built geometry: a sphere or a disk in scene coordinates, or a
/// mesh in the render frame.
pub use crate::build::shapes::PlacedShape as CachedShape;

/// A primitive by what it is: a mesh's face, or the one primitive of an
/// analytic shape (a sphere or a disk).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrimitiveKey {
    Triangle { mesh: u32, face: u32 },
    Analytic { shape: u32 },
}

impl PrimitiveKey {
    pub fn of(p: &Primitive) -> Self {
        match *p {
            Primitive::Triangle { mesh, face, .. } => PrimitiveKey::Triangle { mesh, face },
            Primitive::Sphere { shape, .. } | Primitive::Disk { shape, .. } => {
                PrimitiveKey::Analytic { shape }
            }
        }
    }

    /// An analytic shape as mesh u32::MAX (no scene has that many meshes).
    fn pack(self) -> u64 {
        match self {
            PrimitiveKey::Triangle { mesh, face } => (mesh as u64) << 32 | face as u64,
            PrimitiveKey::Analytic { shape } => (u32::MAX as u64) << 32 | shape as u64,
        }
    }

    fn unpack(v: u64) -> Self {
        match ((v >> 32) as u32, v as u32) {
            (u32::MAX, shape) => PrimitiveKey::Analytic { shape },
            (mesh, face) => PrimitiveKey::Triangle { mesh, face },
        }
    }
}

/// What a cache file holds: the render frame and the geometry's bounds in
/// scene coordinates, each shape's geometry in the scene's order, and the
/// BVH: its tree (`Bvh::links`) and its primitives in its order.
pub struct CachedGeometry<M> {
    pub frame: RenderFrame,
    pub bounds: (DVec3, DVec3),
    pub shapes: Vec<CachedShape<M>>,
    /// The preset the tree was built with (`accel::bvh::preset_for`).
    pub preset: BvhPreset,
    pub links: Vec<NodeLinks>,
    pub primitives: Vec<PrimitiveKey>,
}

impl GeometryCache {
    /// The cache of the geometry with hash `geometry_hash` in folder `dir`.
    pub fn new(dir: &Path, geometry_hash: u64) -> std::result::Result<Self, String> {
        let exe =
            std::env::current_exe().map_err(|e| format!("cannot find limn's executable: {e}"))?;
        let meta = std::fs::metadata(&exe)
            .map_err(|e| format!("cannot read limn's executable {}: {e}", exe.display()))?;
        // The binary by its size and modification time (hashing its tens of
        // megabytes would cost a farm piece a tenth of its start-up): a
        // rebuilt limn writes and reads caches of its own.
        let modified = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos());
        let mut h = WordHash::default();
        h.update(env!("CARGO_PKG_VERSION").as_bytes());
        h.update(&meta.len().to_le_bytes());
        h.update(&modified.to_le_bytes());
        Ok(GeometryCache {
            file: dir.join(format!("{geometry_hash:016x}.limn-geometry")),
            key: [geometry_hash, h.finish()],
        })
    }

    /// The cached geometry, if the file exists and holds this key and a
    /// well-formed geometry. A file that exists but fails a check gives a
    /// warning and None.
    pub fn load(&self) -> Option<CachedGeometry<Mesh>> {
        let file = match std::fs::File::open(&self.file) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return None,
            Err(e) => {
                self.warn(&format!("cannot be read ({e})"));
                return None;
            }
        };
        let size = file.metadata().map(|m| m.len()).unwrap_or(0);
        let mut r = Reader {
            inner: std::io::BufReader::with_capacity(1 << 20, file),
            left: size,
            sum: WordHash::default(),
            scratch: Vec::new(),
        };
        match read_geometry(&mut r, &self.key) {
            Ok(Some(g)) => Some(g),
            Ok(None) => None,
            Err(why) => {
                self.warn(&why);
                None
            }
        }
    }

    /// The cache in `dir` for the scene `desc`; None, with a warning, where
    /// it cannot be keyed (a mesh file that cannot be read is then
    /// reported by the build, at its place in the scene).
    pub fn for_scene(dir: &Path, desc: &crate::scene::SceneDescription) -> Option<Self> {
        let key = crate::scene::hash::geometry_hash(desc).ok()?;
        match GeometryCache::new(dir, key) {
            Ok(c) => Some(c),
            Err(e) => {
                eprintln!("warning: {e}; the geometry is not cached");
                None
            }
        }
    }

    /// Write `g` to the cache file atomically (creating the folder).
    pub fn store(&self, g: &CachedGeometry<&Mesh>) -> crate::error::Result<()> {
        if let Some(dir) = self.file.parent() {
            std::fs::create_dir_all(dir).map_err(|e| {
                crate::error::Error::runtime(format!(
                    "cannot create the geometry cache folder {}: {e}",
                    dir.display()
                ))
            })?;
        }
        crate::io::output::write_atomically(&self.file, |w| {
            let mut out = Writer {
                inner: w,
                sum: WordHash::default(),
            };
            write_geometry(&mut out, &self.key, g).map_err(|e| e.to_string())?;
            let sum = out.sum.finish();
            out.inner
                .write_all(&sum.to_le_bytes())
                .map_err(|e| e.to_string())
        })
    }

    fn warn(&self, why: &str) {
        eprintln!(
            "warning: geometry cache {} {why}; building the geometry instead",
            self.file.display()
        );
    }
}

fn write_geometry<W: Write>(
    w: &mut Writer<W>,
    key: &[u64; 2],
    g: &CachedGeometry<&Mesh>,
) -> std::io::Result<()> {
    w.bytes(MAGIC)?;
    for k in key {
        w.u64(*k)?;
    }
    w.dvec3(g.frame.center)?;
    w.f64(g.frame.scale)?;
    w.dvec3(g.bounds.0)?;
    w.dvec3(g.bounds.1)?;
    w.u64(g.shapes.len() as u64)?;
    for s in &g.shapes {
        match s {
            CachedShape::Sphere { center, radius } => {
                w.u64(0)?;
                w.dvec3(*center)?;
                w.f64(*radius)?;
            }
            CachedShape::Disk { center, u, v, flip } => {
                w.u64(2)?;
                w.dvec3(*center)?;
                w.dvec3(*u)?;
                w.dvec3(*v)?;
                w.u64(*flip as u64)?;
            }
            CachedShape::Mesh(m) => {
                w.u64(1)?;
                w.u64(m.shape as u64)?;
                w.u64(m.partials as u64)?;
                w.u64(m.tangents as u64)?;
                w.vec3s(&m.positions)?;
                w.triples(m.triangles.iter().copied())?;
                w.u64(m.uvs.len() as u64)?;
                for uv in &m.uvs {
                    w.f32(uv.x)?;
                    w.f32(uv.y)?;
                }
                w.optional_triples(&m.uv_triangles, &m.triangles)?;
                w.vec3s(&m.normals)?;
                w.optional_triples(&m.normal_triangles, &m.triangles)?;
            }
        }
    }
    w.u64(g.preset.code())?;
    w.u64(g.links.len() as u64)?;
    for l in &g.links {
        w.bytes(&l.meta)?;
        w.u32(l.child_base_idx)?;
        w.u32(l.primitive_base_idx)?;
        w.bytes(&[l.imask])?;
    }
    w.u64(g.primitives.len() as u64)?;
    let mut buf = Vec::with_capacity(8 * g.primitives.len());
    for k in &g.primitives {
        buf.extend_from_slice(&k.pack().to_le_bytes());
    }
    w.bytes(&buf)
}

/// Ok(None): the file holds another key (another scene or binary).
fn read_geometry<R: Read>(
    r: &mut Reader<R>,
    key: &[u64; 2],
) -> std::result::Result<Option<CachedGeometry<Mesh>>, String> {
    let mut magic = [0u8; 8];
    r.fill(&mut magic)?;
    if &magic != MAGIC {
        return Err("is not a limn geometry cache".into());
    }
    for k in key {
        if r.u64()? != *k {
            return Ok(None);
        }
    }
    let frame = RenderFrame {
        center: r.dvec3()?,
        scale: r.f64()?,
    };
    let bounds = (r.dvec3()?, r.dvec3()?);
    let shapes = r.count(16)?;
    let mut out = Vec::with_capacity(shapes);
    for _ in 0..shapes {
        out.push(match r.u64()? {
            0 => CachedShape::Sphere {
                center: r.dvec3()?,
                radius: r.f64()?,
            },
            2 => CachedShape::Disk {
                center: r.dvec3()?,
                u: r.dvec3()?,
                v: r.dvec3()?,
                flip: r.u64()? != 0,
            },
            1 => {
                let shape = r.u64()? as u32;
                let partials = r.u64()? != 0;
                let tangents = r.u64()? != 0;
                let positions = r.vec3s()?;
                let triangles = r.triples(positions.len())?;
                let n = r.count(8)?;
                let mut uvs = Vec::with_capacity(n);
                for _ in 0..n {
                    uvs.push(Vec2::new(r.f32()?, r.f32()?));
                }
                let uv_triangles = r.optional_triples(uvs.len(), &triangles)?;
                let normals = r.vec3s()?;
                let normal_triangles = r.optional_triples(normals.len(), &triangles)?;
                let per_face = |v: &[Option<[u32; 3]>]| v.is_empty() || v.len() == triangles.len();
                if !per_face(&uv_triangles) || !per_face(&normal_triangles) {
                    return Err(
                        "holds a mesh whose uv or normal faces do not match its triangles".into(),
                    );
                }
                CachedShape::Mesh(Mesh {
                    shape,
                    positions,
                    triangles,
                    uvs,
                    uv_triangles,
                    normals,
                    normal_triangles,
                    partials,
                    tangents,
                })
            }
            k => return Err(format!("holds a shape of unknown kind {k}")),
        });
    }
    let preset = usize::try_from(r.u64()?)
        .ok()
        .and_then(|i| BvhPreset::ALL.get(i).copied())
        .ok_or("holds a BVH of an unknown build preset")?;
    let n = r.count(17)?;
    let mut links = Vec::with_capacity(n);
    for _ in 0..n {
        let mut meta = [0u8; 8];
        r.fill(&mut meta)?;
        let child_base_idx = r.u32()?;
        let primitive_base_idx = r.u32()?;
        let mut imask = [0u8];
        r.fill(&mut imask)?;
        links.push(NodeLinks {
            meta,
            child_base_idx,
            primitive_base_idx,
            imask: imask[0],
        });
    }
    let primitives = r
        .items(8)?
        .chunks_exact(8)
        .map(|c| PrimitiveKey::unpack(u64::from(u32_at(c, 0)) | u64::from(u32_at(c, 4)) << 32))
        .collect();
    let computed = r.sum.finish();
    let mut stored = [0u8; 8];
    r.inner
        .read_exact(&mut stored)
        .map_err(|_| "is cut short".to_string())?;
    if u64::from_le_bytes(stored) != computed {
        return Err("fails its checksum (the file is damaged)".into());
    }
    Ok(Some(CachedGeometry {
        frame,
        bounds,
        shapes: out,
        preset,
        links,
        primitives,
    }))
}

struct Writer<'w, W: Write> {
    inner: &'w mut W,
    sum: WordHash,
}

impl<W: Write> Writer<'_, W> {
    fn bytes(&mut self, b: &[u8]) -> std::io::Result<()> {
        self.sum.update(b);
        self.inner.write_all(b)
    }
    fn u32(&mut self, v: u32) -> std::io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn u64(&mut self, v: u64) -> std::io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn f32(&mut self, v: f32) -> std::io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn f64(&mut self, v: f64) -> std::io::Result<()> {
        self.bytes(&v.to_le_bytes())
    }
    fn dvec3(&mut self, v: DVec3) -> std::io::Result<()> {
        for c in v.to_array() {
            self.f64(c)?;
        }
        Ok(())
    }
    fn vec3s(&mut self, v: &[Vec3]) -> std::io::Result<()> {
        self.u64(v.len() as u64)?;
        let mut buf = Vec::with_capacity(12 * v.len());
        for p in v {
            for c in p.to_array() {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
        self.bytes(&buf)
    }
    fn triples(&mut self, v: impl ExactSizeIterator<Item = [u32; 3]>) -> std::io::Result<()> {
        self.u64(v.len() as u64)?;
        let mut buf = Vec::with_capacity(12 * v.len());
        for t in v {
            for i in t {
                buf.extend_from_slice(&i.to_le_bytes());
            }
        }
        self.bytes(&buf)
    }
    /// A face without one is stored as three u32::MAX; faces that all use
    /// their triangle's own indices (the common case) as a count of
    /// `SAME_AS_TRIANGLES` alone.
    fn optional_triples(
        &mut self,
        v: &[Option<[u32; 3]>],
        triangles: &[[u32; 3]],
    ) -> std::io::Result<()> {
        if !v.is_empty()
            && v.len() == triangles.len()
            && v.iter().zip(triangles).all(|(a, b)| *a == Some(*b))
        {
            return self.u64(SAME_AS_TRIANGLES);
        }
        self.triples(v.iter().map(|t| t.unwrap_or([u32::MAX; 3])))
    }
}

struct Reader<R: Read> {
    inner: R,
    /// Bytes of the file not read yet: no count may claim more.
    left: u64,
    sum: WordHash,
    scratch: Vec<u8>,
}

impl<R: Read> Reader<R> {
    fn fill(&mut self, b: &mut [u8]) -> std::result::Result<(), String> {
        if b.len() as u64 > self.left {
            return Err("is cut short".into());
        }
        self.inner
            .read_exact(b)
            .map_err(|e| format!("cannot be read ({e})"))?;
        self.left -= b.len() as u64;
        self.sum.update(b);
        Ok(())
    }
    fn u32(&mut self) -> std::result::Result<u32, String> {
        let mut b = [0u8; 4];
        self.fill(&mut b)?;
        Ok(u32::from_le_bytes(b))
    }
    fn u64(&mut self) -> std::result::Result<u64, String> {
        let mut b = [0u8; 8];
        self.fill(&mut b)?;
        Ok(u64::from_le_bytes(b))
    }
    fn f32(&mut self) -> std::result::Result<f32, String> {
        Ok(f32::from_bits(self.u32()?))
    }
    fn f64(&mut self) -> std::result::Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn dvec3(&mut self) -> std::result::Result<DVec3, String> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    /// A count of items of `size` bytes each, which the rest of the file
    /// must be able to hold.
    fn count(&mut self, size: u64) -> std::result::Result<usize, String> {
        let n = self.u64()?;
        self.check_count(n, size)
    }
    fn check_count(&self, n: u64, size: u64) -> std::result::Result<usize, String> {
        match n.checked_mul(size) {
            Some(bytes) if bytes <= self.left => Ok(n as usize),
            _ => Err(format!("claims {n} items, more than it holds")),
        }
    }
    /// A count and that many items of `size` bytes, as bytes.
    fn items(&mut self, size: usize) -> std::result::Result<&[u8], String> {
        let n = self.u64()?;
        self.items_of(n, size)
    }
    /// `n` items of `size` bytes, as bytes (in a buffer that each call
    /// reuses: a fresh one per array would fault its pages in again).
    fn items_of(&mut self, n: u64, size: usize) -> std::result::Result<&[u8], String> {
        let n = self.check_count(n, size as u64)?;
        let mut buf = std::mem::take(&mut self.scratch);
        buf.resize(size * n, 0);
        self.fill(&mut buf)?;
        self.scratch = buf;
        Ok(&self.scratch)
    }
    fn vec3s(&mut self) -> std::result::Result<Vec<Vec3>, String> {
        Ok(self
            .items(12)?
            .chunks_exact(12)
            .map(|c| Vec3::new(f32_at(c, 0), f32_at(c, 4), f32_at(c, 8)))
            .collect())
    }
    /// Index triples, each index below `len`.
    fn triples(&mut self, len: usize) -> std::result::Result<Vec<[u32; 3]>, String> {
        let t: Vec<[u32; 3]> = self
            .items(12)?
            .chunks_exact(12)
            .map(|c| [u32_at(c, 0), u32_at(c, 4), u32_at(c, 8)])
            .collect();
        if t.iter().flatten().any(|&i| i as usize >= len) {
            return Err("holds a mesh index out of range".into());
        }
        Ok(t)
    }
    fn optional_triples(
        &mut self,
        len: usize,
        triangles: &[[u32; 3]],
    ) -> std::result::Result<Vec<Option<[u32; 3]>>, String> {
        let n = self.u64()?;
        if n == SAME_AS_TRIANGLES {
            if triangles.iter().flatten().any(|&i| i as usize >= len) {
                return Err("holds a mesh index out of range".into());
            }
            return Ok(triangles.iter().map(|&t| Some(t)).collect());
        }
        let t: Vec<Option<[u32; 3]>> = self
            .items_of(n, 12)?
            .chunks_exact(12)
            .map(|c| {
                Some([u32_at(c, 0), u32_at(c, 4), u32_at(c, 8)]).filter(|t| t != &[u32::MAX; 3])
            })
            .collect();
        if t.iter().flatten().flatten().any(|&i| i as usize >= len) {
            return Err("holds a mesh index out of range".into());
        }
        Ok(t)
    }
}

fn u32_at(c: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]])
}

fn f32_at(c: &[u8], i: usize) -> f32 {
    f32::from_bits(u32_at(c, i))
}
