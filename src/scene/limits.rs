//! Limits on what a render may ask for: an image whose film would not fit
//! in memory, or so many samples that the render would run for weeks, is
//! refused up front with a message that names the keys and the override,
//! rather than failing hours in (or never finishing).

use crate::error::{Error, Result};
use crate::scene::description::{IntegratorKind, MaterialDesc, SceneDescription};

/// Bytes a render holds per pixel: the film's sums (88 bytes), the tile
/// films kept until they are merged in a fixed order (as many again), and
/// the developed image and its encoding (about 28).
pub const BYTES_PER_PIXEL: u64 = 2 * 88 + 28;

/// Bytes a render that light-traces holds per pixel on top: the film's
/// light sums (56 bytes) and the batch being summed (24). The splats of
/// light paths in flight are bounded by a fixed number of paths
/// (`render::light_pass`), whatever the image size.
pub const LIGHT_BYTES_PER_PIXEL: u64 = 56 + 24;

/// The largest film a render may need without `--allow-huge`: 16 GiB.
pub const MAX_FILM_BYTES: u64 = 16 << 30;

/// The most samples (width × height × spp) a render may take without
/// `--allow-huge`: 2^40 ≈ 1.1e12, more than a week at a few million
/// samples per second.
pub const MAX_SAMPLES: u64 = 1 << 40;

/// The film indexes pixels with 32-bit integers: no render, huge or not,
/// may have more pixels than this.
pub const MAX_PIXELS: u64 = u32::MAX as u64;

/// Refuse a render whose film would exhaust memory or whose sample count
/// would take weeks, unless the user allowed it (`--allow-huge`). Call it
/// after command-line overrides are applied to `desc`.
pub fn check_render_budget(desc: &SceneDescription) -> Result<()> {
    check_render_budget_with(desc, false)
}

/// [`check_render_budget`] with the override: with `allow_huge`, only the
/// hard limit remains (more pixels than the film can index).
pub fn check_render_budget_with(desc: &SceneDescription, allow_huge: bool) -> Result<()> {
    let r = &desc.render;
    let pixels = r.width as u64 * r.height as u64;
    let file = &desc.file;
    if pixels > MAX_PIXELS {
        return Err(Error::input(format!(
            "{} × {} = {pixels} pixels is more than this renderer can hold ({MAX_PIXELS}), \
             even with --allow-huge; lower render.width and render.height (or --width, --height)",
            r.width, r.height
        ))
        .in_file(file)
        .at_key("render.width"));
    }
    if allow_huge {
        return Ok(());
    }
    let bytes = pixels * bytes_per_pixel(desc);
    if bytes > MAX_FILM_BYTES {
        return Err(Error::input(format!(
            "{} × {} pixels would need about {} of memory for the film, more than the {} limit; \
             lower render.width and render.height (or --width, --height), or pass --allow-huge \
             to render it anyway",
            r.width,
            r.height,
            gib(bytes),
            gib(MAX_FILM_BYTES)
        ))
        .in_file(file)
        .at_key("render.width"));
    }
    // A light path costs about what a camera sample does.
    let per_sample = 1.0
        + if may_light_trace(desc) {
            r.light_paths
        } else {
            0.0
        };
    let samples = (pixels.saturating_mul(r.spp as u64) as f64 * per_sample) as u64;
    if samples > MAX_SAMPLES {
        return Err(Error::input(format!(
            "{} × {} pixels × {} spp{} = {samples:.3e} samples would run for weeks \
             (the limit is {MAX_SAMPLES:.3e}); lower render.spp (or --spp) or the image size, \
             or pass --allow-huge to render it anyway",
            r.width,
            r.height,
            r.spp,
            if per_sample > 1.0 {
                format!(" × (1 + {} light paths)", r.light_paths)
            } else {
                String::new()
            }
        ))
        .in_file(file)
        .at_key("render.spp"));
    }
    Ok(())
}

/// Whether the render may trace light paths (`LightTracer::new` decides
/// for certain once the scene is built; this errs towards yes).
fn may_light_trace(desc: &SceneDescription) -> bool {
    let r = &desc.render;
    let delta = |m: &MaterialDesc| match m {
        MaterialDesc::Dielectric { .. } => true,
        MaterialDesc::Conductor {
            alpha_u, alpha_v, ..
        } => *alpha_u == 0.0 && *alpha_v == 0.0,
        MaterialDesc::Diffuse { .. } | MaterialDesc::Plastic { .. } => false,
    };
    r.light_paths > 0.0
        && r.integrator == IntegratorKind::Path
        && !(0..3).contains(&r.max_depth)
        && desc.materials.iter().any(delta)
        && desc.shapes.iter().any(|s| s.emission.is_some())
}

/// The film's bytes per pixel for this render.
pub fn bytes_per_pixel(desc: &SceneDescription) -> u64 {
    BYTES_PER_PIXEL
        + if may_light_trace(desc) {
            LIGHT_BYTES_PER_PIXEL
        } else {
            0
        }
}

