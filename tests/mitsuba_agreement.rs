//! limn against Mitsuba 3 on every scene in `scenes/` and every convention
//! scene in `tests/scenes/`: the images agree within the noise, and the
//! comparison is sharp enough to see a 2% error in the whole image's mean,
//! a 5% error in any block of a 4×4 grid, a 3% change in emission, a
//! mirrored or upside-down camera, a swapped `fov_axis` and a swapped pixel
//! filter.
//!
//! The references are `reference_images/NAME.exr` (NAME = the scene file's
//! stem) with their spp in `reference_images/manifest.toml`, made by
//! `scripts/mitsuba_reference.sh SCENE SPP` (docs/mitsuba.md). A scene
//! without a reference FAILS here: that failure is the signal to render one.
//!
//! # The statistics
//!
//! limn renders at n spp; the film keeps, per pixel q, the sample count n_q
//! and the sums of L and L² (unfiltered), hence each channel's per-sample
//! variance σ_q². A filtered pixel p is Σ_s w(s,p) L_s / Σ_s w(s,p) over the
//! samples of its neighbours q; taking each sample's weight at its mean over
//! pixel q, w̄_pq (exact for the box filter, where w̄_pq = δ_pq), the sum of
//! the image over a region S is Σ_q a_q Σ_{s∈q} L_s with
//! a_q = Σ_{p∈S} w̄_pq / W_p, W_p = Σ_q n_q w̄_pq, so its variance is
//! Σ_q a_q² n_q σ_q². The reference's own noise is taken as the larger of
//! two figures: ours times n/M (the same per-sample variance at its M spp),
//! and, where the reference comes with one (`variance` in the manifest, from
//! the spread of its passes), the sum of its pixels' variances over the
//! region. The second matters where limn's noise per sample is well below
//! Mitsuba's (its spatial light selection, its light tracing): there the
//! first figure understates the reference's noise, and the χ² would grow
//! with n on a reference that is right. With the box filter a pixel's
//! samples count for it alone, so the sum is the region's variance; with
//! other filters neighbouring pixels share samples and the sum is a lower
//! bound, which the first figure covers as before.
//!
//! For the whole image and the grid's blocks (not the χ²), the per-sample
//! variance is floored at the reference's where its variance is known
//! (`Estimate::tail_floored`): where rare paths carry much of a region's
//! light, a render that misses them is both too dark and too sure of
//! itself, and only a variance from other samples does not fall with the
//! error it judges.
//!
//! Three checks, all of which must pass:
//! - χ² over the per-channel means of small blocks (4×4 px for the
//!   convention scenes, 8×8 for `scenes/`) must stay below k + 5√(2k), k the
//!   number of terms (its mean plus five standard deviations). This is what
//!   sees a local disagreement: a flip, a shifted texture, a wrong edge.
//! - Whole image: |Δ| / reference ≤ margin = 4σ/reference, on the sum of
//!   the three channels (σ bounded by the sum of the channels' σ, as the
//!   film keeps no cross terms), and the margin itself must be ≤ 1%: then an
//!   image 2% off fails (|Δ| ≥ 2% − 1% ≥ margin), which is also asserted
//!   directly by scaling limn's image by 0.98 and 1.02.
//! - Every block of the 4×4 grid (`render compare`'s "worst 4×4 block"):
//!   |Δ_b| / D_b ≤ 4σ_b / D_b, with D_b = max(reference block, 10% of the
//!   mean block) so that black blocks are judged in absolute terms, and that
//!   margin must be ≤ 2.5%: a block 5% off fails, asserted directly by
//!   scaling each block of limn's image in turn (blocks darker than the
//!   floor are counted and skipped for that; the χ² still sees them).
//!
//! limn renders with its default sampler, Owen-scrambled Sobol', whose
//! samples of a pixel are stratified rather than independent: σ_q² is the
//! same per-sample variance, but the pixel mean's real variance is below
//! σ_q²/n_q (measured 1.2–6.4× below on these scenes at 64 spp, against
//! Mitsuba's references). So these checks are conservative for limn's side
//! here: false alarms rarer, the margins, computed the same way, no wider.
//! That is measured, not guaranteed: a scrambled (0,m,2)-net can have up to
//! 2σ²/n (Owen's bound) on adversarial integrands, and padded draws have
//! no general bound at all.
//!
//! 4σ on 16 blocks is a familywise false alarm of about 0.1% a scene. The
//! renders are deterministic (fixed seeds), so a pass stays a pass until
//! the renderer changes.

mod common;
use common::*;
use glam::DVec3;
use limn::render::film::{Film, Filter};
use limn::scene::description::{
    FilterKind, FovAxis, GeometryDesc, MaterialDesc, SceneDescription, TextureDesc, WrapMode,
};
use limn::scene::load_scene;
use std::path::{Path, PathBuf};

