#!/usr/bin/env python3
"""Writes scenes/daylight-room/room.obj and room.mtl: a room 6 × 3 × 4 m (x, y up, z)
with one window 1.5 × 1.2 m in the wall z = 4 (sill at 0.9 m) and a block (a low
cabinet) against the wall x = 0. Every face is a quad wound counter-clockwise seen
from inside the room; the window is a hole. Run from the repository root:
    python3 scripts/make_daylight_room.py
"""
import os

OUT = os.path.join("scenes", "daylight-room")
W, H, D = 6.0, 3.0, 4.0
WIN_X, WIN_Y = (2.25, 3.75), (0.9, 2.1)

verts, faces = [], []


def quad(a, b, c, d, mat):
    """A quad a b c d (counter-clockwise seen from the side its normal faces)."""
    base = len(verts) + 1
    verts.extend([a, b, c, d])
    faces.append((mat, [base, base + 1, base + 2, base + 3]))


def box(x0, x1, y0, y1, z0, z1, mat):
    """A closed box, faces outward."""
    quad((x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0), mat)  # top
    quad((x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1), mat)  # +z
    quad((x1, y0, z0), (x0, y0, z0), (x0, y1, z0), (x1, y1, z0), mat)  # -z
    quad((x1, y0, z1), (x1, y0, z0), (x1, y1, z0), (x1, y1, z1), mat)  # +x
    quad((x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0), mat)  # -x


# Floor (normal +y), ceiling (normal -y).
quad((0, 0, 0), (0, 0, D), (W, 0, D), (W, 0, 0), "floor")
quad((0, H, 0), (W, H, 0), (W, H, D), (0, H, D), "ceiling")
# Walls facing inward: x = 0 (+x), x = W (-x), z = 0 (+z).
quad((0, 0, 0), (0, H, 0), (0, H, D), (0, 0, D), "wall")
quad((W, 0, 0), (W, 0, D), (W, H, D), (W, H, 0), "wall")
quad((0, 0, 0), (W, 0, 0), (W, H, 0), (0, H, 0), "wall")
# The window wall z = D (normal -z), in four pieces around the hole.
(x0, x1), (y0, y1) = WIN_X, WIN_Y


def wall_z(xa, xb, ya, yb):
    quad((xa, ya, D), (xa, yb, D), (xb, yb, D), (xb, ya, D), "wall")


wall_z(0, x0, 0, H)
wall_z(x1, W, 0, H)
wall_z(x0, x1, 0, y0)
wall_z(x0, x1, y1, H)
# A cabinet against the wall x = 0.
box(0.0, 0.6, 0.0, 0.9, 1.0, 2.6, "cabinet")

os.makedirs(OUT, exist_ok=True)
with open(os.path.join(OUT, "room.obj"), "w") as f:
    f.write("# Written by scripts/make_daylight_room.py: a 6 x 3 x 4 m room, one window.\n")
    f.write("mtllib room.mtl\n")
    for v in verts:
        f.write("v %g %g %g\n" % v)
    current = None
    for mat, idx in faces:
        if mat != current:
            f.write(f"usemtl {mat}\n")
            current = mat
        f.write("f " + " ".join(map(str, idx)) + "\n")
with open(os.path.join(OUT, "room.mtl"), "w") as f:
    f.write("# Written by scripts/make_daylight_room.py. No emitter: the room is lit through its window.\n")
    for name, kd in [("floor", (0.45, 0.34, 0.24)), ("ceiling", (0.8, 0.8, 0.8)),
                     ("wall", (0.72, 0.72, 0.7)), ("cabinet", (0.3, 0.4, 0.55))]:
        f.write(f"newmtl {name}\nKd {kd[0]} {kd[1]} {kd[2]}\nillum 1\n\n")
