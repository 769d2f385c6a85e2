#!/usr/bin/env python3
"""Speed against accuracy, measured: limn (and Mitsuba 3 beside it) over
samples per pixel and over the knobs that buy speed with error.

Run through scripts/tradeoff.sh, which builds limn, sets up the Mitsuba
venv and calls this with that venv's Python (it needs matplotlib, and
Mitsuba for the side-by-side study).

Studies (--study, default all):
  convergence  every scene with a reference in reference_images/: limn at
               spp 1, 4, 16, ..., --max-spp with each of --limn-samplers
               (sobol, the default, and independent); Mitsuba llvm_ad_rgb
               and scalar_rgb as exported (independent sampler, Mitsuba's
               default) and both with multijitter, its best stratified
               sampler here, at the same spp (same machine, same
               run; multijitter keeps these counts, it would round 32 to
               35). relMSE against the
               Mitsuba reference; the convergence slope s of relMSE ~ spp^s
               (fitted where the reference's own noise is below a sixteenth
               of the error), efficiency 1/(relMSE x seconds), and the
               headline: the time limn needs to reach the error llvm_ad_rgb
               reaches at --headline-spp, as a ratio of llvm_ad_rgb's time.
               Up to --headline-spp every renderer renders --seeds images
               (default 4), each with its own seed: relMSE is their mean,
               seconds their median, and the headline carries a standard
               error from the seeds' spread (timing noise not included).
  sphere       sphere light sampling, solid_angle vs area (materials,
               gltf-pillars: both have sphere emitters).
  lights       light selection, power vs uniform, on the scenes with several
               lights (one-sided-emission, gltf-pillars, checker).
  caustics     light paths per camera sample (render.light_paths 0, 1/64,
               1/16, 1/4, 1) on the scenes that light-trace (materials,
               gltf-pillars).
  depth        max_depth 1, 2, 3, 4, 6, 8, 12, -1 on the Cornell box at half
               size, against a limn reference with max_depth -1 (the full
               light transport): bias against time.
  rr           rr_depth 1, 2, 3, 5, 10 and "never" (rr_depth 1000) with
               max_depth -1 on the same half-size Cornell box.
  subdivision  Loop subdivision levels 0..8 on scenes/subdivision.toml at
               fixed spp and seed, against level 8 at 16x the spp: error,
               wall time (subdivision and BVH build included), peak memory.
  texture      each texture filter (when `render` has --texture-filter) on
               scenes/checker.toml against its Mitsuba reference.

Seconds are limn's render time (`--stats`: the passes, not the scene
building) and Mitsuba's `mi.render` time (bench_mitsuba.py: for llvm_ad_rgb
the second of two runs, so the kernel compile is left out), except in the
subdivision study, which reports whole-process wall time. The machine has 2
shared cores: compare numbers from the same run only.

Output in --out (default out/tradeoff): tradeoff.csv (one row per render),
summary.md (the tables docs/tradeoff.md quotes), and PNG plots in
--plots (default docs/images).
"""

import argparse
import csv
import json
import math
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RENDER = Path(os.environ.get("LIMN_RENDER", ROOT / "target/release/render"))
# Seeds for Mitsuba's sweep renders: the references used seeds 0..passes-1.
MITSUBA_SEED = 7777
FIELDS = ["study", "scene", "renderer", "knob", "value", "spp", "seconds",
          "wall_seconds", "relmse", "peak_memory_mib", "note", "seeds", "relmse_se"]


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def run(cmd, **kw):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if p.returncode != 0:
        raise SystemExit(f"failed ({p.returncode}): {' '.join(map(str, cmd))}\n{p.stderr}")
    return p


def limn(scene, out, spp, extra=(), seed=1):
    """Render with limn; return (render seconds, wall seconds, peak MiB)."""
    stats = out.with_suffix(".json")
    t0 = time.perf_counter()
    run([RENDER, scene, "-o", out, "--spp", spp, "--seed", seed, "--quiet",
         "--stats", stats, *extra])
    wall = time.perf_counter() - t0
    s = json.loads(stats.read_text())
    mem = s.get("peak_memory_bytes")
    return s["seconds"], wall, (mem / 2**20 if mem else None)


def relmse(image, reference):
    p = run([RENDER, "compare", image, reference, "--json"])
    line = [l for l in p.stdout.splitlines() if l.startswith("{")][-1]
    return json.loads(line)["relmse"]


