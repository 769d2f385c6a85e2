//! The perspective (pinhole) camera.

use crate::geometry::floor::floor_f32;
use crate::geometry::{CameraCell, Ray, RayDifferential};
use crate::settings::FovAxis;
use glam::{DVec2, DVec3, Vec2, Vec3};

/// Camera rays are made in f64 and, when the eye is far from the scene,
/// start where they enter the scene's bounding sphere rather than at the
/// eye: an f32 origin 1e6 scene sizes away would be uncertain by 6% of the
/// scene, and an f32 direction by 6e-8 radians, which a telephoto view of a
/// far scene resolves. Nothing lies before that sphere, so the image is the
/// same.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// The eye, rounded to f32.
    pub eye: Vec3,
    eye64: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    /// Half extents of the image plane at distance 1.
    tan_half: DVec2,
    /// The unnormalized direction through film position (0, 0), and its
    /// change per pixel right and down: a direction is two multiply-adds
    /// from these, where the film position in NDC took two divisions.
    corner: DVec3,
    per_pixel_x: DVec3,
    per_pixel_y: DVec3,
    width: u32,
    height: u32,
    /// The scene's bounding sphere, if the eye is far enough outside it
    /// for rays to start on it.
    entry: Option<SceneEntry>,
    /// Near and far clipping distances along `forward`, if the scene has
    /// them: a ray starts on the near plane and ends on the far one.
    clip: Option<(f64, f64)>,
}

/// What the entry distance needs of the scene's bounding sphere (centre
/// c, radius r), computed once per camera.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SceneEntry {
    /// eye − c.
    f: DVec3,
    r2: f64,
    /// (|f| − r)(|f| + r): |f|² − r² without cancellation.
    cc: f64,
    /// A quarter radius: rays start that far before the sphere.
    margin: f64,
}

/// Half extents (x, y) of the image plane at unit distance for a full
/// field of view `fov_deg` along `axis` (Mitsuba's `fov_axis` meaning).
pub fn image_plane_half_extents(
    fov_deg: f64,
    axis: FovAxis,
    width: u32,
    height: u32,
) -> (f64, f64) {
    let t = (fov_deg.to_radians() * 0.5).tan();
    let (w, h) = (width as f64, height as f64);
    let axis = match axis {
        FovAxis::Smaller if w <= h => FovAxis::X,
        FovAxis::Smaller => FovAxis::Y,
        FovAxis::Larger if w >= h => FovAxis::X,
        FovAxis::Larger => FovAxis::Y,
        a => a,
    };
    match axis {
        FovAxis::X => (t, t * h / w),
        FovAxis::Y => (t * w / h, t),
        _ => {
            let diag = (w * w + h * h).sqrt();
            (t * w / diag, t * h / diag)
        }
    }
}

impl Camera {
    /// `eye`, `forward` (unit) and `up` are in the render frame.
    pub fn new(
        eye: Vec3,
        forward: Vec3,
        up: Vec3,
        half_extents: (f64, f64),
        width: u32,
        height: u32,
    ) -> Self {
        Self::new_f64(
            eye.as_dvec3(),
            forward.as_dvec3(),
            up.as_dvec3(),
            half_extents,
            width,
            height,
        )
    }

    /// As [`Camera::new`], from f64 vectors.
    pub fn new_f64(
        eye: DVec3,
        forward: DVec3,
        up: DVec3,
        half_extents: (f64, f64),
        width: u32,
        height: u32,
    ) -> Self {
        let forward = forward.normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        let (tx, ty) = half_extents;
        Camera {
            corner: forward - right * tx + up * ty,
            per_pixel_x: right * (2.0 * tx / width as f64),
            per_pixel_y: up * (-2.0 * ty / height as f64),
            eye: eye.as_vec3(),
            eye64: eye,
            forward,
            right,
            up,
            tan_half: DVec2::new(half_extents.0, half_extents.1),
            width,
            height,
            entry: None,
            clip: None,
        }
    }

    /// Clip to distances [`near`, `far`] along the view direction, as
    /// Mitsuba's perspective camera does.
    pub fn with_clip(mut self, clip: Option<(f64, f64)>) -> Self {
        self.clip = clip;
        self
    }

