//! ns per draw of each sampler (not a test): `cargo bench --bench sampler_cost`.
//! Pixels of 64 samples, and of 32 for multijitter, whose 7 × 5 grid
//! makes its permutations walk (docs/tradeoff.md).
use limn::sampling::sampler::{PixelSampler, SamplerKind};
use std::time::Instant;

fn main() {
    for (kind, count) in [
        (SamplerKind::Independent, 64),
        (SamplerKind::Sobol, 64),
        (SamplerKind::Multijitter, 64),
        (SamplerKind::Multijitter, 32),
    ] {
        let t = Instant::now();
        let mut acc = 0.0f32;
        let n = 2_000_000u32;
        for p in 0..n {
            let mut s = PixelSampler::new(kind, 1, p & 1023, p >> 10)
                .with_count(count)
                .sample(p % count);
            for _ in 0..4 {
                acc += s.next_1d();
                let v = s.next_2d();
                acc += v.x + v.y;
            }
        }
        let e = t.elapsed().as_secs_f64();
        println!(
            "{kind:?}, {count} spp: {:.1} ns per sample (1 new + 4×(1D+2D)), {:.2} ns per draw  ({acc})",
            e / n as f64 * 1e9,
            e / n as f64 / 8.0 * 1e9
        );
    }
}
