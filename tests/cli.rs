//! End to end through the `render` binary: every scene renders, bad input
//! of each kind exits 2 with a message naming its place, and a failed run
//! leaves an existing output file untouched.

mod common;
use common::cli::{run, stderr, GOOD, SPHERE};
use common::*;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn every_scene_renders() {
    let dir = scratch("scenes");
    let mut n = 0;
    for entry in std::fs::read_dir(root().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        n += 1;
        let out = dir.join(format!(
            "{}.exr",
            path.file_stem().unwrap().to_string_lossy()
        ));
        let o = run(&[
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--spp",
            "4",
            "--width",
            "64",
            "--height",
            "48",
        ]);
        assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
        let (w, h, px) = read_exr(&out);
        assert_eq!((w, h), (64, 48));
        assert!(px
            .iter()
            .all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)));
        let mean: f64 = px
            .iter()
            .map(|p| (p[0] + p[1] + p[2]) as f64 / 3.0)
            .sum::<f64>()
            / px.len() as f64;
        // Lit, and not blown out: every scene is exposed for display.
        assert!(mean > 0.01 && mean < 2.0, "{}: mean {mean}", path.display());
    }
    assert!(n >= 4, "expected at least four scenes, found {n}");
}

#[test]
fn png_output_and_aov_integrators() {
    let dir = scratch("png");
    let scene = root().join("scenes/cornell-box.toml");
    let out = dir.join("c.png");
    let o = run(&[
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--spp",
        "2",
        "--width",
        "32",
        "--height",
        "32",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        o.stderr.is_empty(),
        "--quiet prints nothing: {}",
        stderr(&o)
    );
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    for aov in ["normals", "albedo", "depth", "uv", "footprint"] {
        let out = dir.join(format!("{aov}.exr"));
        let o = run(&[
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--spp",
            "1",
            "--width",
            "16",
            "--height",
            "16",
            "--integrator",
            aov,
        ]);
        assert!(o.status.success(), "{aov}: {}", stderr(&o));
    }
    // Depth is in scene units: the back wall of the box is 4.9 from the eye
    // (just above the centre, clear of the tall block's edge, which crosses
    // the centre pixel).
    let (w, h, px) = read_exr(&dir.join("depth.exr"));
    let wall = px[(h / 2 - 2) * w + w / 2][0];
    assert!((wall - 4.9).abs() < 0.05, "depth above the centre {wall}");
}

/// A scene file in `dir` with `body`.
fn scene_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

/// GOOD with a blank line first: the line numbers below count it.
fn good() -> String {
    format!("\n{GOOD}")
}

/// Run with bad input: exit 2, the message names `needles`, and the
/// existing output file is untouched.
fn assert_bad_input(args: &[&str], out: &Path, needles: &[&str]) {
    std::fs::write(out, b"precious").unwrap();
    let o = run(args);
    let msg = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "args {args:?}: {msg}");
    for n in needles {
        assert!(msg.contains(n), "message should name {n:?}: {msg}");
    }
    assert!(!msg.contains("panicked"), "{msg}");
    assert_eq!(
        std::fs::read(out).unwrap(),
        b"precious",
        "output destroyed by a failed run"
    );
}

#[test]
fn bad_scenes_exit_2_naming_the_place() {
    let dir = scratch("bad");
    let out = dir.join("out.exr");
    let o = out.to_str().unwrap();
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "syntax.toml",
            good().replace("radius = 1", "radius = = 1"),
            vec!["syntax.toml:18"],
        ),
        (
            "unknown-key.toml",
            good().replace("radius = 1", "radius = 1\nradiuss = 2"),
            vec!["unknown-key.toml:19", "radiuss"],
        ),
        (
            "radius.toml",
            good().replace("radius = 1", "radius = -1"),
            vec!["radius.toml:18", "shapes[0].radius"],
        ),
        (
            "material.toml",
            good().replace("material = \"white\"", "material = \"whit\""),
            vec!["material.toml:19", "whit"],
        ),
        (
            "nan.toml",
            good().replace("fov = 40", "fov = nan"),
            vec!["nan.toml:10", "camera.fov"],
        ),
        (
            "fov.toml",
            good().replace("fov = 40", "fov = 180"),
            vec!["fov.toml:10", "camera.fov"],
        ),
        (
            "mesh.toml",
            good().replace(SPHERE, "type = \"mesh\"\nfile = \"missing.obj\""),
            vec!["missing.obj"],
        ),
        (
            "type.toml",
            good().replace("spp = 1", "spp = \"many\""),
            vec!["type.toml:5", "render.spp"],
        ),
    ];
    for (name, body, needles) in &cases {
        let s = scene_file(&dir, name, body);
        assert_bad_input(&[s.to_str().unwrap(), "-o", o], &out, needles);
    }
    // A malformed OBJ names the OBJ file and its line.
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap();
    let s = scene_file(
        &dir,
        "badobj.toml",
        &good().replace(SPHERE, "type = \"mesh\"\nfile = \"bad.obj\""),
    );
    assert_bad_input(&[s.to_str().unwrap(), "-o", o], &out, &["bad.obj:4"]);
    // An unreadable image texture names the image.
    std::fs::write(dir.join("tex.png"), b"not a png").unwrap();
    let s = scene_file(
        &dir,
        "tex.toml",
        &good().replace(
            "type = \"diffuse\"",
            "type = \"diffuse\"\nreflectance = { texture = \"image\", file = \"tex.png\" }",
        ),
    );
    assert_bad_input(&[s.to_str().unwrap(), "-o", o], &out, &["tex.png"]);
    // A missing scene file.
    assert_bad_input(
        &[dir.join("nope.toml").to_str().unwrap(), "-o", o],
        &out,
        &["nope.toml"],
    );
}