    /// Let rays from an eye outside the sphere (`center`, `radius`), which
    /// holds all of the scene's geometry, start where they enter it.
    pub fn with_scene_sphere(mut self, center: DVec3, radius: f64) -> Self {
        if radius > 0.0 && radius.is_finite() && center.is_finite() {
            let (r, f) = (radius, self.eye64 - center);
            let dist2 = f.length_squared();
            // Only for an eye well outside: near the scene, f32 is precise.
            if dist2 > 16.0 * r * r {
                self.entry = Some(SceneEntry {
                    f,
                    r2: r * r,
                    cc: (dist2.sqrt() - r) * (dist2.sqrt() + r),
                    margin: 0.25 * r,
                });
            }
        }
        self
    }

    /// The eye in f64.
    pub fn eye_f64(&self) -> DVec3 {
        self.eye64
    }

    /// The ray through film position `film` in pixels: x to the right from
    /// the left edge, y down from the top edge (row 0 is the top row).
    pub fn generate_ray(&self, film: Vec2) -> Ray {
        let (origin, d, _, t_max, _) = self.ray_f64(film);
        Ray::new(origin.as_vec3(), d.as_vec3(), t_max)
    }

    /// `generate_ray` for each of `films` or, with `step`,
    /// `generate_ray_differential`: the same bits, in loops over the
    /// films that the compiler vectorizes (a camera ray's f64 divisions and
    /// square root are most of its time, and one at a time their latency
    /// is not hidden).
    #[inline(always)]
    pub fn generate_rays<const N: usize>(
        &self,
        films: &[Vec2; N],
        step: Option<Vec2>,
    ) -> [(Ray, Option<RayDifferential>); N] {
        if self.entry.is_some() || self.clip.is_some() {
            // Rays start on the scene's sphere or the near plane: one at a
            // time (a far eye and clipping are rare, and their origins need
            // a branch a lane).
            return films.map(|film| match step {
                Some(step) => {
                    let (ray, rd) = self.generate_ray_differential(film, step);
                    (ray, Some(rd))
                }
                None => (self.generate_ray(film), None),
            });
        }
        // Without a scene sphere every ray starts at the eye: shift 0.
        let ray = |d: DVec3| Ray::new(self.eye64.as_vec3(), d.as_vec3(), f32::INFINITY);
        let (d, inv_len) = self.directions(films);
        match step {
            None => std::array::from_fn(|l| (ray(d[l]), None)),
            Some(step) => std::array::from_fn(|l| {
                let (dx, dy) = self.offset_directions(d[l], inv_len[l], step);
                let eye = self.eye64.as_vec3();
                (
                    ray(d[l]),
                    Some(RayDifferential {
                        rx_origin: eye,
                        rx_direction: dx.as_vec3(),
                        ry_origin: eye,
                        ry_direction: dy.as_vec3(),
                        centre: cell_centre(films[l], step),
                        camera: Some(self.camera_cell(inv_len[l], step, 0.0)),
                    }),
                )
            }),
        }
    }

    /// `direction` of each of `films` and 1 / the length of its
    /// unnormalized direction, one component to an array so that the loop
    /// vectorizes.
    #[inline(always)]
    fn directions<const N: usize>(&self, films: &[Vec2; N]) -> ([DVec3; N], [f64; N]) {
        let (mut x, mut y, mut z, mut inv) = ([0.0f64; N], [0.0f64; N], [0.0f64; N], [0.0f64; N]);
        for l in 0..N {
            let (d, inv_len) = self.direction_and_inv_len(films[l]);
            (x[l], y[l], z[l], inv[l]) = (d.x, d.y, d.z, inv_len);
        }
        (std::array::from_fn(|l| DVec3::new(x[l], y[l], z[l])), inv)
    }

    /// The unit direction through `film` and 1 / the length of the
    /// unnormalized one it is made from.
    #[inline(always)]
    fn direction_and_inv_len(&self, film: Vec2) -> (DVec3, f64) {
        let v = self.corner + self.per_pixel_x * film.x as f64 + self.per_pixel_y * film.y as f64;
        let inv_len = 1.0 / v.length();
        (v * inv_len, inv_len)
    }