def mitsuba(xml, variant, spp, out, py, seed=MITSUBA_SEED):
    """Render with Mitsuba (variant, or variant:sampler); return its render
    seconds."""
    variant, _, sampler = variant.partition(":")
    runs = 2 if variant.startswith("llvm") else 1
    p = run([py, ROOT / "scripts/bench_mitsuba.py", xml, "--variant", variant,
             "--runs", runs, "--spp", spp, "--seed", seed, "--exr", out, "--json",
             *(["--sampler", sampler] if sampler else [])])
    res = json.loads([l for l in p.stdout.splitlines() if l.startswith("{")][-1])
    return res["median_rest_s"] if runs > 1 else res["median_s"]


def manifest():
    """reference_images/manifest.toml as {scene path: (image, spp)}."""
    import tomllib
    m = tomllib.loads((ROOT / "reference_images/manifest.toml").read_text())
    return {v["scene"]: (ROOT / "reference_images" / v["image"], v["spp"]) for v in m.values()}


def over_seeds(k, render):
    """`render(i)` for i in 0..k (each with its own seed) gives (seconds,
    relMSE, wall seconds, peak MiB): the median seconds and the mean relMSE
    with its relative standard error (None for one seed). One image's
    relMSE is a noisy estimate of the expected error (rare bright paths
    weigh in squared), so the headline compares means over seeds."""
    runs = [render(i) for i in range(k)]
    errs = [r[1] for r in runs]
    mean = statistics.fmean(errs)
    se = statistics.stdev(errs) / math.sqrt(k) / mean if k > 1 and mean > 0 else None
    walls = [r[2] for r in runs if r[2] is not None]
    mems = [r[3] for r in runs if r[3] is not None]
    return (statistics.median(r[0] for r in runs), mean, se,
            statistics.median(walls) if walls else None, max(mems) if mems else None)


def spp_list(max_spp, start=1):
    out, s = [], start
    while s <= max_spp:
        out.append(s)
        s *= 4
    return out


class Table:
    def __init__(self, path):
        self.rows = []
        self.path = path

    def add(self, **row):
        self.rows.append({k: row.get(k, "") for k in FIELDS})
        self.save()
        log("  " + "  ".join(f"{k}={row[k]:.4g}" if isinstance(row[k], float) else f"{k}={row[k]}"
                             for k in FIELDS if k in row and row[k] not in ("", None)))

    def save(self):
        with open(self.path, "w", newline="") as f:
            w = csv.DictWriter(f, FIELDS)
            w.writeheader()
            w.writerows(self.rows)

    def select(self, **kw):
        return [r for r in self.rows if all(str(r[k]) == str(v) for k, v in kw.items())]


def fit_slope(points):
    """Least-squares slope and intercept of log relMSE against log x."""
    pts = [(math.log(x), math.log(y)) for x, y in points if x > 0 and y > 0]
    if len(pts) < 2:
        return float("nan"), float("nan")
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    sxy = sum((p[0] - mx) * (p[1] - my) for p in pts)
    s = sxy / sxx
    return s, my - s * mx


def time_to_error(points, target):
    """Seconds at which a curve of (seconds, relMSE, ...) points reaches
    `target`: interpolated log-log between the two points that bracket it
    (returned too), or extrapolated from the fitted line beyond them
    (bracket None)."""
    pts = sorted(points, key=lambda p: p[0])
    for p0, p1 in zip(pts, pts[1:]):
        (t0, e0), (t1, e1) = p0[:2], p1[:2]
        if e0 >= target >= e1 and e0 > e1:
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0))), (p0, p1)
    s, b = fit_slope([p[:2] for p in pts])
    if not (s < 0):
        return float("nan"), None
    return math.exp((math.log(target) - b) / s), None


def relmse_se(row):
    """A convergence row's relative standard error of relMSE (None: one seed)."""
    return float(row["relmse_se"]) if row.get("relmse_se") not in ("", None) else None


def ratio_uncertainty(bracket, target_se):
    """The headline ratio's relative standard error from the seeds: the
    target's relMSE s.e. and that of limn's two bracketing (seconds,
    relMSE, s.e.) points (the larger), through the curve's local
    d ln t / d ln relMSE there. Timing noise is left out (seconds are
    medians). None where any of them has one seed."""
    (t0, e0, se0), (t1, e1, se1) = bracket
    if None in (target_se, se0, se1):
        return None
    k = (math.log(t1) - math.log(t0)) / (math.log(e1) - math.log(e0))
    return abs(k) * math.sqrt(target_se ** 2 + max(se0, se1) ** 2)


