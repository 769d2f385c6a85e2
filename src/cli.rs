//! The `render` command's work: flags applied to a scene, the render run,
//! the image written. `main.rs` only parses and exits. Part of the binary,
//! not of the library's API.

use limn::accel::bvh::VERY_FAST_SAMPLES_PER_PRIMITIVE;
use limn::build::build_scene_cached;
use limn::build::geometry_cache::GeometryCache;
use limn::error::{Error, ErrorKind, Result};
use limn::io::film_exr::{read_film, write_film, FilmMeta};
use limn::io::output::{write_image, Image, ImageFormat, ImageMeta};
use limn::render::convergence::ConvergenceEstimate;
use limn::render::film::Film;
use limn::render::{render_request, Crop, Progress, RenderRequest, RenderStats};
use limn::scene::description::{
    GeometryDesc, IntegratorKind, SamplerKind, SceneDescription, SphereSampling, TextureFilter,
};
use limn::scene::load_scene;
use limn::scene::overrides::SetFlag;
use limn::settings::Named;
use limn::tuning::BvhPreset;
use limn::world::Scene;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Settings from the command line that override the scene's `[render]`.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    pub spp: Option<u32>,
    pub seed: Option<u64>,
    pub max_depth: Option<i32>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub integrator: Option<IntegratorKind>,
    pub sphere_sampling: Option<SphereSampling>,
    pub texture_filter: Option<TextureFilter>,
    pub sampler: Option<SamplerKind>,
    /// Level for every mesh tagged with `subdivision`.
    pub subdiv_levels: Option<u32>,
}

impl Overrides {
    /// The flags applied to `desc`, each checked by the rule the scene
    /// file's key is checked by (`limn::settings::ranges`), so that a flag
    /// and its key say the same of a bad value.
    pub fn apply(&self, desc: &mut SceneDescription) -> Result<()> {
        use limn::settings::ranges;
        fn checked<T>(
            rule: std::result::Result<T, String>,
            v: impl std::fmt::Display,
            flag: &str,
            key: &str,
        ) -> Result<T> {
            rule.map_err(|m| {
                Error::input(format!("{m}, got {v} (the flag sets {key})")).at_key(flag)
            })
        }
        let r = &mut desc.render;
        for (v, flag, key, field) in [
            (self.spp, "--spp", "render.spp", &mut r.spp),
            (self.width, "--width", "render.width", &mut r.width),
            (self.height, "--height", "render.height", &mut r.height),
        ] {
            if let Some(v) = v {
                *field = checked(ranges::count(v as i64, 1), v, flag, key)?;
            }
        }
        if let Some(v) = self.seed {
            r.seed = v;
        }
        if let Some(v) = self.max_depth {
            r.max_depth = checked(
                ranges::max_depth(v as i64),
                v,
                "--max-depth",
                "render.max_depth",
            )?;
        }
        if let Some(v) = self.integrator {
            r.integrator = v;
        }
        if let Some(v) = self.sphere_sampling {
            r.sphere_sampling = v;
        }
        if let Some(v) = self.texture_filter {
            r.texture_filter = v;
        }
        if let Some(v) = self.sampler {
            r.sampler = v;
        }
        if let Some(v) = self.subdiv_levels {
            let levels = checked(
                ranges::subdivision_levels(v as i64),
                v,
                "--subdiv-levels",
                "shapes[i].subdivision.levels",
            )?;
            for s in &mut desc.shapes {
                if let GeometryDesc::Mesh {
                    subdivision: Some(sub),
                    ..
                } = &mut s.geometry
                {
                    sub.levels = levels;
                }
            }
        }
        Ok(())
    }
}

/// Parse `START..END` (sample indices, END exclusive).
/// `--define NAME=VALUE`.
pub fn parse_define(s: &str) -> std::result::Result<(String, String), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got {s:?}"))?;
    let k = k.trim();
    if k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(format!(
            "a parameter name is letters, digits and `_`, got {k:?}"
        ));
    }
    Ok((k.to_string(), v.to_string()))
}

