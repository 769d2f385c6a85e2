//! Textures: functions of the surface coordinates (u, v).

use crate::geometry::floor::floor_f64;
use crate::geometry::{CellMap, SurfaceDifferentials};
use crate::material::checker::{checker_cell_average, checker_footprint_average};
use crate::material::mipmap::MipMap;
use crate::settings::TextureFilter;
pub use crate::settings::WrapMode;
use glam::{Vec2, Vec3};

/// Where a texture is looked up: the surface coordinates and, when the ray
/// carried differentials, the footprint's two sides in uv
/// (`geometry::differentials::SurfaceDifferentials`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexCoord {
    pub uv: Vec2,
    pub footprint: Option<(Vec2, Vec2)>,
    /// From `uv` to the centre of the footprint: the sample's film cell
    /// centre (`RayDifferential::centre`) in uv. The checkerboard, whose
    /// filter is the exact average over the footprint, and the `box`
    /// filter's images average about it: the cells tile the pixel, so their
    /// averages make the pixel's. `trilinear` and `ewa` stay about `uv`:
    /// their kernels (mip levels' bilinear texels, EWA's Gaussian) do not
    /// tile, and about a fixed grid of centres their ripple would show as
    /// a bias, where about the samples it averages out.
    pub centre: Vec2,
    /// The film cell's exact map to uv where it is known (a camera ray's
    /// first hit, for the `box` filter); else the `box` filter takes the
    /// footprint about `centre` as the cell's affine map.
    pub cell: Option<CellMap>,
}

impl TexCoord {
    /// At `uv`, filtered over the footprint of differentials `sd`, whose
    /// ray's footprint centre lies `centre` film steps away
    /// (`RayDifferential::centre`).
    pub fn over(uv: Vec2, sd: &SurfaceDifferentials, centre: Vec2) -> Self {
        TexCoord {
            uv,
            footprint: Some((sd.duvdx, sd.duvdy)),
            centre: sd.uv_offset(centre),
            cell: None,
        }
    }

    /// With the film cell's exact map `cell` (`CellMap::through_camera`).
    pub fn with_cell(self, cell: Option<CellMap>) -> Self {
        TexCoord { cell, ..self }
    }

    pub fn point(uv: Vec2) -> Self {
        TexCoord {
            uv,
            footprint: None,
            centre: Vec2::ZERO,
            cell: None,
        }
    }
}

/// An image in linear RGB, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTexture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Vec3>,
    /// Which texel an index beyond the edges reads (every filter reads
    /// texels through `texel`, at every mip level).
    pub wrap: WrapMode,
}

impl ImageTexture {
    /// A repeating image.
    pub fn new(width: u32, height: u32, texels: Vec<Vec3>) -> Self {
        ImageTexture {
            width,
            height,
            texels,
            wrap: WrapMode::Repeat,
        }
    }

    pub(crate) fn texel(&self, x: i64, y: i64) -> Vec3 {
        let x = self.wrap.index(x, self.width);
        let y = self.wrap.index(y, self.height);
        self.texels[y * self.width as usize + x]
    }

    /// Bilinear between texel centres, wrapped at the edges;
    /// (0, 0) is the image's bottom-left corner and (1, 1) its top-right.
    pub fn lookup(&self, uv: Vec2) -> Vec3 {
        let x = uv.x as f64 * self.width as f64 - 0.5;
        let y = (1.0 - uv.y as f64) * self.height as f64 - 0.5;
        if !x.is_finite() || !y.is_finite() {
            return Vec3::ZERO;
        }
        let (x0, y0) = (floor_f64(x), floor_f64(y));
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let a = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), fx);
        let b = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), fx);
        a.lerp(b, fy)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    Constant(Vec3),
    /// Read at uv·scale + offset, as the image below.
    Checkerboard {
        color0: Vec3,
        color1: Vec3,
        scale: Vec2,
        offset: Vec2,
    },
    /// `image` indexes the render scene's image list.
    Image {
        image: u32,
        scale: Vec2,
        offset: Vec2,
    },
}

