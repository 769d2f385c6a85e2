#!/usr/bin/env python3
"""Write tests/data/mitsuba-bsdf-values.csv: what Mitsuba 3's plastic,
roughplastic and Beckmann roughconductor BSDFs evaluate to (f·cos and the
sampling density) on a fixed set of direction pairs, for tests/plastic.rs
to hold limn's models to. Run with the Mitsuba venv's python:

    eval "$(scripts/mitsuba_env.sh)"
    "$LIMN_MITSUBA_VENV/bin/python" scripts/mitsuba/bsdf_values.py

Each row: config name, wo (the view, Mitsuba's si.wi) xyz, wi (towards the
light, Mitsuba's wo) xyz, eval rgb, pdf. The configs are listed in CONFIGS
below and in the test, which must agree on them."""

import math
import os
import mitsuba as mi

RHO = [0.8, 0.3, 0.1]

CONFIGS = {
    "plastic-1.49": {"type": "plastic", "int_ior": 1.49},
    "plastic-1.9-nonlinear": {"type": "plastic", "int_ior": 1.9, "nonlinear": True},
    "roughplastic-beckmann-0.1": {"type": "roughplastic", "distribution": "beckmann", "alpha": 0.1, "int_ior": 1.49},
    "roughplastic-beckmann-0.5": {"type": "roughplastic", "distribution": "beckmann", "alpha": 0.5, "int_ior": 1.5},
    "roughplastic-ggx-0.3-nonlinear": {"type": "roughplastic", "distribution": "ggx", "alpha": 0.3, "int_ior": 1.7, "nonlinear": True},
    "roughconductor-beckmann-0.2": {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2,
                                    "eta": {"type": "rgb", "value": [0.2, 0.9, 1.1]},
                                    "k": {"type": "rgb", "value": [3.9, 2.4, 1.6]}},
}


def directions():
    """Pairs above the surface, from near-normal to grazing."""
    out = []
    for i, th_o in enumerate([0.05, 0.5, 1.0, 1.3, 1.52]):
        for j, th_i in enumerate([0.1, 0.45, 0.9, 1.2, 1.5]):
            for phi in [0.0, 2.0, 3.1]:
                wo = (math.sin(th_o), 0.0, math.cos(th_o))
                wi = (math.sin(th_i) * math.cos(phi + 0.3 * j), math.sin(th_i) * math.sin(phi + 0.3 * j), math.cos(th_i))
                out.append((wo, wi))
    return out


def main():
    mi.set_variant("scalar_rgb")
    mi.set_log_level(mi.LogLevel.Error)
    rows = []
    for name, cfg in CONFIGS.items():
        d = dict(cfg)
        if "plastic" in d["type"]:
            d["diffuse_reflectance"] = {"type": "rgb", "value": RHO}
        bsdf = mi.load_dict(d)
        ctx = mi.BSDFContext()
        for wo, wi in directions():
            si = mi.SurfaceInteraction3f()
            si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
            si.wi = mi.Vector3f(*wo)
            v = bsdf.eval(ctx, si, mi.Vector3f(*wi))
            p = bsdf.pdf(ctx, si, mi.Vector3f(*wi))
            rows.append([name, *wo, *wi, v[0], v[1], v[2], p])
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../tests/data/mitsuba-bsdf-values.csv")
    with open(out, "w", encoding="utf-8") as f:
        f.write(f"# Mitsuba {mi.__version__} scalar_rgb, written by scripts/mitsuba/bsdf_values.py; diffuse_reflectance {RHO}\n")
        f.write("config,wo_x,wo_y,wo_z,wi_x,wi_y,wi_z,eval_r,eval_g,eval_b,pdf\n")
        for r in rows:
            f.write(",".join([r[0]] + [f"{x:.9g}" for x in r[1:]]) + "\n")
    print(f"{len(rows)} rows to {out}")


if __name__ == "__main__":
    main()
