//! Image textures as mip-map pyramids, and the filters that read them over
//! a footprint: nearest, bilinear, trilinear and EWA.
//!
//! A footprint is the pair of uv vectors (`duvdx`, `duvdy`) a sample's film
//! step maps to (`geometry::differentials`): the parallelogram they span is
//! the piece of texture the sample stands for. The filters average the
//! texture over it: trilinear with the box of the level whose texels are as
//! wide as the footprint's longer side, EWA with a Gaussian over the
//! footprint's ellipse whose variance along each axis matches the box's
//! (semi-axes `duv/√3`, the uniform distribution's standard deviation
//! `L/√12` equals the truncated Gaussian's, to about 10%).

use crate::geometry::floor::floor_f64;
use crate::geometry::CellMap;
use crate::material::texture::ImageTexture;
use glam::{Vec2, Vec3};

/// The most bilinear lookups the `box` filter makes over one film cell;
/// a footprint that needs more is read at a coarser level.
pub const BOX_LOOKUPS: u32 = 64;

/// The `box` filter's lookups lie at most this many texels apart along
/// the cell's sides, at the level it reads.
const BOX_SPACINGS: [f32; 2] = [0.5, 1.0];

/// The most the EWA filter lets an ellipse's major axis exceed its minor
/// one; beyond it the minor axis is lengthened (more blur across the
/// long axis, bounded work per lookup).
pub const MAX_ANISOTROPY: f32 = 8.0;

/// Sharpness of the EWA Gaussian `exp(−α r²)` on the unit ellipse.
const EWA_ALPHA: f32 = 2.0;

/// Level 0 is the image; level k + 1 halves level k (rounding up), down to
/// 1 × 1. Each texel of a level is the exact area average of the part of
/// the level below it covers, so odd and other non-power-of-two sizes keep
/// the image's mean on every level.
#[derive(Clone, Debug, PartialEq)]
pub struct MipMap {
    pub levels: Vec<ImageTexture>,
}