const Z: f64 = 4.0;
const GLOBAL_MAX_MARGIN: f64 = 0.01;
const BLOCK_MAX_MARGIN: f64 = 0.025;
const GRID: usize = 4;
const DARK_BLOCK_FLOOR: f64 = 0.1;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// limn's spp and seed for a scene in the tests (chosen so that the margins
/// above hold and the whole file stays well under a minute on 2 cores).
///
/// For investigating a scene: `LIMN_AGREEMENT_ONLY=NAME[,NAME…]` checks only
/// those scenes, `LIMN_AGREEMENT_SPP=N` renders them at N spp and
/// `LIMN_AGREEMENT_SEED=S` with seed S (to see the statistics' spread
/// over seeds).
fn test_seed() -> u64 {
    std::env::var("LIMN_AGREEMENT_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_003)
}

fn test_spp(name: &str) -> u32 {
    if let Some(n) = std::env::var("LIMN_AGREEMENT_SPP")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        return n;
    }
    match name {
        "cornell-box" => 32,
        "materials" => 256,
        "checker" => 16,
        "mesh-knot" => 64,
        // Rare bright paths (the sharp GGX highlight, alpha 0.08, seen in
        // the diffuse surfaces) make its blocks' means skewed: over seeds
        // 1-12 at 64 spp they spread 1.6-2.6x their own sigma, and seed 7
        // puts a block 0.62% low, 4.0 of its own sigma. The block and
        // whole-image checks take their sigma floored at the reference's
        // (`tail_floored`), and then all 12 seeds pass at 64 spp as at 128
        // (chi2 218-347, limit 554); 128 is what keeps the largest block
        // margin (2.0%) under BLOCK_MAX_MARGIN.
        "subdivision" => 128,
        "gltf-pillars" => 256,
        "filter-box" | "filter-gaussian" => 512,
        "one-sided-emission" => 256,
        "two-sided-diffuse" => 128,
        "mi-cbox" => 128,
        "tut-cbox" => 1024,
        "tut-simple" => 256,
        "mi-sphere-light" => 256,
        "plastic" => 256,
        "envmap" => 1024,
        "mi-matpreview" => 256,
        // Texture filtering must converge to the point-sampled image.
        "grazing-checker" | "grazing-texture" | "grazing-photo" => 256,
        "hide-emitters" => 128,
        // 512: at 256 its darkest block's margin (2.9%) is too wide.
        "disk" => 512,
        _ => 64,
    }
}

/// A render's per-pixel estimate and what the statistics need of its film.
#[derive(Clone)]
struct Estimate {
    w: usize,
    h: usize,
    spp: f64,
    /// The developed (filtered) image.
    mean: Vec<DVec3>,
    /// Per-sample variance of each channel, per pixel the samples fell in.
    sample_var: Vec<DVec3>,
    count: Vec<f64>,
    /// The variance of each pixel's light-traced mean (from its batches;
    /// zero where nothing is light-traced). Taken as independent from
    /// pixel to pixel: exact for the box filter, where a light path adds
    /// to one pixel, low for wider ones.
    light_var: Vec<DVec3>,
    /// w̄ in 1D at offsets −m..=m.
    wbar: Vec<f64>,
}

/// How much a region's light-traced variance exceeds the sum of its pixels'
/// variances, for a region much larger than the filter. A light path adds
/// to the pixels its filter reaches (weights w_i summing to 1), wholly
/// correlated: inside a region it counts with (Σw_i)² = 1, where pixel by
/// pixel it counts Σw_i². Per axis the mean of Σw_i² over where in its
/// pixel a splat lands is E (1 for the box, 2/3 for the tent), so the
/// factor is 1/E².
fn light_correlation(filter: Filter) -> DVec3 {
    let m = filter.margin() as i64;
    let n = 1024;
    let e: f64 = (0..n)
        .map(|k| {
            let f = (k as f64 + 0.5) / n as f64;
            let w: Vec<f64> = (-m..=m)
                .map(|i| filter.eval_1d((f - 0.5 - i as f64) as f32) as f64)
                .collect();
            let total: f64 = w.iter().sum();
            w.iter().map(|x| (x / total) * (x / total)).sum::<f64>()
        })
        .sum::<f64>()
        / n as f64;
    DVec3::splat(1.0 / (e * e))
}

impl Estimate {
    fn from_film(film: &Film, filter: FilterKind, spp: u32) -> Self {
        let filter = Filter::from(filter);
        let m = filter.margin() as i64;
        // w̄(d): the filter's mean over a pixel d pixels away, at 256 points.
        let wbar = (-m..=m)
            .map(|d| {
                (0..256)
                    .map(|i| filter.eval_1d(d as f32 + (i as f32 + 0.5) / 256.0 - 0.5) as f64)
                    .sum::<f64>()
                    / 256.0
            })
            .collect();
        let light_corr = light_correlation(filter);
        let mut sample_var = Vec::with_capacity(film.pixels.len());
        let mut count = Vec::with_capacity(film.pixels.len());
        for s in &film.pixels {
            let n = s.count as f64;
            let mean = s.sum / n.max(1.0);
            let var =
                (s.sum_sq / n.max(1.0) - mean * mean).max(DVec3::ZERO) * (n / (n - 1.0).max(1.0));
            sample_var.push(var);
            count.push(n);
        }
        Estimate {
            w: film.width as usize,
            h: film.height as usize,
            spp: spp as f64,
            mean: film.develop().iter().map(|v| v.as_dvec3()).collect(),
            sample_var,
            count,
            light_var: (0..film.pixels.len())
                .map(|i| film.light_at(i).mean_variance() * light_corr)
                .collect(),
            wbar,
        }
    }

    fn m(&self) -> i64 {
        (self.wbar.len() as i64 - 1) / 2
    }

    fn wbar2(&self, dx: i64, dy: i64) -> f64 {
        let m = self.m();
        self.wbar[(dx + m) as usize] * self.wbar[(dy + m) as usize]
    }

