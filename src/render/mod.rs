//! The render loop: progressive passes over rayon-parallel image tiles,
//! one random stream per pixel sample.
//!
//! Every pixel's sums are accumulated in one canonical order, whatever the
//! tiling, crop or thread count: pass by pass (passes cover fixed ranges
//! of sample indices), and within a pass over the source pixels of its
//! filter footprint in raster order, then sample index. A tile computes the
//! complete sums of its own pixels (rendering the samples of the margin its
//! filter reaches into), so tiles never share a pixel; adding a pass to the
//! film is then per-pixel, and crops rendered apart place into the frame
//! bit for bit.

pub mod convergence;
pub mod film;

use crate::geometry::{Ray, RayDifferential};
use crate::integrator::bsdf_lanes::LaneKernel;
use crate::integrator::light_tracing::LightSplat;
use crate::integrator::path::PathState;
use crate::integrator::wavefront::Wavefront;
use crate::integrator::{estimate, RayCounts};
use crate::light::LightTracer;
use crate::sampling::sampler::{PixelSampler, Sampler, FIRST_DRAWS};
use crate::settings::IntegratorKind;
use crate::tuning::EngineChoice;
use crate::world::Scene;
use film::{Film, Filter, PixelSums};
use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;
use std::cell::RefCell;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Samples per pixel in one pass. Pass k covers sample indices
/// [k·PASS, (k+1)·PASS); interruption, resume and checkpoints happen
/// between passes.
pub const PASS_SAMPLES: u32 = 8;

/// Paths in one wavefront. A tile's paths are traced in batches of this
/// many: a whole 16×16 tile pass (2048) was 4% slower, 128 and 256 up
/// to 4% slower (docs/performance.md, "The wavefront and SIMD lanes").
const BATCH_PATHS: usize = 512;

/// A camera sample's pixel and film position.
type SampleAt = ((u32, u32), Vec2);

thread_local! {
    /// Each render thread's wavefront and its paths' pixels and film
    /// positions, reused tile after tile.
    static WAVEFRONT: RefCell<(Wavefront, Vec<SampleAt>)> = RefCell::default();
}

/// Every camera sample of the pixels in `(x0, y0, x1, y1)` with sample
/// indices `samples`, in raster order and then sample index (the film's
/// canonical order): its pixel, film position, ray (with differentials when
/// the scene uses them) and the sampler that continues its stream. A
/// pixel's samples are made in groups of FIRST_DRAWS (`camera_group`), or
/// one at a time where `LIMN_LANES=off` (as the path tracer's lanes are;
/// the same bits either way).
pub fn camera_samples(
    scene: &Scene,
    region: (u32, u32, u32, u32),
    samples: Range<u32>,
    f: impl FnMut((u32, u32), Vec2, Ray, Option<RayDifferential>, Sampler),
) {
    let (x0, y0, x1, y1) = region;
    let pixels = x1.saturating_sub(x0) as usize * y1.saturating_sub(y0) as usize;
    camera_samples_of(scene, region, 0..pixels, samples, f);
}

/// `camera_samples` of the region's pixels `pixels` (their indices in its
/// raster order) only.
#[inline]
pub fn camera_samples_of(
    scene: &Scene,
    region: (u32, u32, u32, u32),
    pixels: Range<usize>,
    samples: Range<u32>,
    mut f: impl FnMut((u32, u32), Vec2, Ray, Option<RayDifferential>, Sampler),
) {
    camera_groups_of(scene, region, pixels, samples, |q, group| {
        for ((sampler, (ray, rd)), &pos) in group.samplers.iter().zip(group.rays).zip(group.pos) {
            f(q, pos, *ray, *rd, sampler.clone());
        }
    });
}

/// Consecutive camera samples of one pixel, in sample order.
pub struct CameraGroup<'a> {
    pub samplers: &'a [Sampler],
    pub pos: &'a [Vec2],
    pub rays: &'a [(Ray, Option<RayDifferential>)],
}

