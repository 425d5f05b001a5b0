"""Renders an icpreview scene with Radiance's rpict (the original irradiance cache), one
process and one thread, and reports its CPU time and its ambient record count.

Usage:
  python3 radiance_peer.py SCENE.toml OUT.exr --aa A --ad D [--ab N] [--ds S] ...

What it owns: the translation of a scene file (the TOML's OBJ + MTL + camera JSON)
into a Radiance scene, the rpict view and settings, running rpict and measuring it.

The translation:
- every face becomes a Radiance `polygon` with the OBJ's winding (Radiance's front is
  the right-hand normal, as the OBJ's), world positions as written in the OBJ;
- `Kd` becomes `plastic` with that colour, zero specularity and zero roughness: a
  Lambertian reflector with albedo Kd, two-sided (Radiance shades both sides);
- `Ke` becomes `light` with radiance Ke (Radiance's light radiance is W/sr/m² per
  channel, the unit of the images). A polygon source is sampled from its front only,
  the winding's side, as the reference's one-sided emitter; a `brightfunc` on Rdot
  also makes its back black for the rays that meet it. Radiance's `light` does not
  reflect, while the reference's emitter also reflects with its Kd: the light's
  radiance is raised by Kd·E/π with E the irradiance Radiance itself computes at the
  emitter's front (`rtrace -I` over a grid on the emitter, see `emitter_irradiance`),
  constant over the emitter;
- materials with textures, bump or normal maps, mirrors (illum 3) or glass (illum 7)
  are refused: this peer is for the diffuse scenes only.

The view is the camera JSON's pinhole (`-vtv`, eye, direction, up, `-vh`/`-vv` the
full angles), `-x W -y H -pa 0`, every pixel traced (`-ps 1`) through its centre
(`-pj 0`). rpict writes Radiance's RGBE picture (row 0 on top, exposure 1: its
values are the radiance); an .exr output is that picture decoded by Radiance's own
pvalue (mantissas read at the centre of their bins) and written as float32 RGB.

Standard output: one JSON line {"cpu_s", "user_s", "sys_s", "wall_s", "records",
"options", "light_radiance", "emitter_irradiance", "output"}; CPU time is
getrusage(RUSAGE_CHILDREN) of the rpict process alone (user + system): the scene
conversion, oconv and the emitter's rtrace are excluded. `records` counts the
ambient file's records (`lookamb -d`, one line each).
"""

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib


class SceneError(Exception):
    pass


def radiance_bin():
    """The folder of Radiance's binaries and of its library (RAYPATH): those of the
    Radiance build at $RADIANCE_ROOT (its bin/ and lib/, e.g. a CMake build from
    source) where that is set, else pyradiance's where it is installed, else
    whatever `rpict` is on PATH."""
    root = os.environ.get("RADIANCE_ROOT")
    if root:
        bindir, lib = os.path.join(root, "bin"), os.path.join(root, "lib")
        if not os.path.isfile(os.path.join(bindir, "rpict")):
            raise SceneError(f"RADIANCE_ROOT={root}: no rpict in {bindir}")
        return bindir, lib
    try:
        import pyradiance

        root = os.path.dirname(pyradiance.__file__)
        return os.path.join(root, "bin"), os.path.join(root, "lib")
    except ImportError:
        found = shutil.which("rpict")
        if not found:
            raise SceneError("Radiance not found: pip install pyradiance (or put rpict on PATH)")
        return os.path.dirname(found), os.environ.get("RAYPATH", "")


def read_scene(toml_path):
    """(triangles per material, materials, camera) of a TOML scene file, or of a
    scene folder holding one .obj and camera.json."""
    if os.path.isdir(toml_path):
        objs = sorted(f for f in os.listdir(toml_path) if f.endswith(".obj"))
        if len(objs) != 1 or not os.path.exists(os.path.join(toml_path, "camera.json")):
            raise SceneError(f"{toml_path}: a scene folder needs one .obj and camera.json")
        spec, base = {"obj": objs[0], "camera_file": "camera.json"}, toml_path
        return read_parts(toml_path, spec, base)
    try:
        with open(toml_path, "rb") as f:
            spec = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SceneError(f"{toml_path}: {e}")
    return read_parts(toml_path, spec, os.path.dirname(os.path.abspath(toml_path)))


def read_parts(toml_path, spec, base):
    if "obj" not in spec or "camera_file" not in spec:
        raise SceneError(f"{toml_path}: needs `obj` and `camera_file`")
    obj = os.path.join(base, spec["obj"])
    cam_path = os.path.join(base, spec["camera_file"])
    try:
        with open(cam_path) as f:
            camera = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SceneError(f"{cam_path}: {e}")
    for key in ("eye", "target", "up", "vfov_deg", "hfov_deg", "width", "height"):
        if key not in camera:
            raise SceneError(f"{cam_path}: no `{key}`")
    faces, mtllibs = read_obj(obj)
    materials = {}
    for lib in mtllibs:
        materials.update(read_mtl(os.path.join(os.path.dirname(obj), lib)))
    for name in faces:
        if name not in materials:
            raise SceneError(f"{obj}: usemtl {name!r} is not defined in {mtllibs}")
    return faces, materials, camera


