//! The library side of the `render` command: flags applied to a scene,
//! the render run, the image written. `main.rs` only parses and exits.

use crate::error::{Error, Result};
use crate::io::output::{write_image, Image, ImageFormat, ImageMeta};
use crate::render::RenderStats;
use crate::scene::description::{GeometryDesc, IntegratorKind, SceneDescription, SphereSampling};
use crate::scene::{build_scene, load_scene};
use std::path::{Path, PathBuf};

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
    /// Level for every mesh tagged with `subdivision`.
    pub subdiv_levels: Option<u32>,
}

impl Overrides {
    pub fn apply(&self, desc: &mut SceneDescription) -> Result<()> {
        let r = &mut desc.render;
        if let Some(v) = self.spp {
            if v == 0 {
                return Err(Error::input("must be at least 1, got 0").at_key("--spp"));
            }
            r.spp = v;
        }
        if let Some(v) = self.seed {
            r.seed = v;
        }
        if let Some(v) = self.max_depth {
            if v == 0 || v < -1 {
                return Err(
                    Error::input(format!("must be -1 (unbounded) or at least 1, got {v}"))
                        .at_key("--max-depth"),
                );
            }
            r.max_depth = v;
        }
        for (v, key, field) in [
            (self.width, "--width", &mut r.width),
            (self.height, "--height", &mut r.height),
        ] {
            if let Some(v) = v {
                if v == 0 {
                    return Err(Error::input("must be at least 1, got 0").at_key(key));
                }
                *field = v;
            }
        }
        if let Some(v) = self.integrator {
            r.integrator = v;
        }
        if let Some(v) = self.sphere_sampling {
            r.sphere_sampling = v;
        }
        if let Some(v) = self.subdiv_levels {
            let max = crate::subdivision::MAX_LEVELS;
            if v > max {
                return Err(
                    Error::input(format!("must be a level from 0 to {max}, got {v}"))
                        .at_key("--subdiv-levels"),
                );
            }
            for s in &mut desc.shapes {
                if let GeometryDesc::Mesh {
                    subdivision: Some(sub),
                    ..
                } = &mut s.geometry
                {
                    sub.levels = v;
                }
            }
        }
        Ok(())
    }
}

pub struct RenderJob {
    pub scene: PathBuf,
    pub output: PathBuf,
    pub overrides: Overrides,
    pub threads: Option<usize>,
    pub exposure: f32,
    pub quiet: bool,
}

/// Load, build, render and write; returns the stats for the summary line.
pub fn run_render(job: &RenderJob, progress: crate::render::Progress) -> Result<RenderStats> {
    // Fail on a bad output name before spending time rendering.
    ImageFormat::from_path(&job.output)?;
    let mut desc = load_scene(&job.scene)?;
    job.overrides.apply(&mut desc)?;
    let scene = build_scene(&desc)?;
    let spp = scene.settings.spp;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = job.threads {
        if n == 0 {
            return Err(Error::input("must be at least 1, got 0").at_key("--threads"));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| Error::runtime(format!("cannot start threads: {e}")))?;
    let (film, stats) = pool.install(|| crate::render::render(&scene, 0..spp, progress));
    let pixels = film.develop();
    let meta = ImageMeta {
        spp,
        seed: scene.settings.seed,
        seconds: stats.seconds,
        integrator: format!("{:?}", scene.settings.integrator).to_lowercase(),
    };
    write_image(
        &job.output,
        &Image {
            width: film.width,
            height: film.height,
            pixels: &pixels,
        },
        &meta,
        job.exposure,
    )?;
    Ok(stats)
}

/// `render info`: what a scene holds once built (with `overrides` applied).
pub fn scene_info(path: &Path, overrides: &Overrides) -> Result<String> {
    use std::fmt::Write;
    let mut desc = load_scene(path)?;
    overrides.apply(&mut desc)?;
    let scene = build_scene(&desc)?;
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
                    let before = crate::scene::geometry::source_triangles(source)?;
                    let s = if sub.levels == 1 { "" } else { "s" };
                    format!(
                        "{before} → {tris} triangles (Loop subdivision, {} level{s})",
                        sub.levels
                    )
                }
                _ => format!("{tris} triangles"),
            }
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
        "BVH: {} primitives, {} nodes, depth {}, {:.2} MiB; {} lights",
        b.primitives,
        b.nodes,
        b.depth,
        b.bytes as f64 / (1024.0 * 1024.0),
        scene.lights.lights.len()
    );
    Ok(s)
}