def plot(path, title, series, xlabel="seconds", ylabel="relMSE"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)
    for label, pts, style in series:
        pts = sorted(p for p in pts if p[0] and p[1] and p[0] > 0 and p[1] > 0)
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], style, label=label, markersize=4)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    log(f"  plot {path}")


# ---------------------------------------------------------------- studies


def study_convergence(args, table, summary, tmp):
    refs = manifest()
    scenes = [s for s in args.scenes if s in refs]
    py = args.mitsuba_python
    for scene in scenes:
        name = Path(scene).stem
        ref, ref_spp = refs[scene]
        log(f"convergence: {name}")
        xml_dir = tmp / f"{name}-xml"
        run([RENDER, "export-mitsuba", ROOT / scene, "-o", xml_dir])
        for spp in spp_list(args.max_spp):
            # Several seeds up to the headline's spp, where the headline
            # reads the curves; one above it (the renders are long, and
            # their error is read only for the slope).
            k = args.seeds if spp <= args.headline_spp else 1
            for sampler in args.limn_samplers:
                def render_limn(i):
                    out = tmp / f"{name}-limn-{sampler}-{spp}-s{i}.exr"
                    sec, wall, mem = limn(ROOT / scene, out, spp, ["--sampler", sampler], seed=1 + i)
                    return sec, relmse(out, ref), wall, mem
                sec, err, se, wall, mem = over_seeds(k, render_limn)
                table.add(study="convergence", scene=name, renderer=limn_label(sampler), spp=spp,
                          seconds=sec, wall_seconds=wall, relmse=err, peak_memory_mib=mem,
                          seeds=k, relmse_se=se)
            if py:
                for variant in args.variants:
                    if variant.startswith("scalar_rgb") and spp > args.max_scalar_spp:
                        continue
                    def render_mitsuba(i):
                        out = tmp / f"{name}-{variant.replace(':', '-')}-{spp}-s{i}.exr"
                        sec = mitsuba(xml_dir / "scene.xml", variant, spp, out, py, seed=MITSUBA_SEED + i)
                        return sec, relmse(out, ref), None, None
                    sec, err, se, _, _ = over_seeds(k, render_mitsuba)
                    table.add(study="convergence", scene=name, renderer=mitsuba_label(variant),
                              spp=spp, seconds=sec, relmse=err, seeds=k, relmse_se=se)
        series = []
        styles = {"limn": "o-", "limn independent": "o:", "mitsuba llvm_ad_rgb": "s--",
                  "mitsuba scalar_rgb": "^:", "mitsuba llvm_ad_rgb multijitter": "s-",
                  "mitsuba scalar_rgb multijitter": "^-"}
        for r in renderers(args):
            rows = table.select(study="convergence", scene=name, renderer=r)
            series.append((r, [(float(x["seconds"]), float(x["relmse"])) for x in rows], styles.get(r, "x-")))
        plot(args.plots / f"tradeoff-convergence-{name}.png",
             f"{name}: relMSE against render time (spp 1..{args.max_spp})", series)

    # The summary table: slope, efficiency, headline ratio.
    k = min(64, args.max_spp)
    # The headline targets: llvm_ad_rgb as exported (its default sampler)
    # and, when it was run, llvm_ad_rgb with its best stratified sampler.
    targets = [t for t in ["mitsuba llvm_ad_rgb", "mitsuba llvm_ad_rgb multijitter"]
               if t in renderers(args)]
    lines = [f"| scene | renderer | slope s | relMSE at {k} spp | seconds at {k} spp | efficiency 1/(relMSE·s) at {k} spp "
             + "".join(f"| time to {t[len('mitsuba '):]}'s error at {args.headline_spp} spp, ÷ its time " for t in targets)
             + "|", "|---|---|---|---|---|---|" + "---|" * len(targets)]
    for scene in scenes:
        name = Path(scene).stem
        _, ref_spp = refs[scene]
        goals = []
        for t in targets:
            rows = {int(r["spp"]): r for r in table.select(study="convergence", scene=name, renderer=t)}
            goals.append(rows.get(args.headline_spp))
        for r in renderers(args):
            rows = table.select(study="convergence", scene=name, renderer=r)
            if not rows:
                continue
            # Fit where the reference's noise (about relMSE(1 spp)/ref_spp,
            # if it had limn's variance) is under 1/16 of the measured error.
            one = [float(x["relmse"]) for x in rows if int(x["spp"]) == 1]
            floor = (one[0] / ref_spp) if one else 0.0
            pts = [(int(x["spp"]), float(x["relmse"])) for x in rows if float(x["relmse"]) > 16 * floor]
            s, _ = fit_slope(pts)
            at64 = [x for x in rows if int(x["spp"]) == min(64, args.max_spp)]
            e64 = float(at64[0]["relmse"]) if at64 else float("nan")
            t64 = float(at64[0]["seconds"]) if at64 else float("nan")
            ratios = []
            for label, target in zip(targets, goals):
                ratio = ""
                if target:
                    e_m, t_m = float(target["relmse"]), float(target["seconds"])
                    t, bracket = time_to_error(
                        [(float(x["seconds"]), float(x["relmse"]), relmse_se(x)) for x in rows], e_m)
                    extra = bracket is None
                    # A target's own curve meets its error at its own time:
                    # 1 exactly, with no error to give.
                    u = None if extra or r == label else ratio_uncertainty(bracket, relmse_se(target))
                    ratio = (f"{t / t_m:.2f}" + (f" ± {t / t_m * u:.2f}" if u is not None else "")
                             + (" (extrapolated)" if extra else ""))
                ratios.append(ratio)
            lines.append(f"| {name} | {r} | {s:.2f} | {e64:.3g} | {t64:.2f} | {1 / (e64 * t64):.3g} | "
                         + " | ".join(ratios) + " |")
    summary.append("## Convergence and the headline\n\n" + "\n".join(lines) + "\n")


