"""Renders an icpreview scene with Radiance's rpict (the original irradiance cache), one
process and one thread, and reports its CPU time and its ambient record count.

Usage:
  python3 radiance_peer.py SCENE.toml OUT.exr --aa A --ad D [--ab N] [--ds S] ...

What it owns: the translation of a scene file (the TOML's OBJ + MTL, its camera, as a
camera JSON or an inline [camera] table, `hfov_deg` from square pixels where absent,
and its `[[lights]]` skies and suns) into a Radiance scene, the rpict view and settings, running rpict and measuring it.

The translation:
- Radiance is +Z up (gensky's sky and skybright.cal's Dz), the scene files +Y up:
  every position and direction (vertices, the camera's eye, target and up, the
  lights' directions) goes through (x, y, z) → (x, −z, y), a rotation about x that
  keeps handedness, windings and the image;
- every face becomes a Radiance `polygon` with the OBJ's winding (Radiance's front is
  the right-hand normal, as the OBJ's);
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
  are refused: this peer is for the diffuse scenes only;
- a `[[lights]]` sky (CIE clear or overcast, icpreview's copy of gensky's
  skybright.cal sky) is gensky's: `gensky -ang ALT AZ -s -r 0 -b ZENITH -g GROUND`
  (`-c` for overcast) with the sun's altitude ALT = asin(s_z) and azimuth
  AZ = atan2(−s_x, −s_y) (gensky's degrees west of south, whose sundir
  (−sin AZ cos ALT, −cos AZ cos ALT, sin ALT) is then the scene's sun, s in Radiance's
  frame), capped at 87° for a clear sky as gensky and icpreview do. Its skyfunc's
  arguments (type, zenith, ground, F₂, sun direction) are recomputed here at full
  precision and checked against gensky's printed ones, and the ground brightness is
  written as icpreview's: G = ρ_g (L_z·N + E_h,sun/π), N gensky's normalisation
  (normsc/F₂/π clear, 0.777778 overcast; `-r 0` makes gensky print ρ_g L_z N alone:
  with -s and no -r it still adds its own default sun's part) and E_h,sun the
  suns' horizontal irradiance, Σ luminance(irradiance) · max(d_z, 0), luminance with
  icpreview's Rec. 709 weights. The sky is then the usual `glow` of colour
  `color` × `scale` (maximum radius 0: not a direct source, reached by ambient
  rays only) on two hemispherical sources, `sky` (0 0 1 180) and `ground`
  (0 0 −1 180);
- a `[[lights]]` sun is `void light solar 0 0 3 L L L` and `solar source sun 0 0 4
  dx dy dz ANGLE`, ANGLE its `angular_diameter_deg` (default 0.53) and L = E / Ω per
  channel, E its `irradiance`, Ω = 2π(1 − cos(ANGLE/2)) the solid angle Radiance
  gives a distant source, so that it puts E on a plane facing it (icpreview's disc
  has L = E / (π sin²(ANGLE/2)), 5e-6 apart);
- an envmap light is refused.

The view is the camera JSON's pinhole (`-vtv`, eye, direction, up, `-vh`/`-vv` the
full angles), `-x W -y H -pa 0`, every pixel traced (`-ps 1`) through its centre
(`-pj 0`); with `--supersample N` the picture is N·W × N·H (the same view) and the
.exr holds the mean of each N × N block, the pixel's box filter sampled at N²
centres. rpict writes Radiance's RGBE picture (row 0 on top, exposure 1: its
values are the radiance); an .exr output is that picture decoded by Radiance's own
pvalue (mantissas read at the centre of their bins) and written as float32 RGB.

Standard output: one JSON line {"cpu_s", "user_s", "sys_s", "wall_s", "records",
"options", "light_radiance", "emitter_irradiance", "distant", "output"}, "distant"
the skies' gensky arguments, sun direction and ground brightness and the suns'
direction, radiance and solid angle; CPU time is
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
    """(faces per material, materials, camera, distant lights) of a TOML scene file,
    or of a scene folder holding one .obj and camera.json; positions and directions
    in Radiance's frame (`to_z_up`)."""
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
    if "obj" not in spec:
        raise SceneError(f"{toml_path}: needs `obj`")
    if spec.get("scale", 1.0) != 1.0:
        raise SceneError(f"{toml_path}: `scale` other than 1 is not supported")
    obj = os.path.join(base, spec["obj"])
    if "camera_file" in spec:
        cam_path = os.path.join(base, spec["camera_file"])
    elif "camera" in spec:
        cam_path = None
    else:
        cam_path = os.path.join(os.path.dirname(obj), "camera.json")
    if cam_path is None:
        camera, cam_path = dict(spec["camera"]), f"{toml_path} [camera]"
    else:
        try:
            with open(cam_path) as f:
                camera = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            raise SceneError(f"{cam_path}: {e}")
    for key in ("eye", "target", "up", "vfov_deg", "width", "height"):
        if key not in camera:
            raise SceneError(f"{cam_path}: no `{key}`")
    if "hfov_deg" not in camera:  # square pixels
        t = math.tan(math.radians(camera["vfov_deg"]) / 2) * camera["width"] / camera["height"]
        camera["hfov_deg"] = math.degrees(2 * math.atan(t))
    camera = dict(camera, eye=to_z_up(camera["eye"]), target=to_z_up(camera["target"]), up=to_z_up(camera["up"]))
    faces, mtllibs = read_obj(obj)
    faces = {name: [[to_z_up(p) for p in poly] for poly in polys] for name, polys in faces.items()}
    materials = {}
    for lib in mtllibs:
        materials.update(read_mtl(os.path.join(os.path.dirname(obj), lib)))
    for name in faces:
        if name not in materials:
            raise SceneError(f"{obj}: usemtl {name!r} is not defined in {mtllibs}")
    lights = read_lights(toml_path, spec.get("lights", []))
    return faces, materials, camera, lights


