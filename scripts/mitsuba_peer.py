"""Renders a scene exported by icpreview (src/metrics/mitsuba.rs) with Mitsuba 3, the
benchmark's optional peer.

Usage: python3 mitsuba_peer.py SCENE.json

SCENE.json names one PLY mesh per material (with its BSDF and emission), the distant
lights as one equirectangular envmap (file, scale, turn about +Y; null without
them), the delta lights (point, spot, directional), the camera, the image size, the sample counts, the seed and the thread count. The script picks a
variant (llvm_ad_rgb where an LLVM 19 library is found or DRJIT_LIBLLVM_PATH is set,
scalar_rgb otherwise; ICPREVIEW_MITSUBA_VARIANT names one), builds the scene, renders
once at 1 spp to compile the kernels, then renders each sample count once, timing
mi.render until the image is computed with time.perf_counter. Each image is written
as a float32 linear RGB EXR beside SCENE.json.

Standard output carries one JSON object per line: first
{"variant": ..., "threads": ...}, then {"spp": ..., "seconds": ..., "path": ...}
per render. Any other line there is Mitsuba's own log; errors go to standard error.
"""

import glob
import json
import os
import sys
import time

# Debian's LLVM 19 (`apt-get install libllvm19`); Dr.Jit's LLVM backend crashes with
# the older LLVM some distributions preinstall.
LLVM_GLOBS = [
    "/usr/lib/*-linux-gnu/libLLVM.so.19*",
    "/usr/lib/*-linux-gnu/libLLVM-19.so*",
    "/usr/lib/llvm-19/lib/libLLVM.so.19*",
]


def pick_variant():
    """ICPREVIEW_MITSUBA_VARIANT where set to llvm_ad_rgb or scalar_rgb; else
    llvm_ad_rgb with DRJIT_LIBLLVM_PATH set (by the caller or here, to the first
    LLVM 19 library found), else scalar_rgb."""
    forced = os.environ.get("ICPREVIEW_MITSUBA_VARIANT")
    if forced == "scalar_rgb":
        return forced
    if not os.environ.get("DRJIT_LIBLLVM_PATH"):
        for pattern in LLVM_GLOBS:
            found = sorted(glob.glob(pattern))
            if found:
                os.environ["DRJIT_LIBLLVM_PATH"] = found[0]
                break
    if forced == "llvm_ad_rgb":
        return forced
    return "llvm_ad_rgb" if os.environ.get("DRJIT_LIBLLVM_PATH") else "scalar_rgb"


def bsdf_dict(bsdf, folder):
    """The Mitsuba BSDF of one exported material. Diffuse and mirror surfaces scatter
    on both sides in icpreview, so they are wrapped in `twosided`; a dielectric is
    two-sided by nature (outside index 1.0, as icpreview's glass)."""
    kind = bsdf["type"]
    if kind == "diffuse" and bsdf.get("texture"):
        # The albedo Kd x map, linear, read bilinearly with wrap-around as icpreview does.
        reflectance = {
            "type": "bitmap",
            "filename": os.path.join(folder, bsdf["texture"]),
            "filter_type": "bilinear",
            "wrap_mode": "repeat",
            "raw": True,
        }
        inner = {"type": "diffuse", "reflectance": reflectance}
    elif kind == "diffuse":
        inner = {"type": "diffuse", "reflectance": {"type": "rgb", "value": bsdf["reflectance"]}}
    elif kind == "mirror":
        inner = {"type": "conductor", "material": "none"}
    elif kind == "glass":
        return {"type": "dielectric", "int_ior": bsdf["ior"], "ext_ior": 1.0}
    else:
        raise ValueError(f"unknown BSDF type {kind!r}")
    return {"type": "twosided", "material": inner}


