//! BSDFs: the density integrates to the probability of a sample, sampled
//! densities equal `pdf()`, sample weights equal eval/pdf, reciprocity,
//! energy at most 1, and the sampled distribution matches eval; an
//! anisotropic BSDF turned by 90° is the one with its alphas swapped.

use glam::{Vec2, Vec3};
use limn::geometry::Frame;
use limn::light::sample_uniform_sphere;
use limn::material::microfacet::{Microfacet, MicrofacetKind};
use limn::material::plastic::PlasticCoating;
use limn::material::Bsdf;
use limn::sampling::sampler::Sampler;
use std::f32::consts::PI;

/// A plastic coating for the life of the test process.
fn coating(
    eta: f32,
    nonlinear: bool,
    rho: Vec3,
    rough: Option<(MicrofacetKind, f32)>,
) -> &'static PlasticCoating {
    let mean = (rho.x + rho.y + rho.z) / 3.0;
    let m = rough.map(|(k, a)| Microfacet::new(k, a));
    Box::leak(Box::new(PlasticCoating::new(
        eta,
        Vec3::ONE,
        nonlinear,
        mean,
        m,
    )))
}

fn smooth_bsdfs() -> Vec<(&'static str, Bsdf<'static>)> {
    let rho = Vec3::new(0.8, 0.3, 0.1);
    vec![
        (
            "rough plastic beckmann 0.1",
            Bsdf::Plastic {
                rho,
                coating: coating(1.49, false, rho, Some((MicrofacetKind::Beckmann, 0.1))),
            },
        ),
        (
            "rough plastic ggx 0.4 nonlinear",
            Bsdf::Plastic {
                rho,
                coating: coating(1.9, true, rho, Some((MicrofacetKind::Ggx, 0.4))),
            },
        ),
        (
            "rough beckmann gold 0.3",
            Bsdf::BeckmannConductor {
                eta: Vec3::new(0.143, 0.374, 1.442),
                k: Vec3::new(3.983, 2.385, 1.603),
                alpha_u: 0.3,
                alpha_v: 0.3,
                tint: Vec3::ONE,
            },
        ),
        (
            "rough beckmann 0.05",
            Bsdf::BeckmannConductor {
                eta: Vec3::splat(1.5),
                k: Vec3::splat(3.0),
                alpha_u: 0.05,
                alpha_v: 0.05,
                tint: Vec3::ONE,
            },
        ),
        (
            "diffuse",
            Bsdf::Diffuse {
                reflectance: Vec3::new(0.8, 0.5, 0.2),
            },
        ),
        (
            "rough gold 0.3",
            Bsdf::RoughConductor {
                eta: Vec3::new(0.143, 0.374, 1.442),
                k: Vec3::new(3.983, 2.385, 1.603),
                alpha_u: 0.3,
                alpha_v: 0.3,
                tint: Vec3::ONE,
            },
        ),
        (
            "rough alu 0.05",
            Bsdf::RoughConductor {
                eta: Vec3::new(1.657, 0.880, 0.521),
                k: Vec3::new(9.224, 6.270, 4.837),
                alpha_u: 0.05,
                alpha_v: 0.05,
                tint: Vec3::ONE,
            },
        ),
        (
            "rough gold 0.3 tinted",
            Bsdf::RoughConductor {
                eta: Vec3::new(0.143, 0.374, 1.442),
                k: Vec3::new(3.983, 2.385, 1.603),
                alpha_u: 0.3,
                alpha_v: 0.3,
                tint: Vec3::new(0.9, 0.5, 0.2),
            },
        ),
        (
            "rough beckmann 0.2 tinted",
            Bsdf::BeckmannConductor {
                eta: Vec3::splat(1.5),
                k: Vec3::splat(3.0),
                alpha_u: 0.2,
                alpha_v: 0.2,
                tint: Vec3::new(0.3, 0.6, 1.0),
            },
        ),
        (
            "rough alu anisotropic 0.05 × 0.4",
            Bsdf::RoughConductor {
                eta: Vec3::new(1.657, 0.880, 0.521),
                k: Vec3::new(9.224, 6.270, 4.837),
                alpha_u: 0.05,
                alpha_v: 0.4,
                tint: Vec3::ONE,
            },
        ),
        (
            "rough gold anisotropic 0.4 × 0.05 tinted",
            Bsdf::RoughConductor {
                eta: Vec3::new(0.143, 0.374, 1.442),
                k: Vec3::new(3.983, 2.385, 1.603),
                alpha_u: 0.4,
                alpha_v: 0.05,
                tint: Vec3::new(0.9, 0.5, 0.2),
            },
        ),
        (
            "rough beckmann anisotropic 0.05 × 0.4",
            Bsdf::BeckmannConductor {
                eta: Vec3::splat(1.5),
                k: Vec3::splat(3.0),
                alpha_u: 0.05,
                alpha_v: 0.4,
                tint: Vec3::ONE,
            },
        ),
        (
            "rough beckmann gold anisotropic 0.3 × 0.1",
            Bsdf::BeckmannConductor {
                eta: Vec3::new(0.143, 0.374, 1.442),
                k: Vec3::new(3.983, 2.385, 1.603),
                alpha_u: 0.3,
                alpha_v: 0.1,
                tint: Vec3::ONE,
            },
        ),
        (
            "rough 0.8",
            Bsdf::RoughConductor {
                eta: Vec3::splat(1.5),
                k: Vec3::splat(3.0),
                alpha_u: 0.8,
                alpha_v: 0.8,
                tint: Vec3::ONE,
            },
        ),
    ]
}

