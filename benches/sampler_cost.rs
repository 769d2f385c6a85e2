//! ns per draw of each sampler (not a test): `cargo bench --bench sampler_cost`.
use limn::sampling::sampler::{Sampler, SamplerKind};
use std::time::Instant;

fn main() {
    for kind in [SamplerKind::Independent, SamplerKind::Sobol] {
        let t = Instant::now();
        let mut acc = 0.0f32;
        let n = 2_000_000u32;
        for p in 0..n {
            let mut s = Sampler::of_kind(kind, 1, p & 1023, p >> 10, p % 64);
            for _ in 0..4 {
                acc += s.next_1d();
                let v = s.next_2d();
                acc += v.x + v.y;
            }
        }
        let e = t.elapsed().as_secs_f64();
        println!(
            "{kind:?}: {:.1} ns per sample (1 new + 4×(1D+2D)), {:.2} ns per draw  ({acc})",
            e / n as f64 * 1e9,
            e / n as f64 / 8.0 * 1e9
        );
    }
}
