//! Each light kind and sampling strategy estimates the irradiance at a
//! point as its closed form gives it, within noise; sample densities agree
//! with `LightSet::pdf`, which MIS relies on.

use glam::{Vec2, Vec3};
use limn::geometry::disk::Disk;
use limn::geometry::sphere::Sphere;
use limn::light::{Distribution1D, Light, LightSampleContext, LightSet, NO_PRIMITIVE};
use limn::sampling::sampler::Sampler;
use limn::scene::description::{LightSelection, SphereSampling};
use std::f64::consts::PI;

mod common;

/// Monte Carlo irradiance at `p` with normal `n`: (mean, standard error).
fn irradiance(set: &LightSet, p: Vec3, n: Vec3, samples: u32) -> (f64, f64) {
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    let ctx = LightSampleContext::new(p, n);
    for i in 0..samples {
        let mut sm = Sampler::new(7, i, 0, 0);
        let u = sm.next_2d();
        let v = match set.sample(&ctx, u) {
            Some(ls) => {
                let cos = n.dot(ls.wi).max(0.0);
                if !ls.delta {
                    // The density a sample reports is the one pdf() gives.
                    let light = (0..set.lights.len())
                        .find(|&l| set.selection_pmf(l, &ctx) > 0.0 && matches_target(set, l, &ls))
                        .unwrap();
                    let (q, qn) = ls.target.map_or((Vec3::ZERO, Vec3::ZERO), |t| (t.p, t.n));
                    let pdf = set.pdf(light, &ctx, q, qn);
                    assert!(
                        (pdf - ls.pdf).abs() <= 2e-3 * ls.pdf,
                        "pdf {pdf} vs sample {}",
                        ls.pdf
                    );
                }
                (ls.radiance.x * cos / ls.pdf) as f64
            }
            None => 0.0,
        };
        s += v;
        s2 += v * v;
    }
    let n = samples as f64;
    let mean = s / n;
    (mean, ((s2 / n - mean * mean).max(0.0) / n).sqrt())
}

/// Which light produced a sample (by the kind of its target), for the tests
/// with a single light per kind.
fn matches_target(set: &LightSet, l: usize, ls: &limn::light::LightSample) -> bool {
    match (&set.lights[l], ls.target) {
        (Light::Environment { .. }, None) => true,
        (Light::Sphere { sphere, .. }, Some(t)) => {
            ((t.p - sphere.center).length() - sphere.radius).abs() < 1e-4
        }
        (
            Light::Triangles {
                triangles, normals, ..
            },
            Some(t),
        ) => triangles
            .iter()
            .zip(normals)
            .any(|(tri, n)| t.n.dot(*n) > 0.9999 && n.dot(t.p - tri[0]).abs() < 1e-4),
        (Light::Disk { disk, .. }, Some(t)) => {
            t.n.dot(disk.normal()) > 0.9999 && disk.normal().dot(t.p - disk.center).abs() < 1e-4
        }
        _ => false,
    }
}

fn check(set: &LightSet, p: Vec3, n: Vec3, exact: f64) {
    let (mean, se) = irradiance(set, p, n, 200_000);
    assert!(
        (mean - exact).abs() < 4.5 * se + 1e-6 * exact,
        "estimate {mean} ± {se}, exact {exact}"
    );
    // And the test can tell a 3% error apart.
    assert!(
        (mean - 1.03 * exact).abs() > 4.5 * se,
        "test too weak: se {se}"
    );
}

fn sphere_set(sampling: SphereSampling, center: Vec3, r: f32, l: f32) -> LightSet {
    LightSet::new(
        vec![Light::Sphere {
            shape: 0,
            sphere: Sphere::new(center, r),
            emission: Vec3::splat(l),
            primitive: NO_PRIMITIVE,
        }],
        sampling,
    )
}

