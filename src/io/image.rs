//! Image files → linear-RGB [`ImageTexture`].

use crate::error::{Error, Place, Result};
use crate::material::ImageTexture;
use glam::Vec3;
use std::path::Path;

/// The sRGB transfer function, inverted.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Load a texture: 8- and 16-bit PNG and JPEG are sRGB-encoded and are
/// decoded to linear; EXR is linear. Grey is spread to RGB, alpha ignored.
/// At most [`MAX_TEXELS`](crate::scene::limits::MAX_TEXELS).
pub fn load_image_texture(path: &Path, place: &Place) -> Result<ImageTexture> {
    load_image_texture_within(path, place, crate::scene::limits::MAX_TEXELS)
}

/// [`load_image_texture`] of an image of at most `max_texels`, checked on
/// the size its header claims, before anything is decoded.
pub fn load_image_texture_within(
    path: &Path,
    place: &Place,
    max_texels: u64,
) -> Result<ImageTexture> {
    load_image_texture_as(path, place, max_texels, false)
}

/// [`load_image_texture_within`]; with `raw`, an 8- or 16-bit image's
/// values are taken as they are (0–255 or 0–65535 to 0–1), not sRGB-decoded
/// (Mitsuba's `raw`: for data that is not colour, or already linear).
/// EXR and Radiance HDR are linear either way.
pub fn load_image_texture_as(
    path: &Path,
    place: &Place,
    max_texels: u64,
    raw: bool,
) -> Result<ImageTexture> {
    // The message names the image; the place is the scene's `file` key.
    let fail = |msg: String| Error::input(msg).in_file(path).with_place(place);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    if let Err(e) = crate::files::regular_file_len(path) {
        return Err(fail(format!("cannot read image {}: {e}", path.display())));
    }
    if ext == "exr" {
        return load_exr(path, max_texels)
            .map_err(|e| fail(format!("cannot read EXR image {}: {e}", path.display())));
    }
    let reader = || {
        image::ImageReader::open(path)
            .map_err(|e| fail(format!("cannot open image {}: {e}", path.display())))?
            .with_guessed_format()
            .map_err(|e| fail(format!("cannot read image {}: {e}", path.display())))
    };
    // Decoding allocates what the header claims, several times over (the
    // 8-bit image, its f32 copy, the texels): check the claim first.
    let (w, h) = reader()?
        .into_dimensions()
        .map_err(|e| fail(format!("cannot read image {}: {e}", path.display())))?;
    check_texels(w as usize, h as usize, max_texels)
        .map_err(|e| fail(format!("cannot read image {}: {e}", path.display())))?;
    let img = reader()?
        .decode()
        .map_err(|e| fail(format!("cannot decode image {}: {e}", path.display())))?;
    let rgb = img.to_rgb32f();
    let (width, height) = rgb.dimensions();
    if width == 0 || height == 0 {
        return Err(fail(format!("image {} is empty", path.display())));
    }
    // Radiance HDR holds linear values; 8- and 16-bit formats sRGB ones.
    let decode: fn(f32) -> f32 = if ext == "hdr" || raw {
        |c| c
    } else {
        srgb_to_linear
    };
    let texels: Vec<Vec3> = rgb
        .pixels()
        .map(|p| Vec3::new(decode(p[0]), decode(p[1]), decode(p[2])))
        .collect();
    if texels.iter().any(|t| !t.is_finite()) {
        return Err(fail(format!(
            "image {} has NaN or infinite pixels",
            path.display()
        )));
    }
    Ok(ImageTexture::new(width, height, texels))
}

fn load_exr(path: &Path, max_texels: u64) -> std::result::Result<ImageTexture, String> {
    let (width, height, texels) = read_exr_rgb_within(path, max_texels)?;
    if texels.iter().any(|t| !t.is_finite()) {
        return Err("image has NaN or infinite texels".into());
    }
    Ok(ImageTexture::new(width, height, texels))
}

/// Refuse an image of more than `max` texels.
fn check_texels(w: usize, h: usize, max: u64) -> std::result::Result<(), String> {
    if w.checked_mul(h).is_none_or(|n| n as u64 > max) {
        return Err(format!(
            "{w} × {h} pixels is larger than limn reads ({max} pixels)"
        ));
    }
    Ok(())
}

/// The first RGB(A) layer of an EXR file: (width, height, pixels from the
/// top row down). Alpha is ignored; a missing channel reads as 0. At most
/// [`MAX_TEXELS`](crate::scene::limits::MAX_TEXELS) pixels.
pub fn read_exr_rgb(path: &Path) -> std::result::Result<(u32, u32, Vec<Vec3>), String> {
    read_exr_rgb_within(path, crate::scene::limits::MAX_TEXELS)
}

fn read_exr_rgb_within(
    path: &Path,
    max_texels: u64,
) -> std::result::Result<(u32, u32, Vec<Vec3>), String> {
    use exr::prelude::*;
    // The header's size decides the allocation below: check it first, so
    // that a (tiny, corrupt) file claiming 1e10 pixels is an error rather
    // than an allocation failure that aborts the process.
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| e.to_string())?;
    for header in &meta.headers {
        let (w, h) = (header.layer_size.width(), header.layer_size.height());
        check_texels(w, h, max_texels)?;
    }
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| {
            let (w, h) = (resolution.width(), resolution.height());
            (w, h, vec![Vec3::ZERO; w * h])
        },
        |(w, _, texels): &mut (usize, usize, Vec<Vec3>),
         pos,
         (r, g, b, _a): (f32, f32, f32, f32)| {
            texels[pos.y() * *w + pos.x()] = Vec3::new(r, g, b);
        },
    )
    .map_err(|e| e.to_string())?;
    let (w, h, texels) = image.layer_data.channel_data.pixels;
    if w == 0 || h == 0 {
        return Err("empty image".into());
    }
    Ok((w as u32, h as u32, texels))
}
