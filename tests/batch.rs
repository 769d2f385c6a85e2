//! Batch rendering, pieces and merges, interruption and resume, through
//! the `render` binary.

mod common;
use common::cli::{render_bin, run};
use common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small scene with a gaussian filter (whose splats cross tiles and
/// crops) and enough going on that every pixel differs.
fn scene(dir: &Path, filter: &str) -> PathBuf {
    scene_with(dir, filter, "")
}

/// A small glass sphere under the light: the scene light-traces too
/// (`integrator::light_tracing`), and its pieces carry light sums.
const GLASS: &str = r#"
[materials.glass]
type = "dielectric"
[[shapes]]
type = "sphere"
center = [-0.5, 0.3, 0.6]
radius = 0.3
material = "glass"
"#;

fn scene_with(dir: &Path, filter: &str, extra: &str) -> PathBuf {
    let p = dir.join(format!(
        "scene-{filter}{}.toml",
        if extra.is_empty() { "" } else { "-extra" }
    ));
    std::fs::write(
        &p,
        format!(
            r#"
[render]
width = 40
height = 30
spp = 32
filter = "{filter}"
[camera]
eye = [0, 1, 4]
look_at = [0, 0.5, 0]
fov = 45
[materials.white]
type = "diffuse"
reflectance = 0.7
[materials.metal]
type = "conductor"
eta = [0.2, 0.9, 1.1]
k = [3.9, 2.4, 2.2]
roughness = 0.2
[[shapes]]
type = "rectangle"
material = "white"
transform = {{ scale = 3, rotate = {{ axis = [1, 0, 0], angle = -90 }} }}
[[shapes]]
type = "sphere"
center = [0.3, 0.5, 0]
radius = 0.5
material = "metal"
[[shapes]]
type = "sphere"
center = [-1, 2, 1]
radius = 0.3
material = "white"
emission = 20
[environment]
radiance = 0.2
{extra}"#
        ),
    )
    .unwrap();
    p
}

fn film(path: &Path) -> limn::render::film::Film {
    limn::io::film_exr::read_film(path).unwrap().0
}

#[test]
fn crops_merge_into_the_full_render_bit_for_bit() {
    let dir = scratch("crops");
    for filter in ["box", "gaussian"] {
        let sc = scene_with(&dir, filter, GLASS);
        let full = dir.join(format!("full-{filter}.exr"));
        ok(&[s(&sc), "-o", s(&full), "--keep-sums", "-q"]);
        // Four crops, cut across tiles, with uneven sizes.
        let crops = ["0,0,23,11", "23,0,40,11", "0,11,7,30", "7,11,40,30"];
        let mut pieces = vec![];
        for (i, c) in crops.iter().enumerate() {
            let p = dir.join(format!("crop{i}-{filter}.exr"));
            ok(&[s(&sc), "-o", s(&p), "--crop", c, "-q", "--threads", "1"]);
            pieces.push(p);
        }
        let merged = dir.join(format!("merged-{filter}.exr"));
        let mut args = vec!["merge", "--keep-sums"];
        args.extend(pieces.iter().map(|p| s(p)));
        args.extend(["-o", s(&merged)]);
        ok(&args);
        let (merged, full) = (film(&merged), film(&full));
        assert_eq!(
            merged.pixels, full.pixels,
            "{filter}: crops merged ≠ full run"
        );
        assert!(!full.light.is_empty(), "{filter}: no light sums");
        assert_eq!(
            merged.light, full.light,
            "{filter}: crops' light sums ≠ full run's"
        );
    }
}

#[test]
fn sample_pieces_merge_to_the_full_render_within_rounding() {
    let dir = scratch("samples");
    let sc = scene_with(&dir, "gaussian", GLASS);
    let full = dir.join("full.exr");
    ok(&[s(&sc), "-o", s(&full), "--keep-sums", "-q"]);
    let mut pieces = vec![];
    for (i, r) in ["0..5", "5..16", "16..17", "17..32"].iter().enumerate() {
        let p = dir.join(format!("piece{i}.exr"));
        ok(&[s(&sc), "-o", s(&p), "--samples", r, "-q"]);
        pieces.push(p);
    }
    // Merge in a shuffled order: merge sorts by sample range.
    let merged = dir.join("merged.exr");
    ok(&[
        "merge",
        "--keep-sums",
        s(&pieces[2]),
        s(&pieces[0]),
        s(&pieces[3]),
        s(&pieces[1]),
        "-o",
        s(&merged),
    ]);
    let (a, b) = (film(&merged), film(&full));
    // The sums are the same numbers added in another grouping: four pieces
    // add three roundings of at most 2⁻⁵³ relative each to every sum.
    let bound = 4.0 * f64::EPSILON;
    for (i, (p, q)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        assert_eq!(p.count, q.count);
        let (l, m) = (a.light_at(i), b.light_at(i));
        assert_eq!(l.batches, m.batches);
        for (x, y) in [
            (p.weighted.x, q.weighted.x),
            (p.weight, q.weight),
            (p.sum_sq.y, q.sum_sq.y),
            (l.sum.z, m.sum.z),
            (l.sum_sq.x, m.sum_sq.x),
        ] {
            assert!((x - y).abs() <= bound * y.abs(), "{x} vs {y}");
        }
    }
    assert_ne!(a.pixels[0].weight, 0.0);
    // The scene's glass sphere has light tracing on: its sums are there.
    assert!(a.light.len() == a.pixels.len() && a.light.iter().all(|l| l.batches == 32));
    assert!(a.light.iter().any(|l| l.sum.x > 0.0));
}

#[test]
fn merging_what_does_not_belong_together_fails_clearly() {
    let dir = scratch("badmerge");
    let sc = scene(&dir, "box");
    let a = dir.join("a.exr");
    let b = dir.join("b.exr");
    ok(&[s(&sc), "-o", s(&a), "--samples", "0..8", "-q"]);
    ok(&[
        s(&sc),
        "-o",
        s(&b),
        "--samples",
        "8..16",
        "-q",
        "--seed",
        "3",
    ]);
    let o = run(&["merge", s(&a), s(&b), "-o", s(&dir.join("m.exr"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("seeds differ"));
    // Another scene.
    let other = dir.join("other.exr");
    ok(&[
        s(&sc),
        "-o",
        s(&other),
        "--samples",
        "8..16",
        "-q",
        "--set",
        "render.max_depth=3",
    ]);
    let o = run(&["merge", s(&a), s(&other), "-o", s(&dir.join("m.exr"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("scene"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The same scene with the other sampler: its samples are other
    // numbers, so the pieces are not one render.
    let indep = dir.join("indep.exr");
    ok(&[
        s(&sc),
        "-o",
        s(&indep),
        "--samples",
        "8..16",
        "-q",
        "--sampler",
        "independent",
    ]);
    let o = run(&["merge", s(&a), s(&indep), "-o", s(&dir.join("m.exr"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("scene hash"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A gap in the samples.
    let c = dir.join("c.exr");
    ok(&[s(&sc), "-o", s(&c), "--samples", "12..16", "-q"]);
    let o = run(&["merge", s(&a), s(&c), "-o", s(&dir.join("m.exr"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("missing"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A crop missing.
    let left = dir.join("left.exr");
    ok(&[s(&sc), "-o", s(&left), "--crop", "0,0,20,30", "-q"]);
    let o = run(&["merge", s(&left), "-o", s(&dir.join("m.exr"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("20,0,40,30"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // An image without sums.
    let plain = dir.join("plain.exr");
    ok(&[s(&sc), "-o", s(&plain), "-q"]);
    let o = run(&["merge", s(&plain), "-o", s(&dir.join("m.exr"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--keep-sums"));
}

#[test]
fn interrupted_render_resumes_to_the_uninterrupted_result() {
    let dir = scratch("resume");
    let sc = scene_with(&dir, "gaussian", GLASS);
    let part = dir.join("part.exr");
    std::fs::write(&part, b"old").unwrap();
    // Ask for far more than will be rendered, and interrupt.
    let child = render_bin()
        .args([
            s(&sc),
            "-o",
            s(&part),
            "--spp",
            "10000000",
            "-q",
            "--threads",
            "1",
        ])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(800));
    // SIGINT, as Ctrl-C sends it.
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130));
    let (pf, meta) = limn::io::film_exr::read_film(&part).unwrap();
    let k = meta.samples.end;
    assert!(k > 0 && meta.samples.start == 0, "{:?}", meta.samples);
    assert_eq!(k % limn::render::PASS_SAMPLES, 0, "stopped between passes");
    assert!(
        pf.pixels.iter().all(|p| p.count == k as u64),
        "every pixel has the {k} samples"
    );
    // Resume to k + 20 and compare with an uninterrupted run to k + 20.
    let target = (k + 20).to_string();
    let resumed = dir.join("resumed.exr");
    ok(&[
        s(&sc),
        "-o",
        s(&resumed),
        "--spp",
        &target,
        "-q",
        "--resume",
        s(&part),
    ]);
    let full = dir.join("full.exr");
    ok(&[
        s(&sc),
        "-o",
        s(&full),
        "--keep-sums",
        "-q",
        "--spp",
        &target,
    ]);
    assert_eq!(
        film(&resumed).pixels,
        film(&full).pixels,
        "resumed ≠ uninterrupted"
    );
    // Resuming another scene's partial is refused.
    let o = run(&[
        s(&sc),
        "-o",
        s(&dir.join("x.exr")),
        "--spp",
        &target,
        "--set",
        "render.seed=9",
        "--resume",
        s(&part),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// A checkerboard floor that is filtered over each sample's footprint.
const CHECKER_FLOOR: &str = r#"
[materials.checks]
type = "diffuse"
reflectance = { texture = "checkerboard", color0 = [0.8, 0.8, 0.8], color1 = [0.1, 0.1, 0.1], scale = [40, 40] }
[[shapes]]
type = "rectangle"
material = "checks"
transform = { scale = 20, rotate = { axis = [1, 0, 0], angle = -90 }, translate = [0, 0.01, 0] }
"#;

#[test]
fn textured_renders_resume_and_merge_only_with_the_same_footprint() {
    // The texture footprint is sized by render.spp: a render resumed to
    // more samples would filter its new samples differently from its old
    // ones. It is refused with the fix in the message, and the fix gives
    // the straight render with that footprint, bit for bit.
    let dir = scratch("footprint");
    let sc = scene_with(&dir, "box", CHECKER_FLOOR);
    let part = dir.join("part.exr");
    // A partial of whole passes (PASS_SAMPLES = 8), so that the sums
    // group as a straight render's do.
    ok(&[s(&sc), "-o", s(&part), "--spp", "8", "--keep-sums", "-q"]);
    let resumed = dir.join("resumed.exr");
    let base = [
        s(&sc),
        "-o",
        s(&resumed),
        "--spp",
        "16",
        "-q",
        "--resume",
        s(&part),
    ];
    let o = run(&base);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--set render.footprint_spp=8"), "{err}");
    ok(&[&base[..], &["--set", "render.footprint_spp=8"][..]].concat());
    let straight = dir.join("straight.exr");
    let footprint = ["--set", "render.footprint_spp=8"];
    ok(&[
        &[
            s(&sc),
            "-o",
            s(&straight),
            "--spp",
            "16",
            "--keep-sums",
            "-q",
        ][..],
        &footprint[..],
    ]
    .concat());
    assert_eq!(film(&resumed).pixels, film(&straight).pixels);
    // And the footprint matters: the default 16-spp render differs.
    let own = dir.join("own.exr");
    ok(&[s(&sc), "-o", s(&own), "--spp", "16", "--keep-sums", "-q"]);
    assert_ne!(film(&own).pixels, film(&straight).pixels);
    // Sample pieces asked with different --spp do not merge...
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    ok(&[s(&sc), "-o", s(&a), "--spp", "8", "--samples", "0..4", "-q"]);
    ok(&[
        s(&sc),
        "-o",
        s(&b),
        "--spp",
        "16",
        "--samples",
        "4..8",
        "-q",
    ]);
    let o = run(&["merge", s(&a), s(&b), "-o", s(&dir.join("m.exr"))]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("texture footprints"), "{err}");
    // ...unless they share the footprint.
    ok(&[
        &[
            s(&sc),
            "-o",
            s(&b),
            "--spp",
            "16",
            "--samples",
            "4..8",
            "-q",
        ][..],
        &["--set", "render.footprint_spp=8"][..],
    ]
    .concat());
    ok(&["merge", s(&a), s(&b), "-o", s(&dir.join("m.exr"))]);
    // An untextured scene resumes to more samples as before.
    let plain = scene(&dir, "box");
    let p4 = dir.join("p4.exr");
    ok(&[s(&plain), "-o", s(&p4), "--spp", "4", "--keep-sums", "-q"]);
    ok(&[
        s(&plain),
        "-o",
        s(&dir.join("p8.exr")),
        "--spp",
        "8",
        "-q",
        "--resume",
        s(&p4),
    ]);
}

#[test]
fn checkpoints_hold_the_samples_so_far() {
    let dir = scratch("checkpoint");
    let sc = scene(&dir, "box");
    let out = dir.join("out.exr");
    // A checkpoint after every pass (0 minutes), then the final image.
    ok(&[
        s(&sc),
        "-o",
        s(&out),
        "--spp",
        "24",
        "-q",
        "--checkpoint-every",
        "0",
    ]);
    let (_, meta) = limn::io::film_exr::read_film(&out).unwrap();
    assert_eq!(meta.samples, 0..24);
}

#[test]
fn several_scenes_into_a_folder_with_stats_and_sets() {
    let dir = scratch("batch");
    let a = scene(&dir, "box");
    let b = scene(&dir, "gaussian");
    let out = dir.join("out");
    let stats = dir.join("stats.json");
    let o = ok(&[
        s(&a),
        s(&b),
        "-o",
        s(&out),
        "--set",
        "render.spp=3",
        "--stats",
        s(&stats),
    ]);
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(log.contains("Msamples/s"), "{log}");
    for name in ["scene-box", "scene-gaussian"] {
        let (w, h, _) = read_exr(&out.join(format!("{name}.exr")));
        assert_eq!((w, h), (40, 30));
        let js = std::fs::read_to_string(dir.join(format!("stats-{name}.json"))).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&js).unwrap_or_else(|e| panic!("{e}: {js}"));
        assert_eq!(v["settings"]["spp"], 3, "{js}");
        assert_eq!(v["samples"], 3600, "{js}");
        assert!(v["peak_memory_bytes"].is_u64(), "{js}");
        assert!(v["bvh"]["nodes"].is_u64(), "{js}");
    }
    // One bad scene among good ones: the good ones are written, exit 2.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[render]\nspp = 0\n").unwrap();
    let o = run(&[s(&a), s(&bad), "-o", s(&dir.join("out2"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(dir.join("out2/scene-box.exr").exists());
    // A bad --set value names the key.
    let o = run(&[
        s(&a),
        "-o",
        s(&dir.join("x.exr")),
        "--set",
        "camera.fov=200",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("camera.fov"));
}

#[test]
fn check_against_gates_with_exit_3() {
    let dir = scratch("check");
    let sc = scene(&dir, "box");
    let reference = dir.join("ref.exr");
    ok(&[
        s(&sc),
        "-o",
        s(&reference),
        "-q",
        "--spp",
        "64",
        "--seed",
        "5",
    ]);
    let out = dir.join("out.exr");
    ok(&[
        s(&sc),
        "-o",
        s(&out),
        "-q",
        "--check-against",
        s(&reference),
        "--max-relmse",
        "1",
    ]);
    let o = run(&[
        s(&sc),
        "-o",
        s(&out),
        "-q",
        "--check-against",
        s(&reference),
        "--max-relmse",
        "1e-9",
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn time_limit_and_target_error_stop_early_with_the_spp_reached() {
    let dir = scratch("budget");
    let sc = scene(&dir, "box");
    let out = dir.join("t.exr");
    let o = ok(&[
        s(&sc),
        "-o",
        s(&out),
        "--spp",
        "100000000",
        "--time-limit",
        "0.5",
        "--keep-sums",
    ]);
    let (_, meta) = limn::io::film_exr::read_film(&out).unwrap();
    assert!(meta.samples.end > 0 && meta.samples.end < 100_000_000);
    let log = String::from_utf8_lossy(&o.stderr);
    let said = format!(" holds {} spp, estimated relMSE ", meta.samples.end);
    assert!(log.contains(&said), "{log}");
    // The estimate a render's --stats JSON reports.
    let estimate = |js: &Path| -> f64 {
        let js = std::fs::read_to_string(js).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&js).unwrap_or_else(|e| panic!("{e}: {js}"));
        v["estimated_relmse"]
            .as_f64()
            .unwrap_or_else(|| panic!("{js}"))
    };
    // Resumed from 64 spp to 128, the estimate is the one of a render
    // straight to 128: the resumed film's samples are the first half.
    let part = dir.join("part.exr");
    ok(&[s(&sc), "-o", s(&part), "--spp", "64", "-q", "--keep-sums"]);
    let (straight, resumed) = (dir.join("straight.json"), dir.join("resumed.json"));
    let (s_exr, r_exr) = (dir.join("s.exr"), dir.join("r.exr"));
    let tail = ["--spp", "128", "--target-error", "1e-12", "-q"];
    let args = [s(&sc), "-o", s(&s_exr), "--stats", s(&straight)];
    ok(&[&args[..], &tail[..]].concat());
    let args = [s(&sc), "-o", s(&r_exr), "--stats", s(&resumed)];
    ok(&[&args[..], &tail[..], &["--resume", s(&part)][..]].concat());
    assert_eq!(estimate(&straight), estimate(&resumed));
    // The long render the errors are measured against.
    let reference = dir.join("ref.exr");
    ok(&[
        s(&sc),
        "-o",
        s(&reference),
        "--spp",
        "2048",
        "-q",
        "--seed",
        "77",
    ]);
    let b = limn::compare::read_rgb_exr(&reference).unwrap();
    // A target error: the render stops once its estimate is below it, and
    // the estimate is an upper bound on the real error that is not a loose
    // one. With independent samples the estimate is the per-pixel variance
    // over n, which predicts the real error (within 3×). With the default
    // Sobol' sampler that would overstate it (the samples of a pixel are
    // stratified), so the estimate compares the two halves of the samples
    // instead (render::convergence): it must be tighter than the variance
    // one on the same film, and still not below the real error.
    // The split estimate has one degree of freedom per pixel, so the Sobol'
    // check takes a larger image than the scene's 40 × 30 (there the real
    // error strays above the estimate on some seeds).
    let large = dir.join("ref-large.exr");
    let size = ["--width", "120", "--height", "90"];
    ok(&[
        &[
            s(&sc),
            "-o",
            s(&large),
            "--spp",
            "1024",
            "-q",
            "--seed",
            "77",
        ],
        &size[..],
    ]
    .concat());
    let b_large = limn::compare::read_rgb_exr(&large).unwrap();
    for sampler in ["independent", "sobol"] {
        let out = dir.join(format!("e-{sampler}.exr"));
        let stats = dir.join(format!("e-{sampler}.json"));
        let args = [
            s(&sc),
            "-o",
            s(&out),
            "--spp",
            "100000",
            "--target-error",
            "2e-3",
            "--sampler",
            sampler,
            "--keep-sums",
            "--stats",
            s(&stats),
        ];
        // The Sobol' check needs a scene where stratification lowers the
        // error well below what the variance predicts. Here that is so
        // with lights chosen uniformly; the default spatial choice leaves
        // the environment to BSDF sampling, which lowers this scene's
        // error 1.7× at 32 spp and leaves stratification less to gain.
        let uniform = ["--set", "render.light_selection=uniform"];
        let large_args = [&size[..], &uniform[..]].concat();
        let (b, extra) = if sampler == "sobol" {
            (&b_large, &large_args[..])
        } else {
            (&b, &[][..])
        };
        let o = ok(&[&args[..], extra].concat());
        // The summary says where it stopped.
        let log = String::from_utf8_lossy(&o.stderr);
        assert!(log.contains(" spp, estimated relMSE "), "{log}");
        let (f, meta) = limn::io::film_exr::read_film(&out).unwrap();
        assert!(meta.samples.end < 100_000);
        let est = estimate(&stats);
        assert!(est <= 2e-3, "{sampler}: {est}");
        let variance_estimate = f.estimated_relmse();
        let a = limn::compare::read_rgb_exr(&out).unwrap();
        let real = limn::compare::compare(&a, b).unwrap().relmse;
        if sampler == "independent" {
            assert_eq!(est, variance_estimate);
            assert!(
                real < 3.0 * est && real > est / 3.0,
                "{sampler}: estimated {est}, measured {real}"
            );
        } else {
            assert!(
                real < est && real > est / 3.0 && est < variance_estimate / 1.5,
                "{sampler}: estimated {est} (variance: {variance_estimate}), measured {real}"
            );
        }
    }
}

#[test]
fn huge_renders_are_refused_unless_allowed() {
    let dir = scratch("huge");
    let sc = scene(&dir, "box");
    let out = dir.join("out.exr");
    std::fs::write(&out, b"precious").unwrap();
    let o = run(&[
        s(&sc),
        "-o",
        s(&out),
        "--width",
        "100000",
        "--height",
        "100000",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        msg.contains("render.width") && msg.contains("--allow-huge"),
        "{msg}"
    );
    let o = run(&[s(&sc), "-o", s(&out), "--spp", "4000000000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("render.spp"));
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
}

#[test]
fn merge_check_lists_every_missing_part_and_the_merged_image_is_plain() {
    let dir = scratch("check");
    let sc = scene(&dir, "box");
    let crops = ["0,0,20,30", "20,0,40,30"];
    let ranges = ["0..4", "4..8", "8..16"];
    let piece = |c: usize, r: usize| dir.join(format!("p{c}-{r}.exr"));
    for (c, crop) in crops.iter().enumerate() {
        for (r, range) in ranges.iter().enumerate() {
            ok(&[
                s(&sc),
                "-o",
                s(&piece(c, r)),
                "--crop",
                crop,
                "--samples",
                range,
                "-q",
                "--spp",
                "16",
            ]);
        }
    }
    let check = |files: &[PathBuf]| {
        let mut args = vec!["merge", "--check", "--spp", "16"];
        args.extend(files.iter().map(|p| s(p)));
        String::from_utf8_lossy(&ok(&args).stdout).into_owned()
    };
    let all: Vec<PathBuf> = (0..2)
        .flat_map(|c| (0..3).map(move |r| (c, r)))
        .map(|(c, r)| piece(c, r))
        .collect();
    assert_eq!(check(&all), "complete\n");
    // A sample piece gone from the left crop, and the whole right crop.
    let some = vec![piece(0, 0), piece(0, 2)];
    assert_eq!(
        check(&some),
        "missing samples 4..8 crop 0,0,20,30\nmissing samples 0..16 crop 20,0,40,30\n"
    );
    // The last samples of every crop: only --spp says they are missing.
    let short: Vec<PathBuf> = (0..2).flat_map(|c| [piece(c, 0), piece(c, 1)]).collect();
    assert_eq!(
        check(&short),
        "missing samples 8..16 crop 0,0,20,30\nmissing samples 8..16 crop 20,0,40,30\n"
    );
    // Samples past --spp, and a piece given twice, are errors.
    let o = run(&[
        "merge",
        "--check",
        "--spp",
        "8",
        s(&piece(0, 0)),
        s(&piece(0, 2)),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("past --spp 8"));
    let o = run(&[
        "merge",
        "--check",
        "--spp",
        "16",
        s(&piece(0, 0)),
        s(&piece(0, 0)),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("given twice"));
    // --check needs --spp.
    assert_eq!(
        run(&["merge", "--check", s(&piece(0, 0))]).status.code(),
        Some(2)
    );

    // The merged EXR is what a full render writes (no sums) unless
    // --keep-sums, and its pixels are the full render's.
    let full = dir.join("full.exr");
    ok(&[s(&sc), "-o", s(&full), "-q", "--spp", "16"]);
    let plain = dir.join("merged.exr");
    let kept = dir.join("merged-sums.exr");
    for (out, keep) in [(&plain, false), (&kept, true)] {
        let mut args = vec!["merge", "-o", s(out)];
        if keep {
            args.push("--keep-sums");
        }
        args.extend(all.iter().map(|p| s(p)));
        ok(&args);
    }
    let channels = |p: &Path| {
        let img = exr::prelude::read_all_data_from_file(p).unwrap();
        let mut names: Vec<String> = img.layer_data[0]
            .channel_data
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        names.sort();
        names
    };
    assert_eq!(channels(&plain), channels(&full));
    assert!(channels(&kept).iter().any(|c| c.starts_with("limn.")));
    let o = ok(&["compare", s(&plain), s(&full), "--json"]);
    let j = String::from_utf8_lossy(&o.stdout);
    assert!(
        j.contains("\"mse\": 0e0"),
        "merged crops differ from the full render: {j}"
    );
    // A plain merged image cannot be merged or resumed further: it says so.
    let o = run(&["merge", s(&plain), "-o", s(&dir.join("again.exr"))]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn an_interrupted_png_render_says_it_cannot_be_resumed() {
    let dir = scratch("resume-png");
    let sc = scene(&dir, "box");
    for (name, resumable) in [("part.png", false), ("part.exr", true)] {
        let out = dir.join(name);
        let child = render_bin()
            .args([
                s(&sc),
                "-o",
                s(&out),
                "--spp",
                "10000000",
                "-q",
                "--threads",
                "1",
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(600));
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(130));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(out.is_file(), "{name}: {err}");
        assert_eq!(
            err.contains("continue with --resume"),
            resumable,
            "{name}: {err}"
        );
        assert_eq!(
            err.contains("cannot be resumed"),
            !resumable,
            "{name}: {err}"
        );
    }
}

#[test]
fn a_batch_exits_with_its_most_serious_failure() {
    // Bad input (2) outranks a failed check (3), whatever the order.
    let dir = scratch("ranking");
    let sc = scene(&dir, "box");
    let good = dir.join("good.toml");
    std::fs::copy(&sc, &good).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[render]\nwidth = -3\n").unwrap();
    let refs = dir.join("refs");
    std::fs::create_dir_all(&refs).unwrap();
    ok(&[
        s(&good),
        "-o",
        s(&refs.join("good.exr")),
        "-q",
        "--spp",
        "16",
        "--seed",
        "5",
    ]);
    let out = dir.join("out/");
    let check = ["--check-against", s(&refs), "--max-relmse", "1e-9", "-q"];
    let o = run(&[&[s(&good), "-o", s(&out)][..], &check[..]].concat());
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for order in [[s(&good), s(&bad)], [s(&bad), s(&good)]] {
        let o = run(&[&order[..], &["-o", s(&out)][..], &check[..]].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{order:?}: {err}");
        assert!(err.contains("2 of 2 scenes failed"), "{err}");
    }
}

#[test]
fn stats_json_stays_json_whatever_the_paths_hold() {
    // Names with characters that Rust's Debug escapes in ways JSON does
    // not accept (a control character, DEL, a quote, a backslash).
    let dir = scratch("stats-json");
    let sc = scene(&dir, "box");
    let odd = dir.join("odd \u{1}\u{7f}\"q\\ é.toml");
    std::fs::copy(&sc, &odd).unwrap();
    let stats = dir.join("s.json");
    ok(&[
        s(&odd),
        "-o",
        s(&dir.join("o.exr")),
        "-q",
        "--spp",
        "2",
        "--stats",
        s(&stats),
    ]);
    let js = std::fs::read_to_string(&stats).unwrap();
    let v: serde_json::Value = serde_json::from_str(&js).unwrap_or_else(|e| panic!("{e}: {js}"));
    assert_eq!(v["scene"].as_str(), Some(s(&odd)), "{js}");
    assert_eq!(v["settings"]["samples"], serde_json::json!([0, 2]), "{js}");
}

#[test]
fn multijitter_pieces_and_resumes_keep_the_spp_their_grid_is_laid_out_for() {
    // Under multijitter the grid is laid out for the render's spp: pieces
    // of one render merge into it (the same numbers in another grouping),
    // while samples of a render of another spp are another point set,
    // which merge and resume refuse, saying why.
    let dir = scratch("multijitter");
    let sc = scene(&dir, "box");
    let mj = ["--sampler", "multijitter", "-q"];
    let render = |out: &Path, more: &[&str]| {
        ok(&[&[s(&sc), "-o", s(out)][..], more, &mj[..]].concat());
    };
    let (a, b, full) = (dir.join("a.exr"), dir.join("b.exr"), dir.join("full.exr"));
    render(&a, &["--spp", "16", "--samples", "0..8"]);
    render(&b, &["--spp", "16", "--samples", "8..16"]);
    render(&full, &["--spp", "16", "--keep-sums"]);
    let merged = dir.join("merged.exr");
    ok(&["merge", "--keep-sums", s(&a), s(&b), "-o", s(&merged)]);
    let (m, f) = (film(&merged), film(&full));
    let bound = 2.0 * f64::EPSILON;
    for (p, q) in m.pixels.iter().zip(&f.pixels) {
        assert_eq!(p.count, q.count);
        assert!((p.weighted.y - q.weighted.y).abs() <= bound * q.weighted.y.abs());
    }
    // And the sampler matters: the default one's pixels differ.
    let sobol = dir.join("sobol.exr");
    ok(&[s(&sc), "-o", s(&sobol), "--spp", "16", "--keep-sums", "-q"]);
    assert_ne!(film(&sobol).pixels, f.pixels);
    // Samples 8..16 of a 32-spp render do not complete a 16-spp one.
    let c = dir.join("c.exr");
    render(&c, &["--spp", "32", "--samples", "8..16"]);
    let o = run(&["merge", s(&a), s(&c), "-o", s(&dir.join("m2.exr"))]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("multijitter"), "{err}");
    // A partial render resumes at its own spp, and to another is refused.
    let part = dir.join("part.exr");
    render(&part, &["--spp", "16", "--samples", "0..8", "--keep-sums"]);
    let resumed = dir.join("resumed.exr");
    render(
        &resumed,
        &["--spp", "16", "--resume", s(&part), "--keep-sums"],
    );
    for (p, q) in film(&resumed).pixels.iter().zip(&f.pixels) {
        assert_eq!(p.count, q.count);
        assert!((p.weighted.y - q.weighted.y).abs() <= bound * q.weighted.y.abs());
    }
    let o = run(&[
        &[s(&sc), "-o", s(&dir.join("r2.exr")), "--spp", "32"][..],
        &["--resume", s(&part)][..],
        &mj[..],
    ]
    .concat());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("continue with the partial render's --spp"),
        "{err}"
    );
}
