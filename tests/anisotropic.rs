//! Anisotropic conductors in a scene: hits on them carry ∂p/∂u, which their
//! shading frame follows, without ray differentials, as Mitsuba 3 defines
//! it: on a sphere 2π(−y, x, 0) about its centre; on a triangle from its
//! uvs, or from its first corner to its second where it has none, or the
//! normal's coordinate system where its uvs are degenerate. Hits on
//! isotropic materials are left without it (nothing reads it there).

mod common;
use common::*;
use glam::{DVec2, DVec3, Vec3};
use limn::geometry::{Frame, Ray};
use limn::scene::description::{Distribution, MaterialDesc};

fn conductor(alpha_u: f64, alpha_v: f64) -> MaterialDesc {
    MaterialDesc::Conductor {
        eta: DVec3::splat(1.5),
        k: DVec3::splat(3.0),
        alpha_u,
        alpha_v,
        distribution: Distribution::Ggx,
        specular_reflectance: DVec3::ONE,
        one_sided: false,
    }
}

/// ∂p/∂u where a ray straight down −z at (x, y) hits the scene.
fn dpdu_at(scene: &limn::world::Scene, x: f64, y: f64) -> Vec3 {
    let origin = scene.frame.to_render(DVec3::new(x, y, 10.0)).as_vec3();
    let si = scene
        .intersect(&Ray::new(origin, -Vec3::Z, f32::INFINITY))
        .unwrap_or_else(|| panic!("nothing at ({x}, {y})"));
    si.dpdu
}

fn assert_along(got: Vec3, want: DVec3, what: &str) {
    let (g, w) = (got.normalize_or_zero(), want.normalize().as_vec3());
    assert!((g - w).length() < 1e-5, "{what}: ∂p/∂u along {g}, not {w}");
}

#[test]
fn hits_on_anisotropic_materials_carry_dpdu_without_differentials() {
    let mut d = empty_scene(settings(8, 8, 1), camera([0.0, 0.0, 20.0], [0.0; 3], 60.0));
    let brushed = add_material(&mut d, conductor(0.05, 0.4));
    let iso = add_material(&mut d, conductor(0.2, 0.2));
    d.shapes.push(sphere([0.0, 0.0, 0.0], 1.0, brushed, None));
    // uv = the local (x, y) turned by −30°: u grows along (cos 30°, sin 30°).
    let turn = 30f64.to_radians();
    let uv = |x: f64, y: f64| {
        DVec2::new(
            turn.cos() * x + turn.sin() * y,
            -turn.sin() * x + turn.cos() * y,
        )
    };
    let corners = |o: DVec3| {
        vec![
            o,
            o + DVec3::new(2.0, 0.0, 0.0),
            o + DVec3::new(0.0, 2.0, 0.0),
        ]
    };
    let with_uvs = |o: DVec3, material| {
        inline_mesh(
            corners(o),
            vec![[0, 1, 2]],
            Some(vec![uv(0.0, 0.0), uv(2.0, 0.0), uv(0.0, 2.0)]),
            material,
        )
    };
    d.shapes.push(with_uvs(DVec3::new(3.0, 0.0, 0.0), brushed));
    d.shapes.push(with_uvs(DVec3::new(3.0, -5.0, 0.0), iso));
    // No uvs, corners in an order that makes p1 − p0 diagonal.
    d.shapes.push(inline_mesh(
        vec![
            DVec3::new(-5.0, 0.0, 0.0),
            DVec3::new(-4.0, 1.0, 0.0),
            DVec3::new(-5.0, 2.0, 0.0),
        ],
        vec![[0, 1, 2]],
        None,
        brushed,
    ));
    // Degenerate uvs on a tilted triangle.
    let tilted = vec![
        DVec3::new(-1.0, -5.0, 0.0),
        DVec3::new(1.0, -5.0, 0.5),
        DVec3::new(0.0, -3.0, 0.2),
    ];
    let n = (tilted[1] - tilted[0])
        .cross(tilted[2] - tilted[0])
        .normalize();
    d.shapes.push(inline_mesh(
        tilted,
        vec![[0, 1, 2]],
        Some(vec![DVec2::splat(0.5); 3]),
        brushed,
    ));
    let scene = build(&d);
    assert!(!scene.differentials);

    let (x, y) = (0.3, 0.4);
    assert_along(dpdu_at(&scene, x, y), DVec3::new(-y, x, 0.0), "sphere");
    assert_along(
        dpdu_at(&scene, 3.5, 0.5),
        DVec3::new(turn.cos(), turn.sin(), 0.0),
        "triangle with uvs",
    );
    assert_along(
        dpdu_at(&scene, -4.8, 1.0),
        DVec3::new(1.0, 1.0, 0.0),
        "triangle without uvs",
    );
    assert_along(
        dpdu_at(&scene, 0.0, -4.5),
        Frame::from_normal(n.as_vec3()).s.as_dvec3(),
        "triangle with degenerate uvs",
    );
    assert_eq!(dpdu_at(&scene, 3.5, -4.5), Vec3::ZERO, "isotropic");
}
