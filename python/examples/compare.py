"""Renders pt, bpt and vcm on a scene at equal time and plots each one's relMSE against a
reference over time.

    python python/examples/compare.py [SCENE] [--seconds S] [--resolution WxH]
        [--reference FILE] [--reference-iterations N] [--plot FILE]

SCENE is a built-in name (default smallvcm-1) or a scene file. The reference is read from
``--reference`` (any format weld.read knows) or rendered with vcm for
``--reference-iterations`` iterations (default 256) and another seed. Each algorithm
renders for ``--seconds`` (default 10) and the relMSE of its running mean is recorded
as it goes (iteration ranges of growing length, whose sums are merged). The table is
printed; with matplotlib installed the curves are plotted (log-log) into ``--plot``
(default compare.png).
"""

import argparse
import sys
import time

import numpy as np

import weld

ALGORITHMS = ("pt", "bpt", "vcm")


def rel_mse(image, reference, eps=1e-2):
    """Mean over pixels and channels of (image - reference)^2 / (reference^2 + eps)."""
    d = image.astype(np.float64) - reference
    return float(np.mean(d * d / (reference * reference + eps)))


def curve(scene, algorithm, seconds, resolution, reference, seed):
    """(seconds, relMSE) points of an equal-time render: its iterations rendered in
    ranges of growing length (1, 1, 2, 4, ... as time allows), their sums merged, which
    gives the same image as one render of as many iterations."""
    sums = None
    points = []
    start = time.perf_counter()
    first, count = 0, 1
    while True:
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            break
        r = scene.render(algorithm, iterations=count, first_iteration=first,
                         resolution=resolution, seed=seed)
        if sums is None:
            sums = r.sums
        else:
            sums.merge(r.sums)
        first += count
        elapsed = time.perf_counter() - start
        points.append((elapsed, rel_mse(sums.image(), reference)))
        # Double the range, but not past the time left at the rate so far.
        per_iteration = elapsed / first
        count = max(1, min(2 * count, int((seconds - elapsed) / per_iteration)))
    return points


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene", nargs="?", default="smallvcm-1")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--resolution", default="256x256")
    p.add_argument("--reference")
    p.add_argument("--reference-iterations", type=int, default=256)
    p.add_argument("--plot", default="compare.png")
    args = p.parse_args(argv)

    scene = weld.load(args.scene)
    if args.reference:
        reference = weld.read(args.reference).astype(np.float64)
    else:
        print(f"reference: vcm, {args.reference_iterations} iterations ...", flush=True)
        reference = scene.render("vcm", iterations=args.reference_iterations,
                                 resolution=args.resolution, seed=99).image.astype(np.float64)

    curves = {}
    for a in ALGORITHMS:
        curves[a] = curve(scene, a, args.seconds, args.resolution, reference, seed=1234)
        t, e = curves[a][-1]
        print(f"{a:>4}: {len(curves[a]):5d} iterations in {t:6.2f} s, relMSE {e:.3e}",
              flush=True)

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot (pip install matplotlib)")
        return 0
    fig, ax = plt.subplots(figsize=(6, 4))
    for a, pts in curves.items():
        ax.loglog([t for t, _ in pts], [e for _, e in pts], label=a)
    ax.set_xlabel("seconds")
    ax.set_ylabel("relMSE")
    ax.set_title(f"{args.scene} at {args.resolution}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)
    print(f"plot -> {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