impl Texture {
    /// The texture at `tc` as `filter` reads it. `none` is the nearest
    /// texel, `bilinear` the four nearest at full resolution (both point
    /// samples, the checker too); `trilinear`, `ewa` and `box` filter over
    /// the footprint when there is one (a ray after a diffuse or rough
    /// bounce has none and is point-sampled bilinearly).
    pub fn eval_filtered(&self, tc: &TexCoord, images: &[MipMap], filter: TextureFilter) -> Vec3 {
        match (self, filter, tc.footprint) {
            (Texture::Constant(c), _, _) => *c,
            (
                Texture::Image {
                    image,
                    scale,
                    offset,
                },
                TextureFilter::None,
                _,
            ) => images[*image as usize].nearest(tc.uv * *scale + *offset),
            (
                Texture::Image {
                    image,
                    scale,
                    offset,
                },
                TextureFilter::Trilinear,
                Some((dx, dy)),
            ) => images[*image as usize].trilinear(
                tc.uv * *scale + *offset,
                dx * *scale,
                dy * *scale,
            ),
            (
                Texture::Image {
                    image,
                    scale,
                    offset,
                },
                TextureFilter::Ewa,
                Some((dx, dy)),
            ) => images[*image as usize].ewa(tc.uv * *scale + *offset, dx * *scale, dy * *scale),
            (
                Texture::Image {
                    image,
                    scale,
                    offset,
                },
                TextureFilter::Box,
                Some((dx, dy)),
            ) => {
                let cell = tc.cell.unwrap_or(CellMap::affine(tc.centre, dx, dy));
                images[*image as usize].cell_box(tc.uv * *scale + *offset, &cell.scaled(*scale))
            }
            (
                Texture::Checkerboard {
                    color0,
                    color1,
                    scale,
                    offset,
                },
                TextureFilter::Trilinear | TextureFilter::Ewa | TextureFilter::Box,
                Some((dx, dy)),
            ) => {
                let w1 = match tc.cell.filter(|_| filter == TextureFilter::Box) {
                    // The cell's exact map, in squares.
                    Some(cell) => {
                        checker_cell_average(tc.uv * *scale + *offset, &cell.scaled(*scale))
                    }
                    None => {
                        // The footprint's parallelogram (±½ of each side
                        // about its centre), in squares.
                        let s = ((tc.uv + tc.centre) * *scale + *offset).as_dvec2();
                        let (a, b) = ((dx * *scale).as_dvec2(), (dy * *scale).as_dvec2());
                        checker_footprint_average(s.into(), a.into(), b.into())
                    }
                };
                color0.lerp(*color1, w1 as f32)
            }
            _ => self.eval(tc.uv, images),
        }
    }

    /// The footprint's longer side in the texture's own units: texels of
    /// the full-resolution image, squares of a checkerboard, uv units for
    /// a constant (the `footprint` AOV is its log₂).
    pub fn footprint_size(&self, duvdx: Vec2, duvdy: Vec2, images: &[MipMap]) -> f32 {
        match self {
            Texture::Constant(_) => duvdx.length().max(duvdy.length()),
            Texture::Checkerboard { scale, .. } => {
                (duvdx * *scale).length().max((duvdy * *scale).length())
            }
            Texture::Image { image, scale, .. } => {
                images[*image as usize].footprint_texels(duvdx * *scale, duvdy * *scale)
            }
        }
    }

