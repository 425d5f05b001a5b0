"""Exports the glTF 2.0 test scenes in scenes/gltf/ with Blender's own glTF exporter.

Run from the repository root (Blender 3.4, headless):

    blender -b --factory-startup --python scripts/blender_gltf.py -- --out scenes/gltf

It starts from an empty scene (the factory cube, light and camera are deleted) and
writes, deterministically (fixed seeds, same inputs -> same bytes):

  cornell-box.glb  The Cornell box of scenes/cornell-box/cornell-box.obj + .mtl, imported
                   with Blender's OBJ importer; the camera of camera_256.json; plus one
                   point light (POINT_LIGHT_* below). Its OBJ twin, for comparing the two
                   loaders, is scenes/cornell-box-point.toml.
  cornell-box.toml A scene file that loads cornell-box.glb.
  sponza.glb       Sponza (scenes/sponza/sponza.obj, the `light` triangles deleted) with
                   box-projected UVs and a stone-block base colour texture generated here
                   (PNG, packed into the .glb), the camera of camera.json, a sun and a
                   spot light (SUN_*, SPOT_* below).
  sponza.toml      A scene file that loads sponza.glb.

Needs numpy in Blender's Python (Blender's glTF exporter imports it; Debian's blender
package does not pull it in: apt-get install python3-numpy). The exporter's "Draco mesh
compression is not available" ERROR line is harmless (no Draco here). Check the output
with plain Python: python3 scripts/gltf_inspect.py scenes/gltf/cornell-box.glb
--obj scenes/cornell-box/cornell-box.obj (and likewise for sponza, with
--exclude-material light).

Frames. The OBJ files and glTF are both right-handed, +Y up; Blender is +Z up. The OBJ
importer (forward -Z, up Y) maps OBJ (x, y, z) to Blender (x, -z, y) and the glTF
exporter (export_yup) maps it back, so every exported vertex is where it is in the OBJ.
The importer puts that rotation in the object matrices; the script applies it to the
mesh data, so the mesh nodes have identity transforms and POSITION holds the OBJ
coordinates. All positions and directions below are given in the OBJ / glTF frame.

Meshes. The Cornell box keeps Blender's (flat) NORMAL attribute. Sponza is written
without NORMAL: its faces are flat-shaded as in the OBJ (which has no vn), glTF then
asks for flat normals, and per-face normals would make the exporter split nearly every
vertex (7 MB instead of 1.9 MB). Blender's mesh cannot hold two faces on the same
vertices, so the 8 duplicated triangles of sponza.obj come out once (66 446 of its
66 454 triangles, the `light` quad left out).

Materials. MTL Kd -> Principled BSDF base colour, as the linear number (Blender's
colour sockets are linear); roughness 1, metallic 0, specular 0 (the exporter writes
the latter as KHR_materials_specular with specularColorFactor [0, 0, 0]; IOR is set to
glTF's 1.5 so that no KHR_materials_ior is written). Ke -> emission colour Ke/max(Ke)
with emission strength max(Ke); the exporter writes emissiveFactor Ke/max(Ke) and
KHR_materials_emissive_strength max(Ke), so factor x strength = Ke. Blender keeps these
as float32, so the script rewrites the numbers in the exported JSON: strength max(Ke)
as its decimal, each factor as the shortest decimal of the float32 nearest Ke/max(Ke)
for which float32(factor) x float32(strength) = float32(Ke) (the gltf crate reads
float32), see "Post-processing".

Light units. Blender 3.4's exporter (glTF add-on 3.4.50), in its default lighting
mode 'SPEC' (io_scene_gltf2/blender/exp/gltf2_blender_gather_lights.py), writes
  - a point or spot light of power P watts as P / (4 pi) * 683 candela, and
  - a sun of strength S W/m^2 as 683 S lux;
its importer reads them back as P = cd * 4 pi / 683 and S = lux / 683. The renderer
reads glTF the way that importer does: a point or spot light has radiant intensity
I = cd / 683 W/sr, a directional light irradiance E = lux / 683 W/m^2. Hence:
  - point / spot of intensity I W/sr: Blender power P = 4 pi I watts (-> 683 I cd);
  - sun of irradiance E W/m^2: Blender strength E (-> 683 E lux).
(Some exporter versions are said to write a sun's strength as lux unconverted; with
such a version the check in the post-processing below fails instead of writing a sun
683 times too weak.)
Point and spot radii and the sun's angle are set to 0: glTF lights are delta lights.
A spot's glTF cone angles are outer = spot_size / 2, inner = outer * (1 - spot_blend).

Post-processing. After each export the script checks the numbers the exporter wrote
(light intensities and cone angles, emissive factor and strength) against the values
designed here (relative error < 1e-6, i.e. float32 rounding) and replaces them with the
exact values (e.g. 1366 cd instead of 1366.000038...). Nothing else is changed.
"""