def statements(path):
    """The non-empty statements of an OBJ or MTL file, comments removed, as
    (line number, line, its words); an unreadable file is a SceneError naming it."""
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise SceneError(f"{path}: {e}")
    for n, line in enumerate(lines, 1):
        parts = line.split("#", 1)[0].split()
        if parts:
            yield n, line, parts


def read_obj(path):
    """Faces grouped by material name: {name: [[(x, y, z), ...], ...]}."""
    verts, faces, mtllibs, current = [], {}, [], None
    for n, line, parts in statements(path):
        try:
            if parts[0] == "v":
                verts.append(tuple(float(p) for p in parts[1:4]))
            elif parts[0] == "f":
                idx = []
                for p in parts[1:]:
                    i = int(p.split("/")[0])
                    idx.append(i - 1 if i > 0 else len(verts) + i)
                if current is None:
                    raise SceneError(f"{path}:{n}: a face before any usemtl")
                faces.setdefault(current, []).append([verts[i] for i in idx])
            elif parts[0] == "usemtl":
                current = parts[1]
            elif parts[0] == "mtllib":
                mtllibs.append(" ".join(parts[1:]))
        except (ValueError, IndexError) as e:
            raise SceneError(f"{path}:{n}: cannot read {line!r} ({e})")
    return faces, mtllibs


def read_mtl(path):
    """{name: {"Kd": [r, g, b], "Ke": [r, g, b] or None}} of the diffuse materials."""
    out, current = {}, None
    for n, line, parts in statements(path):
        key = parts[0]
        if key == "newmtl":
            current = out.setdefault(parts[1], {"Kd": [0.0, 0.0, 0.0], "Ke": None})
        elif current is None:
            continue
        elif key in ("Kd", "Ke"):
            try:
                current[key] = [float(v) for v in parts[1:4]]
            except ValueError:
                raise SceneError(f"{path}:{n}: cannot read {line!r}")
        elif key == "illum" and parts[1] not in ("0", "1", "2"):
            raise SceneError(f"{path}:{n}: illum {parts[1]} (mirror or glass) is not diffuse")
        elif key.startswith("map_") or key in ("bump", "norm"):
            raise SceneError(f"{path}:{n}: {key} (a texture or a normal map) is not supported")
    return out


def emitter_points(polys, count=8):
    """A count × count grid of points on each emitting polygon (fan of triangles:
    bilinear on quads, barycentric on triangles), each with the front normal."""
    pts = []
    for poly in polys:
        p0, p1, p2 = poly[0], poly[1], poly[2]
        e1 = [p1[i] - p0[i] for i in range(3)]
        e2 = [p2[i] - p0[i] for i in range(3)]
        nrm = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
        length = math.sqrt(sum(c * c for c in nrm))
        nrm = [c / length for c in nrm]
        for a in range(count):
            for b in range(count):
                u, v = (a + 0.5) / count, (b + 0.5) / count
                if u + v > 1.0:  # fold into the triangle
                    u, v = 1.0 - u, 1.0 - v
                p = [p0[i] + u * e1[i] + v * e2[i] + 1e-4 * nrm[i] for i in range(3)]
                pts.append(p + nrm)
    return pts


# Radiance's `light` is sampled as a source from its front only, but a ray that
# meets its back (from the surface just behind the emitter) would still see its
# radiance: this pattern makes the back black, as the reference's one-sided emitter
# (Rdot > 0 on the front).
FRONT_ONLY = "front_only = if(Rdot, 1, 0);\n"


def write_rad(path, faces, materials, light_extra):
    """The Radiance scene: one material and its polygons per OBJ material, and the
    one-sidedness pattern of the emitters in front_only.cal beside it."""
    cal = os.path.join(os.path.dirname(os.path.abspath(path)), "front_only.cal")
    with open(cal, "w") as f:
        f.write(FRONT_ONLY)
    lines = [f"void brightfunc front_only\n2 front_only {cal}\n0\n0\n"]
    for name, polys in faces.items():
        m = materials[name]
        mod = "m_" + "".join(c if c.isalnum() else "_" for c in name)
        if m["Ke"] is not None and any(m["Ke"]):
            rad = [m["Ke"][c] + m["Kd"][c] * light_extra[c] / math.pi for c in range(3)]
            lines.append(f"front_only light {mod}\n0\n0\n3 {rad[0]:.9g} {rad[1]:.9g} {rad[2]:.9g}\n")
        else:
            kd = m["Kd"]
            lines.append(f"void plastic {mod}\n0\n0\n5 {kd[0]:.9g} {kd[1]:.9g} {kd[2]:.9g} 0 0\n")
        for i, poly in enumerate(polys):
            coords = " ".join(f"{c:.9g}" for p in poly for c in p)
            lines.append(f"{mod} polygon {mod}.{i}\n0\n0\n{3 * len(poly)} {coords}\n")
    with open(path, "w") as f:
        f.write("\n".join(lines))


