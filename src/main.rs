//! `render`: the command line. Parses flags, calls the library, maps
//! errors to exit codes (0 ok, 2 bad input, 1 other failure).

// `!(x > 0.0)` is how this code says "not positive, or NaN" (as in the
// library).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod cli;
mod heap;

use clap::{Parser, Subcommand, ValueEnum};
use cli::{
    compare_images, parse_crop, parse_define, parse_samples, run_render, scene_info, Overrides,
    RenderJob,
};
use limn::scene::overrides::SetFlag;
use limn::settings::{IntegratorKind, Named, SamplerKind, SphereSampling, TextureFilter};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// limn: a small, physically based path tracer.
///
/// Renders a TOML scene (see docs/scene-format.md) to an EXR (linear
/// float RGB) or PNG (8-bit sRGB) image, chosen by the output's extension.
/// Exit codes: 0 success, 2 bad scene, mesh, image or flags, 3 a failed
/// --check-against, 130 interrupted (the image so far is written), 1 any
/// other failure.
#[derive(Parser, Debug)]
#[command(
    name = "render",
    version,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    render: RenderArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print what a scene holds once built: shapes, triangles, BVH size.
    Info {
        /// The scene file.
        scene: PathBuf,
        /// Subdivision level for every mesh tagged with `subdivision`.
        #[arg(long)]
        subdiv_levels: Option<u32>,
        /// Samples per pixel of the render to prepare (overrides
        /// render.spp). With the image's size it chooses the BVH's build
        /// preset: pass what the render will be given.
        #[arg(long)]
        spp: Option<u32>,
        /// Image width in pixels (overrides render.width).
        #[arg(long)]
        width: Option<u32>,
        /// Image height in pixels (overrides render.height).
        #[arg(long)]
        height: Option<u32>,
        /// Store the built geometry in DIR (or read it from there), as
        /// render --geometry-cache does: a farm script prepares it once.
        #[arg(long, value_name = "DIR")]
        geometry_cache: Option<PathBuf>,
    },
    /// Write a Mitsuba 3 scene (scene.xml, PLY meshes, textures) meaning
    /// exactly what SCENE means, with Mitsuba's differing defaults stated.
    ExportMitsuba {
        /// The scene file.
        scene: PathBuf,
        /// Output folder.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Merge pieces of one render (--samples ranges, --crop windows, or
    /// both) into the full image, checking they belong together and cover it.
    Merge {
        /// The pieces (EXR files written by render with --samples/--crop).
        #[arg(required = true)]
        pieces: Vec<PathBuf>,
        /// The merged image: EXR or PNG, the image a full render of the same
        /// samples writes.
        #[arg(short, long, required_unless_present = "check")]
        output: Option<PathBuf>,
        /// Keep the film's exact sums in the merged EXR, so that it can be
        /// merged with more pieces or resumed.
        #[arg(long)]
        keep_sums: bool,
        /// Merge nothing: list what the pieces lack of a render of --spp
        /// samples, one line each ("missing samples A..B crop X0,Y0,X1,Y1",
        /// or "complete"). Exit 0 whenever the pieces could be read and
        /// belong together; farm scripts re-run what it lists.
        #[arg(long, requires = "spp", conflicts_with = "output")]
        check: bool,
        /// With --check: the samples every pixel must have (0..SPP).
        #[arg(long)]
        spp: Option<u32>,
    },
    /// Compare image A with the reference B (both EXR): MSE, relMSE
    /// ((a−b)²/(b²+0.01), averaged), mean bias, worst 4×4 block bias, PSNR.
    Compare {
        a: PathBuf,
        b: PathBuf,
        /// Write a false-colour PNG of the per-pixel relative error, with a legend.
        #[arg(long)]
        heatmap: Option<PathBuf>,
        /// Print the metrics as one JSON object.
        #[arg(long)]
        json: bool,
    },
}