    /// The image's sum over the rectangle [x0, x1) × [y0, y1), per channel,
    /// and the variance of that sum per channel.
    fn region(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> (DVec3, DVec3) {
        let m = self.m();
        let (w, h) = (self.w as i64, self.h as i64);
        let sum = (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .map(|(x, y)| self.mean[y * self.w + x])
            .fold(DVec3::ZERO, |a, b| a + b);
        // a_q over the region grown by the filter's margin.
        let (gx0, gy0) = ((x0 as i64 - m).max(0), (y0 as i64 - m).max(0));
        let (gx1, gy1) = ((x1 as i64 + m).min(w), (y1 as i64 + m).min(h));
        let gw = (gx1 - gx0) as usize;
        let mut a = vec![0.0f64; gw * (gy1 - gy0) as usize];
        for py in y0 as i64..y1 as i64 {
            for px in x0 as i64..x1 as i64 {
                let qs = || {
                    ((py - m).max(0)..(py + m + 1).min(h)).flat_map(move |qy| {
                        ((px - m).max(0)..(px + m + 1).min(w)).map(move |qx| (qx, qy))
                    })
                };
                let wp: f64 = qs()
                    .map(|(qx, qy)| {
                        self.count[(qy * w + qx) as usize] * self.wbar2(qx - px, qy - py)
                    })
                    .sum();
                if wp <= 0.0 {
                    continue;
                }
                for (qx, qy) in qs() {
                    a[((qy - gy0) as usize) * gw + (qx - gx0) as usize] +=
                        self.wbar2(qx - px, qy - py) / wp;
                }
            }
        }
        let mut var = (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| y * self.w + x))
            .map(|i| self.light_var[i])
            .fold(DVec3::ZERO, |a, b| a + b);
        for qy in gy0..gy1 {
            for qx in gx0..gx1 {
                let aq = a[((qy - gy0) as usize) * gw + (qx - gx0) as usize];
                let q = (qy * w + qx) as usize;
                var += self.sample_var[q] * (aq * aq * self.count[q]);
            }
        }
        (sum, var)
    }

    fn scaled(&self, f: impl Fn(usize, usize) -> f64) -> Self {
        let mut e = self.clone();
        for y in 0..self.h {
            for x in 0..self.w {
                let s = f(x, y);
                e.mean[y * self.w + x] *= s;
                e.sample_var[y * self.w + x] *= s * s;
                e.light_var[y * self.w + x] *= s * s;
            }
        }
        e
    }

    /// The per-sample variance floored where the reference has local
    /// contrast: an event of probability p ≤ 3/n (a sliver of an edge in a
    /// pixel) goes unseen in n samples with probability ≥ 5%, and then the
    /// film's variance is 0 while the true one is about p·C²/n ≤ 3C²/n², C
    /// the contrast. Flooring the per-sample variance at 3C²/n, with C the
    /// reference's range over the pixels the filter reaches plus one,
    /// keeps such a pixel's χ² term at most about 3.
    fn floored(&self, r: &Reference) -> Self {
        let mut e = self.clone();
        let reach = self.m() + 1;
        let (w, h) = (self.w as i64, self.h as i64);
        for y in 0..h {
            for x in 0..w {
                let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
                for qy in (y - reach).max(0)..(y + reach + 1).min(h) {
                    for qx in (x - reach).max(0)..(x + reach + 1).min(w) {
                        let v = r.pixels[(qy * w + qx) as usize];
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                }
                let i = (y * w + x) as usize;
                let n = self.count[i].max(1.0);
                let c = hi - lo;
                e.sample_var[i] = e.sample_var[i].max(c * c * (3.0 / n));
            }
        }
        e
    }

    /// The per-sample variance floored at the reference's, where the
    /// manifest gives the reference's variance: for the checks on means
    /// of large regions (the whole image, the grid's blocks). Where rare
    /// paths carry much of a region's light (a sharp highlight seen in a
    /// diffuse surface), a render that misses them comes out both dark and
    /// with a variance estimate that lacks them: its error and its σ fall
    /// together, so a σ from the same samples overstates how far off it is
    /// (on the subdivision scene at 64 spp, over 12 seeds, the blocks'
    /// means spread 1.6–2.6× their own σ). The reference's variance, from
    /// 256 times as many samples in independent passes, has seen those
    /// paths; as a floor it cannot fall with the error it judges. It is
    /// conservative where limn's noise per sample is below Mitsuba's; the
    /// margins' own limits (GLOBAL_MAX_MARGIN, BLOCK_MAX_MARGIN) keep the
    /// checks sharp.
    fn tail_floored(&self, r: &Reference) -> Self {
        let mut e = self.clone();
        if let Some(v) = &r.variance {
            for (s, rv) in e.sample_var.iter_mut().zip(v) {
                *s = s.max(*rv * r.spp);
            }
        }
        e
    }

    fn mirrored(&self) -> Self {
        let mut e = self.clone();
        for y in 0..self.h {
            for x in 0..self.w {
                let (i, j) = (y * self.w + x, y * self.w + self.w - 1 - x);
                e.mean[i] = self.mean[j];
                e.sample_var[i] = self.sample_var[j];
                e.count[i] = self.count[j];
                e.light_var[i] = self.light_var[j];
            }
        }
        e
    }
}

#[derive(Clone)]
struct Reference {
    w: usize,
    h: usize,
    spp: f64,
    pixels: Vec<DVec3>,
    /// Each pixel's variance, where the manifest names an image of it.
    variance: Option<Vec<DVec3>>,
}

impl Reference {
    fn region(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> DVec3 {
        sum_region(&self.pixels, self.w, x0, y0, x1, y1)
    }

    /// The variance of the reference's sum over a region, given ours
    /// (`var`, at `spp`): the larger of ours scaled to the reference's spp
    /// and the sum of its own pixels' variances.
    fn noise(&self, var: DVec3, spp: f64, x0: usize, y0: usize, x1: usize, y1: usize) -> DVec3 {
        let scaled = var * (spp / self.spp);
        match &self.variance {
            Some(v) => scaled.max(sum_region(v, self.w, x0, y0, x1, y1)),
            None => scaled,
        }
    }
}

fn sum_region(px: &[DVec3], w: usize, x0: usize, y0: usize, x1: usize, y1: usize) -> DVec3 {
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .map(|(x, y)| px[y * w + x])
        .fold(DVec3::ZERO, |a, b| a + b)
}

/// Load the reference of scene `name` with its spp from the manifest;
/// Err says what is missing and how to make it.
fn reference(name: &str, scene: &Path) -> Result<Reference, String> {
    let make = format!(
        "make it with: scripts/mitsuba_reference.sh {} SPP (docs/mitsuba.md)",
        scene.strip_prefix(root()).unwrap_or(scene).display()
    );
    let text = std::fs::read_to_string(root().join("reference_images/manifest.toml"))
        .map_err(|e| format!("no reference_images/manifest.toml ({e}); {make}"))?;
    let manifest: toml::Table = text.parse().map_err(|e| format!("bad manifest: {e}"))?;
    let entry = manifest
        .get(name)
        .and_then(|v| v.as_table())
        .ok_or_else(|| format!("{name}: no entry in reference_images/manifest.toml; {make}"))?;
    let spp = entry
        .get("spp")
        .and_then(|v| v.as_integer())
        .ok_or_else(|| format!("{name}: manifest entry without spp"))?;
    let image = entry
        .get("image")
        .and_then(|v| v.as_str())
        .ok_or_else(|| format!("{name}: manifest entry without image"))?;
    let path = root().join("reference_images").join(image);
    if !path.exists() {
        return Err(format!("{name}: {} is missing; {make}", path.display()));
    }
    let (w, h, px) = read_exr(&path);
    let to_f64 = |px: Vec<[f32; 3]>| -> Vec<DVec3> {
        px.iter()
            .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            .collect()
    };
    let variance = match entry.get("variance").and_then(|v| v.as_str()) {
        None => None,
        Some(file) => {
            let path = root().join("reference_images").join(file);
            if !path.exists() {
                return Err(format!("{name}: {} is missing; {make}", path.display()));
            }
            let (vw, vh, v) = read_exr(&path);
            assert_eq!(
                (vw, vh),
                (w, h),
                "{name}: the variance image's size differs"
            );
            Some(to_f64(v))
        }
    };
    Ok(Reference {
        w,
        h,
        spp: spp as f64,
        pixels: to_f64(px),
        variance,
    })
}

/// The outcome of one comparison.
#[derive(Debug)]
struct Agreement {
    chi2: f64,
    terms: usize,
    chi2_limit: f64,
    /// Relative difference of the whole image (sum of channels) and its margin.
    global_bias: f64,
    global_margin: f64,
    /// Per grid block: (relative difference, margin, dark).
    blocks: Vec<(f64, f64, bool)>,
    /// The χ² terms that weigh most: (term, x0, y0, channel, ours, reference, σ).
    worst_terms: Vec<(f64, usize, usize, usize, f64, f64, f64)>,
}

impl Agreement {
    fn chi2_ok(&self) -> bool {
        self.chi2 < self.chi2_limit
    }
    fn global_ok(&self) -> bool {
        self.global_bias.abs() <= self.global_margin
    }
    fn blocks_ok(&self) -> bool {
        self.blocks.iter().all(|(b, m, _)| b.abs() <= *m)
    }
    fn passes(&self) -> bool {
        self.chi2_ok() && self.global_ok() && self.blocks_ok()
    }
    fn worst_block(&self) -> (f64, f64) {
        self.blocks
            .iter()
            .map(|&(b, m, _)| (b, m))
            .fold(
                (0.0, 0.0),
                |acc, (b, m)| if b.abs() > acc.0.abs() { (b, m) } else { acc },
            )
    }
    fn largest_block_margin(&self) -> f64 {
        self.blocks.iter().map(|b| b.1).fold(0.0, f64::max)
    }
    fn summary(&self) -> String {
        let (wb, wm) = self.worst_block();
        format!(
            "χ² {:.0}/{} (limit {:.0}); mean {:+.3}% (margin {:.3}%); worst block {:+.3}% (margin {:.3}%, largest block margin {:.3}%)",
            self.chi2,
            self.terms,
            self.chi2_limit,
            self.global_bias * 100.0,
            self.global_margin * 100.0,
            wb * 100.0,
            wm * 100.0,
            self.largest_block_margin() * 100.0
        )
    }
}

fn sum3(v: DVec3) -> f64 {
    v.x + v.y + v.z
}

/// σ of the channel sum, bounded by the sum of the channels' σ.
fn sd3(var: DVec3) -> f64 {
    var.x.sqrt() + var.y.sqrt() + var.z.sqrt()
}

fn agreement(ours: &Estimate, r: &Reference, chi_block: usize) -> Agreement {
    agreement_with(ours, r, chi_block, true)
}

/// `agreement`, with the means' variance floored at the reference's
/// (`tails`) or, to show what the floor is for, from limn's samples alone.
fn agreement_with(ours: &Estimate, r: &Reference, chi_block: usize, tails: bool) -> Agreement {
    assert_eq!(
        (ours.w, ours.h),
        (r.w, r.h),
        "image size differs from the reference"
    );
    let spp = ours.spp;
    let ours = &ours.floored(r);
    let (w, h) = (ours.w, ours.h);
    // χ² over small blocks, per channel.
    let (mut chi2, mut terms) = (0.0, 0);
    let mut worst_terms = Vec::new();
    for by in 0..h.div_ceil(chi_block) {
        for bx in 0..w.div_ceil(chi_block) {
            let (x0, y0) = (bx * chi_block, by * chi_block);
            let (x1, y1) = ((x0 + chi_block).min(w), (y0 + chi_block).min(h));
            let (s, var) = ours.region(x0, y0, x1, y1);
            let t = r.region(x0, y0, x1, y1);
            let var_ref = r.noise(var, spp, x0, y0, x1, y1);
            for c in 0..3 {
                // A floor for float rounding where neither image has noise.
                let v = var[c] + var_ref[c] + (1e-5 * t[c].abs()).powi(2) + 1e-12;
                if var[c] == 0.0 && (s[c] - t[c]).abs() <= 1e-5 * t[c].abs() + 1e-9 {
                    continue; // both exact (black, or a flat emitter): no term
                }
                let term = (s[c] - t[c]).powi(2) / v;
                chi2 += term;
                terms += 1;
                worst_terms.push((term, x0, y0, c, s[c], t[c], v.sqrt()));
            }
        }
    }
    worst_terms.sort_by(|a, b| b.0.total_cmp(&a.0));
    worst_terms.truncate(3);
    let k = terms as f64;
    let chi2_limit = k + 5.0 * (2.0 * k).sqrt();

    let means = &if tails {
        ours.tail_floored(r)
    } else {
        ours.clone()
    };
    let (s, var) = means.region(0, 0, w, h);
    let t = sum3(r.region(0, 0, w, h));
    let global_bias = (sum3(s) - t) / t;
    let global_margin = Z * sd3(var + r.noise(var, spp, 0, 0, w, h)) / t + 1e-5;

    let mean_block = t / (GRID * GRID) as f64;
    let mut blocks = Vec::new();
    for by in 0..GRID {
        for bx in 0..GRID {
            let (x0, x1) = (bx * w / GRID, (bx + 1) * w / GRID);
            let (y0, y1) = (by * h / GRID, (by + 1) * h / GRID);
            let (s, var) = means.region(x0, y0, x1, y1);
            let tb = sum3(r.region(x0, y0, x1, y1));
            let dark = tb < DARK_BLOCK_FLOOR * mean_block;
            let d = tb.max(DARK_BLOCK_FLOOR * mean_block);
            let v = var + r.noise(var, spp, x0, y0, x1, y1);
            blocks.push(((sum3(s) - tb) / d, Z * sd3(v) / d + 1e-5, dark));
        }
    }
    Agreement {
        chi2,
        terms,
        chi2_limit,
        global_bias,
        global_margin,
        blocks,
        worst_terms,
    }
}

fn render_estimate(desc: &SceneDescription) -> Estimate {
    let film = render(&build(desc));
    Estimate::from_film(&film, desc.render.filter, desc.render.spp)
}

fn scene_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("toml"))
        .collect();
    v.sort();
    v
}

fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().into_owned()
}

