"""The irradiance cache against Radiance's (rpict), on one thread each, in one session.

Usage (from the repository root, after `cargo build --release` and
`pip install pyradiance`, or with RADIANCE_ROOT set to a Radiance build from source
holding bin/ and lib/: see docs/results/radiance.md):

  python3 scripts/radiance_compare.py [--out docs/bench/radiance] [--aa .4,.2,.1]
      [--ad 256] [--ab 8] [--lr 12] [--as half] [--supersample 1] [--spp 4,8,16,32,64,128,256]
      [--scene scenes/cornell-box.toml] [--reference references/cornell-box/full_256.exr]

Runs Radiance (scripts/radiance_peer.py: each -ab, -ad and -aa of the lists, in that
nesting) and icpreview
(`render --ic on --threads 1` at each spp) side by side, one process of each at a
time, and compares every image with the reference over the pixels away from edges
(`icpreview compare --away-from-edges`). CPU time is getrusage(RUSAGE_CHILDREN) of
each renderer's process (user + system). For each Radiance setting it finds the CPU
time icpreview needs for Radiance's error, interpolating log-log between the two
sample counts around it, and the ratio to Radiance's; both over the plain mask and
with a margin of one pixel around every edge pixel (`--edge-margin 1`).

Writes OUT/results.csv (one row per render), OUT/summary.csv (one row per Radiance
setting and margin), OUT/log.txt (every command, its output and timings),
OUT/runs.json (the timings and image paths, which --recompare reads to compare
again without rendering) and the images in OUT/images/ (not committed).
"""

import argparse
import csv
import json
import math
import os
import tempfile
import subprocess
import sys
import threading
import time

ICPREVIEW = os.path.join("target", "release", "icpreview")
LOG_LOCK = threading.Lock()


def log(out, text):
    with LOG_LOCK:
        with open(os.path.join(out, "log.txt"), "a") as f:
            f.write(text.rstrip("\n") + "\n")
        print(text.rstrip("\n"), flush=True)


def compare(image, reference, scene, margin):
    p = subprocess.run(
        [ICPREVIEW, "compare", image, reference, "--json", "--away-from-edges", scene, "--edge-margin", str(margin)],
        capture_output=True,
        text=True,
    )
    if p.returncode != 0:
        raise RuntimeError(f"compare {image}: {p.stderr}")
    return json.loads(p.stdout)