def limn_label(sampler):
    return "limn" if sampler == "sobol" else f"limn {sampler}"


def mitsuba_label(variant):
    return "mitsuba " + variant.replace(":", " ")


def renderers(args):
    return ([limn_label(s) for s in args.limn_samplers]
            + ([mitsuba_label(v) for v in args.variants] if args.mitsuba_python else []))


def knob_sweep(args, table, study, scene, ref, values, extra_for, spps, label, title, seed=1):
    name = Path(scene).stem
    series = []
    for v in values:
        pts = []
        for spp in spps:
            out = args.tmp / f"{study}-{name}-{v}-{spp}.exr"
            sec, wall, mem = limn(ROOT / scene, out, spp, extra_for(v), seed=seed)
            e = relmse(out, ref)
            table.add(study=study, scene=name, renderer="limn", knob=label, value=v, spp=spp,
                      seconds=sec, wall_seconds=wall, relmse=e, peak_memory_mib=mem)
            pts.append((sec, e))
        series.append((f"{label} = {v}", pts, "o-"))
    plot(args.plots / f"tradeoff-{study}-{name}.png", title, series)


def knob_table(table, study, header):
    rows = table.select(study=study)
    scenes = sorted({r["scene"] for r in rows})
    lines = [f"| scene | {header} | spp | seconds | relMSE | efficiency 1/(relMSE·s) |", "|---|---|---|---|---|---|"]
    for sc in scenes:
        for r in table.select(study=study, scene=sc):
            e, t = float(r["relmse"]), float(r["seconds"])
            lines.append(f"| {sc} | {r['value']} | {r['spp']} | {t:.3f} | {e:.3g} | {1 / (e * t):.3g} |")
    return "\n".join(lines) + "\n"


def study_sphere(args, table, summary, tmp):
    refs = manifest()
    for scene in ["scenes/materials.toml", "scenes/gltf-pillars.toml"]:
        log(f"sphere sampling: {scene}")
        knob_sweep(args, table, "sphere", scene, refs[scene][0], ["solid_angle", "area"],
                   lambda v: ["--set", f"render.sphere_sampling={v}"], spp_list(min(args.max_spp, 256)),
                   "sphere_sampling", f"{Path(scene).stem}: sphere light sampling")
    summary.append("## Sphere light sampling\n\n" + knob_table(table, "sphere", "sphere_sampling"))