def view_options(camera):
    eye, target, up = camera["eye"], camera["target"], camera["up"]
    d = [target[i] - eye[i] for i in range(3)]
    return [
        "-vtv",
        "-vp", *map(repr, eye),
        "-vd", *map(repr, d),
        "-vu", *map(repr, up),
        "-vh", repr(camera["hfov_deg"]),
        "-vv", repr(camera["vfov_deg"]),
        "-vs", "0", "-vl", "0", "-vo", "0", "-va", "0",
    ]


def ambient_options(args):
    """The settings of the indirect (ambient) calculation and of the direct one."""
    return [
        "-ab", str(args.ab), "-aa", str(args.aa), "-ad", str(args.ad), "-as", str(args.as_),
        "-ar", str(args.ar), "-lr", str(args.lr), "-lw", str(args.lw),
        "-ds", str(args.ds), "-dj", str(args.dj), "-dt", "0", "-dc", "1", "-dp", "0",
        "-av", "0", "0", "0", "-aw", "0",
    ]


def run_child(cmd, env, stdout, stdin=None):
    """Runs cmd and returns (returncode, stderr, user s, sys s, wall s) of it alone."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, stdout=stdout, stdin=stdin, stderr=subprocess.PIPE)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return p.returncode, p.stderr.decode(errors="replace"), after.ru_utime - before.ru_utime, after.ru_stime - before.ru_stime, wall


def emitter_irradiance(bindir, env, octree, faces, materials, args):
    """Mean irradiance (RGB) at the emitters' front, computed by rtrace -I with the
    same ambient settings as the render but a tighter accuracy and no cache reuse
    between points: what the emitter's own Kd reflects in the reference."""
    pts = []
    for name, polys in faces.items():
        if materials[name]["Ke"] is not None and any(materials[name]["Ke"]):
            pts += emitter_points(polys)
    if not pts:
        return [0.0, 0.0, 0.0]
    data = "".join(" ".join(f"{c:.9g}" for c in p) + "\n" for p in pts).encode()
    opts = ambient_options(args)
    opts[opts.index("-aa") + 1] = "0"  # no interpolation: each point sampled afresh
    opts[opts.index("-ad") + 1] = "2048"
    cmd = [os.path.join(bindir, "rtrace"), "-I+", "-h", "-faa", *opts, octree]
    p = subprocess.run(cmd, env=env, input=data, capture_output=True)
    if p.returncode != 0:
        raise SceneError(f"rtrace failed: {p.stderr.decode(errors='replace')}")
    vals = [float(v) for v in p.stdout.decode().split()]
    n = len(vals) // 3
    return [sum(vals[3 * i + c] for i in range(n)) / n for c in range(3)]


def count_records(bindir, env, ambfile):
    """Ambient records in ambfile: `lookamb -d` prints one line per record."""
    if not os.path.exists(ambfile):
        return 0
    p = subprocess.run([os.path.join(bindir, "lookamb"), "-h", "-d", ambfile], env=env, capture_output=True)
    if p.returncode != 0:
        return None
    return sum(1 for line in p.stdout.decode().splitlines() if line.strip())