def scene_dict(mi, spec, folder):
    """The Mitsuba scene: path tracer (unbounded depth), perspective sensor with a box
    filter and the independent sampler, one PLY shape per exported mesh."""
    cam = spec["camera"]
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": spec["max_depth"], "rr_depth": spec["rr_depth"]},
        "sensor": {
            "type": "perspective",
            "fov_axis": "y",
            "fov": cam["fov_y_deg"],
            "near_clip": cam["near_clip"],
            "far_clip": cam["far_clip"],
            "to_world": mi.ScalarTransform4f().look_at(origin=cam["origin"], target=cam["target"], up=cam["up"]),
            "sampler": {"type": "independent", "sample_count": 1, "seed": spec["seed"]},
            "film": {
                "type": "hdrfilm",
                "width": spec["width"],
                "height": spec["height"],
                "pixel_format": "rgb",
                "component_format": "float32",
                "rfilter": {"type": "box"},
            },
        },
    }
    for i, shape in enumerate(spec["shapes"]):
        s = {
            "type": "ply",
            "filename": os.path.join(folder, shape["file"]),
            "face_normals": not shape["vertex_normals"],
            "bsdf": bsdf_dict(shape["bsdf"], folder),
        }
        if shape.get("emission") is not None:
            s["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": shape["emission"]}}
        scene[f"shape_{i}"] = s
    env = spec.get("envmap")
    if env is not None:
        # Mitsuba's envmap with the turn about +Y as its to_world (its lookup uses
        # the inverse), as icpreview reads the same file.
        scene["envmap"] = {
            "type": "envmap",
            "filename": os.path.join(folder, env["file"]),
            "scale": env["scale"],
            "to_world": mi.ScalarTransform4f().rotate([0, 1, 0], env["rotation_deg"]),
        }
    for i, light in enumerate(spec.get("delta_lights", [])):
        scene[f"delta_{i}"] = delta_emitter(mi, light)
    return scene


def delta_emitter(mi, light):
    """A point, spot or directional emitter (radiometric: W/sr, W/m²)."""
    rgb = lambda v: {"type": "rgb", "value": v}
    kind = light["type"]
    if kind == "point":
        return {"type": "point", "position": light["position"], "intensity": rgb(light["intensity"])}
    if kind == "directional":
        return {"type": "directional", "direction": light["direction"], "irradiance": rgb(light["irradiance"])}
    if kind == "spot":
        p, a = light["position"], light["direction"]
        up = [0, 1, 0] if abs(a[1]) < 0.9 else [1, 0, 0]
        target = [p[k] + a[k] for k in range(3)]
        return {
            "type": "spot",
            "to_world": mi.ScalarTransform4f().look_at(origin=p, target=target, up=up),
            "intensity": rgb(light["intensity"]),
            "cutoff_angle": light["outer_deg"],
            "beam_width": max(light["inner_deg"], 1e-3),
        }
    raise ValueError(f"unknown delta light type {kind!r}")


def render_once(dr, mi, scene, spp, seed):
    """One render, timed from the call until the image is computed."""
    t0 = time.perf_counter()
    image = mi.render(scene, spp=spp, seed=seed)
    dr.eval(image)
    dr.sync_thread()
    return image, time.perf_counter() - t0


def main():
    if len(sys.argv) != 2:
        print("usage: mitsuba_peer.py SCENE.json", file=sys.stderr)
        return 2
    with open(sys.argv[1]) as f:
        spec = json.load(f)
    folder = os.path.dirname(os.path.abspath(sys.argv[1]))
    variant = pick_variant()
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(variant)
    if spec.get("threads"):
        dr.set_thread_count(int(spec["threads"]))
    print(json.dumps({"variant": variant, "threads": dr.thread_count()}), flush=True)
    scene = mi.load_dict(scene_dict(mi, spec, folder))
    render_once(dr, mi, scene, 1, spec["seed"])  # compiles the kernels
    for spp in spec["spp"]:
        image, seconds = render_once(dr, mi, scene, spp, spec["seed"])
        path = os.path.join(folder, f"mitsuba_{spp}spp.exr")
        mi.Bitmap(image, pixel_format=mi.Bitmap.PixelFormat.RGB).write(path)
        print(json.dumps({"spp": spp, "seconds": seconds, "path": path}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
