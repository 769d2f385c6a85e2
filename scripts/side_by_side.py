#!/usr/bin/env python3
"""Put PNG images side by side (each padded to the tallest, 4 px grey gaps)
into one PNG, with Mitsuba's Bitmap for reading and writing:

    "$LIMN_MITSUBA_VENV/bin/python" scripts/side_by_side.py OUT.png A.png B.png ...

Used for the pictures in docs/mitsuba.md (ours | Mitsuba | heatmap).
"""

import sys

import numpy as np


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    imgs = []
    for path in sys.argv[2:]:
        b = mi.Bitmap(path).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True)
        imgs.append(np.array(b))
    h = max(i.shape[0] for i in imgs)
    gap = np.full((h, 4, 3), 128, dtype=np.uint8)
    row = []
    for i, img in enumerate(imgs):
        pad = np.full((h, img.shape[1], 3), 128, dtype=np.uint8)
        pad[: img.shape[0]] = img
        if i:
            row.append(gap)
        row.append(pad)
    out = np.concatenate(row, axis=1)
    mi.Bitmap(out, pixel_format=mi.Bitmap.PixelFormat.RGB).write(sys.argv[1])


if __name__ == "__main__":
    main()