    /// The unit directions through `film + (step, 0)` and `film + (0,
    /// step)`, to first order in `step`, from the unit direction `d`
    /// through `film` (`inv_len` as [`direction_and_inv_len`] gives it):
    /// `d + step·(p − d(d·p))/|v|` for each per-pixel change `p` of the
    /// unnormalized direction `v`. Their error is second order in the
    /// step, a relative error of the order of the step (a pixel's angle
    /// over √spp) in a footprint that is itself first order; and they cost
    /// a few multiply-adds where normalizing two more directions took two
    /// f64 square roots and divisions a ray.
    #[inline(always)]
    fn offset_directions(&self, d: DVec3, inv_len: f64, step: Vec2) -> (DVec3, DVec3) {
        let along = |p: DVec3, s: f32| d + (p - d * d.dot(p)) * (s as f64 * inv_len);
        (
            along(self.per_pixel_x, step.x),
            along(self.per_pixel_y, step.y),
        )
    }

    /// The changes of a ray's direction per film step that keep it the
    /// exact ray through the film (`CameraCell`), for the ray whose
    /// unnormalized direction has 1 / length `inv_len`, `shift` from the eye.
    #[inline(always)]
    fn camera_cell(&self, inv_len: f64, step: Vec2, shift: f64) -> CameraCell {
        CameraCell {
            dx: (self.per_pixel_x * (step.x as f64 * inv_len)).as_vec3(),
            dy: (self.per_pixel_y * (step.y as f64 * inv_len)).as_vec3(),
            shift: shift as f32,
        }
    }

    /// The ray through `film` and, for its two offset rays, the rays
    /// through `film + (step, 0)` and `film + (0, step)` (one step right
    /// and one down). The offset rays start as far from the eye along
    /// their directions as the main ray does, so all three come from the
    /// eye.
    pub fn generate_ray_differential(&self, film: Vec2, step: Vec2) -> (Ray, RayDifferential) {
        let (origin, d, shift, t_max, inv_len) = self.ray_f64(film);
        let (dx, dy) = self.offset_directions(d, inv_len, step);
        let from_eye = |d: DVec3| (self.eye64 + d * shift).as_vec3();
        (
            Ray::new(origin.as_vec3(), d.as_vec3(), t_max),
            RayDifferential {
                rx_origin: from_eye(dx),
                rx_direction: dx.as_vec3(),
                ry_origin: from_eye(dy),
                ry_direction: dy.as_vec3(),
                centre: cell_centre(film, step),
                camera: Some(self.camera_cell(inv_len, step, shift)),
            },
        )
    }

    /// Origin, direction, the distance from the eye to the origin, the
    /// ray's length from there, and `direction_and_inv_len`'s 1 / length.
    fn ray_f64(&self, film: Vec2) -> (DVec3, DVec3, f64, f32, f64) {
        let (d, inv_len) = self.direction_and_inv_len(film);
        let mut shift = 0.0;
        let mut origin = self.eye64;
        if let Some(e) = &self.entry {
            let b = e.f.dot(d);
            let disc = e.r2 - (e.f - d * b).length_squared();
            if b < 0.0 && disc > 0.0 {
                // The entry distance, without cancellation, less a margin
                // that stays outside the sphere.
                let t_in = e.cc / (-b + disc.sqrt());
                shift = (t_in - e.margin).max(0.0);
                origin = self.eye64 + d * shift;
            }
        }
        let mut t_max = f32::INFINITY;
        if let Some((near, far)) = self.clip {
            // Distances along the view direction become distances along
            // the ray by 1 / cos.
            let inv_cos = 1.0 / d.dot(self.forward);
            let t_near = near * inv_cos;
            if t_near > shift {
                shift = t_near;
                origin = self.eye64 + d * shift;
            }
            t_max = ((far * inv_cos - shift).max(0.0)) as f32;
        }
        (origin, d, shift, t_max, inv_len)
    }

    /// Where world point `p` appears on the film: its film position (as
    /// `generate_ray` takes it), the cosine between the direction to it and
    /// the optical axis, and the distance from the eye. None behind the
    /// eye or outside the image.
    pub fn project(&self, p: Vec3) -> Option<(Vec2, f64, f64)> {
        let v = p.as_dvec3() - self.eye64;
        let z = v.dot(self.forward);
        if !(z > 0.0) || self.clip.is_some_and(|(near, far)| z < near || z > far) {
            return None;
        }
        let ndc_x = v.dot(self.right) / (z * self.tan_half.x);
        let ndc_y = v.dot(self.up) / (z * self.tan_half.y);
        let fx = (ndc_x + 1.0) * 0.5 * self.width as f64;
        let fy = (1.0 - ndc_y) * 0.5 * self.height as f64;
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.width as f64 && fy < self.height as f64) {
            return None;
        }
        let dist = v.length();
        Some((Vec2::new(fx as f32, fy as f32), z / dist, dist))
    }

    /// The area of one pixel on the image plane at distance 1.
    pub fn pixel_area(&self) -> f64 {
        (2.0 * self.tan_half.x / self.width as f64) * (2.0 * self.tan_half.y / self.height as f64)
    }

    pub fn forward(&self) -> Vec3 {
        self.forward.as_vec3()
    }
}