def to_z_up(v):
    """A position or direction of the scene's frame (+Y up) in Radiance's (+Z up):
    (x, y, z) → (x, −z, y), a rotation about x (handedness and windings kept)."""
    return (float(v[0]), -float(v[2]), float(v[1]))


def unit(v, what):
    n = math.sqrt(sum(c * c for c in v))
    if not (n > 0 and math.isfinite(n)):
        raise SceneError(f"{what}: not a direction of finite, non-zero length: {v}")
    return tuple(c / n for c in v)


def luminance(c):
    """icpreview's luminance of an RGB value (Rec. 709 weights)."""
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


def read_lights(toml_path, specs):
    """The scene file's `[[lights]]`, directions in Radiance's frame (unit), with
    their defaults filled in: [{"type": "sky" | "sun", ...}]. An envmap is refused."""
    out = []
    for i, s in enumerate(specs):
        where = f"{toml_path}: lights[{i}]"
        kind = s.get("type")
        if kind == "sun":
            e = [float(c) for c in s["irradiance"]]
            out.append({
                "type": "sun",
                "direction": unit(to_z_up(s["direction"]), f"{where}.direction"),
                "angular_diameter_deg": float(s.get("angular_diameter_deg", 0.53)),
                "irradiance": e,
            })
        elif kind == "sky":
            if s.get("kind") not in ("clear", "overcast"):
                raise SceneError(f"{where}.kind: {s.get('kind')!r} (clear or overcast)")
            sun = s.get("sun")
            if sun is None and s["kind"] == "clear":
                raise SceneError(f"{where}.sun: a clear sky needs the direction of its sun")
            out.append({
                "type": "sky",
                "kind": s["kind"],
                "sun": unit(to_z_up(sun), f"{where}.sun") if sun is not None else (0.0, 0.0, 1.0),
                "zenith_radiance": float(s["zenith_radiance"]),
                "ground_reflectance": float(s.get("ground_reflectance", 0.2)),
                "color": [float(c) * float(s.get("scale", 1.0)) for c in s.get("color", [1.0, 1.0, 1.0])],
            })
        elif kind == "envmap":
            raise SceneError(f"{where}: an envmap light is not translated (only the sky and the sun are)")
        else:
            raise SceneError(f"{where}: unknown light type {kind!r}")
    return out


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


def write_rad(path, faces, materials, light_extra, distant=""):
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
    if distant:
        lines.append(distant)
    with open(path, "w") as f:
        f.write("\n".join(lines))


def clear_normalisation(alt):
    """gensky's `normsc` for the clear sky (E₀ F₂ / L_z, a polynomial in
    x = (alt − π/4)/(π/4))."""
    x = (alt - math.pi / 4) / (math.pi / 4)
    acc = 0.0
    for c in reversed((2.766521, 0.547665, -0.369832, 0.009237, 0.059229)):
        acc = acc * x + c
    return acc


