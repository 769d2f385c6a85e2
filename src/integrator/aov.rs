//! Arbitrary output variables: what the first hit is, not how it is lit.

use crate::geometry::Ray;
use crate::scene::description::IntegratorKind;
use crate::scene::Scene;
use glam::Vec3;

/// The AOV at the first hit of `ray`; black where nothing is hit.
pub fn value(scene: &Scene, ray: &Ray, kind: IntegratorKind) -> Vec3 {
    let Some(si) = scene.intersect(ray) else {
        return Vec3::ZERO;
    };
    match kind {
        IntegratorKind::Normals => si.ns * 0.5 + Vec3::splat(0.5),
        IntegratorKind::Albedo => {
            let m = scene.shapes[si.shape as usize].material as usize;
            scene.materials[m].albedo(si.uv, &scene.images)
        }
        // Distances from the eye, back in scene units (camera rays from a
        // far eye start near the scene, so not their t).
        IntegratorKind::Depth => {
            let d = (si.p.as_dvec3() - scene.camera.eye_f64()).length();
            Vec3::splat((d / scene.frame.scale) as f32)
        }
        IntegratorKind::Uv => Vec3::new(si.uv.x, si.uv.y, 0.0),
        IntegratorKind::Path => Vec3::ZERO,
    }
}
