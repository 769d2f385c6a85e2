#!/usr/bin/env python3
"""Speed against accuracy, measured: limn (and Mitsuba 3 beside it) over
samples per pixel and over the knobs that buy speed with error.

Run through scripts/measure/tradeoff.sh, which builds limn, sets up the Mitsuba
venv and calls this with that venv's Python (it needs matplotlib, and
Mitsuba for the side-by-side study).

Studies (--study, default all):
  convergence  every scene with a reference in reference_images/: limn at
               spp 1, 4, 16, ..., --max-spp with each of --limn-samplers
               (sobol, the default, and independent); Mitsuba (--variants)
               llvm_ad_rgb with each of its samplers, independent (as
               exported: Mitsuba's default), multijitter, ldsampler and
               orthogonal, and scalar_rgb as exported, at the same spp (same
               machine, same run). Mitsuba rounds some counts: ldsampler
               renders 1 spp as 4, orthogonal needs a prime's square (1 ->
               4, 16 -> 25, 64 -> 121, 256 -> 289, 1024 -> 1369); a row
               keeps the spp it was asked for in `spp`, the count rendered
               in `actual_spp`, and its seconds and relMSE are that render's
               (a count two levels round to is rendered once, filed under
               the larger level). relMSE against the Mitsuba reference; the
               convergence slope s of relMSE ~ spp^s over the spp rendered
               (fitted where the reference's own noise is below a sixteenth
               of the error), efficiency 1/(relMSE x seconds), and the
               headline: the time limn needs to reach the error llvm_ad_rgb
               reaches at --headline-spp, as a ratio of llvm_ad_rgb's time,
               against llvm_ad_rgb as exported and against its best sampler.
               The best sampler, per scene, is the llvm_ad_rgb sampler run
               with the lowest relMSE x seconds at --headline-spp (the most
               efficient there). The summary also gives the ratio against
               each sampler, the bar (limn's time to llvm_ad_rgb's
               as-exported error / scalar_rgb's time to it) and the
               geometric mean of each column over the scenes. Up to
               --headline-spp every renderer renders --seeds images (default
               4), each with its own seed: relMSE is their mean, seconds
               their median, and the headline carries a standard error from
               the seeds' spread (timing noise not included).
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
               scenes/checker.toml and the grazing albedo planes
               (tests/scenes/grazing-checker.toml, grazing-texture.toml)
               against their Mitsuba references.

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

ROOT = Path(__file__).resolve().parents[2]
RENDER = Path(os.environ.get("LIMN_RENDER", ROOT / "target/release/render"))
# Seeds for Mitsuba's sweep renders: the references used seeds 0..passes-1.
MITSUBA_SEED = 7777
FIELDS = ["study", "scene", "renderer", "knob", "value", "spp", "seconds",
          "wall_seconds", "relmse", "peak_memory_mib", "note", "seeds", "relmse_se", "actual_spp"]
# Mitsuba's samplers, for the convergence study's "best" target: independent
# is what the exporter writes (Mitsuba's default), the others stratify.
MITSUBA_SAMPLERS = ["independent", "multijitter", "ldsampler", "orthogonal"]
# The variant the headline compares against, and the one that sets the bar.
HEADLINE_VARIANT = "llvm_ad_rgb"
BAR_VARIANT = "scalar_rgb"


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
    seconds and the spp it rendered (its sampler may round `spp` up)."""
    variant, _, sampler = variant.partition(":")
    runs = 2 if variant.startswith("llvm") else 1
    p = run([py, ROOT / "scripts/measure/bench_mitsuba.py", xml, "--variant", variant,
             "--runs", runs, "--spp", spp, "--seed", seed, "--exr", out, "--json",
             *(["--sampler", sampler] if sampler else [])])
    res = json.loads([l for l in p.stdout.splitlines() if l.startswith("{")][-1])
    return (res["median_rest_s"] if runs > 1 else res["median_s"]), int(res["spp"])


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
        ref = refs[scene][0]
        log(f"convergence: {name}")
        xml_dir = tmp / f"{name}-xml"
        run([RENDER, "export-mitsuba", ROOT / scene, "-o", xml_dir])
        # The spp each Mitsuba variant has rendered in this scene: a sampler
        # that rounds two levels to the same count (orthogonal and
        # ldsampler render 1 spp as 4) measures that count once, filed
        # under the larger level, the one nearer the count (so the 4-spp
        # level, which the headline may read, has its row).
        rendered = {v: set() for v in args.variants}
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
                          seeds=k, relmse_se=se, actual_spp=spp)
            if py:
                for variant in args.variants:
                    if variant.startswith(BAR_VARIANT) and spp > args.max_scalar_spp:
                        continue
                    def render_mitsuba(i):
                        out = tmp / f"{name}-{variant.replace(':', '-')}-{spp}-s{i}.exr"
                        sec, done = mitsuba(xml_dir / "scene.xml", variant, spp, out, py, seed=MITSUBA_SEED + i)
                        return sec, relmse(out, ref), None, None, done
                    first = render_mitsuba(0)
                    done = first[4]
                    if done in rendered[variant]:
                        row = table.select(study="convergence", scene=name, renderer=mitsuba_label(variant),
                                           actual_spp=done)[0]
                        log(f"  {mitsuba_label(variant)}: {spp} spp renders {done}, as {row['spp']} spp "
                            f"did: its row moves to {spp} spp")
                        row.update(spp=spp, note=(f"Mitsuba rendered {done} spp" if done != spp else ""))
                        table.save()
                        continue
                    rendered[variant].add(done)
                    sec, err, se, _, _ = over_seeds(k, lambda i: first if i == 0 else render_mitsuba(i))
                    table.add(study="convergence", scene=name, renderer=mitsuba_label(variant),
                              spp=spp, seconds=sec, relmse=err, seeds=k, relmse_se=se, actual_spp=done,
                              note=(f"Mitsuba rendered {done} spp" if done != spp else ""))
        series = []
        for r in renderers(args):
            rows = table.select(study="convergence", scene=name, renderer=r)
            series.append((r, [(float(x["seconds"]), float(x["relmse"])) for x in rows], plot_style(r)))
        plot(args.plots / f"tradeoff-convergence-{name}.png",
             f"{name}: relMSE against render time (spp 1..{args.max_spp})", series)
    summary.append(convergence_summary(args, table, [Path(s).stem for s in scenes],
                                       {Path(s).stem: refs[s][1] for s in scenes}))


