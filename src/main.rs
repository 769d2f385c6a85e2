//! `render`: the command line. Parses flags, calls the library, maps
//! errors to exit codes (0 ok, 2 bad input, 1 other failure).

use clap::{Parser, Subcommand, ValueEnum};
use limn::cli::{run_render, scene_info, Overrides, RenderJob};
use limn::scene::description::{IntegratorKind, SphereSampling};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// limn: a small, physically based path tracer.
///
/// Renders a TOML scene (see docs/scene-format.md) to an EXR (linear
/// float RGB) or PNG (8-bit sRGB) image, chosen by the output's extension.
/// Exit codes: 0 success, 2 bad scene, mesh, image or flags, 1 other failure.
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
    },
}

#[derive(clap::Args, Debug)]
struct RenderArgs {
    /// The scene file (TOML).
    #[arg(required = true)]
    scene: Option<PathBuf>,
    /// Output image: .exr (linear float32 RGB) or .png (8-bit sRGB).
    #[arg(short, long, required = true)]
    output: Option<PathBuf>,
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
    #[arg(long, value_enum)]
    integrator: Option<IntegratorArg>,
    /// How sphere lights are sampled (overrides render.sphere_sampling).
    #[arg(long, value_enum)]
    sphere_sampling: Option<SphereSamplingArg>,
    /// Subdivision level for every mesh tagged with `subdivision`
    /// (overrides their `levels`; 0 to 8).
    #[arg(long)]
    subdiv_levels: Option<u32>,
    /// Worker threads (default: all cores). The image does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Exposure in stops for PNG output (EXR is always unscaled).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    quiet: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum IntegratorArg {
    Path,
    Normals,
    Albedo,
    Depth,
    Uv,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum SphereSamplingArg {
    SolidAngle,
    Area,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(code) => code,
        Err(_) => {
            eprintln!("error: internal failure (a bug in limn; please report it with the scene)");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> ExitCode {
    if let Some(Command::Info {
        scene,
        subdiv_levels,
    }) = cli.command
    {
        let overrides = Overrides {
            subdiv_levels,
            ..Default::default()
        };
        return match scene_info(&scene, &overrides) {
            Ok(s) => {
                print!("{s}");
                ExitCode::SUCCESS
            }
            Err(e) => fail(&e),
        };
    }
    let a = cli.render;
    let (Some(scene), Some(output)) = (a.scene, a.output) else {
        eprintln!("error: a scene and -o OUTPUT are required (see --help)");
        return ExitCode::from(2);
    };
    let overrides = Overrides {
        spp: a.spp,
        seed: a.seed,
        max_depth: a.max_depth,
        width: a.width,
        height: a.height,
        integrator: a.integrator.map(|i| match i {
            IntegratorArg::Path => IntegratorKind::Path,
            IntegratorArg::Normals => IntegratorKind::Normals,
            IntegratorArg::Albedo => IntegratorKind::Albedo,
            IntegratorArg::Depth => IntegratorKind::Depth,
            IntegratorArg::Uv => IntegratorKind::Uv,
        }),
        sphere_sampling: a.sphere_sampling.map(|s| match s {
            SphereSamplingArg::SolidAngle => SphereSampling::SolidAngle,
            SphereSamplingArg::Area => SphereSampling::Area,
        }),
        subdiv_levels: a.subdiv_levels,
    };
    let job = RenderJob {
        scene,
        output,
        overrides,
        threads: a.threads,
        exposure: a.exposure,
        quiet: a.quiet,
    };
    let bar = if job.quiet || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} tiles  {msg}  ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    let start = Instant::now();
    let progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let result = run_render(&job, &progress);
    bar.finish_and_clear();
    match result {
        Ok(stats) => {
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
                if stats.dropped_samples > 0 {
                    eprintln!(
                        "warning: {} samples had NaN or infinite radiance and were dropped",
                        stats.dropped_samples
                    );
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => fail(&e),
    }
}

fn fail(e: &limn::Error) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(e.exit_code() as u8)
}
