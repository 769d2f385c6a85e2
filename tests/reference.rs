//! limn against a Mitsuba 3 reference (reference_images/, 16384 spp,
//! rendered by scripts/mitsuba_reference.py): the images agree within
//! limn's own noise, and the comparison is sharp enough to catch a 3%
//! change in emission.

mod common;
use common::*;
use limn::scene::load_scene;
use std::path::PathBuf;

const BLOCK: usize = 16;

/// χ² of block means against the reference, with each block's variance
/// estimated from the film's per-pixel moments; plus the number of terms.
fn chi2_against(
    film: &limn::render::film::Film,
    reference: &[[f32; 3]],
    ref_spp: f64,
) -> (f64, usize) {
    let (w, h) = (film.width as usize, film.height as usize);
    let mut chi2 = 0.0;
    let mut terms = 0;
    for by in 0..h / BLOCK {
        for bx in 0..w / BLOCK {
            for c in 0..3 {
                let (mut ours, mut theirs, mut var) = (0.0, 0.0, 0.0);
                for y in by * BLOCK..(by + 1) * BLOCK {
                    for x in bx * BLOCK..(bx + 1) * BLOCK {
                        let i = y * w + x;
                        let (m, se) = pixel_mean_and_se(film, i);
                        ours += m[c];
                        // Our variance of the mean, and the reference's (the
                        // same per-sample variance over its spp).
                        let n = film.pixels[i].count as f64;
                        var += se[c] * se[c] * (1.0 + n / ref_spp);
                        theirs += reference[i][c] as f64;
                    }
                }
                let k = (BLOCK * BLOCK) as f64;
                let (ours, theirs, var) = (ours / k, theirs / k, var / (k * k));
                if var > 0.0 {
                    chi2 += (ours - theirs).powi(2) / var;
                    terms += 1;
                }
            }
        }
    }
    (chi2, terms)
}

#[test]
fn cornell_box_agrees_with_mitsuba_and_would_catch_3_percent() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let (rw, rh, reference) = read_exr(&root.join("reference_images/cornell-box.exr"));
    let ref_spp = 16384.0;
    let mut desc = load_scene(&root.join("scenes/cornell-box.toml")).unwrap();
    assert_eq!(
        (desc.render.width as usize, desc.render.height as usize),
        (rw, rh)
    );
    desc.render.spp = 32;
    desc.render.seed = 11;
    let film = render(&build(&desc));
    let (chi2, k) = chi2_against(&film, &reference, ref_spp);
    // χ² with k degrees of freedom: mean k, standard deviation √(2k).
    let limit = k as f64 + 5.0 * (2.0 * k as f64).sqrt();
    eprintln!("limn vs Mitsuba: χ² = {chi2:.0} over {k} block means (limit {limit:.0})");
    assert!(
        chi2 < limit,
        "limn disagrees with Mitsuba: χ² = {chi2:.0}, limit {limit:.0}"
    );

    // The same test rejects a light 3% too bright.
    for s in &mut desc.shapes {
        if let Some(e) = &mut s.emission {
            *e *= 1.03;
        }
    }
    let film = render(&build(&desc));
    let (chi2_bright, _) = chi2_against(&film, &reference, ref_spp);
    eprintln!("with emission × 1.03: χ² = {chi2_bright:.0}");
    assert!(
        chi2_bright > limit,
        "a 3% brighter light passed: χ² = {chi2_bright:.0}, limit {limit:.0}"
    );
}