def actual_spp(row):
    """The spp a convergence row rendered (rows without the column: its spp)."""
    return int(row.get("actual_spp") or row["spp"])


def efficiency_cost(row):
    """relMSE x seconds: the lower, the more efficient (the best-target rule)."""
    return float(row["relmse"]) * float(row["seconds"])


def ratio_to(rows, target, own=False):
    """The headline ratio of a renderer's convergence rows against a target
    row: (time to the target's relMSE ÷ the target's seconds, its relative
    standard error or None, extrapolated?). `own`: the rows are the
    target's own curve, which meets its error at its own time (1 exactly,
    with no error to give)."""
    if own:
        return 1.0, None, False
    e_m, t_m = float(target["relmse"]), float(target["seconds"])
    t, bracket = time_to_error([(float(x["seconds"]), float(x["relmse"]), relmse_se(x)) for x in rows], e_m)
    extra = bracket is None
    u = None if extra else ratio_uncertainty(bracket, relmse_se(target))
    return t / t_m, u, extra


def fmt_ratio(ratio, u=None, extra=False):
    return (f"{ratio:.2f}" + (f" ± {ratio * u:.2f}" if u is not None else "")
            + (" (extrapolated)" if extra else ""))


def geomean_cell(cells):
    """Geometric mean of (ratio, relative s.e., extrapolated) cells, the
    scenes taken as independent for its ± (shown only when every cell has
    one), and how many of them were extrapolated."""
    cells = [c for c in cells if c and math.isfinite(c[0]) and c[0] > 0]
    if not cells:
        return ""
    g = math.exp(statistics.fmean(math.log(c[0]) for c in cells))
    u = (math.sqrt(sum(c[1] ** 2 for c in cells)) / len(cells)
         if all(c[1] is not None for c in cells) else None)
    n_extra = sum(1 for c in cells if c[2])
    return fmt_ratio(g, u) + (f" ({n_extra} of {len(cells)} extrapolated)" if n_extra else "")


