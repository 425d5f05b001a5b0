#!/usr/bin/env python3
"""Renders references/cornell-box/ with Mitsuba 3: the scene of scenes/cornell-box/
(Mitsuba's own mi.cornell_box(), which that OBJ was exported from) with every
diffuse BSDF two-sided, as icpreview shades diffuse surfaces. The light's top face
is the one surface where the two conventions differ: it faces the ceiling 0.01
above it, and one-sided it is black, which darkens the ceiling beside the light.

Box pixel filter, independent sampler, unbounded path depth, 16 spp per pass with
the pass index as seed; the even passes' mean is half A, the odd passes' half B,
their mean the reference, and the JSON beside it holds the noise estimate from
the halves' difference (relMSE convention: mean of (I - R)^2 / (R^2 + 0.01)).

usage: cornell_reference.py OUT_DIR [SPP] [RES]
needs: pip install mitsuba; for llvm_ad_rgb, Debian's libllvm19 with
DRJIT_LIBLLVM_PATH at its libLLVM.so.19.1 (otherwise scalar_rgb, far slower).
"""
import json
import os
import sys
import time


def scene(mi, res):
    d = mi.cornell_box()
    for key in ("white", "red", "green"):
        d[key] = {"type": "twosided", "material": d[key]}
    d["integrator"] = {"type": "path", "max_depth": -1}
    d["sensor"]["film"]["width"] = res
    d["sensor"]["film"]["height"] = res
    d["sensor"]["film"]["rfilter"] = {"type": "box"}
    d["sensor"]["sampler"] = {"type": "independent", "sample_count": 16}
    return mi.load_dict(d)


def channel_mean(dr, mi, image, c):
    flat = dr.ravel(image)
    n = dr.width(flat) // 3
    return float(dr.mean(dr.gather(mi.Float, flat, dr.arange(mi.UInt32, n) * 3 + c))[0])


def write(mi, path, pixels):
    tmp = path + ".part.exr"
    mi.Bitmap(pixels, pixel_format=mi.Bitmap.PixelFormat.RGB).write(tmp)
    os.replace(tmp, path)


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = sys.argv[1]
    spp = int(sys.argv[2]) if len(sys.argv) > 2 else 8192
    res = int(sys.argv[3]) if len(sys.argv) > 3 else 256
    per_pass = 16
    passes = spp // per_pass
    if passes < 2 or passes % 2:
        print("SPP must be an even number of 16-sample passes", file=sys.stderr)
        return 2
    import drjit as dr
    import mitsuba as mi

    try:
        mi.set_variant("llvm_ad_rgb")
    except Exception:
        mi.set_variant("scalar_rgb")
    s = scene(mi, res)
    halves = [None, None]
    t0 = time.perf_counter()
    for i in range(passes):
        image = mi.render(s, spp=per_pass, seed=i)
        h = halves[i % 2]
        halves[i % 2] = image if h is None else h + image
        dr.eval(halves[i % 2])
        if (i + 1) % 32 == 0:
            print(f"pass {i + 1}/{passes}, {time.perf_counter() - t0:.0f} s", flush=True)
    seconds = time.perf_counter() - t0
    a = halves[0] / (passes // 2)
    b = halves[1] / (passes // 2)
    full = (a + b) / 2
    # E[(A - B)^2] = 2 var(half) and var(full) = var(half) / 2, so var(full) = (A - B)^2 / 4.
    noise_relmse = float(dr.mean(dr.ravel((a - b) ** 2 / 4 / (full**2 + 0.01)))[0])
    noise_rmse = float(dr.sqrt(dr.mean(dr.ravel((a - b) ** 2 / 4)))[0])
    os.makedirs(out, exist_ok=True)
    name = f"full_{res}"
    write(mi, os.path.join(out, f"{name}.exr"), full)
    write(mi, os.path.join(out, f"{name}_halfA.exr"), a)
    write(mi, os.path.join(out, f"{name}_halfB.exr"), b)
    meta = {
        "variant": mi.variant(),
        "mitsuba": mi.__version__,
        "source": "mi.cornell_box(), diffuse BSDFs wrapped in twosided",
        "twosided_diffuse": True,
        "res": res,
        "spp": spp,
        "spp_per_pass": per_pass,
        "passes": passes,
        "integrator": {"type": "path", "max_depth": -1},
        "rfilter": "box",
        "sampler": "independent",
        "render_seconds_wall": seconds,
        "noise_relmse": noise_relmse,
        "noise_rmse": noise_rmse,
        "mean_rgb": [channel_mean(dr, mi, full, c) for c in range(3)],
        "command": "scripts/cornell_reference.py " + " ".join(sys.argv[1:]),
    }
    tmp = os.path.join(out, f"{name}.json.part")
    with open(tmp, "w") as f:
        json.dump(meta, f, indent=1)
    os.replace(tmp, os.path.join(out, f"{name}.json"))
    print(json.dumps(meta), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
