//! `render merge`: combine pieces of one render (sample ranges, crops, or
//! both) into the full image, checking that they belong together and cover
//! it exactly.

use crate::error::{Error, Result};
use crate::io::film_exr::{read_film, FilmMeta};
use crate::render::film::Film;
use crate::render::Crop;
use std::path::{Path, PathBuf};

/// Read and merge `pieces`: the merged film and its metadata.
pub fn merge_pieces(pieces: &[PathBuf]) -> Result<(Film, FilmMeta)> {
    if pieces.is_empty() {
        return Err(Error::input("no pieces to merge"));
    }
    let mut films: Vec<(PathBuf, Film, FilmMeta)> = Vec::new();
    for p in pieces {
        let (f, m) = read_film(p)?;
        films.push((p.clone(), f, m));
    }
    let (first_path, _, first) = &films[0];
    let first = first.clone();
    for (p, _, m) in &films[1..] {
        let differ = |what: &str| {
            Err(Error::input(format!(
                "{} and {} are not pieces of the same render: their {what} differ",
                first_path.display(),
                p.display()
            )))
        };
        if (m.width, m.height) != (first.width, first.height) {
            return differ("image sizes");
        }
        if m.seed != first.seed {
            return differ("seeds");
        }
        if m.integrator != first.integrator {
            return differ("integrators");
        }
        if m.footprint_spp != first.footprint_spp {
            return differ(&format!(
                "texture footprints (sized for {} and {} spp: render each piece with the same \
                 --spp, or the same render.footprint_spp)",
                show_spp(first.footprint_spp),
                show_spp(m.footprint_spp)
            ));
        }
        if m.scene_hash != first.scene_hash {
            return differ("scenes or render settings (scene hash)");
        }
    }
    // Group by crop; within a crop, sample ranges must chain without gaps.
    let mut groups: Vec<(Crop, Vec<usize>)> = Vec::new();
    for (i, (_, _, m)) in films.iter().enumerate() {
        match groups.iter_mut().find(|(c, _)| *c == m.crop) {
            Some((_, v)) => v.push(i),
            None => groups.push((m.crop, vec![i])),
        }
    }
    let mut range: Option<std::ops::Range<u32>> = None;
    let (w, h) = (first.width, first.height);
    let mut merged = Film::new(w, h);
    let mut cover = vec![0u8; (w * h) as usize];
    let mut seconds = 0.0;
    for (crop, idx) in &groups {
        let mut idx = idx.clone();
        idx.sort_by_key(|&i| films[i].2.samples.start);
        let mut group = Film::window(w, h, crop.x0, crop.y0, crop.x1, crop.y1);
        let mut next = films[idx[0]].2.samples.start;
        for &i in &idx {
            let (p, f, m) = &films[i];
            if m.samples.start != next {
                return Err(Error::input(format!(
                    "samples {}..{} of crop {:?} are {} (at {})",
                    next.min(m.samples.start),
                    next.max(m.samples.start),
                    crop,
                    if m.samples.start > next {
                        "missing"
                    } else {
                        "given twice"
                    },
                    p.display()
                )));
            }
            next = m.samples.end;
            group.merge(f);
            seconds += m.seconds;
        }
        let got = films[idx[0]].2.samples.start..next;
        match &range {
            None => range = Some(got),
            Some(r) if *r != got => {
                return Err(Error::input(format!(
                    "crop {crop:?} holds samples {got:?} but others hold {r:?}: every crop needs the same samples"
                )))
            }
            _ => {}
        }
        for y in crop.y0..crop.y1 {
            for x in crop.x0..crop.x1 {
                cover[(y * w + x) as usize] += 1;
            }
        }
        merged.merge(&group);
    }
    let bbox = |pred: &dyn Fn(u8) -> bool| {
        let mut b: Option<(u32, u32, u32, u32)> = None;
        for y in 0..h {
            for x in 0..w {
                if pred(cover[(y * w + x) as usize]) {
                    b = Some(match b {
                        None => (x, y, x + 1, y + 1),
                        Some((a, c, d, e)) => (a.min(x), c.min(y), d.max(x + 1), e.max(y + 1)),
                    });
                }
            }
        }
        b
    };
    if let Some(b) = bbox(&|c| c > 1) {
        return Err(Error::input(format!(
            "crops overlap (within pixels {},{},{},{})",
            b.0, b.1, b.2, b.3
        )));
    }
    let range = range.unwrap_or(0..0);
    if let Some(b) = bbox(&|c| c == 0) {
        // A partial frame is still a valid piece: say what is missing and
        // return the covered window when it is a rectangle.
        return Err(Error::input(format!(
            "the pieces do not cover the {w}x{h} image: pixels within {},{},{},{} are missing",
            b.0, b.1, b.2, b.3
        )));
    }
    let meta = FilmMeta {
        width: w,
        height: h,
        samples: range,
        crop: Crop {
            x0: 0,
            y0: 0,
            x1: w,
            y1: h,
        },
        seed: first.seed,
        scene_hash: first.scene_hash,
        seconds,
        integrator: first.integrator.clone(),
        footprint_spp: first.footprint_spp,
    };
    Ok((merged, meta))
}

/// Merge and write: EXR (with sums, so it can be merged further) or PNG.
pub fn merge_to(pieces: &[PathBuf], out: &Path) -> Result<String> {
    let format = crate::io::output::ImageFormat::from_path(out)?;
    crate::io::output::check_output(out, "-o")?;
    crate::io::output::check_not_an_input(out, pieces, "-o")?;
    let (film, meta) = merge_pieces(pieces)?;
    match format {
        crate::io::output::ImageFormat::Exr => {
            crate::io::film_exr::write_film(out, &film, &meta, true)?
        }
        crate::io::output::ImageFormat::Png => {
            let px = film.develop();
            crate::io::output::write_image(
                out,
                &crate::io::output::Image {
                    width: film.width,
                    height: film.height,
                    pixels: &px,
                },
                &Default::default(),
                0.0,
            )?
        }
    }
    Ok(format!(
        "merged {} pieces: samples {}..{} of the {}x{} image → {}\n",
        pieces.len(),
        meta.samples.start,
        meta.samples.end,
        meta.width,
        meta.height,
        out.display()
    ))
}

/// A film's footprint spp for a message.
fn show_spp(f: Option<u32>) -> String {
    f.map_or("no".to_owned(), |f| f.to_string())
}
