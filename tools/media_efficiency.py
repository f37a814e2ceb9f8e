#!/usr/bin/env python3
"""relMSE x time of Weld and Mitsuba 3's `volpath` on the media scenes, side by side.

Usage: media_efficiency.py [--spp 64] [--variant llvm_ad_rgb] [--threads 2] WELD SCENE...

For each SCENE (tests/data/media/NAME.xml, whose 32768-spp Mitsuba reference is
tests/data/media/refs/NAME.pfm) it renders Mitsuba once with 1 spp (to compile its
kernels) and then with SPP samples, timed; then Weld's `pt`, `bpt` and `vcm` (the binary
WELD, `weld render -t SECONDS`) for the same wall time at the reference's resolution.
Prints one row per renderer: seconds, relMSE against the reference (Weld's definition:
mean over pixels and channels of (x - r)^2 / (r^2 + 0.01)) and relMSE x seconds (lower is
better). Measure on an otherwise idle machine: load slows Mitsuba's JIT far more than Weld.
Needs `pip install mitsuba numpy` (outside the repository); not used by the tests.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import drjit as dr
import mitsuba as mi
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare_mitsuba_media import read_pfm  # noqa: E402


def rel_mse(img, ref):
    return float(np.mean((img - ref) ** 2 / (ref**2 + 0.01)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--algorithms", default="pt,bpt,vcm")
    ap.add_argument("weld")
    ap.add_argument("scenes", nargs="+")
    a = ap.parse_args()
    mi.set_variant(a.variant)
    dr.set_thread_count(a.threads)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    print("| scene | renderer | seconds | relMSE | relMSE x s |")
    print("| --- | --- | --- | --- | --- |")
    for name in a.scenes:
        path = os.path.join(root, "tests/data/media", f"{name}.xml")
        ref = read_pfm(os.path.join(root, "tests/data/media/refs", f"{name}.pfm"))
        h, w, _ = ref.shape
        scene = mi.load_file(path)
        mi.render(scene, spp=1, seed=1)
        t0 = time.time()
        img = np.array(mi.render(scene, spp=a.spp, seed=2), dtype=np.float64)[:, :, :3]
        dt = time.time() - t0
        e = rel_mse(img, ref)
        print(f"| `{name}` | Mitsuba `volpath` {a.variant}, {a.spp} spp | {dt:.2f} | {e:.3e} | {e * dt:.3e} |", flush=True)
        with tempfile.TemporaryDirectory() as tmp:
            for algo in a.algorithms.split(","):
                out = os.path.join(tmp, f"{algo}.pfm")
                cmd = [a.weld, "render", path, "-a", algo, "-t", f"{dt:.3f}", "-r", f"{w}x{h}",
                       "--threads", str(a.threads), "-o", out]
                t0 = time.time()
                subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                wt = time.time() - t0
                e = rel_mse(read_pfm(out), ref)
                print(f"| `{name}` | Weld `{algo}` | {wt:.2f} | {e:.3e} | {e * wt:.3e} |", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
