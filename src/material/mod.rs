//! Materials: BSDFs, microfacets, Fresnel terms and textures.

pub mod bsdf;
pub mod fresnel;
pub mod microfacet;
pub mod texture;

pub use bsdf::{Bsdf, BsdfSample};
pub use texture::{ImageTexture, Texture};

use glam::{Vec2, Vec3};

/// A material as the render scene keeps it; [`Material::bsdf`] makes the
/// BSDF at a hit (evaluating textures there).
#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    Diffuse { reflectance: Texture },
    Conductor { eta: Vec3, k: Vec3, alpha: f32 },
    Dielectric { eta: f32 },
}

impl Material {
    pub fn bsdf(&self, uv: Vec2, images: &[ImageTexture]) -> Bsdf {
        match self {
            Material::Diffuse { reflectance } => Bsdf::Diffuse {
                reflectance: reflectance.eval(uv, images),
            },
            Material::Conductor { eta, k, alpha } => {
                if *alpha == 0.0 {
                    Bsdf::Mirror { eta: *eta, k: *k }
                } else {
                    Bsdf::RoughConductor {
                        eta: *eta,
                        k: *k,
                        alpha: *alpha,
                    }
                }
            }
            Material::Dielectric { eta } => Bsdf::Dielectric { eta: *eta },
        }
    }

    /// The `albedo` AOV: a diffuse surface's reflectance, white otherwise.
    pub fn albedo(&self, uv: Vec2, images: &[ImageTexture]) -> Vec3 {
        match self {
            Material::Diffuse { reflectance } => reflectance.eval(uv, images),
            _ => Vec3::ONE,
        }
    }

    pub fn uses_textures(&self) -> bool {
        matches!(self, Material::Diffuse { reflectance } if !matches!(reflectance, Texture::Constant(_)))
    }
}
