#!/usr/bin/env python3
"""The table of docs/mitsuba.md: for every scene with a reference, limn's
and Mitsuba's relMSE against the reference at the spp of
tests/mitsuba_agreement.rs, and their seconds.

    eval "$(scripts/mitsuba_env.sh)"
    "$LIMN_MITSUBA_VENV/bin/python" scripts/measure/agreement_table.py [--scalar] [NAME ...]

limn: `render SCENE --spp N --seed 1000003` (the test's seed), its own
timing of the render (scene loading and BVH building excluded), then
`render compare` against reference_images/NAME.exr. Mitsuba: the scene
from `render export-mitsuba`, rendered at the same spp with seed 5000 (the
references use seeds from 0), timed around `mi.render` after one untimed
warm-up render at the same spp for llvm_* (so an llvm kernel is compiled and cached before the timed
one), compared the same way. --scalar adds scalar_rgb beside llvm_ad_rgb.
Prints Markdown rows.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RENDER = os.environ.get("LIMN_RENDER", os.path.join(ROOT, "target", "release", "render"))

# Keep in step with test_spp() in tests/mitsuba_agreement.rs.
TEST_SPP = {
    "cornell-box": 32, "materials": 256, "checker": 16, "mesh-knot": 64, "gltf-pillars": 256,
    "filter-box": 512, "filter-gaussian": 512, "one-sided-emission": 256, "two-sided-diffuse": 128,
}
DEFAULT_SPP = 64


def relmse(a, b):
    out = subprocess.run([RENDER, "compare", a, b], check=True, capture_output=True, text=True).stdout
    return float(re.search(r"^relMSE (\S+)", out, re.M).group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*")
    ap.add_argument("--scalar", action="store_true")
    args = ap.parse_args()
    import mitsuba as mi
    import numpy as np

    scenes = []
    for d in ("scenes", "tests/scenes"):
        for f in sorted(os.listdir(os.path.join(ROOT, d))):
            if f.endswith(".toml"):
                scenes.append(os.path.join(d, f))
    variants = ["llvm_ad_rgb"] + (["scalar_rgb"] if args.scalar else [])
    head = "| scene | size | spp | limn relMSE | Mitsuba relMSE | limn s | " + " | ".join(
        f"Mitsuba {v} s" for v in variants) + " |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    tmp = tempfile.mkdtemp()
    for scene in scenes:
        name = os.path.basename(scene)[:-5]
        if args.names and name not in args.names:
            continue
        ref = os.path.join(ROOT, "reference_images", name + ".exr")
        if not os.path.exists(ref):
            print(f"| {name} | no reference | | | | | |")
            continue
        spp = TEST_SPP.get(name, DEFAULT_SPP)
        ours = os.path.join(tmp, name + "-limn.exr")
        err = subprocess.run([RENDER, os.path.join(ROOT, scene), "-o", ours, "--spp", str(spp),
                              "--seed", "1000003"], check=True, capture_output=True, text=True).stderr
        limn_s = float(re.search(r"samples in ([0-9.]+) s", err).group(1))
        limn_rel = relmse(ours, ref)
        xml_dir = os.path.join(tmp, name)
        subprocess.run([RENDER, "export-mitsuba", os.path.join(ROOT, scene), "-o", xml_dir],
                       check=True, capture_output=True)
        secs, mi_rel = [], None
        for v in variants:
            mi.set_variant(v)
            sc = mi.load_file(os.path.join(xml_dir, "scene.xml"))
            if v.startswith("llvm_"):
                # warm-up at the same spp: compiles (and caches) the kernel
                np.array(mi.render(sc, spp=spp, seed=4999))
            t0 = time.perf_counter()
            img = mi.render(sc, spp=spp, seed=5000)
            arr = np.array(img)
            secs.append(time.perf_counter() - t0)
            if mi_rel is None:
                theirs = os.path.join(tmp, name + "-mitsuba.exr")
                mi.Bitmap(arr, pixel_format=mi.Bitmap.PixelFormat.RGB).write(theirs)
                mi_rel = relmse(theirs, ref)
        w, h = (int(x) for x in sc.sensors()[0].film().crop_size())
        print(f"| {name} | {w}×{h} | {spp} | {limn_rel:.2e} | {mi_rel:.2e} | {limn_s:.2f} | "
              + " | ".join(f"{s:.2f}" for s in secs) + " |", flush=True)


if __name__ == "__main__":
    main()
