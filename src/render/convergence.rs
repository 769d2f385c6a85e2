//! How far a progressive render still is from converged, estimated while
//! it runs, for `--target-error`.
//!
//! With independent samples a pixel's mean has variance σ²/n, and the
//! film's per-pixel sample variance estimates it well
//! ([`Film::estimated_relmse`]). With the Owen-scrambled Sobol' sampler
//! the samples of a pixel are stratified: the mean's error is 1.2–6× below
//! σ²/n on the scenes here, so that estimate makes the render run on long
//! after the target is met; and where fireflies dominate it comes out
//! below the error (a firefly inflates the pixel mean it is relative to:
//! 0.5× on `materials`). Instead the film is split into halves that are
//! themselves scrambled nets: the first 2^k samples of every draw of a
//! pixel are a net, and so are samples [2^(k-1), 2^k) (a 2^(k-1)-aligned
//! block of the shuffled sequence). With A and B the half means, M their
//! average, v the variance of either and c their covariance,
//! E[(A − B)²/4] = (v − c)/2 while Var(M) = (v + c)/2. Scrambled halves
//! are negatively correlated (together they form a finer net; −v ≤ c ≤ 0
//! on every scene measured here), so the split estimate lies, in
//! expectation, between the error of the 2^k-sample image and that of
//! the 2^(k-1)-sample one: an upper bound, tight when the halves are
//! uncorrelated (independent samples, or fireflies a net does not
//! stratify). Between powers of two the last split estimate is scaled by
//! 1/n, which stays an upper bound while the error falls at
//! least as fast as Monte Carlo's. The snapshot of the first half costs
//! 32 bytes a pixel while the render runs.

use super::film::Film;
use crate::settings::SamplerKind;

use glam::DVec3;
use std::ops::Range;

/// Added to b² in relMSE so dark pixels do not dominate (the usual 0.01);
/// `render compare` uses the same.
pub const RELMSE_EPSILON: f64 = 0.01;

/// What a half needs of a pixel's sums: the camera samples' unweighted
/// sum and count, and light tracing's sum and batch count.
type HalfSums = (DVec3, u64, DVec3, u64);

fn half_sums(film: &Film) -> Vec<HalfSums> {
    film.pixels
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let l = film.light_at(i);
            (p.sum, p.count, l.sum, l.batches)
        })
        .collect()
}

/// Tracks a progressive render's estimated relMSE pass by pass.
#[derive(Clone, Debug)]
pub struct ConvergenceEstimate {
    sampler: SamplerKind,
    /// Every pixel's unweighted sum and count when the film held samples
    /// 0..n, n a power of two.
    snapshot: Option<(u32, Vec<HalfSums>)>,
    /// The split estimate at the last power of two reached: (n, relMSE).
    split: Option<(u32, f64)>,
}

impl ConvergenceEstimate {
    pub fn new(sampler: SamplerKind) -> Self {
        ConvergenceEstimate {
            sampler,
            snapshot: None,
            split: None,
        }
    }

    /// The estimated relMSE of `film`, which holds sample indices `held` of
    /// every pixel; call after every pass, in order.
    pub fn update(&mut self, film: &Film, held: Range<u32>) -> f64 {
        // Only Sobol' halves are nets of their own; a piece that does not
        // start at sample 0 has none either.
        if self.sampler != SamplerKind::Sobol || held.start != 0 {
            return film.estimated_relmse();
        }
        let n = held.end;
        if n.is_power_of_two() {
            if let Some((m, snap)) = &self.snapshot {
                if *m * 2 == n {
                    self.split = Some((n, split_relmse(film, snap)));
                }
            }
            self.snapshot = Some((n, half_sums(film)));
        }
        match self.split {
            Some((m, e)) if m <= n => e * m as f64 / n as f64,
            // No split yet (before 16 spp, or 2^k past a resume point):
            // the variance estimate, the best there is.
            _ => film.estimated_relmse(),
        }
    }
}

