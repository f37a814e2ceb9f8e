#!/usr/bin/env python3
"""Renders Mitsuba 3 scene files to EXR with a given variant and sample count, timing each.

Usage: mitsuba_render.py [--variant scalar_rgb] [--spp N] [--seed S] [--threads T] OUT_DIR SCENE.xml...
Writes OUT_DIR/NAME-mitsuba.pfm per scene and prints one line per scene: name, spp, seconds.
Needs `pip install mitsuba numpy` (outside the repository); not used by the tests.
"""
import argparse
import os
import time

import drjit as dr
import mitsuba as mi
import numpy as np


def write_pfm(path, rgb):
    """Colour PFM, little-endian, rows bottom to top (Bitmap.write deadlocks with one thread)."""
    h, w, _ = rgb.shape
    with open(path, "wb") as f:
        f.write(f"PF\n{w} {h}\n-1.0\n".encode())
        f.write(np.ascontiguousarray(rgb[::-1], dtype="<f4").tobytes())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--variant", default="scalar_rgb")
    ap.add_argument("--spp", type=int, default=4096)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--suffix", default="mitsuba")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("out_dir")
    ap.add_argument("scenes", nargs="+")
    a = ap.parse_args()
    mi.set_variant(a.variant)
    dr.set_thread_count(a.threads)
    os.makedirs(a.out_dir, exist_ok=True)
    for path in a.scenes:
        name = os.path.splitext(os.path.basename(path))[0]
        scene = mi.load_file(path, spp=str(a.spp))
        t0 = time.time()
        img = mi.render(scene, spp=a.spp, seed=a.seed)
        rgb = np.array(img, dtype=np.float32)[:, :, :3]
        dt = time.time() - t0
        out = os.path.join(a.out_dir, f"{name}-{a.suffix}.pfm")
        write_pfm(out, rgb)
        print(f"{name} spp={a.spp} seed={a.seed} {dt:.1f}s -> {out}", flush=True)


if __name__ == "__main__":
    main()
