//! What light tracing needs of a scene, and how it aims emission: light
//! paths leave the finite area lights, chosen by power, toward the delta
//! shapes (mirrors and smooth glass), in a direction uniform in the cone
//! of the bounding sphere of one of them, chosen equally, with the
//! mixture's density. `integrator::light_tracing` traces the paths and
//! says which ones the light tracer takes from the path tracer.

use crate::geometry::Frame;
use crate::light::{sample_uniform_sphere, Distribution1D, Light, LightSet};
use crate::sampling::filter::Filter;
use glam::{DVec3, Vec2};
use std::f64::consts::PI;

/// The bounding sphere of a delta shape, which emission is aimed at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub center: DVec3,
    pub radius: f64,
}

/// What light tracing needs of a scene, built once with it: which lights
/// emit light paths and by what power, the delta shapes emission is aimed
/// at, and the film's normalization (`integrator::light_tracing` traces
/// the paths).
#[derive(Clone, Debug, PartialEq)]
pub struct LightTracer {
    /// Indices of the finite area lights in `scene.lights.lights`.
    pub(crate) lights: Vec<usize>,
    /// Chooses among them by power.
    pub(crate) choice: Distribution1D,
    pub(crate) targets: Vec<Target>,
    /// Light paths a sample index has.
    pub paths_per_sample: u32,
    /// The most delta vertices a path the path tracer counts can have
    /// between the first hit and the light (`max_depth` − 2); `None`:
    /// unbounded.
    pub(crate) max_chain: Option<u32>,
    pub(crate) rr_depth: u32,
    pub(crate) filter: Filter,
    /// ∫ over the image of the filter around each column and row
    /// (pixel units): the normalization a pixel's estimate has.
    pub(crate) norm_x: Vec<f64>,
    pub(crate) norm_y: Vec<f64>,
}

/// ∫_{lo}^{hi} of the 1D filter centred at `c`, by Simpson's rule on the
/// filter's support (smooth there).
fn filter_integral(filter: Filter, c: f64, lo: f64, hi: f64) -> f64 {
    let r = filter.margin() as f64 + 0.5;
    let (a, b) = ((c - r).max(lo), (c + r).min(hi));
    if !(b > a) {
        return 0.0;
    }
    if filter == Filter::Box {
        let (a, b) = ((c - 0.5).max(lo), (c + 0.5).min(hi));
        return (b - a).max(0.0);
    }
    let n = 2048;
    let h = (b - a) / n as f64;
    let f = |x: f64| filter.eval_1d((x - c) as f32) as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

impl LightTracer {
    /// The light tracer of a scene whose lights are `lights` and whose
    /// delta shapes (mirrors, smooth glass) have the bounding spheres
    /// `targets`, on a `width` × `height` film with pixel filter `filter`,
    /// `light_paths` light paths per camera sample, `max_depth` and
    /// `rr_depth` as the path tracer has them. None where the class is
    /// empty: no finite area light with power, no delta shape
    /// (`build` also gives none where the scene asks for none).
    pub fn new(
        lights: &LightSet,
        mut targets: Vec<Target>,
        (width, height): (u32, u32),
        filter: Filter,
        light_paths: f64,
        (max_depth, rr_depth): (i32, u32),
    ) -> Option<LightTracer> {
        let emitters: Vec<usize> = (0..lights.lights.len())
            .filter(|&i| {
                matches!(
                    lights.lights[i],
                    Light::Sphere { .. } | Light::Disk { .. } | Light::Triangles { .. }
                ) && lights.lights[i].power() > 0.0
            })
            .collect();
        let weights: Vec<f64> = emitters.iter().map(|&i| lights.lights[i].power()).collect();
        let choice = Distribution1D::new(&weights)?;
        if targets.is_empty() {
            return None;
        }
        // A little larger, so that rounding in the sampled direction never
        // puts a direction that meets the shape outside its cone.
        for t in &mut targets {
            t.radius = t.radius * (1.0 + 1e-3) + 1e-6 * t.center.abs().max_element();
        }
        let norm = |n: u32| -> Vec<f64> {
            (0..n)
                .map(|i| filter_integral(filter, i as f64 + 0.5, 0.0, n as f64))
                .collect()
        };
        let paths = (light_paths * width as f64 * height as f64)
            .round()
            .max(1.0);
        Some(LightTracer {
            lights: emitters,
            choice,
            targets,
            paths_per_sample: paths.min(u32::MAX as f64) as u32,
            max_chain: (max_depth >= 0).then(|| max_depth as u32 - 2),
            rr_depth,
            filter,
            norm_x: norm(width),
            norm_y: norm(height),
        })
    }

    /// How many shapes emission is aimed at.
    pub fn targets(&self) -> usize {
        self.targets.len()
    }

    /// The density (solid angle) with which `sample_direction` picks `d`
    /// from `p`.
    pub(crate) fn direction_pdf(&self, p: DVec3, d: DVec3) -> f64 {
        let mut pdf = 0.0;
        for t in &self.targets {
            let f = t.center - p;
            let dc2 = f.length_squared();
            let r2 = t.radius * t.radius;
            if dc2 <= r2 {
                pdf += 1.0 / (4.0 * PI);
                continue;
            }
            let sin2 = r2 / dc2;
            if d.dot(f) > 0.0 && d.cross(f).length_squared() <= sin2 * dc2 {
                let omc = sin2 / (1.0 + (1.0 - sin2).max(0.0).sqrt());
                pdf += 1.0 / (2.0 * PI * omc);
            }
        }
        pdf / self.targets.len() as f64
    }

    /// A direction from `p` toward one of the targets, chosen by `u`.
    pub(crate) fn sample_direction(&self, p: DVec3, u: f32, u2: Vec2) -> DVec3 {
        let n = self.targets.len();
        let k = ((u * n as f32) as usize).min(n - 1);
        let t = &self.targets[k];
        let f = t.center - p;
        let dc2 = f.length_squared();
        let r2 = t.radius * t.radius;
        if dc2 <= r2 {
            return sample_uniform_sphere(u2).as_dvec3();
        }
        let sin2 = r2 / dc2;
        let omc = sin2 / (1.0 + (1.0 - sin2).max(0.0).sqrt());
        let om = u2.x as f64 * omc;
        let sin_t = (om * (2.0 - om)).max(0.0).sqrt();
        let phi = 2.0 * PI * u2.y as f64;
        let axis = f / dc2.sqrt();
        let frame = Frame::from_normal(axis.as_vec3());
        let local = DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), 1.0 - om);
        (frame.s.as_dvec3() * local.x + frame.t.as_dvec3() * local.y + axis * local.z).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_integrals() {
        // The box integrates to one pixel anywhere; the Gaussian to its
        // full integral inside and to less at the border, where half of
        // its support lies outside.
        assert_eq!(filter_integral(Filter::Box, 3.5, 0.0, 8.0), 1.0);
        let g = Filter::Gaussian;
        let full = filter_integral(g, 4.5, 0.0, 9.0);
        // σ = 0.5, shifted down by e^-8 over [-2, 2]: √(2π)·σ·erf(2√2) − 4e^-8.
        let expected = (2.0 * PI).sqrt() * 0.5 * 0.999_936_657_516_333_8 - 4.0 * (-8.0f64).exp();
        assert!((full - expected).abs() < 1e-6, "{full} vs {expected}");
        let edge = filter_integral(g, 0.5, 0.0, 9.0);
        assert!(edge < full && edge > 0.5 * full);
    }
}
