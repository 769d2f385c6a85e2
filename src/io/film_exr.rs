//! EXR files that carry a film's sums, so that pieces (sample ranges,
//! crops), interrupted renders and checkpoints can be merged and resumed
//! exactly.
//!
//! Besides R, G, B (the developed image, float32), such a file has the
//! film's f64 sums bit for bit, each split into two u32 channels
//! (`limn.<name>.hi`, `.lo`), and attributes naming what it holds: the
//! sample range, the crop window, the full image size, the seed and a hash
//! of the scene.

use crate::error::{Error, Result};
use crate::io::output::write_atomically;
use crate::render::film::{Film, LightSums, PixelSums};
use crate::render::Crop;
use exr::meta::attribute::AttributeValue;
use exr::prelude::*;
use std::ops::Range;
use std::path::Path;

/// What a film file holds, from its attributes.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmMeta {
    pub width: u32,
    pub height: u32,
    pub samples: Range<u32>,
    pub crop: Crop,
    pub seed: u64,
    pub scene_hash: u64,
    pub seconds: f64,
    pub integrator: String,
    /// The spp texture footprints were sized for, where the render
    /// filtered textures over one (`SceneDescription::footprint_spp`).
    pub footprint_spp: Option<u32>,
}

const SUMS: [&str; 18] = [
    "weighted.r",
    "weighted.g",
    "weighted.b",
    "weight",
    "sum.r",
    "sum.g",
    "sum.b",
    "sum_sq.r",
    "sum_sq.g",
    "sum_sq.b",
    "count",
    "light.r",
    "light.g",
    "light.b",
    "light_sq.r",
    "light_sq.g",
    "light_sq.b",
    "light_batches",
];

/// The sums every film file has; the light-tracing ones after them are
/// written only by renders that light-trace (and read as zero where
/// absent).
const CAMERA_SUMS: usize = 11;

fn sums_of(p: &PixelSums, l: &LightSums) -> [u64; 18] {
    let b = |v: glam::DVec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let [w0, w1, w2] = b(p.weighted);
    let [s0, s1, s2] = b(p.sum);
    let [q0, q1, q2] = b(p.sum_sq);
    let [l0, l1, l2] = b(l.sum);
    let [m0, m1, m2] = b(l.sum_sq);
    [
        w0,
        w1,
        w2,
        p.weight.to_bits(),
        s0,
        s1,
        s2,
        q0,
        q1,
        q2,
        p.count,
        l0,
        l1,
        l2,
        m0,
        m1,
        m2,
        l.batches,
    ]
}

fn pixel_of(v: &[u64; 18]) -> (PixelSums, LightSums) {
    let f = f64::from_bits;
    let d = |i: usize| glam::DVec3::new(f(v[i]), f(v[i + 1]), f(v[i + 2]));
    (
        PixelSums {
            weighted: d(0),
            weight: f(v[3]),
            sum: d(4),
            sum_sq: d(7),
            count: v[10],
        },
        LightSums {
            sum: d(11),
            sum_sq: d(14),
            batches: v[17],
        },
    )
}

fn text(s: &str) -> AttributeValue {
    AttributeValue::Text(Text::from(s))
}