/// The camera samples of `camera_samples_of`, in the same order, handed
/// to `g` a group of one pixel's samples at a time: FIRST_DRAWS (the
/// last group of a pixel cut short) in lanes (`camera_group`), or one
/// where `LIMN_LANES=off` (as the path tracer's lanes are; the same bits
/// either way). Slices let the wavefront copy a group into its paths in
/// one `extend`: pushed one by one, each path was assembled on the stack
/// and copied through loads that waited on its stores (docs/performance.md,
/// "Where the time goes"). With `PathState` in declaration order the ray,
/// too, is copied straight from the group into the path.
#[inline]
pub fn camera_groups_of(
    scene: &Scene,
    (x0, y0, x1, _): (u32, u32, u32, u32),
    pixels: Range<usize>,
    samples: Range<u32>,
    mut g: impl FnMut((u32, u32), CameraGroup),
) {
    let kernel = LaneKernel::chosen();
    let step = scene.differentials.then_some(scene.differential_step);
    let width = x1.saturating_sub(x0).max(1) as usize;
    for k in pixels {
        let (qx, qy) = (x0 + (k % width) as u32, y0 + (k / width) as u32);
        let pixel = PixelSampler::new(scene.settings.sampler, scene.settings.seed, qx, qy)
            .with_count(scene.settings.spp);
        if kernel == LaneKernel::Off {
            for s in samples.clone() {
                let sampler = pixel.sample(s);
                let pos = Vec2::new(qx as f32, qy as f32) + sampler.camera_2d();
                let ray = match step {
                    Some(step) => {
                        let (ray, rd) = scene.camera.generate_ray_differential(pos, step);
                        (ray, Some(rd))
                    }
                    None => (scene.camera.generate_ray(pos), None),
                };
                let group = CameraGroup {
                    samplers: std::slice::from_ref(&sampler),
                    pos: std::slice::from_ref(&pos),
                    rays: std::slice::from_ref(&ray),
                };
                g((qx, qy), group);
            }
            continue;
        }
        // FIRST_DRAWS samples at a time, the last group cut short.
        let mut s = samples.start;
        while s < samples.end {
            let n = ((samples.end - s) as usize).min(FIRST_DRAWS);
            let (samplers, pos, rays) = camera_group(scene, &pixel, (qx, qy), s, step);
            let group = CameraGroup {
                samplers: &samplers[..n],
                pos: &pos[..n],
                rays: &rays[..n],
            };
            g((qx, qy), group);
            s += n as u32;
        }
    }
}

/// FIRST_DRAWS camera samples of one pixel: their streams, film positions
/// and rays.
type CameraLanes = (
    [Sampler; FIRST_DRAWS],
    [Vec2; FIRST_DRAWS],
    [(Ray, Option<RayDifferential>); FIRST_DRAWS],
);

/// Samples `first..first + FIRST_DRAWS` of pixel (qx, qy), in lanes: the
/// same bits as one at a time (`PixelSampler::first_draws`,
/// `Camera::generate_rays`), and less render time, most where paths are
/// short (docs/performance.md, "The wavefront and SIMD lanes", measures it). Compiled for
/// the baseline target only: an AVX2 copy, called per group, was 1–6%
/// slower.
#[inline(always)]
fn camera_group(
    scene: &Scene,
    pixel: &PixelSampler,
    (qx, qy): (u32, u32),
    first: u32,
    step: Option<Vec2>,
) -> CameraLanes {
    let (samplers, draws) = pixel.first_draws(first);
    let pos = draws.map(|u| Vec2::new(qx as f32, qy as f32) + u);
    let rays = scene.camera.generate_rays(&pos, step);
    (samplers, pos, rays)
}

/// A window of pixels: [x0, x1) × [y0, y1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crop {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

/// How the path tracer's samples are run. Both give the same bits
/// (`tests/wavefront.rs`); the wavefront is faster (docs/performance.md,
/// "The wavefront and SIMD lanes"), one at a time is the reference it is checked against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PathEngine {
    /// Batches of paths, bounce by bounce (`integrator::wavefront`).
    #[default]
    Wavefront,
    /// Each camera sample's path to its end before the next
    /// (`integrator::path::li`).
    OneAtATime,
}

impl PathEngine {
    /// The wavefront, or one at a time where [`crate::tuning`] asks for
    /// it (for measuring the two with one binary, as its node test does
    /// for the traversal).
    pub fn chosen() -> Self {
        match crate::tuning::get().engine {
            EngineChoice::Wavefront => PathEngine::Wavefront,
            EngineChoice::OneAtATime => PathEngine::OneAtATime,
        }
    }
}

/// What to render: which sample indices of every pixel, in which window.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderRequest {
    pub samples: Range<u32>,
    pub crop: Crop,
    pub engine: PathEngine,
}

impl RenderRequest {
    /// All `spp` samples of the whole image.
    pub fn full(scene: &Scene) -> Self {
        RenderRequest {
            samples: 0..scene.settings.spp,
            crop: Crop {
                x0: 0,
                y0: 0,
                x1: scene.settings.width,
                y1: scene.settings.height,
            },
            engine: PathEngine::chosen(),
        }
    }
}

