#!/usr/bin/env python3
"""Writes models/cornell/*.obj: specula's own Cornell-box-like room (no dependencies).

The room is a 5.5-unit cube, x in [-2.75, 2.75] (red wall at -x, green at +x), y in [0, 5.5]
(floor at 0), z in [-2.75, 2.75] (back wall at -z, the front at +z left open for the camera).
Inside stand a short cube (side 1.65) at the front right and a tall box (1.65 x 3.3 x 1.65) at
the back left, each turned about +Y, and a 1.3 x 1.05 light quad hangs 0.01 below the ceiling.

Every face is a quad `f 1 2 3 4` whose winding gives the normal (v1 - v0) x (v2 - v0): the
walls' point into the room, the boxes' out of the box, the light's down. Each face has its own
four vertices, so a renderer that computes smooth vertex normals still shades the boxes flat.
The script checks every normal against the direction it should have.

Usage: scripts/make-cornell.py [OUT_DIR]   (default models/cornell next to this script)
"""

import math
import os
import sys

HALF = 2.75          # half the room's side
HEIGHT = 2 * HALF    # floor to ceiling
LIGHT_GAP = 0.01     # how far the light hangs below the ceiling
LIGHT_SIZE = (1.3, 1.05)  # along x, along z


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def face(p0, e1, e2, want):
    """The quad p0, p0 + e1, p0 + e1 + e2, p0 + e2 (normal e1 x e2), checked to face `want`."""
    n = cross(e1, e2)
    if dot(n, want) <= 0.999 * math.sqrt(dot(n, n) * dot(want, want)):
        raise AssertionError(f"face at {p0}: normal {n} does not point along {want}")
    return [p0, add(p0, e1), add(add(p0, e1), e2), add(p0, e2)]


def turn_y(p, deg):
    """Right-handed rotation about +Y: x' = c x + s z, z' = -s x + c z."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return (c * p[0] + s * p[2], p[1], -s * p[0] + c * p[2])


def box(center_x, center_z, size, height, turn_deg):
    """The six faces of a box standing on the floor, normals outwards, turned about its
    vertical axis by `turn_deg`."""
    hx, hz = size[0] / 2, size[1] / 2
    # Axis-aligned at the origin: (corner, edge1, edge2, outward direction).
    faces = [
        ((-hx, height, -hz), (0, 0, 2 * hz), (2 * hx, 0, 0), (0, 1, 0)),    # top
        ((-hx, 0, -hz), (2 * hx, 0, 0), (0, 0, 2 * hz), (0, -1, 0)),        # bottom
        ((-hx, 0, hz), (2 * hx, 0, 0), (0, height, 0), (0, 0, 1)),          # front (+z)
        ((hx, 0, -hz), (-2 * hx, 0, 0), (0, height, 0), (0, 0, -1)),        # back (-z)
        ((hx, 0, hz), (0, 0, -2 * hz), (0, height, 0), (1, 0, 0)),          # right (+x)
        ((-hx, 0, -hz), (0, 0, 2 * hz), (0, height, 0), (-1, 0, 0)),        # left (-x)
    ]
    out = []
    for p0, e1, e2, want in faces:
        q = face(p0, e1, e2, want)
        out.append([add(turn_y(p, turn_deg), (center_x, 0.0, center_z)) for p in q])
        # The turn keeps the winding; check the turned normal too.
        face(out[-1][0], sub(out[-1][1], out[-1][0]), sub(out[-1][3], out[-1][0]), turn_y(want, turn_deg))
    return out


def room():
    h = HALF
    parts = {
        "floor": [face((-h, 0, h), (2 * h, 0, 0), (0, 0, -2 * h), (0, 1, 0))],
        "ceiling": [face((-h, HEIGHT, -h), (2 * h, 0, 0), (0, 0, 2 * h), (0, -1, 0))],
        "back": [face((-h, 0, -h), (2 * h, 0, 0), (0, HEIGHT, 0), (0, 0, 1))],
        "left": [face((-h, 0, h), (0, 0, -2 * h), (0, HEIGHT, 0), (1, 0, 0))],
        "right": [face((h, 0, -h), (0, 0, 2 * h), (0, HEIGHT, 0), (-1, 0, 0))],
        "short-box": box(0.95, 0.75, (1.65, 1.65), 1.65, -17.0),
        "tall-box": box(-0.9, -0.75, (1.65, 1.65), 3.3, 18.0),
    }
    lx, lz = LIGHT_SIZE
    y = HEIGHT - LIGHT_GAP
    parts["light"] = [face((-lx / 2, y, -lz / 2), (lx, 0, 0), (0, 0, lz), (0, -1, 0))]
    return parts


WHAT = {
    "floor": "the floor (y = 0), normal +Y",
    "ceiling": "the ceiling (y = 5.5), normal -Y",
    "back": "the back wall (z = -2.75), normal +Z",
    "left": "the left wall (x = -2.75, red in the scene), normal +X",
    "right": "the right wall (x = +2.75, green in the scene), normal -X",
    "short-box": "the short box: a cube of side 1.65 at (0.95, 0.75) turned -17 degrees about +Y, normals outwards",
    "tall-box": "the tall box: 1.65 x 3.3 x 1.65 at (-0.9, -0.75) turned 18 degrees about +Y, normals outwards",
    "light": "the ceiling light: 1.3 x 1.05 at y = 5.49, normal -Y (facing down)",
}


def num(c):
    """A coordinate with at most six decimals and no trailing zeros (never "-0")."""
    t = f"{c:.6f}".rstrip("0").rstrip(".")
    return "0" if t in ("", "-0") else t


def write(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    for name, faces in room().items():
        lines = [f"# specula's Cornell-box-like room: {WHAT[name]}.",
                 "# Written by scripts/make-cornell.py; each face has its own vertices.",
                 f"o {name}"]
        for q in faces:
            for p in q:
                lines.append("v " + " ".join(num(c) for c in p))
        for i in range(len(faces)):
            b = 4 * i + 1
            lines.append(f"f {b} {b + 1} {b + 2} {b + 3}")
        path = os.path.join(out_dir, f"{name}.obj")
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
        print(path)


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    write(sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "models", "cornell"))
