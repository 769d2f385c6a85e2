#!/usr/bin/env bash
# Speed against accuracy: limn over spp and its speed/error knobs, with
# Mitsuba 3 (llvm_ad_rgb with each of its samplers, and scalar_rgb) beside
# it in the same run.
#
#   scripts/measure/tradeoff.sh [--quick] [ARGS for scripts/measure/tradeoff.py]
#
# Writes out/tradeoff/tradeoff.csv and summary.md, and the plots to
# docs/images/tradeoff-*.png (docs/tradeoff.md explains them). The
# convergence study alone (spp up to 1024, four seeds, six scenes) takes
# about an hour on 2 cores, before the knob studies; --quick (spp up to 64,
# limn's references at 1024 spp) a fraction of that.
# `scripts/measure/tradeoff.py --help` lists the studies and options. Not a test.
set -euo pipefail
cd "$(dirname "$0")/../.."
quick=()
if [ "${1:-}" = "--quick" ]; then quick=(--max-spp 64 --ref-spp 1024 --headline-spp 64); shift; fi
[ -n "${LIMN_RENDER:-}" ] || cargo build --release --quiet
mpy=()
if env_lines="$(scripts/mitsuba_env.sh 2>/dev/null)"; then
  eval "$env_lines"
  py="$LIMN_MITSUBA_VENV/bin/python"
  mpy=(--mitsuba-python "$py")
else
  echo "tradeoff.sh: no Mitsuba venv (scripts/mitsuba_env.sh failed): limn only" >&2
  py="${LIMN_MITSUBA_VENV:-$(dirname "$PWD")/mitsuba-scratch/venv}/bin/python"
  [ -x "$py" ] || py=python3
fi
"$py" -c 'import matplotlib' 2>/dev/null ||
  "$py" -m pip install --quiet "$(grep '^matplotlib==' scripts/requirements.txt)"
exec "$py" scripts/measure/tradeoff.py ${quick[@]+"${quick[@]}"} ${mpy[@]+"${mpy[@]}"} "$@"