/// The mean over pixels and channels of (A − B)²·ca·cb/(ca + cb)² /
/// (min(A, B)² + 0.01): the variance of the mean of two independent
/// halves with means A, B of ca, cb samples, estimated from their
/// difference, relative to the smaller half mean. The relMSE's
/// denominator is the converged value, which is unknown here; the pixel's
/// own mean would do where it is near that, but a firefly inflates it and
/// so hides its own error (the `materials` scene's estimate came out 10×
/// low at 16 spp that way). The half without the firefly is the better
/// guess; elsewhere the two agree to within the noise.
fn split_relmse(film: &Film, first: &[HalfSums]) -> f64 {
    let mut acc = 0.0;
    let mut n = 0usize;
    for (i, (p, &(sum_a, ca, light_a, la))) in film.pixels.iter().zip(first).enumerate() {
        let cb = p.count.saturating_sub(ca);
        // Every sample of a half dropped (non-finite radiance): the pixel
        // says nothing about the error; the others still do.
        if ca == 0 || cb == 0 {
            continue;
        }
        let (fa, fb) = (ca as f64, cb as f64);
        // Light tracing's batches, split where the camera samples are.
        let l = film.light_at(i);
        let lb = l.batches.saturating_sub(la);
        let mean = |sum: DVec3, k: u64| {
            if k > 0 {
                sum / k as f64
            } else {
                DVec3::ZERO
            }
        };
        let a = sum_a / fa + mean(light_a, la);
        let b = (p.sum - sum_a) / fb + mean(l.sum - light_a, lb);
        let d = a - b;
        let var = d * d * (fa * fb / ((fa + fb) * (fa + fb)));
        let low = (a * a).min(b * b);
        for k in 0..3 {
            acc += var[k] / (low[k] + RELMSE_EPSILON);
        }
        n += 3;
    }
    if n == 0 {
        f64::INFINITY
    } else {
        acc / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::PASS_SAMPLES;
    use crate::sampling::sampler::{PixelSampler, Sampler};

    const PIXELS: u32 = 4000;

    /// Progressive "renders" of `f` (its integral `exact`) in 4000 pixels
    /// of one row, pass by pass as the renderer adds them: at each n in
    /// `checks`, the tracker's estimate, the variance-based estimate and
    /// the true relMSE of the pixel means.
    fn run(
        kind: SamplerKind,
        f: impl Fn(&mut Sampler) -> f64,
        exact: f64,
        checks: &[u32],
    ) -> Vec<(u32, f64, f64, f64)> {
        let mut film = Film::new(PIXELS, 1);
        let mut tracker = ConvergenceEstimate::new(kind);
        let last = *checks.iter().max().unwrap();
        let mut out = Vec::new();
        let mut n = 0;
        while n < last {
            for x in 0..PIXELS {
                let pixel = PixelSampler::new(kind, 11, x, 0);
                for s in n..n + PASS_SAMPLES {
                    let v = f(&mut pixel.sample(s));
                    let p = &mut film.pixels[x as usize];
                    p.sum += DVec3::splat(v);
                    p.sum_sq += DVec3::splat(v * v);
                    p.count += 1;
                }
            }
            n += PASS_SAMPLES;
            let est = tracker.update(&film, 0..n);
            if checks.contains(&n) {
                let truth = film
                    .pixels
                    .iter()
                    .map(|p| {
                        let d = p.sum.x / p.count as f64 - exact;
                        d * d / (exact * exact + RELMSE_EPSILON)
                    })
                    .sum::<f64>()
                    / PIXELS as f64;
                out.push((n, est, film.estimated_relmse(), truth));
            }
        }
        out
    }

    /// An edge through the first 2D draw (a silhouette in a pixel, on a
    /// background, so that pixel means stay near the truth and the relMSE
    /// form's per-pixel denominators do not bias the comparison), and a
    /// product of two draws (a pixel position times a light sample).
    fn edge(s: &mut Sampler) -> f64 {
        let u = s.next_2d();
        if u.x + 0.6 * u.y < 0.7 {
            2.0
        } else {
            1.0
        }
    }
    // 1 + ∫ (0.7 − 0.6y) dy over [0, 1].
    const EDGE: f64 = 1.4;

    fn two_draws(s: &mut Sampler) -> f64 {
        let a = s.next_2d();
        let b = s.next_2d();
        let lit = if b.x < 0.3 + 0.4 * b.y { 1.0 } else { 0.1 };
        (1.0 + a.x as f64 * a.y as f64) * lit
    }
    // (1 + 1/4) · (0.5·1 + 0.5·0.1): the lit fraction is 0.3 + 0.2 = 0.5.
    const TWO_DRAWS: f64 = 1.25 * 0.55;

    #[test]
    fn sobol_split_estimate_bounds_the_error_from_above_and_is_far_tighter() {
        for (name, f, exact) in [
            ("edge", edge as fn(&mut Sampler) -> f64, EDGE),
            ("two draws", two_draws, TWO_DRAWS),
        ] {
            for (n, est, var_est, truth) in run(SamplerKind::Sobol, f, exact, &[48, 64, 128]) {
                let r = est / truth;
                // At a power of two the split estimate is 2^-s − 1 times
                // the error where the error falls as n^s (module docs):
                // 1.8× for an edge's s ≈ −1.5, ~10% more from the smaller
                // half mean in the denominator. Between powers the 1/n
                // scaling adds (n/2^k)^(−s−1): 1.22× at 48.
                let most = if n.is_power_of_two() { 2.2 } else { 2.8 };
                assert!(r > 0.95 && r < most, "{name}, n = {n}: {est} vs {truth}");
                // Per-sample variance over n: what the estimate was before.
                assert!(
                    var_est > 2.5 * truth,
                    "{name}, n = {n}: {var_est} vs {truth}"
                );
            }
        }
    }

    /// A rare bright path (a caustic through a small light): its pixel's
    /// mean is far above the converged value, which the relMSE divides by;
    /// a tenth of the integral.
    fn firefly(s: &mut Sampler) -> f64 {
        let u = s.next_2d();
        if u.x < 0.001 {
            101.0
        } else {
            1.0
        }
    }

    #[test]
    fn fireflies_do_not_hide_their_own_error() {
        for (n, est, _, truth) in run(SamplerKind::Sobol, firefly, 1.1, &[64, 128]) {
            let r = est / truth;
            // With the pixel's own mean as the denominator: ~0.2.
            assert!(r > 0.5 && r < 2.0, "n = {n}: {est} vs {truth}");
        }
    }

    #[test]
    fn independent_samples_keep_the_variance_estimate() {
        for (n, est, var_est, truth) in run(SamplerKind::Independent, edge, EDGE, &[32, 64]) {
            assert_eq!(est, var_est);
            assert!((est / truth - 1.0).abs() < 0.1, "n = {n}: {est} vs {truth}");
        }
    }

    /// Samples `from..to` of `f` added to every pixel of `film`.
    fn add_samples(film: &mut Film, f: fn(&mut Sampler) -> f64, from: u32, to: u32) {
        for (x, p) in film.pixels.iter_mut().enumerate() {
            let pixel = PixelSampler::new(SamplerKind::Sobol, 3, x as u32, 0);
            for s in from..to {
                let v = f(&mut pixel.sample(s));
                p.sum += DVec3::splat(v);
                p.sum_sq += DVec3::splat(v * v);
                p.count += 1;
            }
        }
    }

    #[test]
    fn a_resumed_render_splits_against_the_film_it_started_from() {
        let mut film = Film::new(500, 1);
        let mut whole = ConvergenceEstimate::new(SamplerKind::Sobol);
        let mut n = 0;
        while n < 64 {
            add_samples(&mut film, edge, n, n + PASS_SAMPLES);
            n += PASS_SAMPLES;
            whole.update(&film, 0..n);
        }
        // A new process resumes from the film holding 0..64, as cli.rs does.
        let mut resumed = ConvergenceEstimate::new(SamplerKind::Sobol);
        resumed.update(&film, 0..64);
        while n < 128 {
            add_samples(&mut film, edge, n, n + PASS_SAMPLES);
            n += PASS_SAMPLES;
            let (a, b) = (whole.update(&film, 0..n), resumed.update(&film, 0..n));
            if n == 128 {
                assert_eq!(a, b);
                assert_ne!(b, film.estimated_relmse());
            }
        }
    }

    #[test]
    fn a_pixel_that_lost_a_half_is_left_out() {
        let mut film = Film::new(300, 1);
        add_samples(&mut film, edge, 0, 16);
        let first = half_sums(&film);
        add_samples(&mut film, edge, 16, 32);
        let all = split_relmse(&film, &first);
        // Pixel 0's first half all dropped (non-finite samples).
        let mut lost = film.clone();
        lost.pixels[0].sum -= first[0].0;
        lost.pixels[0].count -= first[0].1;
        let mut lost_first = first.clone();
        lost_first[0] = (DVec3::ZERO, 0, DVec3::ZERO, 0);
        let without = Film {
            width: 299,
            x1: 299,
            pixels: film.pixels[1..].to_vec(),
            ..film.clone()
        };
        let e = split_relmse(&lost, &lost_first);
        assert!(e.is_finite() && all.is_finite());
        assert_eq!(e, split_relmse(&without, &first[1..]));
    }

    #[test]
    fn before_two_powers_of_two_or_off_sample_zero_the_variance_estimate_is_used() {
        let mut film = Film::new(2, 1);
        for p in &mut film.pixels {
            p.sum = DVec3::splat(4.0);
            p.sum_sq = DVec3::splat(3.0);
            p.count = 8;
        }
        let mut t = ConvergenceEstimate::new(SamplerKind::Sobol);
        assert_eq!(t.update(&film, 0..8), film.estimated_relmse());
        let mut t = ConvergenceEstimate::new(SamplerKind::Sobol);
        assert_eq!(t.update(&film, 8..16), film.estimated_relmse());
        assert!(t.snapshot.is_none());
    }
}
