#!/usr/bin/env bash
# Two builds of `render` on the same scenes, rounds interleaved (A, B, A,
# B, ...), so both see the same machine load: median render seconds of
# each and the median of the per-round ratios B/A. For before/after
# measurements of a change: build the old commit elsewhere (for example
# `git worktree add ../old HEAD~1 && (cd ../old && cargo build --release)`)
# and pass its binary as A.
#
#   scripts/measure/ab.sh [--runs N] [--spp N] [--threads N] A_BIN B_BIN SCENE...
#
# Also checks that A and B render the same pixels (`render compare`, MSE 0),
# which holds for pure speed changes. Not a test: report medians and ratios.
set -euo pipefail
runs=7 flags=()
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --spp) flags+=(--spp "$2"); shift 2 ;;
    --threads) flags+=(--threads "$2"); shift 2 ;;
    *) break ;;
  esac
done
[ $# -ge 3 ] || { echo "usage: $0 [--runs N] [--spp N] [--threads N] A_BIN B_BIN SCENE..." >&2; exit 2; }
a="$1" b="$2"; shift 2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
median() { sort -g | awk '{v[NR]=$1} END {print (NR%2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}'; }
secs() { sed -E 's/.* samples in ([0-9.]+) s .*/\1/' <<<"$1"; }
printf '%-22s %9s %9s %9s %8s  %s\n' scene A_s B_s B/A load pixels
for scene in "$@"; do
  as=() bs=() rs=()
  for _ in $(seq "$runs"); do
    la=$("$a" "$scene" -o "$tmp/a.exr" "${flags[@]}" 2>&1 >/dev/null | grep ' samples in ' | tail -1)
    lb=$("$b" "$scene" -o "$tmp/b.exr" "${flags[@]}" 2>&1 >/dev/null | grep ' samples in ' | tail -1)
    sa=$(secs "$la") sb=$(secs "$lb")
    as+=("$sa") bs+=("$sb") rs+=("$(awk -v a="$sa" -v b="$sb" 'BEGIN {print b/a}')")
  done
  same=$("$b" compare "$tmp/a.exr" "$tmp/b.exr" | awk '/^MSE/ {print ($2 == 0) ? "same" : "DIFFER (MSE " $2 ")"}')
  printf '%-22s %9.3f %9.3f %9.3f %8s  %s\n' "$(basename "$scene" .toml)" \
    "$(printf '%s\n' "${as[@]}" | median)" "$(printf '%s\n' "${bs[@]}" | median)" \
    "$(printf '%s\n' "${rs[@]}" | median)" "$(cut -d' ' -f1 /proc/loadavg)" "$same"
done
