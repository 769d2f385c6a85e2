//! A deterministic mutation fuzzer for the stable toolchain, running the
//! same harness as the libFuzzer targets (fuzz/harness.rs); scripts/measure/fuzz.sh
//! uses it when no nightly toolchain or cargo-fuzz is at hand.
//!
//! `fuzz TARGET CORPUS_DIR ARTIFACT_DIR SECONDS [SEED]`
//!
//! TARGET is scene, obj, gltf or image. Inputs are the corpus files mutated
//! by bit flips, interesting bytes and numbers, chunk deletion, duplication
//! and splicing, and (for scenes) tokens of the scene format. A panic
//! writes the input to ARTIFACT_DIR and fuzzing goes on; an input that runs
//! for more than 10 s is written there and the process exits with 1. Each
//! input is also written to ARTIFACT_DIR/.last before it runs, so that one
//! that aborts the process (an allocation failure) is not lost.

#[path = "../fuzz/harness.rs"]
mod harness;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        limn::sampling::sampler::mix64(self.0)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const TOKENS: &[&str] = &[
    "[render]",
    "[camera]",
    "[materials.m]",
    "[[shapes]]",
    "[[lights]]",
    "[environment]",
    "width = ",
    "spp = ",
    "max_depth = ",
    "eye = [0, 0, 5]",
    "look_at = [0, 0, 0]",
    "fov = ",
    "type = \"sphere\"",
    "type = \"mesh\"",
    "type = \"rectangle\"",
    "type = \"diffuse\"",
    "type = \"dielectric\"",
    "type = \"conductor\"",
    "radius = ",
    "center = ",
    "material = \"m\"",
    "emission = ",
    "positions = [[0,0,0],[1,0,0],[0,1,0]]",
    "indices = [[0,1,2]]",
    "transform = { matrix = [",
    "transform = { scale = ",
    "subdivision = { levels = ",
    "f 1 2 3\n",
    "v 0 0 0\n",
    "vt 0 0\n",
    "vn 0 0 1\n",
    "f -1 -2 -3\n",
    "\"accessors\"",
    "\"bufferViews\"",
    "\"byteLength\":",
    "\"count\":",
    "\"uri\":\"data:application/octet-stream;base64,",
    "IHDR",
    "IDAT",
    "channels",
    "dataWindow",
];

const NUMBERS: &[&str] = &[
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-308",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "1e999",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967295",
    "4294967296",
    "65536",
    "255",
    "-1",
    "1e7",
    "1e-7",
];

fn mutate(input: &[u8], others: &[Vec<u8>], scene: bool, rng: &mut Rng) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(8) {
        let len = v.len();
        match rng.below(if scene { 9 } else { 7 }) {
            0 if len > 0 => {
                let i = rng.below(len);
                v[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                v[i] = [0u8, 0xff, 0x7f, 0x80, b'9', b'-', b'.', b'['][rng.below(8)];
            }
            2 if len > 0 => {
                // Overwrite 1, 2, 4 or 8 bytes with an extreme integer.
                let w = [1usize, 2, 4, 8][rng.below(4)].min(len);
                let i = rng.below(len - w + 1);
                let x: u64 =
                    [0, u64::MAX, 0x7fff_ffff, 0x8000_0000, 0xffff_fffe, 1 << 40][rng.below(6)];
                v[i..i + w].copy_from_slice(&x.to_le_bytes()[..w]);
            }
            3 if len > 1 => {
                let a = rng.below(len);
                let b = (a + 1 + rng.below(64)).min(len);
                v.drain(a..b);
            }
            4 if len > 0 => {
                let a = rng.below(len);
                let b = (a + 1 + rng.below(256)).min(len);
                let chunk = v[a..b].to_vec();
                let at = rng.below(len + 1);
                v.splice(
                    at..at,
                    chunk
                        .iter()
                        .cycle()
                        .take(chunk.len() * (1 + rng.below(4)))
                        .copied(),
                );
            }
            5 if !others.is_empty() => {
                let o = &others[rng.below(others.len())];
                if !o.is_empty() {
                    let a = rng.below(o.len());
                    let b = (a + 1 + rng.below(512)).min(o.len());
                    let at = rng.below(len + 1);
                    v.splice(at..at, o[a..b].iter().copied());
                }
            }
            6 if len > 0 => {
                // Truncate.
                v.truncate(rng.below(len));
            }
            7 => {
                let t = TOKENS[rng.below(TOKENS.len())].as_bytes();
                let at = line_start(&v, rng.below(len + 1));
                v.splice(at..at, t.iter().chain(b"\n").copied());
            }
            8 => {
                // Replace a number with an extreme one.
                if let Some((a, b)) = number_at(&v, rng.below(len + 1)) {
                    let n = NUMBERS[rng.below(NUMBERS.len())].as_bytes();
                    v.splice(a..b, n.iter().copied());
                }
            }
            _ => {}
        }
    }
    v.truncate(1 << 20);
    v
}

