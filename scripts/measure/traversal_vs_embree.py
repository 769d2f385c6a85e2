#!/usr/bin/env python3
"""Raw traversal, limn against Embree through Mitsuba 3, on the same rays.

    eval "$(scripts/mitsuba_env.sh)"
    "$LIMN_MITSUBA_VENV/bin/python" scripts/measure/traversal_vs_embree.py [--rounds N] [SCENE]

`cargo bench --bench traversal -- --dump-rays DIR` makes limn's three ray
sets on SCENE (default benches/scenes/bunny.toml: camera rays through
every pixel, incoherent rays from their hits in uniform directions, shadow
rays from the hits to random points of the scene's bounds), times limn's
closest-hit and any-hit traversal on them, and writes them in scene
coordinates. `render export-mitsuba` writes the same scene for Mitsuba,
which loads it with llvm_ad_rgb (Embree's BVH, Dr.Jit's threads) and
traces the same rays as one wavefront: `ray_intersect_preliminary` (the
closest hit and its primitive, what limn's traversal returns),
`ray_intersect` (that plus the full surface interaction) and `ray_test`
(any hit). Each is the median of --rounds timed calls after a first that
compiles the kernel. The counts of hits are compared: the two must find
the same rays hitting, to within the rays that graze an edge.

Not a test: the machine is shared; compare only numbers from one run.
"""

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def limn(scene, rounds, dump):
    p = subprocess.run(["cargo", "bench", "--quiet", "--bench", "traversal", "--",
                        "--rounds", str(rounds), "--dump-rays", str(dump), str(scene)],
                       cwd=ROOT, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"cargo bench failed:\n{p.stderr}")
    rates = {}
    for line in p.stdout.splitlines():
        m = re.match(r"(camera|incoherent|shadow) \S+ hit\)\s+([0-9.]+)\s+([0-9.]+)", line)
        if m:
            rates[m.group(1)] = float(m.group(3))
    head = p.stdout.splitlines()[0]
    return rates, head


def count(mask):
    """How many entries of a Dr.Jit mask are set."""
    return int(np.asarray(mask).sum())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default=str(ROOT / "benches/scenes/bunny.toml"))
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()

    import drjit as dr
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rates, head = limn(args.scene, args.rounds, tmp / "rays")
        render = os.environ.get("LIMN_RENDER", str(ROOT / "target/release/render"))
        subprocess.run([render, "export-mitsuba", args.scene, "-o", str(tmp / "mitsuba")],
                       check=True, capture_output=True)
        scene = mi.load_file(str(tmp / "mitsuba" / "scene.xml"))
        print(head)
        print(f"Mitsuba {mi.__version__} llvm_ad_rgb, {dr.thread_count()} threads, {args.rounds} rounds")
        print(f"{'rays':<12} {'count':>9} {'limn Mrays/s':>13} {'preliminary':>12} "
              f"{'intersect':>10} {'ray_test':>9} {'limn ÷ Embree':>14} {'Mitsuba hits':>13}")
        for name in ["camera", "incoherent", "shadow"]:
            a = np.fromfile(tmp / "rays" / f"{name}.f32", dtype="<f4").reshape(-1, 7)
            n = len(a)
            ray = mi.Ray3f(mi.Point3f(*(mi.Float(a[:, i]) for i in range(3))),
                           mi.Vector3f(*(mi.Float(a[:, i]) for i in range(3, 6))))
            t_max = np.where(np.isfinite(a[:, 6]), a[:, 6], np.finfo(np.float32).max)
            ray.maxt = mi.Float(t_max)
            dr.eval(ray)

            def timed(f):
                out = f()
                dr.eval(out)
                dr.sync_thread()
                secs = []
                for _ in range(args.rounds):
                    t0 = time.perf_counter()
                    out = f()
                    dr.eval(out)
                    dr.sync_thread()
                    secs.append(time.perf_counter() - t0)
                return n / statistics.median(secs) / 1e6, out

            if name == "shadow":
                test_rate, hit = timed(lambda: scene.ray_test(ray))
                hits = count(hit)
                embree = test_rate
                cells = f"{'':>12} {'':>10} {test_rate:>9.2f}"
            else:
                pre_rate, pi = timed(lambda: scene.ray_intersect_preliminary(ray))
                full_rate, _ = timed(lambda: scene.ray_intersect(ray))
                valid = pi.is_valid()
                hits = count(valid)
                embree = pre_rate
                cells = f"{pre_rate:>12.2f} {full_rate:>10.2f} {'':>9}"
            mine = rates.get(name, float("nan"))
            print(f"{name:<12} {n:>9} {mine:>13.2f} {cells} {mine / embree:>13.2f}× {hits:>13}")
        print("limn ÷ Embree: closest hit against ray_intersect_preliminary, any hit against ray_test. "
              "The incoherent and shadow sets start at the camera rays' hits, so their count is "
              "limn's number of camera hits.")


if __name__ == "__main__":
    main()
