#!/usr/bin/env python3
"""How much each sampler lowers a scene's noise: the seed-to-seed relative
variance per sample of limn's samplers and, optionally, of Mitsuba 3's.

For each scene, renderer, sampler and spp, K images are rendered with seeds
base..base+K-1. Per pixel and channel the sample variance s² across the K
images is divided by (M² + eps), M being the scene's mean image over all of
limn's renders of it (every sampler and spp: one denominator per scene, so
that the ratio of two rows is the ratio of their variances). The mean of
that over pixels and channels, times spp, is the row's "relvar·spp":

    relvar·spp = spp · mean over pixels and channels of s² / (M² + eps)

With eps = 0.01 (the default, as in `render compare`'s relMSE) the mean
relative variance is the relMSE one render is expected to have against the
converged image, bias aside. Independent samples give variance ∝ 1/spp, so
relvar·spp is flat across spp for them; a stratifying sampler's falls as
spp grows. "gain" is the renderer's independent relvar·spp over the row's
(both at the same requested spp). Where Mitsuba rounds the spp up
(orthogonal 16 -> 25, 64 -> 121; multijitter and ldsampler at other counts)
the row gives the spp it rendered and multiplies by that. "±" is an
approximate standard error: the spread over seeds of each seed's share of
the mean, over √K.

Runs with a Python that has numpy and mitsuba (EXRs are read through
mitsuba.Bitmap), for instance the venv scripts/mitsuba_env.sh makes:

    eval "$(scripts/mitsuba_env.sh)"
    "$LIMN_MITSUBA_VENV/bin/python" scripts/measure/sampler_variance.py \\
        benches/scenes/gltf-textured-gaussian.toml scenes/checker.toml \\
        --spp 16 64 --seeds 8 --mitsuba --out out/sampler-variance

Without --mitsuba only limn renders (target/release/render, or --render,
or $LIMN_RENDER). --mitsuba exports each scene with `render
export-mitsuba` and renders it with scripts/measure/bench_mitsuba.py (variant
llvm_ad_rgb unless --variant) and each of --mitsuba-samplers.

Output: a table per scene on stdout, results.json in --out (one record per
row), and per row the mean and variance images as .npy files there.
--bias-against DIR compares each row's mean image with the row of the same
scene, renderer, sampler and spp in another run's --out (say, before a
change): the relative difference of the image means and its z-score, and
the mean over pixels of the squared per-pixel z-score (about 1 where the
two agree and their seeds' images are independent; the per-pixel variances are estimated from the seeds, which
lifts it a little above 1: about 1.2 for K = 8).
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MITSUBA_SAMPLERS = ["independent", "multijitter", "ldsampler", "orthogonal"]


def run(cmd):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"failed ({p.returncode}): {' '.join(map(str, cmd))}\n{p.stderr}")
    return p


_mi = None


def read_exr(path):
    """An EXR's RGB as float64 (height, width, 3)."""
    global _mi
    if _mi is None:
        import mitsuba
        mitsuba.set_variant("scalar_rgb")
        _mi = mitsuba
    return np.array(_mi.Bitmap(str(path)), dtype=np.float64)[..., :3]


def render_limn(render, scene, out, spp, seed, sampler, threads):
    run([render, scene, "-o", out, "--spp", spp, "--seed", seed, "--sampler", sampler, "--quiet",
         *(["--threads", threads] if threads else [])])
    return spp


def render_mitsuba(xml, out, spp, seed, sampler, variant, threads):
    py = os.environ.get("LIMN_MITSUBA_PYTHON", sys.executable)
    p = run([py, ROOT / "scripts/measure/bench_mitsuba.py", xml, "--variant", variant, "--runs", 1,
             "--spp", spp, "--seed", seed, "--exr", out, "--json", "--sampler", sampler,
             *(["--threads", threads] if threads else [])])
    res = json.loads([l for l in p.stdout.splitlines() if l.startswith("{")][-1])
    return int(res["spp"])