/// Write `film` (its window is the crop) as an EXR: the image, and with
/// `keep_sums` also the exact sums that `read_film` gives back.
/// `parallel`: compress the EXR's blocks on all cores (the same bytes; a
/// film with its sums takes a tenth of a second a megapixel to compress
/// on one).
pub fn write_film(
    path: &Path,
    film: &Film,
    meta: &FilmMeta,
    keep_sums: bool,
    parallel: bool,
) -> Result<()> {
    let (w, h) = ((film.x1 - film.x0) as usize, (film.y1 - film.y0) as usize);
    let image = film.develop();
    let mut channels: exr::prelude::SmallVec<[AnyChannel<FlatSamples>; 4]> =
        exr::prelude::SmallVec::new();
    for (c, name) in ["R", "G", "B"].iter().enumerate() {
        channels.push(AnyChannel::new(
            *name,
            FlatSamples::F32(image.iter().map(|p| p[c]).collect()),
        ));
    }
    if keep_sums {
        let all: Vec<[u64; 18]> = (0..film.pixels.len())
            .map(|i| sums_of(&film.pixels[i], &film.light_at(i)))
            .collect();
        let kept = if !film.light.is_empty() {
            SUMS.len()
        } else {
            CAMERA_SUMS
        };
        for (k, name) in SUMS.iter().enumerate().take(kept) {
            let hi = all.iter().map(|v| (v[k] >> 32) as u32).collect();
            let lo = all.iter().map(|v| v[k] as u32).collect();
            channels.push(AnyChannel::new(
                format!("limn.{name}.hi").as_str(),
                FlatSamples::U32(hi),
            ));
            channels.push(AnyChannel::new(
                format!("limn.{name}.lo").as_str(),
                FlatSamples::U32(lo),
            ));
        }
    }
    let mut attrs = LayerAttributes {
        software_name: Some(Text::from("limn")),
        ..LayerAttributes::default()
    };
    let o = &mut attrs.other;
    o.insert(
        Text::from("limn:spp"),
        AttributeValue::I32(meta.samples.len() as i32),
    );
    o.insert(
        Text::from("limn:samples"),
        text(&format!("{}..{}", meta.samples.start, meta.samples.end)),
    );
    let c = meta.crop;
    o.insert(
        Text::from("limn:crop"),
        text(&format!("{},{},{},{}", c.x0, c.y0, c.x1, c.y1)),
    );
    o.insert(
        Text::from("limn:frame"),
        text(&format!("{}x{}", meta.width, meta.height)),
    );
    o.insert(Text::from("limn:seed"), text(&meta.seed.to_string()));
    o.insert(
        Text::from("limn:scene_hash"),
        text(&format!("{:016x}", meta.scene_hash)),
    );
    o.insert(
        Text::from("limn:render_seconds"),
        AttributeValue::F64(meta.seconds),
    );
    o.insert(Text::from("limn:integrator"), text(&meta.integrator));
    if let Some(f) = meta.footprint_spp {
        o.insert(Text::from("limn:footprint_spp"), text(&f.to_string()));
    }
    o.insert(
        Text::from("limn:has_sums"),
        AttributeValue::I32(keep_sums as i32),
    );
    let layer = Layer::new(
        (w, h),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    let img = Image::from_layer(layer);
    write_atomically(path, |wr| {
        let write = img.write();
        let write = if parallel {
            write
        } else {
            write.non_parallel()
        };
        write.to_buffered(wr).map_err(|e| e.to_string())
    })
}

/// Refuse a film frame (or an EXR data window) that would not fit the
/// film's memory budget (`scene::limits`), or is empty.
fn check_film_size(width: u64, height: u64) -> std::result::Result<(), String> {
    use crate::scene::limits::{BYTES_PER_PIXEL, MAX_FILM_BYTES, MAX_PIXELS};
    let pixels = width * height;
    if pixels == 0 {
        return Err("the image is empty".into());
    }
    if pixels > MAX_PIXELS || pixels * BYTES_PER_PIXEL > MAX_FILM_BYTES {
        return Err(format!(
            "{pixels} pixels is more than a film may hold ({} pixels)",
            (MAX_FILM_BYTES / BYTES_PER_PIXEL).min(MAX_PIXELS)
        ));
    }
    Ok(())
}

/// Read a film written with its sums: the film (its window the crop) and
/// what it holds. Every attribute is checked against the data window and
/// the film's memory budget.
pub fn read_film(path: &Path) -> Result<(Film, FilmMeta)> {
    let fail = |m: String| Error::input(m).in_file(path);
    // The data window decides what the reader allocates: check it first.
    let header = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| fail(format!("cannot read EXR: {e}")))?;
    for h in &header.headers {
        let size = h.layer_size;
        check_film_size(size.width() as u64, size.height() as u64)
            .map_err(|e| fail(format!("its data window: {e}")))?;
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| fail(format!("cannot read EXR: {e}")))?;
    let layer = &image.layer_data;
    let attr = |k: &str| layer.attributes.other.get(&Text::from(k));
    let get_text = |k: &str| -> Result<String> {
        match attr(k) {
            Some(AttributeValue::Text(t)) => Ok(t.to_string()),
            _ => Err(fail(format!("not a limn film: attribute {k} is missing"))),
        }
    };
    let bad = |k: &str, v: &str| fail(format!("attribute {k} is malformed: {v:?}"));
    let samples = {
        let s = get_text("limn:samples")?;
        let (a, b) = s.split_once("..").ok_or_else(|| bad("limn:samples", &s))?;
        a.parse::<u32>().map_err(|_| bad("limn:samples", &s))?
            ..b.parse::<u32>().map_err(|_| bad("limn:samples", &s))?
    };
    let crop = {
        let s = get_text("limn:crop")?;
        let v: Vec<u32> = s.split(',').filter_map(|x| x.parse().ok()).collect();
        if v.len() != 4 || v[0] >= v[2] || v[1] >= v[3] {
            return Err(bad("limn:crop", &s));
        }
        Crop {
            x0: v[0],
            y0: v[1],
            x1: v[2],
            y1: v[3],
        }
    };
    let (width, height) = {
        let s = get_text("limn:frame")?;
        let (a, b) = s.split_once('x').ok_or_else(|| bad("limn:frame", &s))?;
        (
            a.parse().map_err(|_| bad("limn:frame", &s))?,
            b.parse().map_err(|_| bad("limn:frame", &s))?,
        )
    };
    let seed = get_text("limn:seed")?
        .parse()
        .map_err(|_| fail("attribute limn:seed is malformed".into()))?;
    let scene_hash = u64::from_str_radix(&get_text("limn:scene_hash")?, 16)
        .map_err(|_| fail("attribute limn:scene_hash is malformed".into()))?;
    let seconds = match attr("limn:render_seconds") {
        Some(AttributeValue::F64(s)) => *s,
        Some(AttributeValue::F32(s)) => *s as f64,
        _ => 0.0,
    };
    if !(seconds >= 0.0 && seconds.is_finite()) {
        return Err(bad("limn:render_seconds", &seconds.to_string()));
    }
    if samples.start >= samples.end {
        return Err(bad(
            "limn:samples",
            &format!("{}..{}", samples.start, samples.end),
        ));
    }
    check_film_size(width as u64, height as u64)
        .map_err(|e| fail(format!("attribute limn:frame {width}x{height}: {e}")))?;
    let integrator = get_text("limn:integrator").unwrap_or_default();
    let footprint_spp = match get_text("limn:footprint_spp") {
        Ok(s) => Some(
            s.parse::<u32>()
                .ok()
                .filter(|&f| f >= 1)
                .ok_or_else(|| bad("limn:footprint_spp", &s))?,
        ),
        Err(_) => None,
    };
    let meta = FilmMeta {
        width,
        height,
        samples,
        crop,
        seed,
        scene_hash,
        seconds,
        integrator,
        footprint_spp,
    };
    if crop.x1 > width || crop.y1 > height {
        return Err(fail(format!(
            "crop {crop:?} lies outside the {width}x{height} frame"
        )));
    }
    let size = layer.size;
    if (size.width(), size.height()) != ((crop.x1 - crop.x0) as usize, (crop.y1 - crop.y0) as usize)
    {
        return Err(fail(
            "image size does not match its limn:crop attribute".into(),
        ));
    }
    let n = size.area();
    let mut all = vec![[0u64; 18]; n];
    let mut light_channels = 0;
    for (k, name) in SUMS.iter().enumerate() {
        let find = |suffix: &str| {
            layer
                .channel_data
                .list
                .iter()
                .find(|c| c.name.to_string() == format!("limn.{name}.{suffix}"))
        };
        let (Some(hi), Some(lo)) = (find("hi"), find("lo")) else {
            if k >= CAMERA_SUMS {
                continue;
            }
            return Err(fail(format!(
                "this EXR has no film sums (channel limn.{name}); render with --keep-sums to merge or resume it"
            )));
        };
        let (FlatSamples::U32(hi), FlatSamples::U32(lo)) = (&hi.sample_data, &lo.sample_data)
        else {
            return Err(fail(format!("channel limn.{name} is not u32")));
        };
        if hi.len() != n || lo.len() != n {
            return Err(fail(format!(
                "channel limn.{name} does not hold one value a pixel"
            )));
        }
        for i in 0..n {
            all[i][k] = (hi[i] as u64) << 32 | lo[i] as u64;
        }
        if k >= CAMERA_SUMS {
            light_channels += 1;
        }
    }
    let light =
        match light_channels {
            0 => false,
            c if c == SUMS.len() - CAMERA_SUMS => true,
            _ => return Err(fail(
                "this EXR has some of the light-tracing sums (channels limn.light*) but not all"
                    .into(),
            )),
        };
    let mut film = Film::window(width, height, crop.x0, crop.y0, crop.x1, crop.y1);
    let sums: Vec<(PixelSums, LightSums)> = all.iter().map(pixel_of).collect();
    film.pixels = sums.iter().map(|s| s.0).collect();
    if light {
        film.light = sums.iter().map(|s| s.1).collect();
    }
    Ok((film, meta))
}
