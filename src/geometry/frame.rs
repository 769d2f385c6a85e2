//! Orthonormal frames for shading.

use glam::Vec3;

/// An orthonormal basis (s, t, n); local coordinates have n = +z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// A frame around unit `n` (Duff et al. 2017, branchless and continuous
    /// except at n.z = -0).
    #[inline(always)]
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    /// A frame around unit `n` whose s axis follows `dpdu` where it can.
    pub fn from_normal_and_tangent(n: Vec3, dpdu: Vec3) -> Self {
        let s = dpdu - n * n.dot(dpdu);
        let len = s.length();
        if !(len > 1e-12 * dpdu.length().max(1e-30)) || !len.is_finite() {
            return Self::from_normal(n);
        }
        let s = s / len;
        Frame {
            s,
            t: n.cross(s),
            n,
        }
    }

    #[inline(always)]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    #[inline(always)]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal_and_right_handed() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.4, 0.866).normalize(),
            Vec3::new(1e-8, 0.0, -1.0).normalize(),
        ] {
            let f = Frame::from_normal(n);
            assert!((f.s.length() - 1.0).abs() < 1e-5);
            assert!((f.t.length() - 1.0).abs() < 1e-5);
            assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5);
            assert!((f.s.cross(f.t) - n).length() < 1e-5, "{n:?}");
            let v = Vec3::new(0.2, -0.7, 0.4);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
        }
    }

    /// Mitsuba's shading frame: s is ∂p/∂u less its part along the
    /// shading normal, normalized; t = n × s; with no ∂p/∂u (a sphere's
    /// pole) the normal's own frame, which is Mitsuba's coordinate_system.
    #[test]
    fn a_tangent_frame_follows_dpdu_in_the_shading_plane() {
        let n = Vec3::new(0.3, -0.4, 0.866).normalize();
        for dpdu in [
            Vec3::new(2.0, 0.5, -1.0),
            Vec3::new(0.0, -3.0, 0.1),
            n * 3.0 + Vec3::new(0.0, 0.2, 0.0),
        ] {
            let f = Frame::from_normal_and_tangent(n, dpdu);
            let in_plane = dpdu - n * n.dot(dpdu);
            assert!((f.s.length() - 1.0).abs() < 1e-5, "{dpdu}");
            assert!(f.s.dot(n).abs() < 1e-5, "{dpdu}");
            assert!(
                f.s.cross(in_plane).length() < 1e-4 * in_plane.length(),
                "{dpdu}"
            );
            assert!(f.s.dot(dpdu) > 0.0, "{dpdu}");
            assert!((f.t - n.cross(f.s)).length() < 1e-6, "{dpdu}");
            assert_eq!(f.n, n);
        }
        assert_eq!(
            Frame::from_normal_and_tangent(n, Vec3::ZERO),
            Frame::from_normal(n)
        );
    }
}
