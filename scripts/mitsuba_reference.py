#!/usr/bin/env python3
"""Render a Mitsuba 3 reference image of a scene, for limn to be compared to.

    eval "$(scripts/mitsuba_env.sh)"
    "$LIMN_MITSUBA_VENV/bin/python" scripts/mitsuba_reference.py \
        scripts/mitsuba/cornell-box.xml --name cornell-box --scene scenes/cornell-box.toml \
        --spp 16384 --exr reference_images/cornell-box.exr \
        --png docs/images/cornell-box-mitsuba.png --manifest reference_images/manifest.toml

The image is rendered in passes of --pass-spp samples per pixel (so that the
llvm_* variants' wavefront fits in memory), pass i with sampler seed
--seed + i, and the passes are averaged. With the box filter every sample
counts for its own pixel with weight 1 and every pixel gets --pass-spp
samples a pass, so the average is the same estimator as one render with
--spp samples per pixel.

The EXR is linear RGB (float32). The PNG is a preview: clamped to [0, 1] and
sRGB-encoded, nothing else. The manifest entry [NAME] is replaced (or added)
with the scene, Mitsuba version, variant, spp and seconds of rendering.
"""

import argparse
import datetime
import os
import sys
import time


def write_manifest(path, name, entry):
    lines = []
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    # drop an existing [name] section (up to the next section header)
    out, skip = [], False
    for line in lines:
        stripped = line.strip()
        if stripped.startswith("[") and stripped.endswith("]"):
            skip = stripped == f'["{name}"]' or stripped == f"[{name}]"
        if not skip:
            out.append(line)
    while out and not out[-1].strip():
        out.pop()
    if not out:
        out = ["# Mitsuba 3 reference images: one table per image, named after its scene.",
               "# Written by scripts/mitsuba_reference.py."]
    out.append("")
    out.append(f'["{name}"]')
    for key, value in entry.items():
        if isinstance(value, str):
            out.append(f'{key} = "{value}"')
        elif isinstance(value, float):
            out.append(f"{key} = {value:.1f}")
        else:
            out.append(f"{key} = {value}")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")