import argparse
import json
import math
import os
import random
import struct
import sys
import tempfile
import zlib

import bmesh
import bpy

try:
    import numpy as np  # Blender's glTF exporter needs numpy too
except ImportError:
    sys.exit("blender_gltf.py: Blender's Python has no numpy (Debian: apt-get install python3-numpy)")
from mathutils import Matrix, Vector

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Lumens per watt used by Blender's glTF exporter and importer (PBR_WATTS_TO_LUMENS).
WATTS_TO_LUMENS = 683.0

# Cornell box: one white point light inside the box (OBJ frame), I in W/sr.
POINT_LIGHT_POSITION = (0.3, 0.6, 0.4)
POINT_LIGHT_INTENSITY = 2.0  # W/sr -> Blender power 8 pi W -> 1366 cd

# Sponza: the sun of scenes/sponza-sky.toml (direction from the scene toward the sun,
# normalised below; the light travels along minus that) and a spot under the gallery
# on the camera's right (+z), aimed down and toward the camera across the arcade.
SUN_TOWARD = (0.35, 0.88, 0.32)
SUN_IRRADIANCE = 950.0  # W/m^2 -> Blender strength 950 -> 648850 lux
SPOT_POSITION = (-3.0, 3.5, 4.6)
SPOT_TARGET = (-5.0, 0.09, 2.6)  # a point on the floor (y = 0.09) the spot aims at
SPOT_SIZE_DEG = 60.0  # full cone
SPOT_BLEND = 0.3
SPOT_INTENSITY = 5000.0  # W/sr -> Blender power 20000 pi W -> 3415000 cd

# Stone texture: 512 x 512 px, repeating every TEXTURE_TILE metres, 4 x 8 blocks.
TEXTURE_SIZE = 512
TEXTURE_TILE = 2.5
TEXTURE_SEED = 20240501


# --------------------------------------------------------------------------------------
# Scene set-up
# --------------------------------------------------------------------------------------


