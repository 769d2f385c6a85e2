#!/usr/bin/env bash
# How limn scales on this machine, in one run:
#   - render time against triangle count: Spot's control mesh
#     (benches/scenes/spot-subdivision.toml) at Loop subdivision levels
#     0..7, 372 to 6.1 million triangles, fixed spp;
#   - BVH build time against triangle count, the same meshes;
#   - render time against threads: the bunny (benches/scenes/bunny.toml).
# Medians of --runs runs. Writes docs/data/scaling-*.csv and, with the
# Mitsuba venv's matplotlib, docs/images/scaling-*.png
# (scripts/measure/scaling_plots.py). Needs ../shared/meshes. Not a test.
#
#   scripts/measure/scaling.sh [--runs N] [--spp N] [--max-level L] [--max-threads T]
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=3 spp=16 max_level=7 max_threads=4
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --spp) spp="$2"; shift 2 ;;
    --max-level) max_level="$2"; shift 2 ;;
    --max-threads) max_threads="$2"; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
cargo build --release --quiet
bin=./target/release/render
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
# "... N samples in S s (A Msamples/s, R Mrays/s; T s in all)" -> "S R"
render_secs_mrays() { sed -E 's/.* in ([0-9.]+) s \([0-9.]+ Msamples\/s, ([0-9.]+) Mrays\/s.*/\1 \2/'; }

scene=benches/scenes/spot-subdivision.toml
csv=docs/data/scaling-triangles.csv
echo "level,triangles,bvh_build_ms,render_s,mrays_per_s,tree_ms,reorder_ms,node_boxes_ms,leaf_blocks_ms,bvh_mib,leaf_blocks_mib" >"$csv"
for level in $(seq 0 "$max_level"); do
  builds=() secs=() mrays=() tris=0 phases=() mib=""
  for _ in $(seq "$runs"); do
    info=$($bin info "$scene" --subdiv-levels "$level")
    tris=$(sed -nE 's/^BVH: ([0-9]+) primitives.*/\1/p' <<<"$info")
    builds+=("$(sed -nE 's/.*built in ([0-9.]+) ms.*/\1/p' <<<"$info")")
    # "BVH build: tree (obvhs) A ms, reorder B ms, f32 node boxes C ms, leaf blocks D ms (E MiB)"
    phases+=("$(sed -nE 's/^BVH build: tree \(obvhs\) ([0-9.]+) ms, reorder ([0-9.]+) ms, f32 node boxes ([0-9.]+) ms, leaf blocks ([0-9.]+) ms \(([0-9.]+) MiB\).*/\1 \2 \3 \4 \5/p' <<<"$info")")
    mib=$(sed -nE 's/^BVH: .*, ([0-9.]+) MiB, built.*/\1/p' <<<"$info")
    read -r s r < <($bin "$scene" -o "$tmp/s.exr" --spp "$spp" --subdiv-levels "$level" 2>&1 >/dev/null \
      | grep ' samples in ' | render_secs_mrays)
    secs+=("$s") mrays+=("$r")
  done
  # Each phase's median over the runs, and the (fixed) leaf-block size.
  ph=""
  for col in 1 2 3 4; do
    ph="$ph,$(printf '%s\n' "${phases[@]}" | awk -v c=$col '{print $c}' | median)"
  done
  lb=$(printf '%s\n' "${phases[0]}" | awk '{print $5}')
  row="$level,$tris,$(printf '%s\n' "${builds[@]}" | median),$(printf '%s\n' "${secs[@]}" | median),$(printf '%s\n' "${mrays[@]}" | median)$ph,$mib,$lb"
  echo "$row" | tee -a "$csv"
done

scene=benches/scenes/bunny.toml
csv=docs/data/scaling-threads.csv
echo "threads,render_s,mrays_per_s" >"$csv"
for threads in $(seq 1 "$max_threads"); do
  secs=() mrays=()
  for _ in $(seq "$runs"); do
    read -r s r < <($bin "$scene" -o "$tmp/b.exr" --spp "$spp" --threads "$threads" 2>&1 >/dev/null \
      | grep ' samples in ' | render_secs_mrays)
    secs+=("$s") mrays+=("$r")
  done
  echo "$threads,$(printf '%s\n' "${secs[@]}" | median),$(printf '%s\n' "${mrays[@]}" | median)" | tee -a "$csv"
done
echo "(median of $runs runs, $spp spp; $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $(date -u +%Y-%m-%dT%H:%MZ))" \
  | tee docs/data/scaling-conditions.txt

py="${LIMN_MITSUBA_VENV:-$(dirname "$PWD")/mitsuba-scratch/venv}/bin/python"
if [ -x "$py" ]; then
  "$py" scripts/measure/scaling_plots.py
else
  echo "no matplotlib ($py): plots not made" >&2
fi