#[test]
fn sphere_light_irradiance_both_strategies() {
    // A sphere wholly above the horizon irradiates like π L sin²α cos θ.
    let (r, l) = (0.3f32, 2.0f32);
    let center = Vec3::new(0.4, 0.2, 1.5);
    let d = center.length() as f64;
    let cos = (center.z as f64) / d;
    let exact = PI * l as f64 * (r as f64 / d).powi(2) * cos;
    for sampling in [SphereSampling::SolidAngle, SphereSampling::Area] {
        let set = sphere_set(sampling, center, r, l);
        check(&set, Vec3::ZERO, Vec3::Z, exact);
    }
}

#[test]
fn solid_angle_sampling_has_lower_variance() {
    let center = Vec3::new(0.0, 0.0, 1.5);
    let se = |s| {
        irradiance(
            &sphere_set(s, center, 0.3, 1.0),
            Vec3::ZERO,
            Vec3::Z,
            50_000,
        )
        .1
    };
    assert!(se(SphereSampling::SolidAngle) < 0.5 * se(SphereSampling::Area));
}

#[test]
fn tiny_distant_sphere_light() {
    // A small cone (sin²θmax ~ 1e-8) keeps its digits.
    let center = Vec3::new(0.0, 0.0, 100.0);
    let r = 0.01f32;
    let exact = PI * (r as f64 / 100.0).powi(2);
    check(
        &sphere_set(SphereSampling::SolidAngle, center, r, 1.0),
        Vec3::ZERO,
        Vec3::Z,
        exact,
    );
}

/// Lambert's formula for a polygon's irradiance (all of it above the horizon).
fn polygon_irradiance(verts: &[Vec3], p: Vec3, n: Vec3, l: f64) -> f64 {
    let mut sum = 0.0f64;
    for i in 0..verts.len() {
        let a = (verts[i] - p).as_dvec3().normalize();
        let b = (verts[(i + 1) % verts.len()] - p).as_dvec3().normalize();
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        sum += theta * a.cross(b).normalize().dot(n.as_dvec3());
    }
    0.5 * l * sum.abs()
}

fn quad_light(verts: [Vec3; 4], l: f32) -> LightSet {
    LightSet::new(vec![quad(verts, l, 0)], SphereSampling::SolidAngle)
}

#[test]
fn rectangle_light_irradiance() {
    // A tilted quad above the point, wound so its front faces down (−z side).
    let verts = [
        Vec3::new(-0.5, -0.3, 1.0),
        Vec3::new(-0.4, 0.6, 1.2),
        Vec3::new(0.7, 0.5, 1.1),
        Vec3::new(0.6, -0.4, 0.9),
    ];
    let n_light = (verts[1] - verts[0]).cross(verts[2] - verts[0]);
    assert!(n_light.z < 0.0);
    let exact = polygon_irradiance(&verts, Vec3::ZERO, Vec3::Z, 3.0);
    check(&quad_light(verts, 3.0), Vec3::ZERO, Vec3::Z, exact);
}

fn disk_light(disk: Disk, l: f32) -> LightSet {
    LightSet::new(
        vec![Light::Disk {
            shape: 0,
            disk,
            emission: Vec3::splat(l),
        }],
        SphereSampling::SolidAngle,
    )
}

#[test]
fn disk_light_irradiance_on_its_axis_and_from_an_ellipse_aside() {
    // On the axis of a round disk of radius R at height h, facing it:
    // E = π L R² / (h² + R²).
    let (r, h) = (0.7f32, 1.3f32);
    let down = Disk {
        center: Vec3::new(0.0, 0.0, h),
        u: Vec3::new(r, 0.0, 0.0),
        v: Vec3::new(0.0, -r, 0.0),
        flip: false,
    };
    assert!(down.normal().z < -0.999);
    let exact = PI * 2.0 * (r * r) as f64 / (h * h + r * r) as f64;
    check(&disk_light(down, 2.0), Vec3::ZERO, Vec3::Z, exact);
    // A tilted ellipse off to one side (the mirror turns its front down),
    // against a 4096-gon of its rim.
    let ellipse = Disk {
        center: Vec3::new(0.4, -0.2, 1.1),
        u: Vec3::new(0.6, 0.1, 0.2),
        v: Vec3::new(-0.05, 0.3, 0.1),
        flip: true,
    };
    assert!(ellipse.normal().z < 0.0);
    let rim: Vec<Vec3> = (0..4096)
        .map(|k| {
            let a = k as f64 / 4096.0 * 2.0 * PI;
            ellipse.point(Vec2::new(a.cos() as f32, a.sin() as f32)).0
        })
        .collect();
    let exact = polygon_irradiance(&rim, Vec3::ZERO, Vec3::Z, 1.5);
    check(&disk_light(ellipse, 1.5), Vec3::ZERO, Vec3::Z, exact);
    // Turned over, it lights nothing below.
    let up = Disk {
        flip: false,
        ..ellipse
    };
    let (mean, _) = irradiance(&disk_light(up, 1.5), Vec3::ZERO, Vec3::Z, 10_000);
    assert_eq!(mean, 0.0);
}