def clear_scene():
    """Deletes every object and data block, leaving one empty scene."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.materials, bpy.data.lights, bpy.data.cameras,
                 bpy.data.images, bpy.data.textures, bpy.data.actions):
        for block in list(coll):
            coll.remove(block)
    scene = bpy.context.scene
    for child in list(scene.collection.children):
        scene.collection.children.unlink(child)
    for coll in list(bpy.data.collections):
        bpy.data.collections.remove(coll)
    assert not bpy.data.objects and not bpy.data.meshes
    return scene


def obj_to_blender(v):
    """OBJ / glTF frame (+Y up) -> Blender frame (+Z up)."""
    x, y, z = v
    return Vector((x, -z, y))


def read_mtl(path):
    """{material name: {"Kd": (r, g, b), "Ke": (r, g, b) or None}} from an MTL file."""
    materials, current = {}, None
    with open(path) as f:
        for line in f:
            words = line.split()
            if not words or words[0].startswith("#"):
                continue
            if words[0] == "newmtl":
                current = materials.setdefault(words[1], {"Kd": (0.8, 0.8, 0.8), "Ke": None})
            elif words[0] in ("Kd", "Ke") and current is not None:
                current[words[0]] = tuple(float(w) for w in words[1:4])
    return materials


def import_obj(path):
    """Imports an OBJ (+Y up) with Blender's importer and bakes the axis rotation
    into the mesh data, so that mesh coordinates are Blender-frame world coordinates."""
    bpy.ops.wm.obj_import(filepath=path, forward_axis="NEGATIVE_Z", up_axis="Y")
    objects = sorted((o for o in bpy.context.scene.objects if o.type == "MESH"),
                     key=lambda o: o.name)
    for obj in objects:
        obj.data.transform(obj.matrix_world)
        obj.matrix_world = Matrix.Identity(4)
    return objects


def set_principled(material, kd, ke):
    """Lambertian Principled BSDF: base colour kd (linear), emission ke (or none)."""
    material.use_nodes = True
    bsdf = material.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*kd, 1.0)
    bsdf.inputs["Roughness"].default_value = 1.0
    bsdf.inputs["Metallic"].default_value = 0.0
    bsdf.inputs["Specular"].default_value = 0.0
    bsdf.inputs["IOR"].default_value = 1.5  # glTF's default: no KHR_materials_ior
    if ke is not None and max(ke) > 0.0:
        strength = max(ke)
        bsdf.inputs["Emission"].default_value = (*(c / strength for c in ke), 1.0)
        bsdf.inputs["Emission Strength"].default_value = strength
    else:
        bsdf.inputs["Emission"].default_value = (0.0, 0.0, 0.0, 1.0)
        bsdf.inputs["Emission Strength"].default_value = 1.0
    return bsdf


def delete_material_faces(objects, name):
    """Deletes the faces that use material `name`, objects left empty, the material."""
    kept = []
    for obj in objects:
        slots = [i for i, m in enumerate(obj.data.materials) if m and m.name == name]
        if slots:
            bm = bmesh.new()
            bm.from_mesh(obj.data)
            faces = [f for f in bm.faces if f.material_index in slots]
            bmesh.ops.delete(bm, geom=faces, context="FACES")
            bm.to_mesh(obj.data)
            bm.free()
        if len(obj.data.polygons) == 0:
            mesh = obj.data
            bpy.data.objects.remove(obj, do_unlink=True)
            bpy.data.meshes.remove(mesh)
        else:
            kept.append(obj)
    for obj in kept:  # drop the now unused material slot(s)
        for i in reversed(range(len(obj.data.materials))):
            m = obj.data.materials[i]
            if m and m.name == name:
                obj.data.materials.pop(index=i)
    if name in bpy.data.materials:
        bpy.data.materials.remove(bpy.data.materials[name])
    return kept


def look_at_matrix(eye, target, up):
    """World matrix (Blender frame) of a camera at eye looking at target: local -Z
    along the view direction, local +Y toward `up`. Arguments in the OBJ frame."""
    e, t, u = obj_to_blender(eye), obj_to_blender(target), obj_to_blender(up)
    forward = (t - e).normalized()
    right = forward.cross(u).normalized()
    true_up = right.cross(forward)
    m = Matrix.Identity(4)
    for row in range(3):
        m[row][0], m[row][1], m[row][2], m[row][3] = right[row], true_up[row], -forward[row], e[row]
    return m


def add_camera(scene, camera_json):
    """A perspective camera at the look-at pose of a camera JSON file; sensor fit
    vertical so that the camera's angle is the vertical fov, which the exporter
    writes as yfov, and the render resolution giving glTF's aspectRatio."""
    with open(camera_json) as f:
        cam = json.load(f)
    data = bpy.data.cameras.new("Camera")
    data.type = "PERSP"
    data.sensor_fit = "VERTICAL"
    data.angle = math.radians(cam["vfov_deg"])
    obj = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(obj)
    obj.matrix_world = look_at_matrix(cam["eye"], cam["target"], cam["up"])
    scene.camera = obj
    scene.render.resolution_x = cam["width"]
    scene.render.resolution_y = cam["height"]
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    return obj


