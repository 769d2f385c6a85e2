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
use std::sync::Mutex;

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

/// The `attempt`-th temporary name for a write to `path`, in its folder
/// (so that the rename stays within one file system).
fn temp_path(path: &Path, attempt: u32) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = format!(".{name}.tmp-{}-{attempt}", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// A new temporary file for a write to `target`, created exclusively: a
/// name another writer holds (another render, or this one's other thread)
/// is skipped, never truncated.
fn create_temp(target: &Path) -> std::io::Result<(PathBuf, File)> {
    let mut attempt = 0;
    loop {
        let tmp = temp_path(target, attempt);
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 1000 => {
                attempt += 1
            }
            Err(e) => return Err(e),
        }
    }
}

/// Temporary files being written, for [`remove_temp_files`].
static TEMP_FILES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temp_files() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMP_FILES.lock().unwrap_or_else(|e| e.into_inner())
}

/// Remove the temporary files of writes in flight: for a process about to
/// exit in the middle of one (a second SIGINT).
pub fn remove_temp_files() {
    for tmp in temp_files().drain(..) {
        let _ = std::fs::remove_file(tmp);
    }
}

/// The file a write to `path` replaces: `path` itself, or the file a
/// symlink at `path` points to (through any chain of links), so that the
/// link stays a link.
pub fn output_target(path: &Path) -> PathBuf {
    let mut target = path.to_path_buf();
    // A bounded chain: a loop of links is left to fail at the write.
    for _ in 0..40 {
        match std::fs::read_link(&target) {
            Ok(next) => {
                target = match target.parent() {
                    Some(dir) if next.is_relative() => dir.join(next),
                    _ => next,
                }
            }
            Err(_) => break,
        }
    }
    target
}

/// Check, before any work, that `path` can be written: its folder exists
/// and takes a new file, and it is not a device, FIFO or folder (the
/// rename that replaces it would put a file in its place). `key` names
/// the flag in the error.
pub fn check_output(path: &Path, key: &str) -> Result<()> {
    let target = output_target(path);
    let fail =
        |msg: String| Error::input(format!("{}: {msg}", path.display())).at_key(key.to_owned());
    if let Ok(meta) = std::fs::metadata(&target) {
        if !meta.is_file() {
            return Err(fail(
                "is not a regular file; write the image to a file and copy it".into(),
            ));
        }
    }
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(fail(format!("the folder {} does not exist", dir.display())));
    }
    let (tmp, _) = create_temp(&target)
        .map_err(|e| fail(format!("cannot create a file in {}: {e}", dir.display())))?;
    let _ = std::fs::remove_file(&tmp);
    Ok(())
}

/// Refuse to write `path` where that would replace one of `inputs`
/// (through symlinks, and hard links too), naming it. `key` names the flag.
pub fn check_not_an_input(path: &Path, inputs: &[PathBuf], key: &str) -> Result<()> {
    let target = output_target(path);
    match inputs.iter().find(|i| same_file(&target, i)) {
        Some(input) => Err(Error::input(format!(
            "{} is {}, which this command reads; choose another output name",
            path.display(),
            input.display()
        ))
        .at_key(key.to_owned())),
        None => Ok(()),
    }
}

/// Whether `a` and `b` name the same existing file (through links, and
/// hard links too).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
        false
    }
    #[cfg(not(unix))]
    {
        matches!(
            (std::fs::canonicalize(a), std::fs::canonicalize(b)),
            (Ok(x), Ok(y)) if x == y
        )
    }
}

/// Write through `f` to a temporary file, then rename it over `path` (or
/// over the file a symlink at `path` points to, beside which the temporary
/// file is made).
pub fn write_atomically(
    path: &Path,
    f: impl FnOnce(&mut BufWriter<File>) -> std::result::Result<(), String>,
) -> Result<()> {
    let target = output_target(path);
    let fail = |msg: String| Error::runtime(format!("cannot write {}: {msg}", path.display()));
    let forget = |tmp: &Path| {
        let _ = std::fs::remove_file(tmp);
        temp_files().retain(|t| t != tmp);
    };
    // Registered while the lock is held, so that a second SIGINT between
    // the file's creation and its registration cannot leave it behind.
    let (tmp, file) = {
        let mut held = temp_files();
        match create_temp(&target) {
            Ok((tmp, file)) => {
                held.push(tmp.clone());
                (tmp, file)
            }
            Err(e) => return Err(fail(e.to_string())),
        }
    };
    let mut w = BufWriter::new(file);
    let result = f(&mut w)
        .and_then(|_| w.flush().map_err(|e| e.to_string()))
        .and_then(|_| w.get_ref().sync_all().map_err(|e| e.to_string()));
    drop(w);
    if let Err(e) = result {
        forget(&tmp);
        return Err(fail(e));
    }
    let renamed = std::fs::rename(&tmp, &target);
    forget(&tmp);
    renamed.map_err(|e| fail(e.to_string()))?;
    // The rename is durable once the folder is: a crash just after it must
    // not bring the old file back.
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if let Ok(d) = File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn a_temporary_name_another_writer_holds_is_skipped_not_truncated() {
        let dir = std::env::temp_dir().join(format!("limn-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("out.txt");
        // Another writer's file at this process's first temporary name.
        let held = temp_path(&target, 0);
        std::fs::write(&held, b"another writer").unwrap();
        write_atomically(&target, |w| w.write_all(b"ours").map_err(|e| e.to_string())).unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"ours");
        assert_eq!(std::fs::read(&held).unwrap(), b"another writer");
        // Ours is gone: only the held one and the output remain.
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names.len(), 2, "{names:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