#[derive(clap::Args, Debug)]
struct RenderArgs {
    /// The scene file(s) (TOML). With several, -o names a folder.
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
    /// Output image: .exr (linear float32 RGB) or .png (8-bit sRGB); or a
    /// folder (several scenes, or a path ending in /), where each scene
    /// becomes NAME.exr (or NAME.png with --format png).
    #[arg(short, long, required = true)]
    output: Option<PathBuf>,
    /// Image format in an output folder.
    #[arg(long, value_enum, default_value_t = FormatArg::Exr)]
    format: FormatArg,
    /// Samples per pixel (overrides render.spp).
    #[arg(long)]
    spp: Option<u32>,
    /// Random seed (overrides render.seed); same seed and spp give the same image.
    #[arg(long)]
    seed: Option<u64>,
    /// Longest path in vertices after the camera, -1 unbounded (overrides render.max_depth).
    #[arg(long, allow_negative_numbers = true)]
    max_depth: Option<i32>,
    /// Image width in pixels (overrides render.width).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (overrides render.height).
    #[arg(long)]
    height: Option<u32>,
    /// Integrator (overrides render.integrator).
    #[arg(long, value_parser = named::<IntegratorKind>())]
    integrator: Option<IntegratorKind>,
    /// How sphere lights are sampled (overrides render.sphere_sampling).
    #[arg(long, value_parser = named::<SphereSampling>())]
    sphere_sampling: Option<SphereSampling>,
    /// How textures are filtered over each sample's footprint (overrides
    /// render.texture_filter; see docs/textures.md).
    #[arg(long, value_parser = named::<TextureFilter>())]
    texture_filter: Option<TextureFilter>,
    /// How each pixel's samples are placed (overrides render.sampler):
    /// sobol (Owen-scrambled Sobol' points, the default: less noise at the
    /// same spp), multijitter (correlated multi-jittered points, as
    /// Mitsuba's multijitter) or independent (white noise, as Mitsuba's
    /// default).
    #[arg(long, value_parser = named::<SamplerKind>())]
    sampler: Option<SamplerKind>,
    /// Override any scene key, validated like the file, e.g.
    /// --set render.spp=256 --set camera.fov=40 --set 'shapes[0].radius=2'.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<SetFlag>,
    /// Set a Mitsuba XML scene's parameter ($NAME in the file), in place
    /// of its <default>, as Mitsuba's -D does: --define spp=64 --define res=128.
    #[arg(long = "define", short = 'D', value_name = "NAME=VALUE", value_parser = parse_define)]
    defines: Vec<(String, String)>,
    /// For a Mitsuba XML scene: where it uses what limn does not model,
    /// substitute the closest model instead of refusing the scene, with a
    /// warning naming each substitution's place (an unknown BSDF becomes
    /// a diffuse one of its colour, a conductor's specular_reflectance is
    /// dropped; an unknown shape, emitter or medium is left out).
    #[arg(long)]
    lenient: bool,
    /// Keep the built geometry (subdivided meshes, the BVH's tree) in DIR
    /// and take it from there when the same geometry is rendered again by
    /// the same limn binary: the pieces of a farm render then build it
    /// once. The image is the same bit for bit; a cache file that does not
    /// match or is damaged is ignored with a warning and rewritten.
    #[arg(long, value_name = "DIR")]
    geometry_cache: Option<PathBuf>,
    /// Render only these sample indices of every pixel (END exclusive), a
    /// piece that `render merge` combines with the others.
    #[arg(long, value_name = "START..END", value_parser = parse_samples)]
    samples: Option<std::ops::Range<u32>>,
    /// Render only this window of pixels (X1, Y1 exclusive), a piece for
    /// `render merge`.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_crop)]
    crop: Option<limn::render::Crop>,
    /// Keep the film's exact sums in the EXR, so it can be merged or resumed.
    #[arg(long)]
    keep_sums: bool,
    /// Continue a partial render (an interrupted run's output, a checkpoint,
    /// or any EXR with sums) up to the requested spp.
    #[arg(long, value_name = "PARTIAL.exr")]
    resume: Option<PathBuf>,
    /// Write the output (with sums) every this many minutes while rendering.
    #[arg(long, value_name = "MINUTES")]
    checkpoint_every: Option<f64>,
    /// Write statistics (time, samples/s, rays, BVH, peak memory, the
    /// estimated relMSE with --target-error or --time-limit, settings) as
    /// JSON.
    #[arg(long, value_name = "FILE.json")]
    stats: Option<PathBuf>,
    /// Subdivision level for every mesh tagged with `subdivision`
    /// (overrides their `levels`; 0 to 8).
    #[arg(long)]
    subdiv_levels: Option<u32>,
    /// Worker threads, 1 to 1024 (default: all cores). The image does not
    /// depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Exposure in stops for PNG output, -100 to 100 (EXR is always unscaled).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// No progress bar, no log lines, no summary.
    #[arg(short, long)]
    quiet: bool,
    /// Compare the render with this reference EXR (or, with several scenes,
    /// REF/NAME.exr in this folder); exit 3 when its relMSE exceeds
    /// --max-relmse (the image is written either way).
    #[arg(long, requires = "max_relmse", value_name = "REF")]
    check_against: Option<PathBuf>,
    /// The largest relMSE --check-against accepts.
    #[arg(long, requires = "check_against", value_name = "X")]
    max_relmse: Option<f64>,
    /// Render even when the image, spp or memory exceed the safety limits.
    #[arg(long)]
    allow_huge: bool,
    /// Render passes until this many seconds are spent (at most the spp
    /// asked for); the image holds the spp it reached.
    #[arg(long, value_name = "SECONDS")]
    time_limit: Option<f64>,
    /// Stop once the estimated relMSE falls below X (at most the spp asked
    /// for). With --sampler independent the estimate is the per-pixel
    /// variance over n; with the default sobol sampler, the difference of
    /// the two halves of a power-of-two spp (an upper bound, within ~2× of
    /// the real error from 64 spp on; docs/tradeoff.md).
    #[arg(long, value_name = "X")]
    target_error: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, ValueEnum)]
