"""Plots of scripts/measure/scaling.sh's tables: docs/data/scaling-*.csv to
docs/images/scaling-*.png."""

import csv
import math
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

root = pathlib.Path(__file__).resolve().parents[2]
data, images = root / "docs" / "data", root / "docs" / "images"
conditions = (data / "scaling-conditions.txt").read_text().strip()


def rows(name):
    with open(data / name) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def save(fig, name):
    fig.text(0.01, 0.01, conditions, fontsize=7, color="0.4")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(images / name, dpi=110)
    print("wrote", images / name)


t = rows("scaling-triangles.csv")
n = [r["triangles"] for r in t]

fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(n, [r["render_s"] for r in t], "o-", label="limn render")
# A logarithmic fit through the points, a + b·log2(n), where there are
# two triangle counts or more to fit.
xs = [math.log2(v) for v in n]
ys = [r["render_s"] for r in t]
mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
sxx = sum((x - mx) ** 2 for x in xs)
if sxx > 0:
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    a = my - b * mx
    ax.plot(n, [a + b * x for x in xs], "--", color="0.5", label=f"{a:.2f} + {b:.3f}·log2(n) s")
ax.set_xscale("log")
ax.set_xlabel(f"triangles (Spot, {len(n)} Loop subdivision levels)")
ax.set_ylabel("render seconds")
ax.set_ylim(bottom=0)
ax.set_title("Render time against triangle count")
ax.legend()
save(fig, "scaling-triangles.png")

fig, ax = plt.subplots(figsize=(6, 4))
ax.loglog(n, [r["bvh_build_ms"] for r in t], "o-", label="BVH build (obvhs medium_build + checks)")
ax.loglog(n, [n[-1] and r["triangles"] * t[-1]["bvh_build_ms"] / n[-1] for r in t], "--", color="0.5", label="linear")
ax.set_xlabel("triangles")
ax.set_ylabel("milliseconds")
ax.set_title("BVH build time against triangle count")
ax.legend()
save(fig, "scaling-bvh-build.png")

th = rows("scaling-threads.csv")
fig, ax = plt.subplots(figsize=(6, 4))
k = [r["threads"] for r in th]
s = [r["render_s"] for r in th]
ax.plot(k, s, "o-", label="limn render (bunny)")
ax.plot(k, [s[0] / v for v in k], "--", color="0.5", label="ideal: 1/threads")
ax.set_xlabel("threads (2 cores)")
ax.set_ylabel("render seconds")
ax.set_xticks(k)
ax.set_ylim(bottom=0)
ax.set_title("Render time against threads")
ax.legend()
save(fig, "scaling-threads.png")
