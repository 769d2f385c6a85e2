//! Arbitrary output variables: what the first hit is, not how it is lit.

use crate::geometry::{Ray, RayDifferential, SurfaceDifferentials};
use crate::material::TexCoord;
use crate::settings::IntegratorKind;
use crate::world::Scene;
use glam::Vec3;

/// The AOV at the first hit of `ray` (with its differentials `rd` when the
/// scene uses them); black where nothing is hit.
pub fn value(scene: &Scene, ray: &Ray, rd: Option<&RayDifferential>, kind: IntegratorKind) -> Vec3 {
    let Some(si) = scene.intersect(ray) else {
        return Vec3::ZERO;
    };
    let sd = rd.map(|rd| SurfaceDifferentials::at_hit(rd, si.p, si.n, si.dpdu, si.dpdv));
    let material = &scene.materials[scene.shapes[si.shape as usize].material as usize];
    match kind {
        IntegratorKind::Normals => si.ns * 0.5 + Vec3::splat(0.5),
        IntegratorKind::Albedo => {
            let tc = match (&sd, rd) {
                (Some(sd), Some(rd)) => TexCoord::over(si.uv, sd, rd.centre).with_cell(
                    super::path::film_cell(scene.settings.texture_filter, material, ray, rd, &si),
                ),
                _ => TexCoord::point(si.uv),
            };
            material.albedo(&tc, &scene.images, scene.settings.texture_filter)
        }
        // Distances from the eye, back in scene units (camera rays from a
        // far eye start near the scene, so not their t).
        IntegratorKind::Depth => {
            let d = (si.p.as_dvec3() - scene.camera.eye_f64()).length();
            Vec3::splat((d / scene.frame.scale) as f32)
        }
        IntegratorKind::Uv => Vec3::new(si.uv.x, si.uv.y, 0.0),
        // log₂ of the footprint's longer side in the material's texture
        // units (texels, checker squares, else uv units), at the film step
        // the render uses: for an image, the mip level trilinear reads.
        IntegratorKind::Footprint => {
            let Some(sd) = sd else {
                return Vec3::ZERO;
            };
            let size = match material.texture() {
                Some(t) => t.footprint_size(sd.duvdx, sd.duvdy, &scene.images),
                None => sd.duvdx.length().max(sd.duvdy.length()),
            };
            if size > 0.0 && size.is_finite() {
                Vec3::splat(size.log2())
            } else {
                Vec3::ZERO
            }
        }
        IntegratorKind::Path => Vec3::ZERO,
    }
}
