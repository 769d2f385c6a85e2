#!/usr/bin/env bash
# Render time against tile size (LIMN_TILE_SIZE, a benchmarking override of
# src/render/mod.rs's tile_size), interleaved rounds, median render seconds,
# and a check that every tile size gives the same pixels.
#
#   scripts/measure/tile_sizes.sh [ROUNDS] [SPP] [SCENE...]
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds="${1:-5}"; spp="${2:-64}"; shift 2 || true
scenes=("$@"); [ ${#scenes[@]} -gt 0 ] || scenes=(scenes/cornell-box.toml scenes/mesh-knot.toml)
cargo build --release --quiet
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
sizes=(8 16 32 64)
for r in $(seq "$rounds"); do
  for sc in "${scenes[@]}"; do
    for t in "${sizes[@]}"; do
      n=$(basename "$sc" .toml)
      LIMN_TILE_SIZE=$t ./target/release/render "$sc" -o "$tmp/$n-$t.exr" --spp "$spp" --quiet --stats "$tmp/$n-$t-$r.json"
    done
  done
done
printf '%-14s' scene; for t in "${sizes[@]}"; do printf '%10s' "tile $t"; done; echo "   same pixels"
for sc in "${scenes[@]}"; do
  n=$(basename "$sc" .toml)
  printf '%-14s' "$n"
  for t in "${sizes[@]}"; do
    for r in $(seq "$rounds"); do grep -o '"seconds": [0-9.e-]*' "$tmp/$n-$t-$r.json" | cut -d' ' -f2; done \
      | sort -g | awk '{a[NR]=$1} END {printf "%10.3f", a[int((NR+1)/2)]}'
  done
  same=yes
  for t in "${sizes[@]}"; do
    m=$(./target/release/render compare "$tmp/$n-$t.exr" "$tmp/$n-16.exr" --json | grep -o '"mse": [^,]*' | cut -d' ' -f2)
    [ "$m" = "0e0" ] || same="no (tile $t: mse $m)"
  done
  echo "   $same"
done
echo "($rounds interleaved rounds, $spp spp, $(nproc) cores, load $(cut -d' ' -f1 /proc/loadavg), $(date -u '+%Y-%m-%d %H:%M') UTC)"
