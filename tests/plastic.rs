//! Plastic and the Beckmann distribution: limn's values against Mitsuba's
//! own on fixed direction pairs (tests/data/mitsuba-bsdf-values.csv, from
//! scripts/mitsuba/bsdf_values.py), and the physics the models rest on,
//! each against an independent computation: energy conservation of the
//! smooth coating, the rough coating's tables in the smooth limit, the
//! Beckmann distribution's normalization and masking, erf and erfinv, and
//! the Gauss–Legendre rule.

use glam::Vec3;
use limn::light::sample_uniform_sphere;
use limn::material::fresnel::fresnel_dielectric;
use limn::material::microfacet::{erf, erfinv, Beckmann, Microfacet, MicrofacetKind};
use limn::material::plastic::{
    fresnel_diffuse_reflectance, gauss_legendre, PlasticCoating, RoughCoating,
};
use limn::material::Bsdf;
use limn::sampling::sampler::Sampler;
use std::f32::consts::PI;

const RHO: Vec3 = Vec3::new(0.8, 0.3, 0.1);
/// Mitsuba's default exterior index, "air".
const AIR: f32 = 1.000277;

/// The configurations of scripts/mitsuba/bsdf_values.py, as limn BSDFs.
fn config(name: &str) -> Bsdf<'static> {
    let mean = (RHO.x + RHO.y + RHO.z) / 3.0;
    let plastic = |ior: f32, nonlinear: bool, rough: Option<(MicrofacetKind, f32)>| {
        let c = PlasticCoating::new(
            ior / AIR,
            Vec3::ONE,
            nonlinear,
            mean,
            rough.map(|(k, a)| Microfacet::new(k, a)),
        );
        Bsdf::Plastic {
            rho: RHO,
            coating: Box::leak(Box::new(c)),
        }
    };
    use MicrofacetKind::*;
    match name {
        "plastic-1.49" => plastic(1.49, false, None),
        "plastic-1.9-nonlinear" => plastic(1.9, true, None),
        "roughplastic-beckmann-0.1" => plastic(1.49, false, Some((Beckmann, 0.1))),
        "roughplastic-beckmann-0.5" => plastic(1.5, false, Some((Beckmann, 0.5))),
        "roughplastic-ggx-0.3-nonlinear" => plastic(1.7, true, Some((Ggx, 0.3))),
        "roughconductor-beckmann-0.2" => Bsdf::BeckmannConductor {
            eta: Vec3::new(0.2, 0.9, 1.1),
            k: Vec3::new(3.9, 2.4, 1.6),
            alpha_u: 0.2,
            alpha_v: 0.2,
            tint: Vec3::ONE,
        },
        _ => panic!("unknown configuration {name} in the data file"),
    }
}

/// The largest relative difference between limn's eval and pdf and
/// Mitsuba's over the data file's rows for `name` (relative to the value,
/// with a floor for values near zero), given a change to limn's BSDF.
fn worst_difference(name: &str, change: impl Fn(Vec3) -> Vec3) -> f32 {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/mitsuba-bsdf-values.csv"
    );
    let text = std::fs::read_to_string(path).expect("the Mitsuba BSDF values");
    let bsdf = config(name);
    let mut worst = 0.0f32;
    let mut rows = 0;
    for line in text.lines().skip(2) {
        let mut f = line.split(',');
        if f.next() != Some(name) {
            continue;
        }
        let v: Vec<f32> = f.map(|x| x.parse().unwrap()).collect();
        let (wo, wi) = (Vec3::new(v[0], v[1], v[2]), Vec3::new(v[3], v[4], v[5]));
        let (want, want_pdf) = (Vec3::new(v[6], v[7], v[8]), v[9]);
        let got = change(bsdf.eval(wo, wi));
        let got_pdf = bsdf.pdf(wo, wi);
        let rel = |a: f32, b: f32| (a - b).abs() / b.abs().max(1e-3);
        for c in 0..3 {
            worst = worst.max(rel(got[c], want[c]));
        }
        worst = worst.max(rel(got_pdf, want_pdf));
        rows += 1;
    }
    assert_eq!(rows, 75, "{name}: rows in the data file");
    worst
}

const CONFIGS: [&str; 6] = [
    "plastic-1.49",
    "plastic-1.9-nonlinear",
    "roughplastic-beckmann-0.1",
    "roughplastic-beckmann-0.5",
    "roughplastic-ggx-0.3-nonlinear",
    "roughconductor-beckmann-0.2",
];

/// How close limn must be to Mitsuba. Mitsuba computes in f32 with its
/// own erf, erfinv and quadrature sums: 1.4e-5 at worst is what that
/// leaves (1e-4 allowed). limn draws GGX's visible normals by another
/// exact map, so a GGX coating's tables are another quadrature of the same
/// integrals: 8e-4 at worst (2e-3 allowed).
fn tolerance(name: &str) -> f32 {
    if name.contains("ggx") {
        2e-3
    } else {
        1e-4
    }
}

