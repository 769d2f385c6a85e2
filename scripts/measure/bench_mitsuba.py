#!/usr/bin/env python3
"""Time Mitsuba 3 on a scene, as the baseline limn is compared against.

Run inside the venv that scripts/mitsuba_env.sh makes, with the environment
it prints (DRJIT_LIBLLVM_PATH for the llvm_* variants):

    eval "$(scripts/mitsuba_env.sh)"
    "$LIMN_MITSUBA_VENV/bin/python" scripts/measure/bench_mitsuba.py \
        scripts/mitsuba/cornell-box.xml --variant llvm_ad_rgb --runs 3 --exr out.exr

The scene is loaded once; then `mi.render` is called --runs times with the
same seed and only that call (plus the wait for its result) is timed, so
scene loading, BVH building and, for llvm_*, the scene's JIT set-up are
left out. The first render of an llvm_* variant also traces and compiles the
kernel (Dr.Jit keeps compiled kernels in a disk cache under ~/.drjit, so a
later process may find it there): the median is therefore given over all
runs and over the runs after the first.

Msamples/s = width * height * spp / seconds / 1e6, with the film size and
the spp Mitsuba rendered: the scene's, or --spp rounded as the sampler
requires (multijitter 32 to 35, ldsampler 1 to 4, orthogonal 16 to 25 and
256 to 289: it needs the square of a prime). The JSON line gives that
count as "spp" and what was asked for as "requested_spp".
"""

import argparse
import json
import os
import re
import statistics
import sys
import tempfile
import time


# Dr.Jit's C API (drjit-core/jit.h) exports these without Python bindings.
LLVM_TARGETS = {
    16: None,
    8: (b"znver3", b"+avx2,+avx,+fma,+f16c,+bmi,+bmi2,+lzcnt,+popcnt,+sse4.2"),
    4: (b"nehalem", b"+sse4.2,+popcnt"),
}