/// What a render produced besides the film.
#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    pub seconds: f64,
    pub samples: u64,
    pub rays: RayCounts,
    /// Samples whose radiance was NaN or infinite and was dropped.
    pub dropped_samples: u64,
    /// The sample indices every pixel really has (short of the request when
    /// stopped early).
    pub samples_done: Range<u32>,
}

/// Called after each finished tile with (units done, units in all, samples
/// done), a unit being one tile of one pass.
pub type Progress<'a> = &'a (dyn Fn(u64, u64, u64) + Sync);

/// Called after every pass with the film and the sample indices it holds;
/// returning true ends the render there (a time budget, an error target).
pub type AfterPass<'a> = &'a mut dyn FnMut(&Film, Range<u32>) -> bool;

/// Render `req` with no way to stop early.
pub fn render(scene: &Scene, samples: Range<u32>, progress: Progress) -> (Film, RenderStats) {
    let mut req = RenderRequest::full(scene);
    req.samples = samples;
    // No start film: nothing to mismatch.
    match render_request(scene, &req, None, progress, &AtomicBool::new(false), None) {
        Ok(r) => r,
        Err(e) => unreachable!("{e}"),
    }
}

fn tile_size(filter: Filter) -> u32 {
    // For benchmarks only (scripts/measure/tile_sizes.sh): every tile computes its
    // own pixels' complete sums, so the image does not depend on it.
    if let Some(n) = crate::tuning::get().tile_size {
        return n;
    }
    // A wider filter recomputes a margin around each tile: larger tiles
    // keep that overhead small ((32+4)²/32² ≈ 1.27).
    match filter {
        Filter::Box => 16,
        Filter::Gaussian | Filter::Tent => 32,
    }
}

/// Render `req`, continuing the sums in `start` when given (a resumed or
/// progressive render: `start` holds samples before `req.samples`, over
/// `req.crop`; another window is an error). When `stop` becomes true, the
/// pass in flight is finished and the render ends there. `after_pass` is
/// called with the film after every pass.
pub fn render_request(
    scene: &Scene,
    req: &RenderRequest,
    start: Option<Film>,
    progress: Progress,
    stop: &AtomicBool,
    mut after_pass: Option<AfterPass>,
) -> crate::error::Result<(Film, RenderStats)> {
    let start_time = Instant::now();
    let (w, h) = (scene.settings.width, scene.settings.height);
    let c = req.crop;
    let filter = Filter::from(scene.settings.filter);
    let ts = tile_size(filter);
    let tiles: Vec<(u32, u32)> = (c.y0..c.y1)
        .step_by(ts as usize)
        .flat_map(|y| (c.x0..c.x1).step_by(ts as usize).map(move |x| (x, y)))
        .collect();
    let mut film = match start {
        Some(f) if (f.x0, f.y0, f.x1, f.y1) == (c.x0, c.y0, c.x1, c.y1) => f,
        Some(f) => {
            return Err(crate::error::Error::input(format!(
            "the film to continue covers pixels {},{},{},{}, but the render asks for {},{},{},{}",
            f.x0, f.y0, f.x1, f.y1, c.x0, c.y0, c.x1, c.y1
        )))
        }
        None => Film::window(w, h, c.x0, c.y0, c.x1, c.y1),
    };
    let passes = passes(req.samples.clone());
    let units = (tiles.len() * passes.len()) as u64;
    let done = AtomicU64::new(0);
    let samples_done = AtomicU64::new(0);
    let dropped = AtomicU64::new(0);
    let mut rays = RayCounts::default();
    let mut reached = req.samples.start;
    // Each tile's sums, reused pass after pass: allocating them anew each
    // pass made the allocator hand pages back to the kernel and fault them
    // in again (3% of a render in the kernel's page clearing).
    let mut results: Vec<(Vec<PixelSums>, RayCounts)> = tiles
        .iter()
        .map(|&(x0, y0)| {
            let n = ((x0 + ts).min(c.x1) - x0) * ((y0 + ts).min(c.y1) - y0);
            (vec![PixelSums::default(); n as usize], RayCounts::default())
        })
        .collect();
    let row_len = (c.x1 - c.x0) as usize;
    // Light tracing's batch being summed, kept from pass to pass.
    let mut light_acc = Vec::new();
    for pass in passes {
        // The film's rows in bands of one tile row each: a tile adds its
        // sums into its band as soon as it is done, in parallel with the
        // other bands' tiles, instead of all tiles one after the other
        // once the pass is over (which left the other threads idle). Each
        // pixel still gets its passes' sums in pass order, so the image
        // is the same.
        let bands: Vec<Mutex<&mut [PixelSums]>> = film
            .pixels
            .chunks_mut(row_len * ts as usize)
            .map(Mutex::new)
            .collect();
        tiles
            .par_iter()
            .zip(results.par_iter_mut())
            .for_each(|(&(x0, y0), (sums, counts))| {
                let x1 = (x0 + ts).min(c.x1);
                let y1 = (y0 + ts).min(c.y1);
                let bad = trace_tile(
                    scene,
                    req.engine,
                    filter,
                    (x0, y0, x1, y1),
                    &pass,
                    sums,
                    counts,
                );
                dropped.fetch_add(bad, Ordering::Relaxed);
                {
                    let band = &bands[((y0 - c.y0) / ts) as usize];
                    // A poisoned lock means another tile panicked, and
                    // that panic ends the render anyway.
                    let mut rows = band.lock().unwrap_or_else(|e| e.into_inner());
                    film::add_tile_rows(&mut rows, row_len, x0 - c.x0, (x1 - x0) as usize, sums);
                }
                let n = ((x1 - x0) * (y1 - y0)) as u64 * pass.len() as u64;
                let sd = samples_done.fetch_add(n, Ordering::Relaxed) + n;
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(d, units, sd);
            });
        drop(bands);
        for (_, counts) in &results {
            rays.add(counts);
        }
        if let Some(lt) = &scene.light_tracer {
            let bad = light_pass(
                scene,
                lt,
                pass.clone(),
                &mut film,
                &mut light_acc,
                &mut rays,
            );
            dropped.fetch_add(bad, Ordering::Relaxed);
        }
        reached = pass.end;
        let enough = after_pass
            .as_mut()
            .is_some_and(|f| f(&film, req.samples.start..reached));
        if enough || stop.load(Ordering::Relaxed) {
            break;
        }
    }
    let stats = RenderStats {
        seconds: start_time.elapsed().as_secs_f64(),
        samples: (c.x1 - c.x0) as u64 * (c.y1 - c.y0) as u64 * (reached - req.samples.start) as u64,
        rays,
        dropped_samples: dropped.load(Ordering::Relaxed),
        samples_done: req.samples.start..reached,
    };
    Ok((film, stats))
}

