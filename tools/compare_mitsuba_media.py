#!/usr/bin/env python3
"""Compares Weld's renders of the media scenes with Mitsuba 3 references, within noise.

Usage: compare_mitsuba_media.py [--block 8] [--write-refs REFDIR] DIR SCENE...

For each SCENE (a name such as fog_box) it reads from DIR
  SCENE-mitsuba-s*.pfm           independent Mitsuba renders (seeds), averaged;
  SCENE-weld-ALGO-s*.pfm         independent Weld renders per algorithm, averaged,
and prints per algorithm: the image-mean ratio Weld / Mitsuba per channel with its
standard error, and the worst z = (Weld - Mitsuba) / se over the BLOCK x BLOCK pixel
block means, per channel, with where that block is (block column, row from the top).

Standard errors: the variance of the mean of K independent renders is estimated from
their spread (K - 1 degrees of freedom) and, per pixel pooled over a block, from the
pixels' spread between renders (independent pixels); the larger is used, so that a
light-tracing technique's correlated pixels are not underestimated. Reads PFM (what
Weld writes and tools/mitsuba_render.py writes); needs numpy only. With --write-refs,
also writes the mean of each scene's Mitsuba renders to REFDIR/SCENE.pfm (the references
of tests/media_mitsuba.rs).
"""
import argparse
import glob
import os
import sys

import numpy as np


def read_pfm(path):
    """Colour or grey PFM -> float64 array (height, width, 3), rows top to bottom."""
    with open(path, "rb") as f:
        kind = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        channels = {b"PF": 3, b"Pf": 1}[kind]
        dtype = "<f4" if scale < 0 else ">f4"
        data = np.frombuffer(f.read(w * h * channels * 4), dtype=dtype)
    img = data.reshape(h, w, channels)[::-1].astype(np.float64)
    return np.repeat(img, 3, axis=2) if channels == 1 else img


def write_pfm(path, rgb):
    """Colour PFM, little-endian float32, rows bottom to top."""
    h, w, _ = rgb.shape
    with open(path, "wb") as f:
        f.write(f"PF\n{w} {h}\n-1.0\n".encode())
        f.write(np.ascontiguousarray(rgb[::-1], dtype="<f4").tobytes())


def load_runs(pattern):
    paths = sorted(glob.glob(pattern))
    if not paths:
        return None
    return np.stack([read_pfm(p) for p in paths])


def blocks(img, b):
    """(..., H, W, 3) -> (..., H/b, W/b, 3) block means."""
    h, w = img.shape[-3] // b * b, img.shape[-2] // b * b
    x = img[..., :h, :w, :]
    s = x.shape[:-3] + (h // b, b, w // b, b, 3)
    return x.reshape(s).mean(axis=(-4, -2))


def mean_and_var(runs, b):
    """Mean image, variance of the block means and of the image mean of the average."""
    k = runs.shape[0]
    mean = runs.mean(axis=0)
    blk = blocks(runs, b)
    whole = runs.mean(axis=(1, 2))
    if k > 1:
        var_blk_split = blk.var(axis=0, ddof=1) / k
        var_whole_split = whole.var(axis=0, ddof=1) / k
        pix_var = runs.var(axis=0, ddof=1) / k
        var_blk_pix = blocks(pix_var, b) / (b * b)
        var_whole_pix = pix_var.mean(axis=(0, 1)) / (pix_var.shape[0] * pix_var.shape[1])
        var_blk = np.maximum(var_blk_split, var_blk_pix)
        var_whole = np.maximum(var_whole_split, var_whole_pix)
    else:
        var_blk = np.zeros(blk.shape[1:])
        var_whole = np.zeros(3)
    return mean, blocks(mean, b), var_blk, mean.mean(axis=(0, 1)), var_whole


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--block", type=int, default=8)
    ap.add_argument("--write-refs", metavar="REFDIR")
    ap.add_argument("dir")
    ap.add_argument("scenes", nargs="+")
    a = ap.parse_args()
    bad = False
    for scene in a.scenes:
        ref = load_runs(os.path.join(a.dir, f"{scene}-mitsuba-s*.pfm"))
        if ref is None:
            print(f"{scene}: no Mitsuba render", file=sys.stderr)
            bad = True
            continue
        rmean, rb, rvb, rm, rvm = mean_and_var(ref, a.block)
        if a.write_refs:
            os.makedirs(a.write_refs, exist_ok=True)
            write_pfm(os.path.join(a.write_refs, f"{scene}.pfm"), rmean)
        print(f"{scene}: Mitsuba {ref.shape[0]} runs, mean "
              + " ".join(f"{v:.5f}" for v in rm)
              + ", rel se " + " ".join(f"{np.sqrt(v) / max(m, 1e-30):.2%}" for v, m in zip(rvm, rm)))
        for algo in ("pt", "vcm", "bpt"):
            runs = load_runs(os.path.join(a.dir, f"{scene}-weld-{algo}-s*.pfm"))
            if runs is None:
                continue
            if runs.shape[1:] != ref.shape[1:]:
                print(f"  {algo}: size {runs.shape[1:3]} != {ref.shape[1:3]}")
                bad = True
                continue
            _, wb, wvb, wm, wvm = mean_and_var(runs, a.block)
            ratio = wm / np.maximum(rm, 1e-30)
            ratio_se = ratio * np.sqrt(wvm / np.maximum(wm, 1e-30) ** 2
                                       + rvm / np.maximum(rm, 1e-30) ** 2)
            # a zero spread (a noiseless estimate on both sides): z from a relative 1e-6
            z_mean = (wm - rm) / np.sqrt(np.maximum(wvm + rvm, (1e-6 * rm) ** 2 + 1e-300))
            se = np.sqrt(np.maximum(wvb + rvb, (1e-6 * rm) ** 2 + 1e-300))
            z = (wb - rb) / se
            # a relative view: the block difference over the image mean
            rel = (wb - rb) / np.maximum(rm, 1e-30)
            worst = np.unravel_index(np.argmax(np.abs(z)), z.shape)
            by, bx, c = worst
            print(f"  {algo} ({runs.shape[0]} runs): mean ratio "
                  + " ".join(f"{r:.4f}+-{s:.4f}" for r, s in zip(ratio, ratio_se))
                  + "  z " + " ".join(f"{v:+.2f}" for v in z_mean))
            print(f"    blocks: worst |z| {abs(z[worst]):.2f} at block (col {bx}, row {by}) "
                  f"channel {'RGB'[c]}: weld {wb[worst]:.5f} mitsuba {rb[worst]:.5f} "
                  f"(se {se[worst]:.5f}); |z|>3: {int((np.abs(z) > 3).sum())} of {z.size}; "
                  f"largest |diff|/image mean {np.abs(rel).max():.2%}")
            if abs(z[worst]) > 5 or np.abs(z_mean).max() > 5:
                bad = True
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
