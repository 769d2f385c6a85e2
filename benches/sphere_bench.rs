//! What the sphere test's precision costs: ns per ray-sphere test for the
//! naive f32 quadratic, Ray Tracing Gems ch. 7 in f32, the same with the
//! origin moved to the closest approach and one refinement step, and limn's f64 test (`Sphere::intersect`, which also
//! reconstructs the f64 centre and applies the on-surface rule). Medians of
//! 15 interleaved rounds over 1M rays (about half of them hit), one thread.
//!
//! `cargo bench --bench sphere_bench`

// Shared with the accuracy table, examples/robustness_table.rs.
#[path = "../examples/sphere_variants/mod.rs"]
mod sphere_variants;

use glam::Vec3;
use limn::geometry::sphere::Sphere;
use limn::geometry::Ray;
use sphere_variants::*;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let mut rng = Rng(9);
    let spheres: Vec<Sphere> = (0..64)
        .map(|_| Sphere::new((rng.unit() * 3.0).as_vec3(), 0.2 + rng.next() as f32))
        .collect();
    let rays: Vec<(usize, Ray)> = (0..1_000_000)
        .map(|i| {
            let s = &spheres[i % spheres.len()];
            let o = s.center + (rng.unit() * 10.0).as_vec3();
            let aim = s.center + (rng.unit() * 1.4 * s.radius as f64).as_vec3();
            (
                i % spheres.len(),
                Ray::new(o, (aim - o).normalize(), f32::INFINITY),
            )
        })
        .collect();
    type F = fn(&Sphere, &Ray) -> Option<f32>;
    let variants: [(&str, F); 4] = [
        ("naive f32", |s, r| {
            naive_f32(s.center, s.radius, r.origin, r.direction)
        }),
        ("RTG7 f32", |s, r| {
            rtg7_f32(s.center, s.radius, r.origin, r.direction)
        }),
        ("RTG7 f32, origin moved near + refined", |s, r| {
            rtg7_f32_refined(s.center, s.radius, r.origin, r.direction)
        }),
        ("limn f64", |s, r| ours(s, r)),
    ];
    let mut times = vec![Vec::new(); variants.len()];
    let mut hits = vec![0usize; variants.len()];
    for _ in 0..15 {
        for (k, (_, f)) in variants.iter().enumerate() {
            let start = Instant::now();
            let mut n = 0usize;
            for (i, r) in &rays {
                n += f(black_box(&spheres[*i]), black_box(r)).is_some() as usize;
            }
            times[k].push(start.elapsed().as_secs_f64() * 1e9 / rays.len() as f64);
            hits[k] = n;
        }
    }
    println!("| variant | ns per test (median of 15) | hits of 1M |");
    println!("|---|---|---|");
    for ((name, _), (mut t, h)) in variants.iter().zip(times.into_iter().zip(hits)) {
        t.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!("| {name} | {:.2} | {h} |", t[t.len() / 2]);
    }
    let _ = Vec3::ZERO;
}