def convergence_summary(args, table, names, ref_spp):
    """The convergence study's tables: per renderer (slope, error, time,
    efficiency, time to the headline targets) and the headline per scene."""
    h = args.headline_spp
    k = min(64, args.max_spp)
    rs = renderers(args)
    exported = mitsuba_label(HEADLINE_VARIANT)
    candidates = [mitsuba_label(v) for v in args.variants
                  if v.partition(":")[0] == HEADLINE_VARIANT and mitsuba_label(v) in rs]
    bar = mitsuba_label(BAR_VARIANT)
    ours = limn_label(args.limn_samplers[0])

    def at(name, renderer, spp):
        rows = [r for r in table.select(study="convergence", scene=name, renderer=renderer)
                if int(r["spp"]) == spp]
        return rows[0] if rows else None

    def best_of(name):
        """llvm_ad_rgb's most efficient sampler at the headline spp, and the
        runner-up (label, row)."""
        runs = sorted(((c, at(name, c, h)) for c in candidates if at(name, c, h)),
                      key=lambda c: efficiency_cost(c[1]))
        return runs[0] if runs else None, runs[1] if len(runs) > 1 else None

    def sampler_name(label):
        rest = label[len(exported):].strip()
        return rest or "independent (as exported)"

    lines = [f"| scene | renderer | slope s | relMSE at {k} spp | seconds at {k} spp "
             f"| efficiency 1/(relMSE·s) at {k} spp "
             f"| time to {HEADLINE_VARIANT}'s error at {h} spp (as exported), ÷ its time "
             f"| time to {HEADLINE_VARIANT}'s best sampler's error at {h} spp, ÷ its time |",
             "|---|---|---|---|---|---|---|---|"]
    head = [f"| scene | ÷ {HEADLINE_VARIANT} as exported "
            + "".join(f"| ÷ {HEADLINE_VARIANT} {c[len(exported):].strip()} " for c in candidates if c != exported)
            + f"| {HEADLINE_VARIANT}'s best sampler at {h} spp | **÷ {HEADLINE_VARIANT} best** "
            + (f"| ÷ {BAR_VARIANT} as exported, to {HEADLINE_VARIANT}'s error " if bar in rs else "") + "|"]
    head.append("|---" * (head[0].count("|") - 1) + "|")
    columns = {}  # headline column -> its cells over the scenes, for the geomean
    for name in names:
        best, runner_up = best_of(name)
        goals = [at(name, exported, h), best[1] if best else None]
        for r in rs:
            rows = table.select(study="convergence", scene=name, renderer=r)
            if not rows:
                continue
            # Fit where the reference's noise (about relMSE(1 spp)/ref_spp,
            # if it had this renderer's variance, read off its fewest-spp
            # row) is under 1/16 of the measured error.
            low = min(rows, key=actual_spp)
            floor = float(low["relmse"]) * actual_spp(low) / ref_spp[name]
            s, _ = fit_slope([(actual_spp(x), float(x["relmse"])) for x in rows if float(x["relmse"]) > 16 * floor])
            row64 = at(name, r, k)
            e64 = float(row64["relmse"]) if row64 else float("nan")
            t64 = float(row64["seconds"]) if row64 else float("nan")
            rounded = f" ({actual_spp(row64)} spp)" if row64 and actual_spp(row64) != k else ""
            ratios = [fmt_ratio(*ratio_to(rows, g, own=(g is goals[0] and r == exported)
                                                       or (best and g is goals[1] and r == best[0])))
                      if g else "" for g in goals]
            lines.append(f"| {name} | {r} | {s:.2f} | {e64:.3g}{rounded} | {t64:.2f} | {1 / (e64 * t64):.3g} | "
                         + " | ".join(ratios) + " |")
        # The headline row: limn against each llvm_ad_rgb sampler's error at
        # the headline spp, against the best of them, and the bar.
        mine = table.select(study="convergence", scene=name, renderer=ours)
        cells = []
        for c in candidates:
            g = at(name, c, h)
            cells.append((c, ratio_to(mine, g) if g and mine else None))
        if best:
            margin = (f", {efficiency_cost(runner_up[1]) / efficiency_cost(best[1]):.2f}× "
                      f"{sampler_name(runner_up[0]).split()[0]}'s efficiency" if runner_up else "")
            best_name = f"{sampler_name(best[0])}{margin}"
            cells.append(("best", ratio_to(mine, best[1]) if mine else None))
        else:
            best_name = ""
            cells.append(("best", None))
        if bar in rs:
            target = goals[0]
            bar_rows = table.select(study="convergence", scene=name, renderer=bar)
            cell = None
            if target and mine and bar_rows:
                r_limn, _, x_limn = ratio_to(mine, target)
                r_bar, _, x_bar = ratio_to(bar_rows, target)
                cell = (r_limn / r_bar, None, x_limn or x_bar)
            cells.append((bar, cell))
        for label, cell in cells:
            columns.setdefault(label, []).append(cell)
        text = {label: fmt_ratio(*cell) if cell else "" for label, cell in cells}
        head.append(f"| {name} | {text.get(exported, '')} "
                    + "".join(f"| {text[c]} " for c in candidates if c != exported)
                    + f"| {best_name} | {bold(text['best'])} "
                    + (f"| {text[bar]} " if bar in rs else "") + "|")
    means = {label: geomean_cell(cells) for label, cells in columns.items()}
    head.append(f"| geomean | {means.get(exported, '')} "
                + "".join(f"| {means[c]} " for c in candidates if c != exported)
                + f"| | {bold(means.get('best', ''))} " + (f"| {means[bar]} " if bar in rs else "") + "|")
    table_text = "## Convergence and the headline\n\n" + "\n".join(lines) + "\n"
    if not candidates:
        return table_text
    return (table_text + "\n"
            f"### The headline: {ours}'s time to Mitsuba's error, ÷ Mitsuba's time\n\n"
            f"Each column's target is {HEADLINE_VARIANT}'s mean relMSE at {h} spp with that sampler "
            f"(a sampler that rounds the count up, as orthogonal rounds to a prime's square, is "
            f"taken at the count it rendered, with that render's seconds). "
            f"Its best sampler, per scene, is the one of "
            f"{', '.join(sampler_name(c).split()[0] for c in candidates)} with the lowest relMSE × seconds "
            f"at {h} spp (the highest efficiency; beside it, how many times more efficient it was than "
            f"the runner-up). Below 1: {ours} is faster to the same error. The bar column divides "
            f"{ours}'s time to {HEADLINE_VARIANT}'s as-exported error by {BAR_VARIANT}'s time to it.\n\n"
            + "\n".join(head) + "\n\n"
            f"Geometric mean over {len(names)} scenes: ÷ {HEADLINE_VARIANT} as exported "
            f"{means.get(exported) or 'n/a'}; ÷ {HEADLINE_VARIANT}'s best sampler {means.get('best') or 'n/a'}.\n")


