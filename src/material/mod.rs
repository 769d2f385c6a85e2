//! Materials: BSDFs, microfacets, Fresnel terms and textures.

pub mod bsdf;
pub mod checker;
pub mod fresnel;
pub mod microfacet;
pub mod mipmap;
pub mod texture;

pub use bsdf::{Bsdf, BsdfSample};
pub use mipmap::MipMap;
pub use texture::{ImageTexture, TexCoord, Texture};

use crate::scene::description::TextureFilter;
use glam::Vec3;

/// A material as the render scene keeps it; [`Material::bsdf`] makes the
/// BSDF at a hit (evaluating textures there).
#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    Diffuse { reflectance: Texture },
    Conductor { eta: Vec3, k: Vec3, alpha: f32 },
    Dielectric { eta: f32 },
}

impl Material {
    pub fn bsdf(&self, tc: &TexCoord, images: &[MipMap], filter: TextureFilter) -> Bsdf {
        match self {
            Material::Diffuse { reflectance } => Bsdf::Diffuse {
                reflectance: reflectance.eval_filtered(tc, images, filter),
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
    pub fn albedo(&self, tc: &TexCoord, images: &[MipMap], filter: TextureFilter) -> Vec3 {
        match self {
            Material::Diffuse { reflectance } => reflectance.eval_filtered(tc, images, filter),
            _ => Vec3::ONE,
        }
    }

    /// The texture the material reads, if any.
    pub fn texture(&self) -> Option<&Texture> {
        match self {
            Material::Diffuse { reflectance } => Some(reflectance),
            _ => None,
        }
    }

    pub fn uses_textures(&self) -> bool {
        matches!(self, Material::Diffuse { reflectance } if !matches!(reflectance, Texture::Constant(_)))
    }
}