def llvm_width(variant, width):
    """Set the LLVM backend's target to `width` lanes (None: the host's
    default); return the width in use (None for other variants)."""
    if not variant.startswith("llvm_"):
        return None
    import ctypes
    import drjit as dr
    lib = ctypes.CDLL(os.path.join(os.path.dirname(dr.__file__), "libdrjit-core.so"))
    try:
        get = lib._Z21jit_llvm_vector_widthv
    except AttributeError:
        if width is None:
            return None
        sys.exit("--llvm-width: this Dr.Jit does not export jit_llvm_vector_width/jit_llvm_set_target")
    get.restype = ctypes.c_uint32
    if width is not None and LLVM_TARGETS.get(width):
        cpu, features = LLVM_TARGETS[width]
        set_target = lib._Z19jit_llvm_set_targetPKcS0_j
        set_target.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_uint32]
        set_target(cpu, features, width)
    used = int(get())
    if width is not None and used != width:
        sys.exit(f"--llvm-width {width}: Dr.Jit compiles {used} lanes wide on this CPU")
    return used


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", help="Mitsuba 3 XML scene")
    ap.add_argument("--variant", default="llvm_ad_rgb", help="Mitsuba variant (default llvm_ad_rgb)")
    ap.add_argument("--runs", type=int, default=3, help="timed renders (default 3)")
    ap.add_argument("--spp", type=int, default=None, help="override the scene's samples per pixel")
    ap.add_argument("--seed", type=int, default=0, help="sampler seed of every run (default 0)")
    ap.add_argument("--exr", default=None, help="write the last run's image here (linear RGB EXR)")
    ap.add_argument("--png", default=None, help="write the last run's image here (sRGB PNG preview)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line with the results")
    ap.add_argument("--sampler", default=None,
                    help="replace the scene's sampler type (multijitter, ldsampler, orthogonal, ...; "
                         "limn's exporter writes independent, Mitsuba's default)")
    ap.add_argument("--llvm-width", type=int, choices=[4, 8, 16], default=None,
                    help="llvm_* only: the SIMD width Dr.Jit compiles for (it picks the host's widest: 16 "
                         "with AVX-512); 8 targets AVX2 (znver3), 4 SSE4.2 (nehalem). For measuring what "
                         "the width buys Mitsuba; the JSON line gives the width used")
    ap.add_argument("--threads", type=int, default=None,
                    help="worker threads (Dr.Jit's pool, which both variants render with; default: all cores)")
    args = ap.parse_args()
    if args.runs < 1:
        ap.error("--runs must be >= 1")

    if args.variant.startswith("llvm_") and not os.environ.get("DRJIT_LIBLLVM_PATH"):
        print("warning: DRJIT_LIBLLVM_PATH is not set; Dr.Jit may pick a system LLVM "
              "older than 16 and crash (see scripts/mitsuba_env.sh)", file=sys.stderr)

    import drjit as dr
    import mitsuba as mi

    mi.set_variant(args.variant)
    width_used = llvm_width(args.variant, args.llvm_width)
    if args.threads is not None:
        dr.set_thread_count(args.threads)

    scene_file = args.scene
    if args.sampler:
        # A copy beside the original, so relative mesh paths still resolve.
        text = open(args.scene).read()
        text, n = re.subn(r'<sampler type="[A-Za-z_]+"', f'<sampler type="{args.sampler}"', text)
        if n != 1:
            sys.exit(f"{args.scene}: expected one <sampler>, found {n}")
        fd, scene_file = tempfile.mkstemp(suffix=".xml", dir=os.path.dirname(os.path.abspath(args.scene)))
        with os.fdopen(fd, "w") as f:
            f.write(text)
    try:
        t0 = time.perf_counter()
        scene = mi.load_file(scene_file)
        load_s = time.perf_counter() - t0
    finally:
        if scene_file != args.scene:
            os.unlink(scene_file)

    sensor = scene.sensors()[0]
    width, height = (int(v) for v in sensor.film().crop_size())
    requested = args.spp if args.spp is not None else int(sensor.sampler().sample_count())

    times = []
    img = None
    for i in range(args.runs):
        t0 = time.perf_counter()
        img = mi.render(scene, spp=requested, seed=args.seed)
        dr.eval(img)
        dr.sync_thread()
        times.append(time.perf_counter() - t0)
        # mi.render sets the count on the sensor's sampler, which rounds it
        # to what it can stratify: read back what was rendered.
        spp = int(sensor.sampler().sample_count())
        samples = width * height * spp
        print(f"run {i + 1}/{args.runs}: {times[-1]:.3f} s  "
              f"{samples / times[-1] / 1e6:.3f} Msamples/s", flush=True)

    med_all = statistics.median(times)
    med_rest = statistics.median(times[1:]) if len(times) > 1 else None

    lanes = f"  {width_used} lanes" if width_used else ""
    print(f"mitsuba {mi.__version__}  variant {args.variant}{lanes}  scene {args.scene}")
    sampler = sensor.sampler().class_name()
    rounded = f" (asked for {requested})" if spp != requested else ""
    print(f"{width}x{height}  spp {spp}{rounded}  samples {samples}  sampler {sampler}  scene load {load_s:.3f} s")
    print(f"median over all {len(times)} runs: {med_all:.3f} s  {samples / med_all / 1e6:.3f} Msamples/s")
    if med_rest is not None:
        print(f"median without the first run ({len(times) - 1} runs): {med_rest:.3f} s  "
              f"{samples / med_rest / 1e6:.3f} Msamples/s")

    if args.exr:
        mi.Bitmap(img).write(args.exr)
        print(f"wrote {args.exr}")
    if args.png:
        mi.util.write_bitmap(args.png, img)
        print(f"wrote {args.png}")

    if args.json:
        print(json.dumps({
            "mitsuba": mi.__version__, "variant": args.variant, "scene": args.scene,
            "width": width, "height": height, "spp": spp, "requested_spp": requested, "runs": times,
            "median_s": med_all, "median_msamples_s": samples / med_all / 1e6,
            "median_rest_s": med_rest,
            "median_rest_msamples_s": samples / med_rest / 1e6 if med_rest else None,
            "load_s": load_s, "sampler": sampler, "llvm_width": width_used,
        }))


if __name__ == "__main__":
    main()