/// Resample `n` texels to `m` (m ≤ n) along one axis of a row-major image
/// of rows of `stride` texels, exactly box-filtered: output texel j is the
/// average over [j n/m, (j+1) n/m) of the piecewise constant input.
fn downsample_axis(
    src: &[Vec3],
    n: usize,
    m: usize,
    count: usize,
    index: impl Fn(usize, usize) -> usize,
    out_index: impl Fn(usize, usize) -> usize,
    out: &mut [Vec3],
) {
    let r = n as f64 / m as f64;
    for j in 0..m {
        let (a, b) = (j as f64 * r, (j + 1) as f64 * r);
        let (i0, i1) = (a.floor() as usize, (b.ceil() as usize).min(n));
        for line in 0..count {
            let mut sum = glam::DVec3::ZERO;
            for i in i0..i1 {
                let w = (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
                sum += src[index(i, line)].as_dvec3() * w;
            }
            out[out_index(j, line)] = (sum / r).as_vec3();
        }
    }
}

fn half(img: &ImageTexture) -> ImageTexture {
    let (w, h) = (img.width as usize, img.height as usize);
    let (w2, h2) = (w.div_ceil(2).max(1), h.div_ceil(2).max(1));
    let mut tmp = vec![Vec3::ZERO; w2 * h];
    downsample_axis(
        &img.texels,
        w,
        w2,
        h,
        |i, y| y * w + i,
        |j, y| y * w2 + j,
        &mut tmp,
    );
    let mut texels = vec![Vec3::ZERO; w2 * h2];
    downsample_axis(
        &tmp,
        h,
        h2,
        w2,
        |i, x| i * w2 + x,
        |j, x| j * w2 + x,
        &mut texels,
    );
    ImageTexture {
        width: w2 as u32,
        height: h2 as u32,
        texels,
        wrap: img.wrap,
    }
}

impl MipMap {
    pub fn new(image: ImageTexture) -> Self {
        let mut levels = vec![image];
        while let Some(last) = levels.last() {
            if last.width == 1 && last.height == 1 {
                break;
            }
            let next = half(last);
            levels.push(next);
        }
        MipMap { levels }
    }

    /// The image alone, for filters that read no footprint.
    pub fn single(image: ImageTexture) -> Self {
        MipMap {
            levels: vec![image],
        }
    }

    pub fn base(&self) -> &ImageTexture {
        &self.levels[0]
    }

    /// The texel `uv` falls in, at full resolution, repeating.
    pub fn nearest(&self, uv: Vec2) -> Vec3 {
        let img = self.base();
        let x = floor_f64(uv.x as f64 * img.width as f64);
        let y = floor_f64((1.0 - uv.y as f64) * img.height as f64);
        if !x.is_finite() || !y.is_finite() {
            return Vec3::ZERO;
        }
        img.texel(x as i64, y as i64)
    }

    /// The footprint's two sides in full-resolution texels (x right,
    /// y down the image).
    fn texel_axes(&self, duvdx: Vec2, duvdy: Vec2) -> (Vec2, Vec2) {
        let size = Vec2::new(self.base().width as f32, self.base().height as f32);
        let flip = Vec2::new(1.0, -1.0);
        (duvdx * size * flip, duvdy * size * flip)
    }

    /// The footprint's longer side, in full-resolution texels.
    pub fn footprint_texels(&self, duvdx: Vec2, duvdy: Vec2) -> f32 {
        let (a, b) = self.texel_axes(duvdx, duvdy);
        a.length().max(b.length())
    }

    fn top(&self) -> usize {
        self.levels.len() - 1
    }

    /// Bilinear at the (fractional) level `level`, blending the two levels
    /// around it.
    fn blend_levels(&self, level: f32, f: impl Fn(usize) -> Vec3) -> Vec3 {
        if !(level > 0.0) {
            return f(0);
        }
        let top = self.top();
        if level >= top as f32 {
            return f(top);
        }
        let l0 = level.floor() as usize;
        let t = level - l0 as f32;
        if t == 0.0 {
            return f(l0);
        }
        f(l0).lerp(f(l0 + 1), t)
    }

    /// Trilinear: bilinear in the two levels whose texels bracket the
    /// footprint's longer side, blended by its log₂. A footprint under a
    /// texel is bilinear at full resolution.
    pub fn trilinear(&self, uv: Vec2, duvdx: Vec2, duvdy: Vec2) -> Vec3 {
        let width = self.footprint_texels(duvdx, duvdy);
        let level = if width > 1.0 { width.log2() } else { 0.0 };
        self.blend_levels(level, |l| self.levels[l].lookup(uv))
    }

    /// Elliptically weighted average over the footprint's ellipse, at the
    /// two levels around the one where its (anisotropy-clamped) minor axis
    /// is a texel. A footprint under a texel is bilinear at full resolution.
    pub fn ewa(&self, uv: Vec2, duvdx: Vec2, duvdy: Vec2) -> Vec3 {
        let k = 1.0 / 3f32.sqrt();
        let (mut a, mut b) = self.texel_axes(duvdx * k, duvdy * k);
        if a.length_squared() < b.length_squared() {
            std::mem::swap(&mut a, &mut b);
        }
        let major = a.length();
        if !(major >= 1.0) || !major.is_finite() {
            return self.base().lookup(uv);
        }
        let mut minor = b.length();
        if !(minor * MAX_ANISOTROPY >= major) {
            // Lengthen the minor axis (or make one, perpendicular to the
            // major, for a degenerate footprint).
            let dir = if minor > 0.0 {
                b / minor
            } else {
                Vec2::new(-a.y, a.x) / major
            };
            minor = major / MAX_ANISOTROPY;
            b = dir * minor;
        }
        let level = minor.max(1.0).log2();
        let base = self.base();
        self.blend_levels(level, |l| {
            // Level sizes round up, so scale by the sizes, not by 2^-l.
            let s = Vec2::new(
                self.levels[l].width as f32 / base.width as f32,
                self.levels[l].height as f32 / base.height as f32,
            );
            self.ewa_level(l, uv, a * s, b * s)
        })
    }

    /// The average over the film cell that `cell` maps to the texture
    /// about `uv` (both in this image's uv): a grid of bilinear lookups,
    /// uniform over the cell on the film (so the cells of a pixel make one
    /// grid over it), at most `BOX_SPACINGS` texels apart, at the finest
    /// level where at most `BOX_LOOKUPS` of them cover the cell.
    pub fn cell_box(&self, uv: Vec2, cell: &CellMap) -> Vec3 {
        let base = self.base();
        let size = Vec2::new(base.width as f32, base.height as f32);
        let corner = |s: f32, t: f32| cell.at(s, t) * size;
        let (c00, c10) = (corner(-0.5, -0.5), corner(0.5, -0.5));
        let (c01, c11) = (corner(-0.5, 0.5), corner(0.5, 0.5));
        // The cell's sides, in full-resolution texels.
        let sides_a = [c10 - c00, c11 - c01];
        let sides_b = [c01 - c00, c11 - c10];
        let longest =
            |sides: &[Vec2; 2], r: Vec2| (sides[0] * r).length().max((sides[1] * r).length());
        let (mut level, mut na, mut nb) = (0, 1, 1);
        for (l, img) in self.levels.iter().enumerate() {
            let r = Vec2::new(img.width as f32, img.height as f32) / size;
            let (la, lb) = (longest(&sides_a, r), longest(&sides_b, r));
            if !(la.is_finite() && lb.is_finite()) {
                return base.lookup(uv);
            }
            level = l;
            let fits = BOX_SPACINGS.iter().find_map(|h| {
                let (a, b) = ((la / h).ceil().max(1.0), (lb / h).ceil().max(1.0));
                (a * b <= BOX_LOOKUPS as f32).then_some((a as u32, b as u32))
            });
            if let Some(n) = fits {
                (na, nb) = n;
                break;
            }
        }
        let img = &self.levels[level];
        let mut sum = Vec3::ZERO;
        for j in 0..nb {
            let t = (j as f32 + 0.5) / nb as f32 - 0.5;
            for i in 0..na {
                let s = (i as f32 + 0.5) / na as f32 - 0.5;
                sum += img.lookup(uv + cell.at(s, t));
            }
        }
        sum / (na * nb) as f32
    }

    /// The weighted average at level `l` over the ellipse with conjugate
    /// semi-axes `a`, `b` (in that level's texels), each lengthened to at
    /// least one texel so that the ellipse holds a texel centre.
    fn ewa_level(&self, l: usize, uv: Vec2, a: Vec2, b: Vec2) -> Vec3 {
        let img = &self.levels[l];
        let at_least_one = |v: Vec2| {
            let len = v.length();
            if len < 1.0 && len > 0.0 {
                v / len
            } else {
                v
            }
        };
        let (a, b) = (at_least_one(a), at_least_one(b));
        // Centre in continuous texel coordinates (texel centres at +½).
        let cx = uv.x as f64 * img.width as f64;
        let cy = (1.0 - uv.y as f64) * img.height as f64;
        if !cx.is_finite() || !cy.is_finite() {
            return Vec3::ZERO;
        }
        // The ellipse e(x) = A x² + B x y + C y² ≤ 1 of the conjugate pair.
        let (ea, eb, ec) = (
            a.y * a.y + b.y * b.y,
            -2.0 * (a.x * a.y + b.x * b.y),
            a.x * a.x + b.x * b.x,
        );
        let f = a.x * b.y - a.y * b.x;
        let f2 = f * f;
        if !(f2 > 0.0) {
            return img.lookup(uv);
        }
        let (ea, eb, ec) = (ea / f2, eb / f2, ec / f2);
        let (hx, hy) = (
            (a.x * a.x + b.x * b.x).sqrt(),
            (a.y * a.y + b.y * b.y).sqrt(),
        );
        let (x0, x1) = (
            (cx - 0.5 - hx as f64).ceil(),
            floor_f64(cx - 0.5 + hx as f64),
        );
        let (y0, y1) = (
            (cy - 0.5 - hy as f64).ceil(),
            floor_f64(cy - 0.5 + hy as f64),
        );
        let floor_w = (-EWA_ALPHA).exp();
        let mut sum = Vec3::ZERO;
        let mut wsum = 0.0f32;
        for y in y0 as i64..=y1 as i64 {
            let dy = (y as f64 + 0.5 - cy) as f32;
            for x in x0 as i64..=x1 as i64 {
                let dx = (x as f64 + 0.5 - cx) as f32;
                let r2 = ea * dx * dx + eb * dx * dy + ec * dy * dy;
                if r2 < 1.0 {
                    let w = (-EWA_ALPHA * r2).exp() - floor_w;
                    sum += img.texel(x, y) * w;
                    wsum += w;
                }
            }
        }
        if wsum > 0.0 {
            sum / wsum
        } else {
            img.lookup(uv)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downsampling_an_odd_row_weights_by_area() {
        // 3 texels → 2: [0, 1.5) and [1.5, 3).
        let img = ImageTexture::new(
            3,
            1,
            vec![Vec3::splat(3.0), Vec3::splat(0.0), Vec3::splat(6.0)],
        );
        let m = MipMap::new(img);
        assert_eq!(m.levels.len(), 3);
        assert!((m.levels[1].texels[0] - Vec3::splat(2.0)).length() < 1e-6);
        assert!((m.levels[1].texels[1] - Vec3::splat(4.0)).length() < 1e-6);
        assert!((m.levels[2].texels[0] - Vec3::splat(3.0)).length() < 1e-6);
    }
}
