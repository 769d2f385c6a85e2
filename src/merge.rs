//! `render merge`: combine pieces of one render (sample ranges, crops, or
//! both) into the full image, checking that they belong together and cover
//! it exactly.

use crate::error::{Error, Result};
use crate::io::film_exr::{read_film, FilmMeta};
use crate::render::film::Film;
use crate::render::Crop;
use std::path::{Path, PathBuf};

type Piece = (PathBuf, Film, FilmMeta);

/// Read `pieces` and check that they are pieces of one render.
fn read_pieces(pieces: &[PathBuf]) -> Result<Vec<Piece>> {
    if pieces.is_empty() {
        return Err(Error::input("no pieces to merge"));
    }
    let mut films: Vec<Piece> = Vec::new();
    for p in pieces {
        let (f, m) = read_film(p)?;
        films.push((p.clone(), f, m));
    }
    let (first_path, _, first) = &films[0];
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
            return differ(
                "scenes or render settings (scene hash; with render.sampler = \"multijitter\", \
                 the spp too)",
            );
        }
    }
    Ok(films)
}

/// The pieces' indices grouped by crop, in the order crops first appear.
fn by_crop(films: &[Piece]) -> Vec<(Crop, Vec<usize>)> {
    let mut groups: Vec<(Crop, Vec<usize>)> = Vec::new();
    for (i, (_, _, m)) in films.iter().enumerate() {
        match groups.iter_mut().find(|(c, _)| *c == m.crop) {
            Some((_, v)) => v.push(i),
            None => groups.push((m.crop, vec![i])),
        }
    }
    for (_, idx) in &mut groups {
        idx.sort_by_key(|&i| films[i].2.samples.start);
    }
    groups
}

/// How many crops cover each pixel of the frame.
fn coverage(groups: &[(Crop, Vec<usize>)], w: u32, h: u32) -> Vec<u8> {
    let mut cover = vec![0u8; (w * h) as usize];
    for (crop, _) in groups {
        for y in crop.y0..crop.y1.min(h) {
            for x in crop.x0..crop.x1.min(w) {
                let c = &mut cover[(y * w + x) as usize];
                *c = c.saturating_add(1);
            }
        }
    }
    cover
}

/// The bounding box of the pixels whose coverage `pred` accepts.
fn bbox(cover: &[u8], w: u32, h: u32, pred: &dyn Fn(u8) -> bool) -> Option<Crop> {
    let mut b: Option<Crop> = None;
    for y in 0..h {
        for x in 0..w {
            if pred(cover[(y * w + x) as usize]) {
                b = Some(match b {
                    None => Crop {
                        x0: x,
                        y0: y,
                        x1: x + 1,
                        y1: y + 1,
                    },
                    Some(c) => Crop {
                        x0: c.x0.min(x),
                        y0: c.y0.min(y),
                        x1: c.x1.max(x + 1),
                        y1: c.y1.max(y + 1),
                    },
                });
            }
        }
    }
    b
}

/// The uncovered pixels as disjoint rectangles: from each uncovered pixel
/// not yet taken, in raster order, as far right as the row stays
/// uncovered, then as far down as whole rows of that span do.
fn uncovered_rectangles(cover: &[u8], w: u32, h: u32) -> Vec<Crop> {
    let mut taken = vec![false; cover.len()];
    let free = |x: u32, y: u32, taken: &[bool]| {
        let i = (y * w + x) as usize;
        cover[i] == 0 && !taken[i]
    };
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if !free(x, y, &taken) {
                continue;
            }
            let mut x1 = x + 1;
            while x1 < w && free(x1, y, &taken) {
                x1 += 1;
            }
            let mut y1 = y + 1;
            while y1 < h && (x..x1).all(|xx| free(xx, y1, &taken)) {
                y1 += 1;
            }
            for yy in y..y1 {
                for xx in x..x1 {
                    taken[(yy * w + xx) as usize] = true;
                }
            }
            out.push(Crop {
                x0: x,
                y0: y,
                x1,
                y1,
            });
        }
    }
    out
}

fn show_crop(c: &Crop) -> String {
    format!("{},{},{},{}", c.x0, c.y0, c.x1, c.y1)
}