def gensky_sky(bindir, env, sky, sun_horizontal):
    """The skyfunc of one sky: gensky's (-ang altitude azimuth, -s or -c, -r 0,
    -b zenith, -g ground), its numbers recomputed at full precision and checked
    against gensky's, the ground brightness with the suns' part added as
    icpreview's sky does. Returns (Radiance text, facts for the report)."""
    sx, sy, sz = sky["sun"]
    alt = math.asin(max(-1.0, min(1.0, sz)))
    az = math.atan2(-sx, -sy)  # gensky: degrees west of south, sundir = (−sin az cos alt, −cos az cos alt, sin alt)
    clear = sky["kind"] == "clear"
    if clear and alt > math.radians(87.0):  # gensky's cap, as icpreview's sky
        alt = math.radians(87.0)
    sundir = (-math.sin(az) * math.cos(alt), -math.cos(az) * math.cos(alt), math.sin(alt))
    lz, rho = sky["zenith_radiance"], sky["ground_reflectance"]
    cmd = [os.path.join(bindir, "gensky"), "-ang", repr(math.degrees(alt)), repr(math.degrees(az)),
           "-s" if clear else "-c", "-r", "0", "-b", repr(lz), "-g", repr(rho)]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise SceneError(f"gensky failed: {p.stderr}")
    words = p.stdout.split("skybright.cal", 1)[1].split()
    # words: 0, then the real-argument count, then the arguments
    got = [float(w) for w in words[2 : 2 + int(words[1])]]
    if clear:
        f2 = 0.274 * (0.91 + 10.0 * math.exp(-3.0 * (math.pi / 2 - alt)) + 0.45 * sundir[2] ** 2)
        normfactor = clear_normalisation(alt) / f2 / math.pi
    else:
        f2, normfactor = None, 0.777778
    ground_sky = rho * lz * normfactor  # gensky's with no sun (-r 0)
    ground = ground_sky + rho * sun_horizontal / math.pi
    mine = [1 if clear else 2, lz, ground_sky] + ([f2, *sundir] if clear else [])
    for k, (a, b) in enumerate(zip(got, mine)):
        tol = 1e-6 if k >= 4 else 6e-4 * abs(b) + 1e-30  # %f directions, %.3e numbers
        if abs(a - b) > tol:
            raise SceneError(f"gensky's argument {k} is {a}, the translation's {b} ({' '.join(cmd)})")
    args = [1 if clear else 2, lz, ground] + ([f2, *sundir] if clear else [])
    text = (
        f"# {' '.join(cmd[1:])}, ground brightness with the suns' part\n"
        "void brightfunc skyfunc\n2 skybr skybright.cal\n0\n"
        f"{len(args)} " + " ".join(f"{a:.9g}" for a in args) + "\n"
    )
    facts = {"gensky": " ".join(cmd[1:]), "sundir": sundir, "altitude_deg": math.degrees(alt),
             "azimuth_deg": math.degrees(az), "ground_sky": ground_sky, "ground": ground, "F2": f2}
    return text, facts


def distant_rad(bindir, env, lights):
    """Radiance text of the scene file's skies and suns (see the docstring)."""
    sun_horizontal = sum(luminance(l["irradiance"]) * max(l["direction"][2], 0.0) for l in lights if l["type"] == "sun")
    parts, facts = [], []
    for i, l in enumerate(lights):
        if l["type"] == "sky":
            text, f = gensky_sky(bindir, env, l, sun_horizontal)
            sky = f"skyfunc{i}"
            text = text.replace("brightfunc skyfunc", f"brightfunc {sky}")
            r, g, b = l["color"]
            text += (
                f"\n{sky} glow skyglow{i}\n0\n0\n4 {r:.9g} {g:.9g} {b:.9g} 0\n"
                f"\nskyglow{i} source sky{i}\n0\n0\n4 0 0 1 180\n"
                f"\nskyglow{i} source ground{i}\n0\n0\n4 0 0 -1 180\n"
            )
            parts.append(text)
            facts.append(dict(f, type="sky"))
        else:
            angle = l["angular_diameter_deg"]
            omega = 2.0 * math.pi * (1.0 - math.cos(math.radians(angle) / 2.0))
            rad = [e / omega for e in l["irradiance"]]
            d = l["direction"]
            parts.append(
                f"void light solar{i}\n0\n0\n3 {rad[0]:.9g} {rad[1]:.9g} {rad[2]:.9g}\n"
                f"\nsolar{i} source sun{i}\n0\n0\n4 {d[0]:.9g} {d[1]:.9g} {d[2]:.9g} {angle:.9g}\n"
            )
            facts.append({"type": "sun", "direction": d, "radiance": rad, "solid_angle": omega})
    return "\n".join(parts), facts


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


