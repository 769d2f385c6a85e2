#!/usr/bin/env bash
# limn beside Mitsuba 3 (scalar_rgb and llvm_ad_rgb), in one run on one
# machine, scene by scene: the same scene, spp, max_depth, box filter and
# path tracer with MIS, all cores. Prints the median render seconds of
# each (render call only: no scene loading or JIT set-up for Mitsuba, no
# scene building for limn) and the ratios to limn.
#
#   scripts/measure/bench_vs_mitsuba.sh [--runs N] [--spp N] [--no-build] [scene.toml ...]
#
# Without scenes: the Cornell box (scripts/mitsuba/cornell-box.xml, 256x256,
# 256 spp). Other scenes are exported with `render export-mitsuba`. --spp
# sets both renderers' spp (default: the scene's). Each round runs limn
# as it is, limn with LIMN_NODE_TEST=baseline (the SSE2 node test), limn
# with LIMN_PATH_ENGINE=one-at-a-time (no wavefront), Mitsuba scalar_rgb
# and llvm_ad_rgb, one after the other, so that the machine's load
# changes alike for all five.
# Needs scripts/mitsuba_env.sh (a venv with Mitsuba 3.9 and, for
# llvm_ad_rgb, libllvm19). Not a test: report medians from the same run.
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=3 spp="" build=1 scenes=()
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --spp) spp="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    *) scenes+=("$1"); shift ;;
  esac
done
[ ${#scenes[@]} -eq 0 ] && scenes=(scenes/cornell-box.toml)
eval "$(scripts/mitsuba_env.sh)"
py="${LIMN_MITSUBA_VENV:-$(dirname "$PWD")/mitsuba-scratch/venv}/bin/python"
[ $build = 1 ] && cargo build --release --quiet
bin=./target/release/render
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

printf '%-16s %-26s %10s %12s %11s %14s\n' scene renderer seconds Msamples/s Mrays/s "time / limn"
for scene in "${scenes[@]}"; do
  name=$(basename "$scene" .toml)
  if [ "$name" = cornell-box ]; then
    xml=scripts/mitsuba/cornell-box.xml
  else
    $bin export-mitsuba "$scene" -o "$tmp/$name/" >/dev/null
    xml="$tmp/$name/scene.xml"
  fi
  spp_flag=() mi_spp=()
  [ -n "$spp" ] && spp_flag=(--spp "$spp") mi_spp=(--spp "$spp")
  # Rounds interleave the renderers (limn as it is, with the baseline node
  # test, one path at a time, Mitsuba scalar_rgb, llvm_ad_rgb), so a change in the
  # machine's load during the run slows them alike. Each Mitsuba round is
  # its own process rendering twice; the second render is timed (the first
  # pays for loading and, for llvm_ad_rgb, kernel compilation).
  mitsuba() { # variant -> seconds of the second render
    local out
    out=$("$py" scripts/measure/bench_mitsuba.py "$xml" --variant "$1" --runs 2 "${mi_spp[@]}" --json 2>&1) \
      || { printf 'bench_mitsuba.py failed (%s):\n%s\n' "$1" "$out" >&2; echo nan; return; }
    grep '^{' <<<"$out" | "$py" -c 'import json,sys; print(json.loads(sys.stdin.read())["runs"][1])'
  }
  secs=() mrays=() base_secs=() base_mrays=() one_secs=() one_mrays=() scalar_secs=() llvm_secs=() samples=0
  for _ in $(seq "$runs"); do
    for test in best baseline one; do
      node=best engine=wavefront
      [ $test = baseline ] && node=baseline
      [ $test = one ] && engine=one-at-a-time
      line=$(LIMN_NODE_TEST=$node LIMN_PATH_ENGINE=$engine $bin "$scene" -o "$tmp/limn.exr" "${spp_flag[@]}" 2>&1 >/dev/null | grep ' samples in ')
      s=$(sed -E 's/.* in ([0-9.]+) s \(.*/\1/' <<<"$line")
      r=$(sed -E 's/.*, ([0-9.]+) Mrays\/s.*/\1/' <<<"$line")
      case $test in
        best) secs+=("$s") mrays+=("$r") ;;
        baseline) base_secs+=("$s") base_mrays+=("$r") ;;
        one) one_secs+=("$s") one_mrays+=("$r") ;;
      esac
      samples=$(sed -E 's/.*: ([0-9]+) samples in.*/\1/' <<<"$line")
    done
    scalar_secs+=("$(mitsuba scalar_rgb)")
    llvm_secs+=("$(mitsuba llvm_ad_rgb)")
  done
  limn=$(printf '%s\n' "${secs[@]}" | median)
  limn_mrays=$(printf '%s\n' "${mrays[@]}" | median)
  base=$(printf '%s\n' "${base_secs[@]}" | median)
  base_mrays=$(printf '%s\n' "${base_mrays[@]}" | median)
  one=$(printf '%s\n' "${one_secs[@]}" | median)
  one_mrays=$(printf '%s\n' "${one_mrays[@]}" | median)
  scalar=$(printf '%s\n' "${scalar_secs[@]}" | median)
  llvm=$(printf '%s\n' "${llvm_secs[@]}" | median)
  for row in "limn:$limn:$limn_mrays" "limn, baseline node test:$base:$base_mrays" "limn, one path at a time:$one:$one_mrays" "mitsuba scalar_rgb:$scalar:-" "mitsuba llvm_ad_rgb:$llvm:-"; do
    IFS=: read -r who s r <<<"$row"
    awk -v sc="$name" -v n="$who" -v s="$s" -v r="$r" -v l="$limn" -v m="$samples" \
      'BEGIN { printf "%-16s %-26s %10.2f %12.2f %11s %14.2f\n", sc, n, s, m / s / 1e6, r, s / l }'
  done
done
echo "(median of $runs runs; $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $(date -u +%Y-%m-%d))"
