#!/usr/bin/env python3
"""Loop-subdivide a control mesh with libigl, for tests/subdivision.rs.

limn's subdivision is checked against a second implementation of the
refinement rules: libigl's `igl.loop` (Warren's weights, beta = 3/(8n) for
valence n > 3 and 3/16 for n = 3, and the boundary rules 1/8, 3/4, 1/8 at
every boundary vertex, corners included). It writes the refined positions
and triangles as an OBJ; the test matches them with limn's by position.

    scripts/independent_subdivision.py CONTROL.obj LEVELS OUT.obj
    scripts/independent_subdivision.py --bumpy-grid OUT.obj

The second form writes the open control mesh the test uses: a 6x6-quad
grid, two triangles a quad, with heights that make every vertex move.
Polygons are fan-triangulated from their first corner, as limn does; only
`v` and `f` lines are read. Needs the `libigl` and `numpy` of
scripts/requirements.txt: `scripts/limn-dev subdivision-reference ARGS`
runs it in the venv it sets up.
"""

import math
import sys

import numpy as np


def read_obj(path):
    positions, triangles = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                positions.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                corners = []
                for c in parts[1:]:
                    i = int(c.split("/")[0])
                    corners.append(i - 1 if i > 0 else len(positions) + i)
                for k in range(1, len(corners) - 1):
                    triangles.append([corners[0], corners[k], corners[k + 1]])
    return np.array(positions, dtype=np.float64), np.array(triangles, dtype=np.int64)


def write_obj(path, positions, triangles, comment):
    with open(path, "w") as f:
        f.write(f"# {comment}\n")
        for p in positions:
            f.write("v {!r} {!r} {!r}\n".format(*(float(x) for x in p)))
        for t in triangles:
            f.write("f {} {} {}\n".format(*(int(i) + 1 for i in t)))


def bumpy_grid(n=6):
    positions = []
    for j in range(n + 1):
        for i in range(n + 1):
            x, y = i / n, j / n
            z = 0.15 * math.sin(7.0 * x + 1.0) * math.cos(5.0 * y + 0.5) + 0.05 * x * y
            positions.append([x, y, z])
    triangles = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            b, c, d = a + 1, a + n + 1, a + n + 2
            triangles += [[a, b, d], [a, d, c]]
    return np.array(positions), np.array(triangles)


def main(argv):
    if len(argv) == 2 and argv[0] == "--bumpy-grid":
        v, f = bumpy_grid()
        write_obj(argv[1], v, f, "an open 6x6 grid of bumps, for scripts/independent_subdivision.py")
        return 0
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    import igl

    v, f = read_obj(argv[0])
    levels = int(argv[1])
    sv, sf = igl.loop(v, f, levels)[:2]
    write_obj(
        argv[2],
        sv,
        sf,
        f"{argv[0].split('/')[-1]} Loop-subdivided {levels} times by libigl's igl.loop",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
