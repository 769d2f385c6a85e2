//! Refuse renders that would exhaust memory or run for years, unless the
//! user insists (`--allow-huge`).

use crate::error::{Error, Result};
use crate::render::film::PixelSums;
use crate::scene::SceneDescription;

/// Film memory allowed without `--allow-huge`.
pub const MAX_FILM_BYTES: u64 = 8 << 30;
/// Samples allowed without `--allow-huge`: about 12 days at 1 Msample/s.
pub const MAX_SAMPLES: u64 = 1_000_000_000_000;

pub fn check_render_budget(desc: &SceneDescription) -> Result<()> {
    let r = &desc.render;
    let pixels = r.width as u64 * r.height as u64;
    let film = pixels * std::mem::size_of::<PixelSums>() as u64;
    if film > MAX_FILM_BYTES {
        return Err(Error::input(format!(
            "{}x{} needs {:.1} GiB of film, more than the {} GiB limit; pass --allow-huge to render it anyway",
            r.width,
            r.height,
            film as f64 / (1u64 << 30) as f64,
            MAX_FILM_BYTES >> 30
        ))
        .in_file(&desc.file)
        .at_key("render.width"));
    }
    let samples = pixels.saturating_mul(r.spp as u64);
    if samples > MAX_SAMPLES {
        return Err(Error::input(format!(
            "{}x{} at {} spp is {samples} samples, more than the limit of {MAX_SAMPLES} (days of rendering); pass --allow-huge to render it anyway",
            r.width, r.height, r.spp
        ))
        .in_file(&desc.file)
        .at_key("render.spp"));
    }
    Ok(())
}