def add_light(scene, name, kind, position, aim=None):
    """A white Blender light at `position`, pointing along `aim` (its local -Z),
    both in the OBJ frame. Its energy is set by the caller."""
    data = bpy.data.lights.new(name, kind)
    data.color = (1.0, 1.0, 1.0)
    data.use_custom_distance = False  # no glTF "range"
    if kind == "SUN":
        data.angle = 0.0
    else:
        data.shadow_soft_size = 0.0
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    rot = Matrix.Identity(3)
    if aim is not None:
        rot = obj_to_blender(aim).to_track_quat("-Z", "Y").to_matrix()
    obj.matrix_world = Matrix.Translation(obj_to_blender(position)) @ rot.to_4x4()
    return obj


def normalized(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v)


# --------------------------------------------------------------------------------------
# Stone texture (generated, PNG)
# --------------------------------------------------------------------------------------


def srgb_encode(linear):
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(linear <= 0.0031308, 12.92 * linear,
                    1.055 * np.power(linear, 1.0 / 2.4) - 0.055)


def srgb_decode(encoded):
    return np.where(encoded <= 0.04045, encoded / 12.92,
                    np.power((encoded + 0.055) / 1.055, 2.4))


def periodic_noise(rng, size, cells):
    """Smooth value noise in [-1, 1] that tiles with period `size` (bilinear
    interpolation of a cells x cells random grid, smoothstep-weighted)."""
    grid = np.array([[rng.uniform(-1.0, 1.0) for _ in range(cells)] for _ in range(cells)])
    t = np.arange(size) * cells / size
    i0 = np.floor(t).astype(int)
    f = t - i0
    f = f * f * (3.0 - 2.0 * f)
    i1 = (i0 + 1) % cells
    rows0, rows1 = grid[i0], grid[i1]  # (size, cells), y interpolation
    col = rows0 * (1.0 - f)[:, None] + rows1 * f[:, None]
    return col[:, i0] * (1.0 - f)[None, :] + col[:, i1] * f[None, :]


