#!/usr/bin/env bash
# Set up Mitsuba 3 (the baseline limn is compared against), idempotently.
#
#   eval "$(scripts/mitsuba_env.sh)"          # set up, then export the variables
#   scripts/mitsuba_env.sh --check            # also render a tiny scene with
#                                             # scalar_rgb and llvm_ad_rgb
#   scripts/mitsuba_env.sh --install-system   # also apt-get install libllvm19
#                                             # when missing (root; or set
#                                             # LIMN_INSTALL_SYSTEM=1)
#
# - A Python venv at $LIMN_MITSUBA_VENV (default: ../mitsuba-scratch/venv
#   beside the repository, so that every clone on a machine shares one)
#   with the packages of scripts/requirements.txt (mitsuba, drjit, numpy,
#   matplotlib, pinned) from PyPI; pip runs only when one of them is
#   missing or at another version.
# - The llvm_* variants need LLVM >= 16 through Dr.Jit; the system's LLVM 15
#   crashes them. On Debian 12 libllvm19 is in the main archive. When it is
#   missing the script says the command that installs it and fails, unless
#   told to install it (--install-system, as root); DRJIT_LIBLLVM_PATH is
#   pointed at its libLLVM.so.19* file. scalar_rgb needs none of this.
#
# Progress goes to stderr; stdout carries only the export lines.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${LIMN_MITSUBA_VENV:-$(dirname "$ROOT")/mitsuba-scratch/venv}"
REQUIREMENTS="$ROOT/scripts/requirements.txt"
CHECK=0
INSTALL_SYSTEM="${LIMN_INSTALL_SYSTEM:-0}"
for arg in "$@"; do
    case "$arg" in
        --check) CHECK=1 ;;
        --install-system) INSTALL_SYSTEM=1 ;;
        -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
        *) echo "unknown argument: $arg" >&2; exit 2 ;;
    esac
done

log() { echo "mitsuba_env: $*" >&2; }

# 1. the venv and the pinned packages
if [ ! -x "$VENV/bin/python" ]; then
    log "creating venv $VENV"
    mkdir -p "$(dirname "$VENV")"
    python3 -m venv "$VENV" >&2
fi
# The pins that the venv does not hold, on one line ("" when it holds all).
if ! unmet="$("$VENV/bin/python" - "$REQUIREMENTS" <<'EOF'
import importlib.metadata as m, sys
unmet = []
for line in open(sys.argv[1], encoding="utf-8"):
    line = line.split("#")[0].strip()
    if not line:
        continue
    name, sep, want = line.partition("==")
    if not sep:
        sys.exit(f"{sys.argv[1]}: not pinned with ==: {line}")
    try:
        have = m.version(name.strip())
    except m.PackageNotFoundError:
        have = "missing"
    if have != want.strip():
        unmet.append(f"{name.strip()} {have}, pinned {want.strip()}")
print("; ".join(unmet))
EOF
)"; then
    exit 1
fi
if [ -n "$unmet" ]; then
    log "installing scripts/requirements.txt into $VENV ($unmet)"
    "$VENV/bin/python" -m pip install --quiet -r "$REQUIREMENTS" >&2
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
    if [ "$INSTALL_SYSTEM" != 1 ]; then
        log "libllvm19 is missing (the llvm_* variants need it; scalar_rgb does not). As root:"
        log "  apt-get update && apt-get install -y libllvm19"
        log "or let this script run it: scripts/mitsuba_env.sh --install-system (or LIMN_INSTALL_SYSTEM=1)"
        exit 1
    fi
    if [ "$(id -u)" -ne 0 ]; then
        log "libllvm19 is missing and --install-system needs root: sudo apt-get install -y libllvm19"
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