/// The most memory a scene's geometry may take without `--allow-huge`
/// (meshes as loaded and subdivided, and the BVH over them): 16 GiB, as
/// for the film.
pub const MAX_GEOMETRY_BYTES: u64 = 16 << 30;

/// Peak bytes a triangle takes from loading to the built BVH (measured:
/// about 450 for subdivided meshes of 2 and 8 million triangles).
pub const BYTES_PER_TRIANGLE: u64 = 512;

/// The most texels one image texture may have without `--allow-huge`:
/// 2^25 (8192 × 4096), about 1.5 GiB once decoded to f32 and mip-mapped.
pub const MAX_TEXELS: u64 = 1 << 25;

/// With `--allow-huge`, what a texture's texel count may still not
/// exceed: more than the texture's 32-bit texel indices reach.
pub const MAX_TEXELS_ALLOWED_HUGE: u64 = u32::MAX as u64;

/// The most triangles a scene may hold (after subdivision).
pub fn max_triangles(allow_huge: bool) -> u64 {
    if allow_huge {
        u64::MAX
    } else {
        MAX_GEOMETRY_BYTES / BYTES_PER_TRIANGLE
    }
}

/// The most texels one image texture may have.
pub fn max_texels(allow_huge: bool) -> u64 {
    if allow_huge {
        MAX_TEXELS_ALLOWED_HUGE
    } else {
        MAX_TEXELS
    }
}

/// Refuse `triangles` more than `room` (what is left of
/// [`max_triangles`]), saying what they would take.
pub fn check_triangles(triangles: u64, room: u64) -> std::result::Result<(), String> {
    if triangles <= room {
        return Ok(());
    }
    Err(format!(
        "{triangles} triangles would need about {} of memory, more than the {} the scene's \
         geometry may take (pass --allow-huge to render it anyway)",
        gib(triangles.saturating_mul(BYTES_PER_TRIANGLE)),
        gib(MAX_GEOMETRY_BYTES)
    ))
}

fn gib(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desc(width: u32, height: u32, spp: u32) -> SceneDescription {
        let text = format!(
            "[render]\nwidth = {width}\nheight = {height}\nspp = {spp}\n\
             [camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n"
        );
        crate::scene::parse_scene_str(&text, std::path::Path::new("big.toml")).unwrap()
    }

    /// `desc` with a glass sphere and a sphere light: a scene that light-traces.
    fn caustic_desc(width: u32, height: u32, spp: u32) -> SceneDescription {
        let text = format!(
            "[render]\nwidth = {width}\nheight = {height}\nspp = {spp}\n\
             [camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
             [materials.glass]\ntype = \"dielectric\"\n\
             [materials.white]\ntype = \"diffuse\"\n\
             [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"glass\"\n\
             [[shapes]]\ntype = \"sphere\"\ncenter = [0, 2, 0]\nradius = 0.1\n\
             material = \"white\"\nemission = 10\n"
        );
        crate::scene::parse_scene_str(&text, std::path::Path::new("big.toml")).unwrap()
    }

    #[test]
    fn ordinary_renders_pass() {
        check_render_budget(&desc(1920, 1080, 4096)).unwrap();
        check_render_budget(&desc(8192, 8192, 1024)).unwrap();
    }

    #[test]
    fn huge_films_and_endless_renders_are_refused_unless_allowed() {
        let e = check_render_budget(&desc(60_000, 60_000, 1)).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert_eq!(e.place.key.as_deref(), Some("render.width"));
        let text = e.to_string();
        assert!(
            text.contains("big.toml") && text.contains("--allow-huge"),
            "{text}"
        );
        let e = check_render_budget(&desc(4096, 4096, 1 << 20)).unwrap_err();
        assert_eq!(e.place.key.as_deref(), Some("render.spp"));
        assert!(e.to_string().contains("--allow-huge"));
        check_render_budget_with(&desc(60_000, 60_000, 1), true).unwrap();
        check_render_budget_with(&desc(4096, 4096, 1 << 20), true).unwrap();
        // Light tracing's sums count: a film that fits without them does
        // not fit with them, where the scene can light-trace.
        check_render_budget(&desc(8500, 8500, 1)).unwrap();
        let e = check_render_budget(&caustic_desc(8500, 8500, 1)).unwrap_err();
        assert_eq!(e.place.key.as_deref(), Some("render.width"));
        let mut d = caustic_desc(8500, 8500, 1);
        d.render.light_paths = 0.0;
        check_render_budget(&d).unwrap();
        d.render.light_paths = 1.0;
        d.render.integrator = IntegratorKind::Albedo;
        check_render_budget(&d).unwrap();
        // Light paths count as samples.
        let mut d = caustic_desc(4096, 4096, 1 << 15);
        check_render_budget(&d).unwrap();
        d.render.light_paths = 2.0;
        let e = check_render_budget(&d).unwrap_err();
        assert!(e.to_string().contains("light paths"), "{e}");
        // More pixels than the film can index: refused even when allowed.
        let e = check_render_budget_with(&desc(u32::MAX, 2, 1), true).unwrap_err();
        assert!(!e.to_string().contains("pass --allow-huge"));
    }
}