#[test]
fn eval_and_pdf_are_mitsubas() {
    for name in CONFIGS {
        let d = worst_difference(name, |v| v);
        eprintln!("{name}: worst relative difference {d:.2e}");
        assert!(d < tolerance(name), "{name}: worst relative difference {d}");
    }
}

#[test]
fn the_comparison_with_mitsuba_catches_a_small_change() {
    // 1% for GGX, 0.1% for the rest.
    for name in CONFIGS {
        let change = if name.contains("ggx") { 1.01 } else { 1.001 };
        let d = worst_difference(name, |v| v * change);
        assert!(d > tolerance(name), "{name}: × {change} passed ({d})");
    }
}

/// E[weight] of `b`'s samples from `wo`: its albedo, delta lobes included.
fn sampled_albedo(b: &Bsdf, wo: Vec3, n: u32, seed: u64) -> (Vec3, f32) {
    let (mut s, mut s2) = (Vec3::ZERO, 0.0f64);
    for i in 0..n {
        let mut sm = Sampler::new(seed, i, 0, 0);
        if let Some(x) = b.sample(wo, sm.next_2d()) {
            s += x.weight;
            s2 += (x.weight.x as f64).powi(2);
        }
    }
    let m = s / n as f32;
    let var = (s2 / n as f64 - (m.x as f64).powi(2)).max(0.0);
    (m, (var / n as f64).sqrt() as f32)
}

#[test]
fn a_white_smooth_plastic_reflects_everything() {
    // The coating reflects F(θo); the rest enters, and of what the base
    // scatters back up, 1 − R_int leaves each time, so a white base
    // returns all of it: albedo F + (1 − F) = 1, to the accuracy of the
    // R_int fit (0.1% for these indices).
    for eta in [1.33f32, 1.49, 1.9] {
        let c = PlasticCoating::new(eta, Vec3::ONE, false, 1.0, None);
        let b = Bsdf::Plastic {
            rho: Vec3::ONE,
            coating: &c,
        };
        for wo in [
            Vec3::Z,
            Vec3::new(0.6, 0.0, 0.8),
            Vec3::new(-0.95, 0.1, 0.2).normalize(),
        ] {
            let (a, se) = sampled_albedo(&b, wo, 200_000, 21);
            assert!(
                (a.x - 1.0).abs() < 4.0 * se + 3e-3,
                "η {eta}, {wo:?}: albedo {} ± {se}",
                a.x
            );
        }
    }
}