fn line_start(v: &[u8], mut i: usize) -> usize {
    while i > 0 && v[i - 1] != b'\n' {
        i -= 1;
    }
    i
}

fn number_at(v: &[u8], from: usize) -> Option<(usize, usize)> {
    let is_num = |c: u8| c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'e';
    let a = (from..v.len()).find(|&i| v[i].is_ascii_digit())?;
    let mut s = a;
    while s > 0 && is_num(v[s - 1]) {
        s -= 1;
    }
    let mut e = a;
    while e < v.len() && is_num(v[e]) {
        e += 1;
    }
    Some((s, e))
}

fn save(dir: &Path, kind: &str, input: &[u8]) -> PathBuf {
    let h = input.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    let p = dir.join(format!("{kind}-{h:016x}"));
    let _ = std::fs::write(&p, input);
    p
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 5 {
        eprintln!("usage: fuzz TARGET CORPUS_DIR ARTIFACT_DIR SECONDS [SEED]");
        std::process::exit(2);
    }
    let target = args[1].as_str();
    let run: fn(&[u8]) = match target {
        "scene" => harness::scene,
        "obj" => harness::obj,
        "gltf" => harness::gltf,
        "image" => harness::image,
        _ => {
            eprintln!("unknown target {target}");
            std::process::exit(2);
        }
    };
    let corpus: Vec<Vec<u8>> = std::fs::read_dir(&args[2])
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter(|e| e.path().is_file())
                .filter_map(|e| std::fs::read(e.path()).ok())
                .collect()
        })
        .unwrap_or_default();
    let corpus = if corpus.is_empty() {
        vec![Vec::new()]
    } else {
        corpus
    };
    let artifacts = PathBuf::from(&args[3]);
    let _ = std::fs::create_dir_all(&artifacts);
    let seconds: u64 = args[4].parse().unwrap_or(60);
    let mut rng = Rng(args.get(5).and_then(|s| s.parse().ok()).unwrap_or(1));

    // A watchdog for hangs: the time the current input started, in ms.
    let started = Arc::new(AtomicU64::new(u64::MAX));
    let clock = Instant::now();
    {
        let started = started.clone();
        let artifacts = artifacts.clone();
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(500));
            let s = started.load(Ordering::Relaxed);
            if s != u64::MAX && clock.elapsed().as_millis() as u64 > s + 10_000 {
                let last = std::fs::read(artifacts.join(".last")).unwrap_or_default();
                let p = save(&artifacts, "timeout", &last);
                eprintln!("an input ran for more than 10 s: {}", p.display());
                std::process::exit(1);
            }
        });
    }
    std::panic::set_hook(Box::new(|_| {}));
    let (mut execs, mut panics) = (0u64, 0u64);
    let deadline = clock + Duration::from_secs(seconds);
    let scene = target == "scene";
    while Instant::now() < deadline {
        let base = &corpus[rng.below(corpus.len())];
        let input = mutate(base, &corpus, scene, &mut rng);
        let _ = std::fs::write(artifacts.join(".last"), &input);
        started.store(clock.elapsed().as_millis() as u64, Ordering::Relaxed);
        let r = catch_unwind(AssertUnwindSafe(|| run(&input)));
        started.store(u64::MAX, Ordering::Relaxed);
        execs += 1;
        if r.is_err() {
            panics += 1;
            let p = save(&artifacts, "crash", &input);
            eprintln!("panic: {}", p.display());
        }
    }
    let _ = std::fs::remove_file(artifacts.join(".last"));
    eprintln!("{target}: {execs} inputs in {seconds} s, {panics} panics");
}
