#!/usr/bin/env bash
# Render each scene at a fixed spp several times and print the median
# render seconds and Msamples/s (from the CLI's summary line).
#
#   scripts/measure/bench.sh [--runs N] [--spp N] [--threads N] [SCENE...]
#
# Defaults: 5 runs, the scenes' own spp, all cores, every scene in scenes/.
# Not a test: the machines are shared and noisy, so compare medians taken in
# the same run (scripts/measure/bench_vs_mitsuba.sh puts Mitsuba beside limn).
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=5; spp=""; threads=""; scenes=()
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --spp) spp="--spp $2"; shift 2 ;;
    --threads) threads="--threads $2"; shift 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
[ ${#scenes[@]} -gt 0 ] || scenes=(scenes/*.toml)
cargo build --release --quiet
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '%-28s %10s %12s %6s\n' scene seconds Msamples/s runs
for s in "${scenes[@]}"; do
  lines=""
  for _ in $(seq "$runs"); do
    # The summary line: "... N samples in S s (M Msamples/s, ...".
    line=$(./target/release/render "$s" -o "$out/x.exr" $spp $threads 2>&1 >/dev/null | grep 'Msamples/s' | tail -1)
    lines+="$line"$'\n'
  done
  printf '%s' "$lines" | python3 -c '
import re, statistics, sys
secs, rates = [], []
for l in sys.stdin:
    m = re.search(r"in ([0-9.]+) s \(([0-9.]+) Msamples/s", l)
    if m:
        secs.append(float(m.group(1))); rates.append(float(m.group(2)))
name = sys.argv[1]
if not secs:
    print(f"{name:<28} failed"); sys.exit(0)
print(f"{name:<28} {statistics.median(secs):10.3f} {statistics.median(rates):12.3f} {len(secs):6d}")
' "$(basename "$s" .toml)"
done
