//! The wavefront (the render loop's path tracer: a batch of paths bounce by
//! bounce) gives every path the radiance, to the bit, and the ray counts
//! that the path-at-a-time `li` gives it: same steps, same random numbers,
//! same order of additions.

use limn::integrator::path::{li, PathState};
use limn::integrator::wavefront::Wavefront;
use limn::integrator::RayCounts;
use limn::render::camera_samples;
use std::path::Path;

/// Every camera sample of a few pixels of `scene` (at 48×36), through `li`
/// one at a time and through one wavefront: radiance bits and ray counts.
fn both_ways(path: &Path) -> usize {
    let mut desc = limn::scene::load_scene(path).unwrap_or_else(|e| panic!("{e}"));
    desc.render.width = 48;
    desc.render.height = 36;
    let scene = limn::scene::build_scene(&desc).unwrap_or_else(|e| panic!("{e}"));
    let mut one_by_one = Vec::new();
    let mut counts_li = RayCounts::default();
    let mut wf = Wavefront::default();
    camera_samples(&scene, (0, 0, 48, 36), 0..6, |_, _, ray, rd, sampler| {
        wf.paths.push(PathState::new(ray, rd, sampler.clone()));
        let mut sampler = sampler;
        counts_li.camera += 1;
        one_by_one.push(li(&scene, ray, rd, &mut sampler, &mut counts_li));
    });
    let mut counts_wf = RayCounts {
        camera: wf.paths.len() as u64,
        ..RayCounts::default()
    };
    wf.run(&scene, &mut counts_wf);
    let name = path.display();
    assert_eq!(counts_wf, counts_li, "{name}: ray counts");
    let mut nonzero = 0;
    for (k, (a, b)) in wf.paths.iter().zip(&one_by_one).enumerate() {
        let (a, b) = (a.result.to_array(), b.to_array());
        assert_eq!(
            a.map(f32::to_bits),
            b.map(f32::to_bits),
            "{name}: sample {k}: {a:?} against {b:?}"
        );
        nonzero += (a != [0.0; 3]) as usize;
    }
    nonzero
}

#[test]
fn the_wavefront_gives_each_path_the_radiance_li_gives_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut scenes = Vec::new();
    for dir in ["scenes", "tests/scenes"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                scenes.push(p);
            }
        }
    }
    scenes.sort();
    // Every scene the repository renders: diffuse, conductors, glass,
    // textures filtered over ray differentials, spheres, meshes, point and
    // environment lights, one-sided emitters.
    assert!(scenes.len() >= 20, "{scenes:?}");
    for p in &scenes {
        let nonzero = both_ways(p);
        // Not a vacuous comparison of black images.
        assert!(
            nonzero > 100,
            "{}: {nonzero} samples with light",
            p.display()
        );
    }
}
