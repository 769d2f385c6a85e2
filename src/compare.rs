//! Comparing two images: the metrics `render compare` prints and
//! `--check-against` gates on, and a false-colour heatmap of the error.

use crate::error::{Error, Result};
use crate::io::output::{write_image, Image, ImageMeta};
use glam::Vec3;
use std::path::Path;

pub use crate::render::convergence::RELMSE_EPSILON;
/// The block grid for the worst local bias.
pub const BLOCKS: usize = 4;

#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    pub mse: f64,
    /// mean of (a − b)² / (b² + 0.01), over pixels and channels.
    pub relmse: f64,
    /// (mean a − mean b) / mean b.
    pub mean_bias: f64,
    /// The largest |mean bias| over a 4×4 grid of blocks.
    pub worst_block_bias: f64,
    /// 10 log10(peak² / MSE), peak = the largest value in b.
    pub psnr: f64,
    /// Mean LDR ꟻLIP error (NVIDIA's perceptual metric, through the nv-flip
    /// crate) of the images clamped to [0, 1] and sRGB-encoded, at 67
    /// pixels per degree: 0 identical, 1 as different as can be.
    pub flip: f64,
}

/// A linear RGB image, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

pub fn read_rgb_exr(path: &Path) -> Result<RgbImage> {
    let (width, height, pixels) = crate::io::image::read_exr_rgb(path).map_err(|e| {
        Error::input(format!("cannot read EXR {}: {e}", path.display())).in_file(path)
    })?;
    Ok(RgbImage {
        width,
        height,
        pixels,
    })
}

/// Metrics of `a` against the reference `b`.
pub fn compare(a: &RgbImage, b: &RgbImage) -> Result<Metrics> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::input(format!(
            "the images differ in size: {}x{} and {}x{}",
            a.width, a.height, b.width, b.height
        )));
    }
    let n = a.pixels.len() as f64 * 3.0;
    let (mut se, mut rel, mut sa, mut sb) = (0.0, 0.0, 0.0, 0.0);
    let mut peak = 0.0f64;
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let (x, y) = (pa[c] as f64, pb[c] as f64);
            let d = x - y;
            se += d * d;
            rel += d * d / (y * y + RELMSE_EPSILON);
            sa += x;
            sb += y;
            peak = peak.max(y);
        }
    }
    let mse = se / n;
    let (w, h) = (a.width as usize, a.height as usize);
    let mut worst = 0.0f64;
    for by in 0..BLOCKS {
        for bx in 0..BLOCKS {
            let (x0, x1) = (bx * w / BLOCKS, (bx + 1) * w / BLOCKS);
            let (y0, y1) = (by * h / BLOCKS, (by + 1) * h / BLOCKS);
            let (mut ba, mut bb) = (0.0, 0.0);
            for y in y0..y1 {
                for x in x0..x1 {
                    let (pa, pb) = (a.pixels[y * w + x], b.pixels[y * w + x]);
                    ba += (pa.x + pa.y + pa.z) as f64;
                    bb += (pb.x + pb.y + pb.z) as f64;
                }
            }
            // A black reference block has no relative bias; its error shows
            // in the MSE instead.
            if bb > 0.0 {
                worst = worst.max(((ba - bb) / bb).abs());
            }
        }
    }
    let peak = if peak > 0.0 { peak } else { 1.0 };
    Ok(Metrics {
        mse,
        relmse: rel / n,
        mean_bias: if sb > 0.0 { (sa - sb) / sb } else { 0.0 },
        worst_block_bias: worst,
        psnr: if mse > 0.0 {
            10.0 * (peak * peak / mse).log10()
        } else {
            f64::INFINITY
        },
        flip: flip_mean(a, b),
    })
}