/// Render the scene at its test spp and check everything about its
/// comparison; returns the failures (empty when it agrees and the checks
/// are sharp enough).
fn check_scene(path: &Path, chi_block: usize) -> Vec<String> {
    let name = stem(path);
    let r = match reference(&name, path) {
        Ok(r) => r,
        Err(e) => return vec![e],
    };
    let desc = load_scene(path).unwrap();
    check_desc(&name, desc, &r, chi_block)
}

/// `check_scene` on a scene already read (`desc`), against `r`.
fn check_desc(
    name: &str,
    mut desc: SceneDescription,
    r: &Reference,
    chi_block: usize,
) -> Vec<String> {
    let r = r.clone();
    desc.render.spp = test_spp(name);
    desc.render.seed = test_seed();
    let t0 = std::time::Instant::now();
    let ours = render_estimate(&desc);
    let secs = t0.elapsed().as_secs_f64();
    let a = agreement(&ours, &r, chi_block);
    eprintln!(
        "{name:>20}: {} spp vs {} spp, {secs:.1} s: {}",
        desc.render.spp,
        r.spp,
        a.summary()
    );
    let mut fails = Vec::new();
    if !a.passes() {
        let off_blocks: Vec<String> = a
            .blocks
            .iter()
            .enumerate()
            .filter(|(_, (b, m, _))| b.abs() > *m)
            .map(|(i, (b, m, _))| {
                format!(
                    "({}, {}) {:+.3}% > {:.3}%",
                    i % GRID,
                    i / GRID,
                    b * 100.0,
                    m * 100.0
                )
            })
            .collect();
        fails.push(format!(
            "{name}: disagrees with Mitsuba: {}; largest χ² terms (term, block x, y, channel, limn, Mitsuba, σ): {:.3?}; blocks outside their margin: {off_blocks:?}",
            a.summary(),
            a.worst_terms
        ));
    }
    if a.global_margin > GLOBAL_MAX_MARGIN {
        fails.push(format!(
            "{name}: the whole-image margin {:.3}% is too wide to see a 2% error: raise its spp",
            a.global_margin * 100.0
        ));
    }
    if a.largest_block_margin() > BLOCK_MAX_MARGIN {
        fails.push(format!(
            "{name}: a block margin of {:.3}% is too wide to see a 5% error: raise its spp",
            a.largest_block_margin() * 100.0
        ));
    }
    // The checks see a 2% error in the mean and a 5% error in any block.
    for s in [0.98, 1.02] {
        if agreement(&ours.scaled(|_, _| s), &r, chi_block).global_ok() {
            fails.push(format!("{name}: limn × {s} passes the whole-image check"));
        }
    }
    let (w, h) = (ours.w, ours.h);
    for (b, &(_, _, dark)) in a.blocks.iter().enumerate() {
        if dark {
            continue;
        }
        let (bx, by) = (b % GRID, b / GRID);
        for s in [0.95, 1.05] {
            let off = ours.scaled(|x, y| {
                if x * GRID / w == bx && y * GRID / h == by {
                    s
                } else {
                    1.0
                }
            });
            if agreement(&off, &r, chi_block).blocks_ok() {
                fails.push(format!(
                    "{name}: block ({bx}, {by}) × {s} passes the block check"
                ));
            }
        }
    }
    let dark = a.blocks.iter().filter(|b| b.2).count();
    if dark > 0 {
        eprintln!("{name:>20}: {dark} dark block(s) (below 10% of the mean block)");
    }
    fails
}

