#!/usr/bin/env python3
"""Prints what a glTF 2.0 file (.glb, or .gltf with its buffers) holds, in world space:
nodes with their world transforms, meshes (triangles, world bounds), materials
(base colour factor and texture, emissive factor x KHR_materials_emissive_strength),
textures (PNG size and mean linear colour), cameras (yfov, aspect, eye and view
direction) and KHR_lights_punctual lights (type, colour, intensity, world position and
the direction each points along: the node's local -Z), with the intensities as the
renderer reads them (point / spot: cd / 683 W/sr; directional: lux / 683 W/m^2).

Plain Python 3, no dependencies. Usage (from the repository root):

    python3 scripts/gltf_inspect.py scenes/gltf/cornell-box.glb \\
        --obj scenes/cornell-box/cornell-box.obj
    python3 scripts/gltf_inspect.py scenes/gltf/sponza.glb \\
        --obj scenes/sponza/sponza.obj --exclude-material light

With --obj it also compares the glTF's world-space geometry with the OBJ's (bounds,
vertex positions, triangle count, surface area per material) and exits 1 on a mismatch.
"""

import argparse
import base64
import json
import math
import os
import struct
import sys
import zlib

WATTS_TO_LUMENS = 683.0

COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
COMPONENT_FORMATS = {5120: "b", 5121: "B", 5122: "h", 5123: "H", 5125: "I", 5126: "f"}


# ---------------------------------------------------------------------------- reading


def load(path):
    """(gltf JSON, [buffer bytes])."""
    with open(path, "rb") as f:
        data = f.read()
    glb_bin = None
    if data[:4] == b"glTF":
        _, version, length = struct.unpack_from("<III", data, 0)
        if version != 2:
            raise ValueError("GLB version %d" % version)
        off, gltf = 12, None
        while off < length:
            clen, ctype = struct.unpack_from("<II", data, off)
            chunk = data[off + 8: off + 8 + clen]
            if ctype == 0x4E4F534A:
                gltf = json.loads(chunk.decode("utf-8"))
            elif ctype == 0x004E4942 and glb_bin is None:
                glb_bin = chunk
            off += 8 + clen
    else:
        gltf = json.loads(data.decode("utf-8"))
    buffers = []
    for i, buf in enumerate(gltf.get("buffers", [])):
        uri = buf.get("uri")
        if uri is None:
            buffers.append(glb_bin)
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            with open(os.path.join(os.path.dirname(path), uri), "rb") as f:
                buffers.append(f.read())
    return gltf, buffers


def buffer_view_bytes(gltf, buffers, index):
    view = gltf["bufferViews"][index]
    start = view.get("byteOffset", 0)
    return buffers[view["buffer"]][start: start + view["byteLength"]], view.get("byteStride")


def read_accessor(gltf, buffers, index):
    """The accessor's elements as a list of tuples (not normalised)."""
    acc = gltf["accessors"][index]
    if "sparse" in acc:
        raise NotImplementedError("sparse accessors")
    n = COMPONENTS[acc["type"]]
    fmt = COMPONENT_FORMATS[acc["componentType"]]
    size = struct.calcsize("<" + fmt)
    count = acc["count"]
    if "bufferView" not in acc:
        return [(0,) * n] * count
    data, stride = buffer_view_bytes(gltf, buffers, acc["bufferView"])
    off = acc.get("byteOffset", 0)
    elem = n * size
    stride = stride or elem
    if stride == elem:
        flat = struct.unpack_from("<%d%s" % (count * n, fmt), data, off)
        return [flat[i * n:(i + 1) * n] for i in range(count)]
    return [struct.unpack_from("<%d%s" % (n, fmt), data, off + i * stride) for i in range(count)]


# ------------------------------------------------------------------------ 4x4 algebra
# Matrices are row-major lists of 4 rows; glTF stores column-major.


def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def identity():
    return [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]


def node_matrix(node):
    if "matrix" in node:
        m = node["matrix"]
        return [[m[c * 4 + r] for c in range(4)] for r in range(4)]
    tx, ty, tz = node.get("translation", (0.0, 0.0, 0.0))
    x, y, z, w = node.get("rotation", (0.0, 0.0, 0.0, 1.0))
    sx, sy, sz = node.get("scale", (1.0, 1.0, 1.0))
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    s = (sx, sy, sz)
    t = (tx, ty, tz)
    return [[r[i][0] * s[0], r[i][1] * s[1], r[i][2] * s[2], t[i]] for i in range(3)] + [[0.0, 0.0, 0.0, 1.0]]