def write_exr(path, width, height, rgb):
    """Writes float32 linear RGB (row 0 on top, rgb a flat list R, G, B, R, …) as an
    uncompressed scanline OpenEXR file, atomically (a temporary file renamed)."""
    import struct

    def attr(name, kind, data):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(data)) + data

    chans = b"".join(c + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for c in (b"B", b"G", b"R")) + b"\0"
    box = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    header = (
        struct.pack("<ii", 20000630, 2)
        + attr("channels", "chlist", chans)
        + attr("compression", "compression", b"\0")
        + attr("dataWindow", "box2i", box)
        + attr("displayWindow", "box2i", box)
        + attr("lineOrder", "lineOrder", b"\0")
        + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
        + attr("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
        + attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
        + b"\0"
    )
    line_bytes = 4 * 3 * width
    start = len(header) + 8 * height
    offsets = struct.pack(f"<{height}Q", *(start + y * (8 + line_bytes) for y in range(height)))
    lines = []
    for y in range(height):
        row = rgb[3 * width * y : 3 * width * (y + 1)]
        data = b"".join(struct.pack(f"<{width}f", *row[c::3]) for c in (2, 1, 0))
        lines.append(struct.pack("<ii", y, line_bytes) + data)
    tmp = path + ".part"
    with open(tmp, "wb") as f:
        f.write(header + offsets + b"".join(lines))
    os.replace(tmp, path)


def picture_to_exr(bindir, env, picture, exr, width, height):
    """Decodes a Radiance picture with Radiance's own pvalue (RGBE mantissas read
    at the centre of their bins, as Radiance does) and writes it as a float EXR."""
    import array

    p = subprocess.run([os.path.join(bindir, "pvalue"), "-h", "-H", "-o", "-df", picture], env=env, capture_output=True)
    if p.returncode != 0:
        raise SceneError(f"pvalue failed on {picture}: {p.stderr.decode(errors='replace')}")
    values = array.array("f")
    values.frombytes(p.stdout)
    if len(values) != 3 * width * height:
        raise SceneError(f"{picture}: {len(values)} values, expected {3 * width * height}")
    if not all(math.isfinite(v) for v in values):
        raise SceneError(f"{picture}: NaN or infinite values")
    write_exr(exr, width, height, values.tolist())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("output", help="the image written: .exr (float, decoded by Radiance) or .hdr (its RGBE picture)")
    ap.add_argument("--aa", type=float, required=True)
    ap.add_argument("--ad", type=int, required=True)
    ap.add_argument("--as", dest="as_", type=int, default=None, help="default: ad / 2")
    ap.add_argument("--ab", type=int, default=8)
    ap.add_argument("--ar", type=int, default=512)
    ap.add_argument("--lr", type=int, default=12)
    ap.add_argument("--lw", type=float, default=1e-5)
    ap.add_argument("--ds", type=float, default=0.05)
    ap.add_argument("--dj", type=float, default=1.0)
    ap.add_argument("--no-light-reflection", action="store_true", help="the emitter without its own Kd reflection")
    ap.add_argument("--keep", help="a folder to keep the scene, octree and ambient file in")
    args = ap.parse_args()
    if args.as_ is None:
        args.as_ = args.ad // 2
    try:
        bindir, lib = radiance_bin()
        env = dict(os.environ)
        if lib:
            env["RAYPATH"] = lib + (os.pathsep + env["RAYPATH"] if env.get("RAYPATH") else "")
        faces, materials, camera = read_scene(args.scene)
        work = args.keep or tempfile.mkdtemp(prefix="icpreview-radiance-")
        os.makedirs(work, exist_ok=True)
        rad, octree = os.path.join(work, "scene.rad"), os.path.join(work, "scene.oct")

        def build(extra):
            write_rad(rad, faces, materials, extra)
            with open(octree, "wb") as out:
                p = subprocess.run([os.path.join(bindir, "oconv"), "-f", rad], env=env, stdout=out, stderr=subprocess.PIPE)
            if p.returncode != 0:
                raise SceneError(f"oconv failed on {rad}: {p.stderr.decode(errors='replace')}")

        extra = [0.0, 0.0, 0.0]
        build(extra)
        if not args.no_light_reflection:
            extra = emitter_irradiance(bindir, env, octree, faces, materials, args)
            build(extra)
        light = [
            [m["Ke"][c] + m["Kd"][c] * extra[c] / math.pi for c in range(3)]
            for m in materials.values()
            if m["Ke"] is not None and any(m["Ke"])
        ]
        ambfile = os.path.join(work, "ambient.amb")
        if os.path.exists(ambfile):
            os.remove(ambfile)
        opts = [
            *view_options(camera),
            "-x", str(camera["width"]), "-y", str(camera["height"]), "-pa", "0",
            "-ps", "1", "-pj", "0", "-pm", "0", "-pd", "0",
            *ambient_options(args), "-af", ambfile,
        ]
        tmp_out = args.output + ".part.hdr"
        with open(tmp_out, "wb") as out:
            rc, err, user, sys_s, wall = run_child([os.path.join(bindir, "rpict"), *opts, octree], env, out)
        if rc != 0:
            os.remove(tmp_out)
            raise SceneError(f"rpict failed ({rc}): {err}")
        if args.output.lower().endswith(".exr"):
            picture_to_exr(bindir, env, tmp_out, args.output, camera["width"], camera["height"])
            os.remove(tmp_out)
        else:
            os.replace(tmp_out, args.output)
        records = count_records(bindir, env, ambfile)
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
        print(json.dumps({
            "cpu_s": user + sys_s, "user_s": user, "sys_s": sys_s, "wall_s": wall,
            "records": records, "options": " ".join(opts[opts.index("-ab"):]),
            "light_radiance": light, "emitter_irradiance": extra, "output": args.output,
        }), flush=True)
        return 0
    except SceneError as e:
        print(f"radiance_peer: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