fn check_all(dir: &str, chi_block: usize) {
    let mut files = scene_files(dir);
    assert!(!files.is_empty(), "no scenes in {dir}");
    if let Ok(only) = std::env::var("LIMN_AGREEMENT_ONLY") {
        // A name that matches no scene anywhere is a typo, not a pass.
        let known: Vec<String> = ["scenes", "tests/scenes"]
            .iter()
            .flat_map(|d| scene_files(d))
            .map(|p| stem(&p))
            .chain(PUBLIC_SCENES.iter().map(|s| s.0.to_string()))
            .collect();
        let unknown: Vec<&str> = only
            .split(',')
            .filter(|n| !known.iter().any(|k| k == n))
            .collect();
        assert!(
            unknown.is_empty(),
            "LIMN_AGREEMENT_ONLY names no scene called {unknown:?} (scenes: {known:?})"
        );
        files.retain(|p| only.split(',').any(|n| n == stem(p)));
    }
    let fails: Vec<String> = files
        .iter()
        .flat_map(|p| check_scene(p, chi_block))
        .collect();
    assert!(
        fails.is_empty(),
        "{} problem(s):\n{}",
        fails.len(),
        fails.join("\n")
    );
}

#[test]
fn every_scene_in_scenes_agrees_with_its_mitsuba_reference() {
    check_all("scenes", 16);
}

