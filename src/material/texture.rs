//! Textures: functions of the surface coordinates (u, v).

use glam::{Vec2, Vec3};

/// An image in linear RGB, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTexture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Vec3>,
}

impl ImageTexture {
    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.rem_euclid(self.height as i64) as usize;
        self.texels[y * self.width as usize + x]
    }

    /// Bilinear between texel centres, repeating at the edges;
    /// (0, 0) is the image's bottom-left corner and (1, 1) its top-right.
    pub fn lookup(&self, uv: Vec2) -> Vec3 {
        let x = uv.x as f64 * self.width as f64 - 0.5;
        let y = (1.0 - uv.y as f64) * self.height as f64 - 0.5;
        if !x.is_finite() || !y.is_finite() {
            return Vec3::ZERO;
        }
        let (x0, y0) = (x.floor(), y.floor());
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
    Checkerboard {
        color0: Vec3,
        color1: Vec3,
        scale: Vec2,
    },
    /// `image` indexes the render scene's image list.
    Image {
        image: u32,
        scale: Vec2,
    },
}

impl Texture {
    pub fn eval(&self, uv: Vec2, images: &[ImageTexture]) -> Vec3 {
        match self {
            Texture::Constant(c) => *c,
            Texture::Checkerboard {
                color0,
                color1,
                scale,
            } => {
                let i = (uv.x as f64 * scale.x as f64).floor() as i64;
                let j = (uv.y as f64 * scale.y as f64).floor() as i64;
                if (i + j).rem_euclid(2) == 0 {
                    *color0
                } else {
                    *color1
                }
            }
            Texture::Image { image, scale } => images[*image as usize].lookup(uv * *scale),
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
        };
        assert_eq!(t.eval(Vec2::new(0.1, 0.1), &[]), Vec3::ZERO);
        assert_eq!(t.eval(Vec2::new(0.3, 0.1), &[]), Vec3::ONE);
        assert_eq!(t.eval(Vec2::new(0.3, 0.6), &[]), Vec3::ZERO);
        assert_eq!(t.eval(Vec2::new(-0.1, 0.1), &[]), Vec3::ONE);
    }

    #[test]
    fn image_orientation_and_wrap() {
        // 2×2: top row red, green; bottom row blue, white.
        let img = ImageTexture {
            width: 2,
            height: 2,
            texels: vec![Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE],
        };
        // Texel centres: bottom-left is blue, top-right is green.
        assert!((img.lookup(Vec2::new(0.25, 0.25)) - Vec3::Z).length() < 1e-6);
        assert!((img.lookup(Vec2::new(0.75, 0.75)) - Vec3::Y).length() < 1e-6);
        assert!((img.lookup(Vec2::new(1.25, 0.75)) - Vec3::X).length() < 1e-6);
        // Halfway between the two top texels, and wrapping across the edge.
        assert!((img.lookup(Vec2::new(0.5, 0.75)) - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
        assert!((img.lookup(Vec2::new(0.0, 0.75)) - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
    }
}