#[test]
fn smooth_plastic_samples_its_mirror_lobe_by_fresnel_and_its_base_by_eval() {
    // E[weight] = F(θo) (the delta lobe) + ∫ f cos dω (the base, by
    // uniform sphere sampling of eval), with ρ coloured and nonlinear.
    let c = PlasticCoating::new(1.6, Vec3::new(1.0, 0.9, 0.8), true, 0.4, None);
    let b = Bsdf::Plastic {
        rho: RHO,
        coating: &c,
    };
    let wo = Vec3::new(0.5, 0.2, 0.6).normalize();
    let (a, se) = sampled_albedo(&b, wo, 400_000, 22);
    let n = 400_000;
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for i in 0..n {
        let wi = sample_uniform_sphere(Sampler::new(23, i, 0, 0).next_2d());
        let v = (b.eval(wo, wi).x * 4.0 * PI) as f64;
        s += v;
        s2 += v * v;
    }
    let m = s / n as f64;
    let se2 = ((s2 / n as f64 - m * m) / n as f64).sqrt();
    let f = fresnel_dielectric(wo.z, 1.6).0;
    let want = f as f64 + m;
    assert!(
        (a.x as f64 - want).abs() < 4.0 * (se as f64 + se2),
        "sampled {} vs F + ∫eval {want}",
        a.x
    );
    // The mirror lobe's samples are deltas in the mirror direction.
    let mut deltas = 0;
    for i in 0..10_000 {
        let s = b.sample(wo, Sampler::new(24, i, 0, 0).next_2d()).unwrap();
        if s.delta {
            deltas += 1;
            assert!((s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
        }
    }
    assert!(deltas > 0 && deltas < 10_000);
}

/// 2∫₀¹ F(μ) μ dμ by Simpson's rule on a fine grid, for relative index
/// `eta` seen from the side the normal points to.
fn hemispherical_fresnel(eta: f32) -> f32 {
    let n = 20_000;
    let h = 1.0 / n as f64;
    let g = |mu: f64| fresnel_dielectric(mu as f32, eta).0 as f64 * mu;
    let mut s = g(0.0) + g(1.0);
    for i in 1..n {
        s += g(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    (2.0 * s * h / 3.0) as f32
}

#[test]
fn the_diffuse_fresnel_fits_match_the_integral() {
    for eta in [1.2f32, 1.33, 1.49, 1.7, 2.0] {
        // From inside (η⁻¹): Egan and Hilgeman, within 0.6% below η = 2.
        let inside = fresnel_diffuse_reflectance(1.0 / eta);
        let want = hemispherical_fresnel(1.0 / eta);
        assert!(
            (inside - want).abs() < 6e-3 * want,
            "η {eta} inside: fit {inside} vs {want}"
        );
        // From outside: d'Eon and Irving, within 0.2%.
        let outside = fresnel_diffuse_reflectance(eta);
        let want = hemispherical_fresnel(eta);
        assert!(
            (outside - want).abs() < 2e-3 * want + 1e-4,
            "η {eta} outside: fit {outside} vs {want}"
        );
    }
}

#[test]
fn a_nearly_smooth_rough_coating_has_the_smooth_coatings_numbers() {
    for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
        let eta = 1.5;
        let m = Microfacet::new(kind, 1e-3);
        let r = RoughCoating::new(m, eta);
        for mu in [0.2f32, 0.5, 0.8, 1.0] {
            let t = r.transmittance_at(mu);
            let want = 1.0 - fresnel_dielectric(mu, eta).0;
            assert!((t - want).abs() < 2e-3, "{kind:?} μ {mu}: {t} vs {want}");
        }
        // Its internal reflectance is the hemispherical average from
        // inside as Mitsuba takes it: 2 × the mean of F(μ)μ over the 64
        // cosines i/63 (which is 1.4% below the integral).
        let c = PlasticCoating::new(eta, Vec3::ONE, false, 0.5, Some(m));
        let want = 2.0
            * (0..64)
                .map(|i| {
                    let mu = (i as f32 / 63.0).max(1e-6);
                    fresnel_dielectric(mu, 1.0 / eta).0 * mu
                })
                .sum::<f32>()
            / 64.0;
        assert!(
            (c.internal_reflectance - want).abs() < 5e-3,
            "{kind:?}: R_int {} vs {want}",
            c.internal_reflectance
        );
    }
}

/// ∫ over the upper hemisphere of `f`, by the midpoint rule in (θ, φ)
/// (fine in θ, for peaks about the normal).
fn hemisphere_integral(f: impl Fn(Vec3) -> f64) -> f64 {
    let (nt, np) = (20_000, 16);
    let dt = std::f64::consts::FRAC_PI_2 / nt as f64;
    let mut s = 0.0;
    for i in 0..nt {
        let t = (i as f64 + 0.5) * dt;
        let (r, z) = t.sin_cos();
        for j in 0..np {
            let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / np as f64;
            let v = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
            s += f(v) * r;
        }
    }
    s * dt * 2.0 * std::f64::consts::PI / np as f64
}

#[test]
fn beckmann_projected_area_is_one_and_its_masking_is_smiths() {
    for alpha in [0.05f32, 0.3, 1.0] {
        let b = Beckmann { alpha };
        // The microfacets' projected area is the surface's.
        let area = hemisphere_integral(|m| b.d(m) as f64 * m.z as f64);
        assert!((area - 1.0).abs() < 5e-3, "α {alpha}: ∫D cos = {area}");
        // The rational G1 against Smith's exact Beckmann masking,
        // 2 / (1 + erf a + e^(−a²)/(a√π)), a = 1/(α tan θ).
        for theta in [0.3f64, 0.8, 1.2, 1.45] {
            let v = Vec3::new(theta.sin() as f32, 0.0, theta.cos() as f32);
            let a = 1.0 / (alpha as f64 * theta.tan());
            let exact =
                2.0 / (1.0 + erf_f64(a) + (-a * a).exp() / (a * std::f64::consts::PI.sqrt()));
            let g = b.g1(v, Vec3::Z) as f64;
            assert!(
                (g - exact).abs() < 4e-3 * exact,
                "α {alpha} θ {theta}: {g} vs {exact}"
            );
        }
    }
}

/// erf by its Taylor series (|x| ≤ 3, in f64: converges to 1e-15).
fn erf_f64(x: f64) -> f64 {
    if x.abs() > 5.0 {
        return x.signum();
    }
    let mut term = x;
    let mut sum = x;
    for n in 1..200 {
        term *= -x * x / n as f64;
        sum += term / (2 * n + 1) as f64;
    }
    sum * 2.0 / std::f64::consts::PI.sqrt()
}

#[test]
fn erf_and_erfinv_are_the_functions() {
    for i in -300..=300 {
        let x = i as f32 / 100.0;
        let want = erf_f64(x as f64) as f32;
        assert!(
            (erf(x) - want).abs() < 3e-7,
            "erf({x}) = {} vs {want}",
            erf(x)
        );
    }
    for i in -999..=999 {
        let y = i as f32 / 1000.0;
        let x = erfinv(y);
        let back = erf_f64(x as f64) as f32;
        assert!((back - y).abs() < 2e-6, "erf(erfinv({y})) = {back}");
    }
}

#[test]
fn gauss_legendre_integrates_polynomials_of_degree_below_2n_exactly() {
    for n in [1usize, 2, 5, 32, 128] {
        let (x, w) = gauss_legendre(n);
        for k in 0..(2 * n).min(40) {
            let got: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
            let want = if k % 2 == 1 {
                0.0
            } else {
                2.0 / (k + 1) as f64
            };
            assert!((got - want).abs() < 1e-12, "n {n}, x^{k}: {got} vs {want}");
        }
    }
}
