//! Writing images: EXR (linear float32 RGB, with render attributes) and
//! PNG (8-bit sRGB). Written to a temporary file beside the target and
//! renamed over it, so a failed run never leaves a truncated image or
//! destroys an existing one.

use crate::error::{Error, Result};
use crate::io::image::linear_to_srgb;
use glam::Vec3;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Exr,
    Png,
}

impl ImageFormat {
    /// The format an output path asks for, by its extension.
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("exr") => Ok(ImageFormat::Exr),
            Some("png") => Ok(ImageFormat::Png),
            _ => Err(Error::input(format!(
                "output {}: unknown image format; use a .exr or .png file name",
                path.display()
            ))
            .at_key("-o")),
        }
    }
}

/// What an EXR records about the render that made it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImageMeta {
    pub spp: u32,
    pub seed: u64,
    pub seconds: f64,
    pub integrator: String,
}

/// A linear RGB image, row 0 at the top.
pub struct Image<'a> {
    pub width: u32,
    pub height: u32,
    pub pixels: &'a [Vec3],
}

pub fn write_image(path: &Path, image: &Image, meta: &ImageMeta, exposure: f32) -> Result<()> {
    let format = ImageFormat::from_path(path)?;
    write_atomically(path, |file| match format {
        ImageFormat::Exr => write_exr(file, image, meta),
        ImageFormat::Png => write_png(file, image, exposure),
    })
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// Write through `f` to a temporary file, then rename it over `path`.
pub fn write_atomically(
    path: &Path,
    f: impl FnOnce(&mut BufWriter<File>) -> std::result::Result<(), String>,
) -> Result<()> {
    let tmp = temp_path(path);
    let fail = |msg: String| Error::runtime(format!("cannot write {}: {msg}", path.display()));
    let file = File::create(&tmp).map_err(|e| fail(e.to_string()))?;
    let mut w = BufWriter::new(file);
    let result = f(&mut w)
        .and_then(|_| w.flush().map_err(|e| e.to_string()))
        .and_then(|_| w.get_ref().sync_all().map_err(|e| e.to_string()));
    drop(w);
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(e.to_string())
    })
}

fn write_exr(
    w: &mut BufWriter<File>,
    image: &Image,
    meta: &ImageMeta,
) -> std::result::Result<(), String> {
    use exr::meta::attribute::AttributeValue;
    use exr::prelude::*;
    let width = image.width as usize;
    let pixels = image.pixels;
    let layer = Layer::new(
        (image.width as usize, image.height as usize),
        LayerAttributes {
            software_name: Some(Text::from("limn")),
            ..LayerAttributes::default()
        },
        Encoding::SMALL_LOSSLESS,
        SpecificChannels::rgb(|pos: Vec2<usize>| {
            let p = pixels[pos.y() * width + pos.x()];
            (p.x, p.y, p.z)
        }),
    );
    let mut img = Image::from_layer(layer);
    let other = &mut img.attributes.other;
    other.insert(
        Text::from("limn:spp"),
        AttributeValue::I32(meta.spp.min(i32::MAX as u32) as i32),
    );
    other.insert(
        Text::from("limn:seed"),
        AttributeValue::Text(Text::from(meta.seed.to_string().as_str())),
    );
    other.insert(
        Text::from("limn:render_seconds"),
        AttributeValue::F64(meta.seconds),
    );
    other.insert(
        Text::from("limn:integrator"),
        AttributeValue::Text(Text::from(meta.integrator.as_str())),
    );
    img.write()
        .non_parallel()
        .to_buffered(w)
        .map_err(|e| e.to_string())
}

fn write_png(
    w: &mut BufWriter<File>,
    image: &Image,
    exposure: f32,
) -> std::result::Result<(), String> {
    let scale = 2f32.powf(exposure);
    let mut bytes = Vec::with_capacity(image.pixels.len() * 3);
    for p in image.pixels {
        for c in [p.x, p.y, p.z] {
            let v = linear_to_srgb((c * scale).clamp(0.0, 1.0));
            bytes.push((v * 255.0 + 0.5) as u8);
        }
    }
    let buf =
        image::RgbImage::from_raw(image.width, image.height, bytes).ok_or("bad image size")?;
    buf.write_to(w, image::ImageFormat::Png)
        .map_err(|e| e.to_string())
}
