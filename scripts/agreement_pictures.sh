#!/usr/bin/env bash
# The side-by-side pictures of docs/mitsuba.md: for each NAME given,
# docs/images/agreement-NAME.png = limn at the test's spp and seed | the
# Mitsuba reference | `render compare --heatmap` of the two.
#
#   scripts/agreement_pictures.sh orientation image-texture sphere-uv materials:1024
#
# NAME:SPP renders limn at SPP instead (less noise, and a smaller PNG).
# limn's PNG is `render`'s own PNG output (sRGB, clamped); Mitsuba's is
# mi.util.write_bitmap of the reference EXR (sRGB, clamped).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
eval "$("$ROOT/scripts/mitsuba_env.sh")"
PY="$LIMN_MITSUBA_VENV/bin/python"
RENDER="${LIMN_RENDER:-$ROOT/target/release/render}"
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
for arg in "$@"; do
    name="${arg%%:*}"
    scene="$ROOT/scenes/$name.toml"; [ -f "$scene" ] || scene="$ROOT/tests/scenes/$name.toml"
    # the test's spp for it, from test_spp() in tests/mitsuba_agreement.rs
    spp="$(grep -E "^ *\"[a-z-]+\"( \| \"[a-z-]+\")* => [0-9]+," "$ROOT/tests/mitsuba_agreement.rs" \
        | grep -F "\"$name\"" | grep -oE '[0-9]+,$' | tr -d , || true)"
    spp="${spp:-64}"
    [ "$arg" != "$name" ] && spp="${arg#*:}"
    "$RENDER" "$scene" -o "$TMP/ours.exr" --spp "$spp" --seed 1000003 --quiet
    "$RENDER" "$scene" -o "$TMP/ours.png" --spp "$spp" --seed 1000003 --quiet
    "$RENDER" compare "$TMP/ours.exr" "$ROOT/reference_images/$name.exr" --heatmap "$TMP/heat.png" >&2
    "$PY" -c "
import sys, mitsuba as mi
mi.set_variant('scalar_rgb')
mi.util.write_bitmap(sys.argv[2], mi.Bitmap(sys.argv[1]))" "$ROOT/reference_images/$name.exr" "$TMP/theirs.png"
    "$PY" "$ROOT/scripts/side_by_side.py" "$ROOT/docs/images/agreement-$name.png" \
        "$TMP/ours.png" "$TMP/theirs.png" "$TMP/heat.png"
    echo "docs/images/agreement-$name.png ($spp spp)"
done
