//! The perspective (pinhole) camera.

use crate::geometry::Ray;
use crate::scene::description::FovAxis;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// Half extents of the image plane at distance 1.
    tan_half: Vec2,
    width: u32,
    height: u32,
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
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        Camera {
            eye,
            forward,
            right,
            up,
            tan_half: Vec2::new(half_extents.0 as f32, half_extents.1 as f32),
            width,
            height,
        }
    }

    /// The ray through film position `film` in pixels: x to the right from
    /// the left edge, y down from the top edge (row 0 is the top row).
    pub fn generate_ray(&self, film: Vec2) -> Ray {
        let ndc_x = 2.0 * film.x / self.width as f32 - 1.0;
        let ndc_y = 1.0 - 2.0 * film.y / self.height as f32;
        let d = self.forward
            + self.right * (ndc_x * self.tan_half.x)
            + self.up * (ndc_y * self.tan_half.y);
        Ray::new(self.eye, d.normalize(), f32::INFINITY)
    }

    pub fn forward(&self) -> Vec3 {
        self.forward
    }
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
}
