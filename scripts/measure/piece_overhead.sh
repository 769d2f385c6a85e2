#!/bin/bash
# What a piece costs beyond its samples: each piece parses the scene,
# subdivides, builds the BVH and writes its film, whatever share of the
# samples it renders. For each scene: the start-up o (whole-process seconds
# minus render seconds of one pass, median of ROUNDS runs), and the parallel
# efficiency T / (T + N·o) of a render of T = 60 s single-machine time cut
# into N = 4, 16, 64 pieces. With --validate N SPP: also render the first
# scene in N sample pieces one after another and as one run, and report
# the measured efficiency (one run's seconds over the pieces' sum).
#
#   scripts/measure/piece_overhead.sh [--rounds R] [--threads T] [--validate N SPP] SCENE[:ARGS]...
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
render=${LIMN_RENDER:-$root/target/release/render}
rounds=3 threads=1 validate=""
while [ $# -gt 0 ]; do
    case $1 in
        --rounds) rounds=$2; shift 2 ;;
        --threads) threads=$2; shift 2 ;;
        --validate) validate="$2 $3"; shift 3 ;;
        *) break ;;
    esac
done
[ $# -ge 1 ] || { sed -n '2,13p' "$0"; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
wall_and_render() { # ARGS... -> "wall render"
    local t0 t1
    t0=$(date +%s.%N)
    "$render" "$@" -o "$tmp/p.exr" -q --threads "$threads" --stats "$tmp/s.json" >/dev/null
    t1=$(date +%s.%N)
    python3 -c "import json,sys; print(float(sys.argv[2]) - float(sys.argv[1]), json.load(open(sys.argv[3]))['seconds'])" "$t0" "$t1" "$tmp/s.json"
}
echo "machine: $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); $threads threads a piece; $(date -u +%FT%TZ)"
printf '%-48s %10s %8s %8s %8s\n' scene "start-up" "N=4" "N=16" "N=64"
for spec in "$@"; do
    scene=${spec%%:*}
    extra=()
    [ "$spec" = "$scene" ] || read -r -a extra <<<"${spec#*:}"
    os=()
    for _ in $(seq 1 "$rounds"); do
        read -r wall secs < <(wall_and_render "$scene" "${extra[@]}" --spp 1024 --samples 0..8)
        os+=("$(python3 -c "print(max($wall - $secs, 0))")")
    done
    o=$(printf '%s\n' "${os[@]}" | sort -g | sed -n "$(((rounds + 1) / 2))p")
    python3 - "$spec" "$o" <<'PY'
import sys
spec, o = sys.argv[1], float(sys.argv[2])
eff = [60 / (60 + n * o) for n in (4, 16, 64)]
print(f"{spec:<48} {o:9.2f}s " + " ".join(f"{e:8.0%}" for e in eff))
PY
done
if [ -n "$validate" ]; then
    read -r n spp <<<"$validate"
    spec=$1 scene=${1%%:*}
    extra=()
    [ "$spec" = "$scene" ] || read -r -a extra <<<"${spec#*:}"
    read -r one _ < <(wall_and_render "$scene" "${extra[@]}" --spp "$spp")
    sum=0
    for i in $(seq 0 $((n - 1))); do
        a=$((i * spp / n)) b=$(((i + 1) * spp / n))
        read -r wall _ < <(wall_and_render "$scene" "${extra[@]}" --spp "$spp" --samples "$a..$b")
        sum=$(python3 -c "print($sum + $wall)")
    done
    python3 - "$scene" "$one" "$n" "$sum" <<'PY'
import sys
scene, one, n, total = sys.argv[1], float(sys.argv[2]), sys.argv[3], float(sys.argv[4])
print(f"measured: {scene} one run {one:.1f}s, {n} pieces {total:.1f}s in all: efficiency {one / total:.0%}")
PY
fi
