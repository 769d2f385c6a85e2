//! White furnace: an object that neither absorbs nor emits, inside a
//! uniform environment, is invisible: every pixel is the environment's
//! radiance, within noise.

mod common;
use common::*;
use limn::scene::description::MaterialDesc;

fn furnace(material: MaterialDesc, max_depth: i32) -> (f64, f64) {
    let mut s = settings(16, 16, 64);
    s.max_depth = max_depth;
    let mut d = empty_scene(s, camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], 40.0));
    let m = add_material(&mut d, material);
    d.shapes.push(sphere([0.0, 0.0, 0.0], 1.0, m, None));
    d.environment = Some(glam::DVec3::splat(1.0));
    let scene = build(&d);
    film_mean_and_se(&render(&scene), 0)
}

#[test]
fn diffuse_white_sphere_vanishes() {
    let (mean, se) = furnace(diffuse(1.0), -1);
    assert!(
        (mean - 1.0).abs() < 4.0 * se.max(1e-4),
        "mean {mean} ± {se}"
    );
}

#[test]
fn glass_sphere_vanishes() {
    let (mean, se) = furnace(
        MaterialDesc::Dielectric {
            ior: 1.5,
            ext_ior: 1.0,
        },
        -1,
    );
    assert!(
        (mean - 1.0).abs() < 4.0 * se.max(1e-4),
        "mean {mean} ± {se}"
    );
}

#[test]
fn absorbing_sphere_does_not_vanish() {
    // The same test catches a 10% loss: reflectance 0.9 must be visibly darker.
    let (mean, se) = furnace(diffuse(0.9), -1);
    assert!(mean < 1.0 - 10.0 * se, "mean {mean} ± {se}");
}