/// `render merge --check`: what `pieces` lack of a render of samples
/// 0..`spp` over the whole frame, one line per missing part, or
/// "complete". Pieces that do not belong together, overlap, or hold
/// samples past `spp` are errors, as for a merge.
pub fn check_pieces(pieces: &[PathBuf], spp: u32) -> Result<String> {
    let films = read_pieces(pieces)?;
    let (w, h) = (films[0].2.width, films[0].2.height);
    let groups = by_crop(&films);
    let mut missing = Vec::new();
    for (crop, idx) in &groups {
        let mut next = 0u32;
        for &i in idx {
            let (p, _, m) = &films[i];
            if m.samples.start < next {
                return Err(Error::input(format!(
                    "samples {}..{} of crop {} are given twice (at {})",
                    m.samples.start,
                    next.min(m.samples.end),
                    show_crop(crop),
                    p.display()
                )));
            }
            if m.samples.end > spp {
                return Err(Error::input(format!(
                    "{} holds samples {}..{}, past --spp {spp}",
                    p.display(),
                    m.samples.start,
                    m.samples.end
                )));
            }
            if m.samples.start > next {
                missing.push((next..m.samples.start, *crop));
            }
            next = m.samples.end;
        }
        if next < spp {
            missing.push((next..spp, *crop));
        }
    }
    let cover = coverage(&groups, w, h);
    if let Some(b) = bbox(&cover, w, h, &|c| c > 1) {
        return Err(Error::input(format!(
            "crops overlap (within pixels {})",
            show_crop(&b)
        )));
    }
    for r in uncovered_rectangles(&cover, w, h) {
        missing.push((0..spp, r));
    }
    if missing.is_empty() {
        return Ok("complete\n".to_owned());
    }
    Ok(missing
        .iter()
        .map(|(s, c)| {
            format!(
                "missing samples {}..{} crop {}\n",
                s.start,
                s.end,
                show_crop(c)
            )
        })
        .collect())
}

/// Read and merge `pieces`: the merged film and its metadata.
pub fn merge_pieces(pieces: &[PathBuf]) -> Result<(Film, FilmMeta)> {
    let films = read_pieces(pieces)?;
    let first = films[0].2.clone();
    // Group by crop; within a crop, sample ranges must chain without gaps.
    let groups = by_crop(&films);
    let mut range: Option<std::ops::Range<u32>> = None;
    let (w, h) = (first.width, first.height);
    let mut merged = Film::new(w, h);
    let mut seconds = 0.0;
    for (crop, idx) in &groups {
        let mut group = Film::window(w, h, crop.x0, crop.y0, crop.x1, crop.y1);
        let mut next = films[idx[0]].2.samples.start;
        for &i in idx {
            let (p, f, m) = &films[i];
            if m.samples.start != next {
                return Err(Error::input(format!(
                    "samples {}..{} of crop {} are {} (at {})",
                    next.min(m.samples.start),
                    next.max(m.samples.start),
                    show_crop(crop),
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
                    "crop {} holds samples {got:?} but others hold {r:?}: every crop needs the same samples",
                    show_crop(crop)
                )))
            }
            _ => {}
        }
        merged.merge(&group);
    }
    let cover = coverage(&groups, w, h);
    if let Some(b) = bbox(&cover, w, h, &|c| c > 1) {
        return Err(Error::input(format!(
            "crops overlap (within pixels {})",
            show_crop(&b)
        )));
    }
    let range = range.unwrap_or(0..0);
    if let Some(b) = bbox(&cover, w, h, &|c| c == 0) {
        return Err(Error::input(format!(
            "the pieces do not cover the {w}x{h} image: pixels within {} are missing",
            show_crop(&b)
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

/// Merge and write: EXR (with the sums when `keep_sums`, so it can be
/// merged further or resumed) or PNG.
pub fn merge_to(pieces: &[PathBuf], out: &Path, keep_sums: bool) -> Result<String> {
    let format = crate::io::output::ImageFormat::from_path(out)?;
    crate::io::output::check_output(out, "-o")?;
    crate::io::output::check_not_an_input(out, pieces, "-o")?;
    let (film, meta) = merge_pieces(pieces)?;
    match format {
        crate::io::output::ImageFormat::Exr => {
            crate::io::film_exr::write_film(out, &film, &meta, keep_sums, true)?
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