/// `samples` in passes whose boundaries are absolute multiples of
/// `PASS_SAMPLES`, so that a resumed render's passes are the whole
/// render's.
fn passes(samples: Range<u32>) -> Vec<Range<u32>> {
    let mut passes = Vec::new();
    let mut s = samples.start;
    while s < samples.end {
        // In u64: the next multiple past the last one below 2^32 is 2^32.
        let next = (s as u64 / PASS_SAMPLES as u64 + 1) * PASS_SAMPLES as u64;
        let e = next.min(samples.end as u64) as u32;
        passes.push(s..e);
        s = e;
    }
    passes
}

/// One pass's samples over one tile, `(x0, y0, x1, y1)`: the tile's own
/// pixels and the margin the filter reaches around it, splatted into the
/// tile's `sums`. Returns how many samples were dropped as not finite.
fn trace_tile(
    scene: &Scene,
    engine: PathEngine,
    filter: Filter,
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    pass: &Range<u32>,
    sums: &mut [PixelSums],
    counts: &mut RayCounts,
) -> u64 {
    let (w, h) = (scene.settings.width, scene.settings.height);
    let margin = filter.margin() as i64;
    sums.fill(PixelSums::default());
    *counts = RayCounts::default();
    let mut bad = 0u64;
    // Source pixels: the tile and the margin its filter reaches.
    let sx0 = (x0 as i64 - margin).max(0) as u32;
    let sy0 = (y0 as i64 - margin).max(0) as u32;
    let sx1 = (x1 as i64 + margin).min(w as i64) as u32;
    let sy1 = (y1 as i64 + margin).min(h as i64) as u32;
    let mut splat = |(qx, qy): (u32, u32), pos: Vec2, l: Vec3| {
        let own = qx >= x0 && qx < x1 && qy >= y0 && qy < y1;
        if !l.is_finite() {
            // Count each dropped sample once, in its own tile.
            if own {
                bad += 1;
            }
            return;
        }
        film::splat(filter, sums, (x0, y0, x1, y1), (qx, qy), own, pos, l);
    };
    let region = (sx0, sy0, sx1, sy1);
    if scene.settings.integrator == IntegratorKind::Path && engine == PathEngine::Wavefront {
        // The tile's paths in wavefronts of up to BATCH_PATHS,
        // splatted in the order the loop below splats them.
        // Nothing in here may call into rayon: a stolen tile
        // on this thread would find the wavefront borrowed.
        WAVEFRONT.with_borrow_mut(|(wf, at)| {
            // Whole pixels to a wavefront, so that the loop
            // filling it does not also run it (the run inlined
            // into it made each push a call).
            let pixels = ((sx1 - sx0) * (sy1 - sy0)) as usize;
            let per_batch = (BATCH_PATHS / pass.len().max(1)).max(1);
            for first in (0..pixels).step_by(per_batch) {
                wf.clear();
                at.clear();
                let batch = first..(first + per_batch).min(pixels);
                camera_groups_of(scene, region, batch, pass.clone(), |q, g| {
                    // A literal None without differentials:
                    // copying the group's None would copy its
                    // undefined payload too (1.02-1.03x the
                    // time without this; docs/performance.md).
                    wf.paths
                        .extend(g.rays.iter().zip(g.samplers).map(|(&(ray, rd), sampler)| {
                            let rd = if scene.differentials { rd } else { None };
                            PathState::new(ray, rd, sampler.clone())
                        }));
                    at.extend(g.pos.iter().map(|&pos| (q, pos)));
                });
                counts.camera += wf.paths.len() as u64;
                wf.run(scene, counts);
                for (path, &(q, pos)) in wf.paths.iter().zip(at.iter()) {
                    splat(q, pos, path.result);
                }
            }
            wf.clear();
            at.clear();
        });
    } else {
        camera_samples(
            scene,
            region,
            pass.clone(),
            |q, pos, ray, rd, mut sampler| {
                let l = estimate(scene, &ray, rd.as_ref(), &mut sampler, counts);
                splat(q, pos, l);
            },
        );
    }
    bad
}