pub fn parse_samples(s: &str) -> std::result::Result<Range<u32>, String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("expected START..END, got {s:?}"))?;
    let a: u32 = a
        .trim()
        .parse()
        .map_err(|_| format!("bad START in {s:?}"))?;
    let b: u32 = b.trim().parse().map_err(|_| format!("bad END in {s:?}"))?;
    if a >= b {
        return Err(format!("START must be below END, got {s:?}"));
    }
    Ok(a..b)
}

/// Parse `X0,Y0,X1,Y1` (pixels, X1 and Y1 exclusive).
pub fn parse_crop(s: &str) -> std::result::Result<Crop, String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|x| x.trim().parse::<u32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("expected X0,Y0,X1,Y1 (whole numbers), got {s:?}"))?;
    if v.len() != 4 || v[0] >= v[2] || v[1] >= v[3] {
        return Err(format!(
            "expected X0,Y0,X1,Y1 with X0 < X1 and Y0 < Y1, got {s:?}"
        ));
    }
    Ok(Crop {
        x0: v[0],
        y0: v[1],
        x1: v[2],
        y1: v[3],
    })
}

/// One render the CLI was asked for.
#[derive(Clone, Debug, Default)]
pub struct RenderJob {
    pub scene: PathBuf,
    pub output: PathBuf,
    pub overrides: Overrides,
    pub sets: Vec<SetFlag>,
    /// `--define NAME=VALUE`: a Mitsuba scene's parameters.
    pub defines: Vec<(String, String)>,
    /// `--lenient`: a Mitsuba scene's unsupported parts are substituted by
    /// their closest model (or left out), with a warning each.
    pub lenient: bool,
    pub threads: Option<usize>,
    pub exposure: f32,
    pub quiet: bool,
    /// `--check-against REF --max-relmse X`: fail (exit 3) when the render's
    /// relMSE against REF exceeds X.
    pub check_against: Option<(PathBuf, f64)>,
    /// Only these sample indices of every pixel (default: all of them).
    pub samples: Option<Range<u32>>,
    pub crop: Option<Crop>,
    /// Write the film's exact sums into the EXR (for merge and resume).
    pub keep_sums: bool,
    /// Continue this partial render (an EXR with sums).
    pub resume: Option<PathBuf>,
    /// Write the output every this many seconds while rendering.
    pub checkpoint_every: Option<f64>,
    /// Write statistics as JSON here.
    pub stats: Option<PathBuf>,
    /// Accept renders beyond the size limits.
    pub allow_huge: bool,
    /// Stop after the pass that spends this many seconds (the image holds
    /// the spp reached).
    pub time_limit: Option<f64>,
    /// Stop once the estimated relMSE (render::convergence) falls below this.
    pub target_error: Option<f64>,
    /// `--geometry-cache DIR`: take the built geometry from DIR, or store
    /// it there (`build::geometry_cache`).
    pub geometry_cache: Option<PathBuf>,
}

/// How a render ended, for the summary line and `--stats`.
pub struct RenderOutcome {
    pub stats: RenderStats,
    pub interrupted: bool,
    pub spp: u32,
    /// With `--target-error` or `--time-limit`: the relMSE estimated after
    /// the last pass (render::convergence).
    pub estimated_relmse: Option<f64>,
}

fn meta_for(scene: &Scene, film: &Film, samples: Range<u32>, seconds: f64, hash: u64) -> FilmMeta {
    FilmMeta {
        width: scene.settings.width,
        height: scene.settings.height,
        samples,
        crop: Crop {
            x0: film.x0,
            y0: film.y0,
            x1: film.x1,
            y1: film.y1,
        },
        seed: scene.settings.seed,
        scene_hash: hash,
        seconds,
        integrator: scene.settings.integrator.name().to_owned(),
        footprint_spp: scene
            .differentials
            .then(|| scene.settings.footprint_spp.unwrap_or(scene.settings.spp)),
    }
}

/// Write `film` to `path` in the format its extension asks for; EXR with
/// the film's sums when `keep_sums`.
fn write_output(
    path: &Path,
    film: &Film,
    meta: &FilmMeta,
    keep_sums: bool,
    exposure: f32,
    parallel: bool,
) -> Result<()> {
    match ImageFormat::from_path(path)? {
        ImageFormat::Exr => write_film(path, film, meta, keep_sums, parallel),
        ImageFormat::Png => {
            let pixels = film.develop();
            write_image(
                path,
                &Image {
                    width: film.x1 - film.x0,
                    height: film.y1 - film.y0,
                    pixels: &pixels,
                },
                &ImageMeta::default(),
                exposure,
            )
        }
    }
}