def stats(images):
    """The K images' mean and sample variance (per pixel and channel) and
    the per-seed squared deviations (for the standard error)."""
    a = np.stack(images)
    mean = a.mean(axis=0)
    dev2 = (a - mean) ** 2
    k = len(images)
    return mean, dev2.sum(axis=0) / (k - 1), dev2 * (k / (k - 1)), a.reshape(k, -1).mean(axis=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="+", help="limn scene files (TOML)")
    ap.add_argument("--spp", type=int, nargs="+", default=[16, 64], help="sample counts (default 16 64)")
    ap.add_argument("--seeds", type=int, default=8, help="seeds K per row (default 8)")
    ap.add_argument("--seed-base", type=int, default=1, help="first seed (default 1)")
    ap.add_argument("--limn-samplers", nargs="+", default=["sobol", "independent"],
                    help="limn's samplers (default sobol independent)")
    ap.add_argument("--render", default=os.environ.get("LIMN_RENDER", ROOT / "target/release/render"),
                    help="limn's render binary")
    ap.add_argument("--label", default="limn", help="the name limn's rows get (default limn)")
    ap.add_argument("--mitsuba", action="store_true", help="also render with Mitsuba 3")
    ap.add_argument("--variant", default="llvm_ad_rgb", help="Mitsuba variant (default llvm_ad_rgb)")
    ap.add_argument("--mitsuba-samplers", nargs="+", default=MITSUBA_SAMPLERS,
                    help=f"Mitsuba's samplers (default {' '.join(MITSUBA_SAMPLERS)})")
    ap.add_argument("--eps", type=float, default=0.01, help="added to M² in the denominator (default 0.01)")
    ap.add_argument("--threads", type=int, default=None, help="render threads (default: all cores)")
    ap.add_argument("--out", type=Path, default=ROOT / "out/sampler-variance", help="output folder")
    ap.add_argument("--keep-images", action="store_true", help="keep the rendered EXRs in --out")
    ap.add_argument("--bias-against", type=Path, default=None,
                    help="another run's --out whose mean images to compare with")
    ap.add_argument("--denominator-from", type=Path, default=None,
                    help="another run's --out whose mean image M to divide by (so that rows of the "
                         "two runs compare as variances)")
    args = ap.parse_args()
    if args.seeds < 2:
        ap.error("--seeds must be >= 2")
    args.out.mkdir(parents=True, exist_ok=True)
    records = []
    for scene in args.scenes:
        scene = Path(scene).resolve()
        name = scene.stem
        with tempfile.TemporaryDirectory() as tmpdir:
            tmp = args.out / "images" if args.keep_images else Path(tmpdir)
            tmp.mkdir(parents=True, exist_ok=True)
            jobs = [(args.label, s, lambda out, spp, seed, s=s: render_limn(
                args.render, scene, out, spp, seed, s, args.threads)) for s in args.limn_samplers]
            if args.mitsuba:
                xml_dir = tmp / f"{name}-xml"
                run([args.render, "export-mitsuba", scene, "-o", xml_dir])
                jobs += [("mitsuba", s, lambda out, spp, seed, s=s: render_mitsuba(
                    xml_dir / "scene.xml", out, spp, seed, s, args.variant, args.threads))
                    for s in args.mitsuba_samplers]
            rows = []
            for renderer, sampler, render in jobs:
                for spp in args.spp:
                    images, done = [], spp
                    for i in range(args.seeds):
                        out = tmp / f"{name}-{renderer}-{sampler}-{spp}-s{i}.exr"
                        done = render(out, spp, args.seed_base + i)
                        images.append(read_exr(out))
                    mean, var, dev2, image_means = stats(images)
                    rows.append(dict(scene=name, renderer=renderer, sampler=sampler, spp=spp,
                                     actual_spp=done, mean=mean, var=var, dev2=dev2,
                                     image_means=image_means))
                    print(f"  {name} {renderer} {sampler} {spp} spp: done", file=sys.stderr, flush=True)
        limn_rows = [r for r in rows if r["renderer"] == args.label]
        m = np.mean([r["mean"] for r in limn_rows], axis=0)
        np.save(args.out / f"{name}-denominator-mean.npy", m.astype(np.float32))
        if args.denominator_from:
            m = np.load(args.denominator_from / f"{name}-denominator-mean.npy").astype(np.float64)
        denom = m * m + args.eps
        for r in rows:
            per_seed = (r["dev2"] / denom).reshape(args.seeds, -1).mean(axis=1)
            r["relvar_spp"] = float(per_seed.mean()) * r["actual_spp"]
            r["se"] = float(per_seed.std(ddof=1)) / math.sqrt(args.seeds) * r["actual_spp"]
        for r in rows:
            base = [q for q in rows if q["renderer"] == r["renderer"] and q["sampler"] == "independent"
                    and q["spp"] == r["spp"]]
            r["gain"] = base[0]["relvar_spp"] / r["relvar_spp"] if base and r["relvar_spp"] > 0 else None
        print(f"\n{name}  (K = {args.seeds} seeds, eps = {args.eps})")
        print(f"{'renderer':<10} {'sampler':<12} {'spp':>5} {'rendered':>8} {'relvar·spp':>12} {'±':>8} {'gain':>6}"
              + ("  bias: rel. diff (z)  mean z²" if args.bias_against else ""))
        for r in rows:
            stem = f"{name}-{r['renderer']}-{r['sampler']}-{r['spp']}"
            np.save(args.out / f"{stem}-mean.npy", r["mean"].astype(np.float32))
            np.save(args.out / f"{stem}-var.npy", r["var"].astype(np.float32))
            np.save(args.out / f"{stem}-image-means.npy", r["image_means"])
            gain = f"{r['gain']:.2f}" if r["gain"] is not None else "-"
            line = (f"{r['renderer']:<10} {r['sampler']:<12} {r['spp']:>5} {r['actual_spp']:>8} "
                    f"{r['relvar_spp']:>12.4g} {r['se']:>8.2g} {gain:>6}")
            rec = {k: v for k, v in r.items() if k not in ("mean", "var", "dev2", "image_means")}
            other = args.bias_against / f"{stem}-mean.npy" if args.bias_against else None
            if other is not None and other.exists():
                m2 = np.load(other).astype(np.float64)
                v2 = np.load(args.bias_against / f"{stem}-var.npy").astype(np.float64)
                a1 = r["image_means"]
                a2 = np.load(args.bias_against / f"{stem}-image-means.npy")
                diff = a1.mean() - a2.mean()
                z = diff / math.sqrt(a1.var(ddof=1) / len(a1) + a2.var(ddof=1) / len(a2) + 1e-300)
                # Over the pixels that vary (a pixel that sees only a
                # constant environment has the same value in every image).
                v = (r["var"] + v2) / args.seeds
                z2 = ((r["mean"] - m2)[v > 0] ** 2 / v[v > 0]).mean()
                rec.update(bias_rel=float(diff / a2.mean()), bias_z=float(z), bias_mean_z2=float(z2))
                line += f"  {diff / a2.mean():+.3%} ({z:+.1f})  {z2:.3f}"
            print(line)
            records.append(rec)
    (args.out / "results.json").write_text(json.dumps(records, indent=1))


if __name__ == "__main__":
    main()