enum FormatArg {
    Exr,
    Png,
}

/// A flag that takes one of a setting's names, spelled as in the scene
/// file (`render.integrator` and the others), from the one table the
/// parser reads too.
fn named<T: Named + Send + Sync>() -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(T::NAMES.iter().map(|&(n, _)| n)).try_map(
        |s: String| {
            T::NAMES
                .iter()
                .find(|&&(n, _)| n == s)
                .map(|&(_, k)| k)
                .ok_or_else(|| format!("unknown value {s:?}"))
        },
    )
}

fn main() -> ExitCode {
    heap::keep_freed_memory();
    // The measurement knobs (src/tuning.rs) are read here, once, before
    // anything renders.
    limn::tuning::set(limn::tuning::Tuning::from_env());
    let cli = Cli::parse();
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(code) => code,
        Err(_) => {
            eprintln!("error: internal failure (a bug in limn; please report it with the scene)");
            ExitCode::from(1)
        }
    }
}

static STOP: AtomicBool = AtomicBool::new(false);

fn run(cli: Cli) -> ExitCode {
    // The first SIGINT/SIGTERM finishes the pass in flight and writes what
    // is there; a second one exits at once, wherever the process is
    // (blocked on a file, say), removing the temporary file of a write in
    // flight (outputs are written atomically, so nothing is left
    // half-written).
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            limn::io::output::remove_temp_files();
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: finishing the work in flight, then writing the image (again to quit now)");
    });
    if let Some(command) = cli.command {
        return run_command(command);
    }
    let a = cli.render;
    let Some(output) = a.output.clone() else {
        eprintln!("error: -o OUTPUT is required (see --help)");
        return ExitCode::from(2);
    };
    let many = a.scenes.len() > 1 || output.is_dir() || output.to_string_lossy().ends_with('/');
    if many {
        if let Err(e) = std::fs::create_dir_all(&output) {
            eprintln!(
                "error: cannot create output folder {}: {e}",
                output.display()
            );
            return ExitCode::from(1);
        }
    }
    let overrides = Overrides {
        spp: a.spp,
        seed: a.seed,
        max_depth: a.max_depth,
        width: a.width,
        height: a.height,
        integrator: a.integrator,
        sphere_sampling: a.sphere_sampling,
        texture_filter: a.texture_filter,
        sampler: a.sampler,
        subdiv_levels: a.subdiv_levels,
    };
    let jobs = render_jobs(&a, &output, many, &overrides);
    // Two scenes writing one file would lose an image: refuse up front.
    if let Err(e) = cli::check_distinct_outputs(&jobs) {
        return fail(&e);
    }
    let mut worst: Option<limn::Error> = None;
    let mut failures = 0;
    for job in &jobs {
        match render_one(job) {
            Ok(true) => return ExitCode::from(130),
            Ok(false) => {}
            Err(e) => {
                eprintln!("error: {e}");
                failures += 1;
                // Report the most serious kind (docs/ci.md): a failure of
                // the run itself (I/O, internal) over bad input, and bad
                // input over a failed --check-against, which at least
                // rendered.
                let rank = |k: limn::ErrorKind| match k {
                    limn::ErrorKind::Runtime => 3,
                    limn::ErrorKind::Input => 2,
                    limn::ErrorKind::CheckFailed => 1,
                };
                if worst.as_ref().is_none_or(|w| rank(e.kind) > rank(w.kind)) {
                    worst = Some(e);
                }
            }
        }
    }
    match worst {
        None => ExitCode::SUCCESS,
        Some(e) => {
            if a.scenes.len() > 1 {
                eprintln!("{failures} of {} scenes failed", a.scenes.len());
            }
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// A subcommand: `info`, `export-mitsuba`, `compare` or `merge`.
fn run_command(command: Command) -> ExitCode {
    let printed = |r: limn::Result<String>| match r {
        Ok(s) => {
            print!("{s}");
            ExitCode::SUCCESS
        }
        Err(e) => fail(&e),
    };
    match command {
        Command::Info {
            scene,
            subdiv_levels,
            spp,
            width,
            height,
            geometry_cache,
        } => {
            let overrides = Overrides {
                subdiv_levels,
                spp,
                width,
                height,
                ..Default::default()
            };
            printed(scene_info(&scene, &overrides, geometry_cache.as_deref()))
        }
        Command::ExportMitsuba { scene, output } => printed(
            limn::scene::load_scene(&scene)
                .and_then(|d| limn::build::export_mitsuba::export_mitsuba(&d, &output))
                .map(|p| format!("wrote {}\n", p.display())),
        ),
        Command::Compare {
            a,
            b,
            heatmap,
            json,
        } => printed(compare_images(&a, &b, heatmap.as_deref(), json)),
        Command::Merge {
            pieces,
            output,
            keep_sums,
            check,
            spp,
        } => {
            printed(match (check, spp, output) {
                (true, Some(spp), _) => limn::merge::check_pieces(&pieces, spp),
                (_, _, Some(out)) => limn::merge::merge_to(&pieces, &out, keep_sums),
                // clap requires -o unless --check, and --spp with --check.
                _ => Err(limn::error::Error::input("-o OUTPUT is required")),
            })
        }
    }
}

/// One job per scene: its output (NAME.exr or NAME.png in a folder), its
/// reference and stats file, the flags every job shares.
fn render_jobs(a: &RenderArgs, output: &Path, many: bool, overrides: &Overrides) -> Vec<RenderJob> {
    let ext = if a.format == FormatArg::Png {
        "png"
    } else {
        "exr"
    };
    let mut jobs = Vec::new();
    for scene in &a.scenes {
        let stem = scene
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let out = if many {
            output.join(format!("{stem}.{ext}"))
        } else {
            output.to_path_buf()
        };
        let check = match (&a.check_against, a.max_relmse) {
            (Some(r), Some(m)) if r.is_dir() => Some((r.join(format!("{stem}.exr")), m)),
            (Some(r), Some(m)) => Some((r.clone(), m)),
            _ => None,
        };
        let stats = a.stats.as_ref().map(|p| {
            if a.scenes.len() > 1 {
                p.with_file_name(format!(
                    "{}-{stem}.json",
                    p.file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default()
                ))
            } else {
                p.clone()
            }
        });
        let job = RenderJob {
            scene: scene.clone(),
            output: out,
            overrides: overrides.clone(),
            sets: a.sets.clone(),
            defines: a.defines.clone(),
            lenient: a.lenient,
            threads: a.threads,
            exposure: a.exposure,
            quiet: a.quiet,
            check_against: check,
            samples: a.samples.clone(),
            crop: a.crop,
            keep_sums: a.keep_sums,
            resume: a.resume.clone(),
            checkpoint_every: a.checkpoint_every.map(|m| m * 60.0),
            stats,
            allow_huge: a.allow_huge,
            time_limit: a.time_limit,
            target_error: a.target_error,
            geometry_cache: a.geometry_cache.clone(),
        };
        jobs.push(job);
    }
    jobs
}

/// Render one job with progress and a summary; Ok(true) if interrupted.
fn render_one(job: &RenderJob) -> limn::Result<bool> {
    let terminal = std::io::stderr().is_terminal();
    let bar = if job.quiet || !terminal {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}%  {msg}  ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    let start = Instant::now();
    // Off a terminal (CI logs), a line every few seconds instead of a bar.
    let last_log = Mutex::new(Instant::now());
    let log_lines = !job.quiet && !terminal;
    let name = job.scene.display().to_string();
    let progress = |done: u64, total: u64, samples: u64| {
        let secs = start.elapsed().as_secs_f64().max(1e-3);
        let rate = samples as f64 / secs / 1e6;
        bar.set_length(total);
        bar.set_position(done);
        bar.set_message(format!("{rate:.2} Msamples/s"));
        if log_lines {
            if let Ok(mut last) = last_log.lock() {
                if last.elapsed().as_secs_f64() >= 5.0 && done < total {
                    *last = Instant::now();
                    let eta = secs * (total - done) as f64 / done.max(1) as f64;
                    eprintln!(
                        "render {name}: {:.0}%, {rate:.2} Msamples/s, ETA {eta:.0} s",
                        100.0 * done as f64 / total.max(1) as f64
                    );
                }
            }
        }
    };
    let result = run_render(job, &progress, &STOP);
    bar.finish_and_clear();
    let outcome = result?;
    let stats = &outcome.stats;
    if !job.quiet {
        let secs = stats.seconds.max(1e-9);
        eprintln!(
            "{} → {}: {} samples in {:.2} s ({:.2} Msamples/s, {:.2} Mrays/s; {:.2} s in all)",
            job.scene.display(),
            job.output.display(),
            stats.samples,
            stats.seconds,
            stats.samples as f64 / secs / 1e6,
            stats.rays.total() as f64 / secs / 1e6,
            start.elapsed().as_secs_f64()
        );
        if job.time_limit.is_some() || job.target_error.is_some() {
            let est = outcome
                .estimated_relmse
                .filter(|e| e.is_finite())
                .map(|e| format!(", estimated relMSE {e:.3e}"))
                .unwrap_or_default();
            eprintln!("{} holds {} spp{est}", job.output.display(), outcome.spp);
        }
        if stats.dropped_samples > 0 {
            eprintln!(
                "warning: {} samples had NaN or infinite radiance and were dropped",
                stats.dropped_samples
            );
        }
    }
    if outcome.interrupted {
        let resumable = limn::io::output::ImageFormat::from_path(&job.output)
            .is_ok_and(|f| f == limn::io::output::ImageFormat::Exr);
        if resumable {
            eprintln!(
                "interrupted: {} holds {} spp; continue with --resume {}",
                job.output.display(),
                outcome.spp,
                job.output.display()
            );
        } else {
            eprintln!(
                "interrupted: {} holds {} spp; a PNG keeps no sums, so it cannot be resumed \
                 (render to .exr to resume an interrupted render)",
                job.output.display(),
                outcome.spp
            );
        }
    }
    Ok(outcome.interrupted)
}

fn fail(e: &limn::Error) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(e.exit_code() as u8)
}