/// The files a job writes, with the flags that name them (checkpoints go
/// to the image's own file).
fn outputs(job: &RenderJob) -> impl Iterator<Item = (&'static str, &PathBuf)> {
    [
        Some(("-o", &job.output)),
        job.stats.as_ref().map(|p| ("--stats", p)),
    ]
    .into_iter()
    .flatten()
}

/// Refuse outputs that would replace a file the render reads: the scene,
/// its meshes, glTF buffers and textures, the `--check-against` reference.
/// (`--resume` may name the output: it is read before the output is
/// written.)
fn check_inputs_kept(job: &RenderJob, desc: &SceneDescription) -> Result<()> {
    let mut inputs = vec![job.scene.clone()];
    for f in desc.input_files() {
        let gltf = f
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
        if gltf {
            inputs.extend(limn::io::gltf_mesh::buffer_files(&f));
        }
        inputs.push(f);
    }
    inputs.extend(job.check_against.as_ref().map(|(p, _)| p.clone()));
    for (key, out) in outputs(job) {
        limn::io::output::check_not_an_input(out, &inputs, key)?;
    }
    Ok(())
}

/// Refuse a batch in which two jobs would write the same image or
/// statistics file, naming both scenes.
pub fn check_distinct_outputs(jobs: &[RenderJob]) -> Result<()> {
    let mut seen: HashMap<PathBuf, &Path> = HashMap::new();
    for job in jobs {
        for (key, out) in outputs(job) {
            let target = limn::io::output::output_target(out);
            if let Some(other) = seen.insert(target, &job.scene) {
                return Err(Error::input(format!(
                    "{} and {} would both be written to {}; render them to different folders \
                     or rename one",
                    other.display(),
                    job.scene.display(),
                    out.display()
                ))
                .at_key(key));
            }
        }
    }
    Ok(())
}

/// The most worker threads `--threads` may ask for: more only costs
/// memory and start-up time (each thread has its own stack).
pub const MAX_THREADS: usize = 1024;

/// The largest `--exposure` in stops either way: 2^100 still scales an f32
/// pixel without overflow.
pub const MAX_EXPOSURE: f32 = 100.0;

/// The flags that need no scene: threads and exposure.
fn check_flags(job: &RenderJob) -> Result<()> {
    if let Some(n) = job.threads {
        if n == 0 || n > MAX_THREADS {
            return Err(Error::input(format!(
                "must be from 1 to {MAX_THREADS} worker threads, got {n}"
            ))
            .at_key("--threads"));
        }
    }
    if !(job.exposure.abs() <= MAX_EXPOSURE) {
        return Err(Error::input(format!(
            "must be a number of stops from -{MAX_EXPOSURE} to {MAX_EXPOSURE}, got {}",
            job.exposure
        ))
        .at_key("--exposure"));
    }
    Ok(())
}