def transform_point(m, p):
    return tuple(m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3] for i in range(3))


def transform_dir(m, d):
    return tuple(m[i][0] * d[0] + m[i][1] * d[1] + m[i][2] * d[2] for i in range(3))


def normalize(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v) if n > 0 else v


def fmt_vec(v, digits=6):
    return "(" + ", ".join("%.*g" % (digits, c) for c in v) + ")"


def world_matrices(gltf):
    """{node index: (world matrix, [scene indices it is in])} over every scene, and the
    nodes no scene reaches (their world matrix is their local one)."""
    nodes = gltf.get("nodes", [])
    world, where = {}, {}

    def visit(i, parent, scene):
        m = mat_mul(parent, node_matrix(nodes[i]))
        world[i] = m
        where.setdefault(i, []).append(scene)
        for c in nodes[i].get("children", []):
            visit(c, m, scene)

    for si, scene in enumerate(gltf.get("scenes", [])):
        for i in scene.get("nodes", []):
            visit(i, identity(), si)
    for i in range(len(nodes)):
        if i not in world:  # not in any scene: orphan (or child of an orphan)
            world[i] = node_matrix(nodes[i])
            where[i] = []
    return world, where


# ------------------------------------------------------------------------------- PNG


def srgb_to_linear(c):
    c /= 255.0
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def png_info(data):
    """(width, height, bit depth, colour type, mean linear RGB or None)."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    off, idat, ihdr = 8, b"", None
    while off < len(data):
        length, tag = struct.unpack_from(">I4s", data, off)
        body = data[off + 8: off + 8 + length]
        if tag == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif tag == b"IDAT":
            idat += body
        off += 12 + length
    w, h, depth, ctype, _, _, interlace = ihdr
    channels = {2: 3, 6: 4}.get(ctype)
    if depth != 8 or channels is None or interlace:
        return w, h, depth, ctype, None
    raw = zlib.decompress(idat)
    stride = w * channels
    prev = bytearray(stride)
    lut = [srgb_to_linear(float(i)) for i in range(256)]
    sums = [0.0, 0.0, 0.0]
    pos = 0
    for _ in range(h):
        ftype = raw[pos]
        line = bytearray(raw[pos + 1: pos + 1 + stride])
        pos += 1 + stride
        if ftype == 1:
            for i in range(channels, stride):
                line[i] = (line[i] + line[i - channels]) & 255
        elif ftype == 2:
            for i in range(stride):
                line[i] = (line[i] + prev[i]) & 255
        elif ftype == 3:
            for i in range(stride):
                left = line[i - channels] if i >= channels else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 255
        elif ftype == 4:
            for i in range(stride):
                a = line[i - channels] if i >= channels else 0
                b = prev[i]
                c = prev[i - channels] if i >= channels else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        for ch in range(3):
            sums[ch] += sum(lut[v] for v in line[ch::channels])
        prev = line
    return w, h, depth, ctype, tuple(s / (w * h) for s in sums)


# ------------------------------------------------------------------------------- OBJ


def read_obj(path, exclude=()):
    """(vertices used by the kept faces, [(material, triangle vertex tuples)]); faces
    are fan-triangulated."""
    verts, tris, mat = [], [], None
    with open(path) as f:
        for line in f:
            w = line.split()
            if not w:
                continue
            if w[0] == "v":
                verts.append(tuple(float(c) for c in w[1:4]))
            elif w[0] == "usemtl":
                mat = w[1]
            elif w[0] == "f" and mat not in exclude:
                idx = []
                for tok in w[1:]:
                    i = int(tok.split("/")[0])
                    idx.append(i - 1 if i > 0 else len(verts) + i)
                for k in range(1, len(idx) - 1):
                    tris.append((mat, (verts[idx[0]], verts[idx[k]], verts[idx[k + 1]])))
    used = sorted({v for _, t in tris for v in t})
    return used, tris


def tri_area(a, b, c):
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    return 0.5 * math.sqrt(sum(x * x for x in n))


def bounds(points):
    return (tuple(min(p[i] for p in points) for i in range(3)),
            tuple(max(p[i] for p in points) for i in range(3)))


# ------------------------------------------------------------------------------ report


def inspect(path, obj_path=None, exclude=(), tol=1e-5):
    gltf, buffers = load(path)
    nodes = gltf.get("nodes", [])
    world, where = world_matrices(gltf)
    asset = gltf.get("asset", {})
    print("== %s (%d bytes)" % (path, os.path.getsize(path)))
    print("asset: version %s, generator %r" % (asset.get("version"), asset.get("generator")))
    print("extensionsUsed: %s; extensionsRequired: %s"
          % (gltf.get("extensionsUsed", []), gltf.get("extensionsRequired", [])))
    print("scenes: %s, default scene %s"
          % ([(s.get("name"), s.get("nodes")) for s in gltf.get("scenes", [])], gltf.get("scene")))

    print("\n-- nodes")
    for i, node in enumerate(nodes):
        m = world[i]
        what = [k + " " + str(node[k]) for k in ("mesh", "camera") if k in node]
        light = node.get("extensions", {}).get("KHR_lights_punctual")
        if light is not None:
            what.append("light %d" % light["light"])
        local = {k: node[k] for k in ("translation", "rotation", "scale", "matrix") if k in node}
        print("node %d %r: %s; in scenes %s; local %s" % (i, node.get("name"), ", ".join(what) or "-",
                                                          where[i], local or "identity"))
        print("   world rows: " + "  ".join(fmt_vec(r) for r in m[:3]))

    print("\n-- meshes (world space)")
    all_points, world_tris = [], []
    materials = gltf.get("materials", [])
    for i, node in enumerate(nodes):
        if "mesh" not in node:
            continue
        mesh = gltf["meshes"][node["mesh"]]
        for pi, prim in enumerate(mesh["primitives"]):
            mode = prim.get("mode", 4)
            pos = [transform_point(world[i], p) for p in read_accessor(gltf, buffers, prim["attributes"]["POSITION"])]
            if "indices" in prim:
                idx = [e[0] for e in read_accessor(gltf, buffers, prim["indices"])]
            else:
                idx = list(range(len(pos)))
            mat = prim.get("material")
            mat_name = materials[mat].get("name") if mat is not None else None
            ntri = len(idx) // 3 if mode == 4 else 0
            for t in range(ntri):
                world_tris.append((mat_name, tuple(pos[idx[3 * t + k]] for k in range(3))))
            lo, hi = bounds(pos)
            all_points += pos
            print("mesh %r (node %d) primitive %d: mode %d, %d triangles, %d vertices, attributes %s, material %s %r"
                  % (mesh.get("name"), i, pi, mode, ntri, len(pos), sorted(prim["attributes"]), mat, mat_name))
            print("   bounds %s .. %s" % (fmt_vec(lo), fmt_vec(hi)))
    if all_points:
        lo, hi = bounds(all_points)
        print("all meshes: %d triangles, bounds %s .. %s" % (len(world_tris), fmt_vec(lo), fmt_vec(hi)))

    print("\n-- materials")
    for i, m in enumerate(materials):
        pbr = m.get("pbrMetallicRoughness", {})
        ext = m.get("extensions", {})
        print("material %d %r: baseColorFactor %s, metallic %s, roughness %s, doubleSided %s"
              % (i, m.get("name"), pbr.get("baseColorFactor", [1, 1, 1, 1]), pbr.get("metallicFactor", 1),
                 pbr.get("roughnessFactor", 1), m.get("doubleSided", False)))
        if "baseColorTexture" in pbr:
            print("   baseColorTexture %s" % pbr["baseColorTexture"])
        if "emissiveFactor" in m:
            strength = ext.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
            product = [f * strength for f in m["emissiveFactor"]]
            print("   emissiveFactor %s x emissiveStrength %r = %s" % (m["emissiveFactor"], strength, product))
        if ext:
            print("   extensions %s" % json.dumps(ext))

    for i, tex in enumerate(gltf.get("textures", [])):
        img = gltf["images"][tex["source"]]
        sampler = gltf["samplers"][tex["sampler"]] if "sampler" in tex else {}
        print("texture %d: image %d %r (%s), sampler %s" % (i, tex["source"], img.get("name"), img.get("mimeType"), sampler))
        if "bufferView" in img:
            data, _ = buffer_view_bytes(gltf, buffers, img["bufferView"])
            info = png_info(data)
            if info:
                w, h, depth, ctype, mean = info
                print("   PNG %d x %d, %d-bit, colour type %d, %d bytes%s" % (
                    w, h, depth, ctype, len(data),
                    ", mean linear colour (sRGB decoded) " + fmt_vec(mean, 5) if mean else ""))
            else:
                print("   %d bytes" % len(data))

    print("\n-- cameras")
    for i, node in enumerate(nodes):
        if "camera" not in node:
            continue
        cam = gltf["cameras"][node["camera"]]
        m = world[i]
        eye = transform_point(m, (0, 0, 0))
        view = normalize(transform_dir(m, (0, 0, -1)))
        up = normalize(transform_dir(m, (0, 1, 0)))
        if cam["type"] == "perspective":
            p = cam["perspective"]
            print("camera %d %r (node %d): perspective yfov %r rad = %.6f deg, aspectRatio %r, znear %r, zfar %r"
                  % (node["camera"], cam.get("name"), i, p["yfov"], math.degrees(p["yfov"]),
                     p.get("aspectRatio"), p.get("znear"), p.get("zfar")))
        else:
            print("camera %d %r (node %d): %s %s" % (node["camera"], cam.get("name"), i, cam["type"], cam.get(cam["type"])))
        print("   eye %s, view direction %s, up %s" % (fmt_vec(eye), fmt_vec(view), fmt_vec(up)))

    print("\n-- lights (KHR_lights_punctual)")
    lights = gltf.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    for i, node in enumerate(nodes):
        ref = node.get("extensions", {}).get("KHR_lights_punctual")
        if ref is None:
            continue
        light = lights[ref["light"]]
        m = world[i]
        position = transform_point(m, (0, 0, 0))
        direction = normalize(transform_dir(m, (0, 0, -1)))
        kind, inten = light["type"], light.get("intensity", 1.0)
        print("light %d %r (node %d): %s, color %s, intensity %r %s, range %s"
              % (ref["light"], light.get("name"), i, kind, light.get("color", [1, 1, 1]), inten,
                 "lux" if kind == "directional" else "cd", light.get("range", "infinite")))
        if kind == "directional":
            print("   points along %s (toward the light %s); renderer: irradiance %r W/m^2"
                  % (fmt_vec(direction), fmt_vec(tuple(-c for c in direction)), inten / WATTS_TO_LUMENS))
        else:
            print("   position %s; renderer: intensity %r W/sr (Blender power %r W)"
                  % (fmt_vec(position), inten / WATTS_TO_LUMENS, inten / WATTS_TO_LUMENS * 4 * math.pi))
        if kind == "spot":
            spot = light.get("spot", {})
            inner, outer = spot.get("innerConeAngle", 0.0), spot.get("outerConeAngle", math.pi / 4)
            print("   points along %s; innerConeAngle %r rad = %.6f deg, outerConeAngle %r rad = %.6f deg"
                  % (fmt_vec(direction), inner, math.degrees(inner), outer, math.degrees(outer)))

    if obj_path is None:
        return True
    return compare_obj(obj_path, exclude, all_points, world_tris, tol)


def compare_obj(obj_path, exclude, points, tris, tol):
    print("\n-- comparison with %s%s" % (obj_path, " (without %s)" % list(exclude) if exclude else ""))
    overts, otris = read_obj(obj_path, exclude)
    ok = True
    olo, ohi = bounds(overts)
    glo, ghi = bounds(points)
    berr = max(max(abs(a - b) for a, b in zip(olo, glo)), max(abs(a - b) for a, b in zip(ohi, ghi)))
    print("OBJ  bounds %s .. %s" % (fmt_vec(olo, 9), fmt_vec(ohi, 9)))
    print("glTF bounds %s .. %s   (max difference %.3g)" % (fmt_vec(glo, 9), fmt_vec(ghi, 9), berr))
    ok &= berr <= tol

    # Every glTF vertex must be an OBJ vertex and every used OBJ vertex a glTF vertex.
    cell = 1e-3

    def key(p):
        return tuple(int(math.floor(c / cell)) for c in p)

    grid = {}
    for p in overts:
        grid.setdefault(key(p), []).append(p)

    def nearest(p):
        kx, ky, kz = key(p)
        best = float("inf")
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for q in grid.get((kx + dx, ky + dy, kz + dz), ()):
                        best = min(best, max(abs(a - b) for a, b in zip(p, q)))
        return best

    gset = set(points)
    worst = max(nearest(p) for p in gset)
    print("glTF vertices: %d distinct; farthest from an OBJ vertex: %.3g" % (len(gset), worst))
    ok &= worst <= tol
    grid = {}
    for p in gset:
        grid.setdefault(key(p), []).append(p)
    worst = max(nearest(p) for p in overts)
    print("OBJ vertices used: %d; farthest from a glTF vertex: %.3g" % (len(overts), worst))
    ok &= worst <= tol

    # Triangles as sets of OBJ vertex ids (each glTF vertex mapped to the nearest OBJ
    # vertex), with their winding (the cyclic order of the ids).
    # OBJ vertices closer than tol share an id (a few in Sponza differ by ~1e-6,
    # below float32 resolution, so the glTF cannot tell them apart).
    ids, grid, count = {}, {}, 0
    for p in overts:
        kx, ky, kz = key(p)
        twin = next((q for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                     for q in grid.get((kx + dx, ky + dy, kz + dz), ())
                     if max(abs(a - b) for a, b in zip(p, q)) <= tol), None)
        if twin is None:
            ids[p] = count
            count += 1
            grid.setdefault(key(p), []).append(p)
        else:
            ids[p] = ids[twin]

    def nearest_id(p):
        kx, ky, kz = key(p)
        cands = [q for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                 for q in grid.get((kx + dx, ky + dy, kz + dz), ())]
        return ids[min(cands, key=lambda q: max(abs(a - b) for a, b in zip(p, q)))]

    def winding(t):  # the id triple rotated to start at its smallest id
        k = t.index(min(t))
        return t[k:] + t[:k]

    gmap = {p: nearest_id(p) for p in gset}
    otri = [(mat, winding(tuple(ids[p] for p in t))) for mat, t in otris]
    gtri = [(mat, winding(tuple(gmap[p] for p in t))) for mat, t in tris]
    oset = {frozenset(t) for _, t in otri}
    gset_t = {frozenset(t) for _, t in gtri}
    dup = len(otri) - len(oset)
    print("triangles: OBJ %d (fan-triangulated; %d distinct, %d duplicates), glTF %d (%d distinct)"
          % (len(otri), len(oset), dup, len(gtri), len(gset_t)))
    missing, extra = len(oset - gset_t), len(gset_t - oset)
    print("   OBJ triangles missing from the glTF: %d; glTF triangles not in the OBJ: %d%s"
          % (missing, extra, " (quads may be split along the other diagonal)" if extra else ""))
    owind = {}
    for _, t in otri:
        owind.setdefault(frozenset(t), set()).add(t)
    flipped = sum(1 for _, t in gtri if frozenset(t) in owind and t not in owind[frozenset(t)])
    print("   glTF triangles wound against the OBJ's: %d" % flipped)
    all_tris = all(len(t) == 3 for _, t in otri)
    ok &= flipped == 0 and (missing == 0 and extra == 0 or not all_tris)

    # Surface area per material over distinct triangles (independent of how quads split).
    oarea, garea, seen = {}, {}, set()
    for (mat, t), (_, tid) in zip(otris, otri):
        if frozenset(tid) not in seen:
            seen.add(frozenset(tid))
            oarea[mat] = oarea.get(mat, 0.0) + tri_area(*t)
    for mat, t in tris:
        garea[mat] = garea.get(mat, 0.0) + tri_area(*t)
    for mat in sorted(set(oarea) | set(garea), key=str):
        a, b = oarea.get(mat, 0.0), garea.get(mat, 0.0)
        rel = abs(a - b) / max(a, 1e-12)
        print("area of %r (distinct triangles): OBJ %.6f, glTF %.6f (relative difference %.2g)" % (mat, a, b, rel))
        ok &= rel <= 1e-4
    print("geometry matches the OBJ" if ok else "GEOMETRY DIFFERS FROM THE OBJ")
    return ok


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("file", help=".glb or .gltf")
    parser.add_argument("--obj", help="an OBJ to compare the world-space geometry with")
    parser.add_argument("--exclude-material", action="append", default=[],
                        help="OBJ material whose faces are left out of the comparison")
    parser.add_argument("--tol", type=float, default=1e-5, help="position tolerance (default 1e-5)")
    args = parser.parse_args()
    ok = inspect(args.file, args.obj, tuple(args.exclude_material), args.tol)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
