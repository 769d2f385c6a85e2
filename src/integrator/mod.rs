//! Integrators: the path tracer and the AOVs.

pub mod aov;
pub mod bsdf_lanes;
pub mod light_tracing;
pub mod path;
pub mod wavefront;

use crate::geometry::{Ray, RayDifferential};
use crate::sampling::sampler::Sampler;
use crate::settings::IntegratorKind;
use crate::world::Scene;
use glam::Vec3;

/// Counts a render keeps about its rays, summed over threads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    pub camera: u64,
    pub bounce: u64,
    pub shadow: u64,
    /// Rays of light paths (`light_tracing`): from the light, along its
    /// chain, and to the eye.
    pub light: u64,
}

impl RayCounts {
    pub fn add(&mut self, o: &RayCounts) {
        self.camera += o.camera;
        self.bounce += o.bounce;
        self.shadow += o.shadow;
        self.light += o.light;
    }

    pub fn total(&self) -> u64 {
        self.camera + self.bounce + self.shadow + self.light
    }
}

/// The radiance (or AOV value) carried back along a camera ray, with its
/// differentials when the scene uses them.
pub fn estimate(
    scene: &Scene,
    ray: &Ray,
    rd: Option<&RayDifferential>,
    sampler: &mut Sampler,
    counts: &mut RayCounts,
) -> Vec3 {
    counts.camera += 1;
    match scene.settings.integrator {
        IntegratorKind::Path => path::li(scene, *ray, rd.copied(), sampler, counts),
        kind => aov::value(scene, ray, rd, kind),
    }
}