/// Load, build, render and write one scene. `stop` ends the render after
/// the pass in flight (SIGINT/SIGTERM); the image then holds the samples
/// it really has, with its sums, so that `--resume` can continue it.
pub fn run_render(job: &RenderJob, progress: Progress, stop: &AtomicBool) -> Result<RenderOutcome> {
    // Fail on a bad output name, flag or reference before spending time rendering.
    let format = ImageFormat::from_path(&job.output)?;
    check_flags(job)?;
    for (key, out) in outputs(job) {
        limn::io::output::check_output(out, key)?;
    }
    let reference = match &job.check_against {
        Some((path, _)) => {
            Some(limn::compare::read_rgb_exr(path).map_err(|e| e.at_key("--check-against"))?)
        }
        None => None,
    };
    let desc = job_description(job)?;
    // Building first: it reports an unreadable mesh or texture at its key,
    // line and column in the scene; the hash then reads files that exist.
    let cache =
        (job.geometry_cache.as_deref()).and_then(|dir| GeometryCache::for_scene(dir, &desc));
    let scene = build_scene_cached(&desc, cache.as_ref())?;
    crate::heap::release_freed_memory();
    let hash = limn::scene::hash::scene_hash(&desc)?;
    let (w, h, spp) = (
        scene.settings.width,
        scene.settings.height,
        scene.settings.spp,
    );
    let mut req = RenderRequest::full(&scene);
    if let Some(c) = job.crop {
        if c.x1 > w || c.y1 > h {
            return Err(
                Error::input(format!("{c:?} reaches outside the {w}x{h} image")).at_key("--crop"),
            );
        }
        req.crop = c;
    }
    if let Some(s) = &job.samples {
        req.samples = s.clone();
    }
    let piece = job.samples.is_some() || job.crop.is_some();
    let keep_sums =
        job.keep_sums || piece || job.checkpoint_every.is_some() || job.resume.is_some();
    if (keep_sums || job.resume.is_some()) && format != ImageFormat::Exr {
        return Err(
            Error::input("pieces, checkpoints and resumed renders need an .exr output")
                .at_key("-o"),
        );
    }
    let start = match &job.resume {
        Some(partial) => Some(resume_from(partial, &desc, hash, &mut req)?),
        None => None,
    };
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = job.threads {
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| Error::runtime(format!("cannot start threads: {e}")))?;
    let t0 = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut checkpoint_error: Option<Error> = None;
    let base_samples = job.samples.clone().unwrap_or(0..spp).start;
    let mut convergence = ConvergenceEstimate::new(scene.settings.sampler);
    // A resumed film's samples count: at a power of two they are the
    // first half the next split compares against.
    if let Some(f) = &start {
        convergence.update(f, base_samples..req.samples.start);
    }
    let estimate_error = job.target_error.is_some() || job.time_limit.is_some();
    let mut estimated_relmse = None;
    let mut after = |film: &Film, done: Range<u32>| -> bool {
        if let Some(every) = job.checkpoint_every {
            if last_checkpoint.elapsed().as_secs_f64() >= every {
                last_checkpoint = Instant::now();
                let meta = meta_for(
                    &scene,
                    film,
                    base_samples..done.end,
                    t0.elapsed().as_secs_f64(),
                    hash,
                );
                if let Err(e) = write_output(&job.output, film, &meta, true, job.exposure, false) {
                    checkpoint_error = Some(e);
                    return true;
                }
            }
        }
        if estimate_error {
            estimated_relmse = Some(convergence.update(film, base_samples..done.end));
        }
        let reached = job
            .target_error
            .is_some_and(|x| estimated_relmse.is_some_and(|e| e <= x));
        reached
            || job
                .time_limit
                .is_some_and(|t| t0.elapsed().as_secs_f64() >= t)
    };
    let (film, stats) =
        pool.install(|| render_request(&scene, &req, start, progress, stop, Some(&mut after)))?;
    if let Some(e) = checkpoint_error {
        return Err(e);
    }
    // Ended early by a signal, not by a time budget or an error target.
    let interrupted =
        stats.samples_done.end < req.samples.end && stop.load(std::sync::atomic::Ordering::Relaxed);
    let held = base_samples..stats.samples_done.end;
    let meta = meta_for(&scene, &film, held.clone(), stats.seconds, hash);
    write_output(
        &job.output,
        &film,
        &meta,
        keep_sums || interrupted,
        job.exposure,
        // As many cores as the render had (another pool, now idle).
        job.threads != Some(1),
    )?;
    if let Some(p) = &job.stats {
        write_stats(p, job, &scene, &stats, &held, estimated_relmse)?;
    }
    if let (Some(reference), Some((path, max)), false) =
        (reference, &job.check_against, interrupted)
    {
        check_against(&film, &reference, &job.output, path, *max)?;
    }
    Ok(RenderOutcome {
        stats,
        interrupted,
        spp: held.len() as u32,
        estimated_relmse,
    })
}

