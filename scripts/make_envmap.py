#!/usr/bin/env python3
"""Write tests/scenes/textures/sky.exr, the environment map of
tests/scenes/envmap.toml.

Plain Python 3, no third-party packages, the same bytes on every run (the
file is committed; this script is how it was made):

    python3 scripts/make_envmap.py

The map is 64 x 32 texels, latitude-longitude with +y up (Mitsuba 3's
envmap layout: column u is the azimuth, row 0 the zenith): a blue sky
brightening toward the horizon, a dim brown ground, and a small warm sun
(radiance 400, a few texels) 35 degrees above the horizon. Uncompressed
scanline OpenEXR, 32-bit float B, G, R channels.
"""

import math
import os
import struct

W, H = 64, 32
OUT = os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "..", "tests", "scenes", "textures", "sky.exr"
)


def radiance(x, y):
    """Linear RGB at texel (x, y): its centre's direction, Mitsuba's way."""
    u, v = (x + 0.5) / W, y / (H - 1)
    phi, theta = 2 * math.pi * u, math.pi * v
    d = (math.sin(phi) * math.sin(theta), math.cos(theta), -math.cos(phi) * math.sin(theta))
    if d[1] < 0:
        return (0.12, 0.09, 0.06)
    t = 1 - d[1]
    sky = (0.25 + 0.55 * t, 0.45 + 0.4 * t, 0.9 + 0.1 * t)
    sun_el, sun_az = math.radians(35), math.radians(60)
    s = (
        math.sin(sun_az) * math.cos(sun_el),
        math.sin(sun_el),
        -math.cos(sun_az) * math.cos(sun_el),
    )
    if sum(a * b for a, b in zip(d, s)) > math.cos(math.radians(7)):
        return (400.0, 330.0, 250.0)
    return sky


def attribute(name, kind, data):
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(data)) + data


def main():
    channels = b"".join(c.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for c in "BGR")
    header = b"".join(
        [
            struct.pack("<ii", 20000630, 2),
            attribute("channels", "chlist", channels + b"\0"),
            attribute("compression", "compression", b"\0"),
            attribute("dataWindow", "box2i", struct.pack("<iiii", 0, 0, W - 1, H - 1)),
            attribute("displayWindow", "box2i", struct.pack("<iiii", 0, 0, W - 1, H - 1)),
            attribute("lineOrder", "lineOrder", b"\0"),
            attribute("pixelAspectRatio", "float", struct.pack("<f", 1.0)),
            attribute("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0)),
            attribute("screenWindowWidth", "float", struct.pack("<f", 1.0)),
            b"\0",
        ]
    )
    line_bytes = 3 * 4 * W
    first = len(header) + 8 * H
    offsets = b"".join(struct.pack("<Q", first + y * (8 + line_bytes)) for y in range(H))
    lines = []
    for y in range(H):
        px = [radiance(x, y) for x in range(W)]
        data = b"".join(struct.pack(f"<{W}f", *[p[c] for p in px]) for c in (2, 1, 0))
        lines.append(struct.pack("<ii", y, len(data)) + data)
    with open(OUT, "wb") as f:
        f.write(header + offsets + b"".join(lines))


if __name__ == "__main__":
    main()