/// The centre of the film cell that `film` lies in, from `film`, in
/// steps: cells of `step` pixels tile each pixel from its corner (the
/// steps divide 1). A sample uniform in its pixel has its texture averaged
/// over its cell's footprint there, which on a locally affine surface is
/// the cell's average exactly, so the pixel's average of them is the
/// pixel's average for any spp; where the samples fill the cells one each
/// (Sobol' at a power-of-two spp, `build::differential_step`) it
/// is that without any variance from the texture.
#[inline(always)]
pub fn cell_centre(film: Vec2, step: Vec2) -> Vec2 {
    let inside = Vec2::new(film.x - floor_f32(film.x), film.y - floor_f32(film.y));
    let offset = |x: f32, s: f32| (floor_f32(x / s) + 0.5) - x / s;
    Vec2::new(offset(inside.x, step.x), offset(inside.y, step.y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fov_axis_picks_the_extent() {
        let t = (30f64).to_radians().tan(); // fov 60
        let close =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12;
        assert!(close(
            image_plane_half_extents(60.0, FovAxis::X, 200, 100),
            (t, t / 2.0)
        ));
        assert!(close(
            image_plane_half_extents(60.0, FovAxis::Y, 200, 100),
            (2.0 * t, t)
        ));
        assert!(close(
            image_plane_half_extents(60.0, FovAxis::Smaller, 200, 100),
            (2.0 * t, t)
        ));
        assert!(close(
            image_plane_half_extents(60.0, FovAxis::Larger, 200, 100),
            (t, t / 2.0)
        ));
        assert!(close(
            image_plane_half_extents(60.0, FovAxis::Smaller, 100, 200),
            (t, 2.0 * t)
        ));
        let d = (200f64 * 200.0 + 100.0 * 100.0).sqrt();
        assert!(close(
            image_plane_half_extents(60.0, FovAxis::Diagonal, 200, 100),
            (t * 200.0 / d, t * 100.0 / d)
        ));
    }

    #[test]
    fn world_x_is_right_and_y_is_up() {
        // eye on +z looking at the origin, up +y: +x on the right, +y on top.
        let cam = Camera::new(
            Vec3::new(0.0, 0.0, 5.0),
            -Vec3::Z,
            Vec3::Y,
            (0.5, 0.5),
            100,
            100,
        );
        let right = cam.generate_ray(Vec2::new(99.0, 50.0));
        let top = cam.generate_ray(Vec2::new(50.0, 1.0));
        assert!(right.direction.x > 0.4 * right.direction.length());
        assert!(top.direction.y > 0.4 * top.direction.length());
        let centre = cam.generate_ray(Vec2::new(50.0, 50.0));
        assert!((centre.direction - -Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn clipped_rays_run_from_the_near_plane_to_the_far_one() {
        let eye = Vec3::new(0.5, -1.0, 2.0);
        let fwd = Vec3::new(0.2, 0.1, -1.0).normalize();
        let cam = Camera::new(eye, fwd, Vec3::Y, (0.6, 0.45), 64, 48).with_clip(Some((2.0, 5.0)));
        for film in [Vec2::ZERO, Vec2::new(64.0, 48.0), Vec2::new(31.5, 7.25)] {
            let r = cam.generate_ray(film);
            let along = |p: Vec3| (p - eye).dot(fwd);
            assert!((along(r.origin) - 2.0).abs() < 1e-5, "{}", along(r.origin));
            let end = r.origin + r.direction * r.t_max;
            assert!((along(end) - 5.0).abs() < 1e-5, "{}", along(end));
            // The lanes give the same rays.
            let lanes = cam.generate_rays(&[film; 8], None);
            assert_eq!(bits(&lanes[3]), bits(&(r, None)));
        }
        // What lies before the near plane or past the far one projects nowhere.
        assert!(cam.project(eye + fwd * 1.5).is_none());
        assert!(cam.project(eye + fwd * 5.5).is_none());
        assert!(cam.project(eye + fwd * 3.0).is_some());
    }

    /// The offset rays' directions are those through the offset film
    /// positions to second order in the step: their error falls fourfold
    /// when the step halves, and is a small part of the step itself.
    #[test]
    fn offset_directions_are_the_offset_rays_to_second_order() {
        let cam = Camera::new(
            Vec3::new(0.3, -1.7, 5.0),
            Vec3::new(0.1, 0.2, -1.0).normalize(),
            Vec3::Y,
            (0.9, 0.6),
            320,
            240,
        );
        for film in [Vec2::ZERO, Vec2::new(320.0, 240.0), Vec2::new(40.5, 200.25)] {
            let (d, inv_len) = cam.direction_and_inv_len(film);
            let errors = [8.0f32, 4.0, 2.0].map(|step| {
                let (dx, dy) = cam.offset_directions(d, inv_len, Vec2::splat(step));
                let ex = cam.direction_and_inv_len(film + Vec2::new(step, 0.0)).0;
                let ey = cam.direction_and_inv_len(film + Vec2::new(0.0, step)).0;
                // Against the exact offsets' own size.
                let size = (ex - d).length().min((ey - d).length());
                assert!(size > 1e-3, "{size}");
                ((dx - ex).length().max((dy - ey).length()), size)
            });
            for w in errors.windows(2) {
                let ratio = w[0].0 / w[1].0;
                assert!((3.5..4.5).contains(&ratio), "film {film}: {errors:?}");
            }
            // Eight pixels' step is already within 5% of its offset.
            assert!(errors[0].0 < 0.05 * errors[0].1, "film {film}: {errors:?}");
        }
    }

    /// Bits of a ray and its differentials, for exact comparison (NaN
    /// included).
    fn bits(r: &(Ray, Option<RayDifferential>)) -> Vec<u32> {
        let v = |v: Vec3| v.to_array().map(f32::to_bits);
        let mut out = [v(r.0.origin), v(r.0.direction)].concat();
        out.push(r.0.t_max.to_bits());
        if let Some(rd) = &r.1 {
            for x in [rd.rx_origin, rd.rx_direction, rd.ry_origin, rd.ry_direction] {
                out.extend(v(x));
            }
        }
        out
    }

    #[test]
    fn camera_rays_in_lanes_are_the_rays_one_at_a_time() {
        let mut state = 0x1234_5678_9abc_def0u64;
        let mut next = || {
            state = crate::sampling::sampler::mix64(state.wrapping_add(0x9e37_79b9_7f4a_7c15));
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let near = Camera::new(
            Vec3::new(0.3, -1.7, 5.0),
            Vec3::new(0.1, 0.2, -1.0).normalize(),
            Vec3::Y,
            (0.41, 0.3),
            320,
            240,
        );
        // An eye 1e7 away from a unit scene: rays start on its sphere.
        let far = Camera::new_f64(
            DVec3::new(1e7, 3.0, -2.0),
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::Y,
            (1e-7, 1e-7),
            64,
            48,
        )
        .with_scene_sphere(DVec3::ZERO, 1.0);
        assert!(far.entry.is_some() && near.entry.is_none());
        let mut checked = 0;
        for cam in [&near, &far] {
            for round in 0..200 {
                let (w, h) = (cam.width as f32, cam.height as f32);
                let films: [Vec2; 8] = std::array::from_fn(|l| match (round + l) % 5 {
                    // Corners and edges of the film as well as inside it.
                    0 => Vec2::ZERO,
                    1 => Vec2::new(w, h),
                    _ => Vec2::new(next() * w, next() * h),
                });
                for step in [None, Some(Vec2::new(0.5, 0.25)), Some(Vec2::splat(1e-3))] {
                    let lanes = cam.generate_rays(&films, step);
                    for (film, got) in films.iter().zip(&lanes) {
                        let want = match step {
                            Some(s) => {
                                let (ray, rd) = cam.generate_ray_differential(*film, s);
                                (ray, Some(rd))
                            }
                            None => (cam.generate_ray(*film), None),
                        };
                        assert_eq!(bits(got), bits(&want), "film {film}, step {step:?}");
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 2 * 200 * 3 * 8);
    }
}