/// The job's scene with its flags applied, checked against the size
/// budget and against its own `--samples`.
fn job_description(job: &RenderJob) -> Result<SceneDescription> {
    let mut desc = limn::scene::load_scene_with(&job.scene, &job.sets, &job.defines, job.lenient)?;
    job.overrides.apply(&mut desc)?;
    desc.render.allow_huge = job.allow_huge;
    check_inputs_kept(job, &desc)?;
    limn::scene::limits::check_render_budget_with(&desc, job.allow_huge)?;
    // A piece's samples are indices among the render's spp: past them it
    // would be another render (and, with textures, filter for the wrong
    // spp). Samples cost time, not memory, so the size budget has no say.
    if let Some(r) = &job.samples {
        if r.end > desc.render.spp {
            return Err(Error::input(format!(
                "--samples {}..{} reaches past the render's {} spp (give --spp {} or more)",
                r.start, r.end, desc.render.spp, r.end
            ))
            .at_key("--samples"));
        }
    }
    Ok(desc)
}

/// The film of a partial render to continue (`--resume`), after checking
/// it is this render's: the same scene and settings, window and first
/// sample, and footprints; `req` then asks for the samples it lacks.
fn resume_from(
    partial: &Path,
    desc: &SceneDescription,
    hash: u64,
    req: &mut RenderRequest,
) -> Result<Film> {
    let (film, meta) = read_film(partial).map_err(|e| e.at_key("--resume"))?;
    let fail = |m: String| Error::input(m).in_file(partial).at_key("--resume");
    if let (Some(f), Some(g)) = (meta.footprint_spp, desc.footprint_spp()) {
        if f != g {
            return Err(fail(format!(
                "the partial render filtered textures over footprints sized for {f} spp, \
                 this render would size them for {g}: add --set render.footprint_spp={f} \
                 to continue it with the same footprints"
            )));
        }
    }
    if meta.scene_hash != hash {
        let hint = if desc.render.sampler == SamplerKind::Multijitter {
            " (with render.sampler = \"multijitter\" that includes the spp: the grid is laid \
             out for it, so continue with the partial render's --spp)"
        } else {
            ""
        };
        return Err(fail(format!(
            "the partial render is of another scene (or other settings){hint}"
        )));
    }
    if meta.crop != req.crop || meta.samples.start != req.samples.start {
        return Err(fail(format!(
            "the partial render holds samples {:?} of {:?}; asked for {:?} of {:?}",
            meta.samples, meta.crop, req.samples, req.crop
        )));
    }
    if meta.samples.end >= req.samples.end {
        return Err(fail(format!(
            "the partial render already has samples {:?}: nothing left to render up to {}",
            meta.samples, req.samples.end
        )));
    }
    req.samples = meta.samples.end..req.samples.end;
    Ok(film)
}

/// `--check-against`: the render's relMSE against the reference, an error
/// of kind `CheckFailed` when above `max`.
fn check_against(
    film: &Film,
    reference: &limn::compare::RgbImage,
    output: &Path,
    path: &Path,
    max: f64,
) -> Result<()> {
    let ours = limn::compare::RgbImage {
        width: film.x1 - film.x0,
        height: film.y1 - film.y0,
        pixels: film.develop(),
    };
    let m = limn::compare::compare(&ours, reference).map_err(|e| e.at_key("--check-against"))?;
    if !(m.relmse <= max) {
        return Err(Error {
            kind: ErrorKind::CheckFailed,
            place: Default::default(),
            message: format!(
                "{} is further from {} than allowed: relMSE {:.4e} > {:.4e} (mean bias {:+.3}%, worst block {:.3}%)",
                output.display(),
                path.display(),
                m.relmse,
                max,
                m.mean_bias * 100.0,
                m.worst_block_bias * 100.0
            ),
        });
    }
    Ok(())
}

/// Peak resident memory of this process in bytes (Linux), if known.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The `--stats` file (docs/ci.md).
#[derive(serde::Serialize)]
struct StatsJson {
    scene: String,
    output: String,
    seconds: f64,
    samples: u64,
    samples_per_second: f64,
    rays: RaysJson,
    dropped_samples: u64,
    bvh: BvhJson,
    peak_memory_bytes: Option<u64>,
    estimated_relmse: Option<f64>,
    settings: SettingsJson,
}

#[derive(serde::Serialize)]
struct RaysJson {
    camera: u64,
    bounce: u64,
    shadow: u64,
    light: u64,
    total: u64,
}

