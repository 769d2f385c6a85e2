#!/usr/bin/env python3
"""Write tests/scenes/textures/quadrants.png: the asymmetric texture of the
image-texture convention scene (tests/scenes/image-texture.toml).

    python3 scripts/make_test_texture.py [OUT.png]

32 x 24 texels, 8-bit sRGB RGB, no alpha, deterministic (pure Python, zlib
only, so the bytes are the same on every machine). Quadrants as the image
is seen (row 0 at the top): top-left red, top-right green, bottom-left
blue, bottom-right light grey; a yellow 6 x 4 marker in the top-left corner
and a black 2-texel stripe along the right half of the bottom edge. No
flip, mirror, transpose or half-turn of it equals itself.
"""

import os
import struct
import sys
import zlib

W, H = 32, 24
RED, GREEN, BLUE, GREY = (200, 40, 30), (40, 170, 60), (40, 60, 200), (210, 210, 210)
YELLOW, BLACK = (250, 220, 30), (0, 0, 0)


def texel(x, y):
    if x < 6 and y < 4:
        return YELLOW
    if y >= H - 2 and x >= W // 2:
        return BLACK
    top, left = y < H // 2, x < W // 2
    if top:
        return RED if left else GREEN
    return BLUE if left else GREY


def png(width, height, pixel):
    raw = b"".join(
        b"\x00" + bytes(c for x in range(width) for c in pixel(x, y)) for y in range(height)
    )

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    # sRGB chunk (rendering intent 0): the samples are sRGB-encoded.
    return (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"sRGB", b"\x00")
            + chunk(b"IDAT", zlib.compress(raw, 9))
            + chunk(b"IEND", b""))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "tests", "scenes", "textures", "quadrants.png")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "wb") as f:
        f.write(png(W, H, texel))
    print(f"wrote {out} ({W}x{H})")


if __name__ == "__main__":
    main()
