"""The error estimate's noise divisor, measured: for the path tracer on the four
scenes of the estimate's sweep, pairs of independent half-images A and B (two
seeds each, `--estimate off`), the noise relMSE the estimate would report,
mean over pixels and channels of v / D with v = (A - B)^2 / 4, for each
candidate divisor D, over the true error of (A + B) / 2 against the scene's
reference (its own noise taken off). docs/results/estimate.md ("The
denominator") has the results.

Usage (repository root, release build):

    python3 scripts/noise_divisor.py OUT_DIR [HALF_SPP ...]   (default 1 2 4 8 16)

renders what OUT_DIR lacks (8 seeds per half size: 8 pairs, each seed in two),
then prints per scene and spp the mean ratio over the pairs and its range.
Needs numpy, scipy and OpenEXR (pip install numpy scipy OpenEXR).

Candidates (R^2 + 0.01 estimated per pixel and channel):
  own     the pixel's A*B, or max(A*B, m^2) where v > 0.9 I^2 (m: its 3 x 3 median)
  box3/5/7  the mean of A*B over the pixel's 3 x 3 / 5 x 5 / 7 x 7 block
  box24   the 5 x 5 block without the pixel
  oracle  the reference's own R^2 (the numerator's check: it must give 1)
"""

import json
import os
import subprocess
import sys

import numpy as np
import OpenEXR
from scipy.ndimage import median_filter, uniform_filter

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
BIN = os.environ.get("ICPREVIEW_BIN", os.path.join(ROOT, "target", "release", "icpreview"))
SCENES = [
    ("cornell-box", 256, 256, "full_256"),
    ("sponza", 200, 150, "full_200x150"),
    ("sibenik", 200, 150, "full_200x150"),
    ("interior", 192, 144, "full_192x144"),
]
SEEDS = 8
EPS = 0.01  # the metric's: relMSE = mean (I - R)^2 / (R^2 + 0.01)


def load(path):
    with OpenEXR.File(path) as f:
        ch = f.channels()
        if "RGB" in ch:
            return np.asarray(ch["RGB"].pixels, dtype=np.float64)
        return np.stack([np.asarray(ch[c].pixels, dtype=np.float64) for c in "RGB"], -1)


def per_channel(f, x, size):
    return np.stack([f(x[..., c], size=size, mode="nearest") for c in range(3)], -1)


def candidates(a, b):
    i = (a + b) / 2
    v = (a - b) ** 2 / 4
    ab = np.maximum(a * b, 0)
    m = per_channel(median_filter, i, 3)
    own = np.where(v > 0.9 * i * i, np.maximum(ab, m * m), ab)
    b5 = per_channel(uniform_filter, ab, 5)
    d = {
        "own": own,
        "box3": per_channel(uniform_filter, ab, 3),
        "box5": b5,
        "box7": per_channel(uniform_filter, ab, 7),
        "box24": np.maximum((25 * b5 - ab) / 24, 0),
    }
    return i, v, {k: x + EPS for k, x in d.items()}


def render(out, name, w, h, half, seed):
    path = os.path.join(out, f"{name}-h{half}-s{seed}.exr")
    if not os.path.exists(path):
        subprocess.run(
            [BIN, "render", os.path.join(ROOT, "scenes", name), "--width", str(w), "--height", str(h),
             "--integrator", "path", "--spp", str(half), "--seed", str(seed * 1000 + half),
             "--estimate", "off", "-o", path],
            check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return load(path)


def main():
    out = sys.argv[1]
    halves = [int(x) for x in sys.argv[2:]] or [1, 2, 4, 8, 16]
    os.makedirs(out, exist_ok=True)
    for name, w, h, ref in SCENES:
        r = load(os.path.join(ROOT, "references", name, ref + ".exr"))
        with open(os.path.join(ROOT, "references", name, ref + ".json")) as f:
            r_noise = json.load(f)["noise_relmse"]
        for half in halves:
            imgs = [render(out, name, w, h, half, s) for s in range(1, SEEDS + 1)]
            truths, ratios = [], {}
            for k in range(SEEDS):
                i, v, ds = candidates(imgs[k], imgs[(k + 1) % SEEDS])
                truth = np.mean((i - r) ** 2 / (r * r + EPS)) - r_noise
                truths.append(truth)
                ds["oracle"] = r * r + EPS
                for key, d in ds.items():
                    ratios.setdefault(key, []).append(np.mean(v / d))
            t = np.array(truths)
            line = f"{name:12s} {2 * half:4d} spp  truth {t.mean():.3e}"
            for key, e in ratios.items():
                q = np.array(e) / t
                line += f"  {key} {np.mean(e) / t.mean():.2f} [{q.min():.2f}-{q.max():.2f}]"
            print(line, flush=True)


if __name__ == "__main__":
    main()
