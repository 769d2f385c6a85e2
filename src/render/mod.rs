//! The render loop: rayon over image tiles, one random stream per pixel
//! sample, tile films merged in a fixed order.

pub mod camera;
pub mod film;
pub mod sampler;

use crate::integrator::{estimate, RayCounts};
use crate::scene::Scene;
use film::{Film, Filter};
use glam::Vec2;
use rayon::prelude::*;
use sampler::Sampler;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

pub const TILE_SIZE: u32 = 16;

/// What a render produced besides the film.
#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    pub seconds: f64,
    pub samples: u64,
    pub rays: RayCounts,
    /// Samples whose radiance was NaN or infinite and was dropped.
    pub dropped_samples: u64,
}

/// Called after each finished tile with (tiles done, tiles in all, samples done).
pub type Progress<'a> = &'a (dyn Fn(u64, u64, u64) + Sync);

/// Render sample indices `samples` (a range of the full `0..spp`) of every
/// pixel. Pixel sums depend only on (seed, pixel, sample index), never on
/// the thread count or the order tiles finish in.
pub fn render(
    scene: &Scene,
    samples: std::ops::Range<u32>,
    progress: Progress,
) -> (Film, RenderStats) {
    let start = Instant::now();
    let (w, h) = (scene.settings.width, scene.settings.height);
    let filter = Filter::from(scene.settings.filter);
    let margin = filter.margin();
    let tiles: Vec<(u32, u32)> = (0..h.div_ceil(TILE_SIZE))
        .flat_map(|ty| (0..w.div_ceil(TILE_SIZE)).map(move |tx| (tx * TILE_SIZE, ty * TILE_SIZE)))
        .collect();
    let n_tiles = tiles.len() as u64;
    let done = AtomicU64::new(0);
    let dropped = AtomicU64::new(0);
    let samples_done = AtomicU64::new(0);
    let results: Vec<(Film, RayCounts)> = tiles
        .par_iter()
        .map(|&(x0, y0)| {
            let x1 = (x0 + TILE_SIZE).min(w);
            let y1 = (y0 + TILE_SIZE).min(h);
            let mut film = Film::window(
                w,
                h,
                x0.saturating_sub(margin),
                y0.saturating_sub(margin),
                (x1 + margin).min(w),
                (y1 + margin).min(h),
            );
            let mut counts = RayCounts::default();
            let mut bad = 0u64;
            for y in y0..y1 {
                for x in x0..x1 {
                    for s in samples.clone() {
                        let mut sampler = Sampler::new(scene.settings.seed, x, y, s);
                        let pos = Vec2::new(x as f32, y as f32) + sampler.next_2d();
                        let ray = scene.camera.generate_ray(pos);
                        let l = estimate(scene, &ray, &mut sampler, &mut counts);
                        if l.is_finite() {
                            film.add_sample(filter, x, y, pos, l);
                        } else {
                            bad += 1;
                        }
                    }
                }
            }
            dropped.fetch_add(bad, Ordering::Relaxed);
            let n = ((x1 - x0) * (y1 - y0)) as u64 * samples.len() as u64;
            let sd = samples_done.fetch_add(n, Ordering::Relaxed) + n;
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(d, n_tiles, sd);
            (film, counts)
        })
        .collect();
    let mut film = Film::new(w, h);
    let mut rays = RayCounts::default();
    for (tile, counts) in &results {
        film.merge(tile);
        rays.add(counts);
    }
    let stats = RenderStats {
        seconds: start.elapsed().as_secs_f64(),
        samples: w as u64 * h as u64 * samples.len() as u64,
        rays,
        dropped_samples: dropped.load(Ordering::Relaxed),
    };
    (film, stats)
}