fn wos() -> Vec<Vec3> {
    vec![
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.5, 0.1, 0.8).normalize(),
        Vec3::new(-0.9, 0.3, 0.15).normalize(),
        // Mostly along t, where an anisotropic surface has its other alpha.
        Vec3::new(-0.15, 0.8, 0.45).normalize(),
        Vec3::new(0.3, -0.2, -0.9).normalize(), // from below: two-sided
    ]
}

#[test]
fn pdf_integrates_to_sampling_probability() {
    for (name, b) in smooth_bsdfs() {
        for wo in wos() {
            let n = 400_000;
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for i in 0..n {
                let mut sm = Sampler::new(1, i, 0, 0);
                let wi = sample_uniform_sphere(sm.next_2d());
                let v = (b.pdf(wo, wi) * 4.0 * PI) as f64;
                s += v;
                s2 += v * v;
            }
            let mean = s / n as f64;
            let se = ((s2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
            // The probability that sample() succeeds.
            let m = 100_000;
            let ok = (0..m)
                .filter(|&i| {
                    let mut sm = Sampler::new(2, i, 0, 0);
                    b.sample(wo, sm.next_2d()).is_some()
                })
                .count() as f64
                / m as f64;
            let se_ok = (ok * (1.0 - ok) / m as f64).sqrt();
            assert!(mean <= 1.0 + 4.0 * se, "{name} {wo:?}: ∫pdf = {mean}");
            assert!(
                (mean - ok).abs() < 4.0 * (se + se_ok) + 1e-3,
                "{name} {wo:?}: ∫pdf {mean} ± {se} vs P(sample) {ok}"
            );
        }
    }
}

#[test]
fn samples_report_pdf_and_weight_consistently() {
    for (name, b) in smooth_bsdfs() {
        for wo in wos() {
            for i in 0..2000 {
                let mut sm = Sampler::new(3, i, 0, 0);
                let Some(s) = b.sample(wo, sm.next_2d()) else {
                    continue;
                };
                let pdf = b.pdf(wo, s.wi);
                assert!(
                    (pdf - s.pdf).abs() <= 1e-3 * pdf.max(1e-3),
                    "{name}: pdf {pdf} vs {}",
                    s.pdf
                );
                let w = b.eval(wo, s.wi) / s.pdf;
                assert!(
                    (w - s.weight).abs().max_element() <= 2e-3 * w.max_element().max(1e-2),
                    "{name}: weight {w:?} vs {:?}",
                    s.weight
                );
                assert!(s.wi.z * wo.z > 0.0, "{name}: reflection stays on wo's side");
                assert!((s.wi.length() - 1.0).abs() < 1e-4);
            }
        }
    }
}

#[test]
fn reciprocity() {
    for (name, b) in smooth_bsdfs() {
        for i in 0..500 {
            let mut sm = Sampler::new(4, i, 0, 0);
            let a = sample_uniform_sphere(sm.next_2d());
            let c = sample_uniform_sphere(sm.next_2d());
            if a.z * c.z <= 0.0 || a.z.abs() < 1e-3 || c.z.abs() < 1e-3 {
                continue;
            }
            let f1 = b.eval(a, c) / c.z.abs();
            let f2 = b.eval(c, a) / a.z.abs();
            assert!(
                (f1 - f2).abs().max_element() <= 1e-3 * f1.max_element().max(1e-3),
                "{name}: {f1:?} vs {f2:?}"
            );
        }
    }
}

#[test]
fn energy_at_most_one() {
    for (name, b) in smooth_bsdfs() {
        for wo in wos() {
            let n = 50_000;
            let mut sum = Vec3::ZERO;
            for i in 0..n {
                let mut sm = Sampler::new(5, i, 0, 0);
                if let Some(s) = b.sample(wo, sm.next_2d()) {
                    sum += s.weight;
                }
            }
            let albedo = sum / n as f32;
            assert!(
                albedo.max_element() <= 1.0 + 1e-2,
                "{name} {wo:?}: albedo {albedo:?}"
            );
        }
    }
    // A white diffuse surface reflects everything.
    let b = Bsdf::Diffuse {
        reflectance: Vec3::ONE,
    };
    let wo = Vec3::new(0.2, 0.3, 0.9).normalize();
    let total: f32 = (0..10_000)
        .map(|i| {
            let mut sm = Sampler::new(6, i, 0, 0);
            b.sample(wo, sm.next_2d()).unwrap().weight.x
        })
        .sum();
    assert!((total / 10_000.0 - 1.0).abs() < 1e-5);
}

#[test]
fn sampled_distribution_matches_eval() {
    // E_sample[g · weight] = ∫ g f cos dω (by uniform sphere sampling), for a
    // lopsided test function g, so a sampler that puts directions in the
    // wrong place fails even when pdf() agrees with it.
    let g = |w: Vec3| (1.0 + w.x).powi(2) * (1.2 - w.y);
    for (name, b) in smooth_bsdfs() {
        for wo in wos() {
            let n = 300_000u32;
            let (mut a, mut a2, mut c, mut c2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for i in 0..n {
                let mut sm = Sampler::new(8, i, 0, 0);
                if let Some(s) = b.sample(wo, sm.next_2d()) {
                    let v = (g(s.wi) * s.weight.x) as f64;
                    a += v;
                    a2 += v * v;
                }
                let wi = sample_uniform_sphere(Sampler::new(9, i, 0, 0).next_2d());
                let v = (g(wi) * b.eval(wo, wi).x * 4.0 * PI) as f64;
                c += v;
                c2 += v * v;
            }
            let nf = n as f64;
            let (ma, mc) = (a / nf, c / nf);
            let se = ((a2 / nf - ma * ma).max(0.0) / nf).sqrt()
                + ((c2 / nf - mc * mc).max(0.0) / nf).sqrt();
            assert!(
                (ma - mc).abs() < 4.5 * se + 1e-4,
                "{name} {wo:?}: sampled {ma} vs integrated {mc} (± {se})"
            );
        }
    }
}

#[test]
fn dielectric_sampling_splits_by_fresnel_and_conserves_energy() {
    let b = Bsdf::Dielectric { eta: 1.5 };
    let wo = Vec3::new(0.6, 0.0, 0.8);
    let n = 100_000;
    let mut reflected = 0;
    for i in 0..n {
        let mut sm = Sampler::new(10, i, 0, 0);
        let s = b.sample(wo, sm.next_2d()).unwrap();
        assert!(s.delta);
        if s.wi.z > 0.0 {
            reflected += 1;
            assert!((s.wi - Vec3::new(-0.6, 0.0, 0.8)).length() < 1e-6);
        } else {
            // Snell: sin θt = sin θi / η, radiance scaled by 1/η².
            assert!((s.wi.x + 0.6 / 1.5).abs() < 1e-5);
            assert!((s.weight.x - 1.0 / 2.25).abs() < 1e-6);
            assert!((s.eta - 1.5).abs() < 1e-6);
        }
    }
    let f = limn::material::fresnel::fresnel_dielectric(0.8, 1.5).0;
    let frac = reflected as f32 / n as f32;
    assert!((frac - f).abs() < 4.0 * (f * (1.0 - f) / n as f32).sqrt());
    // From inside beyond the critical angle: always reflected.
    let inside = Vec3::new(0.8, 0.0, -0.6);
    for i in 0..100 {
        let mut sm = Sampler::new(11, i, 0, 0);
        assert!(b.sample(inside, sm.next_2d()).unwrap().wi.z < 0.0);
    }
    let _ = Vec2::ZERO;
}

/// Turning an anisotropic BSDF's tangent by 90° about the normal (s onto
/// t) is swapping its α_u and α_v: the values and densities between
/// world directions are the same in the turned frame with the alphas
/// swapped, and not the same with them kept.
#[test]
fn turning_the_tangent_by_90_degrees_swaps_alpha_u_and_alpha_v() {
    let n = Vec3::new(0.2, 0.9, -0.3).normalize();
    let dpdu = Vec3::new(1.0, 0.1, 0.4);
    let frame = Frame::from_normal_and_tangent(n, dpdu);
    let turned = Frame::from_normal_and_tangent(n, n.cross(dpdu));
    let (eta, k) = (
        Vec3::new(1.657, 0.880, 0.521),
        Vec3::new(9.224, 6.270, 4.837),
    );
    type Make = fn(Vec3, Vec3, f32, f32) -> Bsdf<'static>;
    let kinds: [(&str, Make); 2] = [
        ("ggx", |eta, k, alpha_u, alpha_v| Bsdf::RoughConductor {
            eta,
            k,
            alpha_u,
            alpha_v,
            tint: Vec3::ONE,
        }),
        ("beckmann", |eta, k, alpha_u, alpha_v| {
            Bsdf::BeckmannConductor {
                eta,
                k,
                alpha_u,
                alpha_v,
                tint: Vec3::ONE,
            }
        }),
    ];
    for (name, make) in kinds {
        for (au, av) in [(0.05, 0.4), (0.3, 0.12)] {
            let b = make(eta, k, au, av);
            let swapped = make(eta, k, av, au);
            let mut kept_differs = 0;
            for i in 0..4000 {
                let mut sm = Sampler::new(12, i, 0, 0);
                let mut upper = || {
                    let w = sample_uniform_sphere(sm.next_2d());
                    if w.dot(n) < 0.0 {
                        -w
                    } else {
                        w
                    }
                };
                let (wo, wi) = (upper(), upper());
                let (lo, li) = (frame.to_local(wo), frame.to_local(wi));
                let (to, ti) = (turned.to_local(wo), turned.to_local(wi));
                let f = b.eval(lo, li);
                let g = swapped.eval(to, ti);
                assert!(
                    (f - g).abs().max_element() <= 1e-3 * f.max_element().max(1e-3),
                    "{name} {au} × {av}: {f} vs {g}"
                );
                let (p, q) = (b.pdf(lo, li), swapped.pdf(to, ti));
                assert!(
                    (p - q).abs() <= 1e-3 * p.max(1e-3),
                    "{name} {au} × {av}: pdf {p} vs {q}"
                );
                let kept = b.eval(to, ti);
                kept_differs += ((kept - f).abs().max_element() > 0.1 * f.max_element()) as u32;
            }
            assert!(kept_differs > 400, "{name} {au} × {av}: {kept_differs}");
        }
    }
}
