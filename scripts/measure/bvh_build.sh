#!/usr/bin/env bash
# BVH build time against render time for obvhs's build presets
# (LIMN_BVH_BUILD=very-fast|fast|medium|slow, a benchmarking override of
# src/accel/bvh.rs's preset_for, which gives a scene very-fast under 8
# camera samples a primitive and medium from there on): median over
# interleaved rounds of the build (`render info`'s "built in") and of the
# render seconds at each spp. Not a test: the machine is shared, compare
# only numbers from one run.
#
#   scripts/measure/bvh_build.sh [ROUNDS] [SCENE [SUBDIV_LEVELS]]
#
# Default: 3 rounds of benches/scenes/spot-subdivision.toml at level 6
# (1.5 M triangles; needs ../shared/meshes), spp 16, 64 and 256 at 128×128.
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds="${1:-3}"; scene="${2:-benches/scenes/spot-subdivision.toml}"; levels="${3:-6}"
render="${LIMN_RENDER:-./target/release/render}"
[ -n "${LIMN_RENDER:-}" ] || cargo build --release --quiet
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
presets=(very-fast fast medium slow) spps=(16 64 256)
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
for r in $(seq "$rounds"); do
  for p in "${presets[@]}"; do
    LIMN_BVH_BUILD=$p "$render" info "$scene" --subdiv-levels "$levels" \
      | sed -nE 's/.*built in ([0-9.]+) ms.*/\1/p' >>"$tmp/build-$p"
    for s in "${spps[@]}"; do
      LIMN_BVH_BUILD=$p "$render" "$scene" -o "$tmp/out.exr" --subdiv-levels "$levels" \
        --width 128 --height 128 --spp "$s" --quiet --stats "$tmp/stats.json"
      grep -o '"seconds": [0-9.e-]*' "$tmp/stats.json" | head -1 | cut -d' ' -f2 >>"$tmp/render-$p-$s"
    done
  done
done
printf '%-8s %12s' preset "build ms"; for s in "${spps[@]}"; do printf '%14s' "render s @$s"; done; echo
for p in "${presets[@]}"; do
  printf '%-8s %12.1f' "$p" "$(median <"$tmp/build-$p")"
  for s in "${spps[@]}"; do printf '%14.3f' "$(median <"$tmp/render-$p-$s")"; done; echo
done
echo "$(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), $render"