#[test]
fn rectangle_light_is_one_sided() {
    // The same quad wound the other way faces up: nothing reaches the point.
    let verts = [
        Vec3::new(0.6, -0.4, 0.9),
        Vec3::new(0.7, 0.5, 1.1),
        Vec3::new(-0.4, 0.6, 1.2),
        Vec3::new(-0.5, -0.3, 1.0),
    ];
    let (mean, _) = irradiance(&quad_light(verts, 3.0), Vec3::ZERO, Vec3::Z, 10_000);
    assert_eq!(mean, 0.0);
}

#[test]
fn point_light_irradiance() {
    let pos = Vec3::new(0.3, -0.4, 2.0);
    let set = LightSet::new(
        vec![Light::Point {
            position: pos,
            intensity: Vec3::splat(5.0),
        }],
        SphereSampling::SolidAngle,
    );
    let d2 = pos.length_squared() as f64;
    let exact = 5.0 * (pos.z as f64 / d2.sqrt()) / d2;
    let (mean, _) = irradiance(&set, Vec3::ZERO, Vec3::Z, 100);
    assert!((mean - exact).abs() < 1e-5 * exact, "{mean} vs {exact}");
}

#[test]
fn environment_irradiance() {
    let set = LightSet::new(
        vec![Light::Environment {
            radiance: Vec3::splat(0.7),
        }],
        SphereSampling::SolidAngle,
    );
    check(&set, Vec3::ZERO, Vec3::Z, PI * 0.7);
}

#[test]
fn several_lights_add_up() {
    // Power-proportional choice among lights still sums their irradiance.
    let center = Vec3::new(0.4, 0.2, 1.5);
    let sphere_exact = {
        let d = center.length() as f64;
        PI * 2.0 * (0.3 / d).powi(2) * (center.z as f64 / d)
    };
    let set = LightSet::new(
        vec![
            Light::Sphere {
                shape: 0,
                sphere: Sphere::new(center, 0.3),
                emission: Vec3::splat(2.0),
                primitive: NO_PRIMITIVE,
            },
            Light::Environment {
                radiance: Vec3::splat(0.1),
            },
        ],
        SphereSampling::SolidAngle,
    );
    // The environment is blocked by nothing here, so it adds π·0.1.
    let exact = sphere_exact + PI * 0.1;
    check(&set, Vec3::ZERO, Vec3::Z, exact);
    let _ = Vec2::ZERO;
}

/// A bright sphere and a dim one 100× weaker, and a point between them.
fn two_spheres(selection: LightSelection) -> (LightSet, f64) {
    let (c0, c1) = (Vec3::new(0.4, 0.2, 1.5), Vec3::new(-0.6, 0.1, 0.8));
    let cap = |c: Vec3, r: f64, l: f64| {
        let d = c.length() as f64;
        PI * l * (r / d).powi(2) * (c.z as f64 / d)
    };
    let set = LightSet::with_selection(
        vec![
            Light::Sphere {
                shape: 0,
                sphere: Sphere::new(c0, 0.3),
                emission: Vec3::splat(20.0),
                primitive: NO_PRIMITIVE,
            },
            Light::Sphere {
                shape: 1,
                sphere: Sphere::new(c1, 0.2),
                emission: Vec3::splat(0.2),
                primitive: NO_PRIMITIVE,
            },
        ],
        SphereSampling::SolidAngle,
        selection,
    );
    (set, cap(c0, 0.3, 20.0) + cap(c1, 0.2, 0.2))
}