#[test]
fn bad_flags_exit_2() {
    let dir = scratch("flags");
    let out = dir.join("out.exr");
    let s = scene_file(&dir, "good.toml", &good());
    let s = s.to_str().unwrap();
    let o = out.to_str().unwrap();
    assert_bad_input(&[s, "-o", o, "--spp", "0"], &out, &["--spp"]);
    assert_bad_input(&[s, "-o", o, "--spp", "lots"], &out, &["--spp"]);
    assert_bad_input(&[s, "-o", o, "--max-depth", "0"], &out, &["--max-depth"]);
    assert_bad_input(&[s, "-o", o, "--threads", "0"], &out, &["--threads"]);
    assert_bad_input(&[s, "-o", o, "--integrator", "magic"], &out, &["magic"]);
    assert_bad_input(&[s, "-o", o, "--bogus"], &out, &["--bogus"]);
    let bad_ext = dir.join("out.jpg");
    std::fs::write(&bad_ext, b"precious").unwrap();
    let r = run(&[s, "-o", bad_ext.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(std::fs::read(&bad_ext).unwrap(), b"precious");
    // Missing -o.
    assert_eq!(run(&[s]).status.code(), Some(2));
}

/// What a message says of the value: from "must" to the value it got.
fn verdict(msg: &str) -> &str {
    let start = msg
        .find("must")
        .unwrap_or_else(|| panic!("no verdict in {msg}"));
    let rest = &msg[start..];
    let got = rest
        .find(", got ")
        .unwrap_or_else(|| panic!("no value in {msg}"));
    let end = got
        + 6
        + rest[got + 6..]
            .find([' ', ')', '\n'])
            .unwrap_or(rest.len() - got - 6);
    &rest[..end]
}

#[test]
fn a_typed_flag_says_what_its_scene_key_says_of_a_bad_value() {
    let dir = scratch("flag-rules");
    let mesh = good().replace(
        SPHERE,
        "type = \"mesh\"\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]\n\
         indices = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]\nsubdivision = { levels = 1 }",
    );
    let base = scene_file(&dir, "base.toml", &mesh);
    let out = dir.join("out.exr");
    for (flag, value, from, to) in [
        ("--spp", "0", "spp = 1", "spp = 0"),
        ("--width", "0", "width = 8", "width = 0"),
        ("--max-depth", "0", "spp = 1", "spp = 1\nmax_depth = 0"),
        ("--max-depth", "-2", "spp = 1", "spp = 1\nmax_depth = -2"),
        ("--subdiv-levels", "9", "levels = 1", "levels = 9"),
    ] {
        let arg = format!("{flag}={value}");
        let by_flag = run(&[base.to_str().unwrap(), "-o", out.to_str().unwrap(), &arg]);
        let keyed = scene_file(&dir, "keyed.toml", &mesh.replace(from, to));
        let by_key = run(&[keyed.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let (f, k) = (stderr(&by_flag), stderr(&by_key));
        assert_eq!(by_flag.status.code(), Some(2), "{flag} {value}: {f}");
        assert_eq!(by_key.status.code(), Some(2), "{to}: {k}");
        assert!(f.contains(flag), "{f}");
        assert_eq!(verdict(&f), verdict(&k), "{flag} {value}:\n{f}\n{k}");
    }
}

#[test]
fn good_run_replaces_output_and_an_output_in_a_missing_folder_is_refused() {
    let dir = scratch("write");
    let s = scene_file(&dir, "good.toml", &good());
    let out = dir.join("out.exr");
    std::fs::write(&out, b"old").unwrap();
    let o = run(&[s.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, _) = read_exr(&out);
    assert_eq!((w, h), (8, 8));
    // No temporary files are left behind.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    let o = run(&[
        s.to_str().unwrap(),
        "-o",
        dir.join("no/such/dir/out.exr").to_str().unwrap(),
    ]);
    // Refused before rendering, as a bad -o.
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
}

#[test]
fn help_explains() {
    let o = run(&["--help"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for word in [
        "--spp",
        "--seed",
        "--threads",
        "--max-depth",
        "--quiet",
        "--exposure",
        "Exit codes",
    ] {
        assert!(text.contains(word), "--help lacks {word}");
    }
}

/// `render info`'s BVH lines, which `scripts/measure/scaling.sh` parses: the
/// build by phase and the leaf blocks' memory, which only an AVX2
/// traversal builds (`LIMN_NODE_TEST=baseline` does without them).
#[test]
fn info_reports_the_bvh_build_by_phase_and_leaf_blocks_only_where_used() {
    // Enough primitives (2424) for the blocks to show in MiB.
    let scene = root().join("scenes/mesh-knot.toml");
    let info = |baseline: bool| {
        let mut cmd = common::cli::render_bin();
        cmd.args(["info", scene.to_str().unwrap()]);
        if baseline {
            cmd.env("LIMN_NODE_TEST", "baseline");
        } else {
            cmd.env_remove("LIMN_NODE_TEST");
        }
        let o = cmd.output().expect("render runs");
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8(o.stdout).unwrap()
    };
    // (BVH MiB, leaf-block MiB, node test) from the two lines.
    let parse = |text: &str| {
        let bvh = text
            .lines()
            .find(|l| l.starts_with("BVH: "))
            .expect("a BVH line");
        let build = text
            .lines()
            .find(|l| l.starts_with("BVH build: tree (obvhs) "))
            .expect("a BVH build line");
        for phase in ["reorder ", "f32 node boxes ", "leaf blocks "] {
            assert!(build.contains(phase), "{build}");
        }
        let number_before = |line: &str, unit: &str| -> f64 {
            let end = line
                .find(unit)
                .unwrap_or_else(|| panic!("{unit} in {line}"));
            let start = line[..end].rfind([' ', '(']).unwrap() + 1;
            line[start..end].trim().parse().unwrap()
        };
        let test = if bvh.contains("(Avx2 node test)") {
            "avx2"
        } else {
            "baseline"
        };
        (
            number_before(bvh, " MiB"),
            number_before(build, " MiB)"),
            test,
        )
    };
    let (base_mib, base_blocks, base_test) = parse(&info(true));
    assert_eq!(base_test, "baseline");
    assert_eq!(
        base_blocks, 0.0,
        "leaf blocks built for a baseline traversal"
    );
    let (mib, blocks, test) = parse(&info(false));
    if limn::accel::NodeTest::Avx2.available() {
        assert_eq!(test, "avx2");
        assert!(
            blocks > 0.0 && mib > base_mib,
            "{mib} MiB with {blocks} MiB of blocks against {base_mib}"
        );
    } else {
        assert_eq!((test, blocks), ("baseline", 0.0));
    }
}

#[test]
fn the_stratified_samplers_beat_independent_samples_at_equal_spp() {
    // The default sampler and multijitter against Mitsuba's reference: at
    // 64 spp on the Cornell box their relMSE is about 2.1× lower than
    // independent samples' (docs/tradeoff.md). Demanding 1.5× catches a draw
    // whose stratification is lost (a dimension reused, an order not
    // shuffled, a broken net, multijitter's grid not laid out for the spp).
    let dir = scratch("sampler");
    let scene = root().join("scenes/cornell-box.toml");
    let reference =
        limn::compare::read_rgb_exr(&root().join("reference_images/cornell-box.exr")).unwrap();
    let mut err = Vec::new();
    for sampler in ["independent", "sobol", "multijitter"] {
        let out = dir.join(format!("{sampler}.exr"));
        let o = run(&[
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--spp",
            "64",
            "--seed",
            "3",
            "--sampler",
            sampler,
            "-q",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let img = limn::compare::read_rgb_exr(&out).unwrap();
        err.push(limn::compare::compare(&img, &reference).unwrap().relmse);
    }
    assert!(
        err[0] > 1.5 * err[1] && err[0] > 1.5 * err[2],
        "relMSE independent {}, sobol {}, multijitter {}",
        err[0],
        err[1],
        err[2]
    );
}