#[derive(serde::Serialize)]
struct BvhJson {
    primitives: u64,
    nodes: u64,
    bytes: u64,
}

#[derive(serde::Serialize)]
struct SettingsJson {
    width: u32,
    height: u32,
    spp: u32,
    samples: [u32; 2],
    seed: u64,
    max_depth: i64,
    rr_depth: i64,
    filter: String,
    integrator: String,
    texture_filter: String,
    sampler: String,
    light_paths: f64,
    light_paths_per_sample: u64,
    differentials: bool,
    threads: u64,
}

fn write_stats(
    path: &Path,
    job: &RenderJob,
    scene: &Scene,
    stats: &RenderStats,
    held: &Range<u32>,
    estimated_relmse: Option<f64>,
) -> Result<()> {
    use std::io::Write;
    let r = &scene.settings;
    let b = scene.bvh.stats();
    let secs = stats.seconds.max(1e-9);
    let stats_json = StatsJson {
        scene: job.scene.display().to_string(),
        output: job.output.display().to_string(),
        seconds: stats.seconds,
        samples: stats.samples,
        samples_per_second: stats.samples as f64 / secs,
        rays: RaysJson {
            camera: stats.rays.camera,
            bounce: stats.rays.bounce,
            shadow: stats.rays.shadow,
            light: stats.rays.light,
            total: stats.rays.total(),
        },
        dropped_samples: stats.dropped_samples,
        bvh: BvhJson {
            primitives: b.primitives as u64,
            nodes: b.nodes as u64,
            bytes: b.bytes as u64,
        },
        peak_memory_bytes: peak_memory_bytes(),
        estimated_relmse: estimated_relmse.filter(|e| e.is_finite()),
        settings: SettingsJson {
            width: r.width,
            height: r.height,
            spp: r.spp,
            samples: [held.start, held.end],
            seed: r.seed,
            max_depth: r.max_depth as i64,
            rr_depth: r.rr_depth as i64,
            filter: r.filter.name().to_owned(),
            integrator: r.integrator.name().to_owned(),
            texture_filter: r.texture_filter.name().to_owned(),
            sampler: r.sampler.name().to_owned(),
            light_paths: r.light_paths,
            light_paths_per_sample: scene
                .light_tracer
                .as_ref()
                .map_or(0, |lt| lt.paths_per_sample) as u64,
            differentials: scene.differentials,
            threads: job.threads.unwrap_or_else(rayon::current_num_threads) as u64,
        },
    };
    let mut json = serde_json::to_string_pretty(&stats_json)
        .map_err(|e| Error::runtime(format!("--stats: {e}")))?;
    json.push('\n');
    limn::io::output::write_atomically(path, |w| {
        w.write_all(json.as_bytes()).map_err(|e| e.to_string())
    })
    .map_err(|e| e.at_key("--stats"))
}

/// `render compare A B`: the metrics of A against the reference B, as text
/// or JSON, and optionally a heatmap PNG.
pub fn compare_images(a: &Path, b: &Path, heatmap: Option<&Path>, json: bool) -> Result<String> {
    let ia = limn::compare::read_rgb_exr(a)?;
    let ib = limn::compare::read_rgb_exr(b)?;
    let m = limn::compare::compare(&ia, &ib)?;
    let mut out = if json {
        m.to_json() + "\n"
    } else {
        m.to_text()
    };
    if let Some(h) = heatmap {
        limn::io::output::ImageFormat::from_path(h)?;
        let top = limn::compare::write_heatmap(&ia, &ib, h)?;
        if !json {
            out += &format!(
                "heatmap {}: relative error from 0 (black) to {top:.4} (pale yellow)\n",
                h.display()
            );
        }
    }
    Ok(out)
}