#[test]
fn uniform_selection_chooses_every_light_equally_and_stays_unbiased() {
    let (power, exact) = two_spheres(LightSelection::Power);
    let (uniform, exact_u) = two_spheres(LightSelection::Uniform);
    assert_eq!(exact, exact_u);
    // Power: the bright sphere (power 20·0.09 against 0.2·0.04) nearly always.
    let o = LightSampleContext::new(Vec3::ZERO, Vec3::Z);
    let p0 = power.selection_pmf(0, &o) as f64;
    assert!((p0 - 1.8 / (1.8 + 0.008)).abs() < 1e-5, "{p0}");
    assert_eq!(uniform.selection_pmf(0, &o), 0.5);
    assert_eq!(uniform.selection_pmf(1, &o), 0.5);
    // Both estimate the same irradiance (a sphere is sampled only inside
    // its cone, so each light's share needs its own choices: checks pdf too).
    check(&power, Vec3::ZERO, Vec3::Z, exact);
    check(&uniform, Vec3::ZERO, Vec3::Z, exact);
}

#[test]
fn uniform_selection_ignores_lights_that_emit_nothing() {
    let set = LightSet::with_selection(
        vec![
            Light::Point {
                position: Vec3::Z,
                intensity: Vec3::ZERO,
            },
            Light::Point {
                position: Vec3::Z,
                intensity: Vec3::ONE,
            },
            Light::Environment {
                radiance: Vec3::splat(0.5),
            },
        ],
        SphereSampling::SolidAngle,
        LightSelection::Uniform,
    );
    let o = LightSampleContext::new(Vec3::ZERO, Vec3::Z);
    assert_eq!(set.selection_pmf(0, &o), 0.0);
    assert_eq!(set.selection_pmf(1, &o), 0.5);
    assert_eq!(set.selection_pmf(2, &o), 0.5);
}

/// Shadow rays skip the sphere light they end on (`LightPoint::primitive`):
/// each sphere light names its own sphere in the BVH, and a sphere between
/// the point and the light still blocks it.
#[test]
fn shadow_rays_skip_only_the_sphere_light_they_end_on() {
    use limn::geometry::primitive::Primitive;
    use limn::geometry::SurfaceInteraction;
    use limn::integrator::path::shadow_ray;
    // A floor out of the way, a lamp with a sphere between it and the
    // origin, and a lamp in the open.
    let mut desc = common::empty_scene(
        common::settings(4, 4, 1),
        common::camera([0.0, 0.0, 10.0], [0.0; 3], 40.0),
    );
    let m = common::add_material(&mut desc, common::diffuse(0.5));
    let floor = glam::DMat4::from_translation(glam::DVec3::new(0.0, 0.0, -3.0));
    desc.shapes = vec![
        common::rectangle(floor, m, None),
        common::sphere([0.0, 5.0, 0.0], 1.0, m, Some(1.0)),
        common::sphere([0.0, 2.5, 0.0], 0.6, m, None),
        common::sphere([5.0, 5.0, 0.0], 1.0, m, Some(1.0)),
    ];
    let scene = common::build(&desc);
    let mut lamps = Vec::new();
    for (i, light) in scene.lights.lights.iter().enumerate() {
        if let Light::Sphere {
            shape, primitive, ..
        } = light
        {
            assert!(
                matches!(scene.bvh.primitives[*primitive as usize],
                    Primitive::Sphere { shape: s, .. } if s == *shape),
                "light {i}: primitive {primitive} is not its sphere"
            );
            lamps.push((i, *shape));
        }
    }
    assert_eq!(lamps.len(), 2);
    // The world's origin, in the render frame.
    let p = scene.frame.to_render(glam::DVec3::ZERO).as_vec3();
    let si = SurfaceInteraction {
        p,
        p_error: Vec3::ZERO,
        n: Vec3::Y,
        ns: Vec3::Y,
        uv: Vec2::ZERO,
        dpdu: Vec3::ZERO,
        dpdv: Vec3::ZERO,
        dndu: Vec3::ZERO,
        dndv: Vec3::ZERO,
        t: 1.0,
        shape: 0,
    };
    // A ray through the open lamp's centre and on: hits it unless it is
    // the one skipped.
    let Light::Sphere {
        sphere, primitive, ..
    } = &scene.lights.lights[lamps[1].0]
    else {
        unreachable!()
    };
    let through = limn::geometry::Ray::new(p, (sphere.center - p).normalize(), f32::INFINITY);
    assert!(scene.occluded(&through));
    assert!(!scene.occluded_except(&through, *primitive));
    for other in 0..scene.bvh.primitives.len() as u32 {
        if other != *primitive {
            assert!(scene.occluded_except(&through, other), "skipped {other}");
        }
    }
    let mut g = Sampler::new(3, 0, 0, 0);
    for (i, shape) in lamps {
        for _ in 0..200 {
            let ls = scene.lights.sample_light(i, p, g.next_2d()).unwrap();
            let target = ls.target.unwrap();
            let ray = shadow_ray(&si, &ls);
            let blocked = scene.occluded_except(&ray, target.primitive);
            assert_eq!(blocked, shape == 1, "light {i}: {ray:?}");
        }
    }
}