def run_radiance(args, ab, ad, aa, images):
    as_ = ad // 2 if args.as_ == "half" else int(args.as_)
    path = os.path.join(images, f"radiance_ab{ab}_aa{aa}_ad{ad}.exr")
    cmd = [sys.executable, "scripts/radiance_peer.py", args.scene, path, "--aa", str(aa), "--ad", str(ad),
           "--as", str(as_), "--ab", str(ab), "--lr", str(args.lr), "--ds", args.ds, "--supersample", str(args.supersample)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    log(args.out, f"$ {' '.join(cmd)}\n{p.stdout}{p.stderr}")
    if p.returncode != 0:
        raise RuntimeError(f"radiance_peer failed: {p.stderr}")
    run = json.loads(p.stdout.strip().splitlines()[-1])
    setting = f"-ab {ab} -aa {aa} -ad {ad} -as {as_} -ds {args.ds}" + (f" ×{args.supersample}²" if args.supersample > 1 else "")
    return {"renderer": "radiance", "setting": setting, "cpu_s": run["cpu_s"], "wall_s": run["wall_s"], "records": run["records"], "image": path}


def run_icpreview(args, spp, images):
    path = os.path.join(images, f"icpreview_{spp}spp.exr")
    stats = path.replace(".exr", ".json")
    cmd = [ICPREVIEW, "render", args.scene, "--ic", "on", "--spp", str(spp), "--threads", "1", "--seed", "0", "-o", path, "--stats", stats]
    cmd += args.icpreview_args.split()
    cpu, wall, rc, text = cpu_of(cmd)
    log(args.out, f"$ {' '.join(cmd)}\n{text}")
    if rc != 0:
        raise RuntimeError(f"render failed: {text}")
    with open(stats) as f:
        records = json.load(f).get("records")
    return {"renderer": "icpreview", "setting": " ".join(["--ic on --spp", str(spp)] + args.icpreview_args.split()), "spp": spp, "cpu_s": cpu, "wall_s": wall, "records": records, "image": path}


def cpu_of(cmd):
    """(CPU s, wall s, exit status, output) of one child: its own rusage from
    wait4, so a child of the other lane running meanwhile is not counted."""
    with tempfile.TemporaryFile() as out:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read().decode(errors="replace")
    return usage.ru_utime + usage.ru_stime, wall, p.returncode, text


def lane(jobs, results, errors):
    """Runs jobs one after another."""
    for job in jobs:
        try:
            results.append(job())
        except Exception as e:  # reported after both lanes end
            errors.append(str(e))


def equal_error_cpu(ic_rows, target):
    """icpreview's CPU time at relMSE `target`: log-log interpolation between the
    two neighbouring sample counts whose errors bracket it; None where no render
    reached it (the largest sample count's error is above it)."""
    rows = sorted(ic_rows, key=lambda r: r["spp"])
    for a, b in zip(rows, rows[1:]):
        if a["relmse"] >= target >= b["relmse"] and a["relmse"] > b["relmse"]:
            f = (math.log(a["relmse"]) - math.log(target)) / (math.log(a["relmse"]) - math.log(b["relmse"]))
            return math.exp(math.log(a["cpu_s"]) + f * (math.log(b["cpu_s"]) - math.log(a["cpu_s"])))
    if rows and rows[0]["relmse"] <= target:
        return rows[0]["cpu_s"]
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="docs/bench/radiance")
    ap.add_argument("--scene", default="scenes/cornell-box.toml")
    ap.add_argument("--reference", default="references/cornell-box/full_256.exr")
    ap.add_argument("--aa", default=".4,.2,.1")
    ap.add_argument("--ad", default="256", help="Radiance's -ad values, comma-separated")
    ap.add_argument("--ab", default="8", help="Radiance's -ab values, comma-separated")
    ap.add_argument("--lr", type=int, default=12, help="Radiance's -lr (it counts ambient bounces and the shadow ray after them: at least -ab + 1)")
    ap.add_argument("--as", dest="as_", default="half", help="Radiance's -as: `half` (-ad / 2) or a number")
    ap.add_argument("--spp", default="4,8,16,32,64,128,256")
    ap.add_argument("--ds", default="0.05", help="Radiance's -ds (direct sampling)")
    ap.add_argument("--supersample", type=int, default=1, help="Radiance's image at N × N pixel centres per pixel, box-filtered (radiance_peer.py --supersample)")
    ap.add_argument("--icpreview-args", default="", help="more flags for icpreview's renders (e.g. '--radius min')")
    ap.add_argument("--recompare", action="store_true", help="compare the renders of OUT/runs.json again without rendering")
    args = ap.parse_args()
    if not os.path.exists(ICPREVIEW):
        print(f"{ICPREVIEW} not found: cargo build --release first", file=sys.stderr)
        return 1
    images = os.path.join(args.out, "images")
    runs = os.path.join(args.out, "runs.json")
    if args.recompare:
        with open(runs) as f:
            saved = json.load(f)
        rad_rows, ic_rows = saved["radiance"], saved["icpreview"]
    else:
        os.makedirs(images, exist_ok=True)
        open(os.path.join(args.out, "log.txt"), "w").close()
        log(args.out, f"{time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}, {os.cpu_count()} cores")
        version = subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, 'scripts'); import radiance_peer as r, os, subprocess; b, l = r.radiance_bin(); print(subprocess.run([os.path.join(b, 'rpict'), '-version'], capture_output=True, text=True, env=dict(os.environ, RAYPATH=l)).stdout.strip())"], capture_output=True, text=True).stdout.strip()
        log(args.out, f"Radiance: {version}")
        rad_jobs = [
            lambda ab=ab, ad=ad, aa=aa: run_radiance(args, int(ab), int(ad), aa, images)
            for ab in args.ab.split(",")
            for ad in args.ad.split(",")
            for aa in args.aa.split(",")
        ]
        ic_jobs = [lambda s=s: run_icpreview(args, int(s), images) for s in args.spp.split(",")]
        rad_rows, ic_rows, errors = [], [], []
        lanes = [threading.Thread(target=lane, args=(rad_jobs, rad_rows, errors)), threading.Thread(target=lane, args=(ic_jobs, ic_rows, errors))]
        for t in lanes:
            t.start()
        for t in lanes:
            t.join()
        if errors:
            for e in errors:
                log(args.out, f"error: {e}")
            return 1
        with open(runs, "w") as f:
            json.dump({"radiance": rad_rows, "icpreview": ic_rows}, f, indent=1)
    for row in rad_rows + ic_rows:
        c = compare(row["image"], args.reference, args.scene, 0)
        row.update(relmse=c["relmse"], rmse=c["rmse"], mean_ratio=c["mean_ratio"], mask_fraction=c["mask_fraction"])
        c = compare(row["image"], args.reference, args.scene, 1)
        row.update(relmse_m1=c["relmse"], mask_fraction_m1=c["mask_fraction"])
    fields = ["renderer", "setting", "cpu_s", "wall_s", "records", "relmse", "rmse", "ratio_r", "ratio_g", "ratio_b", "mask_fraction", "relmse_margin1", "mask_fraction_margin1"]
    with open(os.path.join(args.out, "results.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in rad_rows + sorted(ic_rows, key=lambda r: r["spp"]):
            w.writerow([r["renderer"], r["setting"], f"{r['cpu_s']:.2f}", f"{r['wall_s']:.2f}", r["records"], f"{r['relmse']:.4e}", f"{r['rmse']:.5f}", *(f"{v:.4f}" for v in r["mean_ratio"]), f"{r['mask_fraction']:.4f}", f"{r['relmse_m1']:.4e}", f"{r['mask_fraction_m1']:.4f}"])
    with open(os.path.join(args.out, "summary.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["radiance", "edge_margin", "radiance_cpu_s", "radiance_relmse", "radiance_records", "icpreview_cpu_s_at_that_error", "time_ratio", "target_one_third_met"])
        for key, margin in (("relmse", 0), ("relmse_m1", 1)):
            ic = [dict(r, relmse=r[key]) for r in ic_rows]
            for r in rad_rows:
                t = equal_error_cpu(ic, r[key])
                ratio = t / r["cpu_s"] if t is not None else None
                w.writerow([r["setting"], margin, f"{r['cpu_s']:.2f}", f"{r[key]:.4e}", r["records"], "not reached" if t is None else f"{t:.2f}", "" if ratio is None else f"{ratio:.3f}", "no" if ratio is None or ratio > 1 / 3 else "yes"])
                log(args.out, f"margin {margin}, {r['setting']}: Radiance {r[key]:.3e} in {r['cpu_s']:.2f} CPU s; icpreview " + ("never reaches it" if t is None else f"{t:.2f} CPU s ({ratio:.3f}×)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
