#!/usr/bin/env python3
"""Write src/scene/mitsuba/presets.rs: the RGB eta and k that Mitsuba 3
loads for each named conductor preset (`<string name="material"
value="Cu"/>`), so that the importer gives a preset the values Mitsuba
renders it with. Run with the Mitsuba venv's python:

    eval "$(scripts/mitsuba_env.sh)"
    "$LIMN_MITSUBA_VENV/bin/python" scripts/mitsuba/conductor_presets.py

The names are those of Mitsuba's conductor plugin documentation; the
values come from its RGB variant (the spectral data, from PBRT's tables of
Palik et al. and CXRO/LLNL, converted by Mitsuba itself)."""

import os
import mitsuba as mi

NAMES = """a-C Na_palik Ag Nb Nb_palik Al Ni_palik AlAs AlAs_palik Rh Rh_palik
AlSb AlSb_palik Se Se_palik Au SiC SiC_palik Be Be_palik SnTe SnTe_palik Cr
Ta Ta_palik CsI CsI_palik Te Te_palik Cu Cu_palik ThF4 ThF4_palik Cu2O
Cu2O_palik TiC TiC_palik CuO CuO_palik TiN TiN_palik d-C d-C_palik TiO2
TiO2_palik Hg Hg_palik VC VC_palik HgTe HgTe_palik V_palik Ir Ir_palik VN
VN_palik K K_palik W Li Li_palik MgO MgO_palik Mo Mo_palik""".split()


def main():
    mi.set_variant("scalar_rgb")
    mi.set_log_level(mi.LogLevel.Error)
    rows = []
    for n in sorted(NAMES, key=str.lower):
        p = mi.traverse(mi.load_dict({"type": "conductor", "material": n}))
        eta, k = p["eta.value"], p["k.value"]
        rows.append(f'    ("{n}", [{eta[0]:.7}, {eta[1]:.7}, {eta[2]:.7}], [{k[0]:.7}, {k[1]:.7}, {k[2]:.7}]),')
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../src/scene/mitsuba/presets.rs")
    with open(out, "w", encoding="utf-8") as f:
        f.write(f"""//! Mitsuba 3's named conductor presets as the RGB (eta, k) its RGB
//! variants load for them (Mitsuba {mi.__version__}). Written by
//! scripts/mitsuba/conductor_presets.py; do not edit by hand.

/// (name, eta, k), sorted by name without regard to case.
#[rustfmt::skip]
pub const CONDUCTOR_PRESETS: &[(&str, [f64; 3], [f64; 3])] = &[
""")
        f.write("\n".join(rows) + "\n];\n")
    print(f"wrote {out}: {len(rows)} presets")


if __name__ == "__main__":
    main()
