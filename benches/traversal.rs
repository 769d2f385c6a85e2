//! Ray traversal speed, AVX2 node test against the baseline (SSE2) one, in
//! the same run: `cargo bench --bench traversal`.
//!
//! The scene is `benches/scenes/bunny.toml` (the Stanford bunny, 69k
//! triangles, from `../shared/meshes`) or the one given. Three ray sets:
//! camera rays through every pixel (coherent, closest hit), incoherent
//! rays from the camera rays' hit points in uniformly random directions
//! (closest hit), and shadow rays from those hit points to random points
//! of the scene's bounds (any hit). Each round traces every set with each
//! node test, the order alternating between rounds; the report is the
//! median Mrays/s per set and test and the median of the per-round ratios.
//! Both tests must return the same hits (checked every round).
//!
//! Arguments: `--rounds N` (default 9), `--threads N` (default: all
//! cores), `--size N` (camera rays N×N, default 512), `--dump-rays DIR`
//! (also write each set in scene coordinates, for tracing the same rays
//! elsewhere: scripts/measure/traversal_vs_embree.py), a scene path.

use glam::{Vec2, Vec3};
use limn::accel::NodeTest;
use limn::geometry::{offset_ray_origin, Ray};
use limn::world::Scene;
use rayon::prelude::*;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// SplitMix64 of an index: the rays are the same in every run.
fn hash(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn unit(i: u64) -> f32 {
    (hash(i) >> 40) as f32 / (1u64 << 24) as f32
}

fn uniform_direction(i: u64) -> Vec3 {
    let z = 1.0 - 2.0 * unit(3 * i);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * unit(3 * i + 1);
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

struct RaySets {
    camera: Vec<Ray>,
    incoherent: Vec<Ray>,
    shadow: Vec<Ray>,
}

fn ray_sets(scene: &Scene, size: u32) -> RaySets {
    let cam = &scene.camera;
    let (w, h) = (scene.settings.width as f32, scene.settings.height as f32);
    let camera: Vec<Ray> = (0..size * size)
        .map(|i| {
            let (x, y) = ((i % size) as f32 + 0.5, (i / size) as f32 + 0.5);
            cam.generate_ray(Vec2::new(x / size as f32 * w, y / size as f32 * h))
        })
        .collect();
    let (lo, hi) = scene
        .bvh
        .primitives
        .iter()
        .map(|p| p.bounds())
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), (c, d)| {
            (a.min(c), b.max(d))
        });
    let mut incoherent = Vec::new();
    let mut shadow = Vec::new();
    for (i, r) in camera.iter().enumerate() {
        let Some(si) = scene.intersect(r) else {
            continue;
        };
        let i = i as u64;
        let d = uniform_direction(i);
        let o = offset_ray_origin(si.p, si.p_error, si.n, d);
        incoherent.push(Ray::new(o, d, f32::INFINITY));
        let target = lo + (hi - lo) * Vec3::new(unit(7 * i + 3), unit(7 * i + 4), unit(7 * i + 5));
        let to = target - si.p;
        let len = to.length();
        if len > 0.0 {
            let d = to / len;
            let o = offset_ray_origin(si.p, si.p_error, si.n, d);
            shadow.push(Ray::new(o, d, len * (1.0 - 1e-4)));
        }
    }
    RaySets {
        camera,
        incoherent,
        shadow,
    }
}