/// Light paths traced in one job of `light_pass`.
const LIGHT_CHUNK: u32 = 1024;

/// Jobs whose splats are held at once: enough to keep any thread count
/// busy, few enough that a scene asking for many light paths does not
/// hold a pass's splats in memory (at most 256 × 1024 paths' worth).
const LIGHT_WAVE: usize = 256;

/// The light paths of sample indices `pass` (`integrator::light_tracing`),
/// added to `film`'s light sums: each sample index's paths make one
/// estimate of every pixel of the window (a batch), added in sample order
/// and, within it, in path order, whatever the thread count. A crop traces
/// every path and keeps what lands in its window. `acc` is the batch being
/// summed (all zero between calls, kept for the next pass). Returns how
/// many light paths were dropped for a value that was not finite.
fn light_pass(
    scene: &Scene,
    lt: &LightTracer,
    pass: Range<u32>,
    film: &mut Film,
    acc: &mut Vec<DVec3>,
    rays: &mut RayCounts,
) -> u64 {
    let m = lt.paths_per_sample;
    let per_sample = m.div_ceil(LIGHT_CHUNK);
    let jobs: Vec<(u32, u32)> = pass
        .clone()
        .flat_map(|s| (0..per_sample).map(move |k| (s, k)))
        .collect();
    let window = (film.x0, film.y0, film.x1, film.y1);
    acc.resize(film.pixels.len(), DVec3::ZERO);
    let mut touched = Vec::new();
    let mut bad = 0;
    // Each sample index's batch, added to the film once its last job is in.
    let flush = |film: &mut Film, acc: &mut [DVec3], touched: &mut Vec<u32>| {
        let light = film.light_mut();
        for &k in touched.iter() {
            let (p, v) = (&mut light[k as usize], acc[k as usize]);
            p.sum += v;
            p.sum_sq += v * v;
            acc[k as usize] = DVec3::ZERO;
        }
        touched.clear();
        for p in light {
            p.batches += 1;
        }
    };
    for wave in jobs.chunks(LIGHT_WAVE) {
        let results: Vec<(Vec<LightSplat>, RayCounts)> = wave
            .par_iter()
            .map(|&(s, k)| {
                let mut counts = RayCounts::default();
                let splats = (k * LIGHT_CHUNK..((k + 1) * LIGHT_CHUNK).min(m))
                    .filter_map(|i| lt.trace(scene, s, i, &mut counts))
                    .collect();
                (splats, counts)
            })
            .collect();
        for (&(_, k), (splats, counts)) in wave.iter().zip(&results) {
            rays.add(counts);
            for sp in splats {
                if sp.value.is_finite() {
                    lt.spread(sp, window, acc, &mut touched);
                } else {
                    bad += 1;
                }
            }
            if k + 1 == per_sample {
                flush(film, acc, &mut touched);
            }
        }
    }
    bad
}
