//! Fresnel reflectance of dielectric and conducting interfaces.

use glam::Vec3;

/// Unpolarized Fresnel reflectance of a dielectric interface, for the
/// cosine `cos_i` of the incident direction with the normal (negative from
/// the inside) and the relative index `eta` = η_inside / η_outside.
/// Returns (F, cos_t) with cos_t the transmitted cosine magnitude (0 under
/// total internal reflection).
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> (f32, f32) {
    let (cos_i, eta) = if cos_i < 0.0 {
        (-cos_i, 1.0 / eta)
    } else {
        (cos_i, eta)
    };
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return (1.0, 0.0);
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (0.5 * (r_parl * r_parl + r_perp * r_perp), cos_t)
}

/// Unpolarized Fresnel reflectance of a conductor with complex index
/// `eta + i k` (per channel) seen from a medium of index 1, at incident
/// cosine `cos_i` ≥ 0.
#[inline(always)]
pub fn fresnel_conductor(cos_i: f32, eta: Vec3, k: Vec3) -> Vec3 {
    let c = cos_i.clamp(0.0, 1.0);
    Vec3::new(
        conductor_channel(c, eta.x, k.x),
        conductor_channel(c, eta.y, k.y),
        conductor_channel(c, eta.z, k.z),
    )
}

#[inline(always)]
fn conductor_channel(c: f32, n: f32, k: f32) -> f32 {
    // |r_s|² and |r_p|² written with a² + b² = |n̂² − sin²θ| and
    // a = Re √(n̂² − sin²θ), n̂ = n + ik.
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let t = n * n - k * k - s2;
    let a2b2 = (t * t + 4.0 * n * n * k * k).sqrt();
    let a = (0.5 * (a2b2 + t)).max(0.0).sqrt();
    let t1 = a2b2 + c2;
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = a2b2 * c2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    let f = 0.5 * (rs + rp);
    if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dielectric_normal_incidence_and_tir() {
        let (f, ct) = fresnel_dielectric(1.0, 1.5);
        assert!((f - 0.04).abs() < 1e-6);
        assert!((ct - 1.0).abs() < 1e-6);
        // From inside glass beyond the critical angle (41.8°): total reflection.
        let (f, ct) = fresnel_dielectric(-(50f32.to_radians().cos()), 1.5);
        assert_eq!((f, ct), (1.0, 0.0));
        // Grazing incidence reflects everything.
        assert!(fresnel_dielectric(1e-6, 1.5).0 > 0.999);
    }

    #[test]
    fn conductor_reduces_to_dielectric_when_k_is_zero() {
        for deg in [0.0f32, 20.0, 45.0, 70.0, 89.0] {
            let c = deg.to_radians().cos();
            let fc = fresnel_conductor(c, Vec3::splat(1.7), Vec3::ZERO).x;
            let fd = fresnel_dielectric(c, 1.7).0;
            assert!((fc - fd).abs() < 1e-5, "{deg}: {fc} vs {fd}");
        }
        // Normal incidence: ((n−1)² + k²) / ((n+1)² + k²).
        let f = fresnel_conductor(1.0, Vec3::splat(0.2), Vec3::splat(3.9)).x;
        let want = (0.8f32 * 0.8 + 3.9 * 3.9) / (1.2 * 1.2 + 3.9 * 3.9);
        assert!((f - want).abs() < 1e-5);
    }
}
