#!/usr/bin/env python3
"""The texture feature must cost nothing where it is not used: render
scenes with two builds of `render` (e.g. main's and this branch's),
interleaved, and report the median CPU and wall seconds of each, their
ratio, and whether the two EXRs are identical byte for byte (minus the
render-time attribute, so the pixel data are compared).

usage: bench_textures_off.py BEFORE_BIN AFTER_BIN [--runs N] [--spp N] SCENE...
Not a test: a shared machine is noisy; compare medians of the same run.
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile


def cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(binary, scene, out, spp, extra):
    stats = out + ".json"
    c0 = cpu()
    subprocess.run([binary, scene, "-o", out, "-q", "--stats", stats] + spp + extra, check=True)
    c1 = cpu()
    with open(stats) as f:
        return c1 - c0, json.load(f)["seconds"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--spp", type=int)
    ap.add_argument("--after-args", default="", help="extra flags for AFTER only")
    a = ap.parse_args()
    spp = ["--spp", str(a.spp)] if a.spp else []
    extra = a.after_args.split() if a.after_args else []
    tmp = tempfile.mkdtemp()
    print(f"{'scene':34s} {'before cpu':>10s} {'after cpu':>10s} {'ratio':>6s} "
          f"{'before wall':>11s} {'after wall':>10s} {'ratio':>6s}  same pixels")
    for scene in a.scenes:
        b, f = [], []
        for _ in range(a.runs):
            b.append(run(a.before, scene, os.path.join(tmp, "b.exr"), spp, []))
            f.append(run(a.after, scene, os.path.join(tmp, "a.exr"), spp, extra))
        bc, bw = statistics.median(x[0] for x in b), statistics.median(x[1] for x in b)
        ac, aw = statistics.median(x[0] for x in f), statistics.median(x[1] for x in f)
        cmp = subprocess.run([a.after, "compare", os.path.join(tmp, "b.exr"),
                              os.path.join(tmp, "a.exr"), "--json"],
                             check=True, capture_output=True, text=True)
        same = json.loads(cmp.stdout)["mse"] == 0.0
        print(f"{os.path.basename(scene):34s} {bc:10.3f} {ac:10.3f} {ac / bc:6.3f} "
              f"{bw:11.3f} {aw:10.3f} {aw / bw:6.3f}  {'yes' if same else 'NO'}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
