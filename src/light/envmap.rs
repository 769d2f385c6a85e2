//! An environment map: radiance from every direction, read from a
//! latitude-longitude image with the conventions of Mitsuba 3's `envmap`,
//! and sampled in proportion to its luminance.
//!
//! In the map's own frame +y is up. Image column u ∈ [0, 1) is the azimuth
//! φ = 2πu and image row v ∈ [0, 1] (0 the top row) the polar angle
//! θ = πv, so the direction of (u, v) is (sin φ sin θ, cos θ, −cos φ sin θ):
//! u = 0 looks toward −z and u = ¼ toward +x. Radiance between texels is
//! bilinear: periodic across the columns, whose centres lie at
//! (i + ½)/W, and with the first and last rows' centres on the poles
//! (row j at v = j/(H − 1)).
//!
//! Sampling draws one bilinear patch (between two rows and two columns) in
//! proportion to its brightest corner's luminance times sin θ at its
//! centre, then a point uniformly in it. That density is positive wherever
//! the bilinear radiance is, so the estimate is unbiased; it differs from
//! Mitsuba's exact bilinear warp only in noise.

use super::{luminance, Distribution1D};
use crate::geometry::floor::floor_f32;
use glam::{Mat3, Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentMap {
    width: usize,
    /// At least 2: a single row is read as two equal ones.
    height: usize,
    /// Linear RGB, top row first.
    texels: Vec<Vec3>,
    scale: f32,
    /// The map's frame to the render frame (a rotation) and back.
    to_world: Mat3,
    to_local: Mat3,
    /// Patch rows (H − 1), then the patch columns (W) of each.
    rows: Distribution1D,
    columns: Vec<Option<Distribution1D>>,
    /// The mean of the radiance's luminance over the sphere.
    mean_luminance: f32,
}

impl EnvironmentMap {
    /// The map of `width` × `height` `texels` (top row first; non-negative
    /// and finite), times `scale`, turned by the rotation `to_world`. None
    /// where it emits nothing.
    pub fn new(
        width: usize,
        height: usize,
        mut texels: Vec<Vec3>,
        scale: f32,
        to_world: Mat3,
    ) -> Option<Self> {
        assert_eq!(
            texels.len(),
            width * height,
            "texels of a {width} × {height} map"
        );
        let height = if height == 1 {
            texels.extend_from_within(..);
            2
        } else {
            height
        };
        let lum: Vec<f32> = texels.iter().map(|t| luminance(*t)).collect();
        let patch_rows = height - 1;
        let mut row_weights = Vec::with_capacity(patch_rows);
        let mut columns = Vec::with_capacity(patch_rows);
        let mut integral = 0.0f64;
        for j in 0..patch_rows {
            let sin_theta = (PI * (j as f32 + 0.5) / patch_rows as f32).sin() as f64;
            let (top, bottom) = (&lum[j * width..][..width], &lum[(j + 1) * width..][..width]);
            let weights: Vec<f64> = (0..width)
                .map(|i| {
                    let k = (i + 1) % width;
                    let corners = [top[i], top[k], bottom[i], bottom[k]];
                    // The patch's mean, for the integral: bilinear.
                    integral += corners.iter().map(|&c| c as f64).sum::<f64>() * 0.25 * sin_theta;
                    corners.into_iter().fold(0.0f32, f32::max) as f64 * sin_theta
                })
                .collect();
            row_weights.push(weights.iter().sum::<f64>());
            columns.push(Distribution1D::new(&weights));
        }
        let rows = Distribution1D::new(&row_weights)?;
        // Each patch spans (2π/W)(π/(H − 1)) in (φ, θ); dω = sin θ dθ dφ.
        let patch =
            2.0 * std::f64::consts::PI * std::f64::consts::PI / (width as f64 * patch_rows as f64);
        let mean_luminance = (integral * patch / (4.0 * std::f64::consts::PI)) as f32 * scale;
        Some(EnvironmentMap {
            width,
            height,
            texels,
            scale,
            to_world,
            to_local: to_world.transpose(),
            rows,
            columns,
            mean_luminance,
        })
    }

    /// The mean luminance of its radiance over all directions.
    pub fn mean_luminance(&self) -> f32 {
        self.mean_luminance
    }

    /// Radiance arriving from the direction `d` (render frame).
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        self.radiance_local((self.to_local * d).normalize_or_zero())
    }

    fn radiance_local(&self, d: Vec3) -> Vec3 {
        let uv = direction_to_uv(d);
        let (w, h) = (self.width, self.height);
        let x = uv.x * w as f32 - 0.5;
        let x0 = floor_f32(x);
        let fx = x - x0;
        let i0 = (x0 as i64).rem_euclid(w as i64) as usize;
        let i1 = (i0 + 1) % w;
        let y = uv.y * (h - 1) as f32;
        let j0 = (floor_f32(y).max(0.0) as usize).min(h - 2);
        let fy = (y - j0 as f32).clamp(0.0, 1.0);
        let t = |i: usize, j: usize| self.texels[j * w + i];
        let top = t(i0, j0).lerp(t(i1, j0), fx);
        let bottom = t(i0, j0 + 1).lerp(t(i1, j0 + 1), fx);
        top.lerp(bottom, fy) * self.scale
    }

    /// A direction toward the map drawn from `u` (render frame), its
    /// radiance and solid-angle density; None where the density is 0.
    pub fn sample(&self, u: Vec2) -> Option<(Vec3, Vec3, f32)> {
        let (j, _, uy) = self.rows.sample_remapped(u.y);
        let (i, _, ux) = self.columns[j].as_ref()?.sample_remapped(u.x);
        let patch_rows = (self.height - 1) as f32;
        let uu = (i as f32 + 0.5 + ux) / self.width as f32;
        let uv = Vec2::new(uu - floor_f32(uu), (j as f32 + uy) / patch_rows);
        let local = uv_to_direction(uv);
        // The density where the direction lands, which is also what
        // `pdf` gives it for MIS.
        let pdf = self.pdf_local(local);
        if !(pdf > 0.0) || !pdf.is_finite() {
            return None;
        }
        Some((self.to_world * local, self.radiance_local(local), pdf))
    }

    /// The solid-angle density with which `sample` draws the direction
    /// `d` (render frame).
    pub fn pdf(&self, d: Vec3) -> f32 {
        self.pdf_local((self.to_local * d).normalize_or_zero())
    }

    fn pdf_local(&self, d: Vec3) -> f32 {
        let sin_theta = (d.x * d.x + d.z * d.z).sqrt();
        if !(sin_theta > 0.0) {
            return 0.0;
        }
        let uv = direction_to_uv(d);
        let (w, patch_rows) = (self.width, self.height - 1);
        let i = (floor_f32(uv.x * w as f32 - 0.5) as i64).rem_euclid(w as i64) as usize;
        let j = (floor_f32(uv.y * patch_rows as f32).max(0.0) as usize).min(patch_rows - 1);
        let Some(columns) = &self.columns[j] else {
            return 0.0;
        };
        let pdf_uv = self.rows.pmf(j) * columns.pmf(i) * (w * patch_rows) as f32;
        pdf_uv / (2.0 * PI * PI * sin_theta)
    }
}

/// The map coordinates of the unit direction `d` in its own frame: u in
/// [0, 1), v in [0, 1].
pub fn direction_to_uv(d: Vec3) -> Vec2 {
    let u = d.x.atan2(-d.z) / (2.0 * PI);
    Vec2::new(u - floor_f32(u), d.y.clamp(-1.0, 1.0).acos() / PI)
}

/// The unit direction of map coordinates `uv`.
pub fn uv_to_direction(uv: Vec2) -> Vec3 {
    let (sin_phi, cos_phi) = (2.0 * PI * uv.x).sin_cos();
    let (sin_theta, cos_theta) = (PI * uv.y).sin_cos();
    Vec3::new(sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta)
}
