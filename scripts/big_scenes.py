"""The big-scene load bench: Šibenik replicated 1 × 1 to 17 × 17 (73.6 k to 20 M
triangles, scripts/replicate_scene.py), loaded by icpreview and by Mitsuba 3, one
size after another in one run. Writes one CSV row per size and loader.

Usage: python3 scripts/big_scenes.py OUT_DIR [N ...]   (default N: 1 4 8 12 17)

For each N the scene is generated under OUT_DIR/sN (unless it is there already),
then
- icpreview: `icpreview render sN/scene.toml --integrator path --spp 1` (the
  release binary, ICPREVIEW_BIN or target/release/icpreview, its rows labelled
  ICPREVIEW_LABEL or "icpreview"; an older build prints no bytes, and its
  column is left blank); the load time is the
  one it prints (OBJ parse, checks, BVH build), the bytes at rest are the
  geometry's own count, the peak RSS is /usr/bin/time's;
- Mitsuba 3 (where it imports; `mitsuba_env.sh` style variables apply): the same
  OBJ loaded with `mi.load_dict` (OBJ parse and its acceleration structure), timed
  with time.perf_counter, its peak RSS from getrusage (ICPREVIEW_MITSUBA=0 leaves
  it out).

Writes OUT_DIR/results.csv (and prints each row as it comes).
"""

import csv
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")

MITSUBA_LOAD = r"""
import resource, sys, time
import mitsuba as mi
mi.set_variant(sys.argv[2])
t = time.perf_counter()
scene = mi.load_dict({"type": "scene", "mesh": {"type": "obj", "filename": sys.argv[1]}})
seconds = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(seconds, rss, scene.shapes()[0].face_count())
"""


def icpreview(binary, scene):
    """(triangles, load seconds, bytes at rest, peak RSS bytes) of one icpreview load."""
    out = subprocess.run(
        ["/usr/bin/time", "-f", "peak_rss_kb %M", binary, "render", scene, "--integrator", "path", "--spp", "1",
         "-o", os.path.join(os.path.dirname(scene), "icpreview.png")],
        capture_output=True, text=True, check=True,
    ).stderr
    m = re.search(r"(\d+) triangles(?: \(([\d.]+) MB, \d+ B a triangle\))?.*loaded in ([\d.]+)s", out)
    rss = int(re.search(r"peak_rss_kb (\d+)", out).group(1)) * 1024
    rest = float(m.group(2)) * 1e6 if m.group(2) else None
    return int(m.group(1)), float(m.group(3)), rest, rss


def mitsuba(obj):
    """(triangles, load seconds, peak RSS bytes) of Mitsuba 3 loading the OBJ, or None."""
    variant = os.environ.get("ICPREVIEW_MITSUBA_VARIANT", "llvm_ad_rgb")
    try:
        out = subprocess.run([sys.executable, "-c", MITSUBA_LOAD, obj, variant], capture_output=True, text=True,
                             check=True).stdout.split()
    except (subprocess.CalledProcessError, FileNotFoundError) as e:
        print(f"Mitsuba 3 left out: {e}", file=sys.stderr)
        return None
    return int(out[2]), float(out[0]), int(out[1])


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    sizes = [int(n) for n in sys.argv[2:]] or [1, 4, 8, 12, 17]
    binary = os.environ.get("ICPREVIEW_BIN", os.path.join(ROOT, "target", "release", "icpreview"))
    label = os.environ.get("ICPREVIEW_LABEL", "icpreview")
    with_mitsuba = os.environ.get("ICPREVIEW_MITSUBA", "1") != "0"
    rows = []
    for n in sizes:
        folder = os.path.join(out, f"s{n}")
        if not os.path.exists(os.path.join(folder, "scene.toml")):
            subprocess.run([sys.executable, os.path.join(HERE, "replicate_scene.py"), str(n), folder], check=True)
        tris, secs, rest, rss = icpreview(binary, os.path.join(folder, "scene.toml"))
        rows.append({"copies": n * n, "loader": label, "triangles": tris, "load_s": f"{secs:.2f}",
                     "bytes_at_rest": int(rest) if rest else "",
                     "bytes_per_triangle": f"{rest / tris:.0f}" if rest else "",
                     "peak_rss_mb": f"{rss / 1e6:.0f}", "peak_bytes_per_triangle": f"{rss / tris:.0f}"})
        print(rows[-1], flush=True)
        m = mitsuba(os.path.join(folder, "scene.obj")) if with_mitsuba else None
        if m:
            tris_m, secs_m, rss_m = m
            rows.append({"copies": n * n, "loader": "mitsuba3", "triangles": tris_m, "load_s": f"{secs_m:.2f}",
                         "bytes_at_rest": "", "bytes_per_triangle": "", "peak_rss_mb": f"{rss_m / 1e6:.0f}",
                         "peak_bytes_per_triangle": f"{rss_m / tris_m:.0f}"})
            print(rows[-1], flush=True)
    path = os.path.join(out, "results.csv")
    with open(path + ".tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    os.replace(path + ".tmp", path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