/// A sphere light's solid-angle samples: each direction lies in the cone
/// the sphere subtends, and each target point is the near hit along it, on
/// the sphere to within the error bound it reports (the shadow ray ends
/// there), with the normal facing the shading point. At ordinary sizes,
/// for a tiny distant sphere, for a point just off a sphere's surface (a
/// cone of nearly a hemisphere, grazing hits at its edge), and far from
/// the origin.
#[test]
fn sphere_cone_samples_end_on_the_near_side_within_their_bound() {
    use glam::DVec3;
    let cases: [(DVec3, f64, DVec3); 4] = [
        (DVec3::new(0.4, 0.2, 1.5), 0.3, DVec3::ZERO),
        (DVec3::new(0.0, 0.0, 100.0), 0.01, DVec3::ZERO),
        (DVec3::ZERO, 1.0, DVec3::new(0.0, 0.0, 1.0001)),
        (
            DVec3::new(3.0e5, -1.0e5, 2.0e5),
            2.0,
            DVec3::new(3.0e5 + 1.5, -1.0e5 + 2.0, 2.0e5 + 4.0),
        ),
    ];
    for (center, r, p) in cases {
        let set = LightSet::new(
            vec![Light::Sphere {
                shape: 0,
                sphere: Sphere::from_f64(center, r),
                emission: Vec3::ONE,
                primitive: NO_PRIMITIVE,
            }],
            SphereSampling::SolidAngle,
        );
        let p32 = p.as_vec3();
        let pd = p32.as_dvec3();
        let to_center = center - pd;
        let dc = to_center.length();
        let cos_max = (1.0 - (r / dc).powi(2)).sqrt();
        for i in 0..64u32 {
            for j in 0..64u32 {
                let u = Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                let ls = set
                    .sample(&LightSampleContext::point(p32), u)
                    .expect("a sample from outside the sphere");
                let wi = ls.wi.as_dvec3();
                assert!((wi.length() - 1.0).abs() < 1e-6, "wi {wi}");
                let cos = wi.dot(to_center) / dc;
                assert!(cos >= cos_max - 1e-6, "outside the cone: {cos} < {cos_max}");
                let t = ls.target.unwrap();
                let q = t.p.as_dvec3();
                let off = ((q - center).length() - r).abs();
                let bound = t.p_error.as_dvec3().length();
                assert!(
                    off <= bound,
                    "{off} off the sphere, bound {bound} (case {center}, {r})"
                );
                // The target lies along wi from p, to the f32 rounding of its
                // coordinates (and the direction's own), and its normal faces
                // p: the near hit, not the far one.
                let dist = (q - pd).length();
                let sine = (q - pd).cross(wi).length() / dist;
                let allowed = (3.0 * f32::EPSILON as f64 * q.abs().max_element()) / dist + 1e-6;
                assert!(
                    sine <= allowed,
                    "target off wi by {sine} (allowed {allowed})"
                );
                let facing = t.n.as_dvec3().dot(pd - q);
                assert!(facing > -bound, "the far side: n·(p − q) = {facing}");
            }
        }
    }
}