def stage_missing_paths(xml):
    """The XML, byte for byte, in a temporary folder as deep as its folder
    is below the deepest `..` its <path> elements climb, with its folder's
    files linked beside it and each <path> folder present."""
    import re
    import tempfile
    with open(xml, encoding="utf-8") as f:
        text = f.read()
    values = re.findall(r'<path\s+value="([^"]*)"', text)
    depth = max([v.replace("\\", "/").split("/").count("..") for v in values] + [0])
    root = tempfile.mkdtemp(prefix="limn-mitsuba-")
    here = os.path.join(root, *[f"d{i}" for i in range(depth)])
    os.makedirs(here)
    src = os.path.dirname(os.path.abspath(xml))
    for name in os.listdir(src):
        os.symlink(os.path.join(src, name), os.path.join(here, name))
    for v in values:
        if not os.path.isabs(v):
            os.makedirs(os.path.join(here, v), exist_ok=True)
    out = os.path.join(here, "scene-" + os.path.basename(xml))
    with open(out, "w", encoding="utf-8") as f:
        f.write(text)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("xml", help="Mitsuba 3 XML scene")
    ap.add_argument("--name", required=True, help="name of the manifest entry, e.g. cornell-box")
    ap.add_argument("--scene", required=True, help="the limn scene the XML stands for (recorded in the manifest)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--spp", type=int, required=True, help="total samples per pixel")
    ap.add_argument("--pass-spp", type=int, default=256,
                    help="samples per pixel of one pass (default 256); 0: the largest power of two "
                         "dividing --spp with at most 2^24 samples a pass")
    ap.add_argument("--mitsuba-scene", default=None,
                    help="what the manifest records as the Mitsuba scene (default: the XML's path)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the first pass (default 0)")
    ap.add_argument("--exr", required=True)
    ap.add_argument("--variance", default=None,
                    help="also write each pixel's variance as an estimate of the mean (from the spread "
                         "of the passes; needs 2 or more) to this EXR, and name it in the manifest")
    ap.add_argument("--png", default=None)
    ap.add_argument("--manifest", default=None)
    ap.add_argument("--note", default=None, help="free text recorded in the manifest entry")
    ap.add_argument("--film", default=None, metavar="WxH",
                    help="render at this film size instead of the scene's (its hdrfilm's size set after "
                         "loading, the camera updated with it); recorded in the manifest")
    ap.add_argument("--missing-paths-ok", action="store_true",
                    help="Mitsuba refuses a <path> folder that does not exist (limn skips it): load an "
                         "unchanged copy of the XML from a temporary folder where those folders exist, "
                         "empty, and the XML's folder's files are linked in")
    ap.add_argument("--define", action="append", default=[], metavar="NAME=VALUE",
                    help="a scene parameter ($NAME in the XML), as Mitsuba's -D and limn's --define; "
                         "recorded in the manifest")
    args = ap.parse_args()
    if args.spp < 1 or args.pass_spp < 0:
        ap.error("--spp must be >= 1 and --pass-spp >= 0")

    import numpy as np
    import mitsuba as mi

    mi.set_variant(args.variant)
    defines = {}
    for d in args.define:
        if "=" not in d:
            ap.error(f"--define {d}: expected NAME=VALUE")
        k, v = d.split("=", 1)
        defines[k] = v
    xml = stage_missing_paths(args.xml) if args.missing_paths_ok else args.xml
    scene = mi.load_file(xml, **defines)
    sensor = scene.sensors()[0]
    if args.film:
        try:
            fw, fh = (int(v) for v in args.film.lower().split("x"))
        except ValueError:
            ap.error(f"--film {args.film}: expected WIDTHxHEIGHT")
        params = mi.traverse(scene)
        keys = [k for k in params.keys() if k.endswith("film.size")]
        if len(keys) != 1:
            ap.error(f"--film: the scene has {len(keys)} film sizes ({keys})")
        params[keys[0]] = mi.ScalarVector2u(fw, fh)
        params.update()
        if tuple(int(v) for v in sensor.film().crop_size()) != (fw, fh):
            sys.exit(f"--film: the film is {sensor.film().crop_size()} after the change, not {fw}x{fh}")
    width, height = (int(v) for v in sensor.film().crop_size())
    if args.pass_spp == 0:
        # The largest power of two that divides spp and keeps a pass's
        # samples under 2^24, leaving at least two passes for --variance.
        min_passes = 2 if args.variance else 1
        args.pass_spp = 1
        while (args.spp % (2 * args.pass_spp) == 0
               and args.spp // (2 * args.pass_spp) >= min_passes
               and width * height * 2 * args.pass_spp <= 1 << 24):
            args.pass_spp *= 2
    if args.spp % args.pass_spp != 0:
        ap.error("--spp must be a multiple of --pass-spp")
    passes = args.spp // args.pass_spp

    if args.variance and passes < 2:
        ap.error("--variance needs 2 or more passes (a smaller --pass-spp)")
    acc = np.zeros((height, width, 3), dtype=np.float64)
    acc2 = np.zeros((height, width, 3), dtype=np.float64)
    t0 = time.perf_counter()
    for i in range(passes):
        img = mi.render(scene, spp=args.pass_spp, seed=args.seed + i)
        a = np.array(img, dtype=np.float64)[..., :3]
        acc += a
        acc2 += a * a
        done = time.perf_counter() - t0
        print(f"pass {i + 1}/{passes}  {done:.1f} s", file=sys.stderr, flush=True)
    seconds = time.perf_counter() - t0
    acc /= passes
    img = acc.astype(np.float32)
    # The passes are independent estimates of the pixel: the variance of
    # their mean is their sample variance over the number of passes.
    var = np.maximum(acc2 / passes - acc * acc, 0.0) / (passes - 1) if passes > 1 else None

    for path in (args.exr, args.png, args.manifest):
        if path and os.path.dirname(path):
            os.makedirs(os.path.dirname(path), exist_ok=True)
    mi.Bitmap(img, pixel_format=mi.Bitmap.PixelFormat.RGB).write(args.exr)
    if args.variance:
        mi.Bitmap(var.astype(np.float32), pixel_format=mi.Bitmap.PixelFormat.RGB).write(args.variance)
    if args.png:
        mi.util.write_bitmap(args.png, img)
    print(f"{args.name}: {width}x{height} spp {args.spp} ({passes} passes of {args.pass_spp}) "
          f"{args.variant} mitsuba {mi.__version__}: {seconds:.1f} s; mean {img.mean():.5f}")

    if args.manifest:
        entry = {
            "scene": args.scene,
            "mitsuba_scene": args.mitsuba_scene or args.xml,
            "image": os.path.relpath(args.exr, os.path.dirname(os.path.abspath(args.manifest))),
            "mitsuba_version": mi.__version__,
            "variant": args.variant,
            "width": width,
            "height": height,
            "spp": args.spp,
            "passes": passes,
            "first_seed": args.seed,
            "seconds": seconds,
            "date": datetime.date.today().isoformat(),
        }
        if defines:
            entry["defines"] = " ".join(f"{k}={v}" for k, v in defines.items())
        if args.film:
            entry["film"] = f"{width}x{height}"
        if args.variance:
            entry["variance"] = os.path.relpath(args.variance, os.path.dirname(os.path.abspath(args.manifest)))
        if args.note:
            entry["note"] = args.note.replace("\\", "\\\\").replace('"', '\\"')
        write_manifest(args.manifest, args.name, entry)
        print(f"updated {args.manifest} [{args.name}]")


if __name__ == "__main__":
    main()
