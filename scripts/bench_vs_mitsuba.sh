#!/usr/bin/env bash
# limn beside Mitsuba 3 on the Cornell box, in one run on one machine:
# 256x256, 256 spp, max_depth 8, box filter, all cores. Prints the median
# render seconds of each (render call only: no scene loading or JIT set-up
# for Mitsuba, no scene building for limn) and the ratios to limn.
#
#   scripts/bench_vs_mitsuba.sh [--runs N]
#
# Needs scripts/mitsuba_env.sh (a venv with Mitsuba 3.9 and, for
# llvm_ad_rgb, libllvm19). Not a test: report medians from the same run.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=3
[ "${1:-}" = "--runs" ] && runs="$2"
eval "$(scripts/mitsuba_env.sh)"
py="${LIMN_MITSUBA_VENV:-/work/mitsuba-scratch/venv}/bin/python"
cargo build --release --quiet
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

limn_secs=()
for _ in $(seq "$runs"); do
  line=$(./target/release/render scenes/cornell-box.toml -o "$tmp/limn.exr" 2>&1 >/dev/null | grep Msamples)
  limn_secs+=("$(sed -E 's/.* in ([0-9.]+) s \(.*/\1/' <<<"$line")")
done
limn=$(printf '%s\n' "${limn_secs[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')

mitsuba() { # variant -> median seconds over the runs after the first
  "$py" scripts/bench_mitsuba.py scripts/mitsuba/cornell-box.xml --variant "$1" --runs "$((runs + 1))" --json \
    | grep '^{' | "$py" -c 'import json,sys; print(json.loads(sys.stdin.read())["median_rest_s"])'
}
scalar=$(mitsuba scalar_rgb)
llvm=$(mitsuba llvm_ad_rgb)
samples=$((256 * 256 * 256))
printf '%-22s %10s %12s %14s\n' renderer seconds Msamples/s "time / limn"
for row in "limn:$limn" "mitsuba scalar_rgb:$scalar" "mitsuba llvm_ad_rgb:$llvm"; do
  name=${row%%:*}; s=${row##*:}
  awk -v n="$name" -v s="$s" -v l="$limn" -v m="$samples" 'BEGIN { printf "%-22s %10.2f %12.2f %14.2f\n", n, s, m / s / 1e6, s / l }'
done
echo "(median of $runs runs; $(nproc) cores; $(date -u +%Y-%m-%d))"
