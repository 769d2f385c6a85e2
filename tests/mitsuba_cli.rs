//! The comparison commands through the `render` binary, on a convention
//! scene and its committed Mitsuba reference: `--check-against` exits 3 when
//! the render is further from the reference than `--max-relmse` allows and 0
//! when it is not, and `render compare` prints the metrics and writes a
//! heatmap PNG.

mod common;
use common::cli::run;
use common::*;
use std::path::PathBuf;
use std::process::Output;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn check_against_exits_3_when_too_strict_and_0_when_loose() {
    let dir = scratch("check-against");
    let scene = root().join("tests/scenes/filter-box.toml");
    let reference = root().join("reference_images/filter-box.exr");
    let out = dir.join("filter-box.exr");
    let args = |max: &str| {
        vec![
            scene.to_str().unwrap().to_string(),
            "-o".into(),
            out.to_str().unwrap().to_string(),
            "--spp".into(),
            "16".into(),
            "--quiet".into(),
            "--check-against".into(),
            reference.to_str().unwrap().to_string(),
            "--max-relmse".into(),
            max.into(),
        ]
    };
    let strict = args("1e-9");
    let o = run(&strict.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(3), "too strict: {}", text(&o));
    let msg = text(&o);
    assert!(msg.contains("relMSE"), "{msg}");
    // The image is written either way.
    assert!(out.exists());
    let loose = args("0.5");
    let o = run(&loose.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(0), "loose: {}", text(&o));
}

#[test]
fn compare_prints_the_metrics_and_writes_a_heatmap() {
    let dir = scratch("compare");
    let scene = root().join("tests/scenes/orientation.toml");
    let reference = root().join("reference_images/orientation.exr");
    let ours = dir.join("orientation.exr");
    let o = run(&[
        scene.to_str().unwrap(),
        "-o",
        ours.to_str().unwrap(),
        "--spp",
        "8",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let heatmap = dir.join("heat.png");
    let o = run(&[
        "compare",
        ours.to_str().unwrap(),
        reference.to_str().unwrap(),
        "--heatmap",
        heatmap.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    for key in [
        "MSE",
        "relMSE",
        "mean bias",
        "worst 4x4 block bias",
        "PSNR",
        "heatmap",
    ] {
        assert!(out.contains(key), "no {key:?} in:\n{out}");
    }
    // relMSE of an 8-spp render against a converged reference: noisy but
    // the right image (well below 1), and not zero.
    let relmse: f64 = out
        .lines()
        .find_map(|l| l.strip_prefix("relMSE "))
        .expect("relMSE line")
        .trim()
        .parse()
        .unwrap();
    assert!(relmse > 0.0 && relmse < 0.2, "relMSE {relmse}");
    // A PNG at least as large as the image (a legend may be added below it).
    let png = std::fs::read(&heatmap).expect("heatmap written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let be = |i: usize| u32::from_be_bytes(png[i..i + 4].try_into().unwrap());
    let (w, h) = (be(16), be(20));
    assert_eq!(w, 128, "heatmap width");
    assert!(h >= 96, "heatmap height {h}");

    // --json: one object with the same metrics.
    let o = run(&[
        "compare",
        ours.to_str().unwrap(),
        reference.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let json = String::from_utf8_lossy(&o.stdout).into_owned();
    let v: toml::Value = toml::from_str(&format!(
        "m = {}",
        json.trim().replace("\": ", "\" = ").replace("null", "nan")
    ))
    .unwrap_or_else(|e| panic!("{e}: {json}"));
    let got = v["m"]["relmse"].as_float().unwrap();
    assert!((got - relmse).abs() <= 1e-6 * relmse, "{got} vs {relmse}");
}

#[test]
fn the_export_gives_mitsuba_the_nearest_sampler_and_says_what_limn_uses() {
    // render.sampler changes only the noise: the export gives Mitsuba its
    // `independent` sampler with the scene's spp and seed, and says so
    // when limn's own is Sobol' (the default); limn's multijitter is
    // Mitsuba's, whose whole grid (16 × 16 for 256 spp) Mitsuba renders.
    let dir = scratch("export-sampler");
    let source = std::fs::read_to_string(root().join("scenes/cornell-box.toml")).unwrap();
    for (name, extra) in [
        ("default", ""),
        ("independent", "sampler = \"independent\"\n"),
        ("multijitter", "sampler = \"multijitter\"\n"),
        ("multijitter-200", "sampler = \"multijitter\"\n"),
    ] {
        let scene = dir.join(format!("{name}.toml"));
        let mut body = source.replacen("[render]\n", &format!("[render]\n{extra}"), 1);
        if name == "multijitter-200" {
            body = body.replacen("spp = 256\n", "spp = 200\n", 1);
        }
        assert!(
            body.contains("[render]\n"),
            "the scene has a [render] table"
        );
        std::fs::write(&scene, body).unwrap();
        let out = dir.join(name);
        let o = run(&[
            "export-mitsuba",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let xml = std::fs::read_to_string(out.join("scene.xml")).unwrap();
        let mitsuba = if name.starts_with("multijitter") {
            "multijitter"
        } else {
            "independent"
        };
        let tag = format!("<sampler type=\"{mitsuba}\">");
        assert_eq!(xml.matches(&tag).count(), 1, "{name}: {xml}");
        assert_eq!(xml.matches("<sampler ").count(), 1, "{name}: {xml}");
        let spp = if name == "multijitter-200" { 200 } else { 256 };
        let count = format!("<integer name=\"sample_count\" value=\"{spp}\"/>");
        assert!(xml.contains(&count), "{name}: {xml}");
        let says_sobol = xml.contains("render.sampler is \"sobol\"");
        assert_eq!(says_sobol, name == "default", "{name}: {xml}");
        // 200 fills no grid of 14 rows: Mitsuba renders 15 × 14 = 210.
        let says_grid = xml.contains("Mitsuba renders its whole grid, 15x14, 210 samples");
        assert_eq!(says_grid, name == "multijitter-200", "{name}: {xml}");
    }
}