/// A quad light (two triangles, `verts` in order) of radiance `l`.
fn quad(verts: [Vec3; 4], l: f32, shape: u32) -> Light {
    let tris = vec![
        [verts[0], verts[1], verts[2]],
        [verts[0], verts[2], verts[3]],
    ];
    let areas: Vec<f64> = tris
        .iter()
        .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length() as f64)
        .collect();
    Light::triangles(
        shape,
        tris,
        Distribution1D::new(&areas).unwrap(),
        Vec3::splat(l),
    )
}

/// A quad centred at `c`, of half-size `h`, facing `n`.
fn facing_quad(c: Vec3, n: Vec3, h: f32) -> [Vec3; 4] {
    let f = limn::geometry::Frame::from_normal(n.normalize());
    let (a, b) = (f.to_world(Vec3::X) * h, f.to_world(Vec3::Y) * h);
    // Wound so that the front (the side `n` points to) is the one lit.
    [c - a - b, c + a - b, c + a + b, c - a + b]
}

#[test]
fn spatial_selection_sums_every_kind_of_light() {
    // A sphere, a quad facing down and a point light, all above the
    // receiver's horizon; the choice now depends on the point.
    let center = Vec3::new(0.4, 0.2, 1.5);
    let quad_verts = facing_quad(Vec3::new(-0.5, 0.3, 1.2), Vec3::new(0.2, -0.1, -1.0), 0.2);
    let pos = Vec3::new(0.3, -0.4, 2.0);
    let set = LightSet::with_selection(
        vec![
            Light::Sphere {
                shape: 0,
                sphere: Sphere::new(center, 0.3),
                emission: Vec3::splat(2.0),
                primitive: NO_PRIMITIVE,
            },
            quad(quad_verts, 3.0, 1),
            Light::Point {
                position: pos,
                intensity: Vec3::splat(0.4),
            },
        ],
        SphereSampling::SolidAngle,
        LightSelection::Spatial,
    );
    assert!(set.is_spatial());
    let d = center.length() as f64;
    let exact = PI * 2.0 * (0.3 / d).powi(2) * (center.z as f64 / d)
        + polygon_irradiance(&quad_verts, Vec3::ZERO, Vec3::Z, 3.0)
        + 0.4 * (pos.z as f64 / pos.length() as f64) / pos.length_squared() as f64;
    check(&set, Vec3::ZERO, Vec3::Z, exact);
    // The three shares are not the fixed power shares.
    let o = LightSampleContext::new(Vec3::ZERO, Vec3::Z);
    let spatial: Vec<f32> = (0..3).map(|i| set.selection_pmf(i, &o)).collect();
    let total: f32 = spatial.iter().sum();
    assert!((total - 1.0).abs() < 1e-5, "{spatial:?}");
}

