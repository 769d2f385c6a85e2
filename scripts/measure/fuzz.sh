#!/usr/bin/env bash
# Fuzz the scene parser and the OBJ, glTF and image loaders for a bounded
# time (not part of CI). Every crash, hang or memory blow-up found is
# minimised and copied to tests/inputs/, which tests/bad_input.rs replays
# (each must load to an error, never a panic).
#
#   scripts/measure/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
#
# Default: 120 s for each of scene, obj, gltf, image, each run within
# LIMN_FUZZ_RSS_MB (default 2048) of memory. With a nightly
# toolchain and cargo-fuzz (`cargo install cargo-fuzz`) it runs libFuzzer
# (fuzz/); otherwise the stable mutation fuzzer in examples/fuzz.rs, which
# runs the same harness (fuzz/harness.rs).
set -euo pipefail
cd "$(dirname "$0")/../.."
secs="${1:-120}"; shift || true
targets=("$@"); [ ${#targets[@]} -gt 0 ] || targets=(scene obj gltf image)
# Memory per run: a file that makes a loader allocate what it claims,
# past this, is a finding (LIMN_FUZZ_RSS_MB to change it).
rss_mb="${LIMN_FUZZ_RSS_MB:-2048}"

# Seeds: the repository's own scenes, meshes and images, and the inputs
# found before.
seed() {
  local t="$1" dir="fuzz/corpus/$1"
  mkdir -p "$dir"
  case "$t" in
    scene) cp scenes/*.toml tests/inputs/*.toml "$dir"/ 2>/dev/null || true ;;
    obj)   cp scenes/meshes/*.obj tests/inputs/*.obj "$dir"/ 2>/dev/null || true ;;
    gltf)  cp scenes/meshes/*.gltf tests/inputs/*.gltf tests/inputs/*.glb "$dir"/ 2>/dev/null || true ;;
    image) cp tests/inputs/*.png tests/inputs/*.jpg tests/inputs/*.exr "$dir"/ 2>/dev/null || true
           # Small seeds run fastest: 6x4 PNG and EXR images rendered here.
           cargo build --release --quiet
           for f in png exr; do
             ./target/release/render scenes/cornell-box.toml -o "$dir/seed.$f" \
               --width 6 --height 4 --spp 1 --quiet || true
           done ;;
  esac
}

ext_of() {
  case "$1" in
    scene) echo toml ;; obj) echo obj ;; image) echo png ;;
    gltf) if head -c 4 "$2" | grep -q glTF; then echo glb; else echo gltf; fi ;;
  esac
}

# Keep a finding: named by target and content hash, with the extension the
# replay test loads it by.
keep() {
  local t="$1" f="$2" ext
  ext=$(ext_of "$t" "$f")
  if [ "$t" = image ]; then
    if head -c 4 "$f" | od -An -tx1 | grep -q "76 2f 31 01"; then ext=exr;
    elif head -c 2 "$f" | od -An -tx1 | grep -q "ff d8"; then ext=jpg; fi
  fi
  local dest="tests/inputs/fuzz-$t-$(sha1sum "$f" | cut -c1-12).$ext"
  cp "$f" "$dest"
  echo "  kept $dest"
}

if rustup toolchain list 2>/dev/null | grep -q nightly && cargo fuzz --version >/dev/null 2>&1; then
  echo "libFuzzer (cargo +nightly fuzz), ${secs}s per target"
  for t in "${targets[@]}"; do
    seed "$t"
    mkdir -p "fuzz/artifacts/$t"
    # Dictionaries: the scene format's words, PNG/JPEG/EXR headers, glTF's
    # keys and GLB header.
    dict=(); [ -f "fuzz/$t.dict" ] && dict=(-dict="$t.dict")
    echo "== $t"
    # -timeout: a run longer than 10 s is a hang; -rss_limit_mb: memory
    # blow-ups are findings too. Failures do not stop the other targets.
    (cd fuzz && cargo +nightly fuzz run -O "$t" "corpus/$t" -- \
        -max_total_time="$secs" -timeout=10 -rss_limit_mb="$rss_mb" -malloc_limit_mb="$rss_mb" \
        -print_final_stats=1 \
        ${dict[@]+"${dict[@]}"} -artifact_prefix="artifacts/$t/") || true
    for a in fuzz/artifacts/"$t"/*; do
      [ -f "$a" ] || continue
      min="$a.min"
      (cd fuzz && cargo +nightly fuzz tmin -O "$t" "../$a" -- -runs=2000 -exact_artifact_path="../$min") \
        >/dev/null 2>&1 || cp "$a" "$min"
      keep "$t" "$min"
      rm -f "$a" "$min"
    done
  done
else
  echo "no nightly toolchain or cargo-fuzz: the stable mutation fuzzer, ${secs}s per target"
  cargo build --release --example fuzz --quiet
  for t in "${targets[@]}"; do
    seed "$t"
    mkdir -p "fuzz/artifacts/$t"
    echo "== $t"
    # The same memory limit, as an address-space cap (allocation past it
    # aborts the run, which keeps the input as a finding).
    if ! (ulimit -v $((rss_mb * 1024)); exec ./target/release/examples/fuzz "$t" "fuzz/corpus/$t" "fuzz/artifacts/$t" "$secs"); then
      # It aborted (or timed out): the input it was running is .last.
      [ -f "fuzz/artifacts/$t/.last" ] && mv "fuzz/artifacts/$t/.last" "fuzz/artifacts/$t/aborted"
    fi
    for a in fuzz/artifacts/"$t"/*; do
      [ -f "$a" ] || continue
      keep "$t" "$a"
      rm -f "$a"
    done
  done
fi
echo "done; run 'cargo test --release --test bad_input' to replay tests/inputs/"