def study_lights(args, table, summary, tmp):
    refs = manifest()
    for scene in ["tests/scenes/one-sided-emission.toml", "scenes/gltf-pillars.toml", "scenes/checker.toml"]:
        log(f"light selection: {scene}")
        knob_sweep(args, table, "lights", scene, refs[scene][0], ["power", "uniform"],
                   lambda v: ["--set", f"render.light_selection={v}"], spp_list(min(args.max_spp, 256)),
                   "light_selection", f"{Path(scene).stem}: choosing among lights")
    summary.append("## Light selection (scenes with several lights)\n\n" + knob_table(table, "lights", "light_selection"))


def study_caustics(args, table, summary, tmp):
    refs = manifest()
    for scene in ["scenes/materials.toml", "scenes/gltf-pillars.toml"]:
        log(f"light tracing: {scene}")
        knob_sweep(args, table, "caustics", scene, refs[scene][0], [0, 0.015625, 0.0625, 0.25, 1],
                   lambda v: ["--set", f"render.light_paths={v}"], spp_list(min(args.max_spp, 256)),
                   "light_paths", f"{Path(scene).stem}: light paths per camera sample")
    summary.append("## Light tracing (render.light_paths)\n\n" + knob_table(table, "caustics", "light_paths"))


def half_box_reference(args, tmp):
    ref = tmp / "cornell-half-ref.exr"
    if not ref.exists():
        log(f"depth/rr reference: Cornell box 128x128, max_depth -1, {args.ref_spp} spp")
        limn(ROOT / "scenes/cornell-box.toml", ref, args.ref_spp,
             ["--width", 128, "--height", 128, "--max-depth=-1"], seed=99)
    return ref


def study_depth(args, table, summary, tmp):
    ref = half_box_reference(args, tmp)
    log("max_depth")
    knob_sweep(args, table, "depth", "scenes/cornell-box.toml", ref, [1, 2, 3, 4, 6, 8, 12, -1],
               lambda v: ["--width", 128, "--height", 128, f"--max-depth={v}"],
               spp_list(min(args.max_spp, 256), 4), "max_depth",
               "Cornell box 128²: max_depth against the full transport")
    summary.append("## max_depth (Cornell box 128², reference max_depth -1)\n\n" + knob_table(table, "depth", "max_depth"))


def study_rr(args, table, summary, tmp):
    ref = half_box_reference(args, tmp)
    log("rr_depth")
    knob_sweep(args, table, "rr", "scenes/cornell-box.toml", ref, [1, 2, 3, 5, 10, 1000],
               lambda v: ["--width", 128, "--height", 128, "--max-depth=-1", "--set", f"render.rr_depth={v}"],
               spp_list(min(args.max_spp, 256), 4), "rr_depth",
               "Cornell box 128², max_depth -1: Russian roulette depth")
    summary.append("## Russian roulette depth (Cornell box 128², max_depth -1)\n\n" + knob_table(table, "rr", "rr_depth"))


def study_subdivision(args, table, summary, tmp):
    scene = ROOT / "scenes/subdivision.toml"
    spp = min(64, args.max_spp)
    ref = tmp / "subdivision-level8.exr"
    log(f"subdivision reference: level 8, {16 * spp} spp")
    limn(scene, ref, 16 * spp, ["--subdiv-levels", 8], seed=99)
    for level in range(0, 9):
        out = tmp / f"subdivision-{level}.exr"
        sec, wall, mem = limn(scene, out, spp, ["--subdiv-levels", level], seed=1)
        tris = run([RENDER, "info", scene, "--subdiv-levels", level]).stdout
        m = re.search(r"BVH: (\d+) primitives", tris)
        table.add(study="subdivision", scene="subdivision", renderer="limn", knob="level", value=level,
                  spp=spp, seconds=sec, wall_seconds=wall, relmse=relmse(out, ref), peak_memory_mib=mem,
                  note=(f"{m.group(1)} primitives" if m else ""))
    rows = table.select(study="subdivision")
    plot(args.plots / "tradeoff-subdivision.png",
         f"subdivision.toml, {spp} spp: error against level 8, by level (wall time)",
         [("levels 0..8", [(float(r["wall_seconds"]), float(r["relmse"])) for r in rows], "o-")])
    lines = ["| level | primitives | wall seconds | render seconds | peak memory MiB | relMSE vs level 8 |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['value']} | {r['note'].split()[0] if r['note'] else ''} | {float(r['wall_seconds']):.2f} | {float(r['seconds']):.2f} | "
                     f"{float(r['peak_memory_mib'] or 0):.0f} | {float(r['relmse']):.3g} |")
    summary.append(f"## Subdivision level (scenes/subdivision.toml, {spp} spp, against level 8 at {16 * spp} spp)\n\n"
                   "The level-8 row measures the noise floor: both images at level 8, different seeds.\n\n"
                   + "\n".join(lines) + "\n")