/// `rays` in scene coordinates, seven little-endian f32 a ray: origin,
/// direction (unit length), t_max (infinite for closest-hit rays).
fn dump_rays(scene: &Scene, rays: &[Ray], file: &std::path::Path) {
    let f = &scene.frame;
    let mut bytes = Vec::with_capacity(rays.len() * 28);
    for r in rays {
        let o = r.origin.as_dvec3() / f.scale + f.center;
        let t_max = if r.t_max.is_finite() {
            (r.t_max as f64 / f.scale) as f32
        } else {
            f32::INFINITY
        };
        let d = r.direction;
        let v = [o.x as f32, o.y as f32, o.z as f32, d.x, d.y, d.z, t_max];
        for x in v {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    std::fs::write(file, bytes).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
}

/// Seconds to trace `rays`, and a digest of the results.
fn trace(scene: &Scene, rays: &[Ray], any_hit: bool) -> (f64, u64) {
    let start = Instant::now();
    let digest = rays
        .par_chunks(1024)
        .enumerate()
        .map(|(c, chunk)| {
            chunk
                .iter()
                .fold(0u64, |acc, r| {
                    let v = if any_hit {
                        scene.bvh.occluded(r) as u64
                    } else {
                        scene.bvh.intersect(r).map_or(0, |h| {
                            ((h.primitive as u64) << 32) | h.local.t.to_bits() as u64
                        })
                    };
                    acc.wrapping_mul(31).wrapping_add(v)
                })
                .wrapping_add(hash(c as u64))
        })
        // A sum: the same whatever order rayon combines the chunks in.
        .reduce(|| 0, u64::wrapping_add);
    (start.elapsed().as_secs_f64(), digest)
}

fn main() {
    let mut rounds = 9;
    let mut threads = 0;
    let mut size = 512;
    let mut dump: Option<std::path::PathBuf> = None;
    let mut path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/scenes/bunny.toml");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut num = |what: &str| -> usize {
            args.next()
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("{what} needs a number"))
        };
        match a.as_str() {
            "--rounds" => rounds = num("--rounds"),
            "--threads" => threads = num("--threads"),
            "--size" => size = num("--size") as u32,
            "--dump-rays" => dump = Some(args.next().expect("--dump-rays needs a folder").into()),
            "--bench" => {}
            p => path = p.into(),
        }
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .unwrap();
    let desc = limn::scene::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut scene = limn::build::build_scene(&desc).unwrap_or_else(|e| panic!("{e}"));
    if !NodeTest::Avx2.available() {
        println!("no AVX2 on this CPU: nothing to compare");
        return;
    }
    let sets = ray_sets(&scene, size);
    println!(
        "{}: {} primitives; {} camera, {} incoherent, {} shadow rays; {} threads, {rounds} rounds",
        path.display(),
        scene.bvh.primitives.len(),
        sets.camera.len(),
        sets.incoherent.len(),
        sets.shadow.len(),
        rayon::current_num_threads()
    );
    let named: [(&str, &[Ray], bool); 3] = [
        ("camera (closest hit)", &sets.camera, false),
        ("incoherent (closest hit)", &sets.incoherent, false),
        ("shadow (any hit)", &sets.shadow, true),
    ];
    if let Some(dir) = &dump {
        std::fs::create_dir_all(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        for (name, rays) in [
            ("camera", &sets.camera),
            ("incoherent", &sets.incoherent),
            ("shadow", &sets.shadow),
        ] {
            dump_rays(&scene, rays, &dir.join(format!("{name}.f32")));
        }
    }
    let tests = [NodeTest::Baseline, NodeTest::Avx2];
    // [set][test] -> Mrays/s per round; [set] -> avx2/baseline per round.
    let mut rates = vec![[Vec::new(), Vec::new()]; named.len()];
    let mut ratios = vec![Vec::new(); named.len()];
    for round in 0..rounds {
        for (s, (name, rays, any_hit)) in named.iter().enumerate() {
            let mut secs = [0.0; 2];
            let mut digests = [0u64; 2];
            for k in 0..2 {
                let t = if round % 2 == 0 { k } else { 1 - k };
                assert!(scene.bvh.set_node_test(tests[t]));
                (secs[t], digests[t]) = trace(&scene, rays, *any_hit);
            }
            assert_eq!(digests[0], digests[1], "{name}: the node tests disagree");
            for t in 0..2 {
                rates[s][t].push(rays.len() as f64 / secs[t] / 1e6);
            }
            ratios[s].push(secs[0] / secs[1]);
        }
    }
    println!(
        "{:<26} {:>16} {:>16} {:>14}",
        "rays", "baseline Mrays/s", "AVX2 Mrays/s", "AVX2 speed-up"
    );
    for (s, (name, _, _)) in named.iter().enumerate() {
        println!(
            "{:<26} {:>16.2} {:>16.2} {:>13.2}×",
            name,
            median(rates[s][0].clone()),
            median(rates[s][1].clone()),
            median(ratios[s].clone())
        );
    }
}