/// The public Mitsuba 3 scenes limn imports (../shared/mitsuba-scenes),
/// each at a reduced film through its own parameters (or, where it has
/// none, with its film's size set after loading, on both sides), against
/// Mitsuba rendering the original XML with the same parameters (the
/// manifest records them).
/// (name, path under ../shared/mitsuba-scenes, --define parameters, film).
/// A path under tests/ is the repository's own XML scene, which reads
/// meshes and images from ../shared.
type PublicScene = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
    Option<(u32, u32)>,
);

const PUBLIC_SCENES: &[PublicScene] = &[
    (
        "mi-cbox",
        "mi-cbox/scenes/cbox/cbox-rgb.xml",
        &[("res", "128")],
        None,
    ),
    ("tut-cbox", "tut-cbox/cbox.xml", &[("res", "128")], None),
    (
        "tut-simple",
        "tut-simple/simple.xml",
        &[("res", "128")],
        None,
    ),
    (
        "mi-sphere-light",
        "mi-sphere-light/docs/scenes/shape_sphere_light_analytic.xml",
        &[],
        Some((160, 120)),
    ),
    (
        "textured-xml",
        "tests/mitsuba-scenes/textured.xml",
        &[("res", "128")],
        None,
    ),
    (
        "mi-matpreview",
        "mi-matpreview/scenes/matpreview/matpreview.xml",
        &[("width", "160"), ("height", "120")],
        None,
    ),
];

/// A public scene read by the importer, with its test parameters.
fn public_scene(name: &str) -> Option<(SceneDescription, Reference)> {
    let dir = shared_mitsuba_scenes()?;
    let (_, rel, defines, film) = PUBLIC_SCENES.iter().find(|s| s.0 == name).unwrap();
    let path = if rel.starts_with("tests/") {
        root().join(rel)
    } else {
        dir.join(rel)
    };
    let r = reference(name, &path).unwrap_or_else(|e| panic!("{e}"));
    let defines: Vec<(String, String)> = defines
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let (mut desc, _) =
        limn::scene::mitsuba::load_mitsuba_scene(&path, &defines).unwrap_or_else(|e| panic!("{e}"));
    if let Some((w, h)) = film {
        desc.render.width = *w;
        desc.render.height = *h;
    }
    Some((desc, r))
}

#[test]
fn an_imported_scene_three_percent_brighter_is_rejected() {
    let Some((mut desc, r)) = public_scene("mi-cbox") else {
        return;
    };
    desc.render.spp = test_spp("mi-cbox");
    desc.render.seed = 1_000_003;
    for s in &mut desc.shapes {
        if let Some(e) = &mut s.emission {
            *e *= 1.03;
        }
    }
    let ours = render_estimate(&desc);
    let a = agreement(&ours, &r, 8);
    eprintln!("mi-cbox, emission × 1.03: {}", a.summary());
    assert!(
        !a.passes(),
        "mi-cbox with emission × 1.03 passed: {}",
        a.summary()
    );
}

#[test]
fn every_imported_mitsuba_scene_agrees_with_mitsuba_reading_it() {
    if shared_mitsuba_scenes().is_none() {
        return;
    }
    let only = std::env::var("LIMN_AGREEMENT_ONLY").ok();
    let mut fails = Vec::new();
    for (name, ..) in PUBLIC_SCENES {
        if only
            .as_ref()
            .is_some_and(|o| !o.split(',').any(|n| n == *name))
        {
            continue;
        }
        let (desc, r) = public_scene(name).unwrap();
        fails.extend(check_desc(name, desc, &r, 8));
    }
    assert!(
        fails.is_empty(),
        "{} problem(s):\n{}",
        fails.len(),
        fails.join("\n")
    );
}

#[test]
fn every_convention_scene_agrees_with_its_mitsuba_reference() {
    check_all("tests/scenes", 4);
}