fn to_srgb8(img: &RgbImage) -> Vec<u8> {
    img.pixels
        .iter()
        .flat_map(|p| p.to_array())
        .map(|c| (crate::io::image::linear_to_srgb(c.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8)
        .collect()
}

/// Mean ꟻLIP of `a` against the reference `b` (same size, checked above).
fn flip_mean(a: &RgbImage, b: &RgbImage) -> f64 {
    let test = nv_flip::FlipImageRgb8::with_data(a.width, a.height, &to_srgb8(a));
    let reference = nv_flip::FlipImageRgb8::with_data(b.width, b.height, &to_srgb8(b));
    let map = nv_flip::flip(reference, test, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let v = map.to_vec();
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64
}

impl Metrics {
    pub fn to_text(&self) -> String {
        format!(
            "MSE {:.6e}\nrelMSE {:.6e}\nmean bias {:+.4}%\nworst 4x4 block bias {:.4}%\nPSNR {:.2} dB\nFLIP {:.5}\n",
            self.mse,
            self.relmse,
            self.mean_bias * 100.0,
            self.worst_block_bias * 100.0,
            self.psnr,
            self.flip
        )
    }

    pub fn to_json(&self) -> String {
        let f = |x: f64| {
            if x.is_finite() {
                format!("{x:e}")
            } else {
                "null".into()
            }
        };
        format!(
            "{{\"mse\": {}, \"relmse\": {}, \"mean_bias\": {}, \"worst_block_bias\": {}, \"psnr\": {}, \"flip\": {}}}",
            f(self.mse),
            f(self.relmse),
            f(self.mean_bias),
            f(self.worst_block_bias),
            f(self.psnr),
            f(self.flip)
        )
    }
}

/// A colour map from black through purple and orange to pale yellow
/// (control points in the spirit of "inferno").
fn colormap(t: f32) -> Vec3 {
    const STOPS: [[f32; 3]; 5] = [
        [0.0, 0.0, 0.02],
        [0.33, 0.06, 0.43],
        [0.73, 0.21, 0.33],
        [0.98, 0.55, 0.04],
        [0.99, 1.0, 0.64],
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f32;
    Vec3::from(STOPS[i]).lerp(Vec3::from(STOPS[i + 1]), f)
}

/// 3×5 pixel glyphs for the legend's numbers.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        'e' => [0, 7, 7, 4, 7],
        _ => [0; 5],
    }
}

fn draw_text(px: &mut [Vec3], width: usize, x0: usize, y0: usize, text: &str, scale: usize) {
    let height = px.len() / width;
    for (k, ch) in text.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            let x = x0 + (k * 4 + col) * scale + dx;
                            let y = y0 + row * scale + dy;
                            if x < width && y < height {
                                px[y * width + x] = Vec3::ONE;
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Write a PNG of the per-pixel relative error √((a−b)²/(b²+0.01)),
/// averaged over channels, with a colour bar and its range below the image.
/// The scale's top is the 99th percentile of the error (returned).
pub fn write_heatmap(a: &RgbImage, b: &RgbImage, path: &Path) -> Result<f32> {
    let w = a.width as usize;
    let err: Vec<f32> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(pa, pb)| {
            let mut s = 0.0;
            for c in 0..3 {
                let d = (pa[c] - pb[c]) as f64;
                s += d * d / ((pb[c] as f64).powi(2) + RELMSE_EPSILON);
            }
            (s / 3.0).sqrt() as f32
        })
        .collect();
    let mut sorted: Vec<f32> = err.iter().copied().filter(|e| e.is_finite()).collect();
    sorted.sort_by(f32::total_cmp);
    let top = sorted
        .get(((sorted.len() as f64 * 0.99) as usize).min(sorted.len().saturating_sub(1)))
        .copied()
        .filter(|t| *t > 0.0)
        .unwrap_or(1.0);
    let scale = if w >= 256 { 2 } else { 1 };
    let bar = 10 * scale + 8 * scale;
    let h = a.height as usize + bar;
    // sRGB PNG output expects linear values: undo the encoding of the map.
    let lin = |c: Vec3| c.map(crate::io::image::srgb_to_linear);
    let mut px = vec![Vec3::ZERO; w * h];
    for (i, e) in err.iter().enumerate() {
        px[i] = lin(colormap(e / top));
    }
    let y_bar = a.height as usize + 2 * scale;
    for y in y_bar..y_bar + 4 * scale {
        for x in 0..w {
            px[y * w + x] = lin(colormap(x as f32 / (w.max(2) - 1) as f32));
        }
    }
    let y_text = y_bar + 5 * scale;
    draw_text(&mut px, w, 1, y_text, "0", scale);
    let label = format!("{top:.3}");
    let label_w = label.len() * 4 * scale;
    draw_text(
        &mut px,
        w,
        w.saturating_sub(label_w + 1),
        y_text,
        &label,
        scale,
    );
    write_image(
        path,
        &Image {
            width: w as u32,
            height: h as u32,
            pixels: &px,
        },
        &ImageMeta::default(),
        0.0,
    )?;
    Ok(top)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(v: &[f32]) -> RgbImage {
        RgbImage {
            width: v.len() as u32,
            height: 1,
            pixels: v.iter().map(|&x| Vec3::splat(x)).collect(),
        }
    }

    #[test]
    fn metrics_by_hand() {
        let a = img(&[1.1, 0.0, 2.0, 1.0]);
        let b = img(&[1.0, 0.0, 2.0, 1.0]);
        let m = compare(&a, &b).unwrap();
        assert!((m.mse - 0.01 / 4.0).abs() < 1e-5 * 0.0025);
        assert!((m.relmse - 0.01 / 1.01 / 4.0).abs() < 1e-5 * 0.0025);
        assert!((m.mean_bias - 0.1 / 4.0).abs() < 1e-7);
        assert!(m.psnr > 30.0 && m.psnr < 40.0);
        let same = compare(&b, &b).unwrap();
        assert_eq!(same.mse, 0.0);
        assert_eq!(same.flip, 0.0);
        // 1.1 and 1.0 clamp to the same display value: FLIP sees nothing.
        assert_eq!(m.flip, 0.0);
        let m2 = compare(&img(&[0.5, 0.0, 0.6, 0.9]), &img(&[0.3, 0.0, 0.6, 0.9])).unwrap();
        assert!(m2.flip > 0.0 && m2.flip < 0.5, "{}", m2.flip);
        assert_eq!(same.psnr, f64::INFINITY);
        assert!(compare(&img(&[1.0]), &b).is_err());
    }

    #[test]
    fn worst_block_finds_a_local_bias() {
        let mut a = RgbImage {
            width: 8,
            height: 8,
            pixels: vec![Vec3::ONE; 64],
        };
        let b = a.clone();
        // One block (2×2 pixels at the top-left) 20% too bright.
        for y in 0..2 {
            for x in 0..2 {
                a.pixels[y * 8 + x] = Vec3::splat(1.2);
            }
        }
        let m = compare(&a, &b).unwrap();
        assert!(
            (m.worst_block_bias - 0.2).abs() < 1e-6,
            "{}",
            m.worst_block_bias
        );
        assert!((m.mean_bias - 0.2 * 4.0 / 64.0).abs() < 1e-6);
    }
}