def bold(cell):
    return f"**{cell}**" if cell else ""


def plot_style(label):
    """A marker and line per renderer: circles for limn, squares for
    llvm_ad_rgb, triangles for scalar_rgb; the line by sampler."""
    if label.startswith("limn"):
        return "o-" if label == "limn" else "o:"
    marker = "s" if HEADLINE_VARIANT in label else "^"
    line = {"multijitter": "-", "ldsampler": "-.", "orthogonal": ":"}.get(label.split()[-1], "--")
    return marker + line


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
    for scene in ["tests/scenes/one-sided-emission.toml", "scenes/gltf-pillars.toml", "scenes/checker.toml",
                  "scenes/mesh-knot.toml", "scenes/subdivision.toml"]:
        log(f"light selection: {scene}")
        knob_sweep(args, table, "lights", scene, refs[scene][0], ["spatial", "power", "uniform"],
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
    filters = ["none", "bilinear", "trilinear", "ewa", "box"]
    for scene in ["scenes/checker.toml", "tests/scenes/grazing-checker.toml", "tests/scenes/grazing-texture.toml"]:
        log(f"texture filter: {scene}")
        knob_sweep(args, table, "texture", scene, refs[scene][0], filters,
                   lambda v: ["--texture-filter", v], spp_list(min(args.max_spp, 256)),
                   "texture_filter", f"{Path(scene).stem}: texture filter")
    summary.append("## Texture filter (scenes/checker.toml and the grazing albedo planes)\n\n"
                   + knob_table(table, "texture", "texture_filter"))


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
                         "their median")
    ap.add_argument("--ref-spp", type=int, default=4096, help="spp of limn's own references (depth, rr)")
    ap.add_argument("--mitsuba-python", default=None, help="Python with Mitsuba 3 (none: limn only)")
    ap.add_argument("--variants",
                    default=",".join([HEADLINE_VARIANT] + [f"{HEADLINE_VARIANT}:{s}" for s in MITSUBA_SAMPLERS[1:]]
                                     + [BAR_VARIANT]),
                    help="Mitsuba variants for the convergence study (default: %(default)s); "
                         "VARIANT:SAMPLER replaces the exported scene's sampler (the exporter writes "
                         "independent, Mitsuba's default). The headline's best sampler is chosen among "
                         "the llvm_ad_rgb entries given. Cost on 2 cores over the six scenes at the "
                         "defaults (1024 spp, 4 seeds): about 10 minutes per llvm_ad_rgb sampler "
                         "(each render is run twice, the first compiling the kernel; orthogonal "
                         "about 12, rendering 1369 spp for 1024), 5 for scalar_rgb up to "
                         "--max-scalar-spp 256 (add scalar_rgb:multijitter, about 6 more, for the bar "
                         "like for like), and 5 per limn sampler: about an hour in all")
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