/// `render info`: what a scene holds once built (with `overrides` applied).
pub fn scene_info(
    path: &Path,
    overrides: &Overrides,
    geometry_cache: Option<&Path>,
) -> Result<String> {
    use std::fmt::Write;
    let mut desc = load_scene(path)?;
    overrides.apply(&mut desc)?;
    let cache = geometry_cache.and_then(|dir| GeometryCache::for_scene(dir, &desc));
    let start = std::time::Instant::now();
    let scene = build_scene_cached(&desc, cache.as_ref())?;
    let build_seconds = start.elapsed().as_secs_f64();
    let mut s = String::new();
    let r = &scene.settings;
    let _ = writeln!(
        s,
        "{}: {}x{}, {} spp, max_depth {}",
        path.display(),
        r.width,
        r.height,
        r.spp,
        r.max_depth
    );
    for (i, shape) in scene.shapes.iter().enumerate() {
        let tris: usize = scene
            .meshes
            .iter()
            .filter(|m| m.shape == i as u32)
            .map(|m| m.triangles.len())
            .sum();
        let kind = if scene.meshes.iter().any(|m| m.shape == i as u32) {
            match &desc.shapes[i].geometry {
                GeometryDesc::Mesh {
                    source,
                    subdivision: Some(sub),
                    ..
                } => {
                    let before = limn::build::shapes::source_triangles(source)?;
                    let s = if sub.levels == 1 { "" } else { "s" };
                    format!(
                        "{before} → {tris} triangles (Loop subdivision, {} level{s})",
                        sub.levels
                    )
                }
                _ => format!("{tris} triangles"),
            }
        } else if matches!(desc.shapes[i].geometry, GeometryDesc::Disk { .. }) {
            "disk".to_string()
        } else {
            "sphere".to_string()
        };
        let light = if shape.light.is_some() {
            ", emitter"
        } else {
            ""
        };
        let _ = writeln!(s, "  {}: {kind}{light}", shape.name);
    }
    let b = scene.bvh.stats();
    let _ = writeln!(
        s,
        "BVH: {} primitives, {} nodes, depth {}, {:.2} MiB, built in {:.1} ms ({:?} node test); {} lights",
        b.primitives,
        b.nodes,
        b.depth,
        b.bytes as f64 / (1024.0 * 1024.0),
        b.build_seconds * 1e3,
        scene.bvh.node_test(),
        scene.lights.lights.len()
    );
    let _ = match &scene.light_tracer {
        Some(lt) => writeln!(
            s,
            "light tracing: {} light paths per sample index, aimed at {} mirror or glass shape(s)",
            lt.paths_per_sample,
            lt.targets()
        ),
        None => writeln!(s, "light tracing: none (render.light_paths = {}; it needs the path integrator, max_depth -1 or >= 3, an area light and a mirror or smooth glass)", scene.settings.light_paths),
    };
    let _ = writeln!(
        s,
        "scene built in {:.1} ms: meshes read and subdivided, lights and the rest {:.1} ms, BVH {:.1} ms",
        build_seconds * 1e3,
        (build_seconds - b.build_seconds) * 1e3,
        b.build_seconds * 1e3,
    );
    let ph = b.build_phases;
    let why = match (limn::tuning::get().bvh_preset, b.preset) {
        (Some(_), _) => "LIMN_BVH_BUILD".to_string(),
        (None, BvhPreset::VeryFast) => {
            format!("under {VERY_FAST_SAMPLES_PER_PRIMITIVE} camera samples a primitive")
        }
        (None, _) => {
            format!("{VERY_FAST_SAMPLES_PER_PRIMITIVE} or more camera samples a primitive")
        }
    };
    let _ = writeln!(
        s,
        "BVH build: tree (obvhs) {:.1} ms (PLOC {:.1}, reinsertion {:.1}, wide {:.1}), reorder {:.1} ms, f32 node boxes {:.1} ms, leaf blocks {:.1} ms ({:.2} MiB); preset {} ({why})",
        ph.tree * 1e3,
        ph.ploc * 1e3,
        ph.reinsertion * 1e3,
        ph.wide * 1e3,
        ph.reorder * 1e3,
        ph.nodes * 1e3,
        ph.leaf_blocks * 1e3,
        b.leaf_block_bytes as f64 / (1024.0 * 1024.0),
        b.preset.name(),
    );
    if let Some(c) = &cache {
        let how = if scene.geometry_cached {
            "read from"
        } else {
            "built and stored in"
        };
        let _ = writeln!(s, "geometry: {how} {}", c.file.display());
    }
    Ok(s)
}
