#!/usr/bin/env python3
"""Write tests/scenes/textures/quadrants.png: the asymmetric texture of the
image-texture convention scene (tests/scenes/image-texture.toml); with
--noise, tests/scenes/textures/noise.png: the photo-like texture of the
grazing-texture convention scene.

    python3 scripts/make_test_texture.py [OUT.png]
    python3 scripts/make_test_texture.py --noise [OUT.png]

noise.png: 256 x 256 texels, 8-bit sRGB RGB, periodic (it tiles without a
seam), detail at every scale down to the texel, each octave 0.7 of the
one below (a photograph's falling spectrum, a little flatter, so that
detail near the texel counts): value noise on lattices of 4 to 256 cells,
smoothstep-interpolated, summed in octaves; its colour channels share the
coarse octaves and differ in the fine ones.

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


NOISE = 256


def lattice(seed, n):
    """n x n values in [0, 1) from an LCG: the same bytes everywhere."""
    state, out = seed, []
    for _ in range(n * n):
        state = (state * 6364136223846793005 + 1442695040888963407) % (1 << 64)
        out.append((state >> 11) / float(1 << 53))
    return out


def noise_texels():
    octaves = []
    for k in range(7):
        cells = 4 << k
        amplitude = 0.7**k
        # Coarse octaves shared by the channels, fine ones per channel.
        seeds = [1000 + k] * 3 if k < 3 else [1000 + 10 * k + c for c in range(3)]
        octaves.append((cells, amplitude, [lattice(s, cells) for s in seeds]))
    total = sum(a for _, a, _ in octaves)
    smooth = lambda t: t * t * (3.0 - 2.0 * t)
    rows = []
    for y in range(NOISE):
        row = []
        for x in range(NOISE):
            rgb = [0.0, 0.0, 0.0]
            for cells, amplitude, grids in octaves:
                fx, fy = (x + 0.5) * cells / NOISE, (y + 0.5) * cells / NOISE
                ix, iy = int(fx), int(fy)
                tx, ty = smooth(fx - ix), smooth(fy - iy)
                x0, x1, y0, y1 = ix % cells, (ix + 1) % cells, iy % cells, (iy + 1) % cells
                for c in range(3):
                    g = grids[c]
                    top = g[y0 * cells + x0] * (1 - tx) + g[y0 * cells + x1] * tx
                    bottom = g[y1 * cells + x0] * (1 - tx) + g[y1 * cells + x1] * tx
                    rgb[c] += amplitude * (top * (1 - ty) + bottom * ty)
            # Stretch the sum (which clusters about 0.5) over most of the range.
            row.append(tuple(max(0, min(255, int(256 * (0.5 + 2.2 * (v / total - 0.5))))) for v in rgb))
        rows.append(row)
    return rows


def main():
    args = sys.argv[1:]
    noise = "--noise" in args
    args = [a for a in args if a != "--noise"]
    name = "noise.png" if noise else "quadrants.png"
    out = args[0] if args else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "tests", "scenes", "textures", name)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    if noise:
        rows = noise_texels()
        data = png(NOISE, NOISE, lambda x, y: rows[y][x])
        size = (NOISE, NOISE)
    else:
        data = png(W, H, texel)
        size = (W, H)
    with open(out, "wb") as f:
        f.write(data)
    print(f"wrote {out} ({size[0]}x{size[1]})")


if __name__ == "__main__":
    main()
