#!/usr/bin/env bash
# Set up Mitsuba 3 (the baseline limn is compared against), idempotently.
#
#   eval "$(scripts/mitsuba_env.sh)"          # set up, then export the variables
#   scripts/mitsuba_env.sh --check            # also render a tiny scene with
#                                             # scalar_rgb and llvm_ad_rgb
#
# - A Python venv at $LIMN_MITSUBA_VENV (default: ../mitsuba-scratch/venv
#   beside the repository, so that every clone on a machine shares one)
#   with mitsuba 3.9.* (and numpy) from PyPI.
# - The llvm_* variants need LLVM >= 16 through Dr.Jit; the system's LLVM 15
#   crashes them. On Debian 12 libllvm19 is in the main archive: it is
#   installed with apt-get when missing (needs root) and DRJIT_LIBLLVM_PATH
#   is pointed at its libLLVM.so.19* file. scalar_rgb needs none of this.
#
# Progress goes to stderr; stdout carries only the export lines.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${LIMN_MITSUBA_VENV:-$(dirname "$ROOT")/mitsuba-scratch/venv}"
MITSUBA_SPEC="mitsuba==3.9.*"
CHECK=0
for arg in "$@"; do
    case "$arg" in
        --check) CHECK=1 ;;
        -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
        *) echo "unknown argument: $arg" >&2; exit 2 ;;
    esac
done

log() { echo "mitsuba_env: $*" >&2; }

# 1. the venv and mitsuba
if [ ! -x "$VENV/bin/python" ]; then
    log "creating venv $VENV"
    mkdir -p "$(dirname "$VENV")"
    python3 -m venv "$VENV" >&2
fi
if ! "$VENV/bin/python" - <<'EOF' 2>/dev/null
import importlib.metadata as m, sys
v = m.version("mitsuba")
sys.exit(0 if v.startswith("3.9.") else 1)
EOF
then
    log "installing $MITSUBA_SPEC into $VENV"
    "$VENV/bin/python" -m pip install --quiet "$MITSUBA_SPEC" numpy >&2
fi
MITSUBA_VERSION="$("$VENV/bin/python" -c 'import importlib.metadata as m; print(m.version("mitsuba"))')"
log "mitsuba $MITSUBA_VERSION in $VENV"

# 2. LLVM >= 16 for the llvm_* variants
find_llvm() {
    # the real file first (e.g. /usr/lib/x86_64-linux-gnu/libLLVM.so.19.1), else a link
    { find /usr/lib -name 'libLLVM.so.19*' -type f 2>/dev/null
      find /usr/lib -name 'libLLVM.so.19*' -type l 2>/dev/null; } | head -n 1
}
LLVM_LIB="$(find_llvm)"
if [ -z "$LLVM_LIB" ]; then
    if [ "$(id -u)" -ne 0 ]; then
        log "libllvm19 is missing and this is not root: install it with apt-get install libllvm19"
        exit 1
    fi
    log "installing libllvm19 with apt-get"
    apt-get update >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y libllvm19 >&2
    LLVM_LIB="$(find_llvm)"
    if [ -z "$LLVM_LIB" ]; then
        log "libllvm19 installed but no libLLVM.so.19* found under /usr/lib"
        exit 1
    fi
fi
log "LLVM for Dr.Jit: $LLVM_LIB"

echo "export LIMN_MITSUBA_VENV='$VENV'"
echo "export DRJIT_LIBLLVM_PATH='$LLVM_LIB'"

# 3. optional check: both variants render a small Cornell box
if [ "$CHECK" -eq 1 ]; then
    for variant in scalar_rgb llvm_ad_rgb; do
        DRJIT_LIBLLVM_PATH="$LLVM_LIB" "$VENV/bin/python" - "$variant" <<'EOF' >&2
import sys
import numpy as np
import mitsuba as mi
mi.set_variant(sys.argv[1])
scene = mi.load_dict(mi.cornell_box())
img = np.array(mi.render(scene, spp=4))
mean = float(img.mean())
assert img.shape == (256, 256, 3) and 0.01 < mean < 10, (img.shape, mean)
print(f"mitsuba_env: {sys.argv[1]} renders (mean {mean:.4f})")
EOF
    done
fi
