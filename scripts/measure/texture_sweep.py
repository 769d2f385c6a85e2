#!/usr/bin/env python3
"""Texture filtering: error against time, per filter (docs/textures.md).

For each scene in scripts/measure/texture-sweep/ (a grazing checkerboard plane, a
mirror sphere reflecting it, a glass sphere refracting it, an image-textured
mesh), render at spp 1, 4, 16, 64, 256 with each texture filter and record
the render seconds (the render loop, from --stats) and the error against a
high-spp reference rendered without filtering: texture_filter = "bilinear"
by default (point samples of the bilinearly reconstructed texture, the
reconstruction trilinear and EWA also use under a texel, so its high-spp
render is the pixel integral they converge to; "none" point-samples the
nearest texel, a different reconstruction of an image, and the same
checkerboard). The sweep uses seed 1, the reference seed 0, so their noise
is independent.

Writes OUT/sweep.csv, OUT/sweep.png (log-log error against time, one panel
per scene) and OUT/table.md (the table for docs/textures.md), and a timing
table of the cost of differentials: each filter at a fixed spp, the median
of --repeats runs, as a ratio to "bilinear" (no differentials) measured in
the same run.

usage: texture_sweep.py [--out DIR] [--ref-spp N] [--repeats N] [--bin PATH]
Needs numpy and matplotlib (e.g. the Mitsuba venv's python: eval "$(scripts/mitsuba_env.sh)", then
$LIMN_MITSUBA_VENV/bin/python).
"""

import argparse
import csv
import json
import os
import resource
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SWEEP_SCENES = os.path.join(ROOT, "scripts", "measure", "texture-sweep")
SCENES = ["grazing-plane", "mirror-sphere", "glass-sphere", "image-mesh"]
FILTERS = ["none", "bilinear", "trilinear", "ewa", "box"]
SPPS = [1, 4, 16, 64, 256]


def cpu_of_children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def render(binary, scene, out, spp, filt, seed, stats, cpu=False):
    """Render seconds (wall, the render loop); with cpu, also the process's
    CPU seconds (user + system, all threads: less sensitive than wall time
    to other jobs on a shared machine)."""
    cmd = [binary, scene, "-o", out, "--spp", str(spp), "--seed", str(seed),
           "--texture-filter", filt, "-q", "--stats", stats]
    c0 = cpu_of_children()
    subprocess.run(cmd, check=True)
    c1 = cpu_of_children()
    with open(stats) as f:
        secs = json.load(f)["seconds"]
    return (secs, c1 - c0) if cpu else secs


def compare(binary, a, b):
    r = subprocess.run([binary, "compare", a, b, "--json"], check=True,
                       capture_output=True, text=True)
    return json.loads(r.stdout)