def picture_to_exr(bindir, env, picture, exr, width, height, n=1):
    """Decodes a Radiance picture with Radiance's own pvalue (RGBE mantissas read
    at the centre of their bins, as Radiance does) and writes it as a float EXR;
    a picture n times the image's width and height becomes the mean of each n × n
    block of it (a box filter over the pixel, the reference's)."""
    import array

    width, height = n * width, n * height
    p = subprocess.run([os.path.join(bindir, "pvalue"), "-h", "-H", "-o", "-df", picture], env=env, capture_output=True)
    if p.returncode != 0:
        raise SceneError(f"pvalue failed on {picture}: {p.stderr.decode(errors='replace')}")
    values = array.array("f")
    values.frombytes(p.stdout)
    if len(values) != 3 * width * height:
        raise SceneError(f"{picture}: {len(values)} values, expected {3 * width * height}")
    if not all(math.isfinite(v) for v in values):
        raise SceneError(f"{picture}: NaN or infinite values")
    values = values.tolist()
    if n > 1:
        w, h = width // n, height // n
        out = [0.0] * (3 * w * h)
        for y in range(height):
            row, base = 3 * width * y, 3 * w * (y // n)
            for x in range(width):
                o = base + 3 * (x // n)
                for c in range(3):
                    out[o + c] += values[row + 3 * x + c]
        values, width, height = [v / (n * n) for v in out], w, h
    write_exr(exr, width, height, values)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("output", help="the image written: .exr (float, decoded by Radiance) or .hdr (its RGBE picture)")
    ap.add_argument("--aa", type=float, required=True)
    ap.add_argument("--ad", type=int, required=True)
    ap.add_argument("--as", dest="as_", type=int, default=None, help="default: ad / 2")
    ap.add_argument("--ab", type=int, default=8)
    ap.add_argument("--ar", type=int, default=512)
    ap.add_argument("--lr", type=int, default=12, help="Radiance counts each ambient bounce and the shadow ray after it: at least --ab + 1")
    ap.add_argument("--lw", type=float, default=1e-5)
    ap.add_argument("--ds", type=float, default=0.05)
    ap.add_argument("--dj", type=float, default=1.0)
    ap.add_argument("--no-light-reflection", action="store_true", help="the emitter without its own Kd reflection")
    ap.add_argument("--supersample", type=int, default=1, help="N: render N × N pixel centres per pixel, averaged into the .exr (a box filter)")
    ap.add_argument("--keep", help="a folder to keep the scene, octree and ambient file in")
    args = ap.parse_args()
    if args.as_ is None:
        args.as_ = args.ad // 2
    if args.supersample < 1 or (args.supersample > 1 and not args.output.lower().endswith(".exr")):
        ap.error("--supersample N needs N ≥ 1, and an .exr output above 1")
    try:
        bindir, lib = radiance_bin()
        env = dict(os.environ)
        if lib:
            env["RAYPATH"] = lib + (os.pathsep + env["RAYPATH"] if env.get("RAYPATH") else "")
        faces, materials, camera, lights = read_scene(args.scene)
        distant, distant_facts = distant_rad(bindir, env, lights)
        work = args.keep or tempfile.mkdtemp(prefix="icpreview-radiance-")
        os.makedirs(work, exist_ok=True)
        rad, octree = os.path.join(work, "scene.rad"), os.path.join(work, "scene.oct")

        def build(extra):
            write_rad(rad, faces, materials, extra, distant)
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
            "-x", str(args.supersample * camera["width"]), "-y", str(args.supersample * camera["height"]), "-pa", "0",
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
            picture_to_exr(bindir, env, tmp_out, args.output, camera["width"], camera["height"], args.supersample)
            os.remove(tmp_out)
        else:
            os.replace(tmp_out, args.output)
        records = count_records(bindir, env, ambfile)
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
        print(json.dumps({
            "cpu_s": user + sys_s, "user_s": user, "sys_s": sys_s, "wall_s": wall,
            "records": records, "options": " ".join(opts[opts.index("-ab"):]),
            "light_radiance": light, "emitter_irradiance": extra, "distant": distant_facts, "output": args.output,
        }), flush=True)
        return 0
    except SceneError as e:
        print(f"radiance_peer: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
