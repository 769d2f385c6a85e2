//! Materials: BSDFs, microfacets, Fresnel terms and textures.

pub mod bsdf;
pub mod checker;
pub mod fresnel;
pub mod microfacet;
pub mod mipmap;
pub mod plastic;
pub mod texture;

pub use bsdf::{Bsdf, BsdfSample};
pub use mipmap::MipMap;
pub use texture::{ImageTexture, TexCoord, Texture};

use crate::settings::TextureFilter;
use glam::Vec3;
use microfacet::MicrofacetKind;
use plastic::PlasticCoating;

/// A material as the render scene keeps it; [`Material::bsdf`] makes the
/// BSDF at a hit (evaluating textures there).
#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    Diffuse {
        reflectance: Texture,
    },
    /// A mirror where `alpha_u` and `alpha_v` are both 0, else rough with
    /// both > 0 (along the shading frame's s and t axes).
    Conductor {
        eta: Vec3,
        k: Vec3,
        alpha_u: f32,
        alpha_v: f32,
        distribution: MicrofacetKind,
        /// Multiplies the Fresnel reflectance (Mitsuba's
        /// `specular_reflectance`).
        tint: Vec3,
    },
    Dielectric {
        eta: f32,
    },
    Plastic {
        reflectance: Texture,
        coating: Box<PlasticCoating>,
    },
}

impl Material {
    pub fn bsdf(&self, tc: &TexCoord, images: &[MipMap], filter: TextureFilter) -> Bsdf<'_> {
        match self {
            Material::Diffuse { reflectance } => Bsdf::Diffuse {
                reflectance: reflectance.eval_filtered(tc, images, filter),
            },
            Material::Conductor {
                eta,
                k,
                alpha_u,
                alpha_v,
                distribution,
                tint,
            } => {
                let (eta, k, alpha_u, alpha_v, tint) = (*eta, *k, *alpha_u, *alpha_v, *tint);
                if self.is_mirror() {
                    Bsdf::Mirror { eta, k, tint }
                } else if *distribution == MicrofacetKind::Beckmann {
                    Bsdf::BeckmannConductor {
                        eta,
                        k,
                        alpha_u,
                        alpha_v,
                        tint,
                    }
                } else {
                    Bsdf::RoughConductor {
                        eta,
                        k,
                        alpha_u,
                        alpha_v,
                        tint,
                    }
                }
            }
            Material::Dielectric { eta } => Bsdf::Dielectric { eta: *eta },
            Material::Plastic {
                reflectance,
                coating,
            } => Bsdf::Plastic {
                rho: reflectance.eval_filtered(tc, images, filter),
                coating,
            },
        }
    }

    /// The `albedo` AOV: a diffuse surface's (or plastic base's)
    /// reflectance, white otherwise.
    pub fn albedo(&self, tc: &TexCoord, images: &[MipMap], filter: TextureFilter) -> Vec3 {
        match self {
            Material::Diffuse { reflectance } | Material::Plastic { reflectance, .. } => {
                reflectance.eval_filtered(tc, images, filter)
            }
            _ => Vec3::ONE,
        }
    }

    /// The texture the material reads, if any.
    pub fn texture(&self) -> Option<&Texture> {
        match self {
            Material::Diffuse { reflectance } | Material::Plastic { reflectance, .. } => {
                Some(reflectance)
            }
            _ => None,
        }
    }

    /// Whether its BSDF is a delta as a whole (a mirror, smooth glass):
    /// the vertices light tracing passes through.
    pub fn is_delta(&self) -> bool {
        match self {
            Material::Dielectric { .. } => true,
            Material::Conductor { .. } => self.is_mirror(),
            Material::Diffuse { .. } | Material::Plastic { .. } => false,
        }
    }

    /// Whether a sample of its BSDF may be a delta (a mirror, glass, a
    /// smooth plastic's coating): there ray differentials go on, and need
    /// the surface's partials.
    pub fn may_sample_delta(&self) -> bool {
        match self {
            Material::Diffuse { .. } => false,
            Material::Conductor { .. } => self.is_mirror(),
            Material::Dielectric { .. } => true,
            Material::Plastic { coating, .. } => coating.rough.is_none(),
        }
    }

    /// A smooth conductor.
    pub fn is_mirror(&self) -> bool {
        matches!(self, Material::Conductor { alpha_u, alpha_v, .. } if *alpha_u == 0.0 && *alpha_v == 0.0)
    }

    /// Whether its BSDF changes when turned about the normal
    /// (`Bsdf::is_anisotropic`): then hits need ∂p/∂u for the shading
    /// frame.
    pub fn is_anisotropic(&self) -> bool {
        matches!(self, Material::Conductor { alpha_u, alpha_v, .. } if alpha_u != alpha_v)
    }

    pub fn uses_textures(&self) -> bool {
        self.texture()
            .is_some_and(|t| !matches!(t, Texture::Constant(_)))
    }
}
