#!/usr/bin/env bash
# Render the Mitsuba 3 reference image of a limn scene.
#
#   scripts/mitsuba_reference.sh SCENE.toml SPP [--variant V] [--note TEXT]
#                                [--seed N] [--exr OUT.exr] [--png OUT.png]
#
# 1. sets up the venv (scripts/mitsuba_env.sh),
# 2. exports the scene with `render export-mitsuba` into a temporary folder
#    (target/release/render, built with cargo when missing; $LIMN_RENDER
#    overrides the binary),
# 3. renders it with scripts/mitsuba_reference.py at SPP samples per pixel:
#    variant llvm_ad_rgb when Dr.Jit has LLVM >= 16, else scalar_rgb
#    (--variant overrides),
# 4. writes reference_images/NAME.exr (NAME = the scene file's stem), the
#    variance of each of its pixels (NAME.variance.exr, from the spread of
#    the passes; tests/mitsuba_agreement.rs weighs the reference's noise by
#    it) and its entry in reference_images/manifest.toml: scene, Mitsuba
#    version and variant, spp, seconds, date, and --note.
#
# With --exr the image goes there instead (its variance beside it as
# OUT.variance.exr) and the manifest is left alone
# (for a render at another seed, e.g. Mitsuba's own error at a given spp).
# --seed is the first pass's sampler seed (default 0). --png also writes an
# sRGB preview. The exported XML is kept in the temporary folder's place
# only for the run; `render export-mitsuba SCENE -o DIR` makes it again.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
usage() { sed -n '2,25p' "$0" >&2; exit 2; }
[ $# -ge 2 ] || usage
SCENE="$1"; SPP="$2"; shift 2
VARIANT=""; NOTE=""; SEED=0; EXR=""; PNG=""
while [ $# -gt 0 ]; do
    case "$1" in
        --variant) VARIANT="$2"; shift 2 ;;
        --note) NOTE="$2"; shift 2 ;;
        --seed) SEED="$2"; shift 2 ;;
        --exr) EXR="$2"; shift 2 ;;
        --png) PNG="$2"; shift 2 ;;
        -h|--help) usage ;;
        *) echo "mitsuba_reference.sh: unknown argument $1" >&2; usage ;;
    esac
done
[ -f "$SCENE" ] || { echo "mitsuba_reference.sh: no scene file $SCENE" >&2; exit 2; }
case "$SPP" in ''|*[!0-9]*) echo "mitsuba_reference.sh: SPP must be a positive integer" >&2; exit 2 ;; esac

NAME="$(basename "$SCENE" .toml)"
# the scene as the manifest records it: relative to the repository when inside it
SCENE_ABS="$(cd "$(dirname "$SCENE")" && pwd)/$(basename "$SCENE")"
SCENE_REL="${SCENE_ABS#"$ROOT"/}"

if ENV_LINES="$("$ROOT/scripts/mitsuba_env.sh")"; then
    eval "$ENV_LINES"
else
    # mitsuba_env.sh fails when LLVM >= 16 is missing (and not installed):
    # scalar_rgb needs no LLVM, so go on with the venv if it is there.
    export LIMN_MITSUBA_VENV="${LIMN_MITSUBA_VENV:-$(dirname "$ROOT")/mitsuba-scratch/venv}"
    unset DRJIT_LIBLLVM_PATH
    [ -x "$LIMN_MITSUBA_VENV/bin/python" ] || { echo "mitsuba_reference.sh: no Mitsuba venv" >&2; exit 1; }
fi
PY="$LIMN_MITSUBA_VENV/bin/python"

if [ -z "$VARIANT" ]; then
    # The LLVM major version from the library's name: libLLVM.so.19.1, libLLVM-15.so.1
    major="$(basename "${DRJIT_LIBLLVM_PATH:-}" | sed -nE 's/^libLLVM[-.]?(so\.)?([0-9]+).*/\2/p')"
    if [ -n "$major" ] && [ "$major" -ge 16 ]; then
        VARIANT=llvm_ad_rgb
    else
        VARIANT=scalar_rgb
        echo "mitsuba_reference.sh: no LLVM >= 16 for Dr.Jit (${DRJIT_LIBLLVM_PATH:-none}); using scalar_rgb" >&2
    fi
fi

RENDER="${LIMN_RENDER:-$ROOT/target/release/render}"
if [ ! -x "$RENDER" ]; then
    (cd "$ROOT" && cargo build --release >&2)
fi

TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
"$RENDER" export-mitsuba "$SCENE" -o "$TMP/$NAME" >&2

ARGS=("$TMP/$NAME/scene.xml" --name "$NAME" --scene "$SCENE_REL" --spp "$SPP"
      --variant "$VARIANT" --seed "$SEED" --pass-spp 0
      --mitsuba-scene "render export-mitsuba $SCENE_REL")
if [ -n "$EXR" ]; then
    ARGS+=(--exr "$EXR" --variance "${EXR%.exr}.variance.exr")
else
    ARGS+=(--exr "$ROOT/reference_images/$NAME.exr" --variance "$ROOT/reference_images/$NAME.variance.exr"
           --manifest "$ROOT/reference_images/manifest.toml")
fi
[ -n "$PNG" ] && ARGS+=(--png "$PNG")
[ -n "$NOTE" ] && ARGS+=(--note "$NOTE")
"$PY" "$ROOT/scripts/mitsuba_reference.py" "${ARGS[@]}"