def study_texture(args, table, summary, tmp):
    help_text = run([RENDER, "--help"]).stdout
    if "--texture-filter" not in help_text:
        log("texture: this render has no --texture-filter; skipped")
        return
    refs = manifest()
    scene = "scenes/checker.toml"
    filters = ["none", "bilinear", "trilinear", "ewa"]
    log("texture filter")
    knob_sweep(args, table, "texture", scene, refs[scene][0], filters,
               lambda v: ["--texture-filter", v], spp_list(min(args.max_spp, 256)),
               "texture_filter", "checker.toml: texture filter")
    summary.append("## Texture filter (scenes/checker.toml)\n\n" + knob_table(table, "texture", "texture_filter"))


STUDIES = {"convergence": study_convergence, "sphere": study_sphere, "lights": study_lights, "caustics": study_caustics,
           "depth": study_depth,
           "rr": study_rr, "subdivision": study_subdivision, "texture": study_texture}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--study", action="append", choices=list(STUDIES), help="run only these (repeatable)")
    ap.add_argument("--scenes", default=None, help="comma-separated scene files for the convergence study "
                    "(default: every scenes/*.toml with a reference)")
    ap.add_argument("--max-spp", type=int, default=1024)
    ap.add_argument("--max-scalar-spp", type=int, default=256, help="largest spp for Mitsuba scalar_rgb (slow)")
    ap.add_argument("--headline-spp", type=int, default=256, help="the spp of llvm_ad_rgb's error the headline targets")
    ap.add_argument("--seeds", type=int, default=4,
                    help="convergence study: renders per renderer and spp up to --headline-spp, each "
                         "with its own seed; relMSE is their mean (with its standard error), seconds "
                         "their median (1: one seed, as before session 16)")
    ap.add_argument("--ref-spp", type=int, default=4096, help="spp of limn's own references (depth, rr)")
    ap.add_argument("--mitsuba-python", default=None, help="Python with Mitsuba 3 (none: limn only)")
    ap.add_argument("--variants", default="llvm_ad_rgb,scalar_rgb,llvm_ad_rgb:multijitter,scalar_rgb:multijitter",
                    help="Mitsuba variants for the convergence study; VARIANT:SAMPLER replaces the "
                         "exported scene's sampler (the exporter writes independent, Mitsuba's default)")
    ap.add_argument("--limn-samplers", default="sobol,independent",
                    help="limn's samplers in the convergence study (render --sampler); sobol, the "
                         "default, is labelled plain 'limn'")
    ap.add_argument("--keep", action="store_true", help="keep the rows of studies not run now from --out's CSV")
    ap.add_argument("--out", type=Path, default=ROOT / "out/tradeoff")
    ap.add_argument("--plots", type=Path, default=ROOT / "docs/images")
    args = ap.parse_args()
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    args.variants = [v for v in args.variants.split(",") if v]
    args.limn_samplers = [v for v in args.limn_samplers.split(",") if v]
    args.scenes = (args.scenes.split(",") if args.scenes else
                   sorted(f"scenes/{p.name}" for p in (ROOT / "scenes").glob("*.toml")))
    args.out.mkdir(parents=True, exist_ok=True)
    args.plots.mkdir(parents=True, exist_ok=True)
    args.tmp = args.out / "images"
    args.tmp.mkdir(exist_ok=True)
    table = Table(args.out / "tradeoff.csv")
    studies = args.study or list(STUDIES)
    if args.keep and table.path.exists():
        # Keep the other studies' rows from an earlier run (and its summary).
        with open(table.path) as f:
            table.rows = [r for r in csv.DictReader(f) if r["study"] not in studies]
    summary = [f"# Trade-off sweep, {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC, "
               f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f} at the start\n"]
    for name in studies:
        STUDIES[name](args, table, summary, args.tmp)
        (args.out / "summary.md").write_text("\n".join(summary))
    summary[0] = summary[0].rstrip() + f", load {os.getloadavg()[0]:.1f} at the end\n"
    (args.out / "summary.md").write_text("\n".join(summary))
    log(f"wrote {args.out / 'tradeoff.csv'} and {args.out / 'summary.md'}")


if __name__ == "__main__":
    main()