def stone_texture(mean_linear, size=TEXTURE_SIZE, seed=TEXTURE_SEED):
    """An ashlar (stone-block) pattern, 4 blocks x 8 courses in running bond with
    mortar joints, tiling seamlessly; per-block brightness and tint variation and some
    mottling. Returns (uint8 sRGB array (size, size, 3), its mean linear colour);
    the mean linear colour is matched to `mean_linear` (the MTL's Kd)."""
    rng = random.Random(seed)
    cols, rows = 4, 8
    bw, bh = size // cols, size // rows
    y = np.arange(size)[:, None] * np.ones((1, size))
    x = np.ones((size, 1)) * np.arange(size)[None, :]
    course = (y // bh).astype(int)
    xs = (x + (course % 2) * (bw // 2)) % size  # odd courses shifted by half a block
    block = (xs // bw).astype(int)
    # Distance (px) to the nearest joint, measured with wrap-around so the tile repeats.
    dx = np.minimum(xs % bw, bw - xs % bw)
    dy = np.minimum(y % bh, bh - y % bh)
    d = np.minimum(dx, dy)
    half_joint = 2.5
    stone = np.clip((d - half_joint) / 2.0, 0.0, 1.0)  # 0 in the joint, 1 inside a block
    stone = stone * stone * (3.0 - 2.0 * stone)

    # Per-block brightness (0.8 .. 1.2) and a slight tint (+-3 % per channel).
    tone = np.empty((rows, cols, 3))
    for r in range(rows):
        for c in range(cols):
            brightness = rng.uniform(0.80, 1.20)
            tint = np.array([rng.uniform(0.97, 1.03) for _ in range(3)])
            tone[r, c] = brightness * tint / tint.mean()
    block_tone = tone[course, block]  # (size, size, 3)

    mottle = (0.07 * periodic_noise(rng, size, 16) + 0.04 * periodic_noise(rng, size, 64))
    grain = np.array([rng.gauss(0.0, 0.02) for _ in range(size * size)]).reshape(size, size)
    stone_col = block_tone * (1.0 + mottle + grain)[:, :, None]
    mortar_col = np.full((size, size, 3), 0.70) * (1.0 + 0.5 * grain)[:, :, None]
    factor = mortar_col + (stone_col - mortar_col) * stone[:, :, None]

    target = np.array(mean_linear)
    linear = factor * target  # then two passes to match the quantised mean to Kd
    for _ in range(2):
        encoded = np.round(srgb_encode(linear) * 255.0).astype(np.uint8)
        mean = srgb_decode(encoded / 255.0).reshape(-1, 3).mean(axis=0)
        linear = linear * (target / mean)
    encoded = np.round(srgb_encode(linear) * 255.0).astype(np.uint8)
    mean = srgb_decode(encoded / 255.0).reshape(-1, 3).mean(axis=0)
    return encoded, tuple(float(m) for m in mean)


def write_png(path, rgb):
    """An 8-bit RGB PNG (rows top to bottom, filter 'Sub'), zlib level 9."""
    h, w, _ = rgb.shape
    raw = bytearray()
    for row in rgb.astype(np.int16):
        sub = row.reshape(-1).copy()
        sub[3:] = (sub[3:] - row.reshape(-1)[:-3]) % 256
        raw.append(1)
        raw.extend(sub.astype(np.uint8).tobytes())

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    png = (b"\x89PNG\r\n\x1a\n"
           + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"sRGB", b"\x00")
           + chunk(b"IDAT", zlib.compress(bytes(raw), 9))
           + chunk(b"IEND", b""))
    with open(path, "wb") as f:
        f.write(png)


def box_project_uvs(obj, tile):
    """UVs by box projection in world space, one tile per `tile` metres: each face is
    projected along the axis its normal is closest to, with v along the world's up
    axis on walls so that stone courses run horizontally."""
    mesh = obj.data
    uv = mesh.uv_layers.new(name="UVMap")
    verts = mesh.vertices
    for poly in mesh.polygons:
        n = poly.normal  # Blender frame: OBJ (x, y, z) = (bx, bz, -by)
        ax = max(range(3), key=lambda i: abs(n[i]))
        for li in poly.loop_indices:
            bx, by, bz = verts[mesh.loops[li].vertex_index].co
            x, y, z = bx, bz, -by  # OBJ frame
            if ax == 2:  # floor / ceiling (OBJ y)
                u, v = x, z
            elif ax == 0:  # wall facing +-x
                u, v = z, y
            else:  # wall facing +-z
                u, v = x, y
            uv.data[li].uv = (u / tile, v / tile)


def add_texture_material(material, image):
    """Base colour from `image` (sRGB) through the active UV map."""
    nodes = material.node_tree.nodes
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = "Linear"
    tex.extension = "REPEAT"
    tex.projection = "FLAT"
    tex.location = (-400, 300)
    material.node_tree.links.new(tex.outputs["Color"], nodes["Principled BSDF"].inputs["Base Color"])


# --------------------------------------------------------------------------------------
# Export and post-processing
# --------------------------------------------------------------------------------------


def export_glb(path, normals):
    bpy.ops.export_scene.gltf(
        filepath=path,
        export_format="GLB",
        convert_lighting_mode="SPEC",
        export_yup=True,
        export_apply=True,
        export_lights=True,
        export_cameras=True,
        export_animations=False,
        export_extras=False,
        export_materials="EXPORT",
        export_image_format="AUTO",
        export_texcoords=True,
        export_normals=normals,
        export_colors=False,
        use_selection=False,
    )


def read_glb(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack_from("<III", data, 0)
    assert magic == 0x46546C67 and version == 2 and length == len(data)
    chunks, off = [], 12
    while off < length:
        clen, ctype = struct.unpack_from("<II", data, off)
        chunks.append((ctype, data[off + 8: off + 8 + clen]))
        off += 8 + clen
    assert chunks[0][0] == 0x4E4F534A  # JSON
    return json.loads(chunks[0][1].decode("utf-8")), chunks[1:]


def write_glb(path, gltf, other_chunks):
    text = json.dumps(gltf, separators=(",", ":"), allow_nan=False).encode("utf-8")
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    for ctype, data in other_chunks:
        body += struct.pack("<II", len(data), ctype) + data
    with open(path, "wb") as f:
        f.write(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)


def snap(value, exact, what):
    """Checks an exported float against its design value; returns the exact value."""
    assert abs(value - exact) <= 1e-6 * max(abs(exact), 1e-6), (what, value, exact)
    print("  %-34s exported %-22r -> %r" % (what, value, exact))
    return exact


def float32_factor(k, strength):
    """k / strength, as the shortest decimal of a float32 whose float32 product with
    float32(strength) is float32(k): a reader that works in float32 (as the gltf crate
    does) gets emissiveFactor x emissiveStrength = Ke exactly."""
    s, target = np.float32(strength), np.float32(k)
    f = np.float32(k / strength)
    up = down = f
    candidates = [f]
    for _ in range(4):  # the float32 neighbours, a few ulps either way
        up, down = np.nextafter(up, np.float32(2.0)), np.nextafter(down, np.float32(0.0))
        candidates += [up, down]
    candidates.sort(key=lambda c: abs(float(c) - k / strength))
    for c in candidates:
        if np.float32(c * s) == target:
            return float(np.format_float_positional(c, unique=True))
    raise ValueError("no float32 factor for %r / %r" % (k, strength))


def postprocess(path, lights, emissive=None):
    """Replaces float32-rounded numbers in the exported JSON with their exact values.
    lights: {name: {"intensity": cd, "inner": rad, "outer": rad}};
    emissive: {material name: Ke}."""
    gltf, chunks = read_glb(path)
    print("post-processing %s" % path)
    exported = gltf.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    assert sorted(l["name"] for l in exported) == sorted(lights), exported
    for light in exported:
        want = lights[light["name"]]
        light["intensity"] = snap(light["intensity"], want["intensity"], light["name"] + " intensity")
        if "spot" in light:
            spot = light["spot"]
            spot["innerConeAngle"] = snap(spot["innerConeAngle"], want["inner"], light["name"] + " innerConeAngle")
            spot["outerConeAngle"] = snap(spot["outerConeAngle"], want["outer"], light["name"] + " outerConeAngle")
    for material in gltf.get("materials", []):
        ke = (emissive or {}).get(material["name"])
        if ke is None:
            assert "emissiveFactor" not in material, material
            continue
        strength = max(ke)
        ext = material["extensions"]["KHR_materials_emissive_strength"]
        ext["emissiveStrength"] = snap(ext["emissiveStrength"], strength, material["name"] + " emissiveStrength")
        material["emissiveFactor"] = [
            snap(f, float32_factor(k, strength), "%s emissiveFactor[%d]" % (material["name"], i))
            for i, (f, k) in enumerate(zip(material["emissiveFactor"], ke))]
    write_glb(path, gltf, chunks)


# --------------------------------------------------------------------------------------
# The scenes
# --------------------------------------------------------------------------------------


def spot_cones():
    outer = math.radians(SPOT_SIZE_DEG) / 2.0
    return outer * (1.0 - SPOT_BLEND), outer


def build_cornell_box(out_dir):
    scene = clear_scene()
    src = os.path.join(REPO, "scenes", "cornell-box")
    mtl = read_mtl(os.path.join(src, "cornell-box.mtl"))
    import_obj(os.path.join(src, "cornell-box.obj"))
    for name, m in sorted(mtl.items()):
        set_principled(bpy.data.materials[name], m["Kd"], m["Ke"])
    add_camera(scene, os.path.join(src, "camera_256.json"))

    light = add_light(scene, "PointLight", "POINT", POINT_LIGHT_POSITION)
    light.data.energy = 4.0 * math.pi * POINT_LIGHT_INTENSITY

    path = os.path.join(out_dir, "cornell-box.glb")
    export_glb(path, normals=True)
    postprocess(path,
                lights={"PointLight": {"intensity": WATTS_TO_LUMENS * POINT_LIGHT_INTENSITY}},
                emissive={name: m["Ke"] for name, m in mtl.items() if m["Ke"]})
    with open(os.path.join(out_dir, "cornell-box.toml"), "w") as f:
        f.write("# The Cornell box with one point light, exported by Blender 3.4's glTF exporter\n"
                "# (scripts/blender_gltf.py); its OBJ twin is ../cornell-box-point.toml.\n"
                'gltf = "cornell-box.glb"\n'
                "\n# Default render settings, as in the twin.\n"
                "[render]\n")


def build_sponza(out_dir):
    scene = clear_scene()
    src = os.path.join(REPO, "scenes", "sponza")
    mtl = read_mtl(os.path.join(src, "sponza.mtl"))
    objects = import_obj(os.path.join(src, "sponza.obj"))
    objects = delete_material_faces(objects, "light")
    stone = bpy.data.materials["stone"]
    set_principled(stone, mtl["stone"]["Kd"], None)

    with tempfile.TemporaryDirectory() as tmp:
        pixels, mean = stone_texture(mtl["stone"]["Kd"])
        png = os.path.join(tmp, "stone.png")
        write_png(png, pixels)
        image = bpy.data.images.load(png)
        image.name = "stone"
        image.colorspace_settings.name = "sRGB"
        image.pack()
    print("stone texture: %d x %d, mean linear colour %s (Kd %s)"
          % (TEXTURE_SIZE, TEXTURE_SIZE, tuple(round(m, 5) for m in mean), mtl["stone"]["Kd"]))
    add_texture_material(stone, image)
    for obj in objects:
        box_project_uvs(obj, TEXTURE_TILE)

    add_camera(scene, os.path.join(src, "camera.json"))

    toward_sun = normalized(SUN_TOWARD)
    sun = add_light(scene, "Sun", "SUN", tuple(20.0 * c for c in toward_sun),
                    aim=tuple(-c for c in toward_sun))
    sun.data.energy = SUN_IRRADIANCE

    aim = normalized(tuple(t - p for t, p in zip(SPOT_TARGET, SPOT_POSITION)))
    spot = add_light(scene, "Spot", "SPOT", SPOT_POSITION, aim=aim)
    spot.data.spot_size = math.radians(SPOT_SIZE_DEG)
    spot.data.spot_blend = SPOT_BLEND
    spot.data.energy = 4.0 * math.pi * SPOT_INTENSITY

    # No NORMAL attribute (see "Meshes" above): 60 352 vertices instead of 189 351.
    path = os.path.join(out_dir, "sponza.glb")
    export_glb(path, normals=False)
    inner, outer = spot_cones()
    postprocess(path, lights={
        "Sun": {"intensity": WATTS_TO_LUMENS * SUN_IRRADIANCE},
        "Spot": {"intensity": WATTS_TO_LUMENS * SPOT_INTENSITY, "inner": inner, "outer": outer},
    })
    with open(os.path.join(out_dir, "sponza.toml"), "w") as f:
        f.write("# Sponza with a generated stone-block texture, lit by a sun (950 W/m^2 from\n"
                "# (0.35, 0.88, 0.32), as in ../sponza-sky.toml but without the sky) and a spot\n"
                "# light (5000 W/sr) under the right-hand gallery that throws a pool of light\n"
                "# on the courtyard floor; exported by Blender 3.4's glTF exporter\n"
                "# (scripts/blender_gltf.py).\n"
                'gltf = "sponza.glb"\n')


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser(prog="blender -b --factory-startup --python scripts/blender_gltf.py --")
    parser.add_argument("--out", default=os.path.join("scenes", "gltf"), help="output folder")
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    build_cornell_box(args.out)
    build_sponza(args.out)


main()
