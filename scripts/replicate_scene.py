"""Writes a big test scene: Šibenik (scenes/sibenik) replicated on an n × n grid in
the x–z plane, as one OBJ beside a copy of its MTL and a scene TOML with the
original camera, for the big-scene load bench (docs/results/big-scenes.md).

Usage: python3 scripts/replicate_scene.py N OUT_DIR

N × N copies: 4 gives 1.18 M triangles, 8 gives 4.71 M, 17 gives 20.0 M. Nothing
large is committed: the scenes are made here, on demand. Each copy keeps its
materials (its area light too), offset by 1.25 × the cathedral's extent so the
copies do not touch.
"""

import os
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.join(HERE, "..", "scenes", "sibenik")


def read_obj(path):
    """The OBJ's vertices and the lines that follow them (faces, usemtl), each
    face's indices made absolute (1-based: a negative index counts back from the
    vertices read so far)."""
    vertices, body, header = [], [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                vertices.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(tok.split("/")[0]) for tok in line.split()[1:]]
                idx = [i if i > 0 else len(vertices) + 1 + i for i in idx]
                body.append("f " + " ".join(map(str, idx)) + "\n")
            elif line.startswith("usemtl"):
                body.append(line)
            elif line.startswith("mtllib"):
                header.append(line)
    return vertices, body, header


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    n, out = int(sys.argv[1]), sys.argv[2]
    if n < 1:
        sys.exit("N must be at least 1")
    vertices, body, header = read_obj(os.path.join(SOURCE, "sibenik.obj"))
    lo = [min(v[a] for v in vertices) for a in range(3)]
    hi = [max(v[a] for v in vertices) for a in range(3)]
    step_x, step_z = 1.25 * (hi[0] - lo[0]), 1.25 * (hi[2] - lo[2])
    faces = [line for line in body if line.startswith("f ")]
    os.makedirs(out, exist_ok=True)
    shutil.copy(os.path.join(SOURCE, "sibenik.mtl"), os.path.join(out, "sibenik.mtl"))
    tmp = os.path.join(out, "scene.obj.tmp")
    with open(tmp, "w") as f:
        f.write(f"# Šibenik (scenes/sibenik) replicated {n} x {n}: scripts/replicate_scene.py\n")
        f.writelines(header)
        for i in range(n):
            for k in range(n):
                dx, dz = i * step_x, k * step_z
                f.write(f"o copy_{i}_{k}\n")
                f.writelines(f"v {v[0] + dx:.6g} {v[1]:.6g} {v[2] + dz:.6g}\n" for v in vertices)
                base = (i * n + k) * len(vertices)
                for line in body:
                    if line.startswith("f "):
                        idx = [str(int(tok) + base) for tok in line.split()[1:]]
                        f.write("f " + " ".join(idx) + "\n")
                    elif line.startswith("usemtl"):
                        f.write(line)
    os.replace(tmp, os.path.join(out, "scene.obj"))
    with open(os.path.join(out, "scene.toml"), "w") as f:
        f.write(
            f"# Šibenik replicated {n} x {n} ({n * n * len(faces)} faces): scripts/replicate_scene.py\n"
            'obj = "scene.obj"\n\n[camera]\neye = [-17.0, -11.0, 0.0]\ntarget = [5.0, -9.0, 0.0]\n'
            "up = [0.0, 1.0, 0.0]\nvfov_deg = 60.0\nwidth = 200\nheight = 150\n"
        )
    print(f"{out}/scene.toml: {n * n} copies, {n * n * len(faces)} faces")


if __name__ == "__main__":
    main()
