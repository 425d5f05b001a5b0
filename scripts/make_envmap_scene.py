#!/usr/bin/env python3
"""Writes scenes/envmap-yard/yard.obj and yard.mtl: a ground of 16 × 16 m with three
blocks on it, lit only by an environment map (see
scenes/envmap-yard.toml). Run from the repository root:
    python3 scripts/make_envmap_scene.py
"""
import os

OUT = os.path.join("scenes", "envmap-yard")
verts, faces = [], []


def quad(a, b, c, d, mat):
    base = len(verts) + 1
    verts.extend([a, b, c, d])
    faces.append((mat, [base, base + 1, base + 2, base + 3]))


def box(x0, x1, y0, y1, z0, z1, mat):
    quad((x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0), mat)
    quad((x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1), mat)
    quad((x1, y0, z0), (x0, y0, z0), (x0, y1, z0), (x1, y1, z0), mat)
    quad((x1, y0, z1), (x1, y0, z0), (x1, y1, z0), (x1, y1, z1), mat)
    quad((x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0), mat)


quad((-8, 0, -8), (-8, 0, 8), (8, 0, 8), (8, 0, -8), "ground")
box(-2.5, -1.0, 0.0, 2.0, -1.5, 0.0, "stone")
box(0.2, 1.4, 0.0, 1.0, -0.5, 0.7, "clay")
box(-0.6, 0.4, 0.0, 3.0, -3.5, -2.5, "plaster")

os.makedirs(OUT, exist_ok=True)
with open(os.path.join(OUT, "yard.obj"), "w") as f:
    f.write("# Written by scripts/make_envmap_scene.py.\nmtllib yard.mtl\n")
    for v in verts:
        f.write("v %g %g %g\n" % v)
    current = None
    for mat, idx in faces:
        if mat != current:
            f.write(f"usemtl {mat}\n")
            current = mat
        f.write("f " + " ".join(map(str, idx)) + "\n")
with open(os.path.join(OUT, "yard.mtl"), "w") as f:
    f.write("# Written by scripts/make_envmap_scene.py. No emitter: the environment map lights it.\n")
    for name, kd, illum in [("ground", (0.35, 0.33, 0.3), 1), ("stone", (0.7, 0.68, 0.62), 1),
                            ("clay", (0.6, 0.3, 0.2), 1), ("plaster", (0.8, 0.8, 0.78), 1)]:
        f.write(f"newmtl {name}\nKd {kd[0]} {kd[1]} {kd[2]}\nillum {illum}\n\n")