/// The convention scene that reads a photograph from ../shared/meshes
/// (tests/scenes/shared/, where `every_convention_scene_agrees_…` does
/// not look): the default filter's image converges to Mitsuba's
/// point-sampled one.
#[test]
fn the_grazing_photograph_agrees_with_its_mitsuba_reference() {
    if shared_meshes().is_none() {
        return;
    }
    let fails = check_scene(&root().join("tests/scenes/shared/grazing-photo.toml"), 4);
    assert!(
        fails.is_empty(),
        "{} problem(s):\n{}",
        fails.len(),
        fails.join("\n")
    );
}

fn convention(name: &str) -> (SceneDescription, Reference) {
    let path = root().join("tests/scenes").join(format!("{name}.toml"));
    let r = reference(name, &path).unwrap_or_else(|e| panic!("{e}"));
    let mut desc = load_scene(&path).unwrap();
    desc.render.spp = test_spp(name);
    desc.render.seed = 1_000_003;
    (desc, r)
}

fn assert_rejected(what: &str, ours: &Estimate, r: &Reference) {
    let a = agreement(ours, r, 4);
    eprintln!("{what}: {}", a.summary());
    assert!(!a.passes(), "{what} passed the comparison: {}", a.summary());
}

#[test]
fn a_mirrored_or_upside_down_camera_is_rejected() {
    let (desc, r) = convention("orientation");
    let ours = render_estimate(&desc);
    assert!(agreement(&ours, &r, 4).passes());
    assert_rejected(
        "orientation, image mirrored left-right",
        &ours.mirrored(),
        &r,
    );
    let mut flipped = desc.clone();
    flipped.camera.up = -flipped.camera.up;
    assert_rejected(
        "orientation, camera up = -y",
        &render_estimate(&flipped),
        &r,
    );
}

/// The subdivision scene at 64 spp with seed 7 misses rare bright paths
/// in one block: judged by its own σ that block is 4σ off, judged with the
/// reference's variance as the floor it agrees, as it does on every other
/// seed tried (docs/mitsuba.md, "The statistics").
#[test]
fn a_render_that_missed_rare_paths_is_judged_by_a_variance_that_saw_them() {
    let path = root().join("scenes/subdivision.toml");
    let r = reference("subdivision", &path).unwrap();
    let mut desc = load_scene(&path).unwrap();
    desc.render.spp = 64;
    desc.render.seed = 7;
    let ours = render_estimate(&desc);
    let own = agreement_with(&ours, &r, 16, false);
    let floored = agreement_with(&ours, &r, 16, true);
    eprintln!("own σ: {}\nfloored: {}", own.summary(), floored.summary());
    // How far the worst block is off, in its own σ (the margin is Zσ).
    let worst_z = own
        .blocks
        .iter()
        .map(|(b, m, _)| b.abs() / (m / Z))
        .fold(0.0, f64::max);
    assert!(
        worst_z >= 3.5,
        "seed 7 no longer misses the rare paths (worst block {worst_z:.2} of its own σ): \
         pick a seed whose worst block is 3.5σ or more off, by LIMN_AGREEMENT_SEED"
    );
    assert!(floored.passes(), "{}", floored.summary());
}

#[test]
fn emission_three_percent_brighter_is_rejected() {
    for name in ["one-sided-emission", "filter-box"] {
        let (mut desc, r) = convention(name);
        for s in &mut desc.shapes {
            if let Some(e) = &mut s.emission {
                *e *= 1.03;
            }
        }
        assert_rejected(
            &format!("{name}, emission × 1.03"),
            &render_estimate(&desc),
            &r,
        );
    }
}

/// `hide_emitters`: the scene rendered with its emitters shown (and the
/// sky) fails against Mitsuba's render with them hidden; with the light
/// tracer off (the path tracer alone, which sees the wall behind the
/// hidden emitter by its own camera rays) it agrees as well as with it on.
#[test]
fn emitters_shown_where_hidden_are_rejected() {
    let (mut desc, r) = convention("hide-emitters");
    let mut without_light_tracing = desc.clone();
    without_light_tracing.render.light_paths = 0.0;
    let a = agreement(&render_estimate(&without_light_tracing), &r, 4);
    eprintln!("hide-emitters, light_paths = 0: {}", a.summary());
    assert!(a.passes(), "{}", a.summary());
    desc.render.hide_emitters = false;
    assert_rejected(
        "hide-emitters rendered with hide_emitters = false",
        &render_estimate(&desc),
        &r,
    );
}

#[test]
fn a_swapped_fov_axis_or_filter_is_rejected() {
    let (mut desc, r) = convention("fov-x");
    desc.camera.fov_axis = FovAxis::Diagonal;
    assert_rejected(
        "fov-x rendered with fov_axis = diagonal",
        &render_estimate(&desc),
        &r,
    );
    let (mut desc, r) = convention("filter-box");
    desc.render.filter = FilterKind::Gaussian;
    assert_rejected(
        "filter-box rendered with the gaussian filter",
        &render_estimate(&desc),
        &r,
    );
    let (mut desc, r) = convention("filter-gaussian");
    desc.render.filter = FilterKind::Box;
    assert_rejected(
        "filter-gaussian rendered with the box filter",
        &render_estimate(&desc),
        &r,
    );
}

#[test]
fn a_scene_without_a_reference_fails_and_says_how_to_make_one() {
    let path = root().join("scenes/no-such-scene.toml");
    let e = reference("no-such-scene", &path)
        .err()
        .expect("no reference is an error");
    assert!(
        e.contains("scripts/mitsuba_reference.sh scenes/no-such-scene.toml"),
        "{e}"
    );
    // check_scene turns it into a failure, not a skip.
    assert_eq!(check_scene(&path, 16), vec![e]);
}

