#!/usr/bin/env python3
"""Scene set-up against Mitsuba 3: limn subdividing a mesh and building
its BVH, Mitsuba loading the same triangles from a PLY and building
Embree's BVH.

    eval "$(scripts/mitsuba_env.sh)"
    "$LIMN_MITSUBA_VENV/bin/python" scripts/measure/bvh_vs_mitsuba.py [--rounds N] [--levels L] [SCENE]

SCENE (default benches/scenes/spot-subdivision.toml, which needs
../shared/meshes) is copied with its subdivision level set to L (default
6: 1.5 M triangles from Spot's 372) and its mesh paths made absolute.
`render export-mitsuba` writes it for Mitsuba, the subdivided mesh as a
PLY. Each round, interleaved:

- limn: `render info` on the copy, which reads the control mesh,
  subdivides it and builds the BVH with the preset the scene's samples
  choose (`accel::bvh::preset_for`: very-fast for the default scene's
  256×256 at 16 spp); its "scene built in" (all of the scene's set-up),
  its BVH time, and the process's wall time; then the same with the
  medium preset forced (`LIMN_BVH_BUILD=medium`, the preset of scenes with
  8 or more camera samples a primitive);
- Mitsuba: a fresh process that times `mi.load_file` (the XML, the PLYs
  and Embree's build; the import of mitsuba itself is not timed), with
  `scalar_rgb` and with `llvm_ad_rgb`.

Medians of the rounds, and the median of per-round ratios. Not a test: the
machine is shared; compare only numbers from one run.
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

ROOT = Path(__file__).resolve().parents[2]

MITSUBA = """
import sys, time
import mitsuba as mi
mi.set_variant(sys.argv[1])
t = time.perf_counter()
scene = mi.load_file(sys.argv[2])
print(time.perf_counter() - t)
"""


def scene_copy(scene: Path, levels: int, out: Path) -> Path:
    text = scene.read_text()
    text = re.sub(r"levels\s*=\s*\d+", f"levels = {levels}", text)

    def absolute(m):
        p = Path(m.group(2))
        if not p.is_absolute():
            p = (scene.parent / p).resolve()
        return f'{m.group(1)}"{p}"'

    text = re.sub(r'^(\s*file\s*=\s*)"([^"]+)"', absolute, text, flags=re.M)
    path = out / "scene.toml"
    path.write_text(text)
    return path


def limn(render: str, scene: Path, preset=None):
    env = dict(os.environ)
    env.pop("LIMN_BVH_BUILD", None)
    if preset:
        env["LIMN_BVH_BUILD"] = preset
    t = time.perf_counter()
    p = subprocess.run([render, "info", str(scene)], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        sys.exit(f"render info failed:\n{p.stderr}")
    m = re.search(r"scene built in ([0-9.]+) ms.* BVH ([0-9.]+) ms", p.stdout)
    tris = re.search(r"BVH: (\d+) primitives", p.stdout)
    chosen = re.search(r"; preset ([a-z-]+)", p.stdout)
    return (float(m.group(1)) / 1e3, float(m.group(2)) / 1e3, wall, int(tris.group(1)),
            chosen.group(1) if chosen else "?")


def mitsuba(variant: str, xml: Path) -> float:
    p = subprocess.run([sys.executable, "-c", MITSUBA, variant, str(xml)],
                       capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"Mitsuba ({variant}) failed:\n{p.stderr}")
    return float(p.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default=str(ROOT / "benches/scenes/spot-subdivision.toml"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--levels", type=int, default=6)
    args = ap.parse_args()
    render = os.environ.get("LIMN_RENDER", str(ROOT / "target/release/render"))
    if "LIMN_RENDER" not in os.environ:
        subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scene = scene_copy(Path(args.scene).resolve(), args.levels, tmp)
        subprocess.run([render, "export-mitsuba", str(scene), "-o", str(tmp / "mi")],
                       check=True, capture_output=True)
        xml = tmp / "mi" / "scene.xml"
        rows = {k: [] for k in ("limn", "limn BVH", "limn process", "limn medium",
                                "scalar_rgb", "llvm_ad_rgb")}
        ratios = {"scalar_rgb": [], "llvm_ad_rgb": []}
        triangles, chosen = 0, "?"
        for _ in range(args.rounds):
            built, bvh, wall, triangles, chosen = limn(render, scene)
            rows["limn"].append(built)
            rows["limn BVH"].append(bvh)
            rows["limn process"].append(wall)
            rows["limn medium"].append(limn(render, scene, "medium")[0])
            for v in ratios:
                s = mitsuba(v, xml)
                rows[v].append(s)
                ratios[v].append(built / s)
    print(f"{Path(args.scene).name} at level {args.levels}: {triangles} primitives, "
          f"BVH preset {chosen} (the scene's own), {args.rounds} interleaved rounds, medians")
    print(f"{'':34} {'seconds':>8}")
    labels = {
        "limn": "limn: read, subdivide, BVH",
        "limn BVH": "limn: of which the BVH",
        "limn process": "limn: the whole `render info`",
        "limn medium": "limn: read, subdivide, BVH (medium)",
        "scalar_rgb": "Mitsuba scalar_rgb load_file",
        "llvm_ad_rgb": "Mitsuba llvm_ad_rgb load_file",
    }
    for k, v in rows.items():
        print(f"{labels[k]:34} {statistics.median(v):8.3f}")
    for v, r in ratios.items():
        print(f"limn ÷ {v}: {statistics.median(r):.2f} (median of per-round ratios)")
    print(f"{os.cpu_count()} cores, load {open('/proc/loadavg').read().split()[:3]}, {render}")


if __name__ == "__main__":
    main()
