//! Loop subdivision speed and memory: `cargo bench --bench subdivision`.
//!
//! A ~1k-triangle closed mesh (the icosahedron refined three times, 1280
//! triangles, jittered so no symmetry helps) at levels 1–6, with and
//! without the limit projection, then the BVH over the result. Times are
//! medians of several runs; memory is the peak of bytes held on the heap
//! during one subdivision, counted by a wrapping allocator, beside the
//! size of the output mesh. Also Spot's control mesh when
//! `../shared/meshes` is there.
//!
//! Arguments: `--runs N` (default 5), `--min-level L`, `--max-level L`
//! (default 1 and 6), `--threads N` (default: all cores), `--no-bvh`.

use glam::{DVec3, Vec3};
use limn::accel::Bvh;
use limn::geometry::mesh::MeshData;
use limn::geometry::primitive::Primitive;
use limn::scene::description::{BetaRule, SubdivisionDesc};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

struct Counting;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = CURRENT.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        CURRENT.fetch_sub(l.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            if new >= l.size() {
                let now = CURRENT.fetch_add(new - l.size(), Ordering::Relaxed) + new - l.size();
                PEAK.fetch_max(now, Ordering::Relaxed);
            } else {
                CURRENT.fetch_sub(l.size() - new, Ordering::Relaxed);
            }
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn desc(levels: u32, limit: bool) -> SubdivisionDesc {
    SubdivisionDesc {
        levels,
        beta: BetaRule::Loop,
        limit,
        creases: vec![],
    }
}

fn mesh_bytes(m: &MeshData) -> usize {
    m.positions.len() * 24
        + m.triangles.len() * 12
        + m.uvs.len() * 16
        + m.uv_triangles.len() * 16
        + m.normals.len() * 24
        + m.normal_triangles.len() * 16
}

fn primitives(m: &MeshData) -> Vec<Primitive> {
    m.triangles
        .iter()
        .enumerate()
        .map(|(f, t)| Primitive::Triangle {
            p: t.map(|i| {
                let p = m.positions[i as usize];
                Vec3::new(p.x as f32, p.y as f32, p.z as f32)
            }),
            mesh: 0,
            face: f as u32,
        })
        .collect()
}

fn bench(
    name: &str,
    base: &MeshData,
    runs: usize,
    levels: std::ops::RangeInclusive<u32>,
    bvh_too: bool,
) {
    println!(
        "\n{name}: {} triangles, {} positions{}",
        base.triangles.len(),
        base.positions.len(),
        if base.uv_triangles.is_empty() {
            ""
        } else {
            ", with uvs"
        }
    );
    println!(
        "{:>5} {:>10} {:>11} {:>11} {:>11} {:>11} {:>10}",
        "level", "triangles", "subdiv ms", "+limit ms", "peak MiB", "output MiB", "BVH ms"
    );
    for level in levels {
        let mut plain = Vec::new();
        let mut limit = Vec::new();
        let mut peak = 0usize;
        let mut out = None;
        for _ in 0..runs {
            let t = Instant::now();
            let m = limn::subdivision::subdivide(base, &desc(level, false)).unwrap();
            plain.push(t.elapsed().as_secs_f64());
            drop(m);
            let before = CURRENT.load(Ordering::Relaxed);
            PEAK.store(before, Ordering::Relaxed);
            let t = Instant::now();
            let m = limn::subdivision::subdivide(base, &desc(level, true)).unwrap();
            limit.push(t.elapsed().as_secs_f64());
            peak = PEAK.load(Ordering::Relaxed) - before;
            out = Some(m.mesh);
        }
        let m = out.unwrap();
        let prims = primitives(&m);
        let mut bvh = Vec::new();
        for _ in 0..if bvh_too { runs.min(3) } else { 0 } {
            let p = prims.clone();
            let t = Instant::now();
            let b = Bvh::build(p);
            bvh.push(t.elapsed().as_secs_f64());
            drop(b);
        }
        println!(
            "{:>5} {:>10} {:>11.1} {:>11.1} {:>11.1} {:>11.1} {:>10.1}",
            level,
            m.triangles.len(),
            1e3 * median(plain),
            1e3 * median(limit),
            peak as f64 / (1 << 20) as f64,
            mesh_bytes(&m) as f64 / (1 << 20) as f64,
            if bvh.is_empty() {
                f64::NAN
            } else {
                1e3 * median(bvh)
            }
        );
    }
}

fn noise(i: u64) -> f64 {
    let mut x = i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    x ^= x >> 31;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 29;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn main() {
    let mut runs = 5;
    let mut max_level = 6;
    let mut min_level = 1;
    let mut bvh_too = true;
    let mut threads = None;
    let args: Vec<String> = std::env::args().collect();
    let mut i = 1;
    while i < args.len() {
        let value = || args.get(i + 1).and_then(|v| v.parse::<usize>().ok());
        match args[i].as_str() {
            "--runs" => runs = value().expect("--runs N"),
            "--max-level" => max_level = value().expect("--max-level L") as u32,
            "--threads" => threads = value(),
            "--min-level" => min_level = value().expect("--min-level L") as u32,
            "--no-bvh" => {
                bvh_too = false;
                i += 1;
                continue;
            }
            _ => {
                // `cargo bench` passes `--bench`; ignore what we do not know.
                i += 1;
                continue;
            }
        }
        i += 2;
    }
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .unwrap();
    }
    println!(
        "Loop subdivision, {} threads, median of {runs} runs",
        rayon::current_num_threads()
    );
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let ico = limn::io::meshfile::load_mesh(&root.join("scenes/meshes/icosahedron.obj")).unwrap();
    let mut base = limn::subdivision::subdivide(&ico, &desc(3, false))
        .unwrap()
        .mesh;
    for (i, p) in base.positions.iter_mut().enumerate() {
        let s = 3 * i as u64;
        *p += 0.02 * DVec3::new(noise(s), noise(s + 1), noise(s + 2));
    }
    let levels = min_level..=max_level;
    bench(
        "icosahedron refined 3 times, jittered",
        &base,
        runs,
        levels.clone(),
        bvh_too,
    );
    let spot = root.join("../shared/meshes/spot_control_mesh.obj");
    if spot.is_file() {
        let m = limn::io::meshfile::load_mesh(&spot).unwrap();
        bench("spot control mesh", &m, runs, levels, bvh_too);
    }
}