#[test]
fn plastic_with_its_base_three_percent_brighter_or_linear_is_rejected() {
    // The base's albedo is what the coating's internal-scattering
    // approximation divides; 3% more of it, or the linear form in place
    // of the nonlinear one, must show.
    let (desc, r) = convention("plastic");
    let mut brighter = desc.clone();
    for m in &mut brighter.materials {
        if let MaterialDesc::Plastic {
            reflectance: TextureDesc::Constant(c),
            ..
        } = m
        {
            *c *= 1.03;
        }
    }
    assert_rejected("plastic, base × 1.03", &render_estimate(&brighter), &r);
    let mut linear = desc;
    for m in &mut linear.materials {
        if let MaterialDesc::Plastic { nonlinear, .. } = m {
            *nonlinear = false;
        }
    }
    assert_rejected("plastic, linear base", &render_estimate(&linear), &r);
}

/// A change to how an image texture is read: its `wrap` and `raw`.
type ReadImage = fn(&mut WrapMode, &mut bool);

#[test]
fn a_texture_wrapped_or_decoded_another_way_or_a_tint_three_percent_off_is_rejected() {
    // Each of texture-wrap's three images read another way must show:
    // mirror as repeat, clamp as mirror, raw as sRGB.
    let (desc, r) = convention("texture-wrap");
    let changes: [(&str, ReadImage); 3] = [
        ("mirror read as repeat", |w, _| {
            if *w == WrapMode::Mirror {
                *w = WrapMode::Repeat
            }
        }),
        ("clamp read as mirror", |w, _| {
            if *w == WrapMode::Clamp {
                *w = WrapMode::Mirror
            }
        }),
        ("raw read as sRGB", |_, raw| *raw = false),
    ];
    for (what, change) in changes {
        let mut d = desc.clone();
        for m in &mut d.materials {
            if let Some(TextureDesc::Image { wrap, raw, .. }) = m.texture_mut() {
                change(wrap, raw);
            }
        }
        assert_rejected(&format!("texture-wrap, {what}"), &render_estimate(&d), &r);
    }
    // Every metal's tint 3% darker.
    let (mut desc, r) = convention("tinted-conductor");
    for m in &mut desc.materials {
        if let MaterialDesc::Conductor {
            specular_reflectance,
            ..
        } = m
        {
            *specular_reflectance *= 0.97;
        }
    }
    assert_rejected(
        "tinted-conductor, tints × 0.97",
        &render_estimate(&desc),
        &r,
    );
}

/// Every alpha_u swapped with its alpha_v (the same surfaces with their
/// tangents turned by 90°) must show: the check sees which way the
/// anisotropic highlights are drawn out, not only how bright they are.
#[test]
fn anisotropic_roughness_turned_by_90_degrees_is_rejected() {
    let (mut desc, r) = convention("anisotropic-conductor");
    let mut swapped = 0;
    for m in &mut desc.materials {
        if let MaterialDesc::Conductor {
            alpha_u, alpha_v, ..
        } = m
        {
            if alpha_u != alpha_v {
                std::mem::swap(alpha_u, alpha_v);
                swapped += 1;
            }
        }
    }
    assert_eq!(swapped, 3);
    assert_rejected(
        "anisotropic-conductor, alpha_u and alpha_v swapped",
        &render_estimate(&desc),
        &r,
    );
}

#[test]
fn a_disk_turned_about_its_normal_or_facing_the_other_way_is_rejected() {
    // The floor's sectors start at its local +x: turned by 15° (a quarter
    // of a sector) about its normal, they must show; so must the mirrored
    // light read without its mirror (lighting the camera, not the ball).
    let (desc, r) = convention("disk");
    let disk = |d: &mut SceneDescription, name: &str| -> glam::DMat4 {
        let sd = d.shapes.iter_mut().find(|s| s.name == name).unwrap();
        match &mut sd.geometry {
            GeometryDesc::Disk { transform } => *transform,
            g => panic!("{name} is not a disk: {g:?}"),
        }
    };
    let set = |d: &mut SceneDescription, name: &str, m: glam::DMat4| {
        let sd = d.shapes.iter_mut().find(|s| s.name == name).unwrap();
        sd.geometry = GeometryDesc::Disk { transform: m };
    };
    let mut turned = desc.clone();
    let m = disk(&mut turned, "floor") * glam::DMat4::from_rotation_z(15f64.to_radians());
    set(&mut turned, "floor", m);
    assert_rejected("disk, floor turned 15°", &render_estimate(&turned), &r);
    let mut unflipped = desc.clone();
    let m =
        disk(&mut unflipped, "turned") * glam::DMat4::from_scale(glam::DVec3::new(1.0, 1.0, -1.0));
    set(&mut unflipped, "turned", m);
    assert_rejected("disk, mirror left out", &render_estimate(&unflipped), &r);
}

#[test]
fn an_environment_map_brighter_or_turned_the_other_way_is_rejected() {
    // 3% more radiance, or the map turned by −40° about +y where the scene
    // says +40° (so the sun and its shadows move), must show.
    let (desc, r) = convention("envmap");
    let mut brighter = desc.clone();
    brighter.environment_map.as_mut().unwrap().scale *= 1.03;
    assert_rejected("envmap, scale × 1.03", &render_estimate(&brighter), &r);
    let mut turned = desc;
    let e = turned.environment_map.as_mut().unwrap();
    e.to_world = e.to_world.transpose();
    assert_rejected("envmap, turned −40°", &render_estimate(&turned), &r);
}