def timing_table(args, scenes, timing):
    lines = []
    lines.append(f"Cost at {args.timing_spp} spp: CPU seconds of the whole process (median of "
                 f"{args.repeats} interleaved runs; in brackets the ratio to `bilinear`, which "
                 "computes no differentials; then the same for the render loop's wall time):\n")
    lines.append("| scene | " + " | ".join(FILTERS) + " | wall: " + " | ".join(FILTERS) + " |")
    lines.append("|---|" + "---|" * (2 * len(FILTERS)))
    for name in scenes:
        t = timing[name]
        cpu = [f"{t[f + '_cpu']:.2f} ({t[f + '_cpu'] / t['bilinear_cpu']:.3f})" for f in FILTERS]
        wall = [f"{t[f]:.2f} ({t[f] / t['bilinear']:.3f})" for f in FILTERS]
        lines.append(f"| {name} | " + " | ".join(cpu) + " | " + " | ".join(wall) + " |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "target", "texture-sweep"))
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--ref-filter", default="bilinear", choices=FILTERS)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--timing-spp", type=int, default=64)
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "render"))
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--timing-only", action="store_true",
                    help="only the cost table (OUT/timing.md), no error sweep")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    scenes = args.scenes.split(",")
    rows = []
    for name in [] if args.timing_only else scenes:
        scene = os.path.join(SWEEP_SCENES, name + ".toml")
        ref = os.path.join(args.out, f"ref-{name}-{args.ref_filter}-{args.ref_spp}.exr")
        if not os.path.exists(ref):
            s = render(args.bin, scene, ref, args.ref_spp, args.ref_filter, 0,
                       os.path.join(args.out, "ref-stats.json"))
            print(f"{name}: reference {args.ref_spp} spp in {s:.1f} s", flush=True)
        for filt in FILTERS:
            for spp in SPPS:
                out = os.path.join(args.out, f"{name}-{filt}-{spp}.exr")
                secs = render(args.bin, scene, out, spp, filt, 1,
                              os.path.join(args.out, "stats.json"))
                c = compare(args.bin, out, ref)
                rows.append(dict(scene=name, filter=filt, spp=spp, seconds=secs,
                                 mse=c["mse"], relmse=c["relmse"],
                                 mean_bias=c["mean_bias"]))
                print(f"{name:14s} {filt:9s} {spp:4d} spp {secs:7.3f} s "
                      f"relMSE {c['relmse']:.3e} MSE {c['mse']:.3e}", flush=True)
    # The cost of differentials: each filter at one spp, medians of repeats,
    # interleaved so that load on the machine hits every filter alike.
    timing = {}
    for name in scenes:
        scene = os.path.join(SWEEP_SCENES, name + ".toml")
        times = {f: [] for f in FILTERS}
        cpus = {f: [] for f in FILTERS}
        for _ in range(args.repeats):
            for filt in FILTERS:
                wall, cpu = render(
                    args.bin, scene, os.path.join(args.out, "timing.exr"),
                    args.timing_spp, filt, 1, os.path.join(args.out, "stats.json"), cpu=True)
                times[filt].append(wall)
                cpus[filt].append(cpu)
        timing[name] = {f: statistics.median(t) for f, t in times.items()}
        timing[name].update({f + "_cpu": statistics.median(t) for f, t in cpus.items()})
        print(name, {f: round(v, 3) for f, v in timing[name].items()}, flush=True)

    if args.timing_only:
        with open(os.path.join(args.out, "timing.md"), "w") as f:
            f.write(timing_table(args, scenes, timing))
        print(timing_table(args, scenes, timing))
        return 0
    with open(os.path.join(args.out, "sweep.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    with open(os.path.join(args.out, "timing.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["scene", "spp"] + [f"{x}_seconds" for x in FILTERS]
                   + [f"{x}_cpu_seconds" for x in FILTERS])
        for name in scenes:
            w.writerow([name, args.timing_spp] + [timing[name][x] for x in FILTERS]
                       + [timing[name][x + "_cpu"] for x in FILTERS])

    # Markdown: relMSE per scene, filter and spp; then the goal check.
    def get(name, filt, spp):
        return next(r for r in rows if r["scene"] == name and r["filter"] == filt
                    and r["spp"] == spp)
    lines = []
    for name in scenes:
        lines.append(f"**{name}** (relMSE against {args.ref_spp} spp `{args.ref_filter}`; "
                     "render seconds in brackets)\n")
        lines.append("| filter | " + " | ".join(f"{s} spp" for s in SPPS) + " |")
        lines.append("|---|" + "---|" * len(SPPS))
        for filt in FILTERS:
            cells = [f"{get(name, filt, s)['relmse']:.2e} ({get(name, filt, s)['seconds']:.2f})"
                     for s in SPPS]
            lines.append(f"| {filt} | " + " | ".join(cells) + " |")
        lines.append("")
    lines.append(timing_table(args, scenes, timing))
    lines.append("")
    lines.append(f"Goal: a filter at 4 spp reaches an error no higher than unfiltered "
                 f"(`{args.ref_filter}`) at 64 spp:\n")
    filtered = [f for f in FILTERS if f not in ("none", "bilinear")]
    lines.append(f"| scene | {args.ref_filter} 64 spp | " + " | ".join(f"{f} 4 spp" for f in filtered) + " | met by |")
    lines.append("|---|---|" + "---|" * len(filtered) + "---|")
    for name in scenes:
        n64 = get(name, args.ref_filter, 64)["relmse"]
        at4 = [(f, get(name, f, 4)["relmse"]) for f in filtered]
        met = [f for f, v in at4 if v <= n64]
        lines.append(f"| {name} | {n64:.2e} | " + " | ".join(f"{v:.2e}" for _, v in at4) + " | "
                     f"{', '.join(met) if met else 'no'} |")
    table = "\n".join(lines) + "\n"
    with open(os.path.join(args.out, "table.md"), "w") as f:
        f.write(table)
    print(table)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(scenes), figsize=(4.2 * len(scenes), 3.8))
    if len(scenes) == 1:
        axes = [axes]
    for ax, name in zip(axes, scenes):
        for filt in FILTERS:
            pts = [get(name, filt, s) for s in SPPS]
            ax.loglog([p["seconds"] for p in pts], [p["relmse"] for p in pts],
                      marker="o", label=filt)
        ax.set_title(name)
        ax.set_xlabel("render seconds")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("relMSE vs unfiltered reference")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "sweep.png"), dpi=110)
    print("wrote", os.path.join(args.out, "sweep.csv"), "sweep.png, table.md")


if __name__ == "__main__":
    sys.exit(main())