    /// The texture at `uv`, point-sampled: bilinear for images.
    pub fn eval(&self, uv: Vec2, images: &[MipMap]) -> Vec3 {
        match self {
            Texture::Constant(c) => *c,
            Texture::Checkerboard {
                color0,
                color1,
                scale,
                offset,
            } => {
                let i = floor_f64(uv.x as f64 * scale.x as f64 + offset.x as f64) as i64;
                let j = floor_f64(uv.y as f64 * scale.y as f64 + offset.y as f64) as i64;
                if (i + j).rem_euclid(2) == 0 {
                    *color0
                } else {
                    *color1
                }
            }
            Texture::Image {
                image,
                scale,
                offset,
            } => images[*image as usize].base().lookup(uv * *scale + *offset),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkerboard_parity() {
        let t = Texture::Checkerboard {
            color0: Vec3::ZERO,
            color1: Vec3::ONE,
            scale: Vec2::new(4.0, 2.0),
            offset: Vec2::ZERO,
        };
        assert_eq!(t.eval(Vec2::new(0.1, 0.1), &[]), Vec3::ZERO);
        assert_eq!(t.eval(Vec2::new(0.3, 0.1), &[]), Vec3::ONE);
        assert_eq!(t.eval(Vec2::new(0.3, 0.6), &[]), Vec3::ZERO);
        assert_eq!(t.eval(Vec2::new(-0.1, 0.1), &[]), Vec3::ONE);
    }

    #[test]
    fn image_orientation_and_wrap() {
        // 2×2: top row red, green; bottom row blue, white.
        let img = ImageTexture::new(2, 2, vec![Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE]);
        // Texel centres: bottom-left is blue, top-right is green.
        assert!((img.lookup(Vec2::new(0.25, 0.25)) - Vec3::Z).length() < 1e-6);
        assert!((img.lookup(Vec2::new(0.75, 0.75)) - Vec3::Y).length() < 1e-6);
        assert!((img.lookup(Vec2::new(1.25, 0.75)) - Vec3::X).length() < 1e-6);
        // Halfway between the two top texels, and wrapping across the edge.
        assert!((img.lookup(Vec2::new(0.5, 0.75)) - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
        assert!((img.lookup(Vec2::new(0.0, 0.75)) - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
    }

    /// Each mode's texel indices, written out for a 3-wide image.
    #[test]
    fn wrap_modes_read_the_texels_mitsuba_reads() {
        let at = |w: WrapMode| (-4..=7).map(|i| w.index(i, 3)).collect::<Vec<_>>();
        // i = -4 … 7.
        assert_eq!(at(WrapMode::Repeat), [2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1]);
        assert_eq!(at(WrapMode::Mirror), [2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0, 1]);
        assert_eq!(at(WrapMode::Clamp), [0, 0, 0, 0, 0, 1, 2, 2, 2, 2, 2, 2]);
        assert_eq!(WrapMode::Mirror.index(-1, 1), 0);
        // The bilinear value at `uv` with each wrap mode: (repeat, mirror,
        // clamp).
        let reads = |texels: Vec<Vec3>, uv: Vec2, want: [f32; 3]| {
            let mut img = ImageTexture::new(texels.len() as u32, 1, texels);
            let modes = [WrapMode::Repeat, WrapMode::Mirror, WrapMode::Clamp];
            for (w, want) in modes.into_iter().zip(want) {
                img.wrap = w;
                let got = img.lookup(uv).x;
                assert!(
                    (got - want).abs() < 1e-5,
                    "{w:?} at {uv}: {got}, not {want}"
                );
            }
        };
        // Across the right edge of a 2×1 image (0 | 1), halfway past the
        // last centre: blended with the texel beyond the edge.
        reads(
            vec![Vec3::ZERO, Vec3::ONE],
            Vec2::new(1.0, 0.5),
            [0.5, 1.0, 1.0],
        );
        // Half an image left of a 3×1 image (0 | ½ | 1), on texel −2's
        // centre: repeat reads texel 1 of the tile before, mirror texel 1
        // of the reflected tile, clamp texel 0.
        let ramp = vec![Vec3::ZERO, Vec3::splat(0.5), Vec3::ONE];
        reads(ramp.clone(), Vec2::new(-0.5, 0.5), [0.5, 0.5, 0.0]);
        // A third of a texel further left: repeat blends texel 0 of the
        // tile before (value 0) into texel 1, mirror texel 2 (value 1).
        reads(ramp, Vec2::new(-0.6, 0.5), [0.35, 0.65, 0.0]);
    }
}
