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
pub fn load_image_texture(path: &Path, place: &Place) -> Result<ImageTexture> {
    // The message names the image; the place is the scene's `file` key.
    let fail = |msg: String| Error::input(msg).in_file(path).with_place(place);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    if let Err(e) = crate::io::files::regular_file_len(path) {
        return Err(fail(format!("cannot read image {}: {e}", path.display())));
    }
    if ext == "exr" {
        return load_exr(path)
            .map_err(|e| fail(format!("cannot read EXR image {}: {e}", path.display())));
    }
    let img = image::ImageReader::open(path)
        .map_err(|e| fail(format!("cannot open image {}: {e}", path.display())))?
        .with_guessed_format()
        .map_err(|e| fail(format!("cannot read image {}: {e}", path.display())))?
        .decode()
        .map_err(|e| fail(format!("cannot decode image {}: {e}", path.display())))?;
    let rgb = img.to_rgb32f();
    let (width, height) = rgb.dimensions();
    if width == 0 || height == 0 {
        return Err(fail(format!("image {} is empty", path.display())));
    }
    let texels = rgb
        .pixels()
        .map(|p| {
            Vec3::new(
                srgb_to_linear(p[0]),
                srgb_to_linear(p[1]),
                srgb_to_linear(p[2]),
            )
        })
        .collect();
    Ok(ImageTexture {
        width,
        height,
        texels,
    })
}

fn load_exr(path: &Path) -> std::result::Result<ImageTexture, String> {
    let (width, height, texels) = read_exr_rgb(path)?;
    if texels.iter().any(|t| !t.is_finite()) {
        return Err("image has NaN or infinite texels".into());
    }
    Ok(ImageTexture {
        width,
        height,
        texels,
    })
}

/// The largest EXR limn reads, in pixels (2^25, e.g. 8192 × 4096; about
/// 400 MB once decoded), like the image crate's default limit for PNG and
/// JPEG.
pub const MAX_EXR_PIXELS: usize = 1 << 25;

/// The first RGB(A) layer of an EXR file: (width, height, pixels from the
/// top row down). Alpha is ignored; a missing channel reads as 0.
pub fn read_exr_rgb(path: &Path) -> std::result::Result<(u32, u32, Vec<Vec3>), String> {
    use exr::prelude::*;
    // The header's size decides the allocation below: check it first, so
    // that a (tiny, corrupt) file claiming 1e10 pixels is an error rather
    // than an allocation failure that aborts the process.
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| e.to_string())?;
    for header in &meta.headers {
        let (w, h) = (header.layer_size.width(), header.layer_size.height());
        if w.checked_mul(h).is_none_or(|n| n > MAX_EXR_PIXELS) {
            return Err(format!(
                "{w} × {h} pixels is larger than limn reads ({MAX_EXR_PIXELS} pixels)"
            ));
        }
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