#[test]
fn spatial_selection_skips_lights_that_cannot_reach_the_point() {
    // A quad lighting the floor from above and one whose back faces the
    // receiver: the back-facing one is never chosen, and the estimate
    // is still the front one's irradiance.
    let front = facing_quad(Vec3::new(0.1, 0.0, 1.0), -Vec3::Z, 0.3);
    let back = facing_quad(Vec3::new(-0.6, 0.2, 0.8), Vec3::new(0.1, 0.0, 1.0), 0.3);
    let set = LightSet::with_selection(
        vec![quad(front, 1.0, 0), quad(back, 50.0, 1)],
        SphereSampling::SolidAngle,
        LightSelection::Spatial,
    );
    let o = LightSampleContext::new(Vec3::ZERO, Vec3::Z);
    assert_eq!(set.selection_pmf(1, &o), 0.0);
    assert_eq!(set.selection_pmf(0, &o), 1.0);
    check(
        &set,
        Vec3::ZERO,
        Vec3::Z,
        polygon_irradiance(&front, Vec3::ZERO, Vec3::Z, 1.0),
    );
    // Below a receiver facing down, the front quad is out of reach too:
    // with nothing left the power shares take over.
    let down = LightSampleContext::new(Vec3::ZERO, -Vec3::Z);
    assert_eq!(
        set.selection_pmf(0, &down) + set.selection_pmf(1, &down),
        1.0
    );
    assert!((set.selection_pmf(0, &down) - 1.0 / 51.0).abs() < 1e-6);
}

#[test]
fn spatial_importance_is_zero_only_where_no_point_of_the_light_reaches() {
    // Random quads, receivers and normals: wherever the estimate is zero,
    // no point of a 24×24 grid on the quad is both in front of the quad
    // and above the receiver's horizon. Both cases must occur, or the
    // check says nothing.
    use limn::light::LightBounds;
    let mut g = Sampler::new(11, 0, 0, 0);
    let dir = |g: &mut Sampler| limn::light::sample_uniform_sphere(g.next_2d());
    let (mut zeros, mut nonzeros) = (0, 0);
    for _ in 0..4000 {
        let c = dir(&mut g) * (0.2 + 3.0 * g.next_2d().x);
        let verts = facing_quad(c, dir(&mut g), 0.05 + g.next_2d().x);
        let light = quad(verts, 1.0, 0);
        let n = dir(&mut g);
        let ctx = LightSampleContext::new(Vec3::ZERO, n);
        let imp = LightBounds::of(&light).importance(&ctx);
        assert!(imp.is_finite() && imp >= 0.0);
        if imp > 0.0 {
            nonzeros += 1;
            continue;
        }
        zeros += 1;
        let ln = (verts[1] - verts[0]).cross(verts[2] - verts[0]).normalize();
        for i in 0..24 {
            for j in 0..24 {
                let (s, t) = ((i as f32 + 0.5) / 24.0, (j as f32 + 0.5) / 24.0);
                let q = verts[0] + (verts[1] - verts[0]) * s + (verts[3] - verts[0]) * t;
                let to_q = q.normalize();
                assert!(
                    !(to_q.dot(n) > 0.0 && ln.dot(-to_q) > 0.0),
                    "importance 0 but {q} on the quad lights the point (n {n})"
                );
            }
        }
    }
    assert!(
        zeros > 400 && nonzeros > 400,
        "{zeros} zeros, {nonzeros} not"
    );
}

#[test]
fn spatial_selection_lowers_variance_where_one_light_dominates() {
    // Two equal quads, one close above the point and one far off to the
    // side: uniform choice spends half its samples on the far one.
    let near = facing_quad(Vec3::new(0.0, 0.0, 0.8), -Vec3::Z, 0.2);
    let far = facing_quad(Vec3::new(6.0, 0.0, 3.0), Vec3::new(-2.0, 0.0, -1.0), 0.2);
    let make = |sel| {
        LightSet::with_selection(
            vec![quad(near, 1.0, 0), quad(far, 1.0, 1)],
            SphereSampling::SolidAngle,
            sel,
        )
    };
    let exact = polygon_irradiance(&near, Vec3::ZERO, Vec3::Z, 1.0)
        + polygon_irradiance(&far, Vec3::ZERO, Vec3::Z, 1.0);
    let spatial = make(LightSelection::Spatial);
    let o = LightSampleContext::new(Vec3::ZERO, Vec3::Z);
    assert!(
        spatial.selection_pmf(0, &o) > 0.95,
        "{}",
        spatial.selection_pmf(0, &o)
    );
    let (mean, se_spatial) = irradiance(&spatial, Vec3::ZERO, Vec3::Z, 50_000);
    assert!(
        (mean - exact).abs() < 4.5 * se_spatial,
        "{mean} ± {se_spatial} vs {exact}"
    );
    let (_, se_uniform) = irradiance(&make(LightSelection::Uniform), Vec3::ZERO, Vec3::Z, 50_000);
    assert!(
        se_spatial < 0.5 * se_uniform,
        "{se_spatial} vs {se_uniform}"
    );
}

#[test]
fn spatial_selection_leaves_a_constant_environment_to_bsdf_sampling() {
    // With a finite light in reach, the environment gets a small share
    // (BSDF sampling finds it as well); where the light cannot reach, all
    // of them. The estimate is unbiased either way.
    let front = facing_quad(Vec3::new(0.1, 0.0, 1.0), -Vec3::Z, 0.3);
    let set = LightSet::with_selection(
        vec![
            quad(front, 1.0, 0),
            Light::Environment {
                radiance: Vec3::splat(0.5),
            },
        ],
        SphereSampling::SolidAngle,
        LightSelection::Spatial,
    );
    let up = LightSampleContext::new(Vec3::ZERO, Vec3::Z);
    let env_up = set.selection_pmf(1, &up);
    assert!(env_up > 0.0 && env_up < 0.05, "{env_up}");
    let down = LightSampleContext::new(Vec3::ZERO, -Vec3::Z);
    assert_eq!(set.selection_pmf(1, &down), 1.0);
    check(&set, Vec3::ZERO, -Vec3::Z, PI * 0.5);
}

#[test]
fn the_sum_a_choice_keeps_gives_the_densities_of_recomputing_it() {
    // The path tracer keeps the importance sum of each vertex's light
    // choice for the MIS density of an emitter its BSDF-sampled ray hits.
    // At random points and normals, that density must be the one
    // computed from scratch, for every light, and the chosen light's
    // selection probability must be its share of that sum.
    let front = facing_quad(Vec3::new(0.1, 0.0, 1.0), -Vec3::Z, 0.3);
    let set = LightSet::with_selection(
        vec![
            quad(front, 2.0, 0),
            Light::Sphere {
                shape: 1,
                sphere: Sphere::new(Vec3::new(-0.8, 0.4, 1.2), 0.2),
                emission: Vec3::splat(3.0),
                primitive: NO_PRIMITIVE,
            },
            Light::Point {
                position: Vec3::new(0.5, -0.7, 0.9),
                intensity: Vec3::splat(0.6),
            },
            Light::Environment {
                radiance: Vec3::splat(0.2),
            },
        ],
        SphereSampling::SolidAngle,
        LightSelection::Spatial,
    );
    assert!(set.is_spatial());
    let mut g = Sampler::new(5, 0, 0, 0);
    for _ in 0..2000 {
        let p = (Vec3::new(g.next_1d(), g.next_1d(), g.next_1d()) - 0.5) * 4.0;
        let n = limn::light::sample_uniform_sphere(g.next_2d());
        let ctx = LightSampleContext::new(p, n);
        let (_, sum) = set.choose(&ctx, g.next_2d());
        assert_eq!(sum, set.importance_sum(&ctx));
        // The environment counts everywhere, so the choice is spatial at
        // every point.
        assert!(sum.0 > 0.0);
        let q = Vec3::new(0.1, 0.05, 1.0);
        for i in 0..4 {
            assert_eq!(
                set.selection_pmf_given(i, &ctx, sum).to_bits(),
                set.selection_pmf(i, &ctx).to_bits()
            );
            assert_eq!(
                set.pdf_given(i, &ctx, sum, q, -Vec3::Z).to_bits(),
                set.pdf(i, &ctx, q, -Vec3::Z).to_bits()
            );
        }
    }
    // A sum that is not the one at the point gives another density: the
    // check above would see a stale sum.
    let ctx = LightSampleContext::new(Vec3::ZERO, Vec3::Z);
    let sum = set.importance_sum(&ctx);
    let stale = limn::light::ImportanceSum(sum.0 * 1.5);
    assert_ne!(
        set.selection_pmf_given(0, &ctx, stale),
        set.selection_pmf(0, &ctx)
    );
}
